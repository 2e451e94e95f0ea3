"""A conservative sphere model of the arm, for the spatial pre-filter of map updates.

Every collision geometry of every robot body (the UR5's links and whatever is welded to them, e.g. the
tool) is enclosed in a bounding sphere fixed in one of the arm's DH frames. Sphere centres for thousands
of configurations come from a vectorised DH chain, so "could this configuration, or this straight joint
motion, touch an object?" is answered with array operations, and only the configurations and edges that
pass go on to exact Drake collision checks.

Why the edge test is conservative: while the joints move along q_a + t (q_b - q_a), a point rigidly
attached to DH frame f moves with speed at most sum_{k<=f} |dq_k| * rho_k, where rho_k is its distance
from joint k's axis. That distance is bounded, for every configuration, by the chain lengths between the
axis and the point (triangle inequality): rho_k <= sum_{j=k..f} sqrt(a_j^2 + d_j^2) + |c_f|, with c_f the
point in frame f. So over the whole motion the centre stays within D/2 of one of the two end positions,
D = sum_k |dq_k| rho_k; subdividing the motion into m pieces shrinks that to D / (2m) around m + 1 samples.
"""

from __future__ import annotations

import numpy as np

_SHAPE_RADIUS = {
    "Sphere": lambda s: s.radius(),
    "Cylinder": lambda s: np.hypot(s.radius(), 0.5 * s.length()),
    "Capsule": lambda s: s.radius() + 0.5 * s.length(),
    "Box": lambda s: 0.5 * np.linalg.norm([s.width(), s.depth(), s.height()]),
    "Ellipsoid": lambda s: max(s.a(), s.b(), s.c()),
}


def bounding_radius(shape) -> float:
    """Radius of a sphere about the shape's frame origin that encloses the Drake shape.

    Raises:
        ValueError: for shapes without a closed-form bound here (meshes); callers treat them as always near.
    """
    name = type(shape).__name__
    if name not in _SHAPE_RADIUS:
        raise ValueError(f"no bounding sphere for Drake shape {name}")
    return float(_SHAPE_RADIUS[name](shape))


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


class RobotSpheres:
    """Bounding spheres of the arm's collision geometry, each fixed in a DH frame.

    Args:
        checker: the SceneGraphCollisionChecker of the scenario (its plant and geometry define the arm).
        arm: the scenario's UrArm (DH parameters and X_WB); its DH frames must carry the robot bodies.
        robot_model_instance_name: the arm's model instance (its joints are the DH joints, in order).

    Attributes:
        frame: (S,) DH frame index (0..6) each sphere is fixed in.
        center: (S,3) sphere centres in their DH frame.
        radius: (S,) sphere radii.
        joint_reach: (S,6) rho bound of each sphere centre from each joint axis (0 for joints that do not
            move it).
        exact_only: True when some robot geometry had no bounding sphere (then everything counts as near).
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
        frames, centers, radii = [], [], []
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
                    r = bounding_radius(inspector.GetShape(geometry))
                except ValueError:
                    self.exact_only = True
                    continue
                X_BG = inspector.GetPoseInFrame(geometry).GetAsMatrix4()
                frames.append(k)
                centers.append((X_FBody @ X_BG)[:3, 3])
                radii.append(r)
        self.frame = np.asarray(frames, dtype=np.int64)
        self.center = np.asarray(centers, dtype=float).reshape(-1, 3)
        self.radius = np.asarray(radii, dtype=float)
        link = np.hypot(self.params.a, self.params.d)  # |o_j - o_{j-1}|, j = 1..6
        reach = np.zeros((len(self.frame), 6))
        for s, (f, c) in enumerate(zip(self.frame, self.center)):
            for k in range(1, f + 1):  # joint k moves frames k..6; its axis passes through o_{k-1}
                reach[s, k - 1] = link[k - 1:f].sum() + np.linalg.norm(c)
        self.joint_reach = reach

    def centers(self, q) -> np.ndarray:
        """World sphere centres (M,S,3) for configurations q (M,6)."""
        frames = dh_frames(q, self.params, self.X_WB)
        chosen = frames[:, self.frame]  # (M,S,4,4)
        return np.einsum("msij,sj->msi", chosen[:, :, :3, :3], self.center) + chosen[:, :, :3, 3]

    def clearance_to_sphere(self, q, center_W, radius) -> np.ndarray:
        """(M,S) distance between each bounding sphere and the ball (center_W, radius); <= 0 may touch."""
        distance = np.linalg.norm(self.centers(q) - np.asarray(center_W, dtype=float), axis=2)
        return distance - self.radius - float(radius)

    def configs_near(self, q, center_W, radius) -> np.ndarray:
        """(M,) True where some robot geometry may touch the ball at configuration q."""
        if self.exact_only:
            return np.ones(len(np.atleast_2d(q)), dtype=bool)
        return (self.clearance_to_sphere(q, center_W, radius) <= 0.0).any(axis=1)

    def edges_near(self, clearance_a, clearance_b, q_a, q_b, center_W, radius, subdivisions=4) -> np.ndarray:
        """(E,) True where some robot geometry may touch the ball during the motion q_a -> q_b.

        Args:
            clearance_a, clearance_b: (E,S) `clearance_to_sphere` at the two ends (reused from the
                per-configuration test, so each configuration's spheres are computed once).
            q_a, q_b: (E,6) end configurations.
            center_W, radius: the ball enclosing the object.
            subdivisions: for edges the two-end test cannot clear, samples at m = subdivisions pieces.
        """
        if self.exact_only:
            return np.ones(len(q_a), dtype=bool)
        sweep = np.abs(np.asarray(q_b) - np.asarray(q_a)) @ self.joint_reach.T  # (E,S) bound D
        near = (np.minimum(clearance_a, clearance_b) <= 0.5 * sweep).any(axis=1)
        candidates = np.flatnonzero(near)
        if len(candidates) == 0 or subdivisions <= 1:
            return near
        m = int(subdivisions)
        t = np.arange(m + 1) / m
        qa, qb = np.asarray(q_a)[candidates], np.asarray(q_b)[candidates]
        samples = qa[:, None, :] + t[None, :, None] * (qb - qa)[:, None, :]  # (C,m+1,6)
        clearance = self.clearance_to_sphere(samples.reshape(-1, 6), center_W, radius)
        clearance = clearance.reshape(len(candidates), m + 1, -1)
        pieces = np.minimum(clearance[:, :-1], clearance[:, 1:])  # (C,m,S)
        refined = (pieces <= 0.5 * sweep[candidates, None, :] / m).any(axis=(1, 2))
        near[candidates] = refined
        return near
