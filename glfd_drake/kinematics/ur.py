"""Vectorised analytic forward and inverse kinematics of the Universal Robots arms (CB3, e-Series, UR20/UR30).

Conventions (the URDF in ``models/ur5/ur5.urdf`` is written to match them exactly):

* Standard Denavit-Hartenberg, ``T_{i-1,i} = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``, with the UR pattern
  ``alpha = [pi/2, 0, 0, pi/2, -pi/2, 0]``, ``a = [0, a2, a3, 0, 0, 0]``, ``d = [d1, 0, 0, d4, d5, d6]``.
* Frame 0 is the URDF's ``base_link`` (B) and frame 6 is ``tool0``, the flange (F). A tool centre point T
  is attached with the fixed flange->TCP pose ``X_FT``.
* ``ik`` returns all 8 analytic branches in a fixed order: branch ``4*shoulder + 2*wrist + elbow``, where
  ``shoulder`` picks ``q1 = atan2(A, B) + acos(d4/r)`` (0) or ``... - acos(d4/r)`` (1), ``wrist`` picks
  ``q5 >= 0`` (0) or its flip ``q5 <= 0`` (1), and ``elbow`` picks ``q3 >= 0`` (0) or ``q3 <= 0`` (1). This is the
  row order of ``ur_analytic_ik`` as well.
* Branches that do not exist (wrist centre inside the shoulder cylinder of radius d4, or out of the elbow's
  reach) are flagged ``valid=False`` and their rows of ``Q`` are NaN (always: every invalid row is all-NaN,
  every valid row is finite).
* Wrist singularity (``|sin q5| < 1e-10``, axes of joints 2, 3, 4 and 6 parallel): only ``q2+q3+q4 + q6``
  (q5 = 0) or ``q2+q3+q4 - q6`` (q5 = pi) is fixed by the pose. We set ``q5`` to exactly 0 or pi and ``q6 = 0``
  when the elbow reaches the pose that way, otherwise the ``q6`` of least magnitude for which it does, so a
  reachable pose never loses its solutions; the two wrist branches then coincide (duplicate rows, both valid).
* Shoulder singularity (the wrist centre's projection onto the arm plane on the base z axis, i.e.
  ``r = d4``): the two shoulder branches coincide (duplicate rows, both valid).

The solver works on structure-of-arrays blocks of a few thousand poses at a time, so every numpy call runs
on contiguous float64 vectors that stay in cache; there is no Python loop over poses.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

__all__ = [
    "UrParameters",
    "UR3",
    "UR5",
    "UR10",
    "UR3E",
    "UR5E",
    "UR10E",
    "UR16E",
    "UR20",
    "UR30",
    "UR_MODELS",
    "ur_model",
    "fk",
    "ik",
    "wrap_to_pi",
    "nearest_equivalent",
    "equivalents_within_limits",
    "UrArm",
]

_TWO_PI = 2.0 * math.pi
_UR_ALPHA = (math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0)

# Poses are processed in blocks of this many, so that a block's work arrays (about 2 MB) stay in L2 cache.
_CHUNK = 5000
# Tolerance on r^2 - d4^2 (m^2) below which the wrist centre still counts as on the shoulder cylinder; the
# position error that clipping it to zero causes is about tol / (2 d4), i.e. < 1e-11 m.
_SHOULDER_TOLERANCE = 1e-12
# Tolerance on |cos q3| - 1 for a stretched elbow; the reach error it allows is < 1e-10 m.
_ELBOW_TOLERANCE = 1e-10
# sin q5 below this is treated as the wrist singularity (q6 := 0); the orientation error is < 2 * tol.
_WRIST_TOLERANCE = 1e-10


def _read_only(values, name: str) -> np.ndarray:
    array = np.array(values, dtype=np.float64).reshape(-1)
    if array.shape != (6,):
        raise ValueError(f"UrParameters.{name} must have 6 entries, got {array.shape[0]}")
    array.setflags(write=False)
    return array


@dataclasses.dataclass(frozen=True, eq=False)
class UrParameters:
    """Denavit-Hartenberg parameters and joint limits of one UR arm.

    The arrays are stored as read-only float64 arrays of shape (6,) so that they can be used directly in
    vector arithmetic but never changed after construction (the IK relies on the UR structure checked here).

    Attributes:
        name: Model name, e.g. "ur5".
        d: DH offsets d_i along z_{i-1} (m); only d1, d4, d5, d6 may be non-zero.
        a: DH lengths a_i along x_i (m); only a2, a3 may be non-zero.
        alpha: DH twists (rad); must be [pi/2, 0, 0, pi/2, -pi/2, 0].
        lower: Lower joint position limits (rad).
        upper: Upper joint position limits (rad).
        velocity: Joint velocity limits (rad/s).
        acceleration: Joint acceleration limits (rad/s^2) that retiming keeps to, or None where no value
            is known (retiming then asks for one). Universal Robots publish none for the arms themselves
            (the controller limits torques); see `UR_ROS_ACCELERATION` for the values used.
        control_period: the controller's servo period (s): the sample spacing of `servoj` programs
            (CB3: 0.008 s, 125 Hz; e-Series: 0.002 s, 500 Hz), or None where unknown.
    """

    name: str
    d: np.ndarray
    a: np.ndarray
    alpha: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray | None = None
    control_period: float | None = None

    def __post_init__(self):
        for field in ("d", "a", "alpha", "lower", "upper", "velocity"):
            object.__setattr__(self, field, _read_only(getattr(self, field), field))
        if self.acceleration is not None:
            object.__setattr__(self, "acceleration", _read_only(self.acceleration, "acceleration"))
            if not np.all(self.acceleration > 0.0):
                raise ValueError(f"{self.name}: acceleration limits must be positive, got {self.acceleration}")
        if self.control_period is not None:
            object.__setattr__(self, "control_period", float(self.control_period))
            if not self.control_period > 0.0:
                raise ValueError(f"{self.name}: control_period must be positive, got {self.control_period}")
        if np.any(self.d[[1, 2]] != 0.0) or np.any(self.a[[0, 3, 4, 5]] != 0.0):
            raise ValueError(f"{self.name}: not a UR arm (need d2 = d3 = 0 and a1 = a4 = a5 = a6 = 0)")
        if not np.allclose(self.alpha, _UR_ALPHA, rtol=0.0, atol=1e-12):
            raise ValueError(f"{self.name}: alpha must be [pi/2, 0, 0, pi/2, -pi/2, 0], got {self.alpha}")
        if self.a[1] == 0.0 or self.a[2] == 0.0 or self.d[3] <= 0.0:
            raise ValueError(f"{self.name}: need a2 != 0, a3 != 0 and d4 > 0")
        if np.any(self.lower > self.upper):
            raise ValueError(f"{self.name}: lower limits exceed upper limits")

    @property
    def d1(self) -> float:
        return float(self.d[0])

    @property
    def a2(self) -> float:
        return float(self.a[1])

    @property
    def a3(self) -> float:
        return float(self.a[2])

    @property
    def d4(self) -> float:
        return float(self.d[3])

    @property
    def d5(self) -> float:
        return float(self.d[4])

    @property
    def d6(self) -> float:
        return float(self.d[5])

    def _key(self):
        acceleration = None if self.acceleration is None else tuple(self.acceleration.tolist())
        return (
            (self.name,)
            + tuple(tuple(getattr(self, f).tolist()) for f in ("d", "a", "alpha", "lower", "upper", "velocity"))
            + (acceleration, self.control_period)
        )

    def __eq__(self, other):
        if not isinstance(other, UrParameters):
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self):
        return hash(self._key())

    def __repr__(self):
        return (
            f"UrParameters(name={self.name!r}, d={self.d.tolist()}, a={self.a.tolist()}, "
            f"lower={self.lower.tolist()}, upper={self.upper.tolist()}, velocity={self.velocity.tolist()}, "
            f"acceleration={None if self.acceleration is None else self.acceleration.tolist()}, "
            f"control_period={self.control_period})"
        )


#: Joint acceleration limits (rad/s^2) of every UR arm: Universal Robots publish none (their ROS 2
#: description, config/<type>/joint_limits.yaml, says "acceleration limits are not publicly available" and
#: carries max_acceleration: 5.0 with has_acceleration_limits: false; their ur_moveit_config's
#: joint_limits.yaml enables 5.0 rad/s^2 on all six joints, "chosen conservatively to work in most use
#: cases"). We keep to that value; a per-type table can replace it where better numbers are known.
UR_ROS_ACCELERATION = (5.0,) * 6
#: Servo periods (s) of the two controller generations (UR Script manual, servoj's default t for CB3;
#: the e-Series controller runs at 500 Hz).
CB3_CONTROL_PERIOD = 0.008
E_SERIES_CONTROL_PERIOD = 0.002
#: The CB3 arms; every other model here (the e-Series and the UR20/UR30) has an e-Series controller.
_CB3_MODELS = ("ur3", "ur5", "ur10")


def _ur(name, d1, a2, a3, d4, d5, d6, velocity, acceleration=UR_ROS_ACCELERATION, control_period=None):
    # Limits as in Universal Robots' ROS description: +-2 pi everywhere except the elbow's +-pi.
    if control_period is None:
        control_period = CB3_CONTROL_PERIOD if name in _CB3_MODELS else E_SERIES_CONTROL_PERIOD
    limit = np.array([_TWO_PI, _TWO_PI, math.pi, _TWO_PI, _TWO_PI, _TWO_PI])
    return UrParameters(
        name=name,
        d=(d1, 0.0, 0.0, d4, d5, d6),
        a=(0.0, a2, a3, 0.0, 0.0, 0.0),
        alpha=_UR_ALPHA,
        lower=-limit,
        upper=limit,
        velocity=velocity,
        acceleration=acceleration,
        control_period=control_period,
    )


_PI = math.pi
_DEG = math.pi / 180.0
# Published DH parameters (Universal Robots, "DH parameters for calculations of kinematics and dynamics"; the
# same numbers as ur_analytic_ik's dh_parameters.hh) and the joint speed limits of each model's data sheet
# (base, shoulder, elbow, wrist 1-3).
UR3 = _ur("ur3", 0.1519, -0.24365, -0.21325, 0.11235, 0.08535, 0.0819, (_PI, _PI, _PI, 2 * _PI, 2 * _PI, 2 * _PI))
UR5 = _ur("ur5", 0.089159, -0.425, -0.39225, 0.10915, 0.09465, 0.0823, (_PI,) * 6)
_UR10_SPEEDS = (2 * _PI / 3, 2 * _PI / 3, _PI, _PI, _PI, _PI)
UR10 = _ur("ur10", 0.1273, -0.612, -0.5723, 0.163941, 0.1157, 0.0922, _UR10_SPEEDS)
UR3E = _ur("ur3e", 0.15185, -0.24355, -0.2132, 0.13105, 0.08535, 0.0921, (_PI, _PI, _PI, 2 * _PI, 2 * _PI, 2 * _PI))
UR5E = _ur("ur5e", 0.1625, -0.425, -0.3922, 0.1333, 0.0997, 0.0996, (_PI,) * 6)
UR10E = _ur("ur10e", 0.1807, -0.6127, -0.57155, 0.17415, 0.11985, 0.11655, _UR10_SPEEDS)
UR16E = _ur("ur16e", 0.1807, -0.4784, -0.36, 0.17415, 0.11985, 0.11655, _UR10_SPEEDS)
# UR20 and UR30 have the same DH structure (alpha, zero a1/a4/a5/a6 and d2/d3), so the same analytic IK holds.
_UR20_SPEEDS = (120 * _DEG, 120 * _DEG, 150 * _DEG, 210 * _DEG, 210 * _DEG, 210 * _DEG)
UR20 = _ur("ur20", 0.2363, -0.8620, -0.7287, 0.2010, 0.1593, 0.1543, _UR20_SPEEDS)
UR30 = _ur("ur30", 0.2363, -0.6370, -0.5037, 0.2010, 0.1593, 0.1543, _UR20_SPEEDS)

#: Every model by its name (the scenario's ``robot:`` key).
UR_MODELS = {params.name: params for params in (UR3, UR5, UR10, UR3E, UR5E, UR10E, UR16E, UR20, UR30)}


def ur_model(name: str) -> UrParameters:
    """The parameters of a UR model by name ("ur3", ..., "ur30"; case-insensitive); KeyError if unknown."""
    return UR_MODELS[str(name).lower()]


def wrap_to_pi(angles):
    """Wraps angles to the half-open interval (-pi, pi].

    Args:
        angles: Array (any shape) of angles in rad.

    Returns:
        Array of the same shape, each entry the 2pi-equivalent in (-pi, pi] (pi itself maps to pi, -pi to pi).
    """
    angles = np.asarray(angles, dtype=np.float64)
    return angles - _TWO_PI * np.ceil((angles - math.pi) * (1.0 / _TWO_PI))


def _wrap_in_place(x: np.ndarray) -> None:
    k = np.subtract(x, math.pi)
    k *= 1.0 / _TWO_PI
    np.ceil(k, out=k)
    k *= _TWO_PI
    x -= k


# ----------------------------------------------------------------------------------------------------------
# Helpers on structure-of-arrays pose blocks: Xt has shape (12, n), row 4*i + j holds entry (i, j) of X for
# the top three rows of the homogeneous matrix (the bottom row is always [0, 0, 0, 1]).


def _as_pose_array(X, name: str) -> tuple[np.ndarray, bool]:
    X = np.asarray(X, dtype=np.float64)
    single = X.ndim == 2
    if single:
        X = X[np.newaxis]
    if X.ndim != 3 or X.shape[1:] != (4, 4):
        raise ValueError(f"{name} must have shape (N, 4, 4) or (4, 4), got {X.shape}")
    return X, single


def _as_transform(X, name: str) -> np.ndarray | None:
    """Accepts None, a (4,4) array or anything with GetAsMatrix4() (pydrake RigidTransform)."""
    if X is None:
        return None
    if hasattr(X, "GetAsMatrix4"):
        X = X.GetAsMatrix4()
    X = np.array(X, dtype=np.float64)
    if X.shape != (4, 4):
        raise ValueError(f"{name} must be a (4, 4) homogeneous transform, got shape {X.shape}")
    return X


def _inverse_transform(X: np.ndarray) -> np.ndarray:
    inverse = np.eye(4)
    inverse[:3, :3] = X[:3, :3].T
    inverse[:3, 3] = -X[:3, :3].T @ X[:3, 3]
    return inverse


def _left_multiply_soa(L: np.ndarray, Xt: np.ndarray) -> np.ndarray:
    """Returns L @ X for every pose of the block (one BLAS call for the rotation part)."""
    n = Xt.shape[1]
    out = (L[:3, :3] @ Xt.reshape(3, 4 * n)).reshape(12, n)
    out[3::4] += L[:3, 3, None]
    return out


def _right_multiply_soa(Xt: np.ndarray, M: np.ndarray) -> np.ndarray:
    """Returns X @ M for every pose of the block (three small BLAS calls)."""
    out = np.empty_like(Xt)
    for i in range(3):
        out[4 * i : 4 * i + 4] = M.T @ Xt[4 * i : 4 * i + 4]  # entries (i, 0..3)
    return out


# ----------------------------------------------------------------------------------------------------------
# Forward kinematics


def _fk_block(qt: np.ndarray, params: UrParameters) -> np.ndarray:
    """FK of a block of configurations qt (6, n) -> flange poses as a (12, n) block."""
    d1, a2, a3, d4, d5, d6 = params.d1, params.a2, params.a3, params.d4, params.d5, params.d6
    n = qt.shape[1]
    angles = np.empty((8, n))
    angles[:6] = qt
    np.add(qt[1], qt[2], out=angles[6])  # q2 + q3
    np.add(angles[6], qt[3], out=angles[7])  # q2 + q3 + q4
    c = np.cos(angles)
    s = np.sin(angles)
    c1, c2, c5, c6, c23, c234 = c[0], c[1], c[4], c[5], c[6], c[7]
    s1, s2, s5, s6, s23, s234 = s[0], s[1], s[4], s[5], s[6], s[7]
    # R16 = Rz(q234) Ry(-q5) Rz(q6); rows M0, M1, M2 of Ry(-q5) Rz(q6).
    c5c6 = c5 * c6
    c5s6 = c5 * s6
    m2x = s5 * c6
    m2y = -s5 * s6
    r0x = c234 * c5c6 - s234 * s6
    r0y = -c234 * c5s6 - s234 * c6
    r0z = -c234 * s5
    r1x = s234 * c5c6 + c234 * s6
    r1y = -s234 * c5s6 + c234 * c6
    r1z = -s234 * s5
    # Position of the flange in frame 1.
    px1 = a2 * c2 + a3 * c23 + d5 * s234 - d6 * s5 * c234
    py1 = a2 * s2 + a3 * s23 - d5 * c234 - d6 * s5 * s234
    pz1 = d4 + d6 * c5
    out = np.empty((12, n))
    # R06 = R01 R16 with R01 = [[c1, 0, s1], [s1, 0, -c1], [0, 1, 0]].
    out[0] = c1 * r0x + s1 * m2x
    out[1] = c1 * r0y + s1 * m2y
    out[2] = c1 * r0z + s1 * c5
    out[3] = c1 * px1 + s1 * pz1
    out[4] = s1 * r0x - c1 * m2x
    out[5] = s1 * r0y - c1 * m2y
    out[6] = s1 * r0z - c1 * c5
    out[7] = s1 * px1 - c1 * pz1
    out[8] = r1x
    out[9] = r1y
    out[10] = r1z
    out[11] = py1 + d1
    return out


def _fk(q, params: UrParameters, X_left=None, X_right=None):
    q = np.asarray(q, dtype=np.float64)
    single = q.ndim == 1
    if single:
        q = q[np.newaxis]
    if q.ndim != 2 or q.shape[1] != 6:
        raise ValueError(f"q must have shape (N, 6) or (6,), got {q.shape}")
    N = q.shape[0]
    X = np.empty((N, 4, 4))
    flat = X.reshape(N, 16)
    flat[:, 12:] = (0.0, 0.0, 0.0, 1.0)
    for start in range(0, N, _CHUNK):
        stop = min(start + _CHUNK, N)
        block = _fk_block(np.ascontiguousarray(q[start:stop].T), params)
        if X_right is not None:
            block = _right_multiply_soa(block, X_right)
        if X_left is not None:
            block = _left_multiply_soa(X_left, block)
        flat[start:stop, :12] = block.T
    return X[0] if single else X


def fk(q, params: UrParameters = UR5, X_FT=None) -> np.ndarray:
    """Forward kinematics: pose of the flange (tool0) or of a TCP in base_link, for many configurations.

    Args:
        q: Joint positions (N, 6) (or (6,) for one configuration), rad.
        params: Arm parameters (default UR5).
        X_FT: Optional fixed pose (4, 4) (or RigidTransform) of the TCP T in the flange frame F = tool0.

    Returns:
        X_BT (N, 4, 4) (or (4, 4)): pose of the TCP (the flange when X_FT is None) in base_link.
    """
    return _fk(q, params, None, _as_transform(X_FT, "X_FT"))


# ----------------------------------------------------------------------------------------------------------
# Inverse kinematics


def _resolve_wrist_singularity(singular, sign_c5, base_c, base_s, q234, c234, s234, q6, params) -> None:
    """Picks the representative of the wrist's self-motion so that reachable poses stay reachable.

    With sin q5 = 0 the flange turns about an axis parallel to joints 2-4, so only q234 + q6 (q5 = 0) or
    q234 - q6 (q5 = pi) is fixed by the orientation, while the position of the wrist centre in the arm plane
    moves on a circle of radius d5 as q234 changes. We keep q6 = 0 when the elbow reaches that point, and
    otherwise move q234 (and q6 with it) by the least amount that brings the point to the border of the
    elbow's annulus; where the whole circle is out of reach the branch stays invalid. Updates in place.
    """
    where = np.nonzero(singular)
    bc = base_c[where]
    bs = base_s[where]
    old_q234 = q234[where]
    kc = bc - params.d5 * s234[where]
    ks = bs + params.d5 * c234[where]
    rho = np.sqrt(kc * kc + ks * ks)
    r_min = abs(abs(params.a2) - abs(params.a3)) + 1e-12
    r_max = abs(params.a2) + abs(params.a3) - 1e-12
    target = np.clip(rho, r_min, r_max)
    move = target != rho
    if not move.any():
        return
    centre2 = bc * bc + bs * bs
    centre = np.sqrt(centre2)
    cos_delta = (target * target - centre2 - params.d5**2) / (2.0 * params.d5 * np.maximum(centre, 1e-300))
    move &= np.abs(cos_delta) <= 1.0
    delta = np.arccos(np.clip(cos_delta, -1.0, 1.0))
    beta = np.arctan2(bs, bc)
    gamma_old = old_q234 + 0.5 * math.pi
    # Of the two points on the circle at the target distance, take the one nearer the current one.
    gamma_plus = beta + delta
    gamma_minus = beta - delta
    nearer_plus = np.abs(wrap_to_pi(gamma_plus - gamma_old)) <= np.abs(wrap_to_pi(gamma_minus - gamma_old))
    new_q234 = np.where(nearer_plus, gamma_plus, gamma_minus) - 0.5 * math.pi
    new_q234 = np.where(move, new_q234, old_q234)
    q234[where] = new_q234
    c234[where] = np.cos(new_q234)
    s234[where] = np.sin(new_q234)
    q6[where] = sign_c5[where] * (old_q234 - new_q234) + q6[where]


def _fix_minus_pi(x: np.ndarray) -> None:
    """Maps -pi (which atan2 and negation can produce) to pi, in place, for angles already in [-pi, pi]."""
    at_minus_pi = x <= -math.pi
    if at_minus_pi.any():  # rare: test first, masked writes are slow
        x[at_minus_pi] += _TWO_PI


def _ik_block(Xt: np.ndarray, params: UrParameters, Q_out: np.ndarray, valid_out: np.ndarray) -> None:
    """All 8 IK branches of a block of flange poses Xt (12, n); writes Q_out (n, 8, 6) and valid_out (n, 8)."""
    d1, a2, a3, d4, d5, d6 = params.d1, params.a2, params.a3, params.d4, params.d5, params.d6
    n = Xt.shape[1]
    r11, r12, r13, px = Xt[0], Xt[1], Xt[2], Xt[3]
    r21, r22, r23, py = Xt[4], Xt[5], Xt[6], Xt[7]
    r31, r32, r33, pz = Xt[8], Xt[9], Xt[10], Xt[11]

    # Solutions in structure-of-arrays form, shoulder x wrist x elbow x joint x pose, so that the final copy
    # into the (n, 8, 6) output runs over 48 contiguous values per pose.
    S = np.empty((2, 2, 2, 6, n))

    # --- q1: the wrist centre p5 = p - d6 z6 lies at distance d4 from the arm plane (normal z1). ---
    A = px - d6 * r13  # x of p5
    B = d6 * r23 - py  # -y of p5
    radius2 = A * A + B * B
    disc = radius2 - d4 * d4
    shoulder_ok = disc >= -_SHOULDER_TOLERANCE
    np.maximum(disc, 0.0, out=disc)
    root = np.sqrt(disc)
    inv_radius2 = 1.0 / np.maximum(radius2, 1e-300)
    t_c = B * d4
    t_s = A * d4
    A *= root
    B *= root
    c1 = np.empty((2, n))
    s1 = np.empty((2, n))
    np.subtract(t_c, A, out=c1[0])
    np.add(t_c, A, out=c1[1])
    np.add(t_s, B, out=s1[0])
    np.subtract(t_s, B, out=s1[1])
    c1 *= inv_radius2
    s1 *= inv_radius2
    q1 = np.arctan2(s1, c1)
    _fix_minus_pi(q1)
    S[:, :, :, 0] = q1[:, None, None, :]

    # --- q5, q6: z1 expressed in the flange frame is (s5 c6, -s5 s6, c5). ---
    zx = s1 * r11
    zx -= c1 * r21
    zy = s1 * r12
    zy -= c1 * r22
    c5 = s1 * r13
    c5 -= c1 * r23
    s5 = zx * zx
    s5 += zy * zy
    np.sqrt(s5, out=s5)
    wrist_singular = s5 < _WRIST_TOLERANCE
    any_singular = wrist_singular.any()
    if any_singular:
        s5[wrist_singular] = 0.0
        zx[wrist_singular] = 1.0
        zy[wrist_singular] = 0.0
        inv_s5 = 1.0 / np.where(wrist_singular, 1.0, s5)
    else:
        inv_s5 = 1.0 / s5
    c6 = zx
    c6 *= inv_s5
    s6 = zy
    s6 *= -inv_s5
    q5 = np.arctan2(s5, c5)  # in [0, pi] since s5 >= 0
    q6 = np.arctan2(s6, c6)

    # --- q2 + q3 + q4 from R16 = Rz(q234) Ry(-q5) Rz(q6), fitted with both rows (well conditioned always). ---
    v00 = c1 * r11
    v00 += s1 * r21
    v01 = c1 * r12
    v01 += s1 * r22
    v02 = c1 * r13
    v02 += s1 * r23
    C = c6 * v00
    C -= s6 * v01
    C *= c5
    C -= s5 * v02
    C += s6 * r31
    C += c6 * r32
    Sn = c6 * r31
    Sn -= s6 * r32
    Sn *= c5
    Sn -= s5 * r33
    Sn -= s6 * v00
    Sn -= c6 * v01
    q234 = np.arctan2(Sn, C)
    inv_norm = C * C
    inv_norm += Sn * Sn
    np.sqrt(inv_norm, out=inv_norm)
    np.maximum(inv_norm, 1e-300, out=inv_norm)
    np.divide(1.0, inv_norm, out=inv_norm)
    c234 = C
    c234 *= inv_norm
    s234 = Sn
    s234 *= inv_norm
    base_c = c1 * px  # x of the flange in frame 1 without the wrist's contribution
    base_c += s1 * py
    base_s = pz - d1
    if any_singular:
        _resolve_wrist_singularity(
            wrist_singular, np.sign(c5), base_c, np.broadcast_to(base_s, c5.shape), q234, c234, s234, q6, params
        )

    # Wrist flip: (q4, q5, q6) -> (q4 + pi, -q5, q6 + pi); at the singularity we keep q6 = 0 instead.
    q5w = np.empty((2, 2, n))
    q5w[:, 0] = q5
    np.negative(q5, out=q5w[:, 1])
    _fix_minus_pi(q5w[:, 1])
    q6w = np.empty((2, 2, n))
    q6w[:, 0] = q6
    q234w = np.empty((2, 2, n))
    q234w[:, 0] = q234
    d5_s234w = np.empty((2, 2, n))
    np.multiply(s234, d5, out=d5_s234w[:, 0])
    d5_c234w = np.empty((2, 2, n))
    np.multiply(c234, d5, out=d5_c234w[:, 0])
    if any_singular:
        flip_offset = np.where(wrist_singular, 0.0, math.pi)
        flip_sign = np.where(wrist_singular, 1.0, -1.0)
        np.add(q6, flip_offset, out=q6w[:, 1])
        np.add(q234, flip_offset, out=q234w[:, 1])
        np.multiply(d5_s234w[:, 0], flip_sign, out=d5_s234w[:, 1])
        np.multiply(d5_c234w[:, 0], flip_sign, out=d5_c234w[:, 1])
    else:
        np.add(q6, math.pi, out=q6w[:, 1])
        np.add(q234, math.pi, out=q234w[:, 1])
        np.negative(d5_s234w[:, 0], out=d5_s234w[:, 1])
        np.negative(d5_c234w[:, 0], out=d5_c234w[:, 1])
    _wrap_in_place(q6w)
    S[:, :, :, 4] = q5w[:, :, None, :]
    S[:, :, :, 5] = q6w[:, :, None, :]

    # --- q2, q3: planar two-link arm in the arm plane. The d6 term is the same on both wrist branches. ---
    s5 *= d6
    base_c += s5 * c234
    base_s = s5 * s234 + base_s
    KC = base_c[:, None, :] - d5_s234w
    KS = base_s[:, None, :] + d5_c234w
    c3 = KC * KC
    c3 += KS * KS
    c3 -= a2 * a2 + a3 * a3
    c3 *= 1.0 / (2.0 * a2 * a3)
    elbow_ok = np.abs(c3) <= 1.0 + _ELBOW_TOLERANCE
    np.clip(c3, -1.0, 1.0, out=c3)
    s3 = c3 * c3
    np.subtract(1.0, s3, out=s3)
    np.sqrt(s3, out=s3)
    q3 = S[:, :, 0, 2]
    np.arctan2(s3, c3, out=q3)  # in [0, pi]
    np.negative(q3, out=S[:, :, 1, 2])
    _fix_minus_pi(S[:, :, 1, 2])
    phi = np.arctan2(KS, KC)
    s3 *= a3
    c3 *= a3
    c3 += a2
    psi = np.arctan2(s3, c3)
    q2 = S[:, :, :, 1]
    np.subtract(phi, psi, out=q2[:, :, 0])
    np.add(phi, psi, out=q2[:, :, 1])
    q4 = S[:, :, :, 3]
    np.subtract(q234w[:, :, None, :], q2, out=q4)
    q4 -= S[:, :, :, 2]
    _wrap_in_place(q2)
    _wrap_in_place(q4)

    valid = np.logical_and(shoulder_ok[None, None, None, :], elbow_ok[:, :, None, :])
    valid = np.broadcast_to(valid, (2, 2, 2, n)).reshape(8, n)
    S = S.reshape(8, 6, n)
    if not valid.all():
        S += np.where(valid, 0.0, np.nan)[:, None, :]  # NaN rows for missing branches (an add is cheapest)
    Q_out[...] = S.transpose(2, 0, 1)
    valid_out[...] = valid.T


def _ik(X, params: UrParameters, X_left=None, X_right=None):
    X, single = _as_pose_array(X, "X_BT")
    N = X.shape[0]
    flat = X.reshape(N, 16)
    Q = np.empty((N, 8, 6))
    valid = np.empty((N, 8), dtype=bool)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):  # only non-finite input gets here
        for start in range(0, N, _CHUNK):
            _ik_chunk(flat, start, min(start + _CHUNK, N), params, X_left, X_right, Q, valid)
    if single:
        return Q[0], valid[0]
    return Q, valid


def _ik_chunk(flat, start, stop, params, X_left, X_right, Q, valid) -> None:
    block = np.ascontiguousarray(flat[start:stop, :12].T)
    if X_left is not None:
        block = _left_multiply_soa(X_left, block)
    if X_right is not None:
        block = _right_multiply_soa(block, X_right)
    _ik_block(block, params, Q[start:stop], valid[start:stop])


def ik(X_BT, params: UrParameters = UR5, X_FT=None) -> tuple[np.ndarray, np.ndarray]:
    """Every analytic inverse-kinematics solution of many TCP poses.

    Args:
        X_BT: Poses (N, 4, 4) (or (4, 4)) of the TCP T (the flange tool0 when X_FT is None) in base_link.
        params: Arm parameters (default UR5).
        X_FT: Optional fixed pose (4, 4) (or RigidTransform) of the TCP in the flange frame.

    Returns:
        Q: (N, 8, 6) joint solutions wrapped to (-pi, pi], branch order ``4*shoulder + 2*wrist + elbow`` (see
            the module docstring); rows of branches that do not exist are NaN.
        valid: (N, 8) bool, True where the branch exists; its row reproduces the pose to better than 1e-9 m and
            rad (typically 1e-14; up to 2e-10 within the band treated as wrist-singular).
    """
    X_FT = _as_transform(X_FT, "X_FT")
    X_right = None if X_FT is None else _inverse_transform(X_FT)
    return _ik(X_BT, params, None, X_right)


# ----------------------------------------------------------------------------------------------------------
# Joint-space equivalents


def nearest_equivalent(Q, q_ref, lower, upper) -> np.ndarray:
    """Per joint, the 2pi-equivalent of Q nearest to q_ref that lies inside [lower, upper].

    Revolute joints with limits wider than 2pi (the UR's +-2pi) reach each angle in two ways; a planner must
    pick the one next to where the robot is. Where no equivalent lies inside the limits the entry is NaN.

    Args:
        Q: Joint positions (..., 6) (NaN entries stay NaN).
        q_ref: Reference positions, broadcastable against Q.
        lower: Lower limits (6,).
        upper: Upper limits (6,).

    Returns:
        Array of the broadcast shape of Q and q_ref.
    """
    Q = np.asarray(Q, dtype=np.float64)
    q_ref = np.asarray(q_ref, dtype=np.float64)
    lower = np.asarray(lower, dtype=np.float64)
    upper = np.asarray(upper, dtype=np.float64)
    slack = 1e-12
    k_min = np.ceil((lower - Q) * (1.0 / _TWO_PI) - slack)
    k_max = np.floor((upper - Q) * (1.0 / _TWO_PI) + slack)
    k = np.clip(np.round((q_ref - Q) * (1.0 / _TWO_PI)), k_min, k_max)
    result = np.clip(Q + _TWO_PI * k, lower, upper)
    return np.where(k_min <= k_max, result, np.nan)


def equivalents_within_limits(q, lower, upper) -> np.ndarray:
    """Every configuration that equals q modulo 2pi per joint and lies inside the limits.

    Args:
        q: Joint positions (6,).
        lower: Lower limits (6,).
        upper: Upper limits (6,).

    Returns:
        (K, 6) array, the Cartesian product of each joint's equivalents (K = 0 if some joint has none), each
        joint's taken in the order of its shift 0, -2pi, +2pi, -4pi, ... that lies inside the limits, so row 0
        is the equivalent nearest q (q itself when it is inside the limits).
    """
    q = np.asarray(q, dtype=np.float64).reshape(-1)
    lower = np.asarray(lower, dtype=np.float64).reshape(-1)
    upper = np.asarray(upper, dtype=np.float64).reshape(-1)
    slack = 1e-12
    per_joint = []
    for value, low, high in zip(q, lower, upper):
        if not np.isfinite(value):
            return np.empty((0, q.size))
        k_min = math.ceil((low - value) / _TWO_PI - slack)
        k_max = math.floor((high - value) / _TWO_PI + slack)
        shifts = sorted(range(k_min, k_max + 1), key=lambda k: (abs(k), k))
        per_joint.append([min(max(value + _TWO_PI * k, low), high) for k in shifts])
    if any(len(values) == 0 for values in per_joint):
        return np.empty((0, q.size))
    grids = np.meshgrid(*per_joint, indexing="ij")
    return np.stack([g.reshape(-1) for g in grids], axis=1)


# ----------------------------------------------------------------------------------------------------------


class UrArm:
    """A UR arm placed in a world: base pose X_WB and a tool with TCP pose X_FT on the flange.

    Args:
        params: Arm parameters (default UR5).
        X_WB: Pose (4, 4) (or RigidTransform) of base_link in the world (default identity).
        X_FT: Pose (4, 4) (or RigidTransform) of the TCP in tool0 (default identity: TCP = flange).
    """

    def __init__(self, params: UrParameters = UR5, X_WB=None, X_FT=None):
        self.params = params
        self.X_WB = np.eye(4) if X_WB is None else _as_transform(X_WB, "X_WB")
        self.X_FT = np.eye(4) if X_FT is None else _as_transform(X_FT, "X_FT")
        self.X_BW = _inverse_transform(self.X_WB)
        self.X_TF = _inverse_transform(self.X_FT)
        for array in (self.X_WB, self.X_FT, self.X_BW, self.X_TF):
            array.setflags(write=False)

    @property
    def lower(self) -> np.ndarray:
        return self.params.lower

    @property
    def upper(self) -> np.ndarray:
        return self.params.upper

    def fk_world(self, q) -> np.ndarray:
        """Poses X_WT (N, 4, 4) of the TCP in the world for configurations q (N, 6) (or (4, 4) for (6,))."""
        return _fk(q, self.params, self.X_WB, self.X_FT)

    def ik_world(self, X_WT) -> tuple[np.ndarray, np.ndarray]:
        """All IK solutions (Q (N, 8, 6), valid (N, 8)) for TCP poses X_WT (N, 4, 4) in the world; see ik()."""
        return _ik(X_WT, self.params, self.X_BW, self.X_TF)

    def __repr__(self):
        return f"UrArm({self.params.name}, X_WB={self.X_WB.tolist()}, X_FT={self.X_FT.tolist()})"
