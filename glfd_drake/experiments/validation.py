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
    map's `-x` tilt, from the wall's top on). No red voxel is crossed and the UR5 reproduces the motion.

The path is defined relative to the wall's pose and size as read from the scenario's plant; the tool
orientations are the map's own where the tool is down or fully pitched back. The start and end are
chosen so that the tool-down motion needs a wrist flip for any reproduction (the ladder-graph optimum
too), not only for the map-following one. `run_validation` checks the effect
and raises `ValidationEffectError` when the scene (wall, map parameters) no longer shows it.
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
#: normal from its centre plane (negative = the robot's side), z = dz above the table ("table") or above the
#: wall's top ("top"). It starts 10 cm in front of the wall and 5 cm over the table, rises, passes 7 cm over
#: the wall and ends 10 cm behind it, 5 cm over the table.
#:
#: Both ends are chosen so that the UR5 must hold a different wrist at each with the tool down: at the start
#: the flipped wrist (wrist 1 on the wall's side of the tool) would lie on the wall's top, at the end the
#: natural wrist (wrist 1 on the robot's side) would; so with the tool down no joint trajectory -- not even the
#: ladder-graph optimum -- avoids a large configuration change, while pitched back the natural wrist stays
#: clear of the wall behind it.
PATH_WAYPOINTS = (
    (-0.10, "table", 0.05),
    (-0.10, "table", 0.18),
    (-0.06, "top", 0.03),
    (0.00, "top", 0.07),
    (0.05, "top", 0.01),
    (0.08, "top", -0.08),
    (0.10, "table", 0.12),
    (0.10, "table", 0.05),
)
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
    """The wall obstacle as a box: bottom-centre position, size (thickness x, width y, height z), yaw."""

    p_W_bottom: np.ndarray
    size: np.ndarray
    yaw: float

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


def wall_box(scenario, body_name: str = "wall") -> WallBox:
    """Reads the wall's box collision geometry from the scenario's plant.

    Raises:
        GlfdInputError: when the scenario has no body `body_name` with a single box collision geometry.
    """
    from pydrake.geometry import Box
    from pydrake.math import RollPitchYaw

    from glfd_drake.scenario import make_robot_diagram

    robot_diagram = make_robot_diagram(scenario)
    plant = robot_diagram.plant()
    inspector = robot_diagram.scene_graph().model_inspector()
    if not plant.HasBodyNamed(body_name):
        raise GlfdInputError(f"{scenario.path}: the validation needs a body named '{body_name}' (the wall)")
    body = plant.GetBodyByName(body_name)
    geometries = plant.GetCollisionGeometriesForBody(body)
    shapes = [inspector.GetShape(geometry) for geometry in geometries]
    if len(shapes) != 1 or not isinstance(shapes[0], Box):
        raise GlfdInputError(f"{scenario.path}: body '{body_name}' must have one box collision geometry")
    X_WG = plant.EvalBodyPoseInWorld(plant.CreateDefaultContext(), body) @ inspector.GetPoseInFrame(geometries[0])
    size = np.array([shapes[0].width(), shapes[0].depth(), shapes[0].height()])  # Box: x, y, z
    rpy = RollPitchYaw(X_WG.rotation()).vector()
    if abs(rpy[0]) > 1e-9 or abs(rpy[1]) > 1e-9:
        raise GlfdInputError(f"{scenario.path}: the wall must stand upright (only yaw is supported)")
    p_bottom = X_WG.translation() - np.array([0.0, 0.0, 0.5 * size[2]])
    return WallBox(p_W_bottom=p_bottom, size=size, yaw=float(rpy[2]))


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
        point = wall.p_W_bottom + dx * normal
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


def task_space_orientation(gha_map, axis) -> np.ndarray:
    """(3,3) the map's task-space orientation whose tool axis is nearest `axis` (must be within 1 deg)."""
    axes = gha_map.tool_axes
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    best = int(np.argmax(axes @ axis))
    if axes[best] @ axis < math.cos(math.radians(1.0)):
        raise GlfdInputError(f"the map's task space has no tool orientation with axis {np.round(axis, 3).tolist()}")
    return gha_map.poses[best, :3, :3].copy()


def tool_orientations(gha_map, wall: WallBox, pitch_fraction) -> dict:
    """{"a": (N,3,3) tool down throughout, "b": (N,3,3) pitched back by PITCH_BACK_DEG * pitch_fraction}.

    Down is the map's nominal orientation; (b) turns it about the horizontal axis along the wall toward the
    robot, and where fully pitched it is exactly the map's tilted orientation (checked).
    """
    from scipy.spatial.transform import Rotation

    R_down = task_space_orientation(gha_map, [0.0, 0.0, -1.0])
    normal = np.array([math.cos(wall.yaw), math.sin(wall.yaw), 0.0])
    along_wall = np.cross([0.0, 0.0, 1.0], normal)
    angles = math.radians(PITCH_BACK_DEG) * np.asarray(pitch_fraction, dtype=float)
    R_pitched = Rotation.from_rotvec(angles[:, None] * along_wall).as_matrix() @ R_down
    R_full = Rotation.from_rotvec(math.radians(PITCH_BACK_DEG) * along_wall).as_matrix() @ R_down
    R_layer = task_space_orientation(gha_map, R_full[:, 2])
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
    """

    name: str
    title: str
    sawyer: object
    guidance: GuidanceTrace
    joints: object
    report: object
    optimal_report: object = None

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
            text = f"({name}) {case.title}: {summary['guidance']['red_voxels_crossed']} red voxel(s) crossed, {verdict}"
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
    """The claims of the experiment, each a bool."""
    a, b = cases["a"], cases["b"]
    crossed_a = a.guidance.crossed
    jump = a.jump()
    return {
        "a_crosses_red_voxels_behind_the_wall": bool(
            len(crossed_a) and wall.behind(gha_map.positions[crossed_a]).any()
        ),
        "a_not_reproducible": not a.report.reproducible,
        "a_fails_with_large_configuration_change": "large_configuration_change" in a.report.reason_counts,
        "a_jump_is_in_the_wrist": bool(jump is not None and jump[1] in WRIST_JOINTS),
        "b_crosses_no_red_voxel": len(b.guidance.crossed) == 0,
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
    """Runs the validation on a map of the default (workbench with wall) scene.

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
        joints, report = reproduction.reproduce(gha_map, sawyer[name].demonstration(), robot=robot)
        seconds[f"reproduce_{name}"] = time.perf_counter() - begin
        optimal = None
        if compare_optimal:
            begin = time.perf_counter()
            _, optimal = reproduction.reproduce_optimal(
                scenario, sawyer[name].demonstration(), gha_map=gha_map, robot=robot
            )
            seconds[f"optimal_{name}"] = time.perf_counter() - begin
        cases[name] = ValidationCase(name, titles[name], sawyer[name], trace, joints, report, optimal)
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
