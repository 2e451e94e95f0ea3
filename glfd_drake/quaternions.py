"""Batch unit-quaternion algebra (w, x, y, z) on (N, 4) arrays, for the orientation DMP and demos.

Conventions: quaternions are scalar-first, Hamilton product; a world-frame angular velocity w
satisfies q_dot = 1/2 (0, w) * q. `log` returns the rotation vector (angle times axis, the "full
angle" convention, i.e. twice the pure-quaternion logarithm of Koutras & Doulgeri), so that a
constant angular velocity w for time t gives log = w t.
"""

from __future__ import annotations

import numpy as np


def product(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a * b of (..., 4) arrays (broadcasting)."""
    aw, av = a[..., :1], a[..., 1:]
    bw, bv = b[..., :1], b[..., 1:]
    w = aw * bw - np.sum(av * bv, axis=-1, keepdims=True)
    v = aw * bv + bw * av + np.cross(av, bv)
    return np.concatenate([w, v], axis=-1)


def conjugate(q: np.ndarray) -> np.ndarray:
    """Conjugate (= inverse for unit quaternions) of (..., 4)."""
    return np.concatenate([q[..., :1], -q[..., 1:]], axis=-1)


def exp(r: np.ndarray) -> np.ndarray:
    """Unit quaternion of rotation vectors r (..., 3): (cos(|r|/2), sin(|r|/2) r/|r|)."""
    angle = np.linalg.norm(r, axis=-1, keepdims=True)
    half = 0.5 * angle
    # sin(half)/angle, written with np.sinc (sin(pi x)/(pi x)) to stay exact at angle = 0.
    scale = 0.5 * np.sinc(half / np.pi)
    return np.concatenate([np.cos(half), scale * r], axis=-1)


def log(q: np.ndarray) -> np.ndarray:
    """Rotation vector (..., 3) of unit quaternions q (..., 4), with angle 2 atan2(|v|, w) in [0, 2 pi].

    The sign of q is kept (no shortest-path folding), so a sign-continuous quaternion sequence gives a
    continuous rotation-vector sequence even through 180 degrees. Fold with `shortest` first if the
    rotation of at most pi is wanted.
    """
    w = q[..., :1]
    v = q[..., 1:]
    sin_half = np.linalg.norm(v, axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(sin_half, w)
    # angle / sin_half -> 2 / w as sin_half -> 0 (w -> +1).
    with np.errstate(invalid="ignore", divide="ignore"):
        scale = np.where(
            sin_half > 1e-12, angle / np.where(sin_half > 1e-12, sin_half, 1.0), 2.0 / np.where(np.abs(w) > 0.5, w, 1.0)
        )
    return scale * v


def shortest(q: np.ndarray) -> np.ndarray:
    """Sign of each quaternion chosen so that w >= 0 (the rotation of at most pi)."""
    return np.where(q[..., :1] < 0.0, -q, q)


def make_continuous(q: np.ndarray) -> np.ndarray:
    """Flips signs along axis 0 so consecutive quaternions have non-negative dot products."""
    q = np.array(q, dtype=float, copy=True)
    if len(q) < 2:
        return q
    flips = np.einsum("ij,ij->i", q[1:], q[:-1]) < 0.0
    sign = np.ones(len(q))
    sign[1:] = np.where(np.cumsum(flips) % 2 == 1, -1.0, 1.0)
    return q * sign[:, None]


def _skew(r: np.ndarray) -> np.ndarray:
    """Skew-symmetric matrices [r]x (..., 3, 3)."""
    S = np.zeros(r.shape[:-1] + (3, 3))
    S[..., 0, 1], S[..., 0, 2] = -r[..., 2], r[..., 1]
    S[..., 1, 0], S[..., 1, 2] = r[..., 2], -r[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -r[..., 1], r[..., 0]
    return S


def right_jacobian(r: np.ndarray) -> np.ndarray:
    """Right Jacobian J_r(r) (..., 3, 3) of the rotation-vector exponential.

    If R = Exp(-e) R_G with constant R_G, the world angular velocity is w = -J_r(e) e_dot; this is
    the quaternion-log Jacobian that maps the orientation DMP's e_dot to angular velocity.
    J_r = I - (1 - cos a)/a^2 [r] + (a - sin a)/a^3 [r]^2 with a = |r|.
    """
    angle = np.linalg.norm(r, axis=-1)[..., None, None]
    small = angle < 1e-4
    a = np.where(small, 1.0, angle)
    c1 = np.where(small, 0.5 - angle**2 / 24.0, (1.0 - np.cos(a)) / a**2)
    c2 = np.where(small, 1.0 / 6.0 - angle**2 / 120.0, (a - np.sin(a)) / a**3)
    S = _skew(r)
    return np.eye(3) - c1 * S + c2 * (S @ S)


def right_jacobian_inverse(r: np.ndarray) -> np.ndarray:
    """Inverse of `right_jacobian` (..., 3, 3): e_dot = -J_r(e)^-1 w; singular only at |r| = 2 pi.

    J_r^-1 = I + 1/2 [r] + (1/a^2 - cot(a/2)/(2a)) [r]^2.
    """
    angle = np.linalg.norm(r, axis=-1)[..., None, None]
    small = angle < 1e-4
    a = np.where(small, 1.0, angle)
    c2 = np.where(small, 1.0 / 12.0 + angle**2 / 720.0, 1.0 / a**2 - 0.5 / (a * np.tan(0.5 * a)))
    S = _skew(r)
    return np.eye(3) + 0.5 * S + c2 * (S @ S)
