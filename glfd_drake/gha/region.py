"""GhaMap: the epsilon-GHA map of a scenario -- poses, configurations, subspaces, R*, classes, edges.

Build it with `GhaMap.build(scenario)`, keep it with `save(path)` / `GhaMap.load(path, scenario)`, query it
with `nearest_mapped`, and keep it current when objects appear with `update_for_object` / `remove_object`.

Map file (.npz, written atomically, read with allow_pickle=False), as in DESIGN.md:
`poses (N,4,4)`, `configs (N,6)` (NaN where unmapped), `subspace (N,)` (-1 where unmapped), `region (N,)`
bool (R*), `pose_class (N,)` int8 (see `PoseClass`), `edges (E,2)` pose index pairs inside subspaces, and
`metadata`, a JSON string with `format_version`, the scenario's path and hash, every map and task-space
parameter, the package version and build statistics.
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
from pathlib import Path

import numpy as np
import scipy.sparse
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from glfd_drake.atomic_files import savez_atomically
from glfd_drake.errors import GlfdInputError
from glfd_drake.gha.pose_class import PoseClass

MAP_FORMAT_VERSION = 1
# Padding (m) of every robot-environment and robot-robot pair while the map is built and updated. Grid
# poses can put the arm exactly in contact with an obstacle face (e.g. a flange resting on the wall's top);
# the same contact evaluates as "free" or "colliding" by 1e-16 m depending on which 2pi-equivalent of a
# configuration is checked. With 10 micrometres of padding the map only holds configurations and edges that
# any unpadded checker (a fresh one, or the reproduction's) also finds collision-free.
MAP_COLLISION_PADDING = 1e-5
# nearest_mapped: metres of position distance that one radian of tool rotation counts as.
DEFAULT_ORIENTATION_WEIGHT = 0.1
_ARRAY_NAMES = ("poses", "configs", "subspace", "region", "pose_class", "edges")


class StaleMapError(GlfdInputError):
    """A map file that does not belong to the scenario it is used with (or to this package's format)."""


def _load_scenario_argument(scenario):
    from glfd_drake.scenario import load_scenario
    if scenario is None or isinstance(scenario, (str, os.PathLike)):
        return load_scenario(scenario)
    return scenario


def _scenario_hash_of(scenario) -> str:
    from glfd_drake.scenario import scenario_hash
    return scenario.content_hash if getattr(scenario, "content_hash", None) else scenario_hash(scenario)


def _scenario_label(scenario) -> str:
    path = getattr(scenario, "path", None)
    return str(path) if path is not None else "<scenario>"


def _pad(checker) -> None:
    checker.SetPaddingAllRobotEnvironmentPairs(MAP_COLLISION_PADDING)
    checker.SetPaddingAllRobotRobotPairs(MAP_COLLISION_PADDING)


def _json_default(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.floating,)):
        return float(value)
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value)}")


@dataclasses.dataclass
class ObjectUpdate:
    """What `GhaMap.update_for_object` changed.

    Attributes:
        name: the object's name (its collision-checker geometry group).
        removed: (K,) pose indices that left R* (colliding or cut off from the rest of R*).
        removed_colliding: (K1,) mapped poses whose configuration collides with the object.
        removed_edges: (E1,2) stored edges dropped: their motion collides, an end pose left its subspace,
            or the pre-filter could not clear them and they were not needed for connectivity.
        reclassified: {pose index: new class} of the poses whose class changed.
        num_near_configs: mapped configurations the capsules could not clear (decided geometrically as
            colliding, or checked by Drake).
        num_near_edges: stored edges (with both ends free) the capsule boxes could not clear.
        num_bridging_edges: of those, the ones joining two components of the cleared edges (classified).
        num_unverified_edges: the others, dropped from the roadmap unchecked (connectivity needs none).
        num_config_checks: Drake configuration queries spent (mapped configurations, edge samples, other
            IK solutions of colliding poses).
        num_edge_checks: bridging edges with at least one sample the capsules could not decide.
        seconds: wall time of the update.
    """

    name: str
    shape_description: str
    X_WO: np.ndarray
    removed: np.ndarray
    removed_colliding: np.ndarray
    removed_edges: np.ndarray
    reclassified: dict
    num_near_configs: int
    num_near_edges: int
    num_bridging_edges: int
    num_unverified_edges: int
    num_config_checks: int
    num_edge_checks: int
    seconds: float
    shape: object = dataclasses.field(default=None, repr=False)
    _previous: dict = dataclasses.field(default=None, repr=False)
    edge_policy: str = "bridging"
    exact: bool = True
    bound: object = dataclasses.field(default=None, repr=False)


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
        self._proximity = None
        self._arm = None
        self._objects = []  # ObjectUpdate stack, oldest first
        self._nearest_tree = None
        # (N,) uint8: bit k = IK slot k is a candidate (see Candidates.free_slot_mask); None if unknown.
        self.ik_free_mask = None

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
            "classes: " + ", ".join(f"{PoseClass(k).value} {name} {count}"
                                    for k, (name, count) in enumerate(counts.items())),
            f"R* coverage: {int(self.region.sum())} / {self.num_poses} "
            f"({100.0 * self.region.mean():.1f} %)",
            f"subspace sizes: {self.subspace_sizes()}",
        ]
        stats = self.metadata.get("statistics", {})
        if stats:
            lines.append(
                f"build time: {stats.get('total_seconds', float('nan')):.2f} s (IK {stats.get('ik_seconds', 0):.2f}, "
                f"collision {stats.get('config_check_seconds', 0):.2f}, wavefronts "
                f"{stats.get('wavefront_seconds', 0):.2f}, edge checks {stats.get('edge_check_seconds', 0):.2f}); "
                f"collision checks: {stats.get('num_config_checks', 0)} IK solutions + "
                f"{stats.get('num_edge_checks', 0)} edges ({stats.get('num_edge_sample_checks', 0)} samples)")
        if self._objects:
            lines.append("objects: " + ", ".join(update.name for update in self._objects))
        return "\n".join(lines)

    # ------------------------------------------------------------------------------------------------
    # Building

    @staticmethod
    def build(scenario=None, progress=True, seed=None, roadmap="lattice", executor=None, resume_dir=None,
              chunk_options=None) -> "GhaMap":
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

        Returns:
            The GhaMap.
        """
        from tqdm import tqdm
        if roadmap not in ("lattice", "all"):
            raise GlfdInputError(f"roadmap must be 'lattice' or 'all', got {roadmap!r}")

        from glfd_drake.gha.candidates import RobotCollisionQueries, compute_candidates
        from glfd_drake.gha.planner import PlannerParams, plan_subspaces
        from glfd_drake.scenario import make_collision_checker, make_ur_arm
        from glfd_drake.taskspace import TaskSpace
        import glfd_drake

        start = time.perf_counter()
        scenario = _load_scenario_argument(scenario)
        map_params = dataclasses.asdict(scenario.map)
        if seed is not None:
            map_params["seed"] = int(seed)
        disable = not progress
        bar = tqdm(total=5, desc="map", unit="stage", disable=disable, leave=False)
        bar.set_postfix_str("task space")
        task_space = TaskSpace.from_params(scenario.task_space, scenario.map.ball_radius)
        arm = make_ur_arm(scenario)
        checker = make_collision_checker(scenario, parallelize=True)
        _pad(checker)
        collision = RobotCollisionQueries(checker, scenario.robot_model_instance, parallelize=True)
        chunked = None
        if executor is not None or resume_dir is not None:
            # Distributed / resumable build: the IK + collision and edge-check stages run in chunks.
            from glfd_drake.gha.map_chunks import ChunkedMapStages
            chunked = ChunkedMapStages(scenario, dict(map_params, roadmap=roadmap), executor, resume_dir,
                                       chunk_options, local_arm=arm, local_collision=collision,
                                       progress=progress)
        setup_seconds = time.perf_counter() - start
        bar.update(1)
        bar.set_postfix_str(f"IK of {task_space.num_poses} poses")
        stages_done = [1]

        def candidate_progress(message):  # called after IK, then after the collision checks
            bar.update(1)
            stages_done[0] += 1
            bar.set_postfix_str(message)

        if chunked is None:
            candidates = compute_candidates(task_space.poses, arm, collision.configs_free,
                                            progress=candidate_progress)
        else:
            candidates = chunked.candidates(task_space.poses)
        bar.update(3 - stages_done[0])
        bar.set_postfix_str("wavefronts and edge checks")
        params = PlannerParams(epsilon=map_params["epsilon"], c_max=map_params["c_max"],
                               zeta=map_params["zeta"], num_roots=map_params["num_roots"],
                               max_subspaces=map_params["max_subspaces"], seed=map_params["seed"])
        run_bar = tqdm(desc="wavefronts", unit="run", disable=disable, leave=False)
        edge_bar = tqdm(desc="edge checks", unit="edge", disable=disable, leave=False)

        def check_edges(q_a, q_b):
            # Both ends are candidates, already checked collision-free: only interior samples remain.
            if chunked is None:
                free = collision.edges_free(q_a, q_b, endpoints_known_free=True)
            else:
                free = chunked.edges_free(q_a, q_b)
            edge_bar.update(len(q_a))
            return free

        orientation = task_space.orientation_index
        positions = task_space.positions

        def lattice_pairs(pose_a, pose_b):
            same_orientation = orientation[pose_a] == orientation[pose_b]
            same_position = np.all(positions[pose_a] == positions[pose_b], axis=1)
            return same_orientation | same_position

        roadmap_pose_pairs = lattice_pairs if roadmap == "lattice" else None
        config_checks_before_edges = collision.num_config_checks
        result = plan_subspaces(candidates.node_pose, candidates.node_config, task_space.neighbors,
                                arm.lower, arm.upper, params, check_edges,
                                progress=lambda message: run_bar.set_postfix_str(message),
                                on_runs=run_bar.update, roadmap_pose_pairs=roadmap_pose_pairs)
        run_bar.close()
        edge_bar.close()
        bar.update(2)
        bar.close()

        region = result.subspace == result.region_id if result.region_id >= 0 else np.zeros(
            task_space.num_poses, dtype=bool)
        pose_class = candidates.candidate_classes()
        pose_class[candidates.has_candidate & ~region] = PoseClass.LARGE_CONFIGURATION_CHANGE
        pose_class[region] = PoseClass.REPRODUCIBLE
        total_seconds = time.perf_counter() - start
        statistics = dict(
            total_seconds=total_seconds, setup_seconds=setup_seconds, ik_seconds=candidates.seconds["ik"],
            config_check_seconds=candidates.seconds["collision"],
            candidate_pair_seconds=result.stats["candidate_pair_seconds"],
            wavefront_seconds=result.stats["wavefront_seconds"],
            edge_check_seconds=result.stats["edge_check_seconds"],
            num_ik_solutions=int(candidates.num_ik_solutions.sum()),
            num_candidates=int(len(candidates.node_pose)),
            num_config_checks=int(candidates.num_config_checks),
            num_edge_checks=int(result.stats["num_edge_checks"]),
            num_edge_sample_checks=int(collision.num_config_checks - config_checks_before_edges),
            num_colliding_edges=int(result.stats["num_colliding_edges"]),
            num_candidate_pairs=int(result.stats["num_candidate_pairs"]),
            num_pose_pairs=int(result.stats["num_pose_pairs"]),
            num_runs=int(result.stats["num_runs"]), num_rounds=int(result.stats["num_rounds"]),
            subspace_costs=[float(c) for c in result.subspace_costs],
            roots=[[int(p), int(n)] for p, n in result.roots],
        )
        if chunked is not None:
            statistics["num_edge_sample_checks"] = int(chunked.num_edge_sample_checks)
            statistics["distributed"] = chunked.statistics()
            chunked.close()
        metadata = dict(
            format_version=MAP_FORMAT_VERSION,
            package_version=glfd_drake.__version__,
            scenario_path=str(scenario.path) if scenario.path is not None else None,
            scenario_hash=_scenario_hash_of(scenario),
            robot_model_instance=scenario.robot_model_instance,
            tcp_frame=scenario.tcp_frame,
            map_params=map_params,
            task_space=dataclasses.asdict(scenario.task_space),
            region_subspace=int(result.region_id),
            collision_padding=MAP_COLLISION_PADDING,
            roadmap=roadmap,
            statistics=statistics,
        )
        gha_map = GhaMap(task_space.poses, result.configs, result.subspace, region, pose_class, result.edges,
                         metadata, scenario=scenario)
        gha_map._collision = collision
        gha_map._arm = arm
        if candidates.free_slot_mask is not None:
            gha_map.ik_free_mask = candidates.free_slot_mask
        return gha_map

    # ------------------------------------------------------------------------------------------------
    # Files

    def save(self, path) -> Path:
        """Writes the map to `path` (.npz) atomically (temporary file in the same directory, then rename)."""
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_suffix(path.suffix + ".npz") if path.suffix else path.with_suffix(".npz")
        metadata = dict(self.metadata)
        metadata["objects"] = [update.name for update in self._objects]
        arrays = {name: getattr(self, name) for name in _ARRAY_NAMES}
        if self.ik_free_mask is not None:
            arrays["ik_free_mask"] = self.ik_free_mask
        arrays["metadata"] = np.array(json.dumps(metadata, default=_json_default, sort_keys=True))
        return savez_atomically(path, **arrays)

    @staticmethod
    def load(path, scenario=None, check_scenario=True) -> "GhaMap":
        """Reads a map file, refusing other format versions and maps of a different (or changed) scenario.

        Args:
            path: the .npz file.
            scenario: the Scenario (or YAML path) the map is to be used with. When None, the scenario file
                recorded in the map is used if it still exists (and must still hash the same).
            check_scenario: set False only to inspect a map whose scenario is gone or changed.

        Raises:
            GlfdInputError: unreadable file or missing arrays.
            StaleMapError: other format version, or the scenario's hash differs from the map's.
        """
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as data:
                missing = [name for name in _ARRAY_NAMES + ("metadata",) if name not in data.files]
                if missing:
                    raise GlfdInputError(f"{path}: not a glfd map file (missing arrays {missing})")
                arrays = {name: data[name] for name in _ARRAY_NAMES}
                ik_free_mask = data["ik_free_mask"] if "ik_free_mask" in data.files else None
                metadata = json.loads(str(data["metadata"]))
        except (OSError, ValueError) as error:
            if isinstance(error, GlfdInputError):
                raise
            raise GlfdInputError(f"{path}: cannot read map file: {error}") from None
        version = metadata.get("format_version")
        if version != MAP_FORMAT_VERSION:
            raise StaleMapError(f"{path}: map format version {version}, this glfd_drake reads version "
                                f"{MAP_FORMAT_VERSION}; rebuild it with `glfd map`")
        loaded_scenario = None
        if check_scenario:
            if scenario is None and metadata.get("scenario_path") and Path(metadata["scenario_path"]).exists():
                scenario = metadata["scenario_path"]
            if scenario is not None:
                loaded_scenario = _load_scenario_argument(scenario)
                actual = _scenario_hash_of(loaded_scenario)
                if actual != metadata.get("scenario_hash"):
                    raise StaleMapError(
                        f"{path}: the map is stale: it was built for scenario "
                        f"{metadata.get('scenario_path')} (robot '{metadata.get('robot_model_instance')}', "
                        f"hash {str(metadata.get('scenario_hash'))[:12]}), but scenario "
                        f"{_scenario_label(loaded_scenario)} (robot '{loaded_scenario.robot_model_instance}') "
                        f"hashes to {actual[:12]}; rebuild it with `glfd map`")
        gha_map = GhaMap(metadata=metadata, scenario=loaded_scenario, **arrays)
        gha_map.ik_free_mask = ik_free_mask
        if metadata.get("objects"):
            gha_map.metadata["objects_when_saved"] = metadata["objects"]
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
        members = np.flatnonzero(self.region)
        if self._nearest_tree is None or self._nearest_tree[0] is not self.region or \
                len(self._nearest_tree[1]) != 2 * len(members):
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
            index[:, :pick.shape[1]] = np.where(ok, np.take_along_axis(ids, pick, axis=1), -1)
            distance[:, :pick.shape[1]] = np.where(ok, np.take_along_axis(found_distance, pick, axis=1), np.inf)
        configs = np.where(index[..., None] >= 0, self.configs[np.maximum(index, 0)], np.nan)
        if single:
            return index[0], distance[0], configs[0]
        return index, distance, configs

    # ------------------------------------------------------------------------------------------------
    # Objects

    def _ensure_collision(self):
        """The collision queries, arm and sphere model of the map's scenario (created on first use)."""
        if self._scenario is None:
            raise GlfdInputError("this map was loaded without its scenario; load it with "
                                 "GhaMap.load(path, scenario) to add objects")
        if self._collision is None or self._arm is None:
            from glfd_drake.gha.candidates import RobotCollisionQueries
            from glfd_drake.scenario import make_collision_checker, make_ur_arm
            if self._collision is None:
                checker = make_collision_checker(self._scenario, parallelize=True)
                _pad(checker)
                self._collision = RobotCollisionQueries(checker, self._scenario.robot_model_instance)
            if self._arm is None:
                self._arm = make_ur_arm(self._scenario)
        if self._proximity is None:
            from glfd_drake.gha.proximity import RobotCapsules
            self._proximity = RobotCapsules(self._collision.checker, self._arm,
                                           self._scenario.robot_model_instance)
        return self._collision, self._arm, self._proximity

    def _state(self) -> dict:
        # Updates replace these arrays rather than writing into them, so a snapshot can share them (and
        # restoring the very same arrays keeps the capsule cache of that state valid).
        return dict(configs=self.configs, subspace=self.subspace, region=self.region,
                    pose_class=self.pose_class, edges=self.edges)

    def _restore(self, state: dict) -> None:
        self.configs = state["configs"]
        self.subspace = state["subspace"]
        self.region = state["region"]
        self.pose_class = state["pose_class"]
        self.edges = state["edges"]
        self._nearest_tree = None

    def update_for_object(self, shape, X_WO, name=None, edge_policy="bridging", exact=True) -> ObjectUpdate:
        """Adds an object to the scene and removes from the map what now collides with it.

        The object (a pydrake Box, Cylinder or Sphere in its frame O, placed at X_WO) is added to the
        collision checker, fixed to the world. A capsule model of the arm (`RobotCapsules`: an enclosing and
        an enclosed capsule per robot geometry, exact segment-box distances) decides most configurations
        and edge samples without a collision query (clear of the object by more than the padding, or
        certainly inside it). Then:

        * every mapped configuration the capsules cannot decide is checked exactly; a pose whose
          configuration collides leaves its subspace and becomes class 2 (collision) if every one of its
          IK solutions inside the limits now collides (certain without IK when a geometry fixed to the
          flange collides: it sits where the TCP pose puts it), else class 3;
        * a stored edge that touches a removed pose is dropped. An edge is cleared when no capsule's box
          over the edge's Drake samples comes near the object (a cached spatial index). Of the remaining
          uncertain edges, those joining two components of the cleared edges are checked, sample by
          sample (capsules first, Drake for the undecided samples), and dropped if a sample collides; the
          others are dropped from the roadmap unchecked. The connectivity -- and so R* -- is exactly that
          of a full re-check of every edge: an uncertain edge between two poses already connected by
          cleared edges cannot change it;
        * every subspace keeps only its largest connected component (so each stays connected by stored
          edges); the poses cut off leave it and become class 3;
        * R* becomes the largest subspace; its poses are class 0, poses that left R* are class 3 unless
          they are class 2 by the rule above.

        The first update on a map state builds the capsule cache (a few seconds on the default map);
        later updates and `remove_object` reuse it.
        Poses that were unmapped before are not re-examined. `remove_object` undoes the update exactly.

        Args:
            shape: pydrake.geometry Box, Cylinder or Sphere (also Capsule, Ellipsoid; any other Drake
                shape is checked exactly by Drake everywhere).
            X_WO: pose of the object's frame in the world (RigidTransform or (4,4)).
            name: name of the object (default object_<k>); also its collision-checker geometry group.
            edge_policy: "bridging" (default) checks the uncertain edges that join components, so R* is
                exactly that of a full re-check; "conservative" checks no edge and drops every edge the
                capsule boxes cannot clear: every guarantee still holds, but R* may lose poses a full
                re-check would keep (they become class 3).
            exact: True (default): configurations and edge samples the capsules cannot decide are checked
                by Drake, so R* is exactly that of a full re-check. False: the fast path, they count as
                colliding without a query -- conservative (R* never keeps a colliding pose or edge), but it
                may lose the few poses whose robot geometry is within CERTAINTY_MARGIN (0.1 mm) of touching
                the object or whose only connection passes that close (on `bench_map.py` (d): 5 of
                6,548 poses). Classes follow the same rule: a pose whose every IK solution is certainly
                colliding or that near an object is class 2.

        Returns:
            ObjectUpdate with what changed.
        """
        from pydrake.math import RigidTransform

        from glfd_drake.gha.proximity import CERTAINTY_MARGIN, CLEAR, NEAR, OVERLAP, ObjectBound

        start = time.perf_counter()
        collision, arm, capsules = self._ensure_collision()
        X = X_WO if isinstance(X_WO, RigidTransform) else RigidTransform(np.asarray(X_WO, dtype=float))
        if name is None:
            used = {update.name for update in self._objects}
            name = next(f"object_{k}" for k in range(len(used) + 1) if f"object_{k}" not in used)
        if any(update.name == name for update in self._objects):
            raise GlfdInputError(f"an object named '{name}' is already in the map; remove it first")
        checker = collision.checker
        plant = checker.plant()
        added = checker.AddCollisionShapeToFrame(name, plant.world_frame(), shape, X)
        if not added:
            raise GlfdInputError(f"the collision checker refused object '{name}' ({shape})")
        previous = self._state()
        try:
            try:
                bound = None if capsules.exact_only else ObjectBound(shape, X.GetAsMatrix4())
            except ValueError:
                bound = None

            mapped, segments, config_index, edge_index, live, current_of_base = self._prefilter_cache(
                capsules, collision)
            S = capsules.num_capsules
            padding = float(checker.GetPaddingMatrix().max())
            edges = self.edges
            config_checks_before = collision.num_config_checks
            # 1. Mapped configurations: the capsules decide most of them (clear of the object, or certainly
            #    overlapping it); the rest are checked exactly.
            tool_overlap = np.zeros(self.num_poses, dtype=bool)
            if bound is not None:
                lo_O, hi_O = bound.world_box()
                pairs = config_index.near(lo_O, hi_O, padding + CERTAINTY_MARGIN)
                pairs = pairs[live[pairs // S]]
                rows, pair_capsule = pairs // S, pairs % S
                pair_state = capsules.classify_pairs(segments[rows, pair_capsule], pair_capsule, bound, padding)
                config_state = np.zeros(len(mapped), dtype=np.int8)
                np.maximum.at(config_state, rows, pair_state)
                # A geometry fixed to the flange (DH frame 6) sits where the TCP pose puts it, whatever the IK
                # solution: if it overlaps the object, every solution of the pose collides (class 2).
                tool_overlap[mapped[rows[(pair_state == OVERLAP) & (capsules.frame[pair_capsule] == 6)]]] = True
                arm_near = np.zeros(self.num_poses, dtype=bool)  # a geometry off the flange may touch it
                arm_near[mapped[rows[(pair_state != CLEAR) & (capsules.frame[pair_capsule] != 6)]]] = True
            else:
                config_state = np.where(live, NEAR, CLEAR).astype(np.int8)
                arm_near = np.ones(self.num_poses, dtype=bool)
            near_poses = mapped[config_state != CLEAR]
            queried = mapped[config_state == NEAR]
            if exact or bound is None:
                queried_colliding = queried[~collision.configs_free(self.configs[queried])]
            else:  # the fast path: undecided configurations count as colliding
                queried_colliding = queried
            # A queried configuration that collides although only flange geometries can reach the object
            # collides through them. They sit where the TCP pose puts them, in every IK solution of the pose
            # (to ~1e-12 m), so every solution collides too -- unless the flange geometry's distance to the
            # object were within ~1e-12 m of the checker's padding (1e-5 m), where no two checks agree anyway.
            # (On the fast path the same holds for "counts as colliding": the flange is as near in every
            # solution.)
            tool_overlap[queried_colliding[~arm_near[queried_colliding]]] = True
            colliding = np.sort(np.concatenate([mapped[config_state == OVERLAP], queried_colliding]))
            is_colliding = np.zeros(self.num_poses, dtype=bool)
            is_colliding[colliding] = True
            # 2. Stored edges: those touching a colliding pose go; the others are cleared when no capsule's box
            #    over the edge's samples comes near the object, else uncertain. Uncertain edges are checked
            #    (sample by sample: capsules first, Drake for the undecided samples) only where they join two
            #    components of the cleared edges; that gives exactly the connectivity of a full re-check (an
            #    uncertain edge inside a component cannot change it), at a fraction of the work.
            drop = is_colliding[edges[:, 0]] | is_colliding[edges[:, 1]]
            near_edge_capsules = None
            if bound is not None:
                edge_pairs = edge_index.near(lo_O, hi_O, padding + CERTAINTY_MARGIN)
                current = current_of_base[edge_pairs // S]
                near_edge_capsules = np.zeros((len(edges), S), dtype=bool)
                near_edge_capsules[current[current >= 0], (edge_pairs % S)[current >= 0]] = True
                cleared = ~near_edge_capsules.any(axis=1)
            else:
                cleared = np.zeros(len(edges), dtype=bool)
            cleared &= ~drop
            uncertain = np.flatnonzero(~drop & ~cleared)
            keep = cleared.copy()
            bridging = np.zeros(0, dtype=np.int64)
            edge_checks = [0]

            def check_edges(batch):
                free, queried_edges = self._edges_free(edges[batch], near_edge_capsules, batch, bound, padding,
                                                       collision, capsules, exact)
                edge_checks[0] += queried_edges
                return free

            if edge_policy == "bridging":
                bridging = self._check_bridging_edges(edges, keep, drop, uncertain, collision, check_edges)
            elif edge_policy != "conservative":
                raise GlfdInputError(f"edge_policy must be 'bridging' or 'conservative', got {edge_policy!r}")
            unverified = np.setdiff1d(uncertain, bridging, assume_unique=True)
            removed_edges = edges[~keep]
            kept_edges = edges[keep]

            # 3. Each subspace keeps its largest connected component.
            subspace = self.subspace.copy()
            subspace[colliding] = -1
            graph = scipy.sparse.coo_matrix((np.ones(len(kept_edges)), (kept_edges[:, 0], kept_edges[:, 1])),
                                            shape=(self.num_poses, self.num_poses))
            _, component = connected_components(graph, directed=False)
            members = np.flatnonzero(subspace >= 0)
            if len(members):
                combined, counts = np.unique(subspace[members] * self.num_poses + component[members],
                                             return_counts=True)
                keys = np.stack([combined // self.num_poses, combined % self.num_poses], axis=1)
                # Per subspace, the component with most poses (ties: the lower component label).
                order = np.lexsort((keys[:, 1], -counts, keys[:, 0]))
                keys = keys[order]
                first = np.ones(len(keys), dtype=bool)
                first[1:] = keys[1:, 0] != keys[:-1, 0]
                keep_component = np.full(subspace.max() + 1, -1, dtype=np.int64)
                keep_component[keys[first, 0]] = keys[first, 1]
                cut_off = members[component[members] != keep_component[subspace[members]]]
                subspace[cut_off] = -1
            in_subspace = subspace >= 0
            kept_edges = kept_edges[in_subspace[kept_edges[:, 0]] & in_subspace[kept_edges[:, 1]]]
            sizes = np.bincount(subspace[in_subspace], minlength=max(int(self.subspace.max()) + 1, 1))
            region_id = self._region_id()
            if len(sizes) and (region_id < 0 or sizes[region_id] < sizes.max()):
                region_id = int(np.argmax(sizes))
            region = (subspace == region_id) & in_subspace if region_id >= 0 else np.zeros_like(self.region)

            # 4. Classes.
            pose_class = self.pose_class.copy()
            left_subspace = (self.subspace >= 0) & ~in_subspace
            pose_class[(left_subspace | (self.region & ~region)) & ~region] = PoseClass.LARGE_CONFIGURATION_CHANGE
            if len(colliding):
                bounds = [u.bound for u in self._objects] + [bound]
                undecided = colliding[~tool_overlap[colliding]]
                pose_class[colliding[tool_overlap[colliding]]] = PoseClass.COLLISION
                pose_class[undecided[self._all_candidates_collide(undecided, bounds, exact)]] = PoseClass.COLLISION
            pose_class[region] = PoseClass.REPRODUCIBLE
            configs = self.configs.copy()
            configs[~in_subspace] = np.nan

            removed = np.flatnonzero(self.region & ~region)
            changed = np.flatnonzero(pose_class != self.pose_class)
            self.configs, self.subspace, self.region, self.pose_class, self.edges = (
                configs, subspace, region, pose_class, kept_edges)
            self._nearest_tree = None
            update = ObjectUpdate(
                name=name, shape_description=repr(shape), X_WO=X.GetAsMatrix4(), removed=removed,
                removed_colliding=colliding, removed_edges=removed_edges,
                reclassified={int(i): int(pose_class[i]) for i in changed},
                num_near_configs=int(len(near_poses)), num_near_edges=int(len(uncertain)),
                num_bridging_edges=int(len(bridging)), num_unverified_edges=int(len(unverified)),
                num_config_checks=int(collision.num_config_checks - config_checks_before),
                num_edge_checks=int(edge_checks[0]),
                seconds=time.perf_counter() - start, shape=shape, _previous=previous, edge_policy=edge_policy,
                exact=exact,
                bound=bound)
            self._objects.append(update)
        except BaseException:
            # Leave the checker and the map as they were: no half-applied object.
            checker.RemoveAllAddedCollisionShapes(name)
            self._restore(previous)
            raise
        return update

    def _check_bridging_edges(self, edges, keep, drop, uncertain, collision, check_edges) -> np.ndarray:
        """Checks uncertain edges until none joins two components of the kept edges (updates keep/drop).

        Each round checks, in one batch, a spanning forest of the graph whose nodes are the current
        components and whose edges are the uncertain edges between them (one edge per component pair);
        free edges join their components, colliding ones are dropped. When no uncertain edge joins two
        components, the kept edges connect exactly what all free edges would connect.

        Args:
            check_edges: callable(edge indices (B,)) -> (B,) bool, True where the edge's motion is free.

        Returns:
            The indices of the edges checked.
        """
        from scipy.sparse.csgraph import minimum_spanning_tree
        N = self.num_poses
        remaining = uncertain
        checked = []
        while len(remaining):
            graph = scipy.sparse.coo_matrix((np.ones(int(keep.sum())), (edges[keep, 0], edges[keep, 1])),
                                            shape=(N, N))
            _, component = connected_components(graph, directed=False)
            ca, cb = component[edges[remaining, 0]], component[edges[remaining, 1]]
            remaining = remaining[ca != cb]
            if len(remaining) == 0:
                break
            low = np.minimum(ca[ca != cb], cb[ca != cb])
            high = np.maximum(ca[ca != cb], cb[ca != cb])
            # The cheapest spanning forest: per component pair its edge with fewest samples, then a
            # minimum spanning tree over the components weighted by those sample counts.
            cost = collision.num_edge_samples(self.configs[edges[remaining, 0]], self.configs[edges[remaining, 1]])
            key = low * N + high
            order = np.lexsort((cost, key))
            first = order[np.r_[True, key[order[1:]] != key[order[:-1]]]]
            weight = cost[first] + np.arange(1, len(first) + 1) / (len(first) + 1.0)  # unique, > 0
            forest = minimum_spanning_tree(scipy.sparse.coo_matrix((weight, (low[first], high[first])),
                                                                   shape=(N, N))).tocoo()
            lookup = np.argsort(key[first])
            chosen = first[lookup[np.searchsorted(key[first][lookup], forest.row * N + forest.col)]]
            batch = remaining[chosen]
            free = check_edges(batch)
            keep[batch[free]] = True
            drop[batch[~free]] = True
            checked.append(batch)
            remaining = np.setdiff1d(remaining, batch, assume_unique=True)
        return np.concatenate(checked) if checked else np.zeros(0, dtype=np.int64)

    def _edges_free(self, pose_pairs, near_edge_capsules, edge_ids, bound, padding, collision, capsules,
                    exact=True):
        """(free (B,), number of edges Drake was asked about) for stored edges whose end configurations are
        collision-free.

        The answer is Drake's discrete edge check (`RobotCollisionQueries.edges_free`): every interior
        sample k / n must be free. Each sample is first classified with the capsules -- only the capsules
        whose box over the edge came near the object (`near_edge_capsules`), the others cannot reach it --
        and only the samples the capsules cannot decide, of edges with no certainly colliding sample, go
        to Drake.
        """
        q_a, q_b = self.configs[pose_pairs[:, 0]], self.configs[pose_pairs[:, 1]]
        if bound is None or near_edge_capsules is None:
            return collision.edges_free(q_a, q_b, endpoints_known_free=True), len(pose_pairs)
        from glfd_drake.gha.proximity import NEAR, OVERLAP
        steps = collision.num_edge_samples(q_a, q_b)
        interior = steps - 1
        edge_of = np.repeat(np.arange(len(q_a)), interior)
        k = np.arange(interior.sum()) - np.repeat(np.cumsum(interior) - interior, interior) + 1
        samples = q_a[edge_of] + (k / steps[edge_of])[:, None] * (q_b[edge_of] - q_a[edge_of])
        sample_state = np.zeros(len(samples), dtype=np.int8)
        if len(samples):
            rows, capsule = np.nonzero(near_edge_capsules[edge_ids][edge_of])
            used = np.unique(rows)
            segments = capsules.segments_in_world(samples[used])
            local = np.searchsorted(used, rows)
            np.maximum.at(sample_state, rows,
                          capsules.classify_pairs(segments[local, capsule], capsule, bound, padding))
        colliding = np.bincount(edge_of[sample_state == OVERLAP], minlength=len(q_a)) > 0
        ask = np.flatnonzero((sample_state == NEAR) & ~colliding[edge_of])
        if not exact:  # the fast path: undecided samples count as colliding
            colliding[edge_of[ask]] = True
            return ~colliding, 0
        if len(ask):
            free = collision.configs_free(samples[ask])
            colliding |= np.bincount(edge_of[ask[~free]], minlength=len(q_a)) > 0
        return ~colliding, int(len(np.unique(edge_of[ask])))

    def _prefilter_cache(self, capsules, collision):
        """(mapped poses, their capsule segments (n,S,2,3), CapsuleBoxIndex of those capsules (n*S),
        CapsuleBoxIndex of each stored edge's capsules over all its Drake samples (E*S), live (n,) bool: the
        pose is still mapped, current_of_base (E,): index of each indexed edge in `self.edges`, or -1).

        Objects do not move the arm, so these are computed once per map and reused by every update, also
        on the states later updates derive from it (fewer mapped poses and edges, same configurations).
        """
        from glfd_drake.gha.proximity import CapsuleBoxIndex
        caches = self.__dict__.setdefault("_capsule_caches", [])
        N = self.num_poses
        for cache in caches:
            configs, edges, mapped, segments, config_index, edge_index = cache
            if configs is self.configs and edges is self.edges:
                return mapped, segments, config_index, edge_index, np.ones(len(mapped), bool), np.arange(len(edges))
        for cache in caches:
            # A state derived from a cached one by object updates (poses unmapped, edges dropped) reuses it.
            configs, edges, mapped, segments, config_index, edge_index = cache
            live = self.subspace[mapped] >= 0
            if len(configs) != N or np.count_nonzero(live) != np.count_nonzero(self.subspace >= 0) or \
                    not np.array_equal(configs[mapped[live]], self.configs[mapped[live]]):
                continue
            base_keys = edges[:, 0] * N + edges[:, 1]
            order = np.argsort(base_keys)
            keys = self.edges[:, 0] * N + self.edges[:, 1]
            position = np.minimum(np.searchsorted(base_keys[order], keys), max(len(order) - 1, 0))
            if len(keys) and (len(order) == 0 or not np.array_equal(base_keys[order][position], keys)):
                continue
            current_of_base = np.full(len(edges), -1, dtype=np.int64)
            current_of_base[order[position]] = np.arange(len(keys))
            return mapped, segments, config_index, edge_index, live, current_of_base
        mapped = np.flatnonzero(self.subspace >= 0)
        segments = capsules.segments_in_world(self.configs[mapped])
        lo, hi = capsules.capsule_boxes(segments)
        config_index = CapsuleBoxIndex(lo.reshape(-1, 3), hi.reshape(-1, 3))
        S = capsules.num_capsules
        E = len(self.edges)
        # Boxes in float32, rounded outward by 10 micrometres (float32 resolution near 2 m is 0.24 um).
        edge_lo = np.empty((E, S, 3), dtype=np.float32)
        edge_hi = np.empty((E, S, 3), dtype=np.float32)
        q_a, q_b = self.configs[self.edges[:, 0]], self.configs[self.edges[:, 1]]
        steps = collision.num_edge_samples(q_a, q_b) if E else np.zeros(0, dtype=np.int64)
        for chunk in np.array_split(np.arange(E), max(1, E // 2000)):
            if len(chunk) == 0:
                continue
            count = steps[chunk] + 1  # samples k / n, k = 0..n
            edge_of = np.repeat(np.arange(len(chunk)), count)
            starts = np.cumsum(count) - count
            k = np.arange(count.sum()) - np.repeat(starts, count)
            ratio = k / steps[chunk][edge_of]
            samples = q_a[chunk][edge_of] + ratio[:, None] * (q_b[chunk] - q_a[chunk])[edge_of]
            sample_lo, sample_hi = capsules.capsule_boxes(capsules.segments_in_world(samples))
            edge_lo[chunk] = np.minimum.reduceat(sample_lo, starts, axis=0) - 1e-5
            edge_hi[chunk] = np.maximum.reduceat(sample_hi, starts, axis=0) + 1e-5
        edge_index = CapsuleBoxIndex(edge_lo.reshape(-1, 3), edge_hi.reshape(-1, 3))
        caches.insert(0, (self.configs, self.edges, mapped, segments, config_index, edge_index))
        del caches[2:]
        return mapped, segments, config_index, edge_index, np.ones(len(mapped), bool), np.arange(E)

    def _region_id(self) -> int:
        ids = np.unique(self.subspace[self.region])
        return int(ids[0]) if len(ids) else -1

    def _all_candidates_collide(self, poses, bounds=(), exact=True) -> np.ndarray:
        """(len(poses),) True where every IK solution inside the limits collides (objects included).

        The capsules decide most solutions (certainly overlapping an object, or a former candidate clear of
        every object); the others are checked in two batches: first one per pose (preferring those clear of
        every object), then the other solutions of the poses still without a free one.
        """
        from glfd_drake.kinematics.ur import nearest_equivalent, wrap_to_pi
        collision, arm, capsules = self._ensure_collision()
        if len(poses) == 0:
            return np.zeros(0, dtype=bool)
        Q, valid = arm.ik_world(self.poses[poses])
        Q = wrap_to_pi(np.asarray(Q, dtype=float))
        inside = nearest_equivalent(Q, Q, arm.lower, arm.upper)
        valid = np.asarray(valid, dtype=bool) & ~np.isnan(inside).any(axis=2)
        pose_of, slot_of = np.nonzero(valid)
        if len(pose_of) == 0:
            return np.ones(len(poses), dtype=bool)
        solutions = inside[pose_of, slot_of]
        sure = np.zeros(len(solutions), dtype=bool)
        clear = np.zeros(len(solutions), dtype=bool)
        if bounds and all(b is not None for b in bounds) and not capsules.exact_only:
            from glfd_drake.gha.proximity import CLEAR, OVERLAP
            padding = float(collision.checker.GetPaddingMatrix().max())
            segments = capsules.segments_in_world(solutions)
            states = [capsules.classify(segments, b, padding) for b in bounds]
            sure = np.any([state == OVERLAP for state in states], axis=0)
            clear = np.all([state == CLEAR for state in states], axis=0)
        # Solutions certain to collide with an object need no query.
        pose_of, slot_of, solutions, clear = pose_of[~sure], slot_of[~sure], solutions[~sure], clear[~sure]
        if len(pose_of) == 0:
            return np.ones(len(poses), dtype=bool)
        has_free = np.zeros(len(poses), dtype=bool)
        if self.ik_free_mask is not None:
            # A solution that was a candidate before, and that no object can reach, is still free; one that
            # was not collides with the scene anyway.
            was_free = (self.ik_free_mask[poses][pose_of] >> slot_of.astype(np.uint8)) & 1 == 1
            has_free[pose_of[was_free & clear]] = True
            keep = was_free & ~has_free[pose_of]
            pose_of, solutions, clear = pose_of[keep], solutions[keep], clear[keep]
            if len(pose_of) == 0 or not exact:  # fast path: solutions near an object count as colliding
                return ~has_free
        # One query per pose first (the solutions clear of every object first), then the others.
        order = np.lexsort((~clear, pose_of))
        first = np.ones(len(order), dtype=bool)
        first[1:] = pose_of[order[1:]] != pose_of[order[:-1]]
        batch = order[first]
        has_free[pose_of[batch[collision.configs_free(solutions[batch])]]] = True
        rest = order[~first]
        rest = rest[~has_free[pose_of[rest]]]
        if len(rest):
            has_free[pose_of[rest[collision.configs_free(solutions[rest])]]] = True
        return ~has_free

    def remove_object(self, update_or_name) -> None:
        """Removes an object added by `update_for_object` and restores the map as it was without it.

        Objects added after it stay: the map is restored to its state before this object and the later
        objects are applied again, in order.

        Args:
            update_or_name: the ObjectUpdate returned when the object was added, or its name.
        """
        name = update_or_name.name if isinstance(update_or_name, ObjectUpdate) else str(update_or_name)
        position = next((i for i, update in enumerate(self._objects) if update.name == name), None)
        if position is None:
            raise GlfdInputError(f"no object named '{name}' in the map (objects: "
                                 f"{[update.name for update in self._objects]})")
        collision, _, _ = self._ensure_collision()
        later = self._objects[position + 1:]
        for update in self._objects[position:]:
            collision.checker.RemoveAllAddedCollisionShapes(update.name)
        self._restore(self._objects[position]._previous)
        del self._objects[position:]
        for update in later:
            self.update_for_object(update.shape, update.X_WO, name=update.name, edge_policy=update.edge_policy,
                                   exact=update.exact)
