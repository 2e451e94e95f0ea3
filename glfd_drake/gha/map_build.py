"""The map build pipeline: task space, IK candidates, collision checks, wavefronts, R*, classes, metadata.

`build_map` returns the map's arrays and metadata as a `BuiltMap` (with the arm and padded collision
queries it used, which later object updates reuse); `GhaMap.build` wraps that into a GhaMap. This module
does not import the map class (`glfd_drake.gha.region`), so the map's data and queries import the build
downward and nothing imports back up. The two expensive stages run serially here or, when an executor or
a resume directory is given, in chunks (`map_chunks.ChunkedMapStages`); the map is the same either way.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

import glfd_drake
from glfd_drake.collision.clearance import CERTIFICATE_MARGIN
from glfd_drake.errors import GlfdInputError
from glfd_drake.gha.candidates import compute_candidates
from glfd_drake.gha.map_chunks import ChunkedMapStages
from glfd_drake.gha.map_collision import MAP_COLLISION_PADDING, make_map_collision_queries
from glfd_drake.gha.map_file import MAP_FORMAT_VERSION, load_scenario_argument, scenario_hash_of
from glfd_drake.gha.planner import PlannerParams, plan_subspaces
from glfd_drake.gha.pose_class import PoseClass
from glfd_drake.gha.region_consistency import enforce_region_guarantee
from glfd_drake.gha.wavefront_chunks import ChunkedWavefronts
from glfd_drake.taskspace import TaskSpace, neighbor_orientation_mask, neighbor_rotation_of


@dataclasses.dataclass
class BuiltMap:
    """What a build produced: the map's arrays and metadata (see `GhaMap`), and the checker it used.

    Attributes:
        poses, configs, subspace, region, pose_class, edges, metadata: the GhaMap fields.
        scenario: the loaded Scenario.
        arm: the `UrArm` of the build.
        collision: the padded `RobotCollisionQueries` of the build (object updates reuse it).
        ik_free_mask: (N,) uint8 IK slot mask (`Candidates.free_slot_mask`), or None.
        edge_pieces: (offsets (E+1,), breaks (K,)): the certified pieces of every stored edge
            (`SegmentCertificates`), or None for sampled edge checks.
    """

    poses: np.ndarray
    configs: np.ndarray
    subspace: np.ndarray
    region: np.ndarray
    pose_class: np.ndarray
    edges: np.ndarray
    metadata: dict
    scenario: object
    arm: object
    collision: object
    ik_free_mask: np.ndarray | None
    edge_pieces: tuple | None = None


def build_map(
    scenario=None, progress=True, seed=None, roadmap="lattice", executor=None, resume_dir=None, chunk_options=None
) -> BuiltMap:
    """The pipeline of `GhaMap.build` (see there for the arguments)."""
    # Lazy: tqdm takes ~40 ms to import and glfd_drake.scenario imports pydrake (about a second); the
    # map's data and queries import this module, and loading or inspecting a map (`glfd inspect`) needs
    # neither.
    from tqdm import tqdm

    if roadmap not in ("lattice", "all"):
        raise GlfdInputError(f"roadmap must be 'lattice' or 'all', got {roadmap!r}")
    from glfd_drake.scenario import make_ur_arm  # lazy: pydrake, see above

    start = time.perf_counter()
    scenario = load_scenario_argument(scenario)
    map_params = dataclasses.asdict(scenario.map)
    if seed is not None:
        map_params["seed"] = int(seed)
    disable = not progress
    bar = tqdm(total=5, desc="map", unit="stage", disable=disable, leave=False)
    bar.set_postfix_str("task space")
    distributed = executor is not None or resume_dir is not None
    # A distributed build does not hold the neighbour graph: its workers compute it block by block (the
    # neighbour guarantee's post-pass still reads it whole, in the driver).
    task_space = TaskSpace.from_params(
        scenario.task_space,
        scenario.map.ball_radius,
        map_params,
        with_neighbors=not distributed or map_params["region_guarantee"] == "neighbours",
    )
    arm = make_ur_arm(scenario)
    chunked = None
    if distributed:
        # Distributed / resumable build: every stage that grows with the map runs in chunks. Started
        # first, so that the workers build their checkers while the driver builds its own.
        chunked = ChunkedMapStages(
            scenario, dict(map_params, roadmap=roadmap), executor, resume_dir, chunk_options, progress=progress
        )
    try:
        collision = make_map_collision_queries(scenario, parallelize=True, arm=arm)
    except BaseException:
        if chunked is not None:
            chunked.close()
        raise
    if chunked is not None:
        chunked.use_local_context(arm, collision)
    setup_seconds = time.perf_counter() - start
    bar.update(1)
    bar.set_postfix_str(f"IK of {task_space.num_poses} poses")
    stages_done = [1]

    def candidate_progress(message):  # called after IK, then after the collision checks
        bar.update(1)
        stages_done[0] += 1
        bar.set_postfix_str(message)

    if chunked is None:
        candidates = compute_candidates(task_space.poses, arm, collision.configs_free, progress=candidate_progress)
    else:
        candidates = chunked.candidates(task_space.poses)
    bar.update(3 - stages_done[0])
    bar.set_postfix_str("wavefronts and edge checks")
    params = PlannerParams(
        epsilon=map_params["epsilon"],
        c_max=map_params["c_max"],
        zeta=map_params["zeta"],
        num_roots=map_params["num_roots"],
        max_subspaces=map_params["max_subspaces"],
        seed=map_params["seed"],
    )
    run_bar = tqdm(desc="wavefronts", unit="run", disable=disable, leave=False)
    edge_bar = tqdm(desc="edge checks", unit="edge", disable=disable, leave=False)

    pieces = EdgePieces()

    def certify_motions(q_a, q_b):
        # Both ends are candidates, already checked collision-free.
        if chunked is not None:
            return chunked.edge_certificates(q_a, q_b)
        if collision.motion_checker is not None:
            certificates = collision.motion_checker.segments_free(q_a, q_b, endpoints_known_free=True, keep_leaves=True)
            return certificates.free, certificates.leaf_offsets, certificates.leaf_breaks
        return collision.edges_free(q_a, q_b, endpoints_known_free=True), None, None

    def check_edges(q_a, q_b):
        free, offsets, breaks = certify_motions(q_a, q_b)
        if offsets is not None:
            pieces.record(q_a, q_b, free, offsets, breaks)
        edge_bar.update(len(q_a))
        return free

    roadmap_pose_pairs = _lattice_pair_filter(task_space) if roadmap == "lattice" and not distributed else None

    def edge_work():
        """Configurations inside the edges the checks look at: Drake's samples, or the certified check's."""
        if collision.motion_checker is not None:
            return collision.motion_checker.statistics["num_inner_configurations"]
        return collision.num_config_checks

    edge_work_before = edge_work()
    wavefronts = None
    try:
        if chunked is not None:
            # The candidate pairs, the wavefront runs and their edge checks on the workers (`wavefront_chunks`).
            wavefronts = ChunkedWavefronts(
                chunked,
                scenario.task_space,
                task_space.num_poses,
                neighbor_orientation_mask(
                    task_space.orientations, neighbor_rotation_of(map_params, task_space.orientations)
                ),
                scenario.map.ball_radius,
                candidates.node_pose,
                candidates.node_config,
                arm.lower,
                arm.upper,
                params,
                lattice=roadmap == "lattice",
                scratch_dir=chunked.options.scratch_dir,
                block_poses=chunked.options.pose_chunk_size,
                edge_chunk_size=chunked.options.edge_chunk_size,
            )
        node_config = candidates.node_config
        if wavefronts is not None:
            # The candidates' configurations are in the scratch directory now: the driver reads only
            # the roots' (a mapped file), and keeps the counts and classes of the candidates.
            node_config = wavefronts.node_config()
            candidates = dataclasses.replace(candidates, node_config=np.zeros((0, 6)))
        result = plan_subspaces(
            candidates.node_pose,
            node_config,
            task_space.neighbors,
            arm.lower,
            arm.upper,
            params,
            check_edges,
            progress=lambda message: run_bar.set_postfix_str(message),
            on_runs=run_bar.update,
            roadmap_pose_pairs=roadmap_pose_pairs,
            wavefronts=wavefronts,
        )
    except BaseException:
        # An interrupted build: the scratch files go; finished edge chunks stay in the resume directory.
        if wavefronts is not None:
            wavefronts.close()
        if chunked is not None:
            chunked.close()
        raise
    run_bar.close()
    edge_bar.close()
    bar.update(2)
    bar.close()

    edge_pieces = None
    stored_edges = result.edges
    if collision.motion_checker is not None:
        if wavefronts is not None:
            offsets, breaks, certified = wavefronts.edge_pieces(result.configs, result.edges, result.edge_pairs)
            pieces = wavefronts.pieces
        else:
            offsets, breaks, certified = pieces.of_edges(result.configs, result.edges, collision.motion_checker)
        edge_pieces = (offsets, breaks)
        stored_edges = result.edges[certified]
    configs, subspace, region_id = result.configs, result.subspace, result.region_id
    guarantee = None
    if map_params["region_guarantee"] == "neighbours":
        # The neighbour guarantee (region_consistency): a post-pass on the planned subspaces.
        guarantee = enforce_region_guarantee(
            configs, subspace, stored_edges, edge_pieces, task_space.neighbors, params.epsilon, certify_motions
        )
        configs, subspace, stored_edges, edge_pieces = (
            guarantee.configs,
            guarantee.subspace,
            guarantee.edges,
            guarantee.edge_pieces,
        )
        region_id = _largest_subspace(subspace, region_id)
    num_edge_sample_checks = edge_work() - edge_work_before
    region, pose_class = _region_and_classes(candidates, subspace, region_id, task_space.num_poses)
    statistics = _build_statistics(
        candidates, result, time.perf_counter() - start, setup_seconds, num_edge_sample_checks
    )
    if guarantee is not None:
        statistics["region_guarantee"] = guarantee.statistics
    if collision.motion_checker is not None:
        statistics["num_edges_certified_again"] = int(pieces.num_recertified)
        statistics["num_edges_dropped_when_certified_again"] = int(len(result.edges) - len(stored_edges))
        statistics["certified_checks"] = dict(collision.motion_checker.statistics)
    if chunked is not None:
        statistics["num_edge_sample_checks"] = int(chunked.num_edge_sample_checks)
        statistics["distributed"] = chunked.statistics()
        statistics["distributed"]["planner"] = wavefronts.statistics()
        wavefronts.close()
        chunked.close()
    metadata = dict(
        format_version=MAP_FORMAT_VERSION,
        package_version=glfd_drake.__version__,
        scenario_path=str(scenario.path) if scenario.path is not None else None,
        scenario_hash=scenario_hash_of(scenario),
        package_paths=[{"absolute": str(path)} for path in getattr(scenario, "extra_package_paths", ())],
        robot_model_instance=scenario.robot_model_instance,
        robot=getattr(scenario, "robot", "ur5"),
        tcp_frame=scenario.tcp_frame,
        map_params=map_params,
        task_space=dataclasses.asdict(scenario.task_space),
        region_subspace=int(region_id),
        collision_padding=MAP_COLLISION_PADDING,
        edge_check=edge_check_description(collision),
        roadmap=roadmap,
        statistics=statistics,
    )
    return BuiltMap(
        task_space.poses,
        configs,
        subspace,
        region,
        pose_class,
        stored_edges,
        metadata,
        scenario=scenario,
        arm=arm,
        collision=collision,
        ik_free_mask=candidates.free_slot_mask,
        edge_pieces=edge_pieces,
    )


class EdgePieces:
    """The certified pieces of the edges the planner had checked, to store with the map's edges.

    The planner checks candidate pairs once, with the configurations of the run that asked; the stored
    edge of a pair normally has the very same configurations (then its pieces are the ones recorded), and
    otherwise (another 2pi equivalent was stored) it is certified again at the end.
    """

    def __init__(self):
        self._pieces = {}

    @staticmethod
    def _key(q_a, q_b) -> bytes:
        return np.ascontiguousarray(q_a, dtype=float).tobytes() + np.ascontiguousarray(q_b, dtype=float).tobytes()

    def record(self, q_a, q_b, free, offsets, breaks) -> None:
        for m in np.flatnonzero(free):
            self._pieces[self._key(q_a[m], q_b[m])] = breaks[offsets[m] : offsets[m + 1]]

    def of_edges(self, configs, edges, motion_checker):
        """(offsets (E+1,), breaks (K,), certified (E,) bool) of the stored edges, certifying again those
        not recorded with their stored configurations.

        A 2pi equivalent of a certified motion is the same motion, certified again with the same outcome
        unless a bound sits within rounding of its test; `certified` says which edges passed (the caller
        keeps only those, so that every stored edge is certified with its stored configurations).
        """
        found = [self._pieces.get(self._key(configs[a], configs[b])) for a, b in edges]
        certified = np.ones(len(edges), dtype=bool)
        missing = [k for k, breaks in enumerate(found) if breaks is None]
        self.num_recertified = len(missing)
        if missing:
            q_a, q_b = configs[edges[missing, 0]], configs[edges[missing, 1]]
            again = motion_checker.segments_free(q_a, q_b, endpoints_known_free=True, keep_leaves=True)
            for position, k in enumerate(missing):
                if again.free[position]:
                    found[k] = again.leaf_breaks[again.leaf_offsets[position] : again.leaf_offsets[position + 1]]
                else:
                    found[k], certified[k] = np.zeros(0), False
        counts = np.array([len(breaks) for breaks, ok in zip(found, certified) if ok], dtype=np.int64)
        offsets = np.concatenate([[0], np.cumsum(counts)])
        kept = [np.asarray(b, dtype=float) for b, ok in zip(found, certified) if ok]
        breaks = np.concatenate(kept) if kept else np.zeros(0)
        return offsets, breaks, certified


def edge_check_description(collision) -> dict:
    """What the map's guarantee on its stored edges is, for its metadata (`edge_check`)."""
    if collision.motion_checker is None:
        return dict(method="sampled", edge_step=float(collision.edge_step))
    return dict(
        method="certified",
        resolution=float(collision.motion_checker.resolution),
        margin=float(CERTIFICATE_MARGIN),
        max_piece_motion=float(collision.motion_checker.max_piece_motion),
        num_pairs=int(collision.motion_checker.num_pairs),
        num_separated_pairs=int(collision.motion_checker.model.num_separated_pairs),
    )


def _lattice_pair_filter(task_space):
    """The `roadmap="lattice"` rule: keep the pose pairs with the same orientation or the same position."""
    orientation = task_space.orientation_index
    positions = task_space.positions

    def lattice_pairs(pose_a, pose_b):
        same_orientation = orientation[pose_a] == orientation[pose_b]
        same_position = np.all(positions[pose_a] == positions[pose_b], axis=1)
        return same_orientation | same_position

    return lattice_pairs


def _largest_subspace(subspace, region_id) -> int:
    """R* once subspaces lost poses: the planner's R* while it is still the largest, else the largest
    (ties: the lowest id); -1 when nothing is mapped."""
    sizes = np.bincount(subspace[subspace >= 0])
    if len(sizes) == 0 or sizes.max() == 0:
        return -1
    if region_id >= 0 and region_id < len(sizes) and sizes[region_id] == sizes.max():
        return int(region_id)
    return int(np.argmax(sizes))


def _region_and_classes(candidates, subspace, region_id, num_poses):
    """(region (N,) bool R*, pose_class (N,) int8): R* is the subspace `region_id`; a pose with a
    candidate outside R* is class 3 (large configuration change), the others keep their candidate class."""
    region = subspace == region_id if region_id >= 0 else np.zeros(num_poses, dtype=bool)
    pose_class = candidates.candidate_classes()
    pose_class[candidates.has_candidate & ~region] = PoseClass.LARGE_CONFIGURATION_CHANGE
    pose_class[region] = PoseClass.REPRODUCIBLE
    return region, pose_class


def _build_statistics(candidates, result, total_seconds, setup_seconds, num_edge_sample_checks) -> dict:
    """The `statistics` of a map's metadata: stage times and collision-query counts of the build."""
    return dict(
        total_seconds=total_seconds,
        setup_seconds=setup_seconds,
        ik_seconds=candidates.seconds["ik"],
        config_check_seconds=candidates.seconds["collision"],
        candidate_pair_seconds=result.stats["candidate_pair_seconds"],
        wavefront_seconds=result.stats["wavefront_seconds"],
        edge_check_seconds=result.stats["edge_check_seconds"],
        num_ik_solutions=int(candidates.num_ik_solutions.sum()),
        num_candidates=int(len(candidates.node_pose)),
        num_config_checks=int(candidates.num_config_checks),
        num_edge_checks=int(result.stats["num_edge_checks"]),
        num_edge_sample_checks=int(num_edge_sample_checks),
        num_colliding_edges=int(result.stats["num_colliding_edges"]),
        num_candidate_pairs=int(result.stats["num_candidate_pairs"]),
        num_pose_pairs=int(result.stats["num_pose_pairs"]),
        num_runs=int(result.stats["num_runs"]),
        num_rounds=int(result.stats["num_rounds"]),
        subspace_costs=[float(c) for c in result.subspace_costs],
        roots=[[int(p), int(n)] for p, n in result.roots],
    )
