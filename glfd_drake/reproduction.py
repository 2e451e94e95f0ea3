"""Motion reproduction on the UR5: tool poses -> joint configurations, a verdict, and the reasons.

The paper's motion generator (Sec. III-D) maps each tool pose of a task-model rollout to an arm
configuration "close to the epsilon-GHA mapping": compute every IK solution of the pose and keep the one
nearest (Euclidean, in joint space) to any of the k mapped configurations of the k nearest R* poses.
`reproduce` implements that among the collision-free solutions, plus a small continuity term so that
when two IK branches are equally close to the map (near a singularity, or outside R*) the arm stays on
the branch it is already on (see `select_solutions`). Collision checks are lazy: the winners of all
samples are checked in one parallel batch and only samples whose winner collides are decided again,
about one check per sample instead of eight.

Two baselines answer the same question without the map, for the comparisons and unguided experiments:

- `reproduce_naive`: what a user does without a map. Start from the IK solution nearest the home
  configuration, then always take the (collision-free) solution nearest the previous configuration.
- `reproduce_optimal`: a Descartes-style ladder graph. Every admissible IK solution of every sample and
  every one of its 2pi equivalents inside the joint limits is a node; consecutive samples are fully
  connected; the path minimising the *summed L-infinity joint motion* is found with a vectorised
  dynamic-programming sweep over the DAG. Colliding solutions are excluded (they are only used, with a
  large penalty, for a sample where every solution collides, so the path stays defined and the report
  says `collision` there).

All three return a `JointTrajectory` and a `ReproductionReport` produced by one verification
(`evaluate_joint_trajectory`): joint steps against a bound tied to epsilon, joint speeds against the UR5
limits, FK tracking error against the targets, collisions re-checked along the path (interpolated between
samples) with the scenario's collision checker, and whether each pose lies inside R*.

The per-step decision of `reproduce` lives in two pure functions shared with the `GhaIkController`
LeafSystem (`select_solutions` and `lift_near`), so the controller, stepping through the same samples,
produces the same joint trajectory.

This module is a numerical core: plain numpy plus Drake geometry queries; no LeafSystems, no Meshcat.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from dataclasses import dataclass, field
from enum import IntEnum
from pathlib import Path

import numpy as np

from glfd_drake.atomic_files import write_text_atomically
from glfd_drake.errors import GlfdInputError

TWO_PI = 2.0 * math.pi

#: Human names of the six UR joints, for messages ("wrist 3 joint").
JOINT_NAMES = ("shoulder pan", "shoulder lift", "elbow", "wrist 1", "wrist 2", "wrist 3")

#: Weight of the continuity term (distance to the previous configuration) against the distance to the
#: map in `reproduce`. Below 1 so the map dominates: a branch that is 3 rad from the map but continuous
#: loses against one 0.3 rad from the map that needs a 3 rad jump (3 > 0.3 + 0.5 * 3), i.e. the arm
#: rejoins the map's branch as soon as the trajectory enters R*; between two branches equally close
#: to the map it keeps the one it is on.
DEFAULT_CONTINUITY_WEIGHT = 0.5

#: Map distance used for a solution with no mapped neighbour (finite, so admissibility still decides).
_NO_MAP_DISTANCE = 1.0e6

#: Smallest batch of configurations checked with the collision checker's threads.
_PARALLEL_BATCH = 64

#: Penalty (rad of summed joint motion) of a colliding node in the optimal ladder graph.
_COLLISION_PENALTY = 1.0e4


class ReproductionStatus(IntEnum):
    """Why a sample of a reproduction failed; the codes of `GhaIkController`'s `status` output.

    The values 1-3 are those of `PoseClass` (same words). A sample can fail for several reasons: the
    report lists each one, the controller's `status` output gives the first in `STATUS_PRIORITY`.
    """

    OK = 0
    UNREACHABLE = 1  # no IK solution inside the joint limits: the arm holds its last configuration
    COLLISION = 2  # the configuration, or the interpolated motion into it, collides
    LARGE_CONFIGURATION_CHANGE = 3  # the joint step from the previous sample exceeds the bound
    OUTSIDE_REGION = 4  # no R* pose within the grid resolution (position) and orientation tolerance
    VELOCITY_LIMIT = 5  # the joint step over the sample spacing exceeds the UR5 velocity limits
    TRACKING_ERROR = 6  # FK of the configuration misses the target (only when held, or a bug)

    @property
    def reason(self) -> str:
        """Snake-case word used in reports and JSON (`large_configuration_change`)."""
        return self.name.lower()


#: Order in which a single status code is chosen when a sample fails for several reasons.
STATUS_PRIORITY = (
    ReproductionStatus.UNREACHABLE,
    ReproductionStatus.COLLISION,
    ReproductionStatus.LARGE_CONFIGURATION_CHANGE,
    ReproductionStatus.VELOCITY_LIMIT,
    ReproductionStatus.TRACKING_ERROR,
    ReproductionStatus.OUTSIDE_REGION,
)

_REASON_WORDS = {
    "unreachable": "unreachable",
    "collision": "collision",
    "large_configuration_change": "large configuration change",
    "outside_region": "outside the region of reproducible motions",
    "velocity_limit": "joint velocity limit exceeded",
    "tracking_error": "tracking error",
}


# ----------------------------------------------------------------------------------------------------
# Files: joint trajectories and reports


@dataclass
class JointTrajectory:
    """Joint configurations of the UR5 over time.

    Attributes:
        t: (N,) sample times in seconds, strictly increasing.
        q: (N, 6) joint positions in radians (2pi equivalents kept as chosen: they are not wrapped).
    """

    t: np.ndarray
    q: np.ndarray

    CSV_HEADER = "t,q0,q1,q2,q3,q4,q5"

    def __post_init__(self):
        self.t = np.asarray(self.t, dtype=float).reshape(-1)
        self.q = np.asarray(self.q, dtype=float)
        if self.q.ndim != 2 or self.q.shape[1] != 6:
            raise ValueError(f"JointTrajectory.q must be (N, 6), got {self.q.shape}")
        if self.q.shape[0] != self.t.shape[0]:
            raise ValueError(
                f"JointTrajectory has {self.t.shape[0]} times but {self.q.shape[0]} configurations")

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def duration(self) -> float:
        """Time from the first to the last sample, seconds."""
        return float(self.t[-1] - self.t[0]) if len(self) else 0.0

    def to_csv(self, path) -> None:
        """Writes the `t,q0,...,q5` CSV of DESIGN.md atomically; values read back bit for bit."""
        rows = np.column_stack([self.t, self.q])
        lines = [self.CSV_HEADER]
        lines += [",".join(repr(value) for value in row) for row in rows.tolist()]  # shortest exact
        write_text_atomically(path, "\n".join(lines) + "\n")

    @classmethod
    def from_csv(cls, path) -> "JointTrajectory":
        """Reads a `t,q0,...,q5` CSV (blank lines and `#` comment lines after the header are skipped).

        Raises:
            GlfdInputError: naming the file and line for a missing file, a wrong header, a wrong number
                of cells, a non-numeric or non-finite cell, or times that do not increase.
        """
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as error:
            raise GlfdInputError(f"{path}: cannot read joint trajectory ({error.strerror})") from error
        lines = text.splitlines()
        if not lines:
            raise GlfdInputError(f"{path}: empty file, expected header '{cls.CSV_HEADER}'")
        header = [cell.strip() for cell in lines[0].split(",")]
        if header != cls.CSV_HEADER.split(","):
            raise GlfdInputError(
                f"{path} line 1: header {','.join(header)!r}, expected '{cls.CSV_HEADER}'")
        rows = []
        for line_number, line in enumerate(lines[1:], start=2):
            if not line.strip() or line.lstrip().startswith("#"):
                continue
            cells = line.split(",")
            if len(cells) != 7:
                raise GlfdInputError(f"{path} line {line_number}: {len(cells)} cells, expected 7")
            try:
                values = [float(cell) for cell in cells]
            except ValueError:
                raise GlfdInputError(f"{path} line {line_number}: non-numeric cell in {line!r}") from None
            if not all(math.isfinite(value) for value in values):
                raise GlfdInputError(f"{path} line {line_number}: NaN or infinite value")
            if rows and values[0] <= rows[-1][0]:
                raise GlfdInputError(
                    f"{path} line {line_number}: time {values[0]} does not increase "
                    f"(previous {rows[-1][0]})")
            rows.append(values)
        if not rows:
            raise GlfdInputError(f"{path}: no samples after the header")
        data = np.asarray(rows)
        return cls(t=data[:, 0], q=data[:, 1:])


@dataclass
class ReproductionFailure:
    """One reason why one sample is not reproduced well.

    Attributes:
        index: sample index in the trajectory.
        t: sample time, seconds.
        reason: a `ReproductionStatus.reason` word.
        joint: the joint concerned (largest step / speed ratio), when the reason has one.
        value: the measured quantity: the joint step in rad (large_configuration_change), the ratio of
            speed to limit (velocity_limit), the distance in m to the nearest R* pose (outside_region),
            the position error in m (tracking_error), the fraction along the motion into the sample
            where the first colliding configuration lies, 1.0 at the sample itself (collision).
        detail: free words, e.g. the colliding bodies (named at the first sample of each run of
            consecutive colliding samples and quoted by the rest of the run).
    """

    index: int
    t: float
    reason: str
    joint: int | None = None
    value: float | None = None
    detail: str | None = None

    def to_dict(self) -> dict:
        """The JSON object: always index, t, reason; the optional fields only when set."""
        result = {"index": int(self.index), "t": float(self.t), "reason": self.reason}
        if self.joint is not None:
            result["joint"] = int(self.joint)
        if self.value is not None:
            result["value"] = float(self.value)
        if self.detail is not None:
            result["detail"] = self.detail
        return result

    @classmethod
    def from_dict(cls, data: dict) -> "ReproductionFailure":
        return cls(index=int(data["index"]), t=float(data["t"]), reason=str(data["reason"]),
                   joint=None if data.get("joint") is None else int(data["joint"]),
                   value=None if data.get("value") is None else float(data["value"]),
                   detail=data.get("detail"))

    def words(self) -> str:
        """The failure as a sentence fragment: 'large configuration change, wrist 3 joint 2.90 rad'."""
        text = _REASON_WORDS.get(self.reason, self.reason.replace("_", " "))
        joint = JOINT_NAMES[self.joint] + " joint" if self.joint is not None else None
        if self.reason == "large_configuration_change" and joint is not None:
            text += f", {joint} {self.value:.2f} rad"
        elif self.reason == "velocity_limit" and joint is not None:
            text += f", {joint} at {self.value:.1f}x its limit"
        elif self.reason == "outside_region" and self.value is not None:
            text += f", nearest R* pose {self.value * 1000:.0f} mm away"
        elif self.reason == "tracking_error" and self.value is not None:
            text += f", {self.value * 1000:.2f} mm"
        if self.detail:
            text += f" ({self.detail})"
        return text


@dataclass
class ReproductionReport:
    """The verdict on a joint trajectory reproducing a tool-pose trajectory (JSON of DESIGN.md).

    Attributes:
        reproducible: True when no sample failed (see `ReproductionThresholds`).
        max_joint_step: largest L-infinity joint change between consecutive samples, rad.
        max_tracking_error_m: largest FK position error over the samples that had an IK solution, m.
        max_tracking_error_rad: largest FK rotation error over those samples, rad.
        collisions: number of samples whose configuration or incoming motion collides.
        failures: every (sample, reason) pair, ordered by sample index.
        method: "gha", "naive" or "optimal".
        num_samples: number of samples.
        max_joint_velocity_ratio: largest |dq/dt| / velocity limit over joints and samples.
        summed_joint_motion: sum over samples of the L-infinity joint step, rad (the optimal's cost).
        joint_step_bound: the per-sample bound used for samples closer than the ball radius, rad.
        thresholds: the thresholds used, resolved to numbers.
        timing_s: seconds spent choosing configurations ("pick") and verifying them ("verify").
    """

    reproducible: bool
    max_joint_step: float
    max_tracking_error_m: float
    max_tracking_error_rad: float
    collisions: int
    failures: list[ReproductionFailure] = field(default_factory=list)
    method: str = "gha"
    num_samples: int = 0
    max_joint_velocity_ratio: float = 0.0
    summed_joint_motion: float = 0.0
    joint_step_bound: float = 0.0
    thresholds: dict = field(default_factory=dict)
    timing_s: dict = field(default_factory=dict)

    def failures_with_reason(self, reason: str) -> np.ndarray:
        """Sorted sample indices that failed for `reason` (a word or a `ReproductionStatus`)."""
        word = reason.reason if isinstance(reason, ReproductionStatus) else str(reason)
        return np.array(sorted({f.index for f in self.failures if f.reason == word}), dtype=int)

    @property
    def reason_counts(self) -> dict:
        """Number of failing samples per reason."""
        counts = {}
        for failure in self.failures:
            counts[failure.reason] = counts.get(failure.reason, 0) + 1
        return counts

    def to_dict(self) -> dict:
        data = dataclasses.asdict(self)
        data["failures"] = [failure.to_dict() for failure in self.failures]
        return data

    def to_json(self, path=None) -> str:
        """Returns the report as JSON text and, when `path` is given, writes it there atomically."""
        text = json.dumps(self.to_dict(), indent=2, allow_nan=False)
        if path is not None:
            write_text_atomically(path, text + "\n")
        return text

    @classmethod
    def from_dict(cls, data: dict) -> "ReproductionReport":
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise GlfdInputError(f"reproduction report: unknown field(s) {', '.join(unknown)}")
        values = dict(data)
        values["failures"] = [ReproductionFailure.from_dict(f) for f in data.get("failures", [])]
        return cls(**values)

    @classmethod
    def from_json(cls, path_or_text) -> "ReproductionReport":
        """Reads a report from a JSON file path, or from JSON text."""
        text = str(path_or_text)
        if not text.lstrip().startswith("{"):
            try:
                text = Path(path_or_text).read_text(encoding="utf-8")
            except OSError as error:
                raise GlfdInputError(f"{path_or_text}: cannot read report ({error.strerror})") from error
        try:
            return cls.from_dict(json.loads(text))
        except (json.JSONDecodeError, KeyError, TypeError) as error:
            raise GlfdInputError(f"{path_or_text}: not a reproduction report ({error})") from error

    def describe(self, max_lines: int = 20) -> str:
        """The verdict and the failures in words, one line per run of consecutive failing samples.

        Example line: "t=1.24 s: large configuration change, wrist 3 joint 2.90 rad". Consecutive
        samples failing for the same reasons share one line "t=1.24-1.31 s (8 samples): ...", which
        quotes the worst sample of the run for each reason.
        """
        verdict = "reproducible" if self.reproducible else "NOT reproducible"
        lines = [
            f"{self.method}: {verdict} ({self.num_samples} samples); max joint step "
            f"{self.max_joint_step:.3f} rad (bound {self.joint_step_bound:.3f}), joint speed "
            f"{self.max_joint_velocity_ratio:.2f}x limit, tracking {self.max_tracking_error_m * 1000:.3g} mm"
            f" / {math.degrees(self.max_tracking_error_rad):.3g} deg, {self.collisions} colliding samples"]
        runs = _failure_runs(self.failures)
        for run in runs[:max_lines]:
            first, last = run[0][0].t, run[-1][0].t
            digits = 2 if len(run) == 1 or round(first, 2) != round(last, 2) else 3
            when = (f"t={first:.{digits}f} s" if len(run) == 1
                    else f"t={first:.{digits}f}-{last:.{digits}f} s ({len(run)} samples)")
            words = []
            for position in range(len(run[0])):
                failures = [sample[position] for sample in run]
                worst = max(failures, key=lambda f: abs(f.value or 0.0))
                if worst.detail is None:  # e.g. the colliding bodies, named at the first sample of a run
                    detail = next((f.detail for f in failures if f.detail), None)
                    worst = dataclasses.replace(worst, detail=detail)
                words.append(worst.words())
            lines.append(f"  {when}: " + "; ".join(words))
        if len(runs) > max_lines:
            lines.append(f"  ... and {len(runs) - max_lines} more")
        return "\n".join(lines)


def _failure_runs(failures) -> list[list[list[ReproductionFailure]]]:
    """Groups failures per sample, then samples into runs of consecutive indices with the same reasons.

    Returns:
        runs; each run a list of samples; each sample the list of its failures in `STATUS_PRIORITY` order.
    """
    order = [status.reason for status in STATUS_PRIORITY]
    per_sample = {}
    for failure in failures:
        per_sample.setdefault(failure.index, []).append(failure)
    runs = []
    for index in sorted(per_sample):
        sample = sorted(per_sample[index], key=lambda f: order.index(f.reason) if f.reason in order else 99)
        reasons = [f.reason for f in sample]
        if runs and runs[-1][-1][0].index == index - 1 and [f.reason for f in runs[-1][-1]] == reasons:
            runs[-1].append(sample)
        else:
            runs.append([sample])
    return runs


# ----------------------------------------------------------------------------------------------------
# Thresholds and the robot as reproduction sees it


@dataclass(frozen=True)
class ReproductionThresholds:
    """What "reproducible" means. A trajectory is reproducible when no sample fails any of these.

    Attributes:
        max_joint_step: bound (rad, L-infinity over the joints) on the configuration change between
            consecutive samples. None = the map's epsilon (1.0 rad by default): the epsilon-GHA guarantee
            is that R* poses within the ball radius r of each other have mapped configurations within
            epsilon, so a motion that follows the map never needs a larger step between samples that
            are closer than r. A step above it is a `large_configuration_change` (a wrist flip, an
            elbow switch, a 2pi wrap forced by a joint limit).
        step_bound_grows_with_distance: for samples farther apart than r (sparse trajectories) the bound
            is max_joint_step * |dp| / r, the number of map balls the segment spans.
        velocity_scale: joint speeds |dq|/dt must stay at or below this fraction of the robot's velocity
            limits (UR5: pi rad/s on every joint); otherwise `velocity_limit`.
        max_tracking_error_m: FK of the configuration vs the target, position (default 1 mm).
        max_tracking_error_rad: same, rotation angle (default 0.5 degree).
        region_tolerance_m: a pose is inside R* when one of its k nearest R* poses lies within this
            distance; None = the map's grid resolution (its position step).
        region_tolerance_rad: ... and within this angle between tool axes; None = 0.6 x the smallest tilt
            angle of the scenario's orientation set (27 degrees for the default 45 degree tilts: a pose
            halfway between two R* orientations counts as inside).
        require_inside_region: whether `outside_region` counts as a failure (it is the map's
            guarantee that is missing, not necessarily a bad motion).
        check_collisions: whether to re-check collisions (the slow part of the verification).
        collision_step_rad: interpolation step (L-infinity) of the collision re-check between samples;
            None = the scenario's `map.edge_step` (0.1 rad), the step the map's own edges were checked at.
    """

    max_joint_step: float | None = None
    step_bound_grows_with_distance: bool = True
    velocity_scale: float = 1.0
    max_tracking_error_m: float = 1.0e-3
    max_tracking_error_rad: float = math.radians(0.5)
    region_tolerance_m: float | None = None
    region_tolerance_rad: float | None = None
    require_inside_region: bool = True
    check_collisions: bool = True
    collision_step_rad: float | None = None


@dataclass
class ReproductionRobot:
    """The target robot as reproduction needs it: kinematics, limits, collision checker, map numbers.

    Build it once with `ReproductionRobot.from_scenario` and pass it to the reproduce functions to avoid
    re-creating the collision checker on every call.

    Attributes:
        arm: `UrArm` (analytic IK/FK of the TCP in the world).
        lower, upper, velocity: (6,) joint limits (rad) and velocity limits (rad/s).
        home_configuration: (6,) the scenario's home configuration (start of the naive baseline).
        epsilon, ball_radius, edge_step, min_tilt_rad: map parameters used for thresholds.
        collision_checker: a Drake `SceneGraphCollisionChecker` of the scenario, or None.
        robot_position_indices: (6,) where the UR5's joints sit in the checker plant's positions.
        default_positions: (nq,) the checker plant's default positions (other joints stay there).
    """

    arm: object
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    home_configuration: np.ndarray
    epsilon: float = 1.0
    ball_radius: float = 0.16
    edge_step: float = 0.1
    min_tilt_rad: float = math.radians(45.0)
    collision_checker: object | None = None
    robot_position_indices: np.ndarray | None = None
    default_positions: np.ndarray | None = None
    _objects: dict = field(default_factory=dict, repr=False)  # map objects mirrored in the checker: X_WO

    @classmethod
    def from_scenario(cls, scenario, collision_checker=None, with_collision_checker=True,
                      arm=None) -> "ReproductionRobot":
        """Reads everything reproduction needs from a `Scenario`.

        Args:
            scenario: the `Scenario` the map was built for.
            collision_checker: reuse this checker instead of creating one.
            with_collision_checker: create a checker when none is given (False skips the cost).
            arm: reuse this `UrArm` instead of `make_ur_arm(scenario)`.
        """
        from glfd_drake import scenario as scenario_module

        arm = arm if arm is not None else scenario_module.make_ur_arm(scenario)
        params = arm.params
        if collision_checker is None and with_collision_checker:
            collision_checker = scenario_module.make_collision_checker(scenario)
        task_space = scenario.task_space
        tilts = [abs(float(a)) for a in getattr(task_space, "tilt_angles_deg", [45.0]) if abs(float(a)) > 0]
        robot = cls(
            arm=arm,
            lower=np.asarray(params.lower, dtype=float),
            upper=np.asarray(params.upper, dtype=float),
            velocity=np.asarray(params.velocity, dtype=float),
            home_configuration=np.asarray(scenario.home_configuration, dtype=float),
            epsilon=float(scenario.map.epsilon),
            ball_radius=float(scenario.map.ball_radius),
            edge_step=float(scenario.map.edge_step),
            min_tilt_rad=math.radians(min(tilts)) if tilts else math.radians(45.0),
        )
        robot.attach_collision_checker(collision_checker, getattr(scenario, "robot_model_instance", "ur5"))
        return robot

    def attach_collision_checker(self, collision_checker, robot_model_instance="ur5") -> None:
        """Uses `collision_checker`; finds where the UR5 joints sit in its plant's positions."""
        self.collision_checker = collision_checker
        if collision_checker is None:
            return
        plant = collision_checker.plant()
        instance = plant.GetModelInstanceByName(robot_model_instance)
        indices = []
        for joint_index in plant.GetJointIndices(instance):
            joint = plant.get_joint(joint_index)
            indices.extend(range(joint.position_start(), joint.position_start() + joint.num_positions()))
        if len(indices) != 6:
            raise ValueError(f"model instance {robot_model_instance!r} has {len(indices)} positions, not 6")
        self.robot_position_indices = np.asarray(indices, dtype=int)
        self.default_positions = np.asarray(plant.GetPositions(plant.CreateDefaultContext()), dtype=float)

    def sync_objects(self, gha_map) -> None:
        """Gives the collision checker the objects added to `gha_map` (`GhaMap.update_for_object`).

        The map's own checker knows them; reproduction keeps its own checker, so it mirrors the map's
        current object list (adding new ones, removing those the map no longer has) before it checks.
        """
        if self.collision_checker is None or gha_map is None:
            return
        from pydrake.math import RigidTransform

        wanted = {update.name: update for update in getattr(gha_map, "objects", [])}
        added = self._objects
        for name in [name for name in added if name not in wanted
                     or not np.array_equal(added[name], wanted[name].X_WO)]:
            self.collision_checker.RemoveAllAddedCollisionShapes(name)
            del added[name]
        plant = self.collision_checker.plant()
        for name, update in wanted.items():
            if name not in added and update.shape is not None:
                self.collision_checker.AddCollisionShapeToFrame(
                    name, plant.world_frame(), update.shape, RigidTransform(np.asarray(update.X_WO)))
                added[name] = np.array(update.X_WO)

    def full_positions(self, q: np.ndarray) -> np.ndarray:
        """(M, 6) UR5 configurations -> (M, nq) positions of the checker's plant."""
        q = np.atleast_2d(q)
        full = np.repeat(self.default_positions[None, :], q.shape[0], axis=0)
        full[:, self.robot_position_indices] = q
        return full

    def collision_free(self, q: np.ndarray) -> np.ndarray:
        """(M, 6) configurations -> (M,) bool, checked in parallel by the collision checker."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        if q.shape[0] == 0:
            return np.zeros(0, dtype=bool)
        full = self.full_positions(q)
        # Threads only pay off for real batches: for a handful of configurations (one controller step)
        # waking the OpenMP team costs more than the checks, and much more on a busy machine.
        parallel = q.shape[0] >= _PARALLEL_BATCH
        result = self.collision_checker.CheckConfigsCollisionFree(list(full), parallelize=parallel)
        return np.asarray(result, dtype=bool)

    def describe_collision(self, q: np.ndarray) -> str | None:
        """Names the bodies in contact at configuration q, e.g. 'wrist_3_link with wall'."""
        checker = self.collision_checker
        if checker is None:
            return None
        clearance = checker.CalcRobotClearance(self.full_positions(q)[0], 0.0)
        distances = np.asarray(clearance.distances())
        if distances.size == 0:
            return None
        order = np.argsort(distances)[:2]
        plant = checker.plant()
        robot_bodies = clearance.robot_indices()
        other_bodies = clearance.other_indices()
        pairs = []
        for row in order:
            if distances[row] > 0.0:
                continue
            other = _body_label(plant, other_bodies[row])
            if other_bodies[row] == plant.world_body().index() and self._objects:
                # the scenes weld every model to the world; geometry on the world body itself is an object
                # added to the map (`sync_objects`)
                other = "object " + " or ".join(sorted(self._objects))
            pair = f"{_body_label(plant, robot_bodies[row])} with {other}"
            if pair not in pairs:
                pairs.append(pair)
        return "; ".join(pairs) if pairs else None


def _body_label(plant, body_index) -> str:
    """'model::body' (or just the body when model and body share a name, as for 'wall')."""
    body = plant.get_body(body_index)
    model = plant.GetModelInstanceName(body.model_instance())
    return body.name() if model == body.name() else f"{model}::{body.name()}"


# ----------------------------------------------------------------------------------------------------
# Shared per-step decision (reproduce() and GhaIkController)


def wrapped_difference(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a - b per joint, wrapped to [-pi, pi]: the joint motion ignoring 2pi equivalents.

    Computed as d - 2 pi round(d / 2 pi) in place (about 4x faster than np.mod on these arrays).
    """
    difference = np.subtract(a, b)
    turns = difference * (1.0 / TWO_PI)
    np.round(turns, out=turns)
    turns *= TWO_PI
    difference -= turns
    return difference


def map_distances(candidates: np.ndarray, mapped_configs: np.ndarray):
    """Distance of each IK solution to the nearest of the mapped configurations (paper Sec. III-D).

    Args:
        candidates: (B, S, 6) IK solutions (wrapped angles).
        mapped_configs: (B, k, 6) configurations of the k nearest R* poses (NaN rows ignored).

    Returns:
        (distance (B, S), nearest (B, S) int): the Euclidean joint distance from each solution to its
        nearest mapped configuration, comparing each joint with its 2pi equivalent nearest the mapped
        value, and which of the k neighbours that is. Infinite when no neighbour is mapped.
    """
    difference = wrapped_difference(candidates[:, :, None, :], mapped_configs[:, None, :, :])
    squared = np.einsum("bskj,bskj->bsk", difference, difference)
    squared = np.where(np.isnan(squared), np.inf, squared)
    nearest = np.argmin(squared, axis=2)
    distance = np.sqrt(np.take_along_axis(squared, nearest[:, :, None], axis=2)[:, :, 0])
    return distance, nearest


def select_solutions(candidates: np.ndarray, admissible: np.ndarray, map_distance: np.ndarray | None,
                     previous: np.ndarray | None,
                     continuity_weight: float = DEFAULT_CONTINUITY_WEIGHT,
                     collision_free: np.ndarray | None = None) -> np.ndarray:
    """The one per-step choice among IK solutions, shared by `reproduce` and `GhaIkController`.

    cost(s) = map_distance(s) + continuity_weight * || wrap(candidate_s - previous) ||_2

    The first term is the paper's criterion (nearness to the epsilon-GHA map), the second keeps the arm
    on its current branch when the map does not prefer another. Either term may be absent (None):
    without a previous configuration only the map decides; without a map (the naive baseline) only
    continuity does. The cheapest collision-free solution wins; only when every admissible solution
    collides is the cheapest colliding one taken (and the sample is then reported `collision`).

    Args:
        candidates: (B, S, 6) IK solutions (wrapped angles; inadmissible rows may hold anything finite).
        admissible: (B, S) bool, solutions that exist and have an equivalent inside the joint limits.
        map_distance: (B, S) from `map_distances`, or None.
        previous: (B, 6) the previous configuration of each row, or (B, P, 6) P alternative previous
            configurations per row (answered at once, as `reproduce` does for every solution the
            previous sample might have taken), or None.
        continuity_weight: weight of the continuity term.
        collision_free: (B, S) bool or None (= all free). `reproduce` passes "not known to collide"
            and checks the winners lazily, which gives the same choice as checking every solution.

    Returns:
        (B,) index of the chosen solution of each row ((B, P) for (B, P, 6) `previous`), -1 where no
        solution is admissible.
    """
    alternatives = previous is not None and np.ndim(previous) == 3
    shape = (admissible.shape[0], previous.shape[1] if alternatives else 1, admissible.shape[1])
    cost = np.zeros(shape, dtype=float)
    if map_distance is not None:
        # no mapped neighbour at all (an empty R*): the map cannot decide, continuity still can
        cost = cost + np.where(np.isfinite(map_distance), map_distance, _NO_MAP_DISTANCE)[:, None, :]
    if previous is not None:
        before = previous if alternatives else previous[:, None, :]
        step = wrapped_difference(candidates[:, None, :, :], before[:, :, None, :])
        cost = cost + continuity_weight * np.sqrt(np.einsum("bpsj,bpsj->bps", step, step))
    usable = admissible
    if collision_free is not None:
        usable = admissible & collision_free
        usable = np.where(usable.any(axis=1, keepdims=True), usable, admissible)
    cost = np.where(usable[:, None, :], cost, np.inf)
    index = np.argmin(cost, axis=2)
    index[~admissible.any(axis=1)] = -1
    return index if alternatives else index[:, 0]


def _turns_near(theta, reference, lower, upper):
    """Integer turns n (per joint) so that theta + 2 pi n is nearest `reference` inside the limits."""
    turns = np.round((reference - theta) / TWO_PI)
    value = theta + TWO_PI * turns
    turns = turns - (value > upper)
    value = theta + TWO_PI * turns
    turns = turns + (value < lower)
    return turns


def lift_near(theta: np.ndarray, reference: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Per joint, the 2pi equivalent of `theta` nearest `reference` that lies inside the limits.

    Shared by `reproduce` (as a cumulative unwrap, which is this rule applied sample after sample)
    and `GhaIkController`. Assumes each joint's range spans at least 2pi, or that theta is inside it.

    Args:
        theta: (..., 6) wrapped joint angles.
        reference: (..., 6) configuration to stay near (e.g. the previous one).
        lower, upper: (6,) joint limits.

    Returns:
        (..., 6) theta + 2 pi n.
    """
    return theta + TWO_PI * _turns_near(theta, reference, lower, upper)


def admissible_solutions(Q: np.ndarray, valid: np.ndarray, lower: np.ndarray, upper: np.ndarray):
    """IK solutions that exist and have a 2pi equivalent inside the joint limits.

    Returns:
        (candidates (N, S, 6) with inadmissible rows zeroed, admissible (N, S) bool).
    """
    Q = np.asarray(Q, dtype=float)
    finite = np.all(np.isfinite(Q), axis=-1)
    safe = np.where(finite[..., None], Q, 0.0)
    # theta lies in (-pi, pi]; an equivalent exists when theta + 2 pi n hits [lower, upper] for some n.
    lowest = safe + TWO_PI * np.ceil((lower - safe) / TWO_PI - 1e-12)
    inside = np.all(lowest <= upper + 1e-12, axis=-1)
    admissible = np.asarray(valid, dtype=bool) & finite & inside
    return np.where(admissible[..., None], safe, 0.0), admissible


# ----------------------------------------------------------------------------------------------------
# Picking configurations


def _timed_poses(trajectory):
    """(t (N,), X_WT (N,4,4)) from a Demonstration-like object (t, poses()) or a (t, X) pair."""
    if isinstance(trajectory, tuple) and len(trajectory) == 2:
        t, X = trajectory
    else:
        t = trajectory.t
        X = trajectory.poses() if callable(getattr(trajectory, "poses", None)) else trajectory.poses
    t = np.asarray(t, dtype=float).reshape(-1)
    X = np.asarray(X, dtype=float)
    if X.ndim != 3 or X.shape[1:] != (4, 4) or X.shape[0] != t.shape[0]:
        raise GlfdInputError(f"trajectory: need t (N,) and poses (N, 4, 4), got {t.shape} and {X.shape}")
    if t.shape[0] == 0:
        raise GlfdInputError("trajectory: no samples")
    if not np.all(np.isfinite(X)) or not np.all(np.isfinite(t)):
        raise GlfdInputError("trajectory: NaN or infinite pose or time")
    if np.any(np.diff(t) <= 0):
        raise GlfdInputError("trajectory: sample times must increase strictly")
    return t, X


def _follow_choices(candidates, admissible, map_distance, continuity_weight, start_previous,
                    collision_free=None):
    """Applies `select_solutions` sample after sample, vectorised.

    The choice at a sample depends on the previous configuration only through which IK solution of the
    previous reachable sample was taken (the continuity term ignores 2pi equivalents), so the choice for
    every (sample, previous solution) pair is evaluated in one batch and the chain is then walked with
    integer look-ups.

    Returns:
        (N,) chosen solution per sample, -1 where none is admissible.
    """
    num_samples = candidates.shape[0]
    chosen = np.full(num_samples, -1, dtype=int)
    reachable = np.flatnonzero(admissible.any(axis=1))
    if reachable.size == 0:
        return chosen

    def rows_of(array, rows):
        return None if array is None else array[rows]

    first = reachable[:1]
    start = None if start_previous is None else np.asarray(start_previous, dtype=float)[None, :]
    chosen[first[0]] = select_solutions(
        candidates[first], admissible[first], rows_of(map_distance, first), start, continuity_weight,
        rows_of(collision_free, first))[0]
    if reachable.size == 1:
        return chosen
    before, after = reachable[:-1], reachable[1:]
    num_steps = after.size
    # each later sample against every solution the sample before it might have taken
    table = select_solutions(
        candidates[after], admissible[after], rows_of(map_distance, after), candidates[before],
        continuity_weight, rows_of(collision_free, after))
    walk = table.tolist()
    solution = int(chosen[first[0]])
    path = []
    for step in range(num_steps):
        solution = walk[step][solution]
        path.append(solution)
    chosen[after] = path
    return chosen


def _choose_collision_aware(robot, candidates, admissible, map_distance, continuity_weight, start_previous,
                            avoid_collisions):
    """`_follow_choices` with the cheapest collision-free solution per sample, checked lazily.

    Treats solutions not yet checked as free, checks the winners in one parallel batch, marks those that
    collide and repeats until every winner is known free (or its sample has no free solution). At the
    fixed point each sample holds the cheapest collision-free solution given its predecessor, which is
    what `select_solutions` returns with the full collision mask (as `GhaIkController` uses it), at the
    cost of checking about one configuration per sample instead of eight.

    Returns:
        (chosen (N,), chosen_free (N,) bool or None when collisions are not considered).
    """
    if not avoid_collisions or robot.collision_checker is None:
        return _follow_choices(candidates, admissible, map_distance, continuity_weight, start_previous), None
    known_free = np.zeros(admissible.shape, dtype=bool)
    known_colliding = np.zeros(admissible.shape, dtype=bool)
    while True:
        chosen = _follow_choices(candidates, admissible, map_distance, continuity_weight, start_previous,
                                 collision_free=~known_colliding)
        samples = np.flatnonzero(chosen >= 0)
        solutions = chosen[samples]
        unknown = ~known_free[samples, solutions] & ~known_colliding[samples, solutions]
        if not unknown.any():
            break
        free = robot.collision_free(candidates[samples[unknown], solutions[unknown]])
        known_free[samples[unknown], solutions[unknown]] = free
        known_colliding[samples[unknown], solutions[unknown]] = ~free
        if free.all():  # nothing newly excluded: the choice cannot change
            break
    chosen_free = np.zeros(chosen.size, dtype=bool)
    samples = np.flatnonzero(chosen >= 0)
    chosen_free[samples] = known_free[samples, chosen[samples]]
    return chosen, chosen_free


def _lift_sequence(theta, first_reference, lower, upper):
    """Applies `lift_near` along a sequence: each row nearest the previous one, the first nearest
    `first_reference`, always inside the limits. Vectorised as a cumulative unwrap whose tail is
    shifted by one turn wherever the limits force a wrap."""
    num = theta.shape[0]
    turns = np.empty_like(theta)
    turns[0] = _turns_near(theta[0], first_reference, lower, upper)
    if num > 1:
        increments = np.round((theta[:-1] - theta[1:]) / TWO_PI)
        turns[1:] = turns[0] + np.cumsum(increments, axis=0)
    for _ in range(4 * num + 4):
        value = theta + TWO_PI * turns
        above = value > upper
        below = value < lower
        bad = above | below
        if not bad.any():
            break
        for joint in np.flatnonzero(bad.any(axis=0)):
            index = int(np.argmax(bad[:, joint]))
            turns[index:, joint] += -1.0 if above[index, joint] else 1.0
    return theta + TWO_PI * turns


def _configurations_from_choices(candidates, chosen, first_reference, lower, upper, hold):
    """Joint trajectory from chosen solutions: lifted near each other; samples without a solution hold
    the previous configuration (before the first solution: `hold`, or the first configuration)."""
    num_samples = chosen.size
    reachable = np.flatnonzero(chosen >= 0)
    q = np.empty((num_samples, 6))
    if reachable.size == 0:
        q[:] = hold if hold is not None else 0.0
        return q
    theta = candidates[reachable, chosen[reachable]]
    lifted = _lift_sequence(theta, first_reference, lower, upper)
    # forward fill: sample i takes the configuration of the last reachable sample at or before i
    last = np.maximum.accumulate(np.where(chosen >= 0, np.arange(num_samples), -1))
    position = np.searchsorted(reachable, last)
    q[:] = lifted[np.clip(position, 0, reachable.size - 1)]
    if hold is not None:
        q[last < 0] = hold
    return q


def _held_collision_status(chosen, chosen_free, hold):
    """(N,) int8 collision status of each sample's configuration already known from the picking:
    1 free, 0 colliding, -1 unknown (the verification checks those)."""
    status = np.full(chosen.size, -1, dtype=np.int8)
    if chosen_free is None:
        return status
    reachable = chosen >= 0
    last = np.maximum.accumulate(np.where(reachable, np.arange(chosen.size), -1))
    known = last >= 0
    status[known] = chosen_free[last[known]].astype(np.int8)
    if hold is None:  # before the first solution the first solution's configuration is held
        first = np.flatnonzero(reachable)
        if first.size:
            status[~known] = np.int8(chosen_free[first[0]])
    return status


def _ik_candidates(robot: ReproductionRobot, X_WT):
    Q, valid = robot.arm.ik_world(X_WT)
    return admissible_solutions(Q, valid, robot.lower, robot.upper)


def _resolve_scenario(gha_map, scenario):
    """The scenario to reproduce in: the given one, the map's own, or the file named in its metadata."""
    if scenario is not None:
        return scenario
    if getattr(gha_map, "scenario", None) is not None:
        return gha_map.scenario
    from glfd_drake.scenario import load_scenario
    path = (getattr(gha_map, "metadata", None) or {}).get("scenario_path")
    if not path or not Path(path).exists():
        raise GlfdInputError(f"the map names no scenario file that exists ({path!r}); pass scenario=")
    return load_scenario(path)


def _robot_for(gha_map, scenario, robot, check_collisions):
    if robot is not None:
        return robot
    scenario = _resolve_scenario(gha_map, scenario)
    return ReproductionRobot.from_scenario(scenario, with_collision_checker=check_collisions)


def reproduce(gha_map, trajectory, k: int = 5, thresholds: ReproductionThresholds | None = None, *,
              scenario=None, robot: ReproductionRobot | None = None,
              continuity_weight: float = DEFAULT_CONTINUITY_WEIGHT, initial_configuration=None,
              avoid_collisions: bool = True):
    """Reproduces a tool-pose trajectory on the UR5 following the epsilon-GHA map (the paper's method).

    For every pose: all IK solutions (one batched call), the k nearest R* poses of the map
    (`gha_map.nearest_mapped`), and the solution chosen by `select_solutions` (nearest the map's
    configurations, with the continuity term) among the collision-free ones; each chosen solution then
    takes the 2pi equivalent nearest the previous configuration inside the joint limits (the first:
    nearest its nearest mapped configuration). A pose without an admissible IK solution holds the
    previous configuration and is reported `unreachable`.

    Args:
        gha_map: a `GhaMap` (its R* poses, configurations and grid resolution are used).
        trajectory: a `Demonstration` (or anything with `t` and `poses()`), or a pair (t, X_WT (N,4,4)).
        k: number of nearest R* poses whose configurations the choice compares with.
        thresholds: what counts as reproducible; defaults documented in `ReproductionThresholds`.
        scenario: the map's scenario (default: the map's own, else the one named in its metadata).
        robot: a prebuilt `ReproductionRobot` (saves building a collision checker per call).
        continuity_weight: weight of the continuity term in `select_solutions`.
        initial_configuration: configuration held before the first reachable sample (default: the
            first reachable sample's own configuration).
        avoid_collisions: choose among collision-free solutions (checked lazily, about one check per
            sample); False picks by the map alone (fastest) and leaves collisions to the report.

    Returns:
        (JointTrajectory, ReproductionReport) with method "gha".
    """
    thresholds = thresholds or ReproductionThresholds()
    robot = _robot_for(gha_map, scenario, robot, thresholds.check_collisions)
    robot.sync_objects(gha_map)
    start_time = time.perf_counter()
    t, X_WT = _timed_poses(trajectory)
    candidates, admissible = _ik_candidates(robot, X_WT)
    neighbour_index, _, neighbour_configs = gha_map.nearest_mapped(X_WT, k)
    distance, nearest = map_distances(candidates, np.asarray(neighbour_configs, dtype=float))
    chosen, chosen_free = _choose_collision_aware(
        robot, candidates, admissible, distance, continuity_weight, None, avoid_collisions)
    first_reference = None
    reachable = np.flatnonzero(chosen >= 0)
    if reachable.size:
        first = reachable[0]
        first_reference = neighbour_configs[first, nearest[first, chosen[first]]]
        if not np.all(np.isfinite(first_reference)):
            first_reference = candidates[first, chosen[first]]
    hold = None if initial_configuration is None else np.asarray(initial_configuration, dtype=float)
    q = _configurations_from_choices(candidates, chosen, first_reference, robot.lower, robot.upper, hold)
    pick_time = time.perf_counter() - start_time
    joints = JointTrajectory(t, q)
    report = evaluate_joint_trajectory(
        robot, joints, X_WT, reachable=chosen >= 0, thresholds=thresholds, gha_map=gha_map,
        neighbour_index=np.asarray(neighbour_index), method="gha",
        sample_collision_free=_held_collision_status(chosen, chosen_free, initial_configuration))
    report.timing_s["pick"] = pick_time
    return joints, report


def reproduce_naive(scenario, trajectory, thresholds: ReproductionThresholds | None = None, *,
                    gha_map=None, k: int = 5, robot: ReproductionRobot | None = None,
                    home_configuration=None, avoid_collisions: bool = True):
    """Baseline without a map: IK nearest the previous configuration, starting nearest home.

    What a user does without a map (and what a collision-aware "closest IK solution" does): the
    collision-free solution nearest (Euclidean, ignoring 2pi) the previous configuration, lifted to the
    2pi equivalent nearest it.

    Args:
        scenario: the `Scenario` (kinematics, limits, collision checker, home configuration); may be
            None when `robot` is given.
        trajectory: as for `reproduce`.
        thresholds: as for `reproduce` (the step bound still defaults to the map's epsilon).
        gha_map: optional; when given, the report also says which poses lie outside R*, and objects
            added to the map are collision-checked too.
        k: neighbours used for the outside-region test.
        robot: a prebuilt `ReproductionRobot`.
        home_configuration: start here instead of the scenario's home configuration.
        avoid_collisions: skip colliding solutions (as `reproduce` does).

    Returns:
        (JointTrajectory, ReproductionReport) with method "naive".
    """
    thresholds = thresholds or ReproductionThresholds()
    if robot is None:
        robot = ReproductionRobot.from_scenario(scenario, with_collision_checker=thresholds.check_collisions)
    home = robot.home_configuration if home_configuration is None else np.asarray(home_configuration, float)
    robot.sync_objects(gha_map)
    start_time = time.perf_counter()
    t, X_WT = _timed_poses(trajectory)
    candidates, admissible = _ik_candidates(robot, X_WT)
    chosen, chosen_free = _choose_collision_aware(robot, candidates, admissible, None, 1.0, home,
                                                  avoid_collisions)
    q = _configurations_from_choices(candidates, chosen, home, robot.lower, robot.upper, home)
    pick_time = time.perf_counter() - start_time
    joints = JointTrajectory(t, q)
    neighbour_index = None
    if gha_map is not None:
        neighbour_index = np.asarray(gha_map.nearest_mapped(X_WT, k)[0])
    report = evaluate_joint_trajectory(
        robot, joints, X_WT, reachable=chosen >= 0, thresholds=thresholds, gha_map=gha_map,
        neighbour_index=neighbour_index, method="naive",
        sample_collision_free=_held_collision_status(chosen, chosen_free, home))
    report.timing_s["pick"] = pick_time
    return joints, report


def _equivalent_nodes(solutions, lower, upper):
    """Every 2pi equivalent inside the limits of each of the given solutions.

    Args:
        solutions: (S, 6) wrapped joint angles.
        lower, upper: (6,) joint limits.

    Returns:
        (K, 6) configurations (for the UR5, 32 per solution: two per joint, one for the elbow).
    """
    span = int(np.ceil(max(np.abs(lower).max(), np.abs(upper).max()) / TWO_PI)) + 1
    shifts = np.arange(-span, span + 1)
    per_joint = solutions[:, None, :] + TWO_PI * shifts[None, :, None]  # (S, shifts, 6)
    inside = (per_joint >= lower - 1e-12) & (per_joint <= upper + 1e-12)
    nodes = []
    for row in range(solutions.shape[0]):
        options = [per_joint[row, inside[row, :, joint], joint] for joint in range(6)]
        grids = np.meshgrid(*options, indexing="ij")
        nodes.append(np.stack([grid.reshape(-1) for grid in grids], axis=1))
    return np.concatenate(nodes, axis=0)


def _min_plus_step(cost_before, nodes_before_T, nodes_after_T, scratch):
    """One layer of the DAG sweep for the L-infinity edge cost.

    Returns (best predecessor (Kb,), new cost (Kb,)) of min_a cost_a + max_j |x_aj - x_bj|, computed
    joint by joint on (Ka, Kb) arrays (a reduction over a trailing axis of 6 is several times slower).
    """
    num_before, num_after = nodes_before_T.shape[1], nodes_after_T.shape[1]
    total = np.abs(nodes_before_T[0][:, None] - nodes_after_T[0][None, :])
    temporary = scratch[:num_before * num_after].reshape(num_before, num_after)
    for joint in range(1, 6):
        np.subtract(nodes_before_T[joint][:, None], nodes_after_T[joint][None, :], out=temporary)
        np.abs(temporary, out=temporary)
        np.maximum(total, temporary, out=total)
    total += cost_before[:, None]
    best = np.argmin(total, axis=0)
    return best, total[best, np.arange(num_after)]


def reproduce_optimal(scenario, trajectory, thresholds: ReproductionThresholds | None = None, *,
                      gha_map=None, k: int = 5, robot: ReproductionRobot | None = None):
    """Baseline: the Descartes-style ladder graph, globally optimal for summed L-infinity joint motion.

    Nodes: every admissible IK solution of every sample with every 2pi equivalent inside the joint
    limits (up to 8 x 32 per sample for the UR5); colliding solutions are dropped, except at a sample
    where all of them collide (there they stay, with a penalty of 1e4 rad, and are reported). Edges:
    every node of a sample to every node of the next sample with an admissible solution, cost
    max_j |q_j - q'_j|. The minimum-cost path is found by a dynamic-programming sweep (min-plus
    product per layer, vectorised in numpy) with back pointers; the first layer starts at cost 0 (free
    start, as in Descartes).

    Args:
        scenario, trajectory, thresholds, gha_map, k, robot: as for `reproduce_naive`. The collision
            checker is required (it decides which nodes exist).

    Returns:
        (JointTrajectory, ReproductionReport) with method "optimal".
    """
    thresholds = thresholds or ReproductionThresholds()
    if robot is None:
        robot = ReproductionRobot.from_scenario(scenario, with_collision_checker=True)
    if robot.collision_checker is None:
        raise ValueError("reproduce_optimal needs a collision checker (its nodes are collision-free)")
    robot.sync_objects(gha_map)
    start_time = time.perf_counter()
    t, X_WT = _timed_poses(trajectory)
    candidates, admissible = _ik_candidates(robot, X_WT)
    sample_index, solution_index = np.nonzero(admissible)
    free = np.zeros(admissible.shape, dtype=bool)
    free[sample_index, solution_index] = robot.collision_free(candidates[sample_index, solution_index])
    layers = np.flatnonzero(admissible.any(axis=1))
    q = np.empty((t.size, 6))
    if layers.size == 0:
        q[:] = robot.home_configuration
    else:
        node_configs, node_penalty = [], []
        for sample in layers:
            usable = free[sample] if free[sample].any() else admissible[sample]
            node_configs.append(_equivalent_nodes(candidates[sample, usable], robot.lower, robot.upper))
            node_penalty.append(0.0 if free[sample].any() else _COLLISION_PENALTY)
        transposed = [np.ascontiguousarray(nodes.T) for nodes in node_configs]
        largest = max(nodes.shape[0] for nodes in node_configs)
        scratch = np.empty(largest * largest)
        cost = np.full(node_configs[0].shape[0], node_penalty[0])
        back_pointers = []
        for layer in range(1, layers.size):
            best, cost = _min_plus_step(cost, transposed[layer - 1], transposed[layer], scratch)
            cost = cost + node_penalty[layer]
            back_pointers.append(best)
        node = int(np.argmin(cost))
        path = [node]
        for best in reversed(back_pointers):
            node = int(best[node])
            path.append(node)
        path.reverse()
        lifted = np.stack([node_configs[layer][path[layer]] for layer in range(layers.size)])
        mask = np.zeros(t.size, dtype=bool)
        mask[layers] = True
        last = np.maximum.accumulate(np.where(mask, np.arange(t.size), -1))
        q[:] = lifted[np.clip(np.searchsorted(layers, last), 0, layers.size - 1)]
        q[last < 0] = lifted[0]
    pick_time = time.perf_counter() - start_time
    joints = JointTrajectory(t, q)
    neighbour_index = None
    if gha_map is not None:
        neighbour_index = np.asarray(gha_map.nearest_mapped(X_WT, k)[0])
    reachable = admissible.any(axis=1)
    report = evaluate_joint_trajectory(
        robot, joints, X_WT, reachable=reachable, thresholds=thresholds, gha_map=gha_map,
        neighbour_index=neighbour_index, method="optimal")
    report.timing_s["pick"] = pick_time
    return joints, report


# ----------------------------------------------------------------------------------------------------
# One step at a time (GhaIkController)


def choose_configuration(robot: ReproductionRobot, gha_map, X_WT: np.ndarray, previous: np.ndarray | None,
                         k: int = 5, continuity_weight: float = DEFAULT_CONTINUITY_WEIGHT,
                         avoid_collisions: bool = True):
    """The configuration `reproduce` would choose for one pose, given the previous configuration.

    The same `select_solutions` and `lift_near` as `reproduce`, evaluated for one pose with every
    admissible solution collision-checked (at most eight checks).

    Args:
        robot: the `ReproductionRobot`.
        gha_map: the `GhaMap`.
        X_WT: (4, 4) target TCP pose.
        previous: (6,) the configuration of the last sample that had a solution, or None before any.
        k, continuity_weight, avoid_collisions: as for `reproduce`.

    Returns:
        (q (6,) or None when unreachable, collision_free (bool or None when unknown),
         neighbour_index (k,) the R* neighbours of the pose).
    """
    X = np.asarray(X_WT, dtype=float).reshape(1, 4, 4)
    robot.sync_objects(gha_map)
    candidates, admissible = _ik_candidates(robot, X)
    neighbour_index, _, neighbour_configs = gha_map.nearest_mapped(X, k)
    neighbour_configs = np.asarray(neighbour_configs, dtype=float)
    distance, nearest = map_distances(candidates, neighbour_configs)
    free = None
    if avoid_collisions and robot.collision_checker is not None and admissible.any():
        free = np.zeros(admissible.shape, dtype=bool)
        free[0, admissible[0]] = robot.collision_free(candidates[0, admissible[0]])
    wrapped_previous = None if previous is None else wrapped_difference(np.asarray(previous, float), 0.0)
    solution = int(select_solutions(candidates, admissible, distance,
                                    None if wrapped_previous is None else wrapped_previous[None, :],
                                    continuity_weight, free)[0])
    if solution < 0:
        return None, None, np.asarray(neighbour_index)[0]
    theta = candidates[0, solution]
    if previous is None:
        reference = neighbour_configs[0, nearest[0, solution]]
        if not np.all(np.isfinite(reference)):
            reference = theta
    else:
        reference = np.asarray(previous, dtype=float)
    q = lift_near(theta, reference, robot.lower, robot.upper)
    return q, (None if free is None else bool(free[0, solution])), np.asarray(neighbour_index)[0]


def step_failures(robot: ReproductionRobot, t_previous: float | None, q_previous: np.ndarray | None,
                  p_WT_previous: np.ndarray | None, t: float, q: np.ndarray, X_WT: np.ndarray,
                  reachable: bool, thresholds: ReproductionThresholds | None = None, gha_map=None,
                  neighbour_index: np.ndarray | None = None, collision_free: bool | None = None):
    """The failures `evaluate_joint_trajectory` reports for one sample, given the sample before it.

    Runs the very same verification on the two-sample trajectory (previous, current), so a controller
    stepping through samples reports what the offline report says.

    Returns:
        list of `ReproductionFailure` of the current sample (index 0 or 1 of that small trajectory).
    """
    X = np.asarray(X_WT, dtype=float).reshape(1, 4, 4)
    if t_previous is None:
        joints = JointTrajectory([t], np.asarray(q, dtype=float)[None, :])
        known = np.array([-1 if collision_free is None else int(collision_free)], dtype=np.int8)
        index = None if neighbour_index is None else np.asarray(neighbour_index).reshape(1, -1)
        report = evaluate_joint_trajectory(robot, joints, X, reachable=np.array([reachable]),
                                           thresholds=thresholds, gha_map=gha_map, neighbour_index=index,
                                           sample_collision_free=known)
        return [f for f in report.failures if f.index == 0]
    X_previous = np.eye(4)[None].repeat(2, axis=0)
    X_previous[1] = X[0]
    X_previous[0, :3, 3] = p_WT_previous
    X_previous[0, :3, :3] = X[0, :3, :3]
    joints = JointTrajectory([t_previous, t], np.stack([np.asarray(q_previous, float), np.asarray(q, float)]))
    known = np.array([1, -1 if collision_free is None else int(collision_free)], dtype=np.int8)
    index = None
    if neighbour_index is not None:
        row = np.asarray(neighbour_index).reshape(1, -1)
        index = np.concatenate([row, row])
    report = evaluate_joint_trajectory(robot, joints, X_previous, reachable=np.array([True, reachable]),
                                       thresholds=thresholds, gha_map=gha_map, neighbour_index=index,
                                       sample_collision_free=known)
    return [f for f in report.failures if f.index == 1]


# ----------------------------------------------------------------------------------------------------
# Verification (the same for every method)


def resolved_thresholds(thresholds: ReproductionThresholds, robot: ReproductionRobot, gha_map=None) -> dict:
    """The thresholds with every None replaced by the number it stands for."""
    grid = getattr(gha_map, "grid_resolution", None) if gha_map is not None else None
    return {
        "max_joint_step": float(thresholds.max_joint_step if thresholds.max_joint_step is not None
                                else _map_epsilon(gha_map, robot)),
        "step_bound_grows_with_distance": bool(thresholds.step_bound_grows_with_distance),
        "ball_radius": float(_map_parameter(gha_map, "ball_radius", robot.ball_radius)),
        "velocity_scale": float(thresholds.velocity_scale),
        "max_tracking_error_m": float(thresholds.max_tracking_error_m),
        "max_tracking_error_rad": float(thresholds.max_tracking_error_rad),
        "region_tolerance_m": None if grid is None and thresholds.region_tolerance_m is None else float(
            thresholds.region_tolerance_m if thresholds.region_tolerance_m is not None else grid),
        "region_tolerance_rad": float(thresholds.region_tolerance_rad if thresholds.region_tolerance_rad
                                      is not None else 0.6 * robot.min_tilt_rad),
        "require_inside_region": bool(thresholds.require_inside_region),
        "check_collisions": bool(thresholds.check_collisions and robot.collision_checker is not None),
        "collision_step_rad": float(thresholds.collision_step_rad if thresholds.collision_step_rad
                                    is not None else robot.edge_step),
    }


def _map_parameter(gha_map, name, default):
    """A map parameter (`epsilon`, `ball_radius`) from the map's metadata, else `default`."""
    metadata = getattr(gha_map, "metadata", None) or {}
    parameters = metadata.get("map_params")
    if isinstance(parameters, dict) and name in parameters:
        return float(parameters[name])
    return default


def _map_epsilon(gha_map, robot):
    return _map_parameter(gha_map, "epsilon", robot.epsilon)


def step_bounds(X_WT: np.ndarray, resolved: dict) -> np.ndarray:
    """(N-1,) per-step joint step bound: epsilon, grown by |dp|/r for samples farther apart than r."""
    bound = np.full(max(X_WT.shape[0] - 1, 0), resolved["max_joint_step"])
    if resolved["step_bound_grows_with_distance"] and bound.size:
        spacing = np.linalg.norm(np.diff(X_WT[:, :3, 3], axis=0), axis=1)
        bound = bound * np.maximum(1.0, spacing / resolved["ball_radius"])
    return bound


def interpolated_motion(q_from: np.ndarray, q_to: np.ndarray, step: float):
    """Interior configurations of the straight joint motions q_from[i] -> q_to[i].

    Each motion is cut into ceil(L-infinity length / step) equal pieces.

    Returns:
        (configs (M, 6), motion (M,) index of the motion each belongs to, fraction (M,) along it).
    """
    length = np.abs(q_to - q_from).max(axis=1) if q_from.size else np.zeros(0)
    pieces = np.maximum(1, np.ceil(length / step - 1e-9)).astype(int)
    interior = pieces - 1
    motion = np.repeat(np.arange(q_from.shape[0]), interior)
    if motion.size == 0:
        return np.zeros((0, 6)), motion, np.zeros(0)
    offsets = np.arange(motion.size) - np.repeat(np.cumsum(interior) - interior, interior) + 1
    fraction = offsets / pieces[motion]
    configs = q_from[motion] + fraction[:, None] * (q_to[motion] - q_from[motion])
    return configs, motion, fraction


def inside_region(gha_map, X_WT: np.ndarray, neighbour_index: np.ndarray, tolerance_m: float,
                  tolerance_rad: float):
    """Whether each pose has one of its nearest R* poses within the position and tool-axis tolerances.

    Returns:
        (inside (N,) bool, distance (N,) m: position distance to the nearest R* neighbour).
    """
    index = np.asarray(neighbour_index, dtype=int).reshape(X_WT.shape[0], -1)
    valid = index >= 0
    safe = np.where(valid, index, 0)
    positions = np.asarray(gha_map.poses)[safe][..., :3, 3]
    axes = np.asarray(gha_map.poses)[safe][..., :3, 2]
    distance = np.linalg.norm(positions - X_WT[:, None, :3, 3], axis=2)
    cosine = np.einsum("nkj,nj->nk", axes, X_WT[:, :3, 2])
    angle = np.arccos(np.clip(cosine, -1.0, 1.0))
    close = valid & (distance <= tolerance_m + 1e-9) & (angle <= tolerance_rad + 1e-9)
    distance = np.where(valid, distance, np.inf)
    return close.any(axis=1), distance.min(axis=1)


def evaluate_joint_trajectory(robot: ReproductionRobot, joints: JointTrajectory, X_WT: np.ndarray, *,
                              reachable: np.ndarray | None = None,
                              thresholds: ReproductionThresholds | None = None, gha_map=None,
                              neighbour_index: np.ndarray | None = None, k: int = 5,
                              method: str = "gha",
                              sample_collision_free: np.ndarray | None = None) -> ReproductionReport:
    """Verifies a joint trajectory against its tool-pose targets; every method's report comes from here.

    Checks, per sample i (steps are from sample i-1 to i):
      - unreachable: `reachable[i]` is False (no admissible IK solution; the arm held still);
      - large_configuration_change: L-infinity step > `step_bounds` (epsilon, grown beyond r);
      - velocity_limit: |dq_j| / dt > velocity_scale * velocity_j for some joint;
      - tracking_error: FK(q_i) farther than 1 mm / 0.5 deg from the target (reachable samples);
      - collision: q_i, or an interior point of the straight joint motion from q_{i-1} (interpolated at
        `collision_step_rad`), collides according to the scenario's collision checker;
      - outside_region: with a map, none of the nearest R* poses within the grid resolution / tilt/2.

    Args:
        robot: the `ReproductionRobot` (kinematics, limits, collision checker).
        joints: the joint trajectory to check.
        X_WT: (N, 4, 4) the target TCP poses.
        reachable: (N,) bool; default: FK tracking within thresholds decides.
        thresholds: `ReproductionThresholds`.
        gha_map: optional map for the region test and the epsilon default.
        neighbour_index: (N, k) R* neighbours from `nearest_mapped` (computed when None and map given).
        k: neighbours for the region test when they are computed here.
        method: label stored in the report.
        sample_collision_free: (N,) int8, the collision status of the sample configurations already
            checked while picking (1 free, 0 colliding, -1 unknown = check here).

    Returns:
        The `ReproductionReport`.
    """
    start_time = time.perf_counter()
    thresholds = thresholds or ReproductionThresholds()
    resolved = resolved_thresholds(thresholds, robot, gha_map)
    t, q = joints.t, joints.q
    num_samples = t.size
    failures: list[ReproductionFailure] = []

    def add(indices, reason, joint=None, value=None):
        for position, index in enumerate(np.atleast_1d(indices)):
            failures.append(ReproductionFailure(
                index=int(index), t=float(t[index]), reason=reason,
                joint=None if joint is None else int(np.atleast_1d(joint)[position]),
                value=None if value is None else float(np.atleast_1d(value)[position])))

    # tracking
    X_fk = robot.arm.fk_world(q)
    position_error = np.linalg.norm(X_fk[:, :3, 3] - X_WT[:, :3, 3], axis=1)
    relative = np.einsum("nji,njk->nik", X_fk[:, :3, :3], X_WT[:, :3, :3])
    # angle = atan2(sin, cos) from the skew and trace parts: accurate near 0, where arccos is not
    skew = np.stack([relative[:, 2, 1] - relative[:, 1, 2], relative[:, 0, 2] - relative[:, 2, 0],
                     relative[:, 1, 0] - relative[:, 0, 1]], axis=1)
    rotation_error = np.arctan2(0.5 * np.linalg.norm(skew, axis=1),
                                0.5 * (np.einsum("nii->n", relative) - 1.0))
    tracking_ok = (position_error <= resolved["max_tracking_error_m"]) & (
        rotation_error <= resolved["max_tracking_error_rad"])
    if reachable is None:
        reachable = tracking_ok
    reachable = np.asarray(reachable, dtype=bool)
    add(np.flatnonzero(~reachable), ReproductionStatus.UNREACHABLE.reason)
    tracked = reachable & ~tracking_ok
    add(np.flatnonzero(tracked), ReproductionStatus.TRACKING_ERROR.reason, value=position_error[tracked])

    # steps and speeds
    dq = np.diff(q, axis=0)
    step = np.abs(dq).max(axis=1) if num_samples > 1 else np.zeros(0)
    step_joint = np.abs(dq).argmax(axis=1) if num_samples > 1 else np.zeros(0, dtype=int)
    bounds = step_bounds(X_WT, resolved)
    large = np.flatnonzero(step > bounds + 1e-12)
    add(large + 1, ReproductionStatus.LARGE_CONFIGURATION_CHANGE.reason, step_joint[large], step[large])
    ratio = np.abs(dq) / np.diff(t)[:, None] / robot.velocity[None, :] if num_samples > 1 else np.zeros((0, 6))
    ratio_max = ratio.max(axis=1) if num_samples > 1 else np.zeros(0)
    fast = np.flatnonzero(ratio_max > resolved["velocity_scale"] + 1e-12)
    add(fast + 1, ReproductionStatus.VELOCITY_LIMIT.reason, ratio.argmax(axis=1)[fast], ratio_max[fast])

    # collisions along the path
    colliding_samples = np.zeros(0, dtype=int)
    if resolved["check_collisions"]:
        known = (np.full(num_samples, -1, dtype=np.int8) if sample_collision_free is None
                 else np.asarray(sample_collision_free, dtype=np.int8))
        free_sample = known == 1
        unknown = np.flatnonzero(known < 0)
        free_sample[unknown] = robot.collision_free(q[unknown])
        interior, motion, fraction = interpolated_motion(q[:-1], q[1:], resolved["collision_step_rad"])
        free_interior = robot.collision_free(interior)
        first_fraction = np.where(free_sample, np.inf, 1.0)
        hits = ~free_interior
        if hits.any():
            np.minimum.at(first_fraction, motion[hits] + 1, fraction[hits])
        colliding_samples = np.flatnonzero(np.isfinite(first_fraction))
        add(colliding_samples, ReproductionStatus.COLLISION.reason, value=first_fraction[colliding_samples])
        # name the bodies at the first sample of each run of colliding samples (a few Drake queries)
        starts = colliding_samples[np.r_[True, np.diff(colliding_samples) > 1]] if colliding_samples.size else []
        described = {}
        for index in list(starts)[:20]:
            at = q[index] if not free_sample[index] else (
                q[index - 1] + first_fraction[index] * (q[index] - q[index - 1]))
            described[int(index)] = robot.describe_collision(at)
        run_start = {}
        for index in colliding_samples:  # every sample of a run of colliding samples quotes its first
            run_start[int(index)] = run_start.get(int(index) - 1, int(index))
        for failure in failures:
            if failure.reason == "collision" and described.get(run_start.get(failure.index)):
                failure.detail = described[run_start[failure.index]]

    # region
    if gha_map is not None and resolved["region_tolerance_m"] is not None:
        if neighbour_index is None:
            neighbour_index = np.asarray(gha_map.nearest_mapped(X_WT, k)[0])
        inside, distance = inside_region(gha_map, X_WT, neighbour_index, resolved["region_tolerance_m"],
                                         resolved["region_tolerance_rad"])
        outside = np.flatnonzero(~inside)
        add(outside, ReproductionStatus.OUTSIDE_REGION.reason, value=np.where(
            np.isfinite(distance[outside]), distance[outside], -1.0))

    failures.sort(key=lambda f: (f.index, [s.reason for s in STATUS_PRIORITY].index(f.reason)))
    counting = [f for f in failures if resolved["require_inside_region"] or f.reason != "outside_region"]
    report = ReproductionReport(
        reproducible=not counting,
        max_joint_step=float(step.max()) if step.size else 0.0,
        max_tracking_error_m=float(position_error[reachable].max()) if reachable.any() else 0.0,
        max_tracking_error_rad=float(rotation_error[reachable].max()) if reachable.any() else 0.0,
        collisions=int(colliding_samples.size),
        failures=failures,
        method=method,
        num_samples=int(num_samples),
        max_joint_velocity_ratio=float(ratio_max.max()) if ratio_max.size else 0.0,
        summed_joint_motion=float(step.sum()) if step.size else 0.0,
        joint_step_bound=resolved["max_joint_step"],
        thresholds=resolved,
    )
    report.timing_s["verify"] = time.perf_counter() - start_time
    return report


def primary_status(reasons) -> ReproductionStatus:
    """The single status code for a set of reason words (first in `STATUS_PRIORITY`), OK when empty."""
    reasons = set(reasons)
    for status in STATUS_PRIORITY:
        if status.reason in reasons:
            return status
    return ReproductionStatus.OK


def per_sample_status(report: ReproductionReport) -> np.ndarray:
    """(N,) int status code per sample from a report, as `GhaIkController` would output it."""
    reasons = [set() for _ in range(report.num_samples)]
    for failure in report.failures:
        reasons[failure.index].add(failure.reason)
    return np.array([int(primary_status(r)) for r in reasons], dtype=int)
