"""CartesianDmp: a Cartesian dynamic movement primitive learnt from one demonstration.

Position and orientation share one phase. Every channel obeys the same linear second-order system

    tau z_dot = alpha (beta (goal - y) - z) + K f(s),     tau y_dot = z,

with s = t / tau the normalised time and f(s) = gate(s) * sum_i w_i psi_i(s) / sum_i psi_i(s) a sum of
Gaussian kernels equally spaced in time.

* Position (y = p_WT): K is the global spatial scaling of Koutras & Doulgeri (RO-MAN 2020),
  K = |g - y0| / |g_d - y0_d| * R(g_d - y0_d -> g - y0) with R the minimal rotation between the two
  start-to-goal directions, so a new start/goal reproduces a similar (rotated and uniformly scaled) copy
  of the demonstrated path; `position_scaling="per_axis"` gives the classic diag((g - y0)/(g_d - y0_d)).
* Orientation: the formulation of Koutras & Doulgeri (CoRL 2019). The DMP runs on the orientation error
  e = log(Q_g * Q^-1) in R^3 with goal 0; the orientation is Q = exp(-e) * Q_g, so it is a unit
  quaternion by construction, and the angular velocity is w = -J_r(e) e_dot with J_r the quaternion-log
  (rotation-vector) Jacobian. Because e is a plain vector obeying a linear ODE, the forcing term can
  be spatially scaled like the position one (K_o maps the demonstrated e_0 onto the new one), and the
  motion to a far goal (>= 90 degrees away) is a rotated, scaled copy of the demonstrated one with no
  overshoot. The Ude et al. (2014) formulation (spring on log(Q_g * Q^-1), damper on the angular
  velocity) has no such consistent scaling and replays the demonstrated rotation on top of the new
  goal, which overshoots: see benchmarks/bench_cdmp.py (with K_o = I our DMP overshoots too — the
  scaling is what removes it). `log` here is the rotation vector (twice Koutras' quaternion log);
  that only rescales e.
* Phase: linear canonical system (s = t / tau) with a sigmoid gate (default), or the classic exponential
  phase x = exp(-a_x t / tau) with gate = x. The sigmoid is centred at the end of the demonstration
  (gate(1) = 0.5) and falls to < 1 % by s = 1.25: the forcing term is still active while a
  demonstration that does not end at rest is still moving, and the spring-damper takes over
  afterwards. The exponential gate is ~0.01 at the end: least squares still fits a moving end (with
  ~100x larger end weights), LWR does not.
* Demonstrations that do not start or end at rest: the demonstration's initial velocity (scaled by K)
  is the default initial z, so the rollout starts exactly as the demo did instead of being yanked
  from rest (`start_at_rest=True` starts at rest). The final velocity is reproduced by the forcing
  term itself (the gate is still open at s = 1), so on [0, tau] the demo is followed to its last
  sample with its final velocity; the goal g stays the demonstrated end pose and, after tau, the
  spring-damper brings the motion back to rest at g (overshooting it by about the stopping distance
  of the final velocity). We chose this over a moving goal (g + v_T (t - tau)) because it keeps g a
  fixed attractor, which is what the LeafSystem, the new-goal scaling and the reproduction checks
  assume.
* Weights: least squares on the forcing targets (default) or Schaal's locally weighted regression.
* Kernels: centres equally spaced in time, one spacing beyond each end of the demonstration, so the
  first and last samples are as well fitted as the middle ones; past the end the kernel mix is frozen
  and only the gate fades.
* Integration: `integrator="exact"` (default) discretises the linear ODE exactly for a forcing term
  that is quadratic over each step (through its values at the step ends and its cubic-interpolated
  midpoint) and runs the resulting linear recurrence through `scipy.signal.lfilter` on all 6 channels
  at once (no Python loop per step); `integrator="rk4"` is the fixed-step Runge-Kutta reference (a
  Python loop, vectorised over the channels). Both agree to better than 1e-9 m at 500 Hz.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.signal

from glfd_drake import quaternions
from glfd_drake.atomic_files import savez_atomically
from glfd_drake.demo import Demonstration
from glfd_drake.errors import GlfdInputError
from glfd_drake.input_files import decode_json_object, read_npz_arrays
from glfd_drake.size_limits import MAX_ABS_POSITION, MAX_KERNEL_MATRIX_ELEMENTS, MAX_TRAJECTORY_SAMPLES, check_size

MODEL_FORMAT_VERSION = 1

_PHASES = ("sigmoid", "exponential")
_WEIGHT_METHODS = ("least_squares", "lwr")
_SCALINGS = ("global", "per_axis", "none")
_INTEGRATORS = ("exact", "rk4")

# Below these start-to-goal distances of the demonstration, spatial scaling is ill-defined (a ratio of
# tiny numbers) and the forcing term is used unscaled (K = I).
_MIN_SCALED_POSITION_DISTANCE = 1e-3  # m
_MIN_SCALED_ROTATION_ANGLE = 1e-2  # rad


@dataclass(frozen=True, eq=False)
class CartesianTrajectory(Demonstration):
    """A rollout: a Demonstration (t, p, q) plus the DMP's exact velocities.

    Attributes:
        v: linear velocity v_WT (N,3), m/s.
        w: angular velocity w_WT (N,3) expressed in the world frame, rad/s.
    """

    v: np.ndarray = None
    w: np.ndarray = None

    def __post_init__(self):
        super().__post_init__()
        for name in ("v", "w"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (len(self.t), 3):
                raise GlfdInputError(f"field '{name}' must have shape ({len(self.t)}, 3)")
            object.__setattr__(self, name, value)

    def spatial_velocities(self) -> np.ndarray:
        """(N,6) spatial velocities V_WT = [w; v] in Drake's order (rotational first)."""
        return np.hstack([self.w, self.v])


@dataclass(frozen=True)
class DmpAnchor:
    """Everything a rollout needs that depends on the chosen start and goal (not on tau).

    Attributes:
        p_start, p_goal: start and goal positions (3,).
        q_goal: goal quaternion (4,) w,x,y,z.
        e_start: initial orientation error log(Q_g * Q_0^-1) (3,).
        z_start: initial z of the 6 channels (position then orientation) (6,).
        K: (6,6) block-diagonal spatial scaling of the forcing term.
    """

    p_start: np.ndarray
    p_goal: np.ndarray
    q_goal: np.ndarray
    e_start: np.ndarray
    z_start: np.ndarray
    K: np.ndarray

    def initial_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(u0, z0) of the 6 channels; u = [p - p_goal, e]."""
        return np.concatenate([self.p_start - self.p_goal, self.e_start]), self.z_start.copy()


def pose_to_position_quaternion(pose) -> tuple[np.ndarray, np.ndarray]:
    """Accepts a pydrake RigidTransform, a (4,4) matrix or a 7-vector (x,y,z,qw,qx,qy,qz).

    Returns:
        (p (3,), q (4,) unit, w,x,y,z).
    """
    if hasattr(pose, "GetAsMatrix4"):
        pose = pose.GetAsMatrix4()
    pose = np.asarray(pose, dtype=float)
    if pose.shape == (4, 4):
        from scipy.spatial.transform import Rotation

        return pose[:3, 3].copy(), Rotation.from_matrix(pose[:3, :3]).as_quat(scalar_first=True)
    if pose.shape == (7,):
        norm = np.linalg.norm(pose[3:])
        if not np.isfinite(pose).all() or abs(norm - 1.0) > 1e-2:
            raise GlfdInputError(
                f"pose (x,y,z,qw,qx,qy,qz) needs finite values and a unit quaternion, got {pose.tolist()}"
            )
        return pose[:3].copy(), pose[3:] / norm
    raise GlfdInputError(f"a pose must be a RigidTransform, a 4x4 matrix or 7 numbers, got shape {pose.shape}")


def _minimal_rotation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation matrix turning unit vector a onto unit vector b about a x b (any axis for a = -b)."""
    v = np.cross(a, b)
    c = float(a @ b)
    if c < -1.0 + 1e-12:
        axis = np.cross(a, [1.0, 0.0, 0.0])
        if np.linalg.norm(axis) < 1e-6:
            axis = np.cross(a, [0.0, 1.0, 0.0])
        axis /= np.linalg.norm(axis)
        return 2.0 * np.outer(axis, axis) - np.eye(3)
    S = quaternions._skew(v)
    return np.eye(3) + S + S @ S / (1.0 + c)


def _scaling_matrix(kind: str, demo_delta: np.ndarray, new_delta: np.ndarray, min_norm: float) -> np.ndarray:
    """Spatial scaling K that maps the demonstrated start-to-goal vector onto the new one."""
    if kind == "none":
        return np.eye(3)
    if kind == "per_axis":
        ratio = np.where(
            np.abs(demo_delta) >= min_norm, new_delta / np.where(np.abs(demo_delta) >= min_norm, demo_delta, 1.0), 1.0
        )
        return np.diag(ratio)
    demo_norm = np.linalg.norm(demo_delta)
    new_norm = np.linalg.norm(new_delta)
    if demo_norm < min_norm:
        return np.eye(3)
    if new_norm < 1e-12:
        return np.zeros((3, 3))
    if np.allclose(demo_delta, new_delta, rtol=0.0, atol=1e-12):
        return np.eye(3)
    return new_norm / demo_norm * _minimal_rotation(demo_delta / demo_norm, new_delta / new_norm)


def _small_expm(M: np.ndarray) -> np.ndarray:
    """Matrix exponential of a small matrix: Taylor series with scaling and squaring.

    Used instead of scipy.linalg.expm for the 5x5 discretisation matrix because scipy's version
    calls multi-threaded BLAS, which on a busy machine costs milliseconds in thread wake-ups for a
    microsecond of work. With |M / 2^s| <= 1/4 the 18-term series is exact to double precision.
    """
    norm = float(np.abs(M).sum(axis=0).max())
    squarings = max(0, int(np.ceil(np.log2(norm / 0.25)))) if norm > 0.25 else 0
    X = M / 2.0**squarings
    result = np.eye(len(M))
    term = np.eye(len(M))
    for k in range(1, 19):
        term = term @ X / k
        result = result + term
    for _ in range(squarings):
        result = result @ result
    return result


def _cubic_midpoints(F: np.ndarray) -> np.ndarray:
    """Values halfway between the rows of F (M,C) by 4-point cubic interpolation (error O(h^4)).

    Half the cost of evaluating the kernels on a half-step grid, and far below the kernel fit's error.
    """
    if len(F) < 4:
        return 0.5 * (F[:-1] + F[1:])
    middle = (-F[:-3] + 9.0 * F[1:-2] + 9.0 * F[2:-1] - F[3:]) / 16.0
    first = (5.0 * F[0] + 15.0 * F[1] - 5.0 * F[2] + F[3]) / 16.0
    last = (5.0 * F[-1] + 15.0 * F[-2] - 5.0 * F[-3] + F[-4]) / 16.0
    return np.vstack([first[None], middle, last[None]])


class CartesianDmp:
    """Cartesian DMP (position + Koutras orientation) with a shared phase; see the module docstring.

    Args:
        n_kernels: Gaussian kernels per channel, equally spaced in time over the demonstration.
        alpha, beta: spring-damper gains of the transformation system (default critically damped,
            beta = alpha / 4).
        phase: "sigmoid" (linear phase, sigmoid gate) or "exponential" (x = exp(-a_x s), gate = x).
        weight_method: "least_squares" (global fit of the forcing targets) or "lwr".
        position_scaling, orientation_scaling: "global" (Koutras & Doulgeri 2020), "per_axis" or
            "none" — how a new start/goal scales the forcing term.
        kernel_width: Gaussian standard deviation in units of the kernel spacing.
        regularization: ridge term of the least-squares fit, relative to the mean diagonal of the
            normal matrix (keeps the solve well posed when kernels outnumber samples).
        gate_steepness, gate_center: sigmoid gate 1 / (1 + exp(steepness (s - center))); the
            defaults leave it at 0.5 at the end of the demonstration and < 1 % at s = 1.25.
        exponential_alpha: a_x of the exponential phase (default: x = 0.01 at the end).
    """

    def __init__(
        self,
        n_kernels: int = 50,
        alpha: float = 20.0,
        beta: float | None = None,
        phase: str = "sigmoid",
        weight_method: str = "least_squares",
        position_scaling: str = "global",
        orientation_scaling: str = "global",
        kernel_width: float = 1.0,
        regularization: float = 1e-10,
        gate_steepness: float = 20.0,
        gate_center: float = 1.0,
        exponential_alpha: float = float(np.log(100.0)),
    ):
        if int(n_kernels) < 2:
            raise GlfdInputError(f"n_kernels must be at least 2, got {n_kernels}")
        for name, value, allowed in (
            ("phase", phase, _PHASES),
            ("weight_method", weight_method, _WEIGHT_METHODS),
            ("position_scaling", position_scaling, _SCALINGS),
            ("orientation_scaling", orientation_scaling, _SCALINGS),
        ):
            if value not in allowed:
                raise GlfdInputError(f"{name} must be one of {', '.join(allowed)}, got {value!r}")
        for name, value in (
            ("alpha", alpha),
            ("kernel_width", kernel_width),
            ("gate_steepness", gate_steepness),
            ("exponential_alpha", exponential_alpha),
        ):
            if not float(value) > 0.0:
                raise GlfdInputError(f"{name} must be positive, got {value}")
        self.n_kernels = int(n_kernels)
        self.alpha = float(alpha)
        self.beta = float(alpha) / 4.0 if beta is None else float(beta)
        self.phase = phase
        self.weight_method = weight_method
        self.position_scaling = position_scaling
        self.orientation_scaling = orientation_scaling
        self.kernel_width = float(kernel_width)
        self.regularization = float(regularization)
        self.gate_steepness = float(gate_steepness)
        self.gate_center = float(gate_center)
        self.exponential_alpha = float(exponential_alpha)
        # Learnt from the demonstration by fit():
        self.weights = None  # (n_kernels, 6): position x,y,z then orientation-error x,y,z
        self.tau = None  # demonstrated duration, s
        self.p_start = self.p_goal = None  # (3,)
        self.q_start = self.q_goal = None  # (4,)
        self.e_start = None  # (3,) demonstrated log(Q_g * Q_0^-1), may exceed pi
        self.z_start = None  # (6,) tau * initial velocity of the 6 channels

    # ---------------------------------------------------------------------------------- phase
    @property
    def is_fitted(self) -> bool:
        return self.weights is not None

    def _require_fitted(self):
        if not self.is_fitted:
            raise GlfdInputError("the CartesianDmp has not been fitted (call fit() or load())")

    def kernel_centers(self) -> np.ndarray:
        """Kernel centres in normalised time, equally spaced, one spacing beyond each end.

        Centres at -d, 0, d, ..., 1, 1 + d (d = 1 / (n - 3)) give the first and last samples the same
        two-sided kernel support as the middle ones; with centres only on [0, 1] the end kernels
        are half constrained and the fit is least accurate exactly where the motion starts and
        stops (measured: 5x larger residual force at the end, 0.07 mm drift after tau).
        """
        if self.n_kernels < 4:
            return np.linspace(0.0, 1.0, self.n_kernels)
        spacing = 1.0 / (self.n_kernels - 3)
        return np.linspace(-spacing, 1.0 + spacing, self.n_kernels)

    def phase_from_normalized_time(self, s: np.ndarray) -> np.ndarray:
        """Canonical-system value x at normalised time s = t / tau."""
        s = np.asarray(s, dtype=float)
        return s if self.phase == "sigmoid" else np.exp(-self.exponential_alpha * s)

    def normalized_time_from_phase(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if self.phase == "sigmoid":
            return x
        return -np.log(np.maximum(x, 1e-300)) / self.exponential_alpha

    def phase_rate(self, x: np.ndarray, tau: float) -> np.ndarray:
        """dx/dt of the canonical system."""
        if self.phase == "sigmoid":
            return np.full_like(np.asarray(x, dtype=float), 1.0 / tau)
        return -self.exponential_alpha * np.asarray(x, dtype=float) / tau

    def gate(self, s: np.ndarray) -> np.ndarray:
        """Gating function of the forcing term at normalised time s."""
        s = np.asarray(s, dtype=float)
        if self.phase == "sigmoid":
            return 0.5 * (1.0 - np.tanh(0.5 * self.gate_steepness * (s - self.gate_center)))
        return np.exp(-self.exponential_alpha * s)

    def basis(self, s: np.ndarray) -> np.ndarray:
        """Gated, normalised Gaussian kernels (M, n_kernels) at normalised times s (M,)."""
        s = np.asarray(s, dtype=float).reshape(-1)
        centers = self.kernel_centers()
        sigma = self.kernel_width * (centers[1] - centers[0])
        # Past the demonstration the kernel mix is frozen at its final value, so the forcing term
        # only fades with the gate: f(s > 1) = f(1) gate(s) / gate(1). Extrapolating the Gaussians
        # instead would replay the poorly constrained last weight and make a rest-to-rest motion
        # drift away from its goal after tau before the gate closes.
        kernel_s = np.clip(s, 0.0, 1.0)
        # In place, as this is the largest array of a fit or rollout. With kernel_s in [0, 1] and the
        # centres covering [0, 1], the nearest kernel is within half a spacing: no underflow.
        psi = np.subtract(kernel_s[:, None], centers[None, :])
        psi *= np.sqrt(0.5) / sigma
        np.square(psi, out=psi)
        np.negative(psi, out=psi)
        np.exp(psi, out=psi)
        psi *= (self.gate(s) / psi.sum(axis=1))[:, None]
        return psi

    def forcing(self, s: np.ndarray) -> np.ndarray:
        """Unscaled forcing term (M, 6) at normalised times s."""
        self._require_fitted()
        return self.basis(s) @ self.weights

    # ---------------------------------------------------------------------------------- fit
    def fit(self, demo: Demonstration, n_kernels: int | None = None) -> CartesianDmp:
        """Learns the weights from one demonstration.

        Velocities and accelerations come from second-order finite differences (smooth noisy data
        with `Demonstration.smoothed` first). A demonstration with fewer than 4 samples per kernel is
        first resampled through C2 splines to 8 samples per kernel, so that every kernel is
        constrained and the accelerations are those of a smooth curve.

        Args:
            demo: the demonstration (any sampling; 1 kHz is typical).
            n_kernels: overrides the constructor's kernel count.

        Returns:
            self, fitted.
        """
        if n_kernels is not None:
            if int(n_kernels) < 2:
                raise GlfdInputError(f"n_kernels must be at least 2, got {n_kernels}")
            self.n_kernels = int(n_kernels)
        fit_samples = max(demo.num_samples, 8 * self.n_kernels)  # short demos are resampled to 8 per kernel
        check_size(
            fit_samples * self.n_kernels,
            MAX_KERNEL_MATRIX_ELEMENTS,
            f"DMP fit basis matrix elements ({fit_samples:,} samples x {self.n_kernels} kernels)",
            "use fewer kernels or resample the demonstration to a lower rate",
        )
        if demo.num_samples < 4 * self.n_kernels:
            # Too few samples to constrain the kernels (and for finite-difference accelerations):
            # fit to the C2 spline through them instead (positions CubicSpline, RotationSpline).
            demo = demo.resampled(dt=demo.duration / (8 * self.n_kernels))
        t = demo.t - demo.t[0]
        tau = float(t[-1])
        s = t / tau
        p = demo.p
        q = demo.q  # unit, sign-continuous
        q_goal = q[-1]
        # Orientation error of every sample; continuous because q is, and exactly 0 at the goal.
        e = quaternions.log(quaternions.product(q_goal, quaternions.conjugate(q)))
        y = np.hstack([p - p[-1], e])  # the 6 channels, each with goal 0
        y_dot = np.gradient(y, t, axis=0, edge_order=2)
        y_ddot = np.gradient(y_dot, t, axis=0, edge_order=2)
        targets = tau**2 * y_ddot + self.alpha * (self.beta * y + tau * y_dot)

        A = self.basis(s)
        if self.weight_method == "least_squares":
            normal = A.T @ A
            ridge = self.regularization * np.trace(normal) / len(normal)
            weights = np.linalg.solve(normal + ridge * np.eye(len(normal)), A.T @ targets)
        else:
            # Schaal's LWR: each kernel fits its own weight with the gate as the regressor.
            centers = self.kernel_centers()
            sigma = self.kernel_width * (centers[1] - centers[0])
            psi = np.exp(-0.5 * ((s[:, None] - centers[None, :]) / sigma) ** 2)
            gate = self.gate(s)
            weights = (psi * gate[:, None]).T @ targets / ((psi * gate[:, None] ** 2).sum(axis=0)[:, None] + 1e-12)
        self.weights = weights
        self.tau = tau
        self.p_start, self.p_goal = p[0].copy(), p[-1].copy()
        self.q_start, self.q_goal = q[0].copy(), q_goal.copy()
        self.e_start = e[0].copy()
        self.z_start = tau * y_dot[0]
        return self

    # ---------------------------------------------------------------------------------- rollout
    def anchor(self, start=None, goal=None, start_at_rest: bool = False) -> DmpAnchor:
        """Start- and goal-dependent quantities of a rollout.

        Args:
            start, goal: X_WS / X_WG as RigidTransform, (4,4) or 7-vector; None = the demonstrated one.
            start_at_rest: start with zero velocity instead of the (scaled) demonstrated one.
        """
        self._require_fitted()
        if start is None:
            p_start, q_start = self.p_start, self.q_start
        else:
            p_start, q_start = pose_to_position_quaternion(start)
        if goal is None:
            p_goal, q_goal = self.p_goal, self.q_goal
        else:
            p_goal, q_goal = pose_to_position_quaternion(goal)
        if start is None and goal is None:
            e_start = self.e_start.copy()  # keeps a demonstrated rotation beyond pi
        else:
            e_start = quaternions.log(quaternions.shortest(quaternions.product(q_goal, quaternions.conjugate(q_start))))
        K = np.zeros((6, 6))
        K[:3, :3] = _scaling_matrix(
            self.position_scaling, self.p_goal - self.p_start, p_goal - p_start, _MIN_SCALED_POSITION_DISTANCE
        )
        # The orientation error runs from e_start to 0, so its "start-to-goal" vector is -e_start.
        K[3:, 3:] = _scaling_matrix(self.orientation_scaling, -self.e_start, -e_start, _MIN_SCALED_ROTATION_ANGLE)
        z_start = np.zeros(6) if start_at_rest else K @ self.z_start
        return DmpAnchor(
            np.asarray(p_start, float), np.asarray(p_goal, float), np.asarray(q_goal, float), e_start, z_start, K
        )

    def _transition(self, tau: float, h: float):
        """Exact discretisation (Phi, B0, Bm, B1) of one channel over a step h.

        x = (u, z): tau u_dot = z, tau z_dot = -alpha beta u - alpha z + F. For F quadratic over the
        step (interpolating F_k, F_k+1/2, F_k+1), x_{k+1} = Phi x_k + B0 F_k + Bm F_k+1/2 + B1 F_k+1
        exactly; the only error left is that of the quadratic interpolation of the smooth forcing
        term, O(h^4) per unit time, well below an RK4 step's at the same h.
        """
        A = np.array([[0.0, 1.0 / tau], [-self.alpha * self.beta / tau, -self.alpha / tau]])
        B = np.array([0.0, 1.0 / tau])
        # Augmented exponential: the columns after Phi are the integrals of e^{A(h-s)} B s^m / m!.
        M = np.zeros((5, 5))
        M[:2, :2] = A
        M[:2, 2] = B
        M[2, 3] = M[3, 4] = 1.0
        E = _small_expm(M * h)
        Phi, I0, I1, I2 = E[:2, :2], E[:2, 2], E[:2, 3], E[:2, 4]
        # Lagrange weights of the nodes 0, h/2, h integrated against the kernel.
        B0 = I0 - 3.0 * I1 / h + 4.0 * I2 / h**2
        Bm = 4.0 * I1 / h - 8.0 * I2 / h**2
        B1 = -I1 / h + 4.0 * I2 / h**2
        return Phi, B0, Bm, B1

    def time_derivatives(self, u: np.ndarray, z: np.ndarray, forcing: np.ndarray, tau: float):
        """(u_dot, z_dot) of the 6 channels for a scaled forcing term (used by the LeafSystem, RK4)."""
        return z / tau, (-self.alpha * (self.beta * u + z) + forcing) / tau

    def _integrate_exact(self, u0, z0, F, F_half, tau, h):
        """Runs the exact recurrence over the grid with lfilter: F (M,6), F_half (M-1,6) -> u, z (M,6).

        With the drive d_k = B0 F_k + Bm F_k+1/2 + B1 F_k+1, the states obey x_k = Phi x_k-1 + E_k with
        E_0 = x_0 and E_k = d_k-1: a linear recurrence, i.e. an IIR filter with a 2x2 transfer matrix
        z (zI - Phi)^-1, applied to all 6 channels at once by scipy.signal.lfilter.
        """
        Phi, B0, Bm, B1 = self._transition(tau, h)
        drive = (
            B0[:, None, None] * F[None, :-1] + Bm[:, None, None] * F_half[None] + B1[:, None, None] * F[None, 1:]
        )  # (2, M-1, 6)
        E = np.concatenate([np.stack([u0, z0])[:, None, :], drive], axis=1)  # (2, M, 6)
        outputs = [np.zeros_like(F), np.zeros_like(F)]
        for j in range(2):
            num, den = scipy.signal.ss2tf(Phi, Phi[:, [j]], np.eye(2), np.eye(2)[:, [j]])
            for i in range(2):
                outputs[i] += scipy.signal.lfilter(num[i] / den[0], den / den[0], E[j], axis=0)
        return outputs[0], outputs[1]

    def _integrate_rk4(self, u0, z0, F, F_half, tau, h):
        u = np.empty_like(F)
        z = np.empty_like(F)
        u[0], z[0] = u0, z0
        for k in range(len(F) - 1):
            uk, zk = u[k], z[k]
            k1u, k1z = self.time_derivatives(uk, zk, F[k], tau)
            k2u, k2z = self.time_derivatives(uk + 0.5 * h * k1u, zk + 0.5 * h * k1z, F_half[k], tau)
            k3u, k3z = self.time_derivatives(uk + 0.5 * h * k2u, zk + 0.5 * h * k2z, F_half[k], tau)
            k4u, k4z = self.time_derivatives(uk + h * k3u, zk + h * k3z, F[k + 1], tau)
            u[k + 1] = uk + h / 6.0 * (k1u + 2.0 * k2u + 2.0 * k3u + k4u)
            z[k + 1] = zk + h / 6.0 * (k1z + 2.0 * k2z + 2.0 * k3z + k4z)
        return u, z

    def output(self, u: np.ndarray, z: np.ndarray, tau: float, anchor: DmpAnchor):
        """Maps channel states (M,6) to (p (M,3), q (M,4), v (M,3), w (M,3))."""
        p = u[:, :3] + anchor.p_goal
        v = z[:, :3] / tau
        e = u[:, 3:]
        e_dot = z[:, 3:] / tau
        q = quaternions.product(quaternions.exp(-e), anchor.q_goal)
        w = -np.einsum("nij,nj->ni", quaternions.right_jacobian(e), e_dot)
        return p, q, v, w

    def rollout(
        self,
        dt: float = 0.001,
        duration: float | None = None,
        start=None,
        goal=None,
        settle_time: float = 0.0,
        start_at_rest: bool = False,
        integrator: str = "exact",
    ) -> CartesianTrajectory:
        """Generates the motion from `start` to `goal` over `duration`.

        Args:
            dt: sample period, s (adjusted slightly so that the grid ends exactly at `duration`).
            duration: tau, s (temporal scaling); None = the demonstrated duration.
            start, goal: X_WS, X_WG as RigidTransform, (4,4) or (x,y,z,qw,qx,qy,qz); None = demo's.
            settle_time: extra time after `duration` (the gate fades; the motion settles at the goal).
            start_at_rest: start with zero velocity instead of the scaled demonstrated start velocity.
            integrator: "exact" (default) or "rk4".

        Returns:
            A CartesianTrajectory with t from 0, p, q, v and w.
        """
        self._require_fitted()
        if integrator not in _INTEGRATORS:
            raise GlfdInputError(f"integrator must be one of {', '.join(_INTEGRATORS)}, got {integrator!r}")
        tau = self.tau if duration is None else float(duration)
        if not (np.isfinite(tau) and tau > 0.0):
            where = "" if duration is not None else " (the model's demonstrated duration tau)"
            raise GlfdInputError(f"duration must be positive, got {tau!r}{where}")
        if not (np.isfinite(dt) and dt > 0.0):
            raise GlfdInputError(f"dt must be positive, got {dt}")
        if not (np.isfinite(settle_time) and settle_time >= 0.0):
            raise GlfdInputError(f"settle_time must be finite and >= 0, got {settle_time}")
        implied = (tau + settle_time) / dt + 1  # computed in floats first: an absurd dt must not allocate
        check_size(
            implied,
            MAX_TRAJECTORY_SAMPLES,
            f"rollout samples ((duration {tau:g} s + settle {settle_time:g} s) / dt {dt:g} s)",
            "use a larger dt or a shorter duration",
        )
        check_size(
            implied * self.n_kernels,
            MAX_KERNEL_MATRIX_ELEMENTS,
            f"rollout basis matrix elements (samples x {self.n_kernels} kernels)",
            "use a larger dt or fewer kernels",
        )
        n_steps = max(4, int(round(tau / dt)))
        h = tau / n_steps
        n_total = n_steps + int(round(settle_time / h)) + 1
        t = np.arange(n_total) * h
        anchor = self.anchor(start, goal, start_at_rest)
        F = self.forcing(t / tau) @ anchor.K.T
        u0, z0 = anchor.initial_state()
        if integrator == "exact":
            F_half = _cubic_midpoints(F)
            # The kernel mix is frozen at s = 1, a kink the cubic stencil must not straddle:
            # evaluate the few midpoints next to it exactly.
            s_half = (t[:-1] + 0.5 * h) / tau
            near_kink = np.flatnonzero(np.abs(s_half - 1.0) < 2.0 * h / tau)
            if len(near_kink):
                F_half[near_kink] = self.forcing(s_half[near_kink]) @ anchor.K.T
            u, z = self._integrate_exact(u0, z0, F, F_half, tau, h)
        else:
            F_half = self.forcing((t[:-1] + 0.5 * h) / tau) @ anchor.K.T
            u, z = self._integrate_rk4(u0, z0, F, F_half, tau, h)
        p, q, v, w = self.output(u, z, tau, anchor)
        return CartesianTrajectory(t, p, q, v, w)

    def to_piecewise_pose(self, dt: float = 0.01, **rollout_kwargs):
        """The rollout as Drake's PiecewisePose (cubic Hermite positions with the DMP's velocities,
        slerp between orientation samples).

        Args:
            dt: break spacing, s.
            **rollout_kwargs: passed to `rollout` (duration, start, goal, ...).
        """
        from pydrake.common.eigen_geometry import Quaternion
        from pydrake.trajectories import PiecewisePolynomial, PiecewisePose, PiecewiseQuaternionSlerp

        trajectory = self.rollout(dt=dt, **rollout_kwargs)
        positions = PiecewisePolynomial.CubicHermite(trajectory.t, trajectory.p.T, trajectory.v.T)
        orientations = PiecewiseQuaternionSlerp(list(trajectory.t), [Quaternion(q) for q in trajectory.q])
        return PiecewisePose(positions, orientations)

    # ---------------------------------------------------------------------------------- files
    def _settings(self) -> dict:
        return {
            name: getattr(self, name)
            for name in (
                "n_kernels",
                "alpha",
                "beta",
                "phase",
                "weight_method",
                "position_scaling",
                "orientation_scaling",
                "kernel_width",
                "regularization",
                "gate_steepness",
                "gate_center",
                "exponential_alpha",
            )
        }

    def save(self, path) -> None:
        """Writes the learnt model to `.npz` atomically (plain arrays + a JSON `metadata` string)."""
        self._require_fitted()
        from glfd_drake import __version__

        metadata = {
            "format": "glfd_drake.CartesianDmp",
            "format_version": MODEL_FORMAT_VERSION,
            "package_version": __version__,
            "settings": self._settings(),
        }
        savez_atomically(
            path,
            metadata=np.array(json.dumps(metadata)),
            weights=self.weights,
            tau=np.array(self.tau),
            p_start=self.p_start,
            p_goal=self.p_goal,
            q_start=self.q_start,
            q_goal=self.q_goal,
            e_start=self.e_start,
            z_start=self.z_start,
        )

    @classmethod
    def load(cls, path) -> CartesianDmp:
        """Reads a model written by `save` (allow_pickle=False); bad files raise GlfdInputError."""
        path = Path(path)
        expected = ("weights", "tau", "p_start", "p_goal", "q_start", "q_goal", "e_start", "z_start")
        archive = read_npz_arrays(path, "CartesianDmp model", ("metadata", *expected))
        missing = [name for name in ("metadata", *expected) if name not in archive]
        if missing:
            raise GlfdInputError(f"{path}: not a CartesianDmp model, missing array(s) {', '.join(missing)}")
        metadata = decode_json_object(archive["metadata"], path, "metadata")
        for name in expected:
            if archive[name].dtype.kind not in "iuf":
                raise GlfdInputError(f"{path}: array '{name}' must be numeric, got {archive[name].dtype}")
        arrays = {name: np.asarray(archive[name], dtype=float) for name in expected}
        if metadata.get("format") != "glfd_drake.CartesianDmp":
            raise GlfdInputError(f"{path}: not a CartesianDmp model (format {metadata.get('format')!r})")
        version = metadata.get("format_version", 0)
        if not isinstance(version, int) or version > MODEL_FORMAT_VERSION:
            raise GlfdInputError(
                f"{path}: model format version {version!r} is not one this package understands "
                f"(up to {MODEL_FORMAT_VERSION})"
            )
        settings = metadata.get("settings")
        if not isinstance(settings, dict):
            raise GlfdInputError(f"{path}: metadata field 'settings' must be a JSON object, got {settings!r}")
        try:
            model = cls(**settings)
        except GlfdInputError as error:
            raise GlfdInputError(f"{path}: metadata 'settings': {error}") from None
        except (TypeError, ValueError) as error:
            raise GlfdInputError(f"{path}: metadata 'settings' are not CartesianDmp settings ({error})") from None
        shapes = {
            "weights": (model.n_kernels, 6),
            "tau": (),
            "p_start": (3,),
            "p_goal": (3,),
            "q_start": (4,),
            "q_goal": (4,),
            "e_start": (3,),
            "z_start": (6,),
        }
        for name, shape in shapes.items():
            if arrays[name].shape != shape or not np.isfinite(arrays[name]).all():
                raise GlfdInputError(f"{path}: array '{name}' must be finite with shape {shape}")
        if not arrays["tau"] > 0.0:
            raise GlfdInputError(
                f"{path}: array 'tau' (the demonstrated duration) must be positive, got {arrays['tau']}"
            )
        model.weights = arrays["weights"]
        model.tau = float(arrays["tau"])
        for name in ("p_start", "p_goal", "q_start", "q_goal", "e_start", "z_start"):
            setattr(model, name, arrays[name])
        # A damaged file can hold finite numbers whose motion overflows: roll out 100 steps to be sure.
        try:
            with np.errstate(all="ignore"):
                probe = model.rollout(dt=model.tau / 100)
            plausible = np.all(np.abs(probe.p) <= MAX_ABS_POSITION) and np.isfinite(probe.q).all()
        except GlfdInputError:  # the trajectory's own check: NaN or infinite samples
            plausible = False
        if not plausible:
            raise GlfdInputError(
                f"{path}: the model's motion is not finite or leaves the plausible range "
                f"(|x|, |y|, |z| <= {MAX_ABS_POSITION:g} m): damaged weights or poses"
            )
        return model
