"""Sound lower bounds on the clearance of every checked pair at many configurations: balls first, Drake last.

The clearance of a pair (robot geometry, environment geometry) or (robot geometry, robot geometry) at a
configuration is its distance minus the checker's padding for the pair: the checker calls the
configuration colliding exactly when some active pair's clearance is <= 0 (`distance <= padding` in
`SceneGraphCollisionChecker`). The bounds, each a lower bound of the true clearance (the columns of every
array are the model's pairs, environment pairs first):

* `screen` (all pairs of every configuration): bounding balls -- ball against the environment's box,
  ball against ball -- a few flops per pair;
* `boxes` (for the entries a decision needs): the best of the ball and the distance between the two
  geometries' bounding boxes in the frame of either (for a robot geometry its support's exact half width
  along each axis, `ShapeSupport.extent`; exact when the nearest features are faces), for half-spaces
  the exact signed distance of the support; plus the pair's *slab gap*: the gap between the two
  geometries' projections on the pair's slab direction (`MotionBounds.slab_frame`), which certifies
  separation on its own;
* `capsules` (for the entries the boxes cannot decide): the distance between enclosing capsules
  (`segment_box_distance`, `segment_segment_distance`); `refine` is the best of all of these;
* `DrakePairDistances`: the exact signed distance SceneGraph computes for the two geometries, which is
  what the checker compares with the padding.

`certainly_colliding` is the converse certificate: an inscribed capsule of the robot geometry inside an
environment box (or the inscribed capsules of a self pair) overlapping by more than the margin collides
for any padding >= 0, so Drake is not needed to say so.
"""

from __future__ import annotations

import numpy as np

from glfd_drake.collision.distance_kernels import segment_box_distance, segment_segment_distance
from glfd_drake.collision.geometry_model import CollisionGeometryModel, dh_frames
from glfd_drake.collision.motion_bounds import row_blocks

#: A geometric certificate must hold by this much (m): above floating-point error and Drake's
#: narrow-phase tolerance (GJK on cylinders is good to about 1e-6 m).
CERTIFICATE_MARGIN = 1e-5
#: Configurations per block of `ClearanceBounds.screen`.
_SCREEN_BLOCK = 512


class ConfigurationPoses:
    """What every bound is computed from: the DH frames (M,7,4,4) of M configurations.

    Robot geometry poses, support centres and capsule ends follow from the frames and the geometries'
    fixed poses in them; they are computed per DH frame (a handful of small products) and only as needed.
    """

    def __init__(self, frames, bounds: ClearanceBounds):
        self.frames = frames
        self._bounds = bounds
        self._centers = None

    def __len__(self) -> int:
        return len(self.frames)

    def _rotated(self, k, local) -> np.ndarray:
        """(n,M,3) points local (n,3) of DH frame k rotated into the world at every configuration.

        One matrix product over all configurations, local (n,3) @ [R_0^T ... R_{M-1}^T] (3,3M), instead
        of M tiny ones: BLAS computes every entry with the same kernel either way (bitwise the same), at
        a fifteenth of the cost. One point takes the vector kernel, as the tiny products did."""
        M = len(self.frames)
        R = self.frames[:, k, :3, :3]
        if len(local) == 1:
            return (np.ascontiguousarray(R).reshape(3 * M, 3) @ local[0]).reshape(1, M, 3)
        return (local @ np.ascontiguousarray(R.transpose(2, 0, 1)).reshape(3, 3 * M)).reshape(len(local), M, 3)

    def _per_frame(self, points_F) -> np.ndarray:
        """(M,G,...,3) world points of per-geometry points (G,...,3) given in each geometry's DH frame."""
        frame_of = self._bounds.model.robot.frame
        M = len(self.frames)
        result = np.empty((M,) + points_F.shape)
        for k in np.unique(frame_of):
            members = np.flatnonzero(frame_of == k)
            world = (
                self._rotated(k, points_F[members].reshape(-1, 3)).transpose(1, 0, 2) + self.frames[:, k, None, :3, 3]
            )
            result[:, members] = world.reshape((M, len(members)) + points_F.shape[1:])
        return result

    @property
    def centers(self) -> np.ndarray:
        """(M,G,3) world support centres of every robot geometry."""
        if self._centers is None:
            self._centers = self._per_frame(self._bounds.model.robot.support_center_F)
        return self._centers

    def centers_by_geometry(self) -> np.ndarray:
        """(G,3,M) the world support centres, geometry-major (the layout `ClearanceBounds.screen` reads)."""
        if self._centers is not None:
            return np.ascontiguousarray(self._centers.transpose(1, 2, 0))
        frame_of = self._bounds.model.robot.frame
        center_F = self._bounds.model.robot.support_center_F
        result = np.empty((len(center_F), 3, len(self.frames)))
        for k in np.unique(frame_of):
            members = np.flatnonzero(frame_of == k)
            result[members] = self._rotated(k, center_F[members]).transpose(0, 2, 1) + self.frames[:, k, :3, 3].T
        return result

    def capsules(self) -> np.ndarray:
        """(M,G,2,3) world ends of every robot geometry's enclosing capsule."""
        return self._per_frame(self._bounds.model.robot.capsule_F)

    def inscribed(self) -> np.ndarray:
        """(M,G,2,3) world ends of every robot geometry's inscribed capsule (zeros where it has none)."""
        return self._per_frame(self._bounds.model.robot.inscribed_F)

    def at(self, rows, geometries) -> np.ndarray:
        """(K,4,4) world poses of geometries `geometries` (K,) at configuration rows (K,)."""
        robot = self._bounds.model.robot
        return self.frames[rows, robot.frame[geometries]] @ robot.X_FG[geometries]


def _transpose(R) -> np.ndarray:
    return np.swapaxes(R, -1, -2)


def _row_norms(x) -> np.ndarray:
    """(K,) Euclidean norms of the rows of x (K,3): np.linalg.norm(x, axis=1)'s own sum, without its wrapper
    (the bounds' hot path calls it on small arrays)."""
    return np.sqrt(np.add.reduce(x * x, axis=1))


class ClearanceBounds:
    """The clearance bounds of a `CollisionGeometryModel`, on (M,6) arm configurations.

    Args:
        model: the geometry model (`refresh` it when the checker changes, then call `update`).
        slab_frame: (P,) the DH frame whose z axis is each pair's slab direction (`MotionBounds`).
    """

    def __init__(self, model: CollisionGeometryModel, slab_frame):
        self.model = model
        self.update(slab_frame)

    def update(self, slab_frame) -> None:
        """Re-reads the model's geometry and pairs (after `CollisionGeometryModel.rebuild`)."""
        model = self.model
        robot, environment = model.robot, model.environment
        self.num_environment_pairs = len(model.environment_pairs)
        self.num_pairs = model.num_pairs
        self.padding = model.pair_padding
        self.slab_frame = np.asarray(slab_frame, dtype=np.int64)
        g, o = model.environment_pairs[:, 0], model.environment_pairs[:, 1]
        self._env_robot, self._env_other = g, o
        self._halfspace = environment.is_halfspace
        self._env_halfspace = environment.is_halfspace[o]
        self._env_R = environment.X_WO[o, :3, :3]  # (Pe,3,3)
        self._env_p = environment.X_WO[o, :3, 3]
        self._env_half = environment.half[o]
        self._env_inner_half = environment.inner_half[o]
        self._self_low, self._self_high = model.self_pairs[:, 0], model.self_pairs[:, 1]
        # Per robot geometry, in its own frame G: support parts (box along G's axes, segment/disk along z),
        # support centre, capsule ends.
        self._box_half = robot.support_box_half
        self._segment_half = robot.support_segment_half
        self._disk_radius = robot.support_disk_radius
        self._ball_radius = robot.support_ball_radius
        R_FG, p_FG = robot.X_FG[:, :3, :3], robot.X_FG[:, :3, 3]
        self._center_G = np.einsum("gji,gj->gi", R_FG, robot.support_center_F - p_FG)
        self._capsule_G = np.einsum("gji,gnj->gni", R_FG, robot.capsule_F - p_FG[:, None])
        self._inscribed_G = np.einsum("gji,gnj->gni", R_FG, robot.inscribed_F - p_FG[:, None])
        self._sphere_radius = robot.sphere_radius
        self._self_sphere_radii = robot.sphere_radius[self._self_low] + robot.sphere_radius[self._self_high]
        own = self._box_half + self._ball_radius[:, None]
        own[:, :2] += self._disk_radius[:, None]
        own[:, 2] += self._segment_half
        self._own_extent = own  # (G,3) half widths along G's own axes

    # --------------------------------------------------------------------------------------------
    def poses(self, Q, out=None) -> ConfigurationPoses:
        """The `ConfigurationPoses` of configurations Q (M,6) (their frames written into `out` if given)."""
        return ConfigurationPoses(dh_frames(Q, self.model.params, self.model.X_WB, out=out), self)

    def capsules_world(self, poses: ConfigurationPoses) -> np.ndarray:
        """(M,G,2,3) world ends of every robot geometry's enclosing capsule (radii: `capsule_radius`)."""
        return poses.capsules()

    @property
    def capsule_radius(self) -> np.ndarray:
        return self.model.robot.capsule_radius

    def _extent(self, geometries, directions_G) -> np.ndarray:
        """Half widths (K,) of the supports of `geometries` (K,) along unit directions (K,3) in G."""
        along_z = np.abs(directions_G[..., 2])
        across_z = np.sqrt(np.maximum(1.0 - along_z * along_z, 0.0))
        return (
            np.einsum("...i,...i->...", np.abs(directions_G), self._box_half[geometries])
            + self._segment_half[geometries] * along_z
            + self._disk_radius[geometries] * across_z
            + self._ball_radius[geometries]
        )

    def screen(self, poses: ConfigurationPoses, pairs=None, out=None) -> np.ndarray:
        """(M,P) ball bounds of every pair: the robot geometry's bounding ball against the environment's box
        (exact point-box distance) or the other geometry's ball.

        `pairs` (P,) bool computes only those columns (the others are +inf); `out` (M,P) receives the
        bounds when given. Computed pair-major (rows of (3,M) coordinates gathered contiguously), the hot
        loop of every certified check.
        """
        center = poses.centers_by_geometry()  # (G,3,M)
        M = center.shape[2]
        wanted = np.ones(self.num_pairs, dtype=bool) if pairs is None else np.asarray(pairs, dtype=bool)
        bounds = np.empty((M, self.num_pairs)) if out is None else out
        # In blocks of configurations whose (pairs, 3, block) intermediates stay in the cache: the gathers
        # run from memory otherwise (three times slower); a configuration's bounds do not depend on the
        # block it is in.
        for first, last in row_blocks(M, _SCREEN_BLOCK):
            bounds[first:last] = self._screen_block(center[:, :, first:last], wanted).T
        return bounds

    def _screen_block(self, center, wanted) -> np.ndarray:
        """(P,m) the ball bounds of `screen` at m configurations from their centres (G,3,m)."""
        M = center.shape[2]
        bounds = np.full((self.num_pairs, M), np.inf)
        Pe = self.num_environment_pairs
        environment = self.model.environment
        if wanted[:Pe].any():
            # Per environment box concerned (a handful): the balls of its pairs' robot geometries.
            columns = np.flatnonzero(wanted[:Pe])
            for o in np.unique(self._env_other[columns]):
                mine = columns[self._env_other[columns] == o]
                g = self._env_robot[mine]
                R, p = environment.X_WO[o, :3, :3], environment.X_WO[o, :3, 3]
                local = np.matmul(R.T, center[g] - p[None, :, None])  # (K,3,M) in the box's frame
                if environment.is_halfspace[o]:
                    distance = local[:, 2]
                else:
                    excess = np.maximum(np.abs(local) - environment.half[o][None, :, None], 0.0)
                    distance = np.sqrt(np.einsum("kim,kim->km", excess, excess))
                bounds[mine] = distance - self._sphere_radius[g][:, None]
        if wanted[Pe:].any():
            columns = np.flatnonzero(wanted[Pe:])
            between = center[self._self_high[columns]] - center[self._self_low[columns]]  # (K,3,M)
            bounds[Pe + columns] = (
                np.sqrt(np.einsum("kim,kim->km", between, between)) - self._self_sphere_radii[columns][:, None]
            )
        if wanted.all():
            bounds -= self.padding[:, None]
        else:  # (the other rows stay +inf)
            rows = np.flatnonzero(wanted)
            bounds[rows] -= self.padding[rows, None]
        return bounds

    def boxes(self, poses: ConfigurationPoses, rows, pairs):
        """(distance bound (K,), slab gap (K,)) of single entries: configuration rows (K,) of `poses`, pairs (K,).

        The distance bound is the best of the ball and the bounding boxes in either frame (the exact
        signed distance for half-spaces); the slab gap is the gap between the two geometries' projections
        on the pair's slab direction (-inf for half-spaces); both minus the padding.
        """
        rows = np.asarray(rows, dtype=np.int64)
        pairs = np.asarray(pairs, dtype=np.int64)
        K = len(pairs)
        distance = np.empty(K)
        slab = np.empty(K)
        Pe = self.num_environment_pairs
        environment = pairs < Pe
        if environment.any():
            e = pairs[environment]
            k = rows[environment]
            g = self._env_robot[e]
            X = poses.at(k, g)  # (Ke,4,4)
            R, p = X[:, :3, :3], X[:, :3, 3]
            center = np.einsum("kij,kj->ki", R, self._center_G[g]) + p
            R_env, p_env, half = self._env_R[e], self._env_p[e], self._env_half[e]
            # Ball, then bounding boxes in the environment box's frame and in the geometry's frame.
            local = np.einsum("kj,kji->ki", center - p_env, R_env)
            excess = np.maximum(np.abs(local) - half, 0.0)
            ball = _row_norms(excess) - self._sphere_radius[g]
            axes_G = _transpose(R) @ R_env  # column i: environment axis i in G
            extent = self._extent(g[:, None], _transpose(axes_G))  # (Ke,3) along the environment axes
            gap = np.maximum(np.abs(local) - extent - half, 0.0)
            best = np.maximum(ball, _row_norms(gap))
            box_extent = (np.abs(axes_G) @ half[:, :, None])[..., 0]  # the box's half widths along G's axes
            own_offset = np.einsum("kji,kj->ki", R, p_env - center)
            gap = np.maximum(np.abs(own_offset) - box_extent - self._own_extent[g], 0.0)
            best = np.maximum(best, _row_norms(gap))
            # Half-spaces (z <= 0 of their frame): the support's exact signed distance.
            halfspace = self._env_halfspace[e]
            best = np.where(halfspace, local[:, 2] - extent[:, 2], best)
            distance[environment] = best
            # Slab along the world's vertical (the environment's slab frame is DH frame 0, whose z is up).
            n = poses.frames[k, 0, :3, 2]
            n_G = np.einsum("kji,kj->ki", R, n)
            env_extent = (np.abs(np.einsum("kji,kj->ki", R_env, n)) * half).sum(axis=1)
            slab_gap = np.abs(np.einsum("ki,ki->k", center - p_env, n)) - self._extent(g, n_G) - env_extent
            slab[environment] = np.where(halfspace, -np.inf, slab_gap)
        if (~environment).any():
            s = pairs[~environment] - Pe
            k = rows[~environment]
            low, high = self._self_low[s], self._self_high[s]
            X1, X2 = poses.at(k, low), poses.at(k, high)
            R1, R2 = X1[:, :3, :3], X2[:, :3, :3]
            c1 = np.einsum("kij,kj->ki", R1, self._center_G[low]) + X1[:, :3, 3]
            c2 = np.einsum("kij,kj->ki", R2, self._center_G[high]) + X2[:, :3, 3]
            between = c2 - c1
            best = _row_norms(between) - self._sphere_radius[low] - self._sphere_radius[high]
            for first, R_first, second, R_second, sign in ((low, R1, high, R2, 1.0), (high, R2, low, R1, -1.0)):
                axes_second = _transpose(_transpose(R_second) @ R_first)  # row i: first's axis i in second's frame
                offset = np.einsum("kji,kj->ki", R_first, sign * between)
                gap = np.maximum(
                    np.abs(offset) - self._own_extent[first] - self._extent(second[:, None], axes_second), 0.0
                )
                best = np.maximum(best, _row_norms(gap))
            distance[~environment] = best
            n = poses.frames[k, self.slab_frame[pairs[~environment]], :3, 2]
            extent_1 = self._extent(low, np.einsum("kji,kj->ki", R1, n))
            extent_2 = self._extent(high, np.einsum("kji,kj->ki", R2, n))
            slab[~environment] = np.abs(np.einsum("ki,ki->k", between, n)) - extent_1 - extent_2
        padding = self.padding[pairs]
        return distance - padding, slab - padding

    def capsules(self, poses: ConfigurationPoses, rows, pairs) -> np.ndarray:
        """(K,) the distance between the enclosing capsules (or capsule and environment box), minus the
        padding, of single entries; -inf for half-spaces (whose `boxes` bound is exact)."""
        rows = np.asarray(rows, dtype=np.int64)
        pairs = np.asarray(pairs, dtype=np.int64)
        distance = np.empty(len(pairs))
        Pe = self.num_environment_pairs
        radius = self.model.robot.capsule_radius
        environment = pairs < Pe
        if environment.any():
            e = pairs[environment]
            g = self._env_robot[e]
            X = poses.at(rows[environment], g)
            ends = self._capsule_G[g] @ _transpose(X[:, :3, :3]) + X[:, None, :3, 3]
            ends_local = (ends - self._env_p[e][:, None]) @ self._env_R[e]
            value = segment_box_distance(ends_local[:, 0], ends_local[:, 1], self._env_half[e]) - radius[g]
            distance[environment] = np.where(self._env_halfspace[e], -np.inf, value)
        if (~environment).any():
            s = pairs[~environment] - Pe
            low, high = self._self_low[s], self._self_high[s]
            X1, X2 = poses.at(rows[~environment], low), poses.at(rows[~environment], high)
            a = self._capsule_G[low] @ _transpose(X1[:, :3, :3]) + X1[:, None, :3, 3]
            b = self._capsule_G[high] @ _transpose(X2[:, :3, :3]) + X2[:, None, :3, 3]
            distance[~environment] = (
                segment_segment_distance(a[:, 0], a[:, 1], b[:, 0], b[:, 1]) - radius[low] - radius[high]
            )
        return distance - self.padding[pairs]

    def refine(self, poses: ConfigurationPoses, rows, pairs):
        """(distance bound (K,), slab gap (K,)): the best of every numpy bound of single entries (`boxes` and
        `capsules`) and the slab gap."""
        distance, slab = self.boxes(poses, rows, pairs)
        return np.maximum(distance, self.capsules(poses, rows, pairs)), slab

    def certainly_colliding(self, poses: ConfigurationPoses, rows, pairs) -> np.ndarray:
        """(K,) True where the pair certainly collides: inscribed capsules overlap by more than the margin.

        Environment pairs against boxes with an inner box (boxes, cylinders, spheres...) and half-spaces;
        self pairs whose geometries both have an inscribed capsule. Any padding >= 0 makes these collide.
        """
        rows = np.asarray(rows, dtype=np.int64)
        pairs = np.asarray(pairs, dtype=np.int64)
        result = np.zeros(len(pairs), dtype=bool)
        robot = self.model.robot
        Pe = self.num_environment_pairs
        environment = pairs < Pe
        if environment.any():
            e = pairs[environment]
            X = poses.at(rows[environment], self._env_robot[e])
            ends = self._inscribed_G[self._env_robot[e]] @ _transpose(X[:, :3, :3]) + X[:, None, :3, 3]
            result[environment] = self.certainly_colliding_environment(ends, e)
        if (~environment).any():
            s = pairs[~environment] - Pe
            k = rows[~environment]
            low, high = self._self_low[s], self._self_high[s]
            usable = np.isfinite(robot.inscribed_radius[low]) & np.isfinite(robot.inscribed_radius[high])
            X1, X2 = poses.at(k, low), poses.at(k, high)
            a = self._inscribed_G[low] @ _transpose(X1[:, :3, :3]) + X1[:, None, :3, 3]
            b = self._inscribed_G[high] @ _transpose(X2[:, :3, :3]) + X2[:, None, :3, 3]
            distance = segment_segment_distance(a[:, 0], a[:, 1], b[:, 0], b[:, 1])
            overlap = distance < robot.inscribed_radius[low] + robot.inscribed_radius[high] - CERTIFICATE_MARGIN
            result[~environment] = usable & overlap
        return result

    def certainly_colliding_environment(self, inscribed_ends, pairs) -> np.ndarray:
        """(K,) `certainly_colliding` of environment pairs `pairs` (K,) from the world ends (K,2,3) of their
        robot geometry's inscribed capsule (`ConfigurationPoses.inscribed`, which callers may keep)."""
        e = np.asarray(pairs, dtype=np.int64)
        radius = self.model.robot.inscribed_radius[self._env_robot[e]]
        halfspace = self._env_halfspace[e]
        usable = np.isfinite(radius) & (np.isfinite(self._env_inner_half[e]).all(axis=1) | halfspace)
        local = (inscribed_ends - self._env_p[e][:, None]) @ self._env_R[e]
        inner = np.where(np.isfinite(self._env_inner_half[e]), self._env_inner_half[e], 0.0)
        box_overlap = segment_box_distance(local[:, 0], local[:, 1], inner) < radius - CERTIFICATE_MARGIN
        halfspace_overlap = local[:, :, 2].min(axis=1) - radius < -CERTIFICATE_MARGIN
        return usable & np.where(halfspace, halfspace_overlap, box_overlap)


class DrakePairDistances:
    """Exact signed distances of single geometry pairs from the checker's own SceneGraph context.

    Args:
        checker: the SceneGraphCollisionChecker; model: its `CollisionGeometryModel`.
        full_positions: callable (6,) arm configuration -> the checker plant's positions.
    """

    def __init__(self, checker, model: CollisionGeometryModel, full_positions):
        self.checker = checker
        self.model = model
        self.full_positions = full_positions

    def pair_ids(self, pair):
        model = self.model
        Pe = len(model.environment_pairs)
        if pair < Pe:
            g, o = model.environment_pairs[pair]
            return model.robot.geometry_id[g], model.environment.geometry_id[o]
        low, high = model.self_pairs[pair - Pe]
        return model.robot.geometry_id[low], model.robot.geometry_id[high]

    def clearances(self, q, pairs) -> np.ndarray:
        """(K,) signed distance minus the pair's padding of `pairs` (K,) at one arm configuration q (6,)."""
        self.checker.UpdatePositions(self.full_positions(q))
        query = self.checker.model_context().GetQueryObject()
        padding = self.model.pair_padding
        result = np.empty(len(pairs))
        for position, pair in enumerate(pairs):
            id_a, id_b = self.pair_ids(int(pair))
            result[position] = query.ComputeSignedDistancePairClosestPoints(id_a, id_b).distance - padding[pair]
        return result
