"""A simulated version of the paper's user study: the mock weld, with and without guidance.

The paper (Sec. V-B) had nine people place a weld object on the workbench and weld along one marked edge
with a hand-held tool tracked by VICON, three attempts each, first without the GUI, then with it; each
attempt was checked by reproducing it on a simulated UR5. This module replaces the people by seeded
synthetic demonstrators and runs the same pipeline on every attempt: tool poses at 100 Hz ->
`Demonstration` -> `CartesianDmp.fit` -> rollout -> `reproduce` on the map with the object added (R*
updated with `GhaMap.update_for_object`, the reproduction's collision checker holding the object too) ->
success, or the failure's reason.

The task: a box (default 0.3 x 0.15 x 0.1 m) whose marked seam is the top edge of its -y face
(`DEFAULT_SEAM`, object frame at the bottom-face centre as in `glfd guide --object`). The demonstrator
stands at the far end of the workbench (world +x, facing the robot), so "in front of me" means large x.

Behaviour model (all numbers drawn per participant from a `numpy.random.Generator` seeded with
(seed, participant index), so a participant does the same in any study size):

* *Placement* (`draw_participant`): a style -- "front" (p 0.5: in front of the demonstrator, x about 0.3 m
  from the far edge, sigma 6 cm in x, 10 cm in y), "middle" (p 0.25: the middle of the bench, sigma 8/12
  cm) or "anywhere" (p 0.25: uniform on the bench). The marked edge faces the demonstrator (p 0.6), runs
  across their view (p 0.2) or faces the robot (p 0.2); every placement adds 6 degrees of yaw noise.
  Placements that do not fit (off the bench, into the wall or the robot base: `Workbench`) are redrawn;
  a placement is snapped to 1 cm / 5 degrees (about how precisely a box is put down).
* *Tool habits*: work angle (tilt toward the object) 25-50 degrees (p 0.7) or an upright torch 0-15
  degrees (p 0.3); travel (push) angle N(10, 7) degrees; roll N(0, 20) degrees; right-handed people
  (p 0.85) weld from their left to their right.
* *Motion*: approach from 8 cm above the seam start (1.0-1.6 s, minimum jerk), a short dwell, the weld at
  2-6 cm/s with 0.3 s ramps, a dwell, a 6 cm retreat; the TCP 12-20 mm in front of the seam.
  Noise: slow hand wander (three sinusoids of 0.2-1 Hz, 1-4 mm rms per axis, 1-4 degrees in angle),
  physiological tremor (8-12 Hz, 1-3 mm, 0.3 degrees), and the tracker's white noise (0.5 mm, 0.1 degree)
  at 100 Hz.
* *Unguided learning*: after a failure, the person moves the object at random (p 0.7: a step of
  N(0, 12 cm) per axis, and a quarter turn with p 0.3; after an "unreachable" verdict, with p 0.8, 10-25 cm
  toward the robot instead, having seen it fall short) and/or picks a new work angle (p 0.5).
* *Guided*: the person sees exactly what the GUI shows (`glfd_drake.guidance.visible_voxels` on the map
  updated for the object where it stands). The screen shows the red voxels of the tool's orientation
  (the union of what the GUI shows with the tool at the approach start and along the seam); red
  "collision" voxels that the box itself fills (centre inside it or within half a voxel of it) they read
  as the box, not as a warning about the seam, which the torch meets from outside. Before welding they
  look along the planned motion, every half voxel, with a perception error of 3-10 mm: a look is "red"
  when it falls on a shown voxel (within half a voxel plus their caution of 0-1/4 voxel) or off the
  mapped task space (the GUI's status line). If anything is red they first adjust the tool pitch (work
  angle in 15-degree steps, travel angle to zero, closest to their habit first) and keep the first
  orientation that clears the path; if none does, they scan the bench (a grid of the larger of a voxel
  and 10 cm, the object as it is or turned by a quarter or half turn, holding the tool as now, as their
  habit, most upright, or one pitch step from the habit) for the spot whose path crosses the fewest red
  voxels on screen, nearest first (a turn counts as 5 cm, a pitch change of 15 degrees as 5 cm), put the
  object there (R* updates for it) and look again, up to their patience (3-6 moves); then they weld
  with the least red they saw. They start from their own placement habit; if they succeeded without
  guidance they must find another place (the paper's protocol: at least 15 cm away). After a failure
  they keep the orientation they used, add a quarter voxel of caution and search again from where the
  object is.

The tracker data are low-pass filtered at 5 Hz (zero phase, `Demonstration.smoothed`) before the CDMP
fit, as `glfd learn --smooth 5` would do. The verdict is the reproduction's
(`ReproductionReport.reproducible`) with ``require_inside_region=False``: what counts is what the UR5
would do (joint jumps, unreachable poses, collisions with the scene and the object, speed), not the map's
membership test, so both conditions are judged alike; samples outside R* are still counted per attempt.
An attempt's reason is the first of the failing samples' reasons in `reproduction.STATUS_PRIORITY`.

What the model shows beyond the paper: guided failures come from (a) running out of patience with red
still on the path, and (b) a clear screen that is wrong for the tool actually held -- a pitch adjusted
until the voxels clear can stop near the edge of the GUI's 25-degree orientation cone, where the class of
the nearest grid orientation does not hold for the tool (the paper's remark that poses must stay close
to the nominal orientations for the guidance to be unambiguous).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import time
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from glfd_drake.atomic_files import save_figure_atomically, write_text_atomically
from glfd_drake.errors import GlfdInputError
from glfd_drake.experiments.placement import (
    Seam, Workbench, inside_box, object_pose, seam_tool_axis_O, tool_rotation_for_axis)
from glfd_drake.gha.pose_class import PoseClass

DEFAULT_OBJECT_SIZE = (0.3, 0.15, 0.1)
#: The marked edge: the top edge of the box's -y face, in the object frame (bottom-face centre).
DEFAULT_SEAM = Seam((-0.15, -0.075, 0.1), (0.15, -0.075, 0.1))
CONDITIONS = ("unguided", "guided")
TRACKER_RATE_HZ = 100.0
_PLACEMENT_SNAP_M = 0.01
_PLACEMENT_SNAP_DEG = 5.0
_OBJECT_NAME = "weld_object"
# Offsets (m) of the object tried in turn when a collision query throws on an exact face contact.
_CONTACT_NUDGES = ((0.0, 0.0, 0.0), (0.0, 0.0, -1e-4), (3e-4, 2e-4, -1e-4), (-2e-4, 3e-4, -2e-4))


# ------------------------------------------------------------------------------------------------
# Participants


@dataclasses.dataclass(frozen=True)
class Participant:
    """One synthetic demonstrator's habits (see the module docstring for the distributions)."""

    index: int
    placement_style: str
    preferred_xy: tuple
    placement_sigma: tuple
    preferred_yaw_deg: float
    work_angle_deg: float
    travel_angle_deg: float
    roll_deg: float
    right_handed: bool
    speed: float
    standoff: float
    wander_m: float
    wander_rad: float
    tremor_m: float
    tremor_hz: float
    perception_sigma: float
    caution_voxels: float
    patience: int

    def to_dict(self) -> dict:
        data = dataclasses.asdict(self)
        data["placement_sigma"] = None if math.isinf(self.placement_sigma[0]) else list(self.placement_sigma)
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in data.items()}


def _seam_facing_yaw_deg(tool_axis_O) -> float:
    """Yaw that turns the seam's outward side normal toward world +x (the demonstrator)."""
    outward = -np.asarray(tool_axis_O, dtype=float)
    return float(-np.degrees(np.arctan2(outward[1], outward[0]))) if np.hypot(*outward[:2]) > 1e-9 else 0.0


def draw_participant(rng: np.random.Generator, index: int, workbench: Workbench, tool_axis_O) -> Participant:
    """Draws one participant's habits."""
    lower, upper = workbench.support_extent()
    style = rng.choice(["front", "middle", "anywhere"], p=[0.5, 0.25, 0.25])
    if style == "front":
        centre, sigma = (upper[0] - 0.30, 0.5 * (lower[1] + upper[1])), (0.06, 0.10)
    elif style == "middle":
        centre, sigma = (0.5 * (lower[0] + upper[0]), 0.5 * (lower[1] + upper[1])), (0.08, 0.12)
    else:
        centre, sigma = (0.5 * (lower[0] + upper[0]), 0.5 * (lower[1] + upper[1])), (np.inf, np.inf)
    facing = _seam_facing_yaw_deg(tool_axis_O)
    yaw = facing + rng.choice([0.0, 90.0, -180.0], p=[0.6, 0.2, 0.2])
    upright = rng.random() < 0.3
    return Participant(
        index=index, placement_style=str(style), preferred_xy=tuple(float(c) for c in centre),
        placement_sigma=tuple(float(s) for s in sigma), preferred_yaw_deg=float(yaw % 360.0),
        work_angle_deg=float(rng.uniform(0.0, 15.0) if upright else rng.uniform(25.0, 50.0)),
        travel_angle_deg=float(rng.normal(10.0, 7.0)), roll_deg=float(rng.normal(0.0, 20.0)),
        right_handed=bool(rng.random() < 0.85), speed=float(rng.uniform(0.02, 0.06)),
        standoff=float(rng.uniform(0.012, 0.020)), wander_m=float(rng.uniform(0.001, 0.004)),
        wander_rad=float(np.radians(rng.uniform(1.0, 4.0))), tremor_m=float(rng.uniform(0.001, 0.003)),
        tremor_hz=float(rng.uniform(8.0, 12.0)), perception_sigma=float(rng.uniform(0.003, 0.010)),
        caution_voxels=float(rng.uniform(0.0, 0.25)), patience=int(rng.integers(3, 7)))


# ------------------------------------------------------------------------------------------------
# Records


@dataclasses.dataclass
class AttemptRecord:
    """One attempt of one participant in one condition.

    Attributes:
        condition, participant, attempt: which attempt (attempts count from 1).
        x, y, yaw_deg: where the object stood (bottom-face centre, m; yaw about world z, degrees).
        work_angle_deg, travel_angle_deg: how the tool was held (see the module docstring).
        reproducible: the reproduction's verdict; reason: the failure's reason word, None on success.
        failing_samples: {reason: number of rollout samples failing for it} (outside_region included).
        outside_region_samples: rollout samples outside R* (not a failure by default).
        object_moves: guided only, how often the person moved the object before welding.
        orientation_adjusted: guided only, whether they held the tool differently from their habit.
        seam_red_looks: guided only, red looks left on the motion they went ahead with (0 = clear).
        detail: the colliding bodies of the first collision, when the reason is a collision.
    """

    condition: str
    participant: int
    attempt: int
    x: float
    y: float
    yaw_deg: float
    work_angle_deg: float
    travel_angle_deg: float
    reproducible: bool
    reason: str | None
    failing_samples: dict
    outside_region_samples: int
    object_moves: int = 0
    orientation_adjusted: bool = False
    seam_red_looks: int = 0
    detail: str | None = None

    def to_dict(self) -> dict:
        data = dataclasses.asdict(self)
        for key in ("x", "y", "yaw_deg", "work_angle_deg", "travel_angle_deg"):
            data[key] = round(float(data[key]), 6)
        return data


@dataclasses.dataclass
class ConditionResult:
    """Per condition: attempts needed per participant (1..N or "failed"), success rate, failure reasons."""

    name: str
    attempts: list
    success_rate: float
    failures: dict
    records: list

    def to_dict(self) -> dict:
        return {"success_rate": self.success_rate, "attempts": list(self.attempts),
                "failures": dict(sorted(self.failures.items())),
                "attempt_log": [record.to_dict() for record in self.records]}


@dataclasses.dataclass
class StudyResult:
    """The simulated study: both conditions, the participants, and where the outputs went."""

    participants: int
    seed: int
    conditions: dict
    participant_traits: list
    settings: dict
    seconds: float = 0.0
    files: dict = dataclasses.field(default_factory=dict)

    @property
    def guided(self) -> ConditionResult:
        return self.conditions["guided"]

    @property
    def unguided(self) -> ConditionResult:
        return self.conditions["unguided"]

    def to_dict(self) -> dict:
        """The study.json content (no timings, so the same seed gives identical JSON)."""
        data = {name: self.conditions[name].to_dict() for name in ("guided", "unguided")}
        data.update(participants=self.participants, seed=self.seed, settings=self.settings,
                    participant_traits=[p.to_dict() for p in self.participant_traits])
        return data

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, sort_keys=False, allow_nan=False)

    def summary_table(self) -> str:
        """A few lines: per condition success rate, attempts-needed counts and failure reasons."""
        attempts_allowed = self.settings["attempts"]
        header = (f"{'condition':<10} {'success':>8} " +
                  " ".join(f"{f'{k} att.':>7}" for k in range(1, attempts_allowed + 1)) +
                  f" {'failed':>7}  failure reasons (attempts)")
        lines = [header]
        for name in ("unguided", "guided"):
            result = self.conditions[name]
            counts = [sum(1 for a in result.attempts if a == k) for k in range(1, attempts_allowed + 1)]
            failed = sum(1 for a in result.attempts if a == "failed")
            reasons = ", ".join(f"{k} {v}" for k, v in sorted(result.failures.items())) or "-"
            lines.append(f"{name:<10} {100 * result.success_rate:7.0f}% " +
                         " ".join(f"{c:>7}" for c in counts) + f" {failed:>7}  {reasons}")
        return "\n".join(lines)

    def write(self, out_dir) -> dict:
        """Writes study.json and the plots into `out_dir` (atomically); returns {name: path}."""
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        files = {"json": write_text_atomically(out_dir / "study.json", self.to_json() + "\n")}
        files.update(_write_plots(self, out_dir))
        self.files = {k: str(v) for k, v in files.items()}
        return self.files


def _write_plots(study: StudyResult, out_dir: Path) -> dict:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = {"unguided": "#c0392b", "guided": "#2e86c1"}
    attempts_allowed = study.settings["attempts"]
    labels = [str(k) for k in range(1, attempts_allowed + 1)] + ["failed"]
    figure, axes = plt.subplots(figsize=(6, 3.6))
    width = 0.38
    for offset, name in zip((-0.5, 0.5), ("unguided", "guided")):
        result = study.conditions[name]
        counts = [sum(1 for a in result.attempts if str(a) == label) for label in labels]
        axes.bar(np.arange(len(labels)) + offset * width, counts, width, color=colours[name],
                 label=f"{name} ({100 * result.success_rate:.0f}% success)")
    axes.set_xticks(np.arange(len(labels)), [f"{label}" for label in labels])
    axes.set_xlabel("attempts needed to succeed")
    axes.set_ylabel("participants")
    axes.set_title(f"Simulated mock-weld study ({study.participants} participants, seed {study.seed})",
                   fontsize=11)
    axes.yaxis.get_major_locator().set_params(integer=True)
    axes.legend()
    figure.tight_layout()
    files = {"attempts_plot": save_figure_atomically(figure, out_dir / "study_attempts.png", dpi=120)}
    plt.close(figure)

    reasons = sorted(set().union(*(study.conditions[n].failures for n in CONDITIONS))) or ["none"]
    figure, axes = plt.subplots(figsize=(6, 3.6))
    for offset, name in zip((-0.5, 0.5), ("unguided", "guided")):
        failures = study.conditions[name].failures
        axes.barh(np.arange(len(reasons)) + offset * width, [failures.get(r, 0) for r in reasons], width,
                  color=colours[name], label=name)
    axes.set_yticks(np.arange(len(reasons)), [r.replace("_", " ") for r in reasons])
    axes.set_xlabel("failed attempts")
    axes.set_title("Why attempts failed (UR5 reproduction)", fontsize=11)
    axes.xaxis.get_major_locator().set_params(integer=True)
    axes.legend()
    figure.tight_layout()
    files["failures_plot"] = save_figure_atomically(figure, out_dir / "study_failures.png", dpi=120)
    plt.close(figure)
    return files


# ------------------------------------------------------------------------------------------------
# The map with the object, per placement


class _PlacedObjectMaps:
    """The map updated for the object at each placement, computed once per placement.

    Each distinct (snapped) placement goes through `GhaMap.update_for_object` once; the updated arrays
    are kept as a GhaMap of their own (enough for `nearest_mapped`, `reproduce` and the guidance filter)
    and the base map is restored with `remove_object`.
    """

    def __init__(self, gha_map, shape, surface_z):
        self._map = gha_map
        self._shape = shape
        self._surface_z = surface_z
        self._views = {}
        self.num_updates = 0
        self.update_seconds = 0.0

    def view(self, placement):
        """(map with the object at `placement`, X_WC the object's shape pose used, poses it removed)."""
        key = placement
        if key not in self._views:
            from pydrake.math import RigidTransform
            from glfd_drake.gha.region import GhaMap
            x, y, yaw_deg = placement
            for nudge in _CONTACT_NUDGES:
                # Drake's GJK (FCL) throws on some exact face contacts ("origin is outside of the
                # polytope by 6e-16"), e.g. a map pose's nozzle tip resting exactly on the box top when
                # the box height falls on the task-space grid. A box put down a fraction of a millimetre
                # off is the same placement to a person; try that.
                X_WC = RigidTransform(object_pose(x + nudge[0], y + nudge[1], math.radians(yaw_deg),
                                                  self._surface_z + nudge[2])) @ RigidTransform(
                    [0.0, 0.0, 0.5 * self._shape.height()])
                try:
                    update = self._map.update_for_object(self._shape, X_WC, name=_OBJECT_NAME)
                    break
                except RuntimeError:
                    # update_for_object does not undo its checker shape when a query throws: remove it
                    # here (private access; reported to the map's owner) so it cannot linger.
                    collision = getattr(self._map, "_collision", None)
                    if collision is not None:
                        collision.checker.RemoveAllAddedCollisionShapes(_OBJECT_NAME)
                    if nudge == _CONTACT_NUDGES[-1]:
                        raise
            try:
                m = self._map
                view = GhaMap(m.poses, m.configs.copy(), m.subspace.copy(), m.region.copy(),
                              m.pose_class.copy(), m.edges.copy(), m.metadata, scenario=m.scenario)
            finally:
                self._map.remove_object(_OBJECT_NAME)
            self.num_updates += 1
            self.update_seconds += update.seconds
            view.object_X_WO = object_pose(x, y, math.radians(yaw_deg), self._surface_z)
            self._views[key] = (view, X_WC, len(update.removed))
        return self._views[key]


def _snap(x, y, yaw_deg):
    return (round(round(x / _PLACEMENT_SNAP_M) * _PLACEMENT_SNAP_M, 6),
            round(round(y / _PLACEMENT_SNAP_M) * _PLACEMENT_SNAP_M, 6),
            float((round(yaw_deg / _PLACEMENT_SNAP_DEG) * _PLACEMENT_SNAP_DEG) % 360.0))


# ------------------------------------------------------------------------------------------------
# Planned motion and the demonstrator's hand


@dataclasses.dataclass(frozen=True)
class _Technique:
    work_angle_deg: float
    travel_angle_deg: float
    roll_deg: float


def _weld_geometry(placement, seam: Seam, tool_axis_O, right_handed: bool, surface_z: float):
    """World seam start/end (in the person's welding direction), travel direction, outward normals."""
    x, y, yaw_deg = placement
    X_WO = object_pose(x, y, math.radians(yaw_deg), surface_z)
    a = X_WO[:3, :3] @ seam.p_OS_start + X_WO[:3, 3]
    b = X_WO[:3, :3] @ seam.p_OS_end + X_WO[:3, 3]
    # The demonstrator faces -x; their right is +y. Right-handers weld toward their right.
    if (b[1] < a[1]) == right_handed:
        a, b = b, a
    travel = (b - a) / np.linalg.norm(b - a)
    outward = -(X_WO[:3, :3] @ tool_axis_O)
    side = outward - outward[2] * np.array([0.0, 0.0, 1.0])
    if np.linalg.norm(side) < 1e-9:
        side = np.cross([0.0, 0.0, 1.0], travel)
    side /= np.linalg.norm(side)
    return a, b, travel, side


def _tool_rotation(technique: _Technique, travel, side) -> np.ndarray:
    w = math.radians(technique.work_angle_deg)
    z = -(math.cos(w) * np.array([0.0, 0.0, 1.0]) + math.sin(w) * side)
    t = math.radians(technique.travel_angle_deg)
    z = math.cos(t) * z + math.sin(t) * travel
    R = tool_rotation_for_axis(z)
    return R @ Rotation.from_rotvec([0.0, 0.0, math.radians(technique.roll_deg)]).as_matrix()


def _minimum_jerk(u):
    u = np.clip(u, 0.0, 1.0)
    return u ** 3 * (10.0 - 15.0 * u + 6.0 * u ** 2)


def _planned_motion(placement, technique, participant, seam, tool_axis_O, surface_z, rng=None,
                    approach_height=0.08, retreat_height=0.06):
    """(t (N,), p (N,3), R (3,3)) the intended TCP motion at the tracker rate; t None for look paths."""
    a, b, travel, side = _weld_geometry(placement, seam, tool_axis_O, participant.right_handed, surface_z)
    R = _tool_rotation(technique, travel, side)
    z_T = R[:, 2]
    start, end = a - participant.standoff * z_T, b - participant.standoff * z_T
    up = np.array([0.0, 0.0, 1.0])
    length = float(np.linalg.norm(b - a))
    approach_time = 1.3 if rng is None else float(rng.uniform(1.0, 1.6))
    dwell = 0.3
    weld_time = length / participant.speed
    retreat_time = 0.8
    dt = 1.0 / TRACKER_RATE_HZ
    pieces = []
    t_approach = np.arange(0.0, approach_time, dt)
    pieces.append(start + approach_height * up * (1.0 - _minimum_jerk(t_approach / approach_time))[:, None])
    pieces.append(np.repeat(start[None], int(round(dwell / dt)), axis=0))
    t_weld = np.arange(0.0, weld_time, dt)
    ramp = 0.3
    speed_profile = np.clip(np.minimum(t_weld, weld_time - t_weld) / ramp, 0.0, 1.0)
    speed_profile = 0.5 - 0.5 * np.cos(np.pi * speed_profile)
    s = np.cumsum(speed_profile)
    s = (s - s[0]) / max(s[-1] - s[0], 1e-12)
    pieces.append(start + (end - start) * s[:, None])
    pieces.append(np.repeat(end[None], int(round(dwell / dt)), axis=0))
    t_retreat = np.arange(dt, retreat_time + 0.5 * dt, dt)
    pieces.append(end + retreat_height * up * _minimum_jerk(t_retreat / retreat_time)[:, None])
    p = np.concatenate(pieces)
    return np.arange(len(p)) * dt, p, R


def _path_look_points(p, spacing):
    """Points along a polyline, about `spacing` apart (the places a person checks before welding)."""
    steps = np.linalg.norm(np.diff(p, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(steps)])
    targets = np.linspace(0.0, arc[-1], max(2, int(math.ceil(arc[-1] / spacing)) + 1))
    index = np.clip(np.searchsorted(arc, targets), 0, len(p) - 1)
    return p[index]


def _sinusoid_sum(rng, t, rms, frequencies=(0.2, 1.0), components=3, dims=3):
    f = rng.uniform(*frequencies, size=(components, dims))
    phase = rng.uniform(0.0, 2 * np.pi, size=(components, dims))
    signal = np.sin(2 * np.pi * f[None] * t[:, None, None] + phase[None]).sum(axis=1)
    return signal * (rms / math.sqrt(components / 2.0))


def _demonstrate(rng, t, p, R, participant: Participant):
    """The tracked demonstration: the intended motion plus wander, tremor and tracker noise."""
    from glfd_drake.demo import Demonstration

    n = len(t)
    wander = _sinusoid_sum(rng, t, participant.wander_m)
    tremor_phase = rng.uniform(0, 2 * np.pi, size=3)
    modulation = 1.0 + 0.3 * np.sin(2 * np.pi * 0.3 * t + rng.uniform(0, 2 * np.pi))
    tremor = participant.tremor_m * modulation[:, None] * np.sin(
        2 * np.pi * participant.tremor_hz * t[:, None] + tremor_phase[None])
    noisy_p = p + wander + tremor + rng.normal(0.0, 0.0005, size=(n, 3))
    angle_noise = (_sinusoid_sum(rng, t, participant.wander_rad) +
                   np.radians(0.3) * np.sin(2 * np.pi * participant.tremor_hz * t[:, None] +
                                            rng.uniform(0, 2 * np.pi, size=3)[None]) +
                   rng.normal(0.0, np.radians(0.1), size=(n, 3)))
    rotations = Rotation.from_matrix(R) * Rotation.from_rotvec(angle_noise)
    return Demonstration(t, noisy_p, rotations.as_quat(scalar_first=True))


# ------------------------------------------------------------------------------------------------
# The study


class _Study:
    def __init__(self, gha_map, shape, seam, attempts, kernels, require_inside_region, reproduction_dt,
                 seed=0, smoothing_hz=5.0):
        from glfd_drake.guidance import position_ids
        from glfd_drake.reproduction import ReproductionRobot, ReproductionThresholds
        from glfd_drake.scenario import make_collision_checker

        self.map = gha_map
        self.scenario = gha_map.scenario
        self.shape = shape
        self.size = np.array([shape.width(), shape.depth(), shape.height()])
        self.seam = seam
        self.tool_axis_O = seam_tool_axis_O(shape, seam)
        self.attempts = attempts
        self.kernels = kernels
        self.reproduction_dt = float(reproduction_dt)
        self.seed = int(seed)
        self.smoothing_hz = float(smoothing_hz)
        self.workbench = Workbench.from_scenario(self.scenario)
        self.maps = _PlacedObjectMaps(gha_map, shape, self.workbench.surface_z)
        self.checker = make_collision_checker(self.scenario)
        self.robot = ReproductionRobot.from_scenario(self.scenario, collision_checker=self.checker)
        self.thresholds = ReproductionThresholds(require_inside_region=require_inside_region)
        self.voxel = gha_map.grid_resolution
        self.position_ids = position_ids(gha_map.positions, self.voxel)
        self.bounds = (gha_map.positions.min(axis=0) - 0.5 * self.voxel,
                       gha_map.positions.max(axis=0) + 0.5 * self.voxel)
        self._shown = {}

    # -- placements
    def valid(self, placement) -> bool:
        x, y, yaw_deg = placement
        return bool(self.workbench.placement_valid(self.size, [x], [y], [math.radians(yaw_deg)])[0])

    def draw_placement(self, rng, participant, avoid=None):
        lower, upper = self.workbench.support_extent()
        for _ in range(1000):
            if math.isinf(participant.placement_sigma[0]):
                x, y = rng.uniform(lower, upper)
            else:
                x, y = rng.normal(participant.preferred_xy, participant.placement_sigma)
            yaw = participant.preferred_yaw_deg + rng.normal(0.0, 6.0)
            placement = _snap(x, y, yaw)
            if avoid is not None and math.hypot(placement[0] - avoid[0], placement[1] - avoid[1]) < 0.15:
                continue
            if self.valid(placement):
                return placement
        raise GlfdInputError("could not place the weld object on the workbench in 1000 tries; is it "
                             "larger than the free table?")

    def perturb_placement(self, rng, placement, reason):
        x, y, yaw = placement
        for _ in range(1000):
            if reason == "unreachable" and rng.random() < 0.8:
                toward = -np.array([x, y]) / max(math.hypot(x, y), 1e-9)
                nx, ny = np.array([x, y]) + rng.uniform(0.10, 0.25) * toward
            else:
                nx, ny = rng.normal([x, y], 0.12)
            nyaw = yaw + (rng.choice([-90.0, 90.0]) if rng.random() < 0.3 else 0.0) + rng.normal(0.0, 6.0)
            candidate = _snap(nx, ny, nyaw)
            if self.valid(candidate):
                return candidate
        return placement

    # -- an attempt
    def attempt(self, rng, participant, placement, technique):
        from glfd_drake.cdmp import CartesianDmp
        from glfd_drake.reproduction import primary_status, reproduce

        view, X_WC, _ = self.maps.view(placement)
        t, p, R = _planned_motion(placement, technique, participant, self.seam, self.tool_axis_O,
                                  self.workbench.surface_z, rng)
        demo = _demonstrate(rng, t, p, R, participant)
        # Zero-phase low-pass of the tracker data first (what `glfd learn --smooth` does): fitted raw,
        # the DMP takes its start velocity from the first, noisy samples and swerves by centimetres.
        model = CartesianDmp(self.kernels).fit(demo.smoothed(cutoff_hz=self.smoothing_hz))
        rollout = model.rollout(dt=self.reproduction_dt)
        self.checker.AddCollisionShapeToFrame(_OBJECT_NAME, self.checker.plant().world_frame(), self.shape, X_WC)
        try:
            _, report = reproduce(view, rollout, robot=self.robot, thresholds=self.thresholds)
        finally:
            self.checker.RemoveAllAddedCollisionShapes(_OBJECT_NAME)
        failing = {}
        for failure in report.failures:
            failing.setdefault(failure.reason, set()).add(failure.index)
        counting = {r for r in failing if self.thresholds.require_inside_region or r != "outside_region"}
        reason = None if report.reproducible else primary_status(counting).reason
        detail = next((f.detail for f in report.failures if f.reason == reason and f.detail), None)
        return report.reproducible, reason, {k: len(v) for k, v in sorted(failing.items())}, len(
            failing.get("outside_region", ())), detail

    # -- what a guided person sees
    def shown_voxels(self, view, placement, technique, participant):
        """Centres of the red voxels on screen while the tool is held along the planned motion.

        The union of `visible_voxels` at the approach start, the seam's ends and quarter points (the GUI
        shows the whole layer of the tool's orientation, minus the column above the tool). An empty
        (0, 3) array with ``off_map`` True when the GUI's status says "outside the mapped task space" at
        a key point inside the task-space box: no map orientation is close to the tool's.
        """
        from glfd_drake.guidance import NO_VOXEL, visible_voxels

        key = (id(view), placement, technique)
        if key not in self._shown:
            _, p, R = _planned_motion(placement, technique, participant, self.seam, self.tool_axis_O,
                                      self.workbench.surface_z)
            X = np.eye(4)
            X[:3, :3] = R
            shown, off_map = [], False
            for point in p[[0, len(p) // 4, len(p) // 2, (3 * len(p)) // 4, -1]]:
                X[:3, 3] = point
                voxels = visible_voxels(X, view.poses, view.pose_class, voxel_size=self.voxel,
                                        pose_position_ids=self.position_ids)
                # Collision voxels the box itself fills (centre inside it or within half a voxel) are
                # the box, not the seam: the torch meets the seam from outside. People read them so.
                own = (voxels.classes == PoseClass.COLLISION) & inside_box(
                    voxels.positions, self.size, view.object_X_WO, 0.5 * self.voxel)
                shown.append(voxels.positions[~own])
                inside_box_of_map = np.all((point >= self.bounds[0]) & (point <= self.bounds[1]))
                off_map |= bool(inside_box_of_map and voxels.tool_class == NO_VOXEL)
            self._shown[key] = (np.unique(np.concatenate(shown), axis=0), off_map)
        return self._shown[key]

    def red_looks(self, rng, participant, view, placement, technique, caution, shown=None) -> int:
        """How many of the person's looks along the planned motion land on red (or off the map)."""
        _, p, _ = _planned_motion(placement, technique, participant, self.seam, self.tool_axis_O,
                                  self.workbench.surface_z)
        looks = _path_look_points(p, 0.5 * self.voxel)
        looks = looks + rng.normal(0.0, participant.perception_sigma, size=looks.shape)
        shown, off_map = self.shown_voxels(view, placement, technique, participant) if shown is None else shown
        if off_map:
            return len(looks)
        # The status line says "outside the mapped task space" beyond the outer voxels.
        red = np.any((looks < self.bounds[0]) | (looks > self.bounds[1]), axis=1)
        red |= _touches_shown(looks, shown, 0.5 * self.voxel + caution)
        return int(red.sum())

    def guided_search(self, rng, participant, placement, habit, caution):
        """Adjusts the pitch, then moves the object, until the voxels along the motion look clear.

        Returns:
            (placement, technique, object moves, whether the technique differs from the habit, red looks
            left on the chosen motion: 0 when the person saw a clear path).
        """
        moves = 0
        technique = habit
        best = None
        while True:
            view, _, _ = self.maps.view(placement)
            tried = [technique] + [t for t in _pitch_variants(habit) if t != technique]
            for candidate in tried:
                red = self.red_looks(rng, participant, view, placement, candidate, caution)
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
            placement, technique = self._move_toward_clear(rng, participant, view, placement, options, caution)
            moves += 1

    def _move_toward_clear(self, rng, participant, view, placement, techniques, caution):
        """Where the person puts the object next: the nearest spot where the screen shows a clear path.

        They scan the workbench on a grid (the larger of a voxel and 10 cm) for the object as it is and
        turned by a quarter or half turn, judge each spot by the red voxels on screen for that
        orientation (with their perception error and caution), and pick the fewest red looks, nearest
        first (a turn counts as 5 cm of effort, a 15-degree pitch change as 5 cm).
        """
        x, y, yaw = placement
        lower, upper = self.workbench.support_extent()
        step = max(self.voxel, 0.10)
        grid_x = np.arange(lower[0] + 0.5 * step, upper[0], step)
        grid_y = np.arange(lower[1] + 0.5 * step, upper[1], step)
        spots = np.array([(gx, gy) for gx in grid_x for gy in grid_y] + [(x, y)])
        best = None
        for technique, turn in ((t, turn) for t in techniques for turn in (0.0, 90.0, -90.0, 180.0)):
            pitch_change = abs(technique.work_angle_deg - techniques[0].work_angle_deg) / 300.0
            here = _snap(x, y, yaw + turn)
            shown, off_map = self.shown_voxels(view, here, technique, participant)
            if off_map:
                continue
            _, p, _ = _planned_motion(here, technique, participant, self.seam, self.tool_axis_O,
                                      self.workbench.surface_z)
            looks = _path_look_points(p, 0.5 * self.voxel)
            options = [_snap(gx, gy, yaw + turn) for gx, gy in spots]
            keep = [k for k, option in enumerate(options) if option != placement and self.valid(option)]
            if not keep:
                continue
            offsets = np.zeros((len(keep), 1, 3))
            offsets[:, 0, :2] = np.array([options[k][:2] for k in keep]) - np.array(here[:2])
            seen = looks[None] + offsets + rng.normal(0.0, participant.perception_sigma,
                                                      size=(len(keep),) + looks.shape)
            red = np.any((seen < self.bounds[0]) | (seen > self.bounds[1]), axis=2)
            red |= _touches_shown(seen, shown, 0.5 * self.voxel + caution)
            red_counts = red.sum(axis=1)
            effort = np.hypot(offsets[:, 0, 0] - (x - here[0]), offsets[:, 0, 1] - (y - here[1])) + (
                0.05 if turn else 0.0) + pitch_change
            for k, count, cost in zip(keep, red_counts, effort):
                key = (int(count), float(cost), options[k], technique)
                if best is None or key[:3] < best[:3]:
                    best = key
        if best is None:
            return placement, techniques[0]
        # They put the object on the spot they picked (to the study's 1 cm / 5 degree resolution), so
        # spots on the scan grid recur across people and their R* updates are computed once.
        return best[2], best[3]

    # -- conditions
    def run_unguided(self, participant):
        rng = np.random.default_rng([self.seed, participant.index, 0])
        placement = self.draw_placement(rng, participant)
        technique = _Technique(participant.work_angle_deg, participant.travel_angle_deg, participant.roll_deg)
        records = []
        for attempt in range(1, self.attempts + 1):
            ok, reason, failing, outside, detail = self.attempt(rng, participant, placement, technique)
            records.append(AttemptRecord("unguided", participant.index, attempt, *placement,
                                         technique.work_angle_deg, technique.travel_angle_deg, ok, reason,
                                         failing, outside, detail=detail))
            if ok:
                break
            move = rng.random() < 0.7
            turn = rng.random() < 0.5
            if not move and not turn:
                move = True
            if move:
                placement = self.perturb_placement(rng, placement, reason)
            if turn:
                technique = dataclasses.replace(technique, work_angle_deg=float(rng.uniform(0.0, 50.0)))
        return records

    def run_guided(self, participant, unguided_success_placement):
        rng = np.random.default_rng([self.seed, participant.index, 1])
        placement = self.draw_placement(rng, participant, avoid=unguided_success_placement)
        habit = _Technique(participant.work_angle_deg, participant.travel_angle_deg, participant.roll_deg)
        caution = participant.caution_voxels * self.voxel
        records = []
        for attempt in range(1, self.attempts + 1):
            placement, technique, moves, adjusted, red = self.guided_search(rng, participant, placement,
                                                                            habit, caution)
            ok, reason, failing, outside, detail = self.attempt(rng, participant, placement, technique)
            records.append(AttemptRecord("guided", participant.index, attempt, *placement,
                                         technique.work_angle_deg, technique.travel_angle_deg, ok, reason,
                                         failing, outside, moves, adjusted, red, detail))
            if ok:
                break
            caution += 0.25 * self.voxel
            habit = technique
        return records


def _touches_shown(points, shown, reach):
    """(...,) whether each point (..., 3) lies within `reach` (L-infinity) of a shown voxel centre."""
    points = np.asarray(points)
    if not len(shown):
        return np.zeros(points.shape[:-1], dtype=bool)
    distance, _ = cKDTree(shown).query(points.reshape(-1, 3), p=np.inf, distance_upper_bound=reach + 1e-9)
    return (distance <= reach + 1e-9).reshape(points.shape[:-1])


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
    return sorted(options, key=lambda wt: (abs(wt[0] - habit.work_angle_deg) + 0.5 * abs(wt[1] - habit.travel_angle_deg),
                                           wt[0], wt[1]))


def _summarise(name, records_by_participant, attempts) -> ConditionResult:
    needed, failures, records = [], {}, []
    for participant_records in records_by_participant:
        records.extend(participant_records)
        success = next((r.attempt for r in participant_records if r.reproducible), None)
        needed.append(success if success is not None else "failed")
        for record in participant_records:
            if not record.reproducible:
                failures[record.reason] = failures.get(record.reason, 0) + 1
    success_rate = sum(1 for a in needed if a != "failed") / max(len(needed), 1)
    return ConditionResult(name, needed, float(success_rate), failures, records)


def _resolve_map(gha_map_or_scenario, progress):
    from glfd_drake.gha.region import GhaMap
    if isinstance(gha_map_or_scenario, GhaMap):
        return gha_map_or_scenario
    if isinstance(gha_map_or_scenario, (str, os.PathLike)) and str(gha_map_or_scenario).endswith(".npz"):
        return GhaMap.load(gha_map_or_scenario)
    return GhaMap.build(gha_map_or_scenario, progress=progress)


def run_user_study(gha_map_or_scenario, participants: int = 9, seed: int = 0, out_dir=None, *,
                   attempts: int = 3, object_size=DEFAULT_OBJECT_SIZE, seam: Seam = DEFAULT_SEAM,
                   kernels: int = 50, require_inside_region: bool = False,
                   reproduction_dt: float = 0.02, smoothing_hz: float = 5.0,
                   progress: bool = False) -> StudyResult:
    """Runs the simulated mock-weld study, unguided then guided, for `participants` synthetic people.

    Args:
        gha_map_or_scenario: a `GhaMap` (with its scenario), a map .npz path, or a Scenario / scenario
            YAML path / None (the default scene) whose map is built first.
        participants: number of synthetic participants.
        seed: seed of everything random (participant i draws from Generator((seed, i, condition))).
        out_dir: when given, study.json and the plots are written there.
        attempts: attempts per condition.
        object_size: the box (LX, LY, LZ), m.
        seam: the marked edge in the object frame.
        kernels: CDMP kernels per channel.
        require_inside_region: count samples outside R* as failures (default False: judge the motion).
        reproduction_dt: sample period (s) of the CDMP rollout that is reproduced (50 Hz: a weld moves
            at most 6 cm/s, so samples stay about 1 mm apart).
        smoothing_hz: cutoff of the zero-phase low-pass applied to the tracker data before the CDMP fit
            (removes tremor and tracker noise, keeps the hand's motion).
        progress: print a line per participant.

    Returns:
        The `StudyResult` (its `files` name what was written).
    """
    from pydrake.geometry import Box

    if participants < 1:
        raise GlfdInputError(f"--participants must be at least 1, got {participants}")
    if attempts < 1:
        raise GlfdInputError(f"attempts must be at least 1, got {attempts}")
    start = time.perf_counter()
    gha_map = _resolve_map(gha_map_or_scenario, progress)
    if gha_map.scenario is None:
        raise GlfdInputError("the user study needs the map's scenario (load the map with its scenario)")
    shape = Box(*[float(v) for v in object_size])
    study = _Study(gha_map, shape, seam, attempts, kernels, require_inside_region, reproduction_dt, seed,
                   smoothing_hz)
    people, unguided, guided = [], [], []
    for index in range(participants):
        participant = draw_participant(np.random.default_rng([int(seed), index]), index, study.workbench,
                                       study.tool_axis_O)
        people.append(participant)
        unguided_records = study.run_unguided(participant)
        success = next((r for r in unguided_records if r.reproducible), None)
        guided_records = study.run_guided(participant, None if success is None else (success.x, success.y))
        unguided.append(unguided_records)
        guided.append(guided_records)
        if progress:
            print(f"participant {index}: unguided {[r.reason or 'ok' for r in unguided_records]}, guided "
                  f"{[r.reason or 'ok' for r in guided_records]} ({time.perf_counter() - start:.1f} s, "
                  f"{study.maps.num_updates} object updates)", flush=True)
    settings = dict(attempts=attempts, object_size=[float(v) for v in object_size],
                    seam=[seam.p_OS_start.tolist(), seam.p_OS_end.tolist()], kernels=kernels,
                    reproduction_dt=float(reproduction_dt), smoothing_hz=float(smoothing_hz),
                    require_inside_region=require_inside_region, tracker_rate_hz=TRACKER_RATE_HZ,
                    map_scenario=gha_map.metadata.get("scenario_path"),
                    map_scenario_hash=gha_map.metadata.get("scenario_hash"),
                    map_grid_resolution=gha_map.grid_resolution, map_poses=int(gha_map.num_poses))
    result = StudyResult(participants=participants, seed=int(seed),
                         conditions={"unguided": _summarise("unguided", unguided, attempts),
                                     "guided": _summarise("guided", guided, attempts)},
                         participant_traits=people, settings=settings)
    result.object_updates = study.maps.num_updates
    result.object_update_seconds = study.maps.update_seconds
    if out_dir is not None:
        result.write(out_dir)
    result.seconds = time.perf_counter() - start
    return result
