"""Retiming a reproduced joint path to the robot's joint velocity and acceleration limits (and a tool speed).

A reproduction is checked at the demonstrated timing; a person's demonstration is often faster than the
robot may move. Retiming keeps the path (the sequence of configurations) and changes only when each point
of it is reached: at the demonstrated speed wherever the robot allows, slower only where a limit binds.

The path is the C2 cubic spline through the chosen configurations, parameterised by the demonstration's own
clock s (seconds). Drake's `Toppra` (time-optimal path parameterisation by reachability analysis) finds
s(t) under the joint velocity and acceleration limits, starting and ending at rest. Toppra alone would
make the motion as fast as possible everywhere; we want no faster than demonstrated. Toppra bounds the
speed of each path coordinate, so the path gets a seventh, virtual coordinate c(s) whose rate is
c'(s) = max(1 / max_speedup, |dp_WT/ds| / tool_speed): its velocity limit of 1 is exactly
ds/dt <= max_speedup (1: the demonstrated speed) and |dp_WT/dt| <= tool_speed, and its acceleration is
left free. The solution is then the fastest timing that is never faster than the demonstration.

Toppra enforces the limits at its grid points; between them the speeds and accelerations can exceed
them slightly. The retimed trajectory is therefore sampled at the robot's servo period, checked by
finite differences (with the robot at rest before the first and after the last sample, as a `servoj`
stream or a trajectory controller sees it), and re-solved with the violated joints' limits tightened by
the violation until every limit holds.

This module is a numerical core (numpy/scipy and Drake's Toppra, imported lazily for start-up time);
the CLI, the reproduction diagram and the robot-program writers consume its `Retiming`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.interpolate

from glfd_drake.errors import GlfdInputError
from glfd_drake.reproduction.joint_trajectory import JointTrajectory
from glfd_drake.reproduction.report import JOINT_NAMES, ReproductionReport, ReproductionStatus

#: A grid point of the path counts as slowed when ds/dt is below max_speedup by more than this fraction.
SLOWED_TOLERANCE = 1.0e-3
#: A limit counts as active on a slowed part when some grid point or interval of it uses this fraction.
ACTIVE_FRACTION = 0.98
#: Finite differences may exceed a limit by this fraction (floating point) and still count as within it.
LIMIT_TOLERANCE = 1.0e-9
#: Extra tightening (fraction) applied with each re-solve, so a violation is not chased in tiny steps.
_TIGHTENING_MARGIN = 2.0e-3
#: Toppra's solution may be stretched in time by up to this fraction to keep the limits between its grid
#: points (a uniform slow-down of a few per mille costs less than another solve); beyond, it is solved again.
STRETCH_LIMIT = 0.02
_MAX_STRETCHES = 6
#: Step (rad, scaled by the path direction) of the central difference giving the tool's speed along s.
_TOOL_DIFFERENCE_STEP = 1.0e-6
#: Length of the extra last grid interval, as a fraction of the one before (`_with_short_last_interval`).
_LAST_INTERVAL_FRACTION = 1.0e-3


@dataclass(frozen=True)
class RetimingLimits:
    """What the retimed motion must keep to.

    Attributes:
        velocity: (6,) joint velocity limits, rad/s.
        acceleration: (6,) joint acceleration limits, rad/s^2.
        tool_speed: optional limit on the TCP's translational speed, m/s (a process limit, e.g. a weld's
            travel speed); needs the arm's kinematics.
        max_speedup: how much faster than demonstrated the motion may run (1: never faster).
    """

    velocity: np.ndarray
    acceleration: np.ndarray
    tool_speed: float | None = None
    max_speedup: float = 1.0

    def __post_init__(self):
        for name in ("velocity", "acceleration"):
            value = np.asarray(getattr(self, name), dtype=float).reshape(-1)
            if value.shape != (6,) or not np.all(np.isfinite(value)) or not np.all(value > 0.0):
                raise GlfdInputError(f"retiming {name} limits must be 6 positive numbers, got {value.tolist()}")
            object.__setattr__(self, name, value)
        if self.tool_speed is not None:
            if not (math.isfinite(self.tool_speed) and self.tool_speed > 0.0):
                raise GlfdInputError(f"tool speed limit must be a positive number of m/s, got {self.tool_speed}")
            object.__setattr__(self, "tool_speed", float(self.tool_speed))
        if not (math.isfinite(self.max_speedup) and self.max_speedup > 0.0):
            raise GlfdInputError(f"max_speedup must be positive, got {self.max_speedup}")

    @classmethod
    def for_robot(cls, robot, tool_speed: float | None = None, max_speedup: float = 1.0) -> RetimingLimits:
        """The limits of a `ReproductionRobot` (its arm's `UrParameters`), plus an optional tool speed."""
        if robot.acceleration is None:
            raise GlfdInputError(
                f"the robot model {robot.arm.params.name!r} has no joint acceleration limits "
                "(UrParameters.acceleration); give them explicitly to retime"
            )
        return cls(robot.velocity, robot.acceleration, tool_speed=tool_speed, max_speedup=max_speedup)

    def to_dict(self) -> dict:
        return {
            "velocity": self.velocity.tolist(),
            "acceleration": self.acceleration.tolist(),
            "tool_speed": self.tool_speed,
            "max_speedup": self.max_speedup,
        }


@dataclass(frozen=True)
class TimeScaling:
    """s(t): the demonstration's clock s as a function of the retimed clock t, from Toppra's solution.

    Piecewise quadratic in t (constant ds2/dt2 between grid points), so ds/dt is piecewise linear and
    continuous. Before the start s is 0; after the end s stays at its end (the motion has stopped).

    Attributes:
        t: (M,) retimed times of the grid points, from 0.
        s: (M,) the grid points (demonstration clock, from 0).
        rate: (M,) ds/dt at the grid points.
    """

    t: np.ndarray
    s: np.ndarray
    rate: np.ndarray

    @property
    def duration(self) -> float:
        """Retimed duration, s."""
        return float(self.t[-1] - self.t[0])

    def stretched(self, factor: float) -> TimeScaling:
        """The same motion `factor` times slower (factor >= 1): s(t / factor)."""
        return self if factor == 1.0 else TimeScaling(self.t * factor, self.s, self.rate / factor)

    def path_rate(self, t) -> np.ndarray:
        """ds/dt at retimed times t (0 outside the motion when it starts and ends at rest)."""
        t = np.asarray(t, dtype=float)
        inside = (t >= self.t[0]) & (t <= self.t[-1])
        return np.where(inside, np.interp(t, self.t, self.rate), 0.0)

    def path_time(self, t) -> np.ndarray:
        """s at retimed times t (the exact integral of `path_rate`)."""
        t = np.clip(np.asarray(t, dtype=float), self.t[0], self.t[-1])
        index = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.t) - 2)
        step = self.t[index + 1] - self.t[index]
        tau = t - self.t[index]
        slope = np.where(step > 0.0, (self.rate[index + 1] - self.rate[index]) / np.where(step > 0, step, 1.0), 0.0)
        return self.s[index] + self.rate[index] * tau + 0.5 * slope * tau**2

    def to_dict(self) -> dict:
        return {"t": self.t.tolist(), "s": self.s.tolist(), "rate": self.rate.tolist()}

    @classmethod
    def from_dict(cls, data: dict) -> TimeScaling:
        return cls(*(np.asarray(data[name], dtype=float) for name in ("t", "s", "rate")))


@dataclass(frozen=True)
class SlowedPart:
    """A stretch of the path that the retiming runs slower than demonstrated, and why.

    Attributes:
        original_start, original_end: the stretch on the demonstration's clock, s from its start.
        start, end: the same stretch on the retimed clock, s.
        limits: the limits active there, e.g. ("wrist 3 velocity", "elbow acceleration", "tool speed",
            "start at rest").
    """

    original_start: float
    original_end: float
    start: float
    end: float
    limits: tuple[str, ...]

    @property
    def slowdown(self) -> float:
        """Retimed duration over demonstrated duration of the stretch (2.0: it takes twice as long)."""
        original = self.original_end - self.original_start
        return (self.end - self.start) / original if original > 0 else math.inf

    def to_dict(self) -> dict:
        return {**dataclasses.asdict(self), "limits": list(self.limits), "slowdown": self.slowdown}

    def words(self) -> str:
        return (
            f"t={self.original_start:.2f}-{self.original_end:.2f} s of the demonstration -> "
            f"{self.start:.2f}-{self.end:.2f} s: {self.slowdown:.2f}x slower ({', '.join(self.limits) or 'no limit'})"
        )


@dataclass
class Retiming:
    """A retimed joint trajectory and what the retiming did.

    Attributes:
        joints: the retimed `JointTrajectory`, sampled every `sample_period` from t = 0, at rest at both
            ends (its last sample is at or after the motion's end, holding the final configuration).
        path_times: (K,) the demonstration-clock time s of each retimed sample.
        time_scaling: s(t), for a `CdmpRollout` to replay the motion at the retimed speed.
        original_duration: the demonstrated duration, s.
        duration: the retimed duration, s (`time_scaling.duration`).
        uniform_duration: the duration of the slowest uniform time scaling of the same path that keeps
            every limit (the peer the retiming is compared with; the retiming is never slower).
        parts: the `SlowedPart`s, in order.
        limits: the limits asked for.
        velocity_ratio, acceleration_ratio: (6,) largest finite-difference joint speed / acceleration of
            `joints` over the limit (<= 1).
        tool_speed: largest finite-difference TCP speed of `joints`, m/s (None without the arm).
        path_deviation_rad: largest joint-space distance (L-infinity) between the spline path and the
            straight joint motions between consecutive original samples.
        path_deviation_m: the same in TCP position (with the arm), m.
        sample_period: spacing of `joints`, s.
        gridpoints: Toppra grid points on the path.
        solves: Toppra solves needed (1 unless limits had to be tightened between grid points).
        stretch: how much Toppra's last solution was slowed uniformly to keep the limits between its grid
            points (1: not at all; at most 1 + `STRETCH_LIMIT`, else the limits are tightened and solved again).
        seconds: wall time of the retiming.
    """

    joints: JointTrajectory
    path_times: np.ndarray
    time_scaling: TimeScaling
    original_duration: float
    duration: float
    uniform_duration: float
    parts: list[SlowedPart]
    limits: RetimingLimits
    velocity_ratio: np.ndarray
    acceleration_ratio: np.ndarray
    tool_speed: float | None
    path_deviation_rad: float
    path_deviation_m: float | None
    sample_period: float
    gridpoints: int
    solves: int
    stretch: float = 1.0
    seconds: float = 0.0
    extra: dict = field(default_factory=dict)

    @property
    def slowdown(self) -> float:
        """Retimed over demonstrated duration."""
        return self.duration / self.original_duration if self.original_duration > 0 else math.inf

    def summary(self) -> dict:
        """The retiming as JSON-ready numbers (the report's ``retiming`` field)."""
        return {
            "original_duration": self.original_duration,
            "duration": self.duration,
            "slowdown": self.slowdown,
            "uniform_duration": self.uniform_duration,
            "parts": [part.to_dict() for part in self.parts],
            "limits": self.limits.to_dict(),
            "max_velocity_ratio": float(self.velocity_ratio.max()),
            "max_acceleration_ratio": float(self.acceleration_ratio.max()),
            "max_tool_speed": self.tool_speed,
            "path_deviation_rad": self.path_deviation_rad,
            "path_deviation_m": self.path_deviation_m,
            "sample_period": self.sample_period,
            "num_samples": len(self.joints),
            "gridpoints": self.gridpoints,
            "solves": self.solves,
            "stretch": self.stretch,
        }

    def describe(self, max_parts: int = 10) -> str:
        return describe_retiming(self.summary(), max_parts)


def describe_retiming(summary: dict, max_parts: int = 10) -> str:
    """The retiming summary (`Retiming.summary`, or a report's ``retiming`` field) in words."""
    lines = [
        f"retimed to the robot's limits: {summary['original_duration']:.3f} s -> {summary['duration']:.3f} s "
        f"({summary['slowdown']:.2f}x; a uniform slow-down would take {summary['uniform_duration']:.3f} s); "
        f"joint speed {summary['max_velocity_ratio']:.2f}x, acceleration {summary['max_acceleration_ratio']:.2f}x "
        f"the limits"
        + (f", tool {summary['max_tool_speed']:.3f} m/s" if summary.get("max_tool_speed") is not None else "")
    ]
    parts = summary["parts"]
    for part in parts[:max_parts]:
        lines.append("  slowed " + SlowedPart(**{k: part[k] for k in _PART_FIELDS}).words())
    if len(parts) > max_parts:
        lines.append(f"  ... and {len(parts) - max_parts} more slowed parts")
    if not parts:
        lines.append("  not slowed anywhere: the demonstrated timing is within every limit")
    return "\n".join(lines)


_PART_FIELDS = ("original_start", "original_end", "start", "end", "limits")


# ------------------------------------------------------------------------------------------------------------
# The path


def joint_path(joints: JointTrajectory):
    """The C2 cubic spline (not-a-knot) through the configurations, over the demonstration clock from 0.

    Returns:
        (spline: `scipy.interpolate.CubicSpline` q(s), (N,) knots s).
    """
    s = joints.t - joints.t[0]
    if len(joints) == 2:  # a straight joint motion: the spline is that line
        return scipy.interpolate.make_interp_spline(s, joints.q, k=1), s
    return scipy.interpolate.CubicSpline(s, joints.q, bc_type="not-a-knot"), s


def _derivative(spline, s, order):
    """spline's derivative of `order` at s (a linear spline has no second derivative: zero)."""
    if order == 2 and getattr(spline, "k", 3) == 1:
        return np.zeros((np.size(s), 6))
    return spline(s, order)


def _tool_speed_along_path(arm, spline, s) -> np.ndarray:
    """|dp_WT/ds| at s (m per second of the demonstration clock), by a central difference along q'(s)."""
    q = spline(s)
    dq = _derivative(spline, s, 1)
    step = _TOOL_DIFFERENCE_STEP
    forward = arm.fk_world(q + step * dq)[:, :3, 3]
    backward = arm.fk_world(q - step * dq)[:, :3, 3]
    return np.linalg.norm(forward - backward, axis=1) / (2.0 * step)


@functools.cache
def _toppra_plant(num_coordinates: int):
    """A plant of `num_coordinates` prismatic joints: Toppra needs one whose positions match the path.

    Joint velocity and acceleration limits only read the path's derivatives, so the plant's kinematics
    never matter; the scene's plant would not do, because the path has the virtual clock coordinate.
    """
    from pydrake.multibody.plant import MultibodyPlant  # lazy: pydrake (start-up time)
    from pydrake.multibody.tree import PrismaticJoint, SpatialInertia, UnitInertia

    plant = MultibodyPlant(0.0)
    for index in range(num_coordinates):
        body = plant.AddRigidBody(f"coordinate_{index}", SpatialInertia(1.0, np.zeros(3), UnitInertia(1.0, 1.0, 1.0)))
        plant.AddJoint(PrismaticJoint(f"coordinate_{index}", plant.world_frame(), body.body_frame(), [1.0, 0.0, 0.0]))
    plant.Finalize()
    return plant


def _drake_path(s, spline, clock_rate):
    """The 7-row Drake path [q(s); c(s)]: the joint spline exactly, and the clock c with c'(s) linear."""
    from pydrake.trajectories import PiecewisePolynomial  # lazy: pydrake (start-up time)

    q = spline(s)
    dq = _derivative(spline, s, 1)
    clock = np.concatenate([[0.0], np.cumsum(0.5 * (clock_rate[1:] + clock_rate[:-1]) * np.diff(s))])
    if getattr(spline, "k", 3) == 1:
        return PiecewisePolynomial.FirstOrderHold(s, np.vstack([q.T, clock]))
    return PiecewisePolynomial.CubicHermite(s, np.vstack([q.T, clock]), np.vstack([dq.T, clock_rate]))


def _solve_toppra(path, gridpoints, velocity, acceleration, collocation=False):
    """Drake's Toppra on the path: joint limits on the six joints, ds/dt <= 1/c'(s) on the clock.

    Returns:
        The `PiecewisePolynomial` s(t), or None when Toppra finds no parameterisation.
    """
    from pydrake.multibody.optimization import Toppra, ToppraDiscretization  # lazy: pydrake (start-up time)

    discretization = ToppraDiscretization.kCollocation if collocation else ToppraDiscretization.kInterpolation
    toppra = Toppra(path, _toppra_plant(7), gridpoints)
    toppra.AddJointVelocityLimit(np.r_[-velocity, -1.0], np.r_[velocity, 1.0])
    toppra.AddJointAccelerationLimit(np.r_[-acceleration, -np.inf], np.r_[acceleration, np.inf], discretization)
    solution = toppra.SolvePathParameterization(0.0, 0.0)
    if solution is None or not math.isfinite(solution.end_time()):
        return None
    return solution


def _default_gridpoints(path):
    from pydrake.multibody.optimization import CalcGridPointsOptions, Toppra  # lazy: pydrake (start-up time)

    return np.asarray(Toppra.CalcGridPoints(path, CalcGridPointsOptions()), dtype=float).reshape(-1)


def _with_short_last_interval(gridpoints: np.ndarray) -> np.ndarray:
    """The grid with one more point just before the end (at 1/1000 of the last interval).

    Drake's Toppra does not enforce the acceleration limits at the far end of its last interval, where the
    motion comes to rest; with a very short last interval the near end's constraint stands in for it.
    """
    if gridpoints.size < 2:
        return gridpoints
    extra = gridpoints[-1] - _LAST_INTERVAL_FRACTION * (gridpoints[-1] - gridpoints[-2])
    return np.r_[gridpoints[:-1], extra, gridpoints[-1]]


@contextlib.contextmanager
def _drake_errors_muted(muted: bool):
    """Silences Drake's log (Toppra logs an ERROR line when a solve fails) while `muted`."""
    logger = logging.getLogger("drake")
    level = logger.level
    if muted:
        logger.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        if muted:
            logger.setLevel(level)


def _solve_with_fallbacks(path, gridpoints, s_knots, velocity, acceleration):
    """Toppra on the given grid; if it fails (its LPs are not always feasible numerically), on the knots,
    then with the collocation discretisation. Returns (solution, grid used)."""
    attempts = [(gridpoints, False)]
    knots = _with_short_last_interval(s_knots)
    if knots.size != gridpoints.size or not np.array_equal(knots, gridpoints):
        attempts.append((knots, False))
    attempts.append((knots, True))
    for number, (grid, collocation) in enumerate(attempts):
        last = number == len(attempts) - 1
        with _drake_errors_muted(not last):  # a failure with a fallback left is no error for the user
            solution = _solve_toppra(path, grid, velocity, acceleration, collocation)
        if solution is not None:
            return solution, grid
    raise GlfdInputError(
        "Toppra found no timing of the path within the joint limits (a path that needs an instantaneous "
        "change of direction, e.g. a held sample followed by a jump)"
    )


def _time_scaling_from(solution) -> TimeScaling:
    breaks = np.asarray(solution.get_segment_times(), dtype=float)
    s = np.asarray(solution.vector_values(breaks), dtype=float).reshape(-1)
    rate = np.asarray(solution.derivative(1).vector_values(breaks), dtype=float).reshape(-1)
    rate[-1] = max(rate[-1], 0.0)
    return TimeScaling(breaks - breaks[0], s, np.maximum(rate, 0.0))


@dataclass(frozen=True)
class _Samples:
    """A time scaling sampled at the servo period, and how close to the limits the samples come."""

    t: np.ndarray
    path_times: np.ndarray
    q: np.ndarray
    velocity_ratio: np.ndarray
    acceleration_ratio: np.ndarray
    tool_speed: float | None
    tool_ratio: float

    @property
    def worst(self) -> float:
        return max(float(self.velocity_ratio.max()), float(self.acceleration_ratio.max()), self.tool_ratio)


def _sample(scaling, spline, period, original_duration, arm, limits) -> _Samples:
    count = int(math.ceil(scaling.duration / period - 1e-9)) + 1
    t = np.arange(count) * period
    path_times = np.clip(scaling.path_time(t), 0.0, original_duration)
    q = spline(path_times)
    velocity_ratio, acceleration_ratio = finite_difference_ratios(q, period, limits.velocity, limits.acceleration)
    tool_speed = tool_speed_of(arm, q, period) if arm is not None else None
    tool_ratio = tool_speed / limits.tool_speed if limits.tool_speed is not None else 0.0
    return _Samples(t, path_times, q, velocity_ratio, acceleration_ratio, tool_speed, tool_ratio)


def finite_difference_ratios(q: np.ndarray, period: float, velocity: np.ndarray, acceleration: np.ndarray):
    """(6,) largest |dq/dt| / velocity and |d2q/dt2| / acceleration of samples `period` apart.

    The robot is at rest before the first and after the last sample (each is held one period), which is
    how a `servoj` stream after a `movej`, or a trajectory controller, starts and stops.
    """
    padded = np.vstack([q[:1], q, q[-1:]])
    speed = np.abs(np.diff(padded, axis=0)) / period
    accel = np.abs(np.diff(padded, n=2, axis=0)) / period**2
    return speed.max(axis=0) / velocity, accel.max(axis=0) / acceleration


def tool_speed_of(arm, q: np.ndarray, period: float) -> float:
    """Largest finite-difference TCP speed (m/s) of samples `period` apart."""
    p = arm.fk_world(q)[:, :3, 3]
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).max() / period) if len(q) > 1 else 0.0


# ------------------------------------------------------------------------------------------------------------
# Retiming


def retime(
    joints: JointTrajectory,
    limits: RetimingLimits,
    *,
    arm=None,
    sample_period: float | None = None,
    gridpoints=None,
    max_solves: int = 6,
) -> Retiming:
    """Retimes a joint trajectory: same path, as fast as demonstrated where the limits allow, slower where not.

    Args:
        joints: the reproduced `JointTrajectory` (at least two samples).
        limits: the `RetimingLimits` (`RetimingLimits.for_robot(robot)` for the robot's own).
        arm: the `UrArm` (FK of the TCP): needed for `limits.tool_speed`; also reports the path's
            deviation in metres.
        sample_period: spacing of the retimed samples, s (default: the median spacing of `joints`; the
            CLI uses the robot controller's servo period).
        gridpoints: Toppra grid points on the demonstration clock from 0 (default: Drake's
            `Toppra.CalcGridPoints` with its default options).
        max_solves: Toppra solves allowed to tighten the limits between grid points.

    Returns:
        The `Retiming`.

    Raises:
        GlfdInputError: fewer than two samples, a tool-speed limit without the arm, a bad sample period,
            or no timing within the limits (Toppra finds none, or the limits cannot be met by tightening).
    """
    start_time = time.perf_counter()
    if len(joints) < 2:
        raise GlfdInputError(f"retiming needs at least two samples, got {len(joints)}")
    if limits.tool_speed is not None and arm is None:
        raise GlfdInputError("a tool speed limit needs the arm's kinematics (arm=)")
    if sample_period is None:
        sample_period = float(np.median(np.diff(joints.t)))
    if not (math.isfinite(sample_period) and sample_period > 0.0):
        raise GlfdInputError(f"sample period must be positive, got {sample_period}")

    spline, s_knots = joint_path(joints)
    original_duration = float(s_knots[-1])
    tool_along = _tool_speed_along_path(arm, spline, s_knots) if limits.tool_speed is not None else None
    clock_rate = np.full(s_knots.shape, 1.0 / limits.max_speedup)
    if tool_along is not None:
        clock_rate = np.maximum(clock_rate, tool_along / limits.tool_speed)
    path = _drake_path(s_knots, spline, clock_rate)
    if gridpoints is None:
        grid = _with_short_last_interval(_default_gridpoints(path))
    else:
        grid = np.asarray(gridpoints, dtype=float).reshape(-1)

    velocity = limits.velocity.copy()
    acceleration = limits.acceleration.copy()
    tool_limit = limits.tool_speed
    for solve in range(1, max_solves + 1):
        solution, grid = _solve_with_fallbacks(path, grid, s_knots, velocity, acceleration)
        solved = _time_scaling_from(solution)
        # Small violations between grid points: stretch the solution in time (no new solve); larger ones:
        # tighten the broken joints' limits and solve again.
        stretch = 1.0
        for _ in range(_MAX_STRETCHES):
            scaling = solved.stretched(stretch)
            sampled = _sample(scaling, spline, sample_period, original_duration, arm, limits)
            worst = sampled.worst
            if worst <= 1.0 + LIMIT_TOLERANCE:
                break
            needed = max(
                sampled.velocity_ratio.max(), math.sqrt(sampled.acceleration_ratio.max()), sampled.tool_ratio, 1.0
            )
            if stretch * needed > 1.0 + STRETCH_LIMIT:
                break
            stretch *= needed * (1.0 + _TIGHTENING_MARGIN / 10.0)
        if worst <= 1.0 + LIMIT_TOLERANCE:
            break
        if solve == max_solves:
            raise GlfdInputError(
                f"retiming could not keep the limits between Toppra's grid points after {solve} solves "
                f"(worst {worst:.4f}x a limit)"
            )
        velocity_ratio, acceleration_ratio = sampled.velocity_ratio, sampled.acceleration_ratio
        velocity = np.where(velocity_ratio > 1.0, velocity / (velocity_ratio * (1.0 + _TIGHTENING_MARGIN)), velocity)
        acceleration = np.where(
            acceleration_ratio > 1.0, acceleration / (acceleration_ratio * (1.0 + _TIGHTENING_MARGIN)), acceleration
        )
        if sampled.tool_ratio > 1.0:
            tool_limit = tool_limit / (sampled.tool_ratio * (1.0 + _TIGHTENING_MARGIN))
            clock_rate = np.maximum(1.0 / limits.max_speedup, tool_along / tool_limit)
            path = _drake_path(s_knots, spline, clock_rate)

    t, path_times, q = sampled.t, sampled.path_times, sampled.q
    velocity_ratio, acceleration_ratio, tool_speed = (
        sampled.velocity_ratio,
        sampled.acceleration_ratio,
        sampled.tool_speed,
    )
    parts = [
        dataclasses.replace(part, start=part.start * stretch, end=part.end * stretch)
        for part in _slowed_parts(solved, spline, limits, velocity, acceleration, tool_along, s_knots, tool_limit)
    ]
    deviation_rad, deviation_m = _path_deviation(spline, joints, s_knots, arm)
    retiming = Retiming(
        joints=JointTrajectory(t, q),
        path_times=path_times,
        time_scaling=scaling,
        original_duration=original_duration,
        duration=scaling.duration,
        uniform_duration=uniform_scaling_duration(spline, s_knots, limits, arm, grid),
        parts=parts,
        limits=limits,
        velocity_ratio=velocity_ratio,
        acceleration_ratio=acceleration_ratio,
        tool_speed=tool_speed,
        path_deviation_rad=deviation_rad,
        path_deviation_m=deviation_m,
        sample_period=float(sample_period),
        gridpoints=int(grid.size),
        solves=solve,
        stretch=stretch,
    )
    retiming.seconds = time.perf_counter() - start_time
    return retiming


def uniform_scaling_duration(spline, s_knots, limits: RetimingLimits, arm=None, extra_points=None) -> float:
    """Duration of the slowest-needed uniform slow-down t = k s of the same path that keeps every limit.

    k = max(1 / max_speedup, |q'|/v, sqrt(|q''|/a), |dp/ds| / tool speed), with the derivatives of the
    spline at the knots, the knot midpoints and `extra_points` (e.g. Toppra's grid). The peer of `retime`:
    slowing the whole motion by one factor, as the CDMP's temporal scaling tau would.
    """
    dense = np.concatenate([s_knots, 0.5 * (s_knots[1:] + s_knots[:-1])])
    if extra_points is not None:
        dense = np.concatenate([dense, np.asarray(extra_points, dtype=float)])
    factor = max(
        1.0 / limits.max_speedup,
        float((np.abs(_derivative(spline, dense, 1)) / limits.velocity).max()),
        math.sqrt(float((np.abs(_derivative(spline, dense, 2)) / limits.acceleration).max())),
    )
    if limits.tool_speed is not None and arm is not None:
        factor = max(factor, float(_tool_speed_along_path(arm, spline, dense).max() / limits.tool_speed))
    return factor * float(s_knots[-1])


def _path_deviation(spline, joints, s_knots, arm):
    """Largest distance between the spline and the straight joint motions between samples, at midpoints."""
    middle = 0.5 * (s_knots[1:] + s_knots[:-1])
    on_spline = spline(middle)
    straight = 0.5 * (joints.q[1:] + joints.q[:-1])
    deviation_rad = float(np.abs(on_spline - straight).max()) if middle.size else 0.0
    if arm is None or not middle.size:
        return deviation_rad, None
    distance = np.linalg.norm(arm.fk_world(on_spline)[:, :3, 3] - arm.fk_world(straight)[:, :3, 3], axis=1)
    return deviation_rad, float(distance.max())


def _slowed_parts(scaling, spline, limits, velocity, acceleration, tool_along, s_knots, tool_limit) -> list[SlowedPart]:
    """The runs of grid points slower than demonstrated, each with the limits active on it.

    A limit is active where Toppra's solution uses at least `ACTIVE_FRACTION` of it (the limits of the
    last solve, which may be tightened), at a grid point (speeds) or on an interval (accelerations, at
    both its ends, as Toppra's interpolated discretisation enforces them).
    """
    s, rate, t = scaling.s, scaling.rate, scaling.t
    slowed = rate < limits.max_speedup * (1.0 - SLOWED_TOLERANCE)
    if not slowed.any():
        return []
    dq = _derivative(spline, s, 1)
    ddq = _derivative(spline, s, 2)
    x = rate**2
    ds = np.diff(s)
    u = np.where(ds > 0, np.diff(x) / (2.0 * np.where(ds > 0, ds, 1.0)), 0.0)  # d2s/dt2 on each interval
    speed_ratio = np.abs(dq) * rate[:, None] / velocity  # (M, 6)
    accel_start = np.abs(dq[:-1] * u[:, None] + ddq[:-1] * x[:-1, None]) / acceleration
    accel_end = np.abs(dq[1:] * u[:, None] + ddq[1:] * x[1:, None]) / acceleration
    accel_ratio = np.maximum(accel_start, accel_end)  # (M-1, 6)
    tool_ratio = None
    if tool_limit is not None:
        tool_ratio = np.interp(s, s_knots, tool_along) * rate / tool_limit

    parts = []
    indices = np.flatnonzero(slowed)
    runs = np.split(indices, np.flatnonzero(np.diff(indices) > 1) + 1)
    for run in runs:
        first, last = max(int(run[0]) - 1, 0), min(int(run[-1]) + 1, len(s) - 1)
        words = []
        if first == 0 and rate[0] < limits.max_speedup * (1.0 - SLOWED_TOLERANCE):
            words.append("start at rest")
        for joint in range(6):
            if speed_ratio[first : last + 1, joint].max() >= ACTIVE_FRACTION:
                words.append(f"{JOINT_NAMES[joint]} velocity")
        for joint in range(6):
            if last > first and accel_ratio[first:last, joint].max() >= ACTIVE_FRACTION:
                words.append(f"{JOINT_NAMES[joint]} acceleration")
        if tool_ratio is not None and tool_ratio[first : last + 1].max() >= ACTIVE_FRACTION:
            words.append("tool speed")
        if last == len(s) - 1 and rate[-1] < limits.max_speedup * (1.0 - SLOWED_TOLERANCE):
            words.append("stop at rest")
        parts.append(
            SlowedPart(
                original_start=float(s[first]),
                original_end=float(s[last]),
                start=float(t[first]),
                end=float(t[last]),
                limits=tuple(words),
            )
        )
    return parts


# ------------------------------------------------------------------------------------------------------------
# The report


def retimed_report(report: ReproductionReport, retiming: Retiming) -> ReproductionReport:
    """The report of a retimed reproduction: `velocity_limit` is no failure (the retimed timing keeps every
    joint speed within the limits), and the retiming's summary is attached as ``retiming``.

    The other checks (steps, tracking, collisions, R*) are about the path, which retiming keeps.
    """
    failures = [f for f in report.failures if f.reason != ReproductionStatus.VELOCITY_LIMIT.reason]
    require_inside = bool(report.thresholds.get("require_inside_region", True))
    counting = [f for f in failures if require_inside or f.reason != ReproductionStatus.OUTSIDE_REGION.reason]
    return dataclasses.replace(report, failures=failures, reproducible=not counting, retiming=retiming.summary())
