"""GhaMap: the epsilon-GHA map of a scenario -- poses, configurations, subspaces, R*, classes, edges.

Build it with `GhaMap.build(scenario)`, keep it with `save(path)` / `GhaMap.load(path, scenario)`, query it
with `nearest_mapped`, and keep it current when objects appear with `update_for_object` / `remove_object`.

This module is the map's data and queries. The rest lives below it, one concept per module, and none of
them imports this one (so gha/ has no import cycle): `map_build` (the build pipeline; it returns the arrays
and metadata, which `GhaMap.build` wraps), `map_file` (the file format, `StaleMapError`, the format
version), `object_updates` (`ObjectUpdate` and the update machinery, which works on the GhaMap passed in)
and `map_collision` (the padded checker and `MAP_COLLISION_PADDING`, shared with the chunked build in
`map_chunks`). The public names of those modules are re-exported here, where callers import them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from glfd_drake.errors import GlfdInputError
from glfd_drake.gha import map_build, object_updates
from glfd_drake.gha.map_collision import MAP_COLLISION_PADDING, pad_map_checker
from glfd_drake.gha.map_file import (
    MAP_ARRAY_NAMES,
    MAP_FORMAT_VERSION,
    StaleMapError,
    load_scenario_argument,
    missing_scenario_message,
    read_map_file,
    write_map_file,
)
from glfd_drake.gha.multires import build_multires_map, multires_params_for
from glfd_drake.gha.object_updates import ObjectUpdate
from glfd_drake.gha.pose_class import PoseClass
from glfd_drake.size_limits import MAX_NEAREST_RESULTS, check_size

__all__ = [
    "DEFAULT_ORIENTATION_WEIGHT",
    "MAP_COLLISION_PADDING",
    "MAP_FORMAT_VERSION",
    "GhaMap",
    "ObjectUpdate",
    "StaleMapError",
]

# nearest_mapped: metres of position distance that one radian of tool rotation counts as.
DEFAULT_ORIENTATION_WEIGHT = 0.1
_pad = pad_map_checker  # kept under its old name: benchmarks/bench_map.py imports it from here


class GhaMap:
    """The epsilon-GHA map of a scenario's task space.

    Attributes:
        poses: (N,4,4) TCP poses X_WT (frame `tcp` of the scenario's plant).
        configs: (N,6) mapped configuration of each pose, NaN where unmapped.
        subspace: (N,) subspace id of each pose, -1 where unmapped.
        region: (N,) bool, membership of R* (the largest subspace).
        pose_class: (N,) int8 `PoseClass` codes.
        edges: (E,2) int pose pairs (i < j) of the roadmap edges inside subspaces.
        metadata: dict (format version, scenario path/hash, parameters, statistics).
    """

    def __init__(self, poses, configs, subspace, region, pose_class, edges, metadata, scenario=None):
        self.poses = np.asarray(poses, dtype=float)
        self.configs = np.asarray(configs, dtype=float)
        self.subspace = np.asarray(subspace, dtype=np.int64)
        self.region = np.asarray(region, dtype=bool)
        self.pose_class = np.asarray(pose_class, dtype=np.int8)
        self.edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
        self.metadata = dict(metadata)
        self._scenario = scenario
        self._collision = None  # lazily created RobotCollisionQueries (for objects)
        self._arm = None
        self._objects = []  # ObjectUpdate stack, oldest first
        self._nearest_tree = None
        # (N,) uint8: bit k = IK slot k is a candidate (see Candidates.free_slot_mask); None if unknown.
        self.ik_free_mask = None
        # (offsets (E+1,), breaks (K,)): the certified pieces of each stored edge (`map_file`); None if unknown.
        self.edge_pieces = None

    # ------------------------------------------------------------------------------------------------
    # Properties used by the GUI, reproduction and reports

    @property
    def num_poses(self) -> int:
        return len(self.poses)

    @property
    def in_region(self) -> np.ndarray:
        """(N,) bool, R* membership."""
        return self.region

    @property
    def classes(self) -> np.ndarray:
        """(N,) int8 PoseClass codes."""
        return self.pose_class

    @property
    def positions(self) -> np.ndarray:
        """(N,3) TCP positions in the world."""
        return self.poses[:, :3, 3]

    @property
    def tool_axes(self) -> np.ndarray:
        """(N,3) tool z (forward) axes in the world."""
        return self.poses[:, :3, 2]

    @property
    def grid_resolution(self) -> float:
        """The task-space position step (m)."""
        return float(self.metadata["task_space"]["step"])

    @property
    def scenario(self):
        return self._scenario

    @property
    def objects(self) -> list:
        """The ObjectUpdates currently applied, oldest first."""
        return list(self._objects)

    def class_counts(self) -> dict:
        """{reason: count} for every PoseClass."""
        counts = np.bincount(self.pose_class.astype(np.int64), minlength=len(PoseClass))
        return {PoseClass(k).reason: int(counts[k]) for k in range(len(PoseClass))}

    def subspace_sizes(self) -> list:
        if not np.any(self.subspace >= 0):
            return []
        return np.bincount(self.subspace[self.subspace >= 0]).tolist()

    def summary(self) -> str:
        """A few lines for the CLI: poses, classes, R* coverage, subspace sizes, build time."""
        counts = self.class_counts()
        lines = [
            f"scenario: {self.metadata.get('scenario_path')} (robot {self.metadata.get('robot_model_instance')})",
            f"poses: {self.num_poses}  edges: {len(self.edges)}",
            "classes: "
            + ", ".join(f"{PoseClass(k).value} {name} {count}" for k, (name, count) in enumerate(counts.items())),
            f"R* coverage: {int(self.region.sum())} / {self.num_poses} ({100.0 * self.region.mean():.1f} %)",
            f"subspace sizes: {self.subspace_sizes()}",
        ]
        stats = self.metadata.get("statistics", {})
        if stats:
            lines.append(
                f"build time: {stats.get('total_seconds', float('nan')):.2f} s (IK {stats.get('ik_seconds', 0):.2f}, "
                f"collision {stats.get('config_check_seconds', 0):.2f}, wavefronts "
                f"{stats.get('wavefront_seconds', 0):.2f}, edge checks {stats.get('edge_check_seconds', 0):.2f}); "
                f"collision checks: {stats.get('num_config_checks', 0)} IK solutions + "
                f"{stats.get('num_edge_checks', 0)} edges ({stats.get('num_edge_sample_checks', 0)} "
                + (
                    "configurations inside them, certified)"
                    if (self.metadata.get("edge_check") or {}).get("method") == "certified"
                    else "samples)"
                )
            )
        guarantee = stats.get("region_guarantee")
        if guarantee:
            lines.append(
                f"R* guarantee: neighbours within epsilon and certified ({guarantee['num_neighbour_pairs']} pairs in "
                f"subspaces; {guarantee['num_seams']} seams removed with {guarantee['num_poses_removed']} poses)"
            )
        if self._objects:
            lines.append("objects: " + ", ".join(update.name for update in self._objects))
        return "\n".join(lines)

    # ------------------------------------------------------------------------------------------------
    # Building

    @staticmethod
    def build(
        scenario=None,
        progress=True,
        seed=None,
        roadmap="lattice",
        executor=None,
        resume_dir=None,
        chunk_options=None,
        multires=None,
    ) -> GhaMap:
        """Builds the map of a scenario: task space, IK candidates, collision checks, wavefronts, R*.

        Args:
            scenario: a Scenario, a scenario YAML path, or None for the default scenario.
            progress: show a tqdm progress bar per stage.
            seed: overrides the scenario's `map.seed` (root draws).
            roadmap: which kept pairs become stored (collision-checked) edges besides each subspace's
                shortest-path tree: "lattice" (default) the pairs of poses with the same orientation or
                the same position; "all" every kept pair, as the reference implementation. R*, the
                configurations and J are the same either way; "all" costs about 5x the edge checks on
                the default scene, because cross-orientation pairs are long joint motions.
            executor: where the IK + collision and edge-check chunks run (`glfd_drake.gha.executors`): a
                MapExecutor, a number of local worker processes, a `distributed.Client` or a Dask scheduler
                address. None (and no resume_dir) builds serially in this process, as before.
            resume_dir: directory keeping finished chunks (`ChunkStore`); a build interrupted and started
                again with the same directory recomputes only the missing chunks. Same map either way.
            chunk_options: `glfd_drake.gha.map_chunks.ChunkOptions` (chunk sizes, a per-chunk hook).
            multires: build a multi-resolution map (`glfd_drake.gha.multires`): True (the scene's
                `map.multires`, else the defaults), a `MultiresParams`, False (uniform), or None (default:
                multi-resolution exactly when the scene names `map.multires`). Serial only.

        Returns:
            The GhaMap.
        """
        scenario = load_scenario_argument(scenario)
        params = multires_params_for(scenario, multires)
        if params is not None:
            if executor is not None or resume_dir is not None:
                raise GlfdInputError("a multi-resolution map is built serially (no executor or resume directory)")
            built = build_multires_map(scenario, progress=progress, seed=seed, roadmap=roadmap, params=params)
        else:
            built = map_build.build_map(
                scenario,
                progress=progress,
                seed=seed,
                roadmap=roadmap,
                executor=executor,
                resume_dir=resume_dir,
                chunk_options=chunk_options,
            )
        gha_map = GhaMap(
            built.poses,
            built.configs,
            built.subspace,
            built.region,
            built.pose_class,
            built.edges,
            built.metadata,
            scenario=built.scenario,
        )
        gha_map._collision = built.collision
        gha_map._arm = built.arm
        if built.ik_free_mask is not None:
            gha_map.ik_free_mask = built.ik_free_mask
        gha_map.edge_pieces = built.edge_pieces
        return gha_map

    # ------------------------------------------------------------------------------------------------
    # Files

    def save(self, path) -> Path:
        """Writes the map to `path` (.npz) atomically (temporary file in the same directory, then rename)."""
        metadata = dict(self.metadata)
        metadata["objects"] = [update.name for update in self._objects]
        arrays = {name: getattr(self, name) for name in MAP_ARRAY_NAMES}
        return write_map_file(path, arrays, metadata, self.ik_free_mask, self.edge_pieces)

    @staticmethod
    def load(path, scenario=None, check_scenario=True, package_paths=(), require_scenario=False) -> GhaMap:
        """Reads a map file, refusing other format versions and maps of a different (or changed) scenario.

        Args:
            path: the .npz file.
            scenario: the Scenario (or YAML path) the map is to be used with. When None, the scenario file
                recorded in the map is used if it still exists (next to the map at the recorded relative
                path, or at the recorded absolute path) and still hashes the same; if none exists, the
                map's ``scenario`` is None (`map_file.missing_scenario_message` says which were tried).
            check_scenario: set False only to inspect a map whose scenario is gone or changed.
            package_paths: package directories for the scene's ``package://`` URLs (default: those the
                map was built with, where they are found).
            require_scenario: refuse (GlfdInputError naming the files tried) when the map's scenario is
                gone, for callers that need it -- never substituting another scene.

        Raises:
            GlfdInputError: unreadable file or missing arrays.
            StaleMapError: other format version, or the scenario's hash differs from the map's.
        """
        contents = read_map_file(path, scenario, check_scenario, package_paths)
        if require_scenario and contents.scenario is None:
            raise GlfdInputError(missing_scenario_message(path, contents.metadata))
        gha_map = GhaMap(metadata=contents.metadata, scenario=contents.scenario, **contents.arrays)
        gha_map.ik_free_mask = contents.ik_free_mask
        gha_map.edge_pieces = contents.edge_pieces
        if contents.metadata.get("objects"):
            gha_map.metadata["objects_when_saved"] = contents.metadata["objects"]
        return gha_map

    # ------------------------------------------------------------------------------------------------
    # Queries

    def _orientation_weight(self) -> float:
        return float(self.metadata.get("orientation_weight", DEFAULT_ORIENTATION_WEIGHT))

    def _region_features(self, poses):
        """7-vectors [p, 4 rho q] whose Euclidean distance is the nearest_mapped metric (see there)."""
        quaternions = Rotation.from_matrix(poses[:, :3, :3]).as_quat()  # x, y, z, w
        return np.concatenate([poses[:, :3, 3], 2.0 * self._orientation_weight() * quaternions], axis=1)

    def nearest_mapped(self, X_WT, k=1):
        """The k R* poses nearest to each query pose, with their configurations.

        Metric: d(X, X_i)^2 = |p - p_i|^2 + (rho * c(R, R_i))^2, where c = 4 sin(theta / 4) is the
        chordal quaternion distance scaled to agree with the rotation angle theta between R and R_i to
        first order (c = theta - theta^3/96 + ...), and rho = `metadata["orientation_weight"]`
        (default 0.1 m per rad: a 45 degree tilt counts like 7.9 cm). It is exact (a cKDTree over
        [p, 2 rho q] with both quaternion signs), not a position-only pre-selection.

        Args:
            X_WT: (M,4,4) or (4,4) query poses.
            k: neighbours per query.

        Returns:
            (index (M,k) pose indices, distance (M,k), configs (M,k,6)); where R* has fewer than k poses,
            index -1, distance inf and NaN configs fill the rest.
        """
        X_WT = np.asarray(X_WT, dtype=float)
        single = X_WT.ndim == 2
        X_WT = X_WT.reshape(-1, 4, 4)
        check_size(
            len(X_WT) * k, MAX_NEAREST_RESULTS, f"nearest R* poses ({len(X_WT):,} poses x k = {k})", "use a smaller k"
        )
        members = np.flatnonzero(self.region)
        if (
            self._nearest_tree is None
            or self._nearest_tree[0] is not self.region
            or len(self._nearest_tree[1]) != 2 * len(members)
        ):
            features = self._region_features(self.poses[members])
            doubled = np.concatenate([features, features * np.r_[1, 1, 1, -1, -1, -1, -1]])
            self._nearest_tree = (self.region, np.concatenate([members, members]), cKDTree(doubled))
        _, owners, tree = self._nearest_tree
        M = len(X_WT)
        index = np.full((M, k), -1, dtype=np.int64)
        distance = np.full((M, k), np.inf)
        if len(members):
            query = self._region_features(X_WT)
            count = min(2 * k, len(owners))
            found_distance, found = tree.query(query, k=count)
            found_distance = np.asarray(found_distance).reshape(M, count)
            found = np.asarray(found).reshape(M, count)
            # Each pose is in the tree twice (q and -q): keep the nearer copy, in distance order.
            ids = owners[found]
            order = np.argsort(ids, axis=1, kind="stable")
            sorted_ids = np.take_along_axis(ids, order, axis=1)
            repeated = np.zeros_like(sorted_ids, dtype=bool)
            repeated[:, 1:] = sorted_ids[:, 1:] == sorted_ids[:, :-1]
            is_repeat = np.empty_like(repeated)
            np.put_along_axis(is_repeat, order, repeated, axis=1)
            rank = np.where(is_repeat, count, np.arange(count)[None, :])
            pick = np.argsort(rank, axis=1, kind="stable")[:, :k]
            ok = np.take_along_axis(rank, pick, axis=1) < count
            index[:, : pick.shape[1]] = np.where(ok, np.take_along_axis(ids, pick, axis=1), -1)
            distance[:, : pick.shape[1]] = np.where(ok, np.take_along_axis(found_distance, pick, axis=1), np.inf)
        configs = np.where(index[..., None] >= 0, self.configs[np.maximum(index, 0)], np.nan)
        if single:
            return index[0], distance[0], configs[0]
        return index, distance, configs

    # ------------------------------------------------------------------------------------------------
    # Objects

    def _ensure_collision(self):
        """The collision queries, arm and capsule model of the map's scenario (created on first use)."""
        return object_updates.ensure_collision(self)

    def _state(self) -> dict:
        """A snapshot of the arrays object updates change (`object_updates` keeps one per object)."""
        # Updates replace these arrays rather than writing into them, so a snapshot can share them (and
        # restoring the very same arrays keeps the capsule cache of that state valid).
        return dict(
            configs=self.configs,
            subspace=self.subspace,
            region=self.region,
            pose_class=self.pose_class,
            edges=self.edges,
            edge_pieces=self.edge_pieces,
        )

    def _restore(self, state: dict) -> None:
        """Puts a snapshot (or an update's new arrays) in place; the nearest_mapped index is rebuilt on use."""
        self.configs = state["configs"]
        self.subspace = state["subspace"]
        self.region = state["region"]
        self.pose_class = state["pose_class"]
        self.edges = state["edges"]
        self.edge_pieces = state["edge_pieces"]
        self._nearest_tree = None

    def _region_id(self) -> int:
        """The subspace id of R*, or -1 when R* is empty."""
        ids = self.subspace[self.region]
        return int(ids.min()) if len(ids) else -1

    def update_for_object(self, shape, X_WO, name=None, edge_policy="bridging", exact=True) -> ObjectUpdate:
        """Adds an object to the scene and removes from the map what now collides with it.

        The object (a pydrake Box, Cylinder or Sphere in its frame O, placed at X_WO) is added to the
        collision checker, fixed to the world. Only the object's pairs (robot geometry, object) can make
        anything collide that did not before; sound lower bounds of their clearances from the cached capsules
        of the mapped configurations and boxes over the stored edges' certified pieces decide most of them
        without kinematics (`object_updates`). Then:

        * every mapped configuration those bounds cannot clear is decided as any certified check decides a
          configuration (bounds, Drake's exact distance where they cannot tell); a pose whose configuration
          collides leaves its subspace and becomes class 2 (collision) if every one of its IK solutions
          inside the limits now collides (certain without IK when a geometry fixed to the flange collides:
          it sits where the TCP pose puts it), else class 3;
        * a stored edge that touches a removed pose is dropped. An edge is cleared when the object's pairs
          certainly pass on every certified piece of it (boxes, then the pieces' distances from the ends'
          capsules). Of the remaining uncertain edges, those joining two components of the cleared edges are
          certified with the object -- starting from their pieces, which gives the answer of a certified
          check from scratch -- and dropped if it fails; the others are dropped from the roadmap unchecked.
          The connectivity -- and so R* -- is exactly that of a full certified re-check of every edge: an
          uncertain edge between two poses already connected by cleared edges cannot change it. Every edge
          left is certified free with the object, and keeps its certified pieces;
        * every subspace keeps only its largest connected component (so each stays connected by stored
          edges); the poses cut off leave it and become class 3;
        * R* becomes the largest subspace; its poses are class 0, poses that left R* are class 3 unless
          they are class 2 by the rule above.

        The first update on a map state builds its cache (the capsules of the mapped configurations and
        the boxes over every edge's pieces, about a second on the default map); later updates and
        `remove_object` reuse it. Poses that were unmapped before are not re-examined. `remove_object`
        undoes the update exactly. A map built with `edge_check: sampled` has no certified pieces: its edges
        are certified on its first update, and those that fail are checked from scratch when needed.

        Args:
            shape: pydrake.geometry Box, Cylinder or Sphere (also Capsule, Ellipsoid, Mesh and Convex by
                their enclosing box; HalfSpace exactly).
            X_WO: pose of the object's frame in the world (RigidTransform or (4,4)).
            name: name of the object (default object_<k>); also its collision-checker geometry group.
            edge_policy: "bridging" (default) checks the uncertain edges that join components, so R* is
                exactly that of a full certified re-check; "conservative" checks no edge and drops every edge
                the bounds cannot clear: every guarantee still holds, but R* may lose poses a full re-check
                would keep (they become class 3).
            exact: True (default): what the bounds cannot decide is decided by Drake, so R* is exactly that
                of a full certified re-check. False: the fast path, it counts as colliding without a query --
                conservative (R* never keeps a colliding pose or edge), but it may lose the few poses whose
                robot geometry is within the certificate margin (10 micrometres) of touching the object or
                whose only connection passes that close. Classes follow the same rule.

        Returns:
            ObjectUpdate with what changed.
        """
        return object_updates.update_for_object(self, shape, X_WO, name=name, edge_policy=edge_policy, exact=exact)

    def move_object(self, name, X_WO) -> ObjectUpdate:
        """Moves an object added by `update_for_object` to a new place X_WO (same shape and options).

        The map becomes exactly what a full certified re-check with the object at its new place gives (the
        same as `remove_object` followed by `update_for_object` there), at the cost of one update: the
        object-free state its last update kept is restored (what only the old place touched comes back
        unchanged) and the object is applied at the new place with that state's caches
        (`object_updates.move_object`). Meant for objects that move while the demonstrator works (a
        tracked object, `glfd guide --object-source udp:PORT`).

        Args:
            name: the object's name (its `ObjectUpdate.name`).
            X_WO: the new pose of the object's frame in the world (RigidTransform or (4,4)).

        Returns:
            The object's new ObjectUpdate.
        """
        return object_updates.move_object(self, name, X_WO)

    def remove_object(self, update_or_name) -> None:
        """Removes an object added by `update_for_object` and restores the map as it was without it.

        Objects added after it stay: the map is restored to its state before this object and the later
        objects are applied again, in order.

        Args:
            update_or_name: the ObjectUpdate returned when the object was added, or its name.
        """
        object_updates.remove_object(self, update_or_name)
