"""How far any point of a robot geometry can move along a straight joint motion: per-joint radii from the plant.

For a straight joint motion q(t) = q_a + t (q_b - q_a), a point p fixed in DH frame k moves with velocity
sum_j dq_j w_j x (p - c_j) (w_j the unit axis of joint j, c_j any point on it), so it travels at most

    sum_j |dq_j| dist(p, axis_j(t))  <=  sum_j r[g, j] |dq_j|,

where r[g, j] bounds the distance of every point of geometry g from joint j's axis over *all*
configurations. The radii are configuration-independent and derived here from the geometry
(`CollisionGeometryModel`, itself read from the plant), never typed in:

* joint k, the joint of g's own DH frame: g and axis k are fixed relative to each other, so
  r[g, k] = max over g's extreme points of their distance to the axis (+ the extreme-point slack);
* joint j < k: pick a point c_i on each axis i = j+1 .. k. A point on a joint's axis does not move when
  that joint turns, so c_{i+1} and c_i are fixed in DH frame i and |c_{i+1} - c_i| is a constant, and so
  is the distance of c_{j+1} from axis j (axis j+1 turns about axis j rigidly) and |p - c_k| for p in g.
  The triangle inequality along the chain gives, for every configuration,

      dist(p, axis_j) <= dist(c_{j+1}, axis_j) + sum_{i=j+1}^{k-1} |c_{i+1} - c_i| + max_p |p - c_k|.

  Every choice of the points gives a valid bound; the positions along the axes are chosen to make it
  small (dynamic programming on a grid along each axis), and the bound is evaluated exactly at the points
  chosen -- so a coarse grid costs tightness, never soundness. The bound is attained by a
  stretched arm, so it is tight for the UR's parallel shoulder-elbow-wrist axes;
* joints j > k do not move g: r[g, j] = 0.

What matters is how far the *set* g moves (the distance of g to anything changes by at most the Hausdorff
distance between g(t) and g(0)). A cylinder, capsule or sphere whose axis is joint k's axis is mapped
onto itself when joint k turns, so that joint does not move it: r[g, k] = 0 (`symmetric_about`). This is
what makes a housing turning in its own bearing (the UR's joint housings) cost nothing.

Self-collision pairs: joints upstream of both geometries move them rigidly together, so the distance
between g1 (frame k1 <= k2) and g2 changes only through joints k1+1 .. k2, at most by
sum_{j > k1} r[g2, j] |dq_j| (g2's motion seen from frame k1, where g1 is fixed). If g1 is symmetric about
the axis of joint k1+1 (fixed in frame k1), turning that joint moves g2 about a symmetry axis of g1, which
changes no distance to g1: that column is 0 too.

Then, with clearances c(a), c(b) of a pair at the two ends and D its bound over the motion, the pair's
distance at q(t) is at least max(c(a) - t D, c(b) - (1 - t) D) >= (c(a) + c(b) - D) / 2: the motion is
free when c(a) + c(b) > D for every pair (Schwarzer, Saha and Latombe, IEEE T-RO 2005).
"""

from __future__ import annotations

import numpy as np

from glfd_drake.collision.geometry_model import CollisionGeometryModel, dh_frames


def _distance_to_line(points, origin, direction) -> np.ndarray:
    offset = points - origin
    return np.linalg.norm(offset - np.outer(offset @ direction, direction), axis=1)


def joint_radii(
    model: CollisionGeometryModel,
    of_capsules: bool = False,
    symmetric: bool = True,
    grid_half_width: float = 0.6,
    grid_points: int = 241,
) -> np.ndarray:
    """(G,6) r[g, j]: the largest distance of any point of robot geometry g from joint j+1's axis, over all
    configurations (see the module docstring for the derivation).

    `of_capsules=True` bounds the points of each geometry's enclosing capsule instead (its ends, plus its
    radius), which map updates need to follow a capsule along a motion. `symmetric=False` keeps the own
    joint's radius of geometries symmetric about it (then every *point* moves at most the bound, not only
    the set).

    The points c_i on the axes are chosen by dynamic programming over a grid of positions along each axis
    (`grid_points` within +-`grid_half_width` m of the DH frame origin), one backward pass per geometry
    for all its upstream joints; the bound is the chain's exact length through the points chosen.
    """
    robot = model.robot
    frames = dh_frames(np.zeros(6), model.params, model.X_WB)[0]  # (7,4,4); the constants are the same at any q
    origin = frames[:, :3, 3]  # origin[i] lies on the axis of joint i+1
    axis = frames[:, :3, 2]  # axis direction of joint i+1
    grid = np.linspace(-grid_half_width, grid_half_width, grid_points)
    on_axis = origin[:6, None, :] + grid[None, :, None] * axis[:6, None, :]  # (6,n,3) candidate points c
    radii = np.zeros((len(robot), 6))
    for g in range(len(robot)):
        k = int(robot.frame[g])
        if k == 0:
            continue
        points_F = robot.capsule_F[g] if of_capsules else robot.extreme_points_F[g]
        slack = float(robot.capsule_radius[g] if of_capsules else robot.extreme_slack[g])
        points_W = points_F @ frames[k, :3, :3].T + frames[k, :3, 3]
        radii[g, k - 1] = _distance_to_line(points_W, origin[k - 1], axis[k - 1]).max() + slack
        # to_go[i][m]: the least chain length from grid point m of axis i (0-based, carrying c_{i+1}) to g,
        # on a subsample of the extreme points (it only chooses the points; the bound uses all of them).
        coarse_W = points_W[:: max(1, len(points_W) // 256)]
        to_go = {k - 1: np.linalg.norm(coarse_W[None, :, :] - on_axis[k - 1][:, None, :], axis=2).max(axis=1)}
        step_choice = {}
        for i in range(k - 2, -1, -1):
            link = np.linalg.norm(on_axis[i][:, None, :] - on_axis[i + 1][None, :, :], axis=2)  # (n,n)
            total = link + to_go[i + 1][None, :]
            step_choice[i] = np.argmin(total, axis=1)
            to_go[i] = total[np.arange(grid_points), step_choice[i]]
        for j in range(1, k):  # joint j (1-based) upstream of frame k; c_{j+1} lies on axis index j
            first = _distance_to_line(on_axis[j], origin[j - 1], axis[j - 1]) + to_go[j]
            m = int(np.argmin(first))
            # The exact chain length through the chosen points (sound whatever the grid missed).
            chain = [on_axis[j][m]]
            for i in range(j, k - 1):
                m = int(step_choice[i][m])
                chain.append(on_axis[i + 1][m])
            chain = np.array(chain)
            value = _distance_to_line(chain[:1], origin[j - 1], axis[j - 1])[0]
            value += np.linalg.norm(np.diff(chain, axis=0), axis=1).sum()
            value += np.linalg.norm(points_W - chain[-1], axis=1).max()
            radii[g, j - 1] = value + slack
        # A cylinder, capsule or sphere on its own joint's axis is mapped onto itself by that joint; so is
        # its enclosing capsule (same axis).
        if symmetric and symmetric_about(model, g, k):
            radii[g, k - 1] = 0.0
    return radii


def symmetric_about(model: CollisionGeometryModel, geometry: int, joint: int) -> bool:
    """Whether robot geometry `geometry` is mapped onto itself by turning joint `joint` (1-based).

    True for a cylinder, capsule or sphere (an exact support with no box part) whose axis (or, for a
    sphere, whose centre) lies on the joint's axis; the joint's axis must be fixed in the geometry's DH
    frame or the one before it (joint == frame or frame + 1).
    """
    robot = model.robot
    support = robot.supports[geometry]
    if not support.exact or support.box_half.any():
        return False
    k = int(robot.frame[geometry])
    if joint not in (k, k + 1) or not 1 <= joint <= 6:
        return False
    frames = dh_frames(np.zeros(6), model.params, model.X_WB)[0]
    X_WG = frames[k] @ robot.X_FG[geometry]
    center = X_WG[:3, :3] @ support.center + X_WG[:3, 3]
    origin, direction = frames[joint - 1, :3, 3], frames[joint - 1, :3, 2]
    on_axis = _distance_to_line(center[None], origin, direction)[0] < 1e-9
    is_ball = support.segment_half == 0.0 and support.disk_radius == 0.0
    aligned = is_ball or np.linalg.norm(np.cross(X_WG[:3, 2], direction)) < 1e-9
    return bool(on_axis and aligned)


class MotionBounds:
    """Per pair of the model (environment pairs, then self pairs), the radii that bound its distance change.

    Two certificates per pair, each with its own radii (the segment is free for the pair when either holds):

    * distance: the pair's distance changes by at most `pair_radii` . |dq|;
    * slab: the gap between the pair's projections on a direction n changes by at most `slab_radii` . |dq|.
      n is the z axis of DH frame `slab_frame` (the world's vertical for environment pairs; for self pairs
      the axis of the first joint after the first geometry's frame), fixed relative to the first geometry.
      A point turning about an axis parallel to n keeps its projection on n, so the joints whose axes stay
      parallel to n in every configuration (the axis of joint f + 1, and the following ones while the DH
      twist alpha is 0: the UR's shoulder, elbow and wrist-1 axes) do not count. This is what certifies a
      tool moving about the vertical base axis above a table, or a wrist housing turning next to the
      forearm it almost touches along their common axis direction.

    Args:
        model: the `CollisionGeometryModel`.

    Attributes:
        geometry_radii: (G,6) `joint_radii(model)`.
        capsule_radii: (G,6) the same for the geometries' enclosing capsules.
        pair_radii: (P,6) rows: the robot geometry's radii for environment pairs; the second geometry's
            radii beyond the first geometry's DH frame for self pairs.
        slab_frame: (P,) DH frame whose z axis is the pair's slab direction.
        slab_radii: (P,6) `pair_radii` without the joints whose axes stay parallel to the slab direction.
    """

    def __init__(self, model: CollisionGeometryModel):
        self.geometry_radii = joint_radii(model)
        self.capsule_radii = joint_radii(model, of_capsules=True)
        self._robot = model.robot
        self._symmetric = {}
        self.update_pairs(model)

    def _symmetric_about(self, model, geometry, joint) -> bool:
        key = (model.robot.name[geometry], joint)
        if key not in self._symmetric:
            self._symmetric[key] = symmetric_about(model, geometry, joint)
        return self._symmetric[key]

    def update_pairs(self, model: CollisionGeometryModel) -> None:
        """Recomputes the pair rows after the model's pairs changed (the geometry radii stay, unless the
        robot's geometry itself changed)."""
        if model.robot is not self._robot:
            self.geometry_radii = joint_radii(model)
            self.capsule_radii = joint_radii(model, of_capsules=True)
            self._robot = model.robot
            self._symmetric = {}
        environment_rows = self.geometry_radii[model.environment_pairs[:, 0]]
        low, high = model.self_pairs[:, 0], model.self_pairs[:, 1]
        self_rows = self.geometry_radii[high].copy()
        self_rows[np.arange(6)[None, :] < model.robot.frame[low][:, None]] = 0.0
        self_frame = model.robot.frame[low].copy()
        for row, first in enumerate(low):
            joint = int(model.robot.frame[first]) + 1
            if joint <= 6 and self._symmetric_about(model, int(first), joint):
                self_rows[row, joint - 1] = 0.0
                self_frame[row] = joint  # the first geometry turns with joint `joint` as if fixed in its frame
        self.pair_radii = np.concatenate([environment_rows, self_rows]).reshape(-1, 6)
        self.slab_frame = np.concatenate([np.zeros(len(environment_rows), dtype=np.int64), self_frame])
        alpha = np.asarray(model.params.alpha, dtype=float)
        if getattr(self, "_parallel_alpha", None) is None or not np.array_equal(self._parallel_alpha, alpha):
            # parallel[f, j-1]: axis of joint j stays parallel to z of frame f (once per arm: the pairs of a
            # moving object are re-read on every move).
            parallel = np.zeros((7, 6), dtype=bool)
            for f in range(7):
                for j in range(f + 1, 7):  # the axis of joint j is the z axis of frame j - 1
                    if np.all(np.isclose(np.sin(alpha[f : j - 1]), 0.0, atol=1e-12)):
                        parallel[f, j - 1] = True
            self._parallel, self._parallel_alpha = parallel, alpha.copy()
        self.slab_radii = np.where(self._parallel[np.minimum(self.slab_frame, 6)], 0.0, self.pair_radii)

    def displacement(self, dq) -> np.ndarray:
        """(M,P) bound on how much each pair's distance can change along the straight motions dq (M,6)."""
        return single_threaded_product(np.abs(np.asarray(dq, dtype=float)), self.pair_radii.T)

    def slab_displacement(self, dq) -> np.ndarray:
        """(M,P) bound on how much each pair's slab gap can change along the straight motions dq (M,6)."""
        return single_threaded_product(np.abs(np.asarray(dq, dtype=float)), self.slab_radii.T)


#: OpenBLAS runs a matrix product on the calling thread when m * n * k is at most this (its
#: SMP_THRESHOLD_MIN x GEMM_MULTITHREAD_THRESHOLD); above, it wakes its threads.
_SINGLE_THREAD_WORK = 65536 * 4


def single_threaded_product(left, right) -> np.ndarray:
    """left (M,K) @ right (K,N), in row blocks small enough for BLAS to keep each on the calling thread.

    The motion bounds are thin products (K = 6) over many motions: BLAS's threads cost more to wake and
    join than the product itself, and on a shared machine their spinning takes a core from other work
    (a third of a certified map build's CPU time went there). Every block has at least two rows, so every
    entry is computed by the same matrix-matrix kernel as one product of all rows: the result is bitwise
    the same.
    """
    M, K = left.shape
    rows = max(2, _SINGLE_THREAD_WORK // max(K * right.shape[1], 1) - 1)
    if M <= rows + 1:
        return left @ right
    result = np.empty((M, right.shape[1]))
    for first, last in row_blocks(M, rows):
        np.matmul(left[first:last], right, out=result[first:last])
    return result


def row_blocks(num_rows: int, size: int) -> list:
    """(first, last) bounds of consecutive blocks of at most `size` rows (`size` + 1 for the last) covering
    num_rows rows, none of one row unless num_rows is 1: BLAS computes a one-row product with its vector
    kernel, whose rounding differs from the matrix kernel's, so blocks of two rows or more give every row
    the bits one product of all rows gives it."""
    starts = list(range(0, num_rows, size))
    if len(starts) > 1 and num_rows - starts[-1] == 1:
        starts.pop()  # the last block takes that row
    return list(zip(starts, starts[1:] + [num_rows]))
