"""The collision geometry of a UR arm and its world, read from a Drake collision checker, as arrays.

`CollisionGeometryModel` lists what the checker checks, and nothing it does not:

* every robot geometry (the UR links and everything welded to them, i.e. the checker's robot bodies:
  `scenario.carried_model_instances`) with the DH frame of the arm it is fixed in (found by Drake FK at
  two probe configurations) and its pose there, its support, enclosing and inscribed capsules and
  extreme points (`shape_bounds`);
* every environment geometry (proximity geometry on a body that is not part of the robot, including the
  shapes added to the checker, e.g. the objects added to a map) with its world pose and bounding box;
* the pairs the checker may find in collision -- robot-environment and robot-robot pairs whose bodies the
  checker does not filter (`IsCollisionFilteredBetween`) and whose geometries SceneGraph does not filter
  (`CollisionFiltered`) -- each with the checker's padding for its two bodies.

Geometry is read from the checker's own model context (the one Drake's queries use), so shapes added with
`AddCollisionShapeToFrame` are included; `signature` tells when the checker's geometry, padding or
filters changed and the model must be rebuilt (`CertifiedMotionChecker` does this before each query).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from glfd_drake.collision.shape_bounds import (
    enclosing_capsule,
    environment_bound,
    extreme_points,
    inscribed_capsule,
    shape_support,
)


def dh_frames(q, params, X_WB, out=None) -> np.ndarray:
    """World poses (M,7,4,4) of the DH frames 0..6 (0 = base_link) for configurations q (M,6), written
    into `out` (M,7,4,4) when given (the certified checks' node storage)."""
    q = np.asarray(q, dtype=float).reshape(-1, 6)
    M = len(q)
    frames = np.empty((M, 7, 4, 4)) if out is None else out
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


@dataclasses.dataclass
class RobotGeometries:
    """The robot's collision geometries, each fixed in a DH frame F of the arm (arrays over geometries G).

    Attributes:
        geometry_id: (G,) Drake GeometryIds.
        name: (G,) geometry names.
        body_index: (G,) int, the plant body each belongs to.
        frame: (G,) int, the DH frame (0 = base_link .. 6 = flange) each is fixed in.
        X_FG: (G,4,4) pose of the geometry frame in its DH frame.
        supports: list of `ShapeSupport` (in G).
        support_center_F: (G,3) support centre in F; support_box_half (G,3), support_segment_half,
            support_disk_radius, support_ball_radius (G,): the support's parts.
        capsule_F: (G,2,3) enclosing capsule ends in F; capsule_radius (G,).
        inscribed_F: (G,2,3) inscribed capsule ends in F; inscribed_radius (G,) (-inf where none).
        sphere_radius: (G,) radius of a ball about the support centre containing the geometry.
        extreme_points_F: list of (V,3) extreme points in F; extreme_slack (G,).
    """

    geometry_id: list
    name: list
    body_index: np.ndarray
    frame: np.ndarray
    X_FG: np.ndarray
    supports: list
    support_center_F: np.ndarray
    support_box_half: np.ndarray
    support_segment_half: np.ndarray
    support_disk_radius: np.ndarray
    support_ball_radius: np.ndarray
    capsule_F: np.ndarray
    capsule_radius: np.ndarray
    inscribed_F: np.ndarray
    inscribed_radius: np.ndarray
    sphere_radius: np.ndarray
    extreme_points_F: list
    extreme_slack: np.ndarray

    def __len__(self) -> int:
        return len(self.geometry_id)


@dataclasses.dataclass
class EnvironmentGeometries:
    """The environment's collision geometries, fixed in the world (arrays over geometries O).

    Attributes:
        geometry_id, name: Drake GeometryIds and names.
        body_index: (O,) int, the plant body each belongs to (the world body for added shapes).
        is_halfspace: (O,) bool; a half-space is z <= 0 in its frame.
        X_WO: (O,4,4) world pose of each enclosing box (its centre and axes), or of the half-space frame.
        half: (O,3) half extents of the enclosing boxes.
        inner_half: (O,3) half extents of a box inside the shape, same centre and axes (-inf where none).
    """

    geometry_id: list
    name: list
    body_index: np.ndarray
    is_halfspace: np.ndarray
    X_WO: np.ndarray
    half: np.ndarray
    inner_half: np.ndarray

    def __len__(self) -> int:
        return len(self.geometry_id)


class CollisionGeometryModel:
    """Robot and environment geometry of a `SceneGraphCollisionChecker` over a UR arm, and its active pairs.

    Args:
        checker: the SceneGraphCollisionChecker (its plant, robot bodies, filters, padding, added shapes).
        arm: the scenario's `UrArm` (DH parameters and X_WB); every robot body must be fixed in one of its
            DH frames (ValueError otherwise: the bounds are derived per DH joint).
        robot_model_instance_name: the arm's model instance (its 6 joints are the DH joints, in order).

    Attributes:
        robot: `RobotGeometries`; environment: `EnvironmentGeometries`.
        environment_pairs: (Pe,2) int (robot geometry, environment geometry) pairs the checker checks.
        self_pairs: (Ps,2) int (robot geometry, robot geometry) pairs, the first fixed in the lower (or
            the same) DH frame.
        environment_padding, self_padding: (Pe,), (Ps,) the checker's padding of each pair's bodies.
    """

    def __init__(self, checker, arm, robot_model_instance_name: str = "ur5"):
        self.checker = checker
        self.params = arm.params
        self.X_WB = np.asarray(arm.X_WB, dtype=float)
        self.robot_model_instance_name = robot_model_instance_name
        self._body_frames = {}  # body index -> (DH frame, X_F_Body), found once by probing
        self._robot_key = None
        self._self_pairs_key = None
        self._environment_rows = {}  # geometry id -> the environment geometry's arrays (fixed in the world)
        self._environment_pair_cache = {}  # (robot id, environment id, padding/filter state) -> (active, padding)
        self._plant_context = checker.plant().CreateDefaultContext()
        self.rebuild()

    # --------------------------------------------------------------------------------------------
    def signature(self):
        """What the model was read from: geometry ids in the checker's context, padding and filter matrices."""
        checker = self.checker
        inspector = checker.model_context().GetQueryObject().inspector()
        # Lazy: pydrake takes a quarter of a second to import, which loading a map never needs.
        from pydrake.geometry import Role

        ids = tuple(sorted(int(gid.get_value()) for gid in inspector.GetAllGeometryIds(Role.kProximity)))
        return (
            ids,
            np.asarray(checker.GetPaddingMatrix()).tobytes(),
            np.asarray(checker.GetFilteredCollisionMatrix()).tobytes(),
        )

    def rebuild(self) -> None:
        """Reads the checker's geometry, pairs and padding again (after shapes were added or removed)."""
        from pydrake.geometry import Role  # lazy, see signature

        checker = self.checker
        plant = checker.plant()
        inspector = checker.model_context().GetQueryObject().inspector()
        robot_rows, environment_rows = [], []
        for geometry_id in inspector.GetAllGeometryIds(Role.kProximity):
            body = plant.GetBodyFromFrameId(inspector.GetFrameId(geometry_id))
            if body is None:
                raise ValueError(f"collision geometry {inspector.GetName(geometry_id)} is on no plant body")
            X_BodyG = inspector.GetPoseInFrame(geometry_id).GetAsMatrix4()
            row = (geometry_id, inspector.GetName(geometry_id), inspector.GetShape(geometry_id), body, X_BodyG)
            (robot_rows if checker.IsPartOfRobot(body) else environment_rows).append(row)
        robot_rows.sort(key=lambda row: (int(row[3].index()), row[1]))
        environment_rows.sort(key=lambda row: (int(row[3].index()), row[1]))
        # Shapes added to the checker are almost always environment (objects): the robot's geometry and
        # its self pairs are kept when neither they nor the padding and filters changed.
        robot_key = tuple(int(row[0].get_value()) for row in robot_rows)
        if robot_key != self._robot_key:
            self.robot = self._robot_geometries(robot_rows)
            self._robot_key = robot_key
        self.environment = self._environment_geometries(environment_rows)
        self._signature = self.signature()
        self._pairs(inspector)

    def refresh(self) -> bool:
        """Rebuilds the model if the checker changed since it was read; True when it did."""
        signature = self.signature()
        if signature == self._signature:
            return False
        self.rebuild()
        return True

    # --------------------------------------------------------------------------------------------
    def _body_frame(self, body):
        """(DH frame k, X_F_Body) of a robot body: the highest DH frame in which it does not move."""
        index = int(body.index())
        if index in self._body_frames:
            return self._body_frames[index]
        plant = self.checker.plant()
        robot = plant.GetModelInstanceByName(self.robot_model_instance_name)
        context = plant.CreateDefaultContext()
        probes = np.random.default_rng(7).uniform(-np.pi, np.pi, size=(3, 6))
        probe_frames = dh_frames(probes, self.params, self.X_WB)
        relative = []
        for probe, q in enumerate(probes):
            plant.SetPositions(context, robot, q)
            X_WBody = plant.EvalBodyPoseInWorld(context, body).GetAsMatrix4()
            relative.append(np.linalg.inv(probe_frames[probe]) @ X_WBody)  # (7,4,4)
        fixed = [k for k in range(7) if all(np.allclose(relative[0][k], r[k], atol=1e-9) for r in relative[1:])]
        if not fixed:
            raise ValueError(
                f"robot body {body.name()} is fixed in no DH frame of the arm; certified motion checks need it"
            )
        k = max(fixed)
        self._body_frames[index] = (k, relative[0][k])
        return self._body_frames[index]

    def _robot_geometries(self, rows) -> RobotGeometries:
        columns = {key: [] for key in RobotGeometries.__dataclass_fields__}
        for geometry_id, name, shape, body, X_BodyG in rows:
            k, X_FBody = self._body_frame(body)
            X_FG = X_FBody @ X_BodyG
            support = shape_support(shape)
            capsule, capsule_radius = enclosing_capsule(shape)
            inscribed = inscribed_capsule(shape)
            points, slack = extreme_points(shape)
            R, p = X_FG[:3, :3], X_FG[:3, 3]
            columns["geometry_id"].append(geometry_id)
            columns["name"].append(name)
            columns["body_index"].append(int(body.index()))
            columns["frame"].append(k)
            columns["X_FG"].append(X_FG)
            columns["supports"].append(support)
            columns["support_center_F"].append(R @ support.center + p)
            columns["support_box_half"].append(support.box_half)
            columns["support_segment_half"].append(support.segment_half)
            columns["support_disk_radius"].append(support.disk_radius)
            columns["support_ball_radius"].append(support.ball_radius)
            columns["capsule_F"].append(capsule @ R.T + p)
            columns["capsule_radius"].append(capsule_radius)
            columns["inscribed_F"].append((inscribed[0] if inscribed else np.zeros((2, 3))) @ R.T + p)
            columns["inscribed_radius"].append(inscribed[1] if inscribed else -np.inf)
            columns["sphere_radius"].append(support.bounding_radius)
            columns["extreme_points_F"].append(points @ R.T + p)
            columns["extreme_slack"].append(slack)
        arrays = {}
        for key, values in columns.items():
            if key in ("geometry_id", "name", "supports", "extreme_points_F"):
                arrays[key] = values
            else:
                arrays[key] = np.asarray(values, dtype=np.int64 if key in ("body_index", "frame") else float)
        arrays["X_FG"] = arrays["X_FG"].reshape(-1, 4, 4)
        for key in ("support_center_F", "support_box_half"):
            arrays[key] = arrays[key].reshape(-1, 3)
        for key in ("capsule_F", "inscribed_F"):
            arrays[key] = arrays[key].reshape(-1, 2, 3)
        return RobotGeometries(**arrays)

    def _environment_geometries(self, rows) -> EnvironmentGeometries:
        plant = self.checker.plant()
        ids, names, bodies, halfspace, poses, halves, inner = [], [], [], [], [], [], []
        for geometry_id, name, shape, body, X_BodyG in rows:
            key = int(geometry_id.get_value())
            if key not in self._environment_rows:
                bound = environment_bound(shape)
                X_WG = plant.EvalBodyPoseInWorld(self._plant_context, body).GetAsMatrix4() @ X_BodyG
                X_WO = X_WG.copy()
                X_WO[:3, 3] = X_WG[:3, :3] @ bound.center + X_WG[:3, 3]
                self._environment_rows[key] = (
                    bound.kind == "halfspace",
                    X_WO,
                    bound.half,
                    bound.inner_half if bound.inner_half is not None else np.full(3, -np.inf),
                )
            is_halfspace, X_WO, half, inner_half = self._environment_rows[key]
            ids.append(geometry_id)
            names.append(name)
            bodies.append(int(body.index()))
            halfspace.append(is_halfspace)
            poses.append(X_WO)
            halves.append(half)
            inner.append(inner_half)
        return EnvironmentGeometries(
            geometry_id=ids,
            name=names,
            body_index=np.asarray(bodies, dtype=np.int64),
            is_halfspace=np.asarray(halfspace, dtype=bool),
            X_WO=np.asarray(poses, dtype=float).reshape(-1, 4, 4),
            half=np.asarray(halves, dtype=float).reshape(-1, 3),
            inner_half=np.asarray(inner, dtype=float).reshape(-1, 3),
        )

    def _pairs(self, inspector) -> None:
        checker = self.checker
        plant = checker.plant()
        robot, environment = self.robot, self.environment

        def active(id_a, body_a, id_b, body_b):
            if body_a == body_b:
                return False
            if checker.IsCollisionFilteredBetween(
                plant.get_body(_body_index(body_a)), plant.get_body(_body_index(body_b))
            ):
                return False
            return not inspector.CollisionFiltered(id_a, id_b)

        def padding(body_a, body_b):
            return float(
                checker.GetPaddingBetween(plant.get_body(_body_index(body_a)), plant.get_body(_body_index(body_b)))
            )

        environment_pairs, environment_padding = [], []
        state = (self._signature[1], self._signature[2])
        for g in range(len(robot)):
            for o in range(len(environment)):
                key = (int(robot.geometry_id[g].get_value()), int(environment.geometry_id[o].get_value()), state)
                if key not in self._environment_pair_cache:
                    is_active = active(
                        robot.geometry_id[g], robot.body_index[g], environment.geometry_id[o], environment.body_index[o]
                    )
                    value = padding(robot.body_index[g], environment.body_index[o]) if is_active else 0.0
                    self._environment_pair_cache[key] = (is_active, value)
                is_active, value = self._environment_pair_cache[key]
                if is_active:
                    environment_pairs.append((g, o))
                    environment_padding.append(value)
        self.environment_pairs = np.asarray(environment_pairs, dtype=np.int64).reshape(-1, 2)
        self.environment_padding = np.asarray(environment_padding, dtype=float)
        self.num_separated_pairs = 0
        key = (self._robot_key, self._signature[1], self._signature[2])
        if key == self._self_pairs_key:
            self.self_pairs, self.self_padding = self._all_self_pairs
            return
        self_pairs, self_padding = [], []
        for g1 in range(len(robot)):
            for g2 in range(g1 + 1, len(robot)):
                if active(robot.geometry_id[g1], robot.body_index[g1], robot.geometry_id[g2], robot.body_index[g2]):
                    low, high = (g1, g2) if robot.frame[g1] <= robot.frame[g2] else (g2, g1)
                    self_pairs.append((low, high))
                    self_padding.append(padding(robot.body_index[g1], robot.body_index[g2]))
        self.self_pairs = np.asarray(self_pairs, dtype=np.int64).reshape(-1, 2)
        self.self_padding = np.asarray(self_padding, dtype=float)
        self._all_self_pairs = (self.self_pairs, self.self_padding)
        self._self_pairs_key = key

    def drop_pairs(self, separated) -> None:
        """Removes the pairs marked in `separated` (P,) bool: pairs proved never to collide (`MotionBounds`)."""
        separated = np.asarray(separated, dtype=bool)
        Pe = len(self.environment_pairs)
        keep_environment, keep_self = ~separated[:Pe], ~separated[Pe:]
        self.environment_pairs = self.environment_pairs[keep_environment]
        self.environment_padding = self.environment_padding[keep_environment]
        self.self_pairs = self.self_pairs[keep_self]
        self.self_padding = self.self_padding[keep_self]
        self.num_separated_pairs += int(separated.sum())

    # --------------------------------------------------------------------------------------------
    @property
    def num_pairs(self) -> int:
        """Environment pairs first, then self pairs: the columns of every clearance array."""
        return len(self.environment_pairs) + len(self.self_pairs)

    @property
    def pair_padding(self) -> np.ndarray:
        return np.concatenate([self.environment_padding, self.self_padding])

    def pair_names(self) -> list[str]:
        """'robot geometry -- other geometry' for every pair column."""
        robot, environment = self.robot, self.environment
        names = [f"{robot.name[g]} -- {environment.name[o]}" for g, o in self.environment_pairs]
        return names + [f"{robot.name[a]} -- {robot.name[b]}" for a, b in self.self_pairs]

    def geometry_poses(self, Q) -> np.ndarray:
        """World poses (M,G,4,4) of every robot geometry frame at configurations Q (M,6)."""
        frames = dh_frames(Q, self.params, self.X_WB)[:, self.robot.frame]  # (M,G,4,4)
        return frames @ self.robot.X_FG


def _body_index(value):
    from pydrake.multibody.tree import BodyIndex  # lazy, see CollisionGeometryModel.signature

    return BodyIndex(int(value))
