"""Pose helpers on batches of homogeneous transforms: (N, 4, 4) poses and (N, 3, 3) rotations.

Every function accepts a single pose (4, 4) / rotation (3, 3) as well and then returns the unbatched result.
Quaternions are (w, x, y, z) everywhere in this package (Drake's order; scipy uses (x, y, z, w) internally).
pydrake is imported only inside the RigidTransform conversions, so the numerical cores stay light.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

__all__ = [
    "make_pose",
    "inverse_poses",
    "tool_axis",
    "rotation_angle_between",
    "pose_errors",
    "pose_distance",
    "quaternion_wxyz_from_matrix",
    "matrix_from_quaternion_wxyz",
    "poses_from_positions_quaternions",
    "positions_quaternions_from_poses",
    "interpolate_poses",
    "rigid_transform_from_matrix",
    "matrix_from_rigid_transform",
    "rigid_transforms_from_matrices",
    "matrices_from_rigid_transforms",
    "as_rigid_transform",
    "rigid_transform_from_position_quaternion",
]


def _rotations(R) -> np.ndarray:
    """Rotation block (..., 3, 3) of rotations (..., 3, 3) or poses (..., 4, 4)."""
    R = np.asarray(R, dtype=np.float64)
    if R.shape[-2:] == (4, 4):
        return R[..., :3, :3]
    if R.shape[-2:] != (3, 3):
        raise ValueError(f"expected rotations (..., 3, 3) or poses (..., 4, 4), got shape {R.shape}")
    return R


def _poses(X, name="X") -> np.ndarray:
    X = np.asarray(X, dtype=np.float64)
    if X.shape[-2:] != (4, 4):
        raise ValueError(f"{name} must have shape (..., 4, 4), got {X.shape}")
    return X


def make_pose(p, R=None) -> np.ndarray:
    """Homogeneous transforms from positions and rotation matrices.

    Args:
        p: Positions (..., 3) (m).
        R: Rotations (..., 3, 3), broadcastable against p; identity when None.

    Returns:
        Poses (..., 4, 4) of the broadcast batch shape.
    """
    p = np.asarray(p, dtype=np.float64)
    if p.shape[-1:] != (3,):
        raise ValueError(f"p must have shape (..., 3), got {p.shape}")
    R = np.eye(3) if R is None else _rotations(R)
    batch = np.broadcast_shapes(p.shape[:-1], R.shape[:-2])
    X = np.zeros(batch + (4, 4))
    X[..., :3, :3] = R
    X[..., :3, 3] = p
    X[..., 3, 3] = 1.0
    return X


def inverse_poses(X) -> np.ndarray:
    """Inverses (..., 4, 4) of rigid transforms, using R^T instead of a general matrix inverse."""
    X = _poses(X)
    R_T = np.swapaxes(X[..., :3, :3], -1, -2)
    return make_pose(-np.einsum("...ij,...j->...i", R_T, X[..., :3, 3]), R_T)


def tool_axis(X, axis: int = 2) -> np.ndarray:
    """The unit vector of one axis of each pose's frame, in the reference frame.

    Args:
        X: Poses (..., 4, 4) or rotations (..., 3, 3).
        axis: 0, 1 or 2 for the x, y or z axis (the tool's approach axis is z).

    Returns:
        (..., 3) array: column `axis` of each rotation.
    """
    if axis not in (0, 1, 2):
        raise ValueError(f"axis must be 0, 1 or 2, got {axis}")
    return np.array(_rotations(X)[..., :, axis])


def rotation_angle_between(R1, R2) -> np.ndarray:
    """Angle (rad, in [0, pi]) of the relative rotation R1^T R2, accurate near 0 and near pi.

    Uses atan2(|vee(R - R^T)| / 2, (trace R - 1) / 2) rather than arccos of the trace, which loses half the
    digits for small angles.

    Args:
        R1: Rotations (..., 3, 3) or poses (..., 4, 4).
        R2: Rotations or poses broadcastable against R1.

    Returns:
        (...,) array of angles.
    """
    R = np.einsum("...ji,...jk->...ik", _rotations(R1), _rotations(R2))
    cos_angle = 0.5 * (R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2] - 1.0)
    sx = R[..., 2, 1] - R[..., 1, 2]
    sy = R[..., 0, 2] - R[..., 2, 0]
    sz = R[..., 1, 0] - R[..., 0, 1]
    sin_angle = 0.5 * np.sqrt(sx * sx + sy * sy + sz * sz)
    return np.arctan2(sin_angle, cos_angle)


def pose_errors(X_A, X_B) -> tuple[np.ndarray, np.ndarray]:
    """Translation distance (m) and rotation angle (rad) between poses.

    Args:
        X_A: Poses (..., 4, 4).
        X_B: Poses broadcastable against X_A.

    Returns:
        (translation (...,), rotation (...,)).
    """
    X_A = _poses(X_A, "X_A")
    X_B = _poses(X_B, "X_B")
    translation = np.linalg.norm(X_A[..., :3, 3] - X_B[..., :3, 3], axis=-1)
    return translation, rotation_angle_between(X_A, X_B)


def pose_distance(X_A, X_B, rotation_weight: float = 1.0) -> np.ndarray:
    """A scalar pose metric: translation distance + rotation_weight * rotation angle.

    Args:
        X_A: Poses (..., 4, 4).
        X_B: Poses broadcastable against X_A.
        rotation_weight: Metres per radian, how much one radian of rotation counts (1.0: 1 rad = 1 m).

    Returns:
        (...,) distances.
    """
    translation, rotation = pose_errors(X_A, X_B)
    return translation + rotation_weight * rotation


def quaternion_wxyz_from_matrix(R) -> np.ndarray:
    """Unit quaternions (w, x, y, z) of rotations, canonical sign w >= 0.

    Args:
        R: Rotations (..., 3, 3) or poses (..., 4, 4).

    Returns:
        (..., 4) quaternions; the sign is chosen with w >= 0 (and the first non-zero of x, y, z positive when
        w = 0), so equal rotations give equal quaternions.
    """
    R = _rotations(R)
    batch = R.shape[:-2]
    xyzw = Rotation.from_matrix(R.reshape(-1, 3, 3)).as_quat(canonical=True)
    return np.concatenate([xyzw[:, 3:], xyzw[:, :3]], axis=1).reshape(batch + (4,))


def matrix_from_quaternion_wxyz(q) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of quaternions (..., 4) in (w, x, y, z) order (normalised first).

    Raises:
        ValueError: if a quaternion has zero (or non-finite) norm.
    """
    q = np.asarray(q, dtype=np.float64)
    if q.shape[-1:] != (4,):
        raise ValueError(f"quaternions must have shape (..., 4) (w, x, y, z), got {q.shape}")
    flat = q.reshape(-1, 4)
    norms = np.linalg.norm(flat, axis=1)
    if not np.all(np.isfinite(norms) & (norms > 0.0)):
        raise ValueError("quaternions must be finite and non-zero")
    xyzw = np.concatenate([flat[:, 1:], flat[:, :1]], axis=1)
    return Rotation.from_quat(xyzw).as_matrix().reshape(q.shape[:-1] + (3, 3))


def poses_from_positions_quaternions(p, q) -> np.ndarray:
    """Poses (..., 4, 4) from positions (..., 3) and quaternions (..., 4) (w, x, y, z)."""
    return make_pose(p, matrix_from_quaternion_wxyz(q))


def positions_quaternions_from_poses(X) -> tuple[np.ndarray, np.ndarray]:
    """Positions (..., 3) and canonical quaternions (..., 4) (w, x, y, z) of poses (..., 4, 4)."""
    X = _poses(X)
    return np.array(X[..., :3, 3]), quaternion_wxyz_from_matrix(X)


def interpolate_poses(X_A, X_B, fractions) -> np.ndarray:
    """Interpolates between poses: linear in position, along the shortest geodesic (slerp) in rotation.

    Args:
        X_A: Start poses (..., 4, 4).
        X_B: End poses (..., 4, 4), broadcastable against X_A.
        fractions: Interpolation parameters s (0 gives X_A, 1 gives X_B). A scalar or an array broadcast
            against the batch shape of X_A / X_B; for a single pair (4, 4), an (M,) array gives M poses.

    Returns:
        Poses (broadcast batch shape, 4, 4).
    """
    X_A = _poses(X_A, "X_A")
    X_B = _poses(X_B, "X_B")
    s = np.asarray(fractions, dtype=np.float64)
    batch = np.broadcast_shapes(X_A.shape[:-2], X_B.shape[:-2], s.shape)
    X_A = np.broadcast_to(X_A, batch + (4, 4)).reshape(-1, 4, 4)
    X_B = np.broadcast_to(X_B, batch + (4, 4)).reshape(-1, 4, 4)
    s = np.broadcast_to(s, batch).reshape(-1)
    R_A = X_A[:, :3, :3]
    R_AB = np.einsum("nji,njk->nik", R_A, X_B[:, :3, :3])
    rotvec = Rotation.from_matrix(R_AB).as_rotvec()
    R = R_A @ Rotation.from_rotvec(rotvec * s[:, None]).as_matrix()
    p = (1.0 - s)[:, None] * X_A[:, :3, 3] + s[:, None] * X_B[:, :3, 3]
    return make_pose(p, R).reshape(batch + (4, 4))


def rigid_transform_from_matrix(X):
    """pydrake RigidTransform of one pose (4, 4)."""
    from pydrake.math import RigidTransform

    return RigidTransform(_poses(X).reshape(4, 4))


def matrix_from_rigid_transform(X) -> np.ndarray:
    """The (4, 4) matrix of a pydrake RigidTransform."""
    return np.array(X.GetAsMatrix4())


def rigid_transforms_from_matrices(X) -> list:
    """List of pydrake RigidTransforms from poses (N, 4, 4)."""
    from pydrake.math import RigidTransform

    return [RigidTransform(pose) for pose in _poses(X).reshape(-1, 4, 4)]


def matrices_from_rigid_transforms(transforms) -> np.ndarray:
    """Poses (N, 4, 4) from a sequence of pydrake RigidTransforms."""
    return np.array([X.GetAsMatrix4() for X in transforms], dtype=np.float64).reshape(-1, 4, 4)


def as_rigid_transform(X):
    """pydrake RigidTransform of an optional pose argument: identity for None, a RigidTransform as is, or a
    (4, 4) matrix, so functions can take a pose in whichever form their caller holds it."""
    from pydrake.math import RigidTransform

    if X is None:
        return RigidTransform()
    if isinstance(X, RigidTransform):
        return X
    return RigidTransform(np.asarray(X, dtype=float))


def rigid_transform_from_position_quaternion(p, q_wxyz):
    """pydrake RigidTransform from a position (3,) and a quaternion (4,) (w, x, y, z), renormalised first
    (a sampled or transmitted quaternion is unit only to its precision)."""
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.math import RigidTransform

    q = np.asarray(q_wxyz, dtype=float)
    q = q / np.linalg.norm(q)
    return RigidTransform(Quaternion(q[0], q[1], q[2], q[3]), np.asarray(p, dtype=float))
