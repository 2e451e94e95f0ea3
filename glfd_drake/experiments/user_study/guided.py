"""The guided behaviour: look at the screen, change the tool's pitch or move the object until it is clear.

If anything along the planned motion looks red (`guided_screen`), the person first adjusts the tool pitch
(work angle in 15-degree steps, travel angle to zero, closest to their habit first) and keeps the first
orientation that clears the path; if none does, they scan the bench (a grid of the larger of a voxel and
10 cm, the object as it is or turned by a quarter or half turn, holding the tool as now, as their habit,
most upright, or one pitch step from the habit) for the spot whose path crosses the fewest red voxels on
screen, nearest first (a turn counts as 5 cm, a pitch change of 15 degrees as 5 cm), put the object there
(R* updates for it) and look again, up to their patience (3-6 moves); then they weld with the least red
they saw. They start from their own placement habit; if they succeeded without guidance they must find
another place (the paper's protocol: at least 15 cm away). After a failure they keep the orientation
they used, add a quarter voxel of caution and search again from where the object is.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from glfd_drake.experiments.user_study.guided_screen import _path_look_points, _touches_shown
from glfd_drake.experiments.user_study.habits import _snap, _Technique
from glfd_drake.experiments.user_study.hand_motion import _planned_motion
from glfd_drake.experiments.user_study.records import AttemptRecord


def _run_guided(study, participant, unguided_success_placement) -> list:
    """The participant's guided attempts (`AttemptRecord`s), up to the first success.

    Args:
        study: the `attempt._Study` (scene, map views, the screen, the attempt itself).
        participant: whose habits (`habits.Participant`); their random stream is (seed, index, 1).
        unguided_success_placement: (x, y) where they succeeded unguided, or None; the paper's protocol
            has them start at least 15 cm away from it.
    """
    rng = np.random.default_rng([study.seed, participant.index, 1])
    placement = study.draw_placement(rng, participant, avoid=unguided_success_placement)
    habit = _Technique(participant.work_angle_deg, participant.travel_angle_deg, participant.roll_deg)
    caution = participant.caution_voxels * study.voxel
    records = []
    for attempt in range(1, study.attempts + 1):
        placement, technique, moves, adjusted, red = _guided_search(study, rng, participant, placement, habit, caution)
        ok, reason, failing, outside, detail = study.attempt(rng, participant, placement, technique)
        records.append(
            AttemptRecord(
                "guided",
                participant.index,
                attempt,
                *placement,
                technique.work_angle_deg,
                technique.travel_angle_deg,
                ok,
                reason,
                failing,
                outside,
                moves,
                adjusted,
                red,
                detail,
            )
        )
        if ok:
            break
        caution += 0.25 * study.voxel
        habit = technique
    return records


def _guided_search(study, rng, participant, placement, habit, caution):
    """Adjusts the pitch, then moves the object, until the voxels along the motion look clear.

    Returns:
        (placement, technique, object moves, whether the technique differs from the habit, red looks
        left on the chosen motion: 0 when the person saw a clear path).
    """
    moves = 0
    technique = habit
    best = None
    while True:
        view, _, _ = study.maps.view(placement)
        tried = [technique] + [t for t in _pitch_variants(habit) if t != technique]
        for candidate in tried:
            red = study.screen.red_looks(rng, participant, view, placement, candidate, caution)
            if red == 0:
                return placement, candidate, moves, candidate != habit, 0
            if best is None or red < best[0]:
                best = (red, placement, candidate)
        if moves >= participant.patience:
            red, placement, technique = best
            return placement, technique, moves, technique != habit, red
        variants = _pitch_variants(habit)
        upright = min(variants, key=lambda t: (t.work_angle_deg, abs(t.travel_angle_deg)))
        options = list(dict.fromkeys([technique, habit, upright] + variants[:2]))
        placement, technique = _move_toward_clear(study, rng, participant, view, placement, options, caution)
        moves += 1


def _move_toward_clear(study, rng, participant, view, placement, techniques, caution):
    """Where the person puts the object next: the nearest spot where the screen shows a clear path.

    They scan the workbench on a grid (the larger of a voxel and 10 cm) for the object as it is and
    turned by a quarter or half turn, judge each spot by the red voxels on screen for that
    orientation (with their perception error and caution), and pick the fewest red looks, nearest
    first (a turn counts as 5 cm of effort, a 15-degree pitch change as 5 cm).
    """
    x, y, yaw = placement
    lower, upper = study.workbench.support_extent()
    step = max(study.voxel, 0.10)
    grid_x = np.arange(lower[0] + 0.5 * step, upper[0], step)
    grid_y = np.arange(lower[1] + 0.5 * step, upper[1], step)
    spots = np.array([(gx, gy) for gx in grid_x for gy in grid_y] + [(x, y)])
    best = None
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
        keep = [k for k, option in enumerate(options) if option != placement and study.valid(option)]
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
            if best is None or key[:3] < best[:3]:
                best = key
    if best is None:
        return placement, techniques[0]
    # They put the object on the spot they picked (to the study's 1 cm / 5 degree resolution), so
    # spots on the scan grid recur across people and their R* updates are computed once.
    return best[2], best[3]


def _pitch_variants(habit: _Technique) -> list:
    """The techniques a person tries instead of their habit, closest to it first."""
    return [dataclasses.replace(habit, work_angle_deg=w, travel_angle_deg=t) for w, t in _pitch_candidates(habit)]


def _pitch_candidates(habit: _Technique):
    """(work angle, travel angle) pairs a person tries, closest to their habit first."""
    options = set()
    for k in range(-4, 5):
        work = habit.work_angle_deg + 15.0 * k
        if 0.0 <= work <= 60.0:
            options.add((round(work, 6), round(habit.travel_angle_deg, 6)))
            options.add((round(work, 6), 0.0))
    options.discard((round(habit.work_angle_deg, 6), round(habit.travel_angle_deg, 6)))
    return sorted(
        options,
        key=lambda wt: (abs(wt[0] - habit.work_angle_deg) + 0.5 * abs(wt[1] - habit.travel_angle_deg), wt[0], wt[1]),
    )
