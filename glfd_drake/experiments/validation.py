"""The paper's validation experiment: around the wall with the tool down (fails) and pitched back (works).

Setting (paper, Sec. V-A): the Sawyer is moved kinaesthetically around the wall obstacle on the workbench;
the UR5 is the target robot. Here the Sawyer's motion is made by Drake IK (`sawyer_demonstration`) so that
its tool follows one path -- from in front of the wall, over it, and down to just behind it near the
table -- twice:

(a) with the tool normal to the workbench (pointing down) throughout. The guidance shows the voxels behind
    the wall red for that orientation and the path ends inside one; reproduction on the UR5 fails with a
    `large_configuration_change`: the wrist that reaches behind the wall from the natural branch would
    hit the wall, so the arm must flip its wrist;
(b) with the tool pitched back as it goes over the wall (its axis tilted 45 degrees toward the robot, the
    map's `-x` tilt, from the wall's top on). The GUI's verdict (the tool's exact status and the live preview) stays
    green and the UR5 reproduces the motion; the voxels it brushes are reported (`effect_checks`).

The wall is the body the scene names (``validation: {wall: ...}``, default ``wall``), a box in any pose:
its normal is its thinnest axis, laid horizontal and pointing away from the robot (`wall_box`). The path
is defined relative to the wall's faces, bottom and top as read from the scenario's plant; the tool
orientations are the map's own where the tool is down or fully pitched back (about the horizontal axis
along the wall, toward the robot). When the scene's task space lacks one of them, `validation_scenario`
adds it (an extra tilt azimuth, and the tilt angle or the down axis if needed) and the validation runs on
a map of that task space. The start and end are chosen so that the tool-down motion needs a wrist flip
for any reproduction (the ladder-graph optimum too), not only for the map-following one. `run_validation`
checks the effect and raises `ValidationEffectError` when the scene (wall, map parameters) does not show
it.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from pathlib import Path

import numpy as np

from glfd_drake.errors import GlfdInputError
from glfd_drake.gha.pose_class import PoseClass

#: Duration of each demonstration (s) and the rate the Sawyer's joints are sampled at (Hz). At 6 s the
#: UR5's fastest joint in (b) moves at about 0.7 of its speed limit.
DEMONSTRATION_DURATION_S = 6.0
DEMONSTRATION_RATE_HZ = 50.0
#: Tilt of the "pitched back" tool: 45 degrees toward the robot (the map's tilt toward -x).
PITCH_BACK_DEG = 45.0

#: The path of the tool centre point relative to the wall, as (dx, z reference, dz): dx along the wall's
#: normal measured from its near face (dx < 0, the robot's side) or its far face (dx > 0), dx = 0 over its
#: centre plane; z = dz above the wall's bottom, the table ("table"), or above its top ("top"). It starts 9 cm
#: in front of the wall and 5 cm over the table, rises, passes 7 cm over the wall and ends 9 cm behind it,
#: 5 cm over the table (on the default 2 cm wall: 10 cm either side of its centre plane).
#:
#: Both ends are chosen so that the UR5 must hold a different wrist at each with the tool down: at the start
#: the flipped wrist (wrist 1 on the wall's side of the tool) would lie on the wall's top, at the end the
#: natural wrist (wrist 1 on the robot's side) would; so with the tool down no joint trajectory -- not even the
#: ladder-graph optimum -- avoids a large configuration change, while pitched back the natural wrist stays
#: clear of the wall behind it.
PATH_WAYPOINTS = (
    (-0.09, "table", 0.05),
    (-0.09, "table", 0.18),
    (-0.05, "top", 0.03),
    (0.00, "top", 0.07),
    (0.04, "top", 0.01),
    (0.07, "top", -0.08),
    (0.09, "table", 0.12),
    (0.09, "table", 0.05),
)
#: The path crosses the wall where it is nearest the robot's base (the foot of the perpendicular from the base
#: onto the wall's centre line: the wall's centre when it faces the robot), but at least this far (m) from
#: either end of the wall, so that going around an end is never shorter than going over.
PATH_END_MARGIN = 0.10
#: In (b) the tool pitches back between these two waypoints (smoothly, by arc length), once the TCP is over
#: the wall's top: pitched earlier, the tool would reach over the wall's top edge while the TCP is in front.
PITCH_RAMP_WAYPOINTS = (2, 4)

WRIST_JOINTS = (3, 4, 5)


class ValidationEffectError(RuntimeError):
    """The scene does not show the validation effect ((a) fails for a large change, (b) reproduces)."""


# ----------------------------------------------------------------------------------------------------
# The scene: the wall, the path, the orientations


@dataclasses.dataclass(frozen=True)
class WallBox:
    """The wall obstacle as an upright box: bottom-centre position, size (thickness along its normal, width
    along the wall, height), and yaw (the direction of its normal, away from the robot). A wall that is not
    upright is described by its bounds in that frame."""

    p_W_bottom: np.ndarray
    size: np.ndarray
    yaw: float
    crossing_offset: float = 0.0

    @property
    def along(self) -> np.ndarray:
        """(3,) the horizontal unit vector along the wall (normal turned +90 degrees about z)."""
        return np.array([-math.sin(self.yaw), math.cos(self.yaw), 0.0])

    @property
    def p_W_crossing(self) -> np.ndarray:
        """(3,) where the path crosses the wall, on its centre plane at its bottom."""
        return self.p_W_bottom + self.crossing_offset * self.along

    @property
    def top(self) -> float:
        return float(self.p_W_bottom[2] + self.size[2])

    def behind(self, positions, margin: float = 0.0) -> np.ndarray:
        """(N,) bool: positions on the far side of the wall (away from the robot), within its width."""
        positions = np.atleast_2d(positions)
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        local = positions[:, :2] - self.p_W_bottom[:2]
        along = local @ np.array([c, s])
        across = local @ np.array([-s, c])
        return (along > 0.5 * self.size[0] + margin) & (np.abs(across) <= 0.5 * self.size[1])


def _named_body(plant, name: str, where: str):
    """The body `name` names: "model::body", a body name unique in the plant, or a model with one body."""
    from pydrake.multibody.tree import ModelInstanceIndex

    if "::" in name:
        model, body = name.rsplit("::", 1)
        if plant.HasModelInstanceNamed(model) and plant.HasBodyNamed(body, plant.GetModelInstanceByName(model)):
            return plant.GetBodyByName(body, plant.GetModelInstanceByName(model))
        raise GlfdInputError(f"{where}: scenario.validation.wall '{name}' is not a body of the plant")
    instances = [ModelInstanceIndex(i) for i in range(plant.num_model_instances())]
    bodies = [plant.GetBodyByName(name, i) for i in instances if plant.HasBodyNamed(name, i)]
    if len(bodies) == 1:
        return bodies[0]
    if len(bodies) > 1:
        raise GlfdInputError(f"{where}: scenario.validation.wall '{name}' names several bodies; write 'model::body'")
    if plant.HasModelInstanceNamed(name) and len(plant.GetBodyIndices(plant.GetModelInstanceByName(name))) == 1:
        return plant.get_body(plant.GetBodyIndices(plant.GetModelInstanceByName(name))[0])
    raise GlfdInputError(
        f"{where}: the validation needs the wall it goes around: scenario.validation.wall '{name}' is not a "
        "body (or single-body model) of the scene"
    )


def wall_box(scenario, body_name: str | None = None) -> WallBox:
    """Reads the wall (``scenario.validation.wall``, or `body_name`) from the scenario's plant.

    The wall's normal is its thinnest box axis, laid horizontal and turned away from the robot's base; its
    thickness and width are its extents along that normal and along the wall, its bottom and top the lowest
    and highest corners; the path crosses it nearest the robot (`PATH_END_MARGIN`).

    Raises:
        GlfdInputError: when the body is missing, has no single box collision geometry, or lies flat.
    """
    from pydrake.geometry import Box

    from glfd_drake.fixed_geometry import OrientedBox
    from glfd_drake.scenario import make_robot_diagram

    where = scenario.path if scenario.path is not None else "<scenario>"
    name = body_name or scenario.validation.wall
    robot_diagram = make_robot_diagram(scenario)
    plant = robot_diagram.plant()
    inspector = robot_diagram.scene_graph().model_inspector()
    body = _named_body(plant, name, where)
    geometries = plant.GetCollisionGeometriesForBody(body)
    shapes = [inspector.GetShape(geometry) for geometry in geometries]
    if len(shapes) != 1 or not isinstance(shapes[0], Box):
        raise GlfdInputError(f"{where}: the wall '{name}' must have one box collision geometry")
    context = plant.CreateDefaultContext()
    X_WG = plant.EvalBodyPoseInWorld(context, body) @ inspector.GetPoseInFrame(geometries[0])
    size = np.array([shapes[0].width(), shapes[0].depth(), shapes[0].height()])  # Box: x, y, z
    box = OrientedBox(name, "", X_WG.GetAsMatrix4(), 0.5 * size)
    thin_axis = box.axes[:, int(np.argmin(size))]
    horizontal = np.array([thin_axis[0], thin_axis[1], 0.0])
    if np.linalg.norm(horizontal) < math.sin(math.radians(30.0)):
        raise GlfdInputError(f"{where}: the wall '{name}' lies flat (its thinnest side faces up); it is not a wall")
    normal = horizontal / np.linalg.norm(horizontal)
    p_W_base = plant.GetFrameByName("base_link", robot_diagram.robot_model_instance).CalcPoseInWorld(context)
    if normal[:2] @ (box.centre[:2] - p_W_base.translation()[:2]) < 0.0:
        normal = -normal
    corners = box.corners() - box.centre
    along = np.array([-normal[1], normal[0], 0.0])
    thickness, width = (float(np.ptp(corners @ direction)) for direction in (normal, along))
    bottom, top = float(box.corners()[:, 2].min()), float(box.corners()[:, 2].max())
    limit = max(0.0, 0.5 * width - PATH_END_MARGIN)
    nearest = float((p_W_base.translation()[:2] - box.centre[:2]) @ along[:2])
    return WallBox(
        p_W_bottom=np.array([box.centre[0], box.centre[1], bottom]),
        size=np.array([thickness, width, top - bottom]),
        yaw=float(math.atan2(normal[1], normal[0])),
        crossing_offset=float(np.clip(nearest, -limit, limit)),
    )


def validation_path(wall: WallBox, duration: float = DEMONSTRATION_DURATION_S, rate_hz: float = DEMONSTRATION_RATE_HZ):
    """The TCP path around the wall: a C2 spline through `PATH_WAYPOINTS` timed with a minimum-jerk
    profile (at rest at both ends, as a hand moving the arm would be), and the pitch-back schedule.

    Returns:
        (t (N,), p_WT (N,3), pitch_fraction (N,) in [0, 1]: 0 = tool down, 1 = fully pitched back).
    """
    from scipy.interpolate import CubicSpline

    normal = np.array([math.cos(wall.yaw), math.sin(wall.yaw), 0.0])
    waypoints = []
    for dx, reference, dz in PATH_WAYPOINTS:
        z = (wall.p_W_bottom[2] if reference == "table" else wall.top) + dz
        point = wall.p_W_crossing + (math.copysign(0.5 * wall.size[0], dx) + dx if dx else 0.0) * normal
        waypoints.append([point[0], point[1], z])
    waypoints = np.array(waypoints)
    arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(waypoints, axis=0), axis=1))]
    spline = CubicSpline(arc, waypoints, bc_type="clamped")
    num_samples = int(round(duration * rate_hz)) + 1
    t = np.linspace(0.0, duration, num_samples)
    tau = t / duration
    s = arc[-1] * (10 * tau**3 - 15 * tau**4 + 6 * tau**5)
    first, last = (arc[index] for index in PITCH_RAMP_WAYPOINTS)
    u = np.clip((s - first) / (last - first), 0.0, 1.0)
    return t, spline(s), u * u * (3.0 - 2.0 * u)


def task_space_orientation(gha_map, axis, what: str = "") -> np.ndarray:
    """(3,3) the map's task-space orientation whose tool axis is nearest `axis` (must be within 1 deg)."""
    axes = gha_map.tool_axes
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    best = int(np.argmax(axes @ axis))
    if axes[best] @ axis < math.cos(math.radians(1.0)):
        raise GlfdInputError(
            f"the map's task space has no tool orientation with axis {np.round(axis, 3).tolist()}{what}; "
            "`glfd validate` without --map builds a map with the orientations the validation needs added "
            "(validation.validation_scenario)"
        )
    return gha_map.poses[best, :3, :3].copy()


def _pitched_axis(wall: WallBox) -> np.ndarray:
    """The tool axis pitched back: down, tilted `PITCH_BACK_DEG` toward the robot (against the normal)."""
    normal = np.array([math.cos(wall.yaw), math.sin(wall.yaw), 0.0])
    angle = math.radians(PITCH_BACK_DEG)
    return math.cos(angle) * np.array([0.0, 0.0, -1.0]) - math.sin(angle) * normal


def validation_scenario(scenario) -> tuple:
    """The scenario whose task space has the orientations the validation needs (tool down, and pitched
    back toward the robot over the scene's wall), and what was added (empty: the scenario itself).

    Added, when the set lacks them: the down axis as a nominal axis; `PITCH_BACK_DEG` as a tilt angle and the
    azimuth (of the down frame) that tilts toward the robot. Everything else about the scene is unchanged.

    Returns:
        (scenario, [descriptions of what was added]).

    Raises:
        GlfdInputError: when down is missing but the task space has no nominal orientations to add it to.
    """
    from glfd_drake.scenario import with_task_space
    from glfd_drake.taskspace import nominal_rotation, orientation_set

    wall = wall_box(scenario)
    task_space = dataclasses.replace(
        scenario.task_space,
        nominal_axes=[list(axis) for axis in scenario.task_space.nominal_axes],
        tilt_angles_deg=list(scenario.task_space.tilt_angles_deg),
        tilt_azimuths_deg=list(scenario.task_space.tilt_azimuths_deg),
    )

    def orientations():
        ts = task_space
        return orientation_set(ts.nominal_axes, ts.tilt_angles_deg, ts.tilt_azimuths_deg, ts.include_nominal)

    down = np.array([0.0, 0.0, -1.0])
    added = []
    if not np.any(orientations()[:, :, 2] @ down > 1.0 - 1e-9):
        if not task_space.include_nominal:
            raise GlfdInputError(
                f"{scenario.path}: the validation needs the tool pointing down, and scenario.task_space has "
                "include_nominal false; add [0, 0, -1] to nominal_axes with include_nominal true"
            )
        task_space.nominal_axes.append(down.tolist())
        added.append("nominal axis [0, 0, -1] (tool down)")
    R_down = nominal_rotation(down)
    toward_robot = -np.array([math.cos(wall.yaw), math.sin(wall.yaw), 0.0])
    azimuth = math.degrees(math.atan2(toward_robot @ np.cross(R_down[:, 0], down), toward_robot @ R_down[:, 0]))
    azimuth = round(azimuth % 360.0, 6) % 360.0
    if not np.any(orientations()[:, :, 2] @ _pitched_axis(wall) > 1.0 - 1e-9):
        if not any(abs(angle - PITCH_BACK_DEG) < 1e-9 for angle in task_space.tilt_angles_deg):
            task_space.tilt_angles_deg.append(PITCH_BACK_DEG)
            added.append(f"tilt angle {PITCH_BACK_DEG:g} deg")
        if not any(abs((value - azimuth + 180.0) % 360.0 - 180.0) < 1e-6 for value in task_space.tilt_azimuths_deg):
            task_space.tilt_azimuths_deg.append(azimuth)
            added.append(f"tilt azimuth {azimuth:g} deg (toward the robot across the wall)")
    if not added:
        return scenario, []
    return with_task_space(scenario, task_space), added


def tool_orientations(gha_map, wall: WallBox, pitch_fraction) -> dict:
    """{"a": (N,3,3) tool down throughout, "b": (N,3,3) pitched back by PITCH_BACK_DEG * pitch_fraction}.

    Down is the map's nominal orientation; (b) turns it about the horizontal axis along the wall toward the
    robot, and where fully pitched it is exactly the map's tilted orientation (checked).
    """
    from scipy.spatial.transform import Rotation

    R_down = task_space_orientation(gha_map, [0.0, 0.0, -1.0], " (tool down)")
    normal = np.array([math.cos(wall.yaw), math.sin(wall.yaw), 0.0])
    along_wall = np.cross([0.0, 0.0, 1.0], normal)
    angles = math.radians(PITCH_BACK_DEG) * np.asarray(pitch_fraction, dtype=float)
    R_pitched = Rotation.from_rotvec(angles[:, None] * along_wall).as_matrix() @ R_down
    R_full = Rotation.from_rotvec(math.radians(PITCH_BACK_DEG) * along_wall).as_matrix() @ R_down
    R_layer = task_space_orientation(gha_map, R_full[:, 2], f" (tool pitched {PITCH_BACK_DEG:g} deg toward the robot)")
    if not np.allclose(R_layer, R_full, atol=1e-6):
        raise GlfdInputError(
            "the map's tilted orientation toward the robot is not the down orientation "
            f"pitched by {PITCH_BACK_DEG} deg about the wall's axis"
        )
    R_pitched[np.asarray(pitch_fraction) >= 1.0] = R_layer
    return {"a": np.repeat(R_down[None], len(angles), axis=0), "b": R_pitched}


# ----------------------------------------------------------------------------------------------------
# Guidance along a demonstration


@dataclasses.dataclass
class GuidanceTrace:
    """What the guidance showed along a demonstration (one `visible_voxels` call per sample).

    Attributes:
        tool_class: (N,) the class of the tool's voxel per sample (0 inside R*, -1 outside the task space).
        inside_red: (N,) bool, the tool inside a red voxel.
        crossed: (K,) map indices of the distinct red voxels the tool was inside, in order of entry.
        num_shown: (N,) number of voxels shown per sample.
    """

    tool_class: np.ndarray
    inside_red: np.ndarray
    crossed: np.ndarray
    num_shown: np.ndarray

    @property
    def first_red_index(self) -> int | None:
        hits = np.flatnonzero(self.inside_red)
        return int(hits[0]) if len(hits) else None


def guidance_along(gha_map, X_WT) -> GuidanceTrace:
    """Runs the guidance filter (`guidance.visible_voxels` with the defaults `GuidanceVoxelFilter` uses, so
    it is what the GUI showed) at every sample."""
    from glfd_drake.guidance import position_ids, visible_voxels

    voxel_size = gha_map.grid_resolution
    ids = position_ids(gha_map.positions, voxel_size)
    tool_class, inside, shown, crossed = [], [], [], []
    for X in np.asarray(X_WT):
        voxels = visible_voxels(X, gha_map.poses, gha_map.pose_class, voxel_size=voxel_size, pose_position_ids=ids)
        tool_class.append(voxels.tool_class)
        inside.append(voxels.tool_inside_red)
        shown.append(len(voxels))
        if voxels.tool_inside_red and voxels.tool_voxel_index not in crossed:
            crossed.append(voxels.tool_voxel_index)
    return GuidanceTrace(
        np.array(tool_class, dtype=int),
        np.array(inside, dtype=bool),
        np.array(crossed, dtype=int),
        np.array(shown, dtype=int),
    )


# ----------------------------------------------------------------------------------------------------
# The experiment


@dataclasses.dataclass
class ValidationCase:
    """One demonstration of the validation and what came of it.

    Attributes:
        name: "a" (tool down) or "b" (pitched back).
        title: words for figures and tables.
        sawyer: the `SawyerDemonstration` (joint trajectory and FK tool poses).
        guidance: the `GuidanceTrace` along it.
        joints: the UR5 `JointTrajectory` of `reproduce` on the map.
        report: its `ReproductionReport`.
        optimal_report: the `ReproductionReport` of the ladder-graph optimum (`reproduce_optimal`), which
            sees the whole motion at once: whether any joint trajectory avoids the failure, or None.
        verdict: the GUI's verdict along it (`guidance_verdict.judge_demonstration`: the tool's exact status
            and the live reproduction preview), what the demonstrator is told green or red.
    """

    name: str
    title: str
    sawyer: object
    guidance: GuidanceTrace
    joints: object
    report: object
    optimal_report: object = None
    verdict: object = None

    def red_samples(self) -> np.ndarray:
        """Sample indices at which the GUI's verdict was not green."""
        return np.flatnonzero(~self.verdict.green) if self.verdict is not None else np.zeros(0, dtype=int)

    @property
    def demonstration(self):
        return self.sawyer.demonstration()

    def jump(self):
        """(sample index, joint, step rad) of the largest large_configuration_change, or None."""
        changes = [f for f in self.report.failures if f.reason == "large_configuration_change"]
        if not changes:
            return None
        worst = max(changes, key=lambda f: abs(f.value or 0.0))
        return worst.index, worst.joint, worst.value

    def summary(self, gha_map, wall: WallBox) -> dict:
        crossed = self.guidance.crossed
        positions = gha_map.positions[crossed] if len(crossed) else np.zeros((0, 3))
        jump = self.jump()
        first = self.guidance.first_red_index
        return {
            "title": self.title,
            "tool_axis_start": self.sawyer.X_WT[0, :3, 2].round(6).tolist(),
            "tool_axis_end": self.sawyer.X_WT[-1, :3, 2].round(6).tolist(),
            "num_samples": int(len(self.sawyer.t)),
            "duration_s": float(self.sawyer.t[-1] - self.sawyer.t[0]),
            "sawyer": {
                "min_clearance_m": self.sawyer.min_clearance,
                "max_target_error_m": self.sawyer.max_target_error_m,
                "max_target_error_rad": self.sawyer.max_target_error_rad,
                "max_joint_step_rad": float(np.abs(np.diff(self.sawyer.q, axis=0)).max()),
            },
            "guidance": {
                "red_voxels_crossed": int(len(crossed)),
                "red_voxels_crossed_behind_wall": int(wall.behind(positions).sum()) if len(crossed) else 0,
                "crossed": [
                    {
                        "index": int(i),
                        "position": gha_map.positions[i].round(6).tolist(),
                        "class": PoseClass(int(gha_map.pose_class[i])).reason,
                    }
                    for i in crossed
                ],
                "first_inside_red_t": None if first is None else float(self.sawyer.t[first]),
                "samples_inside_red": int(self.guidance.inside_red.sum()),
            },
            "gui_verdict": None if self.verdict is None else self._verdict_summary(wall),
            "reproduction": self.report.to_dict(),
            "optimal_baseline": None
            if self.optimal_report is None
            else {
                "reproducible": bool(self.optimal_report.reproducible),
                "max_joint_step": float(self.optimal_report.max_joint_step),
                "failure_reasons": sorted(self.optimal_report.reason_counts),
            },
            "reproducible": bool(self.report.reproducible),
            "failure_reasons": sorted(self.report.reason_counts),
            "jump": None
            if jump is None
            else {
                "index": int(jump[0]),
                "t": float(self.joints.t[jump[0]]),
                "joint": None if jump[1] is None else int(jump[1]),
                "step_rad": float(jump[2]),
            },
        }

    def _verdict_summary(self, wall: WallBox) -> dict:
        red = self.red_samples()
        first = self.verdict.first_flag
        return {
            "green_throughout": bool(len(red) == 0),
            "red_samples": int(len(red)),
            "red_samples_behind_wall": int(wall.behind(self.sawyer.X_WT[red, :3, 3]).sum()) if len(red) else 0,
            "first_red_t": None if first is None else float(self.sawyer.t[first[0]]),
            "first_red_reason": None if first is None else first[1],
        }


@dataclasses.dataclass
class ValidationResult:
    """Both cases, the wall, the checks and the files written."""

    cases: dict
    wall: WallBox
    checks: dict
    files: dict
    seconds: dict
    gha_map: object = dataclasses.field(repr=False, default=None)

    @property
    def effect_holds(self) -> bool:
        return all(self.checks.values())

    def to_dict(self) -> dict:
        return {
            "effect_holds": self.effect_holds,
            "checks": {name: bool(value) for name, value in self.checks.items()},
            "wall": {
                "p_W_bottom": self.wall.p_W_bottom.round(6).tolist(),
                "size": self.wall.size.round(6).tolist(),
                "yaw_rad": self.wall.yaw,
                "p_W_crossing": self.wall.p_W_crossing.round(6).tolist(),
            },
            "map": {
                "scenario_hash": self.gha_map.metadata.get("scenario_hash") if self.gha_map else None,
                "class_counts": self.gha_map.class_counts() if self.gha_map else None,
            },
            "cases": {name: case.summary(self.gha_map, self.wall) for name, case in self.cases.items()},
            "files": {name: str(path) for name, path in self.files.items()},
            "seconds": self.seconds,
        }

    def describe(self) -> str:
        """A few lines: per case red voxels crossed, verdict, reasons, the jump."""
        lines = []
        for name, case in self.cases.items():
            summary = case.summary(self.gha_map, self.wall)
            jump = summary["jump"]
            verdict = "reproducible" if summary["reproducible"] else "NOT reproducible"
            text = f"({name}) {case.title}: {summary['guidance']['red_voxels_crossed']} red voxel(s) crossed, "
            gui = summary["gui_verdict"]
            if gui is not None:
                text += (
                    "GUI green throughout, "
                    if gui["green_throughout"]
                    else f"GUI red from t = {gui['first_red_t']:.2f} s ({gui['first_red_reason']}), "
                )
            text += verdict
            if summary["failure_reasons"]:
                text += " (" + ", ".join(summary["failure_reasons"]) + ")"
            if jump is not None and jump["joint"] is not None:
                from glfd_drake.reproduction import JOINT_NAMES

                text += f"; jump at t = {jump['t']:.2f} s: {JOINT_NAMES[jump['joint']]} {jump['step_rad']:.2f} rad"
            if case.optimal_report is not None:
                text += "; ladder-graph optimum: " + (
                    "reproducible"
                    if case.optimal_report.reproducible
                    else "fails too (" + ", ".join(sorted(case.optimal_report.reason_counts)) + ")"
                )
            lines.append(text)
        lines.append(
            "effect "
            + (
                "holds"
                if self.effect_holds
                else "DOES NOT HOLD: " + ", ".join(name for name, ok in self.checks.items() if not ok)
            )
        )
        return "\n".join(lines)


def effect_checks(cases: dict, gha_map, wall: WallBox) -> dict:
    """The claims of the experiment, each a bool.

    What the demonstrator is told is the GUI's verdict (the tool's exact status and the live preview), so
    the guidance claims are made on it: (a) turns red behind the wall, (b) stays green. The red voxels are
    what the GUI shows ahead of the tool: (a) must pass through some behind the wall (the warning was on
    screen before the tool got there); (b) may brush the voxel of a neighbouring grid pose, which the
    verdict of the actual pose overrules, so the voxels it crosses are reported, not claimed.
    """
    a, b = cases["a"], cases["b"]
    crossed_a = a.guidance.crossed
    jump = a.jump()
    red_a = a.red_samples()
    return {
        "a_crosses_red_voxels_behind_the_wall": bool(
            len(crossed_a) and wall.behind(gha_map.positions[crossed_a]).any()
        ),
        "a_gui_turns_red_behind_the_wall": bool(len(red_a) and wall.behind(a.sawyer.X_WT[red_a, :3, 3]).any()),
        "a_not_reproducible": not a.report.reproducible,
        "a_fails_with_large_configuration_change": "large_configuration_change" in a.report.reason_counts,
        "a_jump_is_in_the_wrist": bool(jump is not None and jump[1] in WRIST_JOINTS),
        "b_gui_green_throughout": b.verdict is not None and len(b.red_samples()) == 0,
        "b_reproducible": bool(b.report.reproducible),
    }


def run_validation(
    gha_map,
    out_dir=None,
    *,
    robot=None,
    figures: bool = True,
    html: bool = True,
    check: bool = True,
    progress: bool = False,
    compare_optimal: bool = True,
) -> ValidationResult:
    """Runs the validation on a map of a scene with a wall (see the module docstring; `validation_scenario`
    gives the scene whose map has the orientations it needs).

    Args:
        gha_map: the `GhaMap`, loaded with its scenario.
        out_dir: where to write `validation.json`, the demonstrations (Sawyer CSV, tool CSV), the UR5
            joint trajectories, the figures and the HTML replays; None writes nothing.
        robot: a prebuilt `reproduction.ReproductionRobot` of the scenario.
        figures: write the PNG figures (needs out_dir).
        html: write the Meshcat replay pages (needs out_dir).
        check: raise `ValidationEffectError` when the effect does not hold (after writing the outputs).
        progress: show a tqdm bar over the steps.
        compare_optimal: also run the ladder-graph optimum on both (about 1 s each), to tell a failure of
            the demonstration (no joint trajectory avoids it) from one of the map-following choice.

    Returns:
        The `ValidationResult`.
    """
    from tqdm import tqdm

    from glfd_drake import reproduction
    from glfd_drake.experiments.sawyer_demonstration import SawyerDemonstrator
    from glfd_drake.guidance_verdict import judge_demonstration

    scenario = gha_map.scenario
    if scenario is None:
        raise GlfdInputError("run_validation: load the map with its scenario (GhaMap.load(path, scenario))")
    seconds = {}
    steps = ["scene", "sawyer (a)", "sawyer (b)", "guidance + reproduction"]
    if out_dir is not None:
        steps += ["files"] + (["figures"] if figures else []) + (["html replay"] if html else [])
    bar = tqdm(total=len(steps), desc="validation", unit="step", disable=not progress, leave=False)

    def step(name):
        bar.set_postfix_str(name)

    start = time.perf_counter()
    step("scene")
    wall = wall_box(scenario)
    t, p_WT, pitch_fraction = validation_path(wall)
    orientations = tool_orientations(gha_map, wall, pitch_fraction)
    demonstrator = SawyerDemonstrator(scenario)
    robot = robot if robot is not None else reproduction.ReproductionRobot.from_scenario(scenario)
    seconds["setup"] = time.perf_counter() - start
    bar.update(1)

    titles = {"a": "tool normal to the workbench", "b": f"tool pitched back {PITCH_BACK_DEG:g} deg over the wall"}
    sawyer = {}
    for name in ("a", "b"):
        step(f"sawyer ({name})")
        begin = time.perf_counter()
        X_WT = np.repeat(np.eye(4)[None], len(t), axis=0)
        X_WT[:, :3, :3] = orientations[name]
        X_WT[:, :3, 3] = p_WT
        sawyer[name] = demonstrator.follow(t, X_WT)
        seconds[f"sawyer_ik_{name}"] = time.perf_counter() - begin
        bar.update(1)

    step("guidance + reproduction")
    cases = {}
    for name in ("a", "b"):
        begin = time.perf_counter()
        trace = guidance_along(gha_map, sawyer[name].X_WT)
        seconds[f"guidance_{name}"] = time.perf_counter() - begin
        begin = time.perf_counter()
        verdict = judge_demonstration(sawyer[name].t, sawyer[name].X_WT, robot, gha_map)
        seconds[f"gui_verdict_{name}"] = time.perf_counter() - begin
        begin = time.perf_counter()
        joints, report = reproduction.reproduce(gha_map, sawyer[name].demonstration(), robot=robot)
        seconds[f"reproduce_{name}"] = time.perf_counter() - begin
        optimal = None
        if compare_optimal:
            begin = time.perf_counter()
            _, optimal = reproduction.reproduce_optimal(
                scenario, sawyer[name].demonstration(), gha_map=gha_map, robot=robot
            )
            seconds[f"optimal_{name}"] = time.perf_counter() - begin
        cases[name] = ValidationCase(name, titles[name], sawyer[name], trace, joints, report, optimal, verdict)
    bar.update(1)

    result = ValidationResult(
        cases=cases, wall=wall, checks=effect_checks(cases, gha_map, wall), files={}, seconds=seconds, gha_map=gha_map
    )
    if out_dir is not None:
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        step("files")
        for name, case in cases.items():
            result.files[f"sawyer_{name}"] = case.sawyer.to_csv(out_dir / f"validation_{name}_sawyer.csv")
            demo_path = out_dir / f"validation_{name}_demo.csv"
            case.demonstration.to_csv(demo_path)
            result.files[f"demo_{name}"] = demo_path
            joints_path = out_dir / f"validation_{name}_ur5_joints.csv"
            case.joints.to_csv(joints_path)
            result.files[f"ur5_joints_{name}"] = joints_path
        bar.update(1)
        if figures:
            step("figures")
            from glfd_drake.experiments.validation_figures import plot_joint_trajectories, plot_tool_paths

            begin = time.perf_counter()
            result.files["figure_paths"] = plot_tool_paths(result, out_dir / "validation_paths.png")
            result.files["figure_joints"] = plot_joint_trajectories(result, out_dir / "validation_joints.png")
            seconds["figures"] = time.perf_counter() - begin
            bar.update(1)
        if html:
            step("html replay")
            from glfd_drake.experiments.validation_replay import write_replay_page

            begin = time.perf_counter()
            for name, case in cases.items():
                result.files[f"html_{name}"] = write_replay_page(
                    scenario, gha_map, case, out_dir / f"validation_{name}_replay.html"
                )
            seconds["html"] = time.perf_counter() - begin
            bar.update(1)
        seconds["total"] = time.perf_counter() - start
        report_path = out_dir / "validation.json"
        result.files["report"] = report_path
        _write_json(report_path, result.to_dict())
    seconds["total"] = time.perf_counter() - start
    bar.close()
    if check and not result.effect_holds:
        raise ValidationEffectError("the validation effect does not hold on this scene/map:\n" + result.describe())
    return result


def _write_json(path, data) -> None:
    from glfd_drake.atomic_files import write_text_atomically

    write_text_atomically(path, json.dumps(data, indent=2, allow_nan=False) + "\n")
