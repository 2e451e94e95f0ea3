"""A conservative capsule model of the arm, for the spatial pre-filter of map updates.

Every collision geometry of every robot body (the UR5's links and whatever is welded to them, e.g. the
tool) is enclosed in a capsule (a segment plus a radius) fixed in one of the arm's DH frames: a cylinder
or capsule by its own axis segment and radius, a box by its longest axis and the half-diagonal of the other
two, a sphere by a point. Capsule segments for thousands of configurations come from a vectorised DH
chain, so "could this configuration, or this straight joint motion, touch an object?" (the object given by
a bounding ball) is answered with array operations, and only the configurations and edges that pass go on
to exact Drake collision checks.

Why the edge test is conservative: while the joints move along q_a + t (q_b - q_a), a point p rigidly
attached to DH frame f moves with speed at most sum_{k<=f} |dq_k| * dist(p, axis_k) <= sum_k |dq_k| r_k,
with r_k = |p - o_{k-1}| (joint k's axis passes through o_{k-1}). A configuration-free bound is the chain
length rho_k = sum_{j=k..f} sqrt(a_j^2 + d_j^2) + |p in frame f| (triangle inequality); a tighter one starts
from r_k measured at an end of the edge, which only joints k+1.. can change (see `RobotCapsules.sweep`).
Every point of a capsule segment obeys the bound of its farther end, so the segment moves at most D over the
motion and stays within D/2 of one of its two end positions: an edge whose end clearances both exceed D/2
cannot touch the object.
"""

from __future__ import annotations

import numpy as np

def bounding_capsule(shape):
    """(half_length, radius) of a capsule along the shape frame's axis `axis` that encloses the shape.

    Returns:
        (axis, half_length, radius): axis index 0/1/2 of the segment in the shape's frame.

    Raises:
        ValueError: for shapes without a closed-form bound here (meshes); callers check those exactly.
    """
    name = type(shape).__name__
    if name in ("Cylinder", "Capsule"):
        return 2, 0.5 * shape.length(), shape.radius()
    if name == "Sphere":
        return 2, 0.0, shape.radius()
    if name == "Ellipsoid":
        return 2, 0.0, max(shape.a(), shape.b(), shape.c())
    if name == "Box":
        half = 0.5 * np.array([shape.width(), shape.depth(), shape.height()])
        axis = int(np.argmax(half))
        others = np.delete(half, axis)
        return axis, float(half[axis]), float(np.linalg.norm(others))
    raise ValueError(f"no bounding capsule for Drake shape {name}")


def bounding_radius(shape) -> float:
    """Radius of a ball about the shape's frame origin that encloses the Drake shape (ValueError: meshes)."""
    _, half_length, radius = bounding_capsule(shape)
    return float(np.hypot(half_length, radius)) if type(shape).__name__ != "Capsule" else half_length + radius


def dh_frames(q, params, X_WB) -> np.ndarray:
    """World poses (M,7,4,4) of the DH frames 0..6 (0 = base_link) for configurations q (M,6)."""
    q = np.asarray(q, dtype=float).reshape(-1, 6)
    M = len(q)
    frames = np.empty((M, 7, 4, 4))
    frames[:, 0] = X_WB
    c, s = np.cos(q), np.sin(q)
    ca, sa = np.cos(params.alpha), np.sin(params.alpha)
    for i in range(6):
        T = np.zeros((M, 4, 4))
        T[:, 0, 0] = c[:, i]
        T[:, 0, 1] = -s[:, i] * ca[i]
        T[:, 0, 2] = s[:, i] * sa[i]
        T[:, 0, 3] = params.a[i] * c[:, i]
        T[:, 1, 0] = s[:, i]
        T[:, 1, 1] = c[:, i] * ca[i]
        T[:, 1, 2] = -c[:, i] * sa[i]
        T[:, 1, 3] = params.a[i] * s[:, i]
        T[:, 2, 1] = sa[i]
        T[:, 2, 2] = ca[i]
        T[:, 2, 3] = params.d[i]
        T[:, 3, 3] = 1.0
        frames[:, i + 1] = frames[:, i] @ T
    return frames


class ObjectBound:
    """What the pre-filter knows of an object: an enclosing ball and an enclosing box in its frame O.

    Args:
        shape: pydrake Box, Cylinder, Sphere, Capsule or Ellipsoid (ValueError for others).
        X_WO: (4,4) pose of the object frame in the world.
    """

    def __init__(self, shape, X_WO):
        name = type(shape).__name__
        if name == "Box":
            half = 0.5 * np.array([shape.width(), shape.depth(), shape.height()])
        elif name in ("Cylinder", "Capsule"):
            extra = shape.radius() if name == "Capsule" else 0.0
            half = np.array([shape.radius(), shape.radius(), 0.5 * shape.length() + extra])
        elif name == "Sphere":
            half = np.full(3, shape.radius())
        elif name == "Ellipsoid":
            half = np.array([shape.a(), shape.b(), shape.c()])
        else:
            raise ValueError(f"no bounding volume for Drake shape {name}")
        self.X_WO = np.asarray(X_WO, dtype=float)
        self.half_extents = half
        self.ball_radius = bounding_radius(shape)
        self.kind = name
        self.shape = shape

    def contains(self, points_W, margin=1e-6) -> np.ndarray:
        """(...,) True where a point lies inside the object, at least `margin` from its surface.

        A robot geometry with an interior point strictly inside the object certainly collides with it, so
        such configurations need no collision query.
        """
        p = (np.asarray(points_W, dtype=float) - self.X_WO[:3, 3]) @ self.X_WO[:3, :3]
        if self.kind == "Box":
            return np.all(np.abs(p) < self.half_extents - margin, axis=-1)
        if self.kind == "Sphere":
            return np.linalg.norm(p, axis=-1) < self.shape.radius() - margin
        if self.kind == "Cylinder":
            return ((np.hypot(p[..., 0], p[..., 1]) < self.shape.radius() - margin)
                    & (np.abs(p[..., 2]) < 0.5 * self.shape.length() - margin))
        if self.kind == "Capsule":
            z = np.clip(p[..., 2], -0.5 * self.shape.length(), 0.5 * self.shape.length())
            return np.linalg.norm(p - np.stack([0 * z, 0 * z, z], axis=-1), axis=-1) < self.shape.radius() - margin
        return np.zeros(p.shape[:-1], dtype=bool)  # ellipsoids: no certificate, always queried

    def distance_lower_bound(self, start_W, end_W) -> np.ndarray:
        """(...,) a lower bound on the distance from segments (...,3)-(...,3) to the object.

        The larger of two valid bounds: the distance to the enclosing ball, and the largest gap between
        the segment's and the enclosing box's projections on one of the box axes (a separating axis).
        """
        center = self.X_WO[:3, 3]
        ball = _point_segment_distance(center, start_W, end_W) - self.ball_radius
        R = self.X_WO[:3, :3]
        start_O = (start_W - center) @ R
        end_O = (end_W - center) @ R
        low = np.minimum(start_O, end_O)
        high = np.maximum(start_O, end_O)
        gap = np.maximum(low - self.half_extents, -self.half_extents - high).max(axis=-1)
        return np.maximum(ball, gap)


def _point_segment_distance(point, segment_start, segment_end) -> np.ndarray:
    """Distance (...,) from a point (3,) to segments given by their ends (...,3)."""
    direction = segment_end - segment_start
    length_squared = np.einsum("...i,...i->...", direction, direction)
    t = np.einsum("...i,...i->...", point - segment_start, direction) / np.maximum(length_squared, 1e-300)
    t = np.clip(t, 0.0, 1.0)
    closest = segment_start + t[..., None] * direction
    return np.linalg.norm(point - closest, axis=-1)


class RobotCapsules:
    """Bounding capsules of the arm's collision geometry, each fixed in a DH frame.

    Args:
        checker: the SceneGraphCollisionChecker of the scenario (its plant and geometry define the arm).
        arm: the scenario's UrArm (DH parameters and X_WB); its DH frames must carry the robot bodies.
        robot_model_instance_name: the arm's model instance (its joints are the DH joints, in order).

    Attributes:
        frame: (S,) DH frame index (0..6) each capsule is fixed in.
        segment: (S,2,3) capsule segment ends in their DH frame.
        radius: (S,) capsule radii.
        joint_reach: (S,6) bound on the distance of any capsule segment point from each joint axis (0 for
            joints that do not move it).
        exact_only: True when some robot geometry had no bounding capsule (then everything counts as near).
    """

    def __init__(self, checker, arm, robot_model_instance_name="ur5"):
        from pydrake.geometry import Role
        from pydrake.multibody.tree import BodyIndex

        plant = checker.plant()
        inspector = checker.model().scene_graph().model_inspector()
        robot = plant.GetModelInstanceByName(robot_model_instance_name)
        context = plant.CreateDefaultContext()
        self.params = arm.params
        self.X_WB = np.asarray(arm.X_WB, dtype=float)
        rng = np.random.default_rng(7)
        probes = rng.uniform(-np.pi, np.pi, size=(2, 6))
        probe_frames = dh_frames(probes, self.params, self.X_WB)
        frames, segments, radii = [], [], []
        self.exact_only = False
        for index in range(plant.num_bodies()):
            body = plant.get_body(BodyIndex(index))
            if not checker.IsPartOfRobot(body):
                continue
            frame_id = plant.GetBodyFrameIdIfExists(body.index())
            geometries = inspector.GetGeometries(frame_id, Role.kProximity) if frame_id is not None else []
            if not geometries:
                continue
            # The DH frame this body is rigidly attached to: its relative pose is the same at both probes.
            relative = []
            for probe, q in enumerate(probes):
                plant.SetPositions(context, robot, q)
                X_WBody = plant.EvalBodyPoseInWorld(context, body).GetAsMatrix4()
                relative.append(np.linalg.inv(probe_frames[probe]) @ X_WBody)
            fixed = [k for k in range(7) if np.allclose(relative[0][k], relative[1][k], atol=1e-9)]
            if not fixed:
                self.exact_only = True
                continue
            k = max(fixed)
            X_FBody = relative[0][k]
            for geometry in geometries:
                try:
                    axis, half_length, radius = bounding_capsule(inspector.GetShape(geometry))
                except ValueError:
                    self.exact_only = True
                    continue
                X_FG = X_FBody @ inspector.GetPoseInFrame(geometry).GetAsMatrix4()
                ends = np.zeros((2, 4))
                ends[:, 3] = 1.0
                ends[0, axis], ends[1, axis] = -half_length, half_length
                frames.append(k)
                segments.append((X_FG @ ends.T).T[:, :3])
                radii.append(radius)
        self.frame = np.asarray(frames, dtype=np.int64)
        self.segment = np.asarray(segments, dtype=float).reshape(-1, 2, 3)
        self.radius = np.asarray(radii, dtype=float)
        link = np.hypot(self.params.a, self.params.d)  # |o_j - o_{j-1}|, j = 1..6
        reach = np.zeros((len(self.frame), 6))
        for s, (f, ends) in enumerate(zip(self.frame, self.segment)):
            farthest = np.linalg.norm(ends, axis=1).max()
            for k in range(1, f + 1):  # joint k moves frames k..6; its axis passes through o_{k-1}
                reach[s, k - 1] = link[k - 1:f].sum() + farthest
        self.joint_reach = reach

    @property
    def num_capsules(self) -> int:
        return len(self.frame)

    def segments_in_world(self, q) -> np.ndarray:
        """World capsule segment ends (M,S,2,3) for configurations q (M,6)."""
        frames = dh_frames(q, self.params, self.X_WB)[:, self.frame]  # (M,S,4,4)
        return np.einsum("msij,skj->mski", frames[:, :, :3, :3], self.segment) + frames[:, :, None, :3, 3]

    def surely_collides(self, segments_W, bound: ObjectBound) -> np.ndarray:
        """(M,) True where an interior point of some robot geometry is strictly inside the object -- a
        collision, certain without a query.

        The interior points are 5 points strictly between the ends of each capsule segment: the segment
        is the axis of a cylinder or capsule, the longest centre line of a box, so they lie inside it.
        """
        t = np.array([0.1, 0.3, 0.5, 0.7, 0.9])
        start, end = segments_W[:, :, None, 0], segments_W[:, :, None, 1]
        points = start + t[None, None, :, None] * (end - start)  # (M,S,5,3)
        return bound.contains(points).any(axis=(1, 2))

    def clearance(self, segments_W, bound: ObjectBound) -> np.ndarray:
        """(M,S) lower bound on the distance between each capsule and the object; <= 0: may touch.

        Args:
            segments_W: (M,S,2,3) from `segments_in_world`.
            bound: the object's ObjectBound.
        """
        return bound.distance_lower_bound(segments_W[:, :, 0], segments_W[:, :, 1]) - self.radius

    def lever_arms(self, q, segments_W=None) -> np.ndarray:
        """(M,S,6) distance of each capsule segment from the origin o_{k-1} on joint k's axis (0 if unmoved).

        The larger of the two segment ends' distances, so it bounds every point of the segment.
        """
        frames = dh_frames(q, self.params, self.X_WB)
        if segments_W is None:
            segments_W = self.segments_in_world(q)
        origins = frames[:, :6, :3, 3]  # o_0..o_5: joint k's axis passes through o_{k-1}
        distance = np.linalg.norm(segments_W[:, :, :, None, :] - origins[:, None, None, :, :], axis=-1)
        lever = distance.max(axis=2)  # (M,S,6)
        moved = np.arange(6)[None, :] < self.frame[:, None]  # joint k+1 moves frame f iff k < f
        return np.where(moved[None], lever, 0.0)

    def sweep(self, q_a, q_b, lever_a=None, lever_b=None) -> np.ndarray:
        """(E,S) bound D on how far any point of each capsule moves along the motions q_a -> q_b.

        Without lever arms: D = sum_k |dq_k| rho_k with the configuration-free chain bound rho_k. With
        the lever arms r_k = |p - o_{k-1}| at an end: r_k changes only through joints k+1.. (joints up to
        k move p and o_{k-1} rigidly or rotate p about an axis through o_{k-1}), so over the motion
        R_k <= r_k + sum_{j>k} |dq_j| R_j (computed from the wrist down), and D <= sum_k |dq_k| R_k.
        Both ends give a bound; the smaller one is used.
        """
        dq = np.abs(np.asarray(q_b) - np.asarray(q_a))  # (E,6)
        if lever_a is None:
            return dq @ self.joint_reach.T
        bounds = []
        for lever in (lever_a, lever_b):
            R = np.zeros_like(lever)
            outer = np.zeros(lever.shape[:2])  # sum_{j>k} |dq_j| R_j
            for k in range(5, -1, -1):
                R[:, :, k] = np.where(lever[:, :, k] > 0.0, lever[:, :, k] + outer, 0.0)
                outer = outer + dq[:, None, k] * R[:, :, k]
            bounds.append(outer)  # after the loop: sum_k |dq_k| R_k
        return np.minimum(bounds[0], bounds[1])

    @staticmethod
    def edges_clear(clearance_a, clearance_b, sweep) -> np.ndarray:
        """(E,) True where no capsule can reach the object during the motion (see the module doc).

        Args:
            clearance_a, clearance_b: (E,S) `clearance` at the two end configurations.
            sweep: (E,S) `sweep` of the edges.
        """
        return (np.minimum(clearance_a, clearance_b) > 0.5 * sweep).all(axis=1)
