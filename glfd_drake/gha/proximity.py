"""A capsule model of the arm, for the geometric pre-classification of map updates.

Every collision geometry of every robot body (the UR5's links and whatever is welded to them, e.g. the
tool) is fixed in one of the arm's DH frames and described by two capsules on the same axis: an outer one
that encloses it (a cylinder or capsule by its own axis segment and radius, a box by its longest axis and
the half-diagonal of the other two, a sphere by a point) and an inner one that it encloses (a cylinder's
axis shortened by its radius at both ends, a box's longest axis shortened by its smallest half-extent with
that radius). Capsule segments for thousands of configurations come from a vectorised DH chain, and exact
segment-box distances decide most configurations without a collision query:

* the outer capsule farther from the object than the checker's padding (plus a margin) for every geometry:
  the configuration (known collision-free without the object) is still free;
* some inner capsule overlapping the object's interior by more than the margin: it collides;
* otherwise it is checked exactly by Drake.

Straight joint motions are checked by Drake at discrete samples (k / n of the way, see
`RobotCollisionQueries.edges_free`), so the same classification applies to each sample. `CapsuleBoxIndex`
keeps, per stored edge and capsule, the axis-aligned box of that capsule over all the edge's samples, so
the edges an object can reach are found with a spatial index and no kinematics at update time.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

# A geometric certificate must hold by this much (m), well above floating-point and Drake's narrow-phase
# tolerances; pairs closer to contact than this are left to Drake.
CERTAINTY_MARGIN = 1e-4

CLEAR, NEAR, OVERLAP = 0, 1, 2


def bounding_capsule(shape):
    """(axis, half_length, radius) of a capsule along the shape frame's axis `axis` that encloses the shape.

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


def inscribed_capsule(shape):
    """(half_length, radius) of a capsule on `bounding_capsule`'s axis (same centre) inside the shape."""
    name = type(shape).__name__
    if name == "Cylinder":
        half, radius = 0.5 * shape.length(), shape.radius()
        return max(half - radius, 0.0), min(half, radius)
    if name == "Capsule":
        return 0.5 * shape.length(), shape.radius()
    if name == "Sphere":
        return 0.0, shape.radius()
    if name == "Ellipsoid":
        return 0.0, min(shape.a(), shape.b(), shape.c())
    if name == "Box":
        half = np.sort(0.5 * np.array([shape.width(), shape.depth(), shape.height()]))
        return float(half[2] - half[0]), float(half[0])
    raise ValueError(f"no inscribed capsule for Drake shape {name}")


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
    T = np.zeros((M, 4, 4))
    T[:, 3, 3] = 1.0
    for i in range(6):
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
        np.matmul(frames[:, i], T, out=frames[:, i + 1])
    return frames


class ObjectBound:
    """The object as the geometric classification sees it, in its frame O.

    Boxes and spheres are exact; cylinders, capsules and ellipsoids are enclosed in a box (and their
    bounding ball) and enclose a smaller box.

    Args:
        shape: pydrake Box, Cylinder, Sphere, Capsule or Ellipsoid (ValueError for others).
        X_WO: (4,4) pose of the object frame in the world.
    """

    def __init__(self, shape, X_WO):
        name = type(shape).__name__
        if name == "Box":
            half = 0.5 * np.array([shape.width(), shape.depth(), shape.height()])
            inner = half
        elif name in ("Cylinder", "Capsule"):
            extra = shape.radius() if name == "Capsule" else 0.0
            half = np.array([shape.radius(), shape.radius(), 0.5 * shape.length() + extra])
            inner = np.array([shape.radius() / np.sqrt(2.0), shape.radius() / np.sqrt(2.0), 0.5 * shape.length()])
        elif name == "Sphere":
            half = np.full(3, shape.radius())
            inner = half / np.sqrt(3.0)
        elif name == "Ellipsoid":
            half = np.array([shape.a(), shape.b(), shape.c()])
            inner = half / np.sqrt(3.0)
        else:
            raise ValueError(f"no bounding volume for Drake shape {name}")
        self.X_WO = np.asarray(X_WO, dtype=float)
        self.half_extents = half
        self.inner_half_extents = inner
        self.ball_radius = bounding_radius(shape)
        self.kind = name
        self.shape = shape

    def world_box(self):
        """(lo (3,), hi (3,)) world axis-aligned box around the object."""
        reach = np.abs(self.X_WO[:3, :3]) @ self.half_extents
        return self.X_WO[:3, 3] - reach, self.X_WO[:3, 3] + reach

    def _in_frame(self, points_W):
        return (np.asarray(points_W, dtype=float) - self.X_WO[:3, 3]) @ self.X_WO[:3, :3]

    def capsule_clearance(self, start_W, end_W, radius) -> np.ndarray:
        """(P,) lower bound on the distance between capsules (segments (P,3)-(P,3), radii (P,)) and the object.

        Exact for box and sphere objects.
        """
        start_O, end_O = self._in_frame(start_W), self._in_frame(end_W)
        if self.kind == "Sphere":
            return _point_segment_distance(np.zeros(3), start_O, end_O) - self.shape.radius() - radius
        distance = segment_box_distance(start_O, end_O, self.half_extents)
        if self.kind != "Box":
            distance = np.maximum(distance, _point_segment_distance(np.zeros(3), start_O, end_O) - self.ball_radius)
        return distance - radius

    def contains(self, points_W, margin=CERTAINTY_MARGIN) -> np.ndarray:
        """(...,) True where a point lies inside the object, at least `margin` from its surface."""
        p = self._in_frame(points_W)
        if self.kind == "Box":
            return np.all(np.abs(p) < self.half_extents - margin, axis=-1)
        if self.kind == "Sphere":
            return np.linalg.norm(p, axis=-1) < self.shape.radius() - margin
        if self.kind == "Cylinder":
            return (np.hypot(p[..., 0], p[..., 1]) < self.shape.radius() - margin) & (
                np.abs(p[..., 2]) < 0.5 * self.shape.length() - margin
            )
        return np.all(np.abs(p) < self.inner_half_extents - margin, axis=-1)

    def capsule_overlaps(self, start_W, end_W, radius, margin=CERTAINTY_MARGIN) -> np.ndarray:
        """(P,) True where the capsules certainly overlap the object's interior by more than `margin`."""
        start_O, end_O = self._in_frame(start_W), self._in_frame(end_W)
        if self.kind == "Sphere":
            return _point_segment_distance(np.zeros(3), start_O, end_O) < self.shape.radius() + radius - margin
        return segment_box_distance(start_O, end_O, self.inner_half_extents) < radius - margin


def _point_segment_distance(point, segment_start, segment_end) -> np.ndarray:
    """Distance (...,) from a point (3,) to segments given by their ends (...,3)."""
    direction = segment_end - segment_start
    length_squared = np.einsum("...i,...i->...", direction, direction)
    t = np.einsum("...i,...i->...", point - segment_start, direction) / np.maximum(length_squared, 1e-300)
    t = np.clip(t, 0.0, 1.0)
    closest = segment_start + t[..., None] * direction
    return np.linalg.norm(point - closest, axis=-1)


def segment_box_distance(start_B, end_B, half_extents) -> np.ndarray:
    """Exact distance (M,) between segments (M,3)-(M,3) and the solid box |x_i| <= h_i, in its frame B.

    Along the segment a + t d, t in [0, 1], g(t) = sum_i max(0, |a_i + t d_i| - h_i)^2 is the squared
    distance to the box: convex and continuously differentiable, with g' piecewise linear between the
    (at most 6) parameters where a coordinate crosses a face plane. The largest breakpoint with g' <= 0 and
    the smallest with g' >= 0 bracket the minimiser with no breakpoint between them, so g' is linear
    there and its root is exact. 0 where the segment meets the box.
    """
    a = np.asarray(start_B, dtype=float)
    d = np.asarray(end_B, dtype=float) - a
    h = np.asarray(half_extents, dtype=float)
    M = len(a)
    with np.errstate(divide="ignore", invalid="ignore"):
        crossings = np.concatenate([(-h - a) / d, (h - a) / d], axis=1)  # (M,6)
    t = np.concatenate(
        [np.zeros((M, 1)), np.ones((M, 1)), np.where(np.isfinite(crossings), np.clip(crossings, 0.0, 1.0), 0.0)], axis=1
    )  # (M,8)
    p = a[:, None, :] + t[..., None] * d[:, None, :]
    excess = np.maximum(np.abs(p) - h, 0.0)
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


class CapsuleBoxIndex:
    """Axis-aligned world boxes of many capsules (or of their sweeps), with a spatial index.

    `near(lo, hi, margin)` returns the boxes closer than `margin` to a query box. The boxes are grouped by
    their largest half-extent; per group a cKDTree over the box centres answers a Chebyshev-ball query
    (a cube, which fits axis-aligned boxes), so a query costs about what it returns.

    Args:
        lo, hi: (K,3) box corners (any float type).
    """

    def __init__(self, lo, hi):
        lo = np.asarray(lo)
        hi = np.asarray(hi)
        center = 0.5 * (lo.astype(float) + hi.astype(float))
        reach = 0.5 * (hi.astype(float) - lo.astype(float)).max(axis=1)
        limits = 0.01 * 1.5 ** np.arange(12)
        size_class = np.searchsorted(limits, reach)
        self._classes = []
        for k in np.unique(size_class):
            members = np.flatnonzero(size_class == k)
            tree = cKDTree(center[members])
            # Boxes stored in the tree's leaf order, so that the boxes a query returns lie close in memory.
            leaf_position = np.empty(len(members), dtype=np.int64)
            leaf_position[tree.indices] = np.arange(len(members))
            members = members[tree.indices]
            corners = np.ascontiguousarray(np.concatenate([lo[members], hi[members]], axis=1))  # (k,6)
            self._classes.append((float(reach[members].max()), members, tree, corners, leaf_position))

    def near(self, lo, hi, margin) -> np.ndarray:
        """Indices (unordered) of the boxes whose distance to the box [lo, hi] is at most `margin`."""
        lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
        center, reach = 0.5 * (lo + hi), 0.5 * (hi - lo).max()
        found = []
        for largest, members, tree, corners, leaf_position in self._classes:
            local = np.fromiter(
                tree.query_ball_point(center, reach + largest + margin, p=np.inf, return_sorted=False), dtype=np.int64
            )
            if len(local) == 0:
                continue
            local = np.sort(leaf_position[local])
            box = corners[local]
            gap = np.maximum(np.maximum(box[:, :3] - hi.astype(box.dtype), lo.astype(box.dtype) - box[:, 3:]), 0.0)
            found.append(members[local[np.einsum("ij,ij->i", gap, gap) <= margin * margin]])
        return np.concatenate(found) if found else np.zeros(0, dtype=np.int64)


class RobotCapsules:
    """Outer and inner capsules of the arm's collision geometry, each fixed in a DH frame.

    Args:
        checker: the SceneGraphCollisionChecker of the scenario (its plant and geometry define the arm).
        arm: the scenario's UrArm (DH parameters and X_WB); its DH frames must carry the robot bodies.
        robot_model_instance_name: the arm's model instance (its joints are the DH joints, in order).

    Attributes:
        frame: (S,) DH frame index (0..6) each capsule is fixed in.
        segment: (S,2,3) outer capsule segment ends in their DH frame.
        radius: (S,) outer capsule radii.
        inner_scale: (S,) inner segment = centre +- inner_scale * (outer half segment).
        inner_radius: (S,) inner capsule radii.
        exact_only: True when some robot geometry had no capsules (then everything is checked by Drake).
    """

    def __init__(self, checker, arm, robot_model_instance_name="ur5"):
        # Lazy: pydrake takes a quarter of a second to import, which loading a map never needs.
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
        frames, segments, radii, scales, inner_radii, cylinders = [], [], [], [], [], []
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
                    shape = inspector.GetShape(geometry)
                    axis, half_length, radius = bounding_capsule(shape)
                    inner_half, inner_radius = inscribed_capsule(shape)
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
                scales.append(inner_half / half_length if half_length > 0.0 else 0.0)
                cylinders.append(type(shape).__name__ == "Cylinder")
                inner_radii.append(inner_radius)
        self.frame = np.asarray(frames, dtype=np.int64)
        self.segment = np.asarray(segments, dtype=float).reshape(-1, 2, 3)
        self.radius = np.asarray(radii, dtype=float)
        self.inner_scale = np.asarray(scales, dtype=float)
        self.inner_radius = np.asarray(inner_radii, dtype=float)
        self.is_cylinder = np.asarray(cylinders, dtype=bool)
        self._segment_columns = np.ascontiguousarray(self.segment.transpose(0, 2, 1))  # (S,3,2)

    @property
    def num_capsules(self) -> int:
        return len(self.frame)

    def segments_in_world(self, q) -> np.ndarray:
        """World outer capsule segment ends (M,S,2,3) for configurations q (M,6)."""
        frames = dh_frames(q, self.params, self.X_WB)[:, self.frame]  # (M,S,4,4)
        ends = np.matmul(frames[:, :, :3, :3], self._segment_columns) + frames[:, :, :3, 3:4]  # (M,S,3,2)
        return ends.transpose(0, 1, 3, 2)

    def capsule_boxes(self, segments_W):
        """(lo, hi), each (...,3): axis-aligned boxes of the outer capsules of segments (...,S,2,3)."""
        r = self.radius[:, None]
        start, end = segments_W[..., 0, :], segments_W[..., 1, :]
        return np.minimum(start, end) - r, np.maximum(start, end) + r

    def classify_pairs(self, segments_W, capsule, bound: ObjectBound, padding) -> np.ndarray:
        """(P,) CLEAR / NEAR / OVERLAP of capsule `capsule` (P,) at segments (P,2,3) against the object.

        CLEAR: the outer capsule is farther than padding + CERTAINTY_MARGIN (that geometry cannot touch the
        object); OVERLAP: the inner capsule is inside the object by more than CERTAINTY_MARGIN (a collision
        for any padding >= 0); NEAR: neither, Drake decides.
        """
        start, end = segments_W[:, 0], segments_W[:, 1]
        state = np.full(len(capsule), CLEAR, dtype=np.int8)
        if len(capsule) == 0:
            return state
        clearance = bound.capsule_clearance(start, end, self.radius[capsule])
        near = np.flatnonzero(clearance <= padding + CERTAINTY_MARGIN)
        state[near] = NEAR
        if len(near):
            center = 0.5 * (start[near] + end[near])
            half = 0.5 * (end[near] - start[near]) * self.inner_scale[capsule[near], None]
            overlaps = bound.capsule_overlaps(center - half, center + half, self.inner_radius[capsule[near]])
            state[near[overlaps]] = OVERLAP
            rest = near[~overlaps & self.is_cylinder[capsule[near]]]
            if len(rest):
                state[rest[self._cylinder_witness(start[rest], end[rest], self.radius[capsule[rest]], bound)]] = OVERLAP
        return state

    @staticmethod
    def _cylinder_witness(start, end, radius, bound) -> np.ndarray:
        """(P,) True where a point of the solid cylinders (axis start-end, radius) is inside the object.

        Witness points: 5 points on the axis (ends included: the centres of the end discs) and, from each,
        points at half and (almost) the full radius toward the object's point nearest to it, perpendicular
        to the axis -- the rim of a disc is where a cylinder first enters a box it meets end-on.
        """
        t = np.linspace(0.0, 1.0, 5)
        axis_points = start[:, None] + t[None, :, None] * (end - start)[:, None]  # (P,5,3)
        R, o = bound.X_WO[:3, :3], bound.X_WO[:3, 3]
        local = (axis_points - o) @ R
        nearest = np.clip(local, -bound.inner_half_extents, bound.inner_half_extents) @ R.T + o
        toward = nearest - axis_points
        u = end - start
        u = u / np.maximum(np.linalg.norm(u, axis=-1, keepdims=True), 1e-300)
        toward = toward - np.einsum("pki,pi->pk", toward, u)[..., None] * u[:, None]
        toward = toward / np.maximum(np.linalg.norm(toward, axis=-1, keepdims=True), 1e-300)
        offsets = np.array([0.0, 0.5, 0.999])[None, None, :, None] * radius[:, None, None, None]
        points = axis_points[:, :, None] + offsets * toward[:, :, None]  # (P,5,3,3)
        return bound.contains(points).any(axis=(1, 2))

    def classify(self, segments_W, bound: ObjectBound, padding) -> np.ndarray:
        """(M,) CLEAR / NEAR / OVERLAP of whole configurations (segments (M,S,2,3)): OVERLAP if any capsule
        overlaps, CLEAR if all are clear, else NEAR."""
        M, S = segments_W.shape[:2]
        lo_O, hi_O = bound.world_box()
        lo, hi = self.capsule_boxes(segments_W)
        gap = np.maximum(np.maximum(lo - hi_O, lo_O - hi), 0.0)
        candidate = np.einsum("msi,msi->ms", gap, gap) <= (padding + CERTAINTY_MARGIN) ** 2
        rows, capsules = np.nonzero(candidate)
        state = np.zeros((M, S), dtype=np.int8)
        state[rows, capsules] = self.classify_pairs(segments_W[rows, capsules], capsules, bound, padding)
        return state.max(axis=1)
