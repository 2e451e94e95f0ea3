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

    Computed coordinate by coordinate on (breakpoints, M) rows (contiguous passes; the (M, 8, 3) form runs
    numpy's inner loops three elements at a time); the slope at the bracket's ends is recomputed there
    from the same formula, so every value is the one the breakpoint had.
    """
    a = np.ascontiguousarray(np.asarray(start_B, dtype=float).T)  # (3,M)
    h = np.broadcast_to(np.asarray(half_extents, dtype=float), a.T.shape).T
    return segment_box_distance_by_coordinate(a, np.ascontiguousarray(np.asarray(end_B, dtype=float).T), h)


def segment_box_distance_by_coordinate(start_B, end_B, half_extents) -> np.ndarray:
    """`segment_box_distance` of segments and boxes given coordinate-major: (3,M) arrays (rows x, y, z)."""
    a = np.asarray(start_B, dtype=float)
    d = end_B - a
    h = np.ascontiguousarray(half_extents, dtype=float)
    minus_h = -h
    M = a.shape[1]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.empty((8, M))  # the breakpoints: 0, 1 and the face crossings inside [0, 1] (else 0)
        t[0], t[1] = 0.0, 1.0
        np.divide(minus_h - a, d, out=t[2:5])
        np.divide(h - a, d, out=t[5:8])
        crossings = t[2:]
        outside = ~np.isfinite(crossings)
        np.minimum(np.maximum(crossings, 0.0, out=crossings), 1.0, out=crossings)
        crossings[outside] = 0.0

        def slope(at):
            """g'/2 at parameters `at` (..., M): sum_i (p_i - clip(p_i, -h_i, h_i)) d_i, p = a + t d."""
            total = None
            for i in range(3):
                p = at * d[i]
                p += a[i]
                p -= np.minimum(np.maximum(p, minus_h[i]), h[i])  # clip, without np.clip's wrapper
                p *= d[i]
                total = p if total is None else np.add(total, p, out=total)
            return total

        slopes = slope(t)
        t_left = np.where(slopes <= 0.0, t, -np.inf).max(axis=0)
        t_right = np.where(slopes >= 0.0, t, np.inf).min(axis=0)
        slope_left, slope_right = slope(t_left), slope(t_right)  # (nan where the end is infinite: unused)
        root = t_left - slope_left * (t_right - t_left) / (slope_right - slope_left)
    # g'(0) >= 0: minimum at 0; g'(1) <= 0: at 1; a flat bracket: anywhere in it.
    root = np.where(np.isfinite(t_left), np.where(np.isfinite(t_right), root, 1.0), 0.0)
    clipped = np.minimum(np.maximum(root, 0.0), 1.0)
    root = np.where(np.isfinite(root), clipped, np.where(np.isfinite(t_left), t_left, 0.0))
    squared = None
    for i in range(3):
        excess = root * d[i]
        excess += a[i]
        np.abs(excess, out=excess)
        excess -= h[i]
        np.maximum(excess, 0.0, out=excess)
        excess *= excess
        squared = excess if squared is None else np.add(squared, excess, out=squared)
    return np.sqrt(squared)
