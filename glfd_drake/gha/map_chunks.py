"""The map build's expensive stages as chunks: worker-side functions and the driver-side split and merge.

Two stages dominate a map build (see the performance notes of DESIGN.md): IK + collision of every pose's
IK solutions, and the collision checks of the planner's edges. Both are embarrassingly parallel, so they
are cut into chunks of fixed size (`ChunkOptions`; never derived from the worker count) and run through a
`MapExecutor` (`glfd_drake.gha.executors`):

* `candidates_chunk(task)` -- `compute_candidates` on a block of consecutive poses;
* `edges_chunk(task)` -- `RobotCollisionQueries.edges_free` on a block of edges (both ends are candidates,
  already known collision-free, so only interior samples are checked, as in the serial build).

A worker rebuilds the plant, the analytic arm and the (padded) collision checker from the scenario's
canonical YAML text, once per process, cached by the scenario's content hash, and refuses to work if the
scenario it rebuilt hashes differently (different model files or package version on that machine).

Why the result is bitwise the serial build's: every per-pose and per-edge computation is elementwise in its
pose or edge (IK, limit wrapping, one collision query per configuration, edge samples q_a + k/n (q_b - q_a)),
so it does not depend on which other poses share its chunk; chunk results are concatenated in chunk order,
whatever order they finished in. The planner's stages (candidate pairs, the lifted graph, the wavefront runs
and their edge checks) run as chunks too (`glfd_drake.gha.wavefront_chunks`, which says why they give the
serial arrays); the choice of roots and between runs stays in the driver, unchanged.
`tests/test_distributed_map.py` checks all of it against the serial build.
"""

from __future__ import annotations

import dataclasses
import os
import socket
import tempfile
import time
from pathlib import Path

import numpy as np

import glfd_drake
from glfd_drake.atomic_files import write_text_atomically
from glfd_drake.errors import GlfdInputError
from glfd_drake.gha.candidates import Candidates, compute_candidates
from glfd_drake.gha.chunk_store import ChunkStore, array_digest
from glfd_drake.gha.executors import ChunkRunner, as_map_executor
from glfd_drake.gha.map_collision import MAP_COLLISION_PADDING, make_map_collision_queries
from glfd_drake.gha.map_file import MAP_FORMAT_VERSION, scenario_hash_of, scenario_label

CHUNK_FORMAT_VERSION = 1
# Fault injection for the tests (a worker lost mid-chunk): if this environment variable names a file that
# exists, the first worker to remove it exits abruptly in the middle of its chunk.
CRASH_ONCE_ENVIRONMENT_VARIABLE = "GLFD_MAP_CRASH_ONCE_FILE"


@dataclasses.dataclass(frozen=True)
class ChunkOptions:
    """How a distributed or resumable build is cut into chunks.

    Chunk sizes are part of the resume key, and deliberately independent of the number of workers: a build
    resumed with more or fewer workers (or on a cluster) reuses every finished chunk.

    Attributes:
        pose_chunk_size: poses per IK + collision chunk (about 5 IK solutions each).
        edge_chunk_size: edges per edge-check chunk (about 8 interior samples each at 0.1 rad).
        on_chunk_done: optional callable(stage, name) after each finished chunk ("candidates" or "edges");
            an exception it raises interrupts the build (finished chunks stay in the resume directory).
        scratch_dir: where the planner's chunks (`wavefront_chunks`) keep their files: a directory every
            worker can read and write (None: the system's temporary directory, right for one machine).
            They are recomputed when a build resumes (they cost little next to the edge checks).
    """

    pose_chunk_size: int = 2048
    edge_chunk_size: int = 4096
    on_chunk_done: object = None
    scratch_dir: object = None

    def __post_init__(self):
        if int(self.pose_chunk_size) < 1 or int(self.edge_chunk_size) < 1:
            raise GlfdInputError(
                f"chunk sizes must be positive, got poses {self.pose_chunk_size}, edges {self.edge_chunk_size}"
            )


@dataclasses.dataclass(frozen=True)
class ScenarioSpec:
    """What a worker needs to rebuild a scenario: its canonical YAML text and its content hash.

    The YAML (the scenario as loaded, dumped with pydrake's yaml_dump_typed) refers to models by
    `package://glfd_drake/...` URLs, which every worker resolves in its own installed package, by paths
    relative to the scene's directory (`base_directory`) and by URLs of the packages in `package_paths`;
    the hash (which covers those model files' bytes) tells whether the worker's models are the driver's.
    """

    yaml_text: str
    content_hash: str
    label: str
    base_directory: str | None = None
    package_paths: tuple = ()

    @staticmethod
    def of(scenario) -> ScenarioSpec:
        # Lazy: pydrake (and glfd_drake.scenario, which imports it) take about a second to import, which
        # loading or inspecting a map never needs.
        from pydrake.common.yaml import yaml_dump_typed

        from glfd_drake.scenario import _SCENARIO_KEY, scene_directory

        directory = scene_directory(scenario)
        return ScenarioSpec(
            yaml_dump_typed(scenario, child_name=_SCENARIO_KEY),
            scenario_hash_of(scenario),
            scenario_label(scenario),
            None if directory is None else str(directory),
            tuple(scenario.extra_package_paths),
        )


@dataclasses.dataclass
class WorkerContext:
    """A worker's own arm and collision queries for one scenario."""

    arm: object
    collision: object


# Per process: scenario content hash -> WorkerContext. A worker builds its checker on its first chunk.
_WORKER_CONTEXTS: dict = {}


def register_worker_context(content_hash: str, arm, collision) -> None:
    """Lets in-process chunks use the caller's arm and checker instead of building another one."""
    _WORKER_CONTEXTS[content_hash] = WorkerContext(arm, collision)


def unregister_worker_context(content_hash: str) -> None:
    _WORKER_CONTEXTS.pop(content_hash, None)


def worker_context(spec: ScenarioSpec, parallelize: bool = False) -> WorkerContext:
    """The cached arm and collision queries of a scenario in this process (built on first use)."""
    context = _WORKER_CONTEXTS.get(spec.content_hash)
    if context is not None:
        return context
    # Lazy: glfd_drake.scenario imports pydrake (about a second), which loading a map never needs.
    from glfd_drake.scenario import load_scenario, make_ur_arm

    directory = Path(tempfile.gettempdir()) / "glfd_drake_scenarios"
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f"{spec.content_hash}.yaml"
    if not path.exists() or path.read_text() != spec.yaml_text:
        write_text_atomically(path, spec.yaml_text)  # workers of one machine may race here
    scenario = load_scenario(path, package_paths=spec.package_paths, base_directory=spec.base_directory)
    if scenario.content_hash != spec.content_hash:
        raise GlfdInputError(
            f"worker on {socket.gethostname()}: scenario {spec.label} rebuilt here hashes to "
            f"{scenario.content_hash[:12]}, the driver's to {spec.content_hash[:12]}; install the same "
            f"glfd_drake (and model files) on every worker"
        )
    arm = make_ur_arm(scenario)
    context = WorkerContext(arm, make_map_collision_queries(scenario, parallelize, arm=arm))
    _WORKER_CONTEXTS[spec.content_hash] = context
    return context


def prepare_worker(spec_and_parallelize) -> None:
    """Builds this worker's context ahead of its first chunk (`MapExecutor.prepare`)."""
    spec, parallelize = spec_and_parallelize
    worker_context(spec, parallelize)


def _maybe_crash_once() -> None:
    path = os.environ.get(CRASH_ONCE_ENVIRONMENT_VARIABLE)
    if not path:
        return
    try:
        os.remove(path)  # only one process can remove it: that one dies
    except FileNotFoundError:
        return
    os._exit(70)


def candidates_chunk(task: dict) -> dict:
    """Worker: candidates of a block of poses (indices local to the block).

    Args:
        task: dict with `scenario` (ScenarioSpec), `poses` (n,4,4), `parallelize` (bool).

    Returns:
        dict of arrays: node_pose (L,) local pose index, node_config (L,6), num_ik_solutions (n,),
        num_within_limits (n,), num_collision_free (n,), seconds (2,) IK and collision time.
    """
    context = worker_context(task["scenario"], task["parallelize"])
    _maybe_crash_once()
    candidates = compute_candidates(task["poses"], context.arm, context.collision.configs_free)
    return dict(
        node_pose=candidates.node_pose,
        node_config=candidates.node_config,
        num_ik_solutions=candidates.num_ik_solutions.astype(np.int64),
        num_within_limits=candidates.num_within_limits.astype(np.int64),
        num_collision_free=candidates.num_collision_free.astype(np.int64),
        free_slot_mask=candidates.free_slot_mask,
        seconds=np.array([candidates.seconds["ik"], candidates.seconds["collision"]]),
    )


def edges_chunk(task: dict) -> dict:
    """Worker: which straight joint motions q_a -> q_b of a block of edges are collision-free.

    Args:
        task: dict with `scenario` (ScenarioSpec), `q_a`, `q_b` (m,6) (both ends collision-free),
            `parallelize` (bool).

    Returns:
        dict of arrays: free (m,) bool, num_samples () configurations inside the edges checked (Drake's edge
        samples, or the certified check's midpoints), seconds (1,) the worker's time on the chunk, and for
        certified checks piece_offsets (m+1,), piece_breaks (K,): the certified pieces of each free edge
        (`SegmentCertificates`).
    """
    context = worker_context(task["scenario"], task["parallelize"])
    _maybe_crash_once()
    return check_motions(context.collision, task["q_a"], task["q_b"])


def check_motions(collision, q_a, q_b) -> dict:
    """The result dict of `edges_chunk` for the motions q_a -> q_b (ends known collision-free)."""
    start = time.perf_counter()
    if collision.motion_checker is not None:
        before = collision.motion_checker.statistics["num_inner_configurations"]
        certificates = collision.motion_checker.segments_free(q_a, q_b, endpoints_known_free=True, keep_leaves=True)
        return dict(
            free=np.asarray(certificates.free, dtype=bool),
            num_samples=np.array(
                collision.motion_checker.statistics["num_inner_configurations"] - before, dtype=np.int64
            ),
            seconds=np.array([time.perf_counter() - start]),
            piece_offsets=certificates.leaf_offsets.astype(np.int64),
            piece_breaks=certificates.leaf_breaks.astype(float),
        )
    before = collision.num_config_checks
    free = collision.edges_free(q_a, q_b, endpoints_known_free=True)
    return dict(
        free=np.asarray(free, dtype=bool),
        num_samples=np.array(collision.num_config_checks - before, dtype=np.int64),
        seconds=np.array([time.perf_counter() - start]),
    )


class ChunkedMapStages:
    """The driver side of a chunked map build: splits a stage into chunks, runs them, merges in order.

    Args:
        scenario: the loaded Scenario (its path and content hash are used).
        map_params: dict of the map parameters in force (seed included; part of the resume key).
        executor: None (in-process), a MapExecutor, a distributed.Client, a scheduler address or a
            concurrent.futures.Executor (see `as_map_executor`).
        resume_dir: optional directory of finished chunks (created if missing); None keeps them in memory.
        options: ChunkOptions.
        local_arm, local_collision: the caller's arm and collision queries, used by in-process chunks.
        progress: show a tqdm bar per stage.
    """

    def __init__(
        self,
        scenario,
        map_params: dict,
        executor=None,
        resume_dir=None,
        options=None,
        local_arm=None,
        local_collision=None,
        progress=False,
    ):
        self.options = options or ChunkOptions()
        self.spec = ScenarioSpec.of(scenario)
        self.executor = as_map_executor(executor)
        self._owns_executor = executor is None or isinstance(executor, (str, int))
        store = None
        if resume_dir is not None:
            description = dict(
                chunk_format_version=CHUNK_FORMAT_VERSION,
                map_format_version=MAP_FORMAT_VERSION,
                package_version=glfd_drake.__version__,
                scenario_hash=self.spec.content_hash,
                scenario_path=self.spec.label,
                map_params=dict(map_params),
                task_space=dataclasses.asdict(scenario.task_space),
                collision_padding=MAP_COLLISION_PADDING,
                pose_chunk_size=int(self.options.pose_chunk_size),
                edge_chunk_size=int(self.options.edge_chunk_size),
            )
            store = ChunkStore(resume_dir, description)
        self.runner = ChunkRunner(self.executor, store, self._on_chunk_done)
        self._registered = False
        if not self.executor.in_process:
            self.executor.prepare(prepare_worker, (self.spec, self.executor.worker_parallelize))
        self.use_local_context(local_arm, local_collision)
        self.progress = progress
        self._bar = None
        self.num_edge_sample_checks = 0
        self.num_edge_rounds = 0

    def use_local_context(self, arm, collision) -> None:
        """Lets in-process chunks use the caller's arm and checker (nothing for other executors)."""
        if self.executor.in_process and arm is not None and collision is not None and not self._registered:
            register_worker_context(self.spec.content_hash, arm, collision)
            self._registered = True

    @property
    def store(self):
        return self.runner.store

    def _on_chunk_done(self, stage, name):
        if self._bar is not None:
            self._bar.update(1)
        if self.options.on_chunk_done is not None:
            self.options.on_chunk_done(stage, name)

    def _run(self, stage, function, named_tasks):
        from tqdm import tqdm  # lazy: ~40 ms to import, needed only while a build runs

        self._bar = tqdm(
            total=len(named_tasks), desc=f"{stage} chunks", unit="chunk", disable=not self.progress, leave=False
        )
        try:
            return self.runner.run(stage, function, named_tasks)
        except BaseException:
            # An interrupted build (Ctrl-C, a failing chunk): finished chunks are on disk already;
            # release the executor and the in-process registration before the error propagates.
            self.close()
            raise
        finally:
            self._bar.close()
            self._bar = None

    def candidates(self, poses):
        """`compute_candidates` of all poses, chunk by chunk (same arrays as one serial call)."""
        start = time.perf_counter()
        poses = np.asarray(poses, dtype=float).reshape(-1, 4, 4)
        size = int(self.options.pose_chunk_size)
        starts = list(range(0, len(poses), size))
        # Named by position and by a digest of the poses (a changed task space never reuses a chunk).
        named_tasks = [
            (
                f"candidates-{k:06d}-{array_digest(poses[first : first + size])}",
                dict(
                    scenario=self.spec, poses=poses[first : first + size], parallelize=self.executor.worker_parallelize
                ),
            )
            for k, first in enumerate(starts)
        ]
        results = self._run("candidates", candidates_chunk, named_tasks)
        node_pose = [result["node_pose"].astype(np.int64) + first for result, first in zip(results, starts)]
        empty = np.zeros(0, dtype=np.int64)

        def joined(key, dtype):
            parts = [result[key].astype(dtype) for result in results]
            return np.concatenate(parts) if parts else empty.astype(dtype)

        node_config = np.concatenate([result["node_config"] for result in results]) if results else np.zeros((0, 6))
        worker_seconds = np.sum([result["seconds"] for result in results], axis=0) if results else np.zeros(2)
        num_within = joined("num_within_limits", np.int64)
        wall_seconds = time.perf_counter() - start
        ik_seconds = float(worker_seconds[0])
        # The IK slot masks (chunks stored by an older build may lack them: then the map has none).
        has_masks = bool(results) and all("free_slot_mask" in result for result in results)
        return Candidates(
            free_slot_mask=joined("free_slot_mask", np.uint8) if has_masks else None,
            node_pose=np.concatenate(node_pose) if node_pose else empty,
            node_config=node_config,
            num_ik_solutions=joined("num_ik_solutions", np.int64),
            num_within_limits=num_within,
            num_collision_free=joined("num_collision_free", np.int64),
            num_config_checks=int(num_within.sum()),
            # Wall time of the stage, split by the workers' IK share; worker_collision sums worker time.
            seconds={
                "ik": ik_seconds,
                "collision": max(wall_seconds - ik_seconds, 0.0),
                "worker_collision": float(worker_seconds[1]),
            },
        )

    def edges_free(self, q_a, q_b) -> np.ndarray:
        """(M,) True where the straight motion q_a -> q_b is collision-free (ends known free), chunked."""
        return self.edge_certificates(q_a, q_b)[0]

    def edge_certificates(self, q_a, q_b):
        """(free (M,), piece_offsets (M+1,) or None, piece_breaks (K,) or None) of the straight motions
        q_a -> q_b (ends known free), chunked; the pieces are those of certified checks (`edges_chunk`).

        Chunks are named by a digest of their inputs: a resumed build, replaying the planner's
        deterministic rounds, asks for the same edges and gets them from the store.
        """
        q_a = np.ascontiguousarray(q_a, dtype=float).reshape(-1, 6)
        q_b = np.ascontiguousarray(q_b, dtype=float).reshape(-1, 6)
        size = int(self.options.edge_chunk_size)
        named_tasks = []
        for first in range(0, len(q_a), size):
            a, b = q_a[first : first + size], q_b[first : first + size]
            named_tasks.append(
                (
                    f"edges-{array_digest(a, b)}",
                    dict(scenario=self.spec, q_a=a, q_b=b, parallelize=self.executor.worker_parallelize),
                )
            )
        return self.merge_edge_results(self._run("edges", edges_chunk, named_tasks))

    def count_edge_results(self, results) -> None:
        """Counts one round of edge chunks and the configurations they checked (the build's statistics)."""
        self.num_edge_rounds += 1
        self.num_edge_sample_checks += int(sum(int(result["num_samples"]) for result in results))

    def merge_edge_results(self, results):
        """(free, piece_offsets or None, piece_breaks or None) of edge chunks' results, in chunk order."""
        self.count_edge_results(results)
        if not results:
            return np.zeros(0, dtype=bool), None, None
        free = np.concatenate([result["free"].astype(bool) for result in results])
        if not all("piece_offsets" in result for result in results):
            return free, None, None
        counts = np.concatenate([np.diff(result["piece_offsets"].astype(np.int64)) for result in results])
        breaks = np.concatenate([result["piece_breaks"].astype(float) for result in results])
        return free, np.concatenate([[0], np.cumsum(counts)]), breaks

    def statistics(self) -> dict:
        statistics = self.runner.statistics()
        statistics.update(
            pose_chunk_size=int(self.options.pose_chunk_size),
            edge_chunk_size=int(self.options.edge_chunk_size),
            num_edge_rounds=self.num_edge_rounds,
        )
        return statistics

    def close(self) -> None:
        if self._registered:
            unregister_worker_context(self.spec.content_hash)
            self._registered = False
        if self._owns_executor:
            self.executor.close()
