"""Exact, vectorised distances between segments, points and boxes (the kernels of the capsule bounds).

Every function works on stacked arrays (leading axes broadcast element by element), so thousands of
capsule pairs are measured in a few numpy passes. Each returns the *exact* distance (up to rounding):
the certified checks use them as lower bounds of the distance between the shapes the capsules enclose.
"""

from __future__ import annotations

import numpy as np


def point_segment_distance(point, segment_start, segment_end) -> np.ndarray:
    """Distance (...,) from points (...,3) to segments given by their ends (...,3)."""
    direction = segment_end - segment_start
    length_squared = np.einsum("...i,...i->...", direction, direction)
    t = np.einsum("...i,...i->...", point - segment_start, direction) / np.maximum(length_squared, 1e-300)
    t = np.clip(t, 0.0, 1.0)
    closest = segment_start + t[..., None] * direction
    return np.linalg.norm(point - closest, axis=-1)


def segment_segment_distance(start_1, end_1, start_2, end_2) -> np.ndarray:
    """Exact distance (...,) between segments start_1-end_1 and start_2-end_2 (each (...,3)).

    The closest parameters (s, t) in [0,1]^2 of the two segments: s minimises the distance of the
    infinite lines, clamped to [0,1]; t is the closest point of segment 2 to s's point, and when t has
    to be clamped, s is recomputed for the clamped t (Ericson, Real-Time Collision Detection 5.1.9). The
    distance is a convex function of (s, t); this sequence lands on its minimiser over the square,
    including the parallel and point (zero-length) cases, which take s = 0.
    """
    d1 = end_1 - start_1
    d2 = end_2 - start_2
    r = start_1 - start_2
    a = np.einsum("...i,...i->...", d1, d1)
    e = np.einsum("...i,...i->...", d2, d2)
    f = np.einsum("...i,...i->...", d2, r)
    c = np.einsum("...i,...i->...", d1, r)
    b = np.einsum("...i,...i->...", d1, d2)
    tiny = 1e-300
    denominator = a * e - b * b
    parallel = denominator <= 1e-12 * np.maximum(a * e, tiny)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(parallel, 0.0, np.clip((b * f - c * e) / np.where(parallel, 1.0, denominator), 0.0, 1.0))
        s = np.where(a <= tiny, 0.0, s)
        t = np.where(e <= tiny, 0.0, (b * s + f) / np.where(e <= tiny, 1.0, e))
        t_clamped = np.clip(t, 0.0, 1.0)
        s_again = np.clip((b * t_clamped - c) / np.where(a <= tiny, 1.0, a), 0.0, 1.0)
    # t clamped (or segment 2 a point, t = 0): s is the closest parameter to that point of segment 2.
    s = np.where(((t_clamped != t) | (e <= tiny)) & (a > tiny), s_again, s)
    closest_1 = start_1 + s[..., None] * d1
    closest_2 = start_2 + t_clamped[..., None] * d2
    return np.linalg.norm(closest_1 - closest_2, axis=-1)


def segment_box_distance(start_B, end_B, half_extents) -> np.ndarray:
    """Exact distance (M,) between segments (M,3)-(M,3) and the solid boxes |x_i| <= h_i, in the box frame B.

    `half_extents` is (3,) for one box or (M,3) for one box per segment. Along the segment a + t d,
    t in [0, 1], g(t) = sum_i max(0, |a_i + t d_i| - h_i)^2 is the squared distance to the box: convex and
    continuously differentiable, with g' piecewise linear between the (at most 6) parameters where a
    coordinate crosses a face plane. The largest breakpoint with g' <= 0 and the smallest with g' >= 0
    bracket the minimiser with no breakpoint between them, so g' is linear there and its root is exact.
    0 where the segment meets the box.
    """
    a = np.asarray(start_B, dtype=float)
    d = np.asarray(end_B, dtype=float) - a
    h = np.broadcast_to(np.asarray(half_extents, dtype=float), a.shape)
    M = len(a)
    with np.errstate(divide="ignore", invalid="ignore"):
        crossings = np.concatenate([(-h - a) / d, (h - a) / d], axis=1)  # (M,6)
    t = np.concatenate(
        [np.zeros((M, 1)), np.ones((M, 1)), np.where(np.isfinite(crossings), np.clip(crossings, 0.0, 1.0), 0.0)], axis=1
    )  # (M,8)
    p = a[:, None, :] + t[..., None] * d[:, None, :]
    excess = np.maximum(np.abs(p) - h[:, None, :], 0.0)
    slope = (excess * np.sign(p) * d[:, None, :]).sum(axis=2)  # g'/2 at each breakpoint
    t_left = np.where(slope <= 0.0, t, -np.inf).max(axis=1)
    t_right = np.where(slope >= 0.0, t, np.inf).min(axis=1)
    slope_left = np.take_along_axis(slope, np.argmax(np.where(slope <= 0.0, t, -np.inf), axis=1)[:, None], 1)[:, 0]
    slope_right = np.take_along_axis(slope, np.argmin(np.where(slope >= 0.0, t, np.inf), axis=1)[:, None], 1)[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        root = t_left - slope_left * (t_right - t_left) / (slope_right - slope_left)
    # g'(0) >= 0: minimum at 0; g'(1) <= 0: at 1; a flat bracket: anywhere in it.
    root = np.where(np.isfinite(t_left), np.where(np.isfinite(t_right), root, 1.0), 0.0)
    root = np.where(np.isfinite(root), np.clip(root, 0.0, 1.0), np.where(np.isfinite(t_left), t_left, 0.0))
    p = a + root[:, None] * d
    excess = np.maximum(np.abs(p) - h, 0.0)
    return np.sqrt((excess * excess).sum(axis=1))
