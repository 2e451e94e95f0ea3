"""What a guided person sees: the GUI -- the red voxels, the tool's status and the live reproduction preview.

The search itself is the one both conditions follow (`search`); this module is the guided person's eyes:

- *before welding* (`GuidedEyes.evaluate`): a glance at the red voxels on screen along the planned motion
  (`guided_screen`: the GUI's voxels, with the person's perception error and caution; free), and when the
  path looks clear, a rehearsal of the weld with the tracked tool while watching the GUI's verdict
  (`attempt._Study.rehearse`: the exact tool status and the live reproduction preview along the motion, as
  `glfd guide` shows it); one rehearsal costs one unit of patience. What they take from a red verdict is
  its reason and how far along the motion it turned red;
- *while welding*: the same live verdict (`after_attempt`: where and why it turned red, or, when it stayed
  green and the UR5 still failed, the reproduction's verdict);
- *moving the box* (`GuidedEyes.move`): they scan the bench on a grid (the larger of a voxel and 10 cm), the
  box as it is or turned by a quarter or half turn, holding the torch as now, as their habit, most upright, or
  one pitch step from the habit, ranking the spots by the red voxels their path crosses on screen, nearest
  first (a turn counts as 5 cm, a pitch change of 15 degrees as 5 cm); then, in that order, they sweep the
  torch along the weld they plan at each spot they have not tried yet, reading the arrow (the tool's exact
  status), and their caution off it; the spots that stay green they try with the GUI's box controls (the box
  placed virtually, R* updated for it) and put the box at the first that stays green there (else the first
  green one, else where it was red least).
"""

from __future__ import annotations

import numpy as np

from glfd_drake.experiments.user_study.guided_screen import _path_look_points, _touches_shown
from glfd_drake.experiments.user_study.habits import _snap
from glfd_drake.experiments.user_study.hand_motion import _planned_motion
from glfd_drake.experiments.user_study.search import Seen, pitch_variants


class GuidedEyes:
    """What a guided participant sees (module docstring)."""

    name = "guided"
    stream = 1  # their own random stream (seed, index, 1): perception, rehearsal and welding noise
    watches_while_welding = True

    def evaluate(self, study, rng, participant, plan, caution, other_grips):
        """(Seen or None when the plan looks fine, effort spent) for a plan, before welding.

        A glance first: red voxels on the path while another untried grip's path looks clear sets the plan
        aside at no cost (the rule then takes that grip). Otherwise they rehearse and read the GUI's verdict.
        """
        view, _, _ = study.maps.view(plan.placement)
        red = study.screen.red_mask(rng, participant, view, plan.placement, plan.technique, caution)
        if red.any() and self.rank_grips(
            study, rng, participant, plan.placement, other_grips, caution, clear_only=True
        ):
            return Seen("red_voxels", float(np.argmax(red)) / max(len(red) - 1, 1)), 0
        judgement = study.rehearse(rng, participant, plan.placement, plan.technique)
        return _seen(judgement), 1

    def rank_grips(self, study, rng, participant, placement, grips, caution, clear_only=False):
        """The grips in the rule's order, those whose path looks clear on screen first (only those with
        `clear_only`)."""
        view, _, _ = study.maps.view(placement)
        clear = [study.screen.red_looks(rng, participant, view, placement, g, caution) == 0 for g in grips]
        first = [g for g, c in zip(grips, clear) if c]
        return first if clear_only else first + [g for g, c in zip(grips, clear) if not c]

    def after_attempt(self, result) -> Seen:
        """What they saw of a failed attempt: the live verdict while welding, else the reproduction's."""
        seen = _seen(result.gui) if result.gui is not None else None
        return seen if seen is not None else Seen(result.reason)

    def move(self, study, rng, participant, plan, seen, habit, caution, visited):
        """Where they put the box next, and how they will hold the torch (module docstring); a spot they
        have already tried (`visited`) is not probed again."""
        view, _, _ = study.maps.view(plan.placement)
        variants = pitch_variants(habit)
        upright = min(variants, key=lambda t: (t.work_angle_deg, abs(t.travel_angle_deg)))
        options = list(dict.fromkeys([plan.technique, habit, upright] + variants[:2]))
        ranked = _spots_by_screen(study, rng, participant, view, plan.placement, options, caution)
        ranked = [entry for entry in ranked if entry[2] not in visited]
        if not ranked:
            return plan.placement, plan.technique
        return _probe_with_the_torch(study, participant, plan.placement, ranked, caution)


def _seen(judgement):
    """What a person reads off the GUI's verdict along a motion: None when it stayed green."""
    first = judgement.first_flag
    if first is None:
        return None
    index, reason = first
    return Seen(reason, index / max(len(judgement.tool_code) - 1, 1))


def _probe_with_the_torch(study, participant, placement, candidates, caution):
    """The first candidate spot where the torch, swept along the planned weld, keeps a green arrow.

    At the spots of their scan, least red on screen first, the person sweeps the torch along the motion they
    plan there (approach, seam, retreat; read every half voxel, as `guided_screen` looks) and reads the
    arrow: the tool's exact status (`tool_status`, what the GUI's filter computes, with the box where it stands
    now, so not yet the R* update of the spot they probe). Where it stays green they sweep again their
    caution off the path (up, down and to both sides, the margin they want). The spots green with that
    margin, then the other green ones, in screen order, they place virtually with the GUI's box controls
    (R* updated for the box there, as the paper's users did; up to `VIRTUAL_PLACEMENTS`) and sweep again;
    they take the first that stays green, else the first green one, else the one where it was red least.
    (The time a person needs to sweep every spot is not modelled: a few seconds each.)
    """
    view, X_WC, _ = study.maps.view(placement)
    surface_z = study.workbench.surface_z
    paths = []
    for _, _, spot, technique in candidates:
        _, p, R = _planned_motion(spot, technique, participant, study.seam, study.tool_axis_O, surface_z)
        paths.append((_path_look_points(p, 0.5 * study.voxel), R))
    with study._object_in_checker(X_WC):
        red = _red_readings(study, view, paths)
        green = np.flatnonzero(red == 0)
        with_margin = np.zeros(0, dtype=int)
        if green.size and caution > 0.0:
            offsets = caution * np.array([[0, 0, 1], [0, 0, -1], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]])
            shifted = [(points[:, None, :] + offsets[None]).reshape(-1, 3) for points, _ in (paths[k] for k in green)]
            margin = _red_readings(study, view, [(points, paths[k][1]) for points, k in zip(shifted, green)])
            with_margin = green[margin == 0]
    # The GUI places a box virtually and updates R* for it (*Place box (update R*)*): the spots that look
    # good are tried that way, in order, before the box is carried there.
    ordered = list(dict.fromkeys([*with_margin.tolist(), *green.tolist()]))
    for k in ordered[:VIRTUAL_PLACEMENTS]:
        spot_view, spot_X_WC, _ = study.maps.view(candidates[k][2])
        with study._object_in_checker(spot_X_WC):
            if _red_readings(study, spot_view, [paths[k]])[0] == 0:
                return candidates[k][2], candidates[k][3]
    best = ordered[0] if ordered else int(np.argmin(red))  # else the first with the fewest red readings
    return candidates[best][2], candidates[best][3]


#: How many spots a person places virtually (the GUI's box controls, R* updated) before carrying the box.
VIRTUAL_PLACEMENTS = 5


def _red_readings(study, view, paths) -> np.ndarray:
    """How often the arrow is not green along each (points (n, 3), R_WT) path (one batched `tool_status`)."""
    from glfd_drake.tool_status import tool_status  # the GUI's arrow

    poses, owner = [], []
    for number, (points, R) in enumerate(paths):
        X = np.tile(np.eye(4), (len(points), 1, 1))
        X[:, :3, :3], X[:, :3, 3] = R, points
        poses.append(X)
        owner.append(np.full(len(points), number))
    codes = tool_status(np.concatenate(poses), study.robot, view, bounds=study.bounds).code
    return np.bincount(np.concatenate(owner), weights=(codes != 0).astype(float), minlength=len(paths))


def _spots_by_screen(study, rng, participant, view, placement, techniques, caution):
    """The spots a person could put the object next, least red on screen first.

    They scan the workbench on a grid (the larger of a voxel and 10 cm) for the object as it is and
    turned by a quarter or half turn, judge each spot by the red voxels on screen for that
    orientation (with their perception error and caution), and rank by the fewest red looks, nearest
    first (a turn counts as 5 cm of effort, a 15-degree pitch change as 5 cm).

    Returns:
        [(red looks, effort, placement, technique)], best first, one entry per distinct placement.
    """
    x, y, yaw = placement
    lower, upper = study.workbench.support_extent()
    step = max(study.voxel, 0.10)
    grid_x = np.arange(lower[0] + 0.5 * step, upper[0], step)
    grid_y = np.arange(lower[1] + 0.5 * step, upper[1], step)
    spots = np.array([(gx, gy) for gx in grid_x for gy in grid_y] + [(x, y)])
    ranked = {}
    for technique, turn in ((t, turn) for t in techniques for turn in (0.0, 90.0, -90.0, 180.0)):
        pitch_change = abs(technique.work_angle_deg - techniques[0].work_angle_deg) / 300.0
        here = _snap(x, y, yaw + turn)
        shown, off_map = study.screen.shown_voxels(view, here, technique, participant)
        if off_map:
            continue
        _, p, _ = _planned_motion(
            here, technique, participant, study.seam, study.tool_axis_O, study.workbench.surface_z
        )
        looks = _path_look_points(p, 0.5 * study.voxel)
        options = [_snap(gx, gy, yaw + turn) for gx, gy in spots]
        fits = study.valid_many(options)
        keep = [k for k, option in enumerate(options) if option != placement and fits[k]]
        if not keep:
            continue
        offsets = np.zeros((len(keep), 1, 3))
        offsets[:, 0, :2] = np.array([options[k][:2] for k in keep]) - np.array(here[:2])
        seen = looks[None] + offsets + rng.normal(0.0, participant.perception_sigma, size=(len(keep),) + looks.shape)
        red = np.any((seen < study.screen.bounds[0]) | (seen > study.screen.bounds[1]), axis=2)
        red |= _touches_shown(seen, shown, 0.5 * study.voxel + caution)
        red_counts = red.sum(axis=1)
        effort = (
            np.hypot(offsets[:, 0, 0] - (x - here[0]), offsets[:, 0, 1] - (y - here[1]))
            + (0.05 if turn else 0.0)
            + pitch_change
        )
        for k, count, cost in zip(keep, red_counts, effort):
            key = (int(count), float(cost), options[k], technique)
            if options[k] not in ranked or key[:3] < ranked[options[k]][:3]:
                ranked[options[k]] = key
    # They put the object on the spot they picked (to the study's 1 cm / 5 degree resolution), so
    # spots on the scan grid recur across people and their R* updates are computed once.
    return sorted(ranked.values(), key=lambda key: key[:3])
