"""The planner's wavefronts on a cluster's workers: candidate pairs, the lifted graph, the runs, their edges.

A serial build (`planner.LocalWavefronts`) keeps the neighbour graph, the candidate pairs, the lifted
graph and every run's map in one process: about 8 GB for a million poses. Here each of those stages is a
set of chunks run through the build's `MapExecutor`, and the driver keeps only the choice between runs
(their objectives J) and the verification (which pairs were checked, which collide):

* `pairs_chunk` -- the neighbour rows of a block of poses (`taskspace.upper_neighbor_pairs`) and their
  candidate pairs (`planner.pose_pair_candidates`) with the roadmap rule, written to the scratch directory;
  the driver concatenates the blocks' files into the pair arrays file by file (never all in memory);
* `backward_chunk` -- the pairs ordered by their second node (one chunk), so that
* `directed_chunk` -- the directed edges whose source lies in a block of poses can be sorted per block
  (`planner.directed_order`: sorting source ranges separately gives the whole's order);
* `run_chunk` -- one run (root pose x root candidate): the worker assembles the lifted graph from the
  directed blocks with the current forbidden pairs (cached while they stay the same), runs its wavefront
  (`dijkstra` from the root), evaluates it (`planner._evaluate_run`), writes its map to the scratch
  directory and returns J;
* `run_edges_chunk` -- the collision checks of a block of the best run's unchecked pairs, between the
  configurations that run stores (read by the worker from the run's file).

Why the map is bitwise the serial build's: every array above is assembled from blocks whose results are
independent of the blocking (per pose pair, per source range, per run), in the serial order; a single-source
wavefront is the corresponding row of the serial multi-source call; the driver makes the same choices in
the same order from the same J values (`plan_subspaces` is shared). `tests/test_distributed_map.py`
checks it against the serial build on every executor.

The scratch directory must be readable and writable by every worker (a local cluster's temporary
directory, or a shared file system given as `ChunkOptions.scratch_dir`).
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

from glfd_drake.atomic_files import atomic_output, savez_atomically
from glfd_drake.gha.chunk_store import array_digest
from glfd_drake.gha.executors import ChunkRunner
from glfd_drake.gha.planner import (
    PlannerParams,
    _evaluate_run,
    _RunResult,
    directed_order,
    first_usable_of_groups,
    lifted_csr,
    pose_pair_candidates,
)
from glfd_drake.taskspace import grid_positions, upper_neighbor_pairs

_DIRECTED_NAMES = ("source", "target", "weight", "pair", "group")


def save_npy_atomically(path, array) -> None:
    """Writes one `.npy` atomically (workers read these files while others are written)."""
    with atomic_output(path) as temporary:
        with open(temporary, "wb") as stream:
            np.save(stream, np.asarray(array))


def _write_1d_npy(out_path, dtype, total, parts) -> int:
    """Writes the 1-D arrays `parts` (an iterable, `total` elements in all) as one `.npy`, atomically, part
    after part (never joined in memory); returns `total`."""
    dtype = np.dtype(dtype)
    with atomic_output(out_path) as temporary:
        with open(temporary, "wb") as stream:
            np.lib.format.write_array_header_2_0(
                stream, dict(descr=np.lib.format.dtype_to_descr(dtype), fortran_order=False, shape=(total,))
            )
            for part in parts:
                stream.write(np.ascontiguousarray(part, dtype=dtype).tobytes())
    return total


def write_npy_from_parts(parts, out_path, dtype) -> int:
    """Writes 1-D arrays as one `.npy`, part after part, atomically (never joined in memory); returns its length."""
    return _write_1d_npy(out_path, dtype, int(sum(len(part) for part in parts)), parts)


def _npy_length(path) -> int:
    """The length of a 1-D `.npy` file (mapping it reads only its header)."""
    return int(np.load(path, mmap_mode="r").shape[0])


def concatenate_npy_files(paths, out_path, dtype) -> int:
    """Concatenates 1-D `.npy` files into one, file by file (plain reads, no mapping: only one file's
    array is in memory at a time, and no mapped page counts in this process's memory); returns its length."""
    total = int(sum(_npy_length(path) for path in paths))
    return _write_1d_npy(out_path, dtype, total, (np.load(path) for path in paths))


class _ScratchReader:
    """A worker's view of a scratch directory: memory-mapped arrays, the last lifted graph and run."""

    def __init__(self, directory: str):
        self.directory = Path(directory)
        self._arrays = {}
        self.graph_key = None
        self.graph = None
        self.run_name = None
        self.run = None

    def array(self, name: str):
        if name not in self._arrays:
            self._arrays[name] = np.load(self.directory / f"{name}.npy", mmap_mode="r")
        return self._arrays[name]

    def forget(self, *names) -> None:
        for name in names:
            self._arrays.pop(name, None)


# Per worker process: scratch directory -> _ScratchReader.
_SCRATCH_READERS: dict = {}


def _reader(directory) -> _ScratchReader:
    directory = str(directory)
    if directory not in _SCRATCH_READERS:
        if len(_SCRATCH_READERS) > 4:  # a long-lived worker serves many builds: drop the oldest
            _SCRATCH_READERS.pop(next(iter(_SCRATCH_READERS)))
        _SCRATCH_READERS[directory] = _ScratchReader(directory)
    return _SCRATCH_READERS[directory]


def pairs_chunk(task: dict) -> dict:
    """Worker: the candidate pairs (i < j) of the poses first_pose..end_pose-1, to `pairs-{index}-*.npy`.

    Args:
        task: dict with `scratch`, `index`, `first_pose`, `end_pose`, the grid (`lower`, `upper`, `step`),
            `allowed` ((M,M) bool, the neighbour graph's orientation rule), `ball_radius`, `epsilon`.

    Returns:
        dict: num_pairs (), num_pose_pairs () (neighbour pairs of the rows), seconds (1,).
    """
    start = time.perf_counter()
    reader = _reader(task["scratch"])
    key = ("tree", tuple(task["lower"]), tuple(task["upper"]), float(task["step"]))
    if getattr(reader, "tree_key", None) != key:
        reader.positions = grid_positions(task["lower"], task["upper"], task["step"])
        reader.tree = cKDTree(reader.positions)
        reader.tree_key = key
    allowed = np.asarray(task["allowed"], dtype=bool)
    M = len(allowed)
    pose_i, pose_j = upper_neighbor_pairs(
        reader.positions, allowed, task["ball_radius"], int(task["first_pose"]), int(task["end_pose"]), reader.tree
    )
    offsets = np.asarray(reader.array("pose_offsets"))
    a, b, w = pose_pair_candidates(pose_i, pose_j, offsets, reader.array("node_config"), float(task["epsilon"]))
    node_pose = reader.array("node_pose")
    pose_a, pose_b = np.asarray(node_pose[a]), np.asarray(node_pose[b])
    # The `roadmap="lattice"` rule (map_build._lattice_pair_filter) on pose indices: poses are
    # position-major, so the orientation is pose % M and distinct grid points are distinct positions.
    roadmap = (pose_a % M == pose_b % M) | (pose_a // M == pose_b // M)
    prefix = Path(task["scratch"]) / f"pairs-{int(task['index']):06d}"
    for name, array in (("a", a), ("b", b), ("w", w), ("roadmap", roadmap)):
        save_npy_atomically(f"{prefix}-{name}.npy", array)
    return dict(
        num_pairs=np.array(len(a), dtype=np.int64),
        num_pose_pairs=np.array(len(pose_i), dtype=np.int64),
        seconds=np.array([time.perf_counter() - start]),
    )


def backward_chunk(task: dict) -> dict:
    """Worker: the pairs ordered by their second node (stable), `backward_order.npy` and `backward_b.npy`."""
    start = time.perf_counter()
    reader = _reader(task["scratch"])
    b = np.asarray(reader.array("pairs_b"))
    order = np.argsort(b, kind="stable")
    save_npy_atomically(Path(task["scratch"]) / "backward_order.npy", order)
    save_npy_atomically(Path(task["scratch"]) / "backward_b.npy", b[order])
    return dict(seconds=np.array([time.perf_counter() - start]))


def directed_chunk(task: dict) -> dict:
    """Worker: the sorted directed edges whose source is a node of the block's poses, `directed-{index}-*.npy`.

    Args:
        task: dict with `scratch`, `index`, `first_node`, `end_node` (the block's nodes), `first_pair`,
            `end_pair` (the pairs whose first node is in the block: its `pairs_chunk`).
    """
    start = time.perf_counter()
    reader = _reader(task["scratch"])
    first_node, end_node = int(task["first_node"]), int(task["end_node"])
    a, b, w = reader.array("pairs_a"), reader.array("pairs_b"), reader.array("pairs_w")
    forward = np.arange(int(task["first_pair"]), int(task["end_pair"]), dtype=np.int64)
    lo, hi = np.searchsorted(reader.array("backward_b"), [first_node, end_node])
    backward = np.sort(np.asarray(reader.array("backward_order")[lo:hi]))
    # In the serial order of the directed edges: forward ones (pair order), then backward ones (pair order).
    source = np.concatenate([np.asarray(a[forward]), np.asarray(b[backward])])
    target = np.concatenate([np.asarray(b[forward]), np.asarray(a[backward])])
    weight = np.concatenate([np.asarray(w[forward]), np.asarray(w[backward])])
    pair = np.concatenate([forward, backward])
    sorted_arrays = directed_order(source, target, weight, pair, np.asarray(reader.array("node_pose")[target]))
    prefix = Path(task["scratch"]) / f"directed-{int(task['index']):06d}"
    for name, array in zip(_DIRECTED_NAMES, sorted_arrays):
        save_npy_atomically(f"{prefix}-{name}.npy", array)
    return dict(num_directed=np.array(len(source), dtype=np.int64), seconds=np.array([time.perf_counter() - start]))


def _lifted_graph(reader: _ScratchReader, task: dict):
    """The lifted graph of the task's active nodes and forbidden pairs, assembled block by block (cached)."""
    key = (task["active"], task["graph_key"])
    if reader.graph_key == key:
        return reader.graph
    reader.graph, reader.graph_key = None, None
    forbidden = np.zeros(int(task["num_pairs"]), dtype=bool)
    forbidden[np.asarray(task["forbidden"], dtype=np.int64)] = True
    active = np.load(Path(task["scratch"]) / f"{task['active']}.npy")
    sources, targets, weights = [], [], []
    for index in range(int(task["num_blocks"])):
        prefix = f"directed-{index:06d}"
        source, target, weight, pair, group = (reader.array(f"{prefix}-{name}") for name in _DIRECTED_NAMES)
        usable = ~forbidden[pair] & active[source] & active[target]
        chosen = first_usable_of_groups(usable, np.asarray(group))
        sources.append(np.asarray(source[chosen]))
        targets.append(np.asarray(target[chosen]))
        weights.append(np.asarray(weight[chosen]))
    num_nodes = len(reader.array("node_pose"))
    graph = lifted_csr(np.concatenate(sources), np.concatenate(targets), np.concatenate(weights), num_nodes)
    reader.graph, reader.graph_key = graph, key
    reader.forbidden = forbidden
    return graph


class _PairView:
    """The attributes of `CandidatePairs` that `_evaluate_run` reads, over a scratch directory's files."""

    def __init__(self, reader: _ScratchReader, num_poses: int):
        self.a = reader.array("pairs_a")
        self.b = reader.array("pairs_b")
        self.w = reader.array("pairs_w")
        self.forbidden = reader.forbidden
        self.node_pose = np.asarray(reader.array("node_pose"))
        self.node_config = reader.array("node_config")
        self.num_nodes = len(self.node_pose)
        self.num_poses = int(num_poses)


def run_chunk(task: dict) -> dict:
    """Worker: one run's wavefront and map (see the module doc); its map goes to `{run}.npz`, J comes back.

    Args:
        task: dict with `scratch`, `run` (file name), `active`, `graph_key`, `forbidden` (pair indices
            known to collide), `num_pairs`, `num_blocks`, `num_poses`, `num_active`, `root` (pose, node,
            config), `params` (PlannerParams fields), `lower`, `upper`, `roadmap` (bool).
    """
    start = time.perf_counter()
    reader = _reader(task["scratch"])
    graph = _lifted_graph(reader, task)
    params = PlannerParams(**task["params"])
    root_pose, root_node, root_config = task["root"]
    lifted = dijkstra(graph, directed=True, indices=[int(root_node)], limit=params.c_max)[0]
    roadmap_pairs = reader.array("pairs_roadmap") if task["roadmap"] else None
    result = _evaluate_run(
        _PairView(reader, task["num_poses"]),
        lifted,
        int(root_pose),
        int(root_node),
        np.asarray(root_config, dtype=float),
        np.asarray(task["lower"], dtype=float),
        np.asarray(task["upper"], dtype=float),
        params,
        int(task["num_active"]),
        roadmap_pairs,
    )
    node_pose = reader.array("node_pose")
    pair_index = result.pair_index
    savez_atomically(
        Path(task["scratch"]) / f"{task['run']}.npz",
        J=np.array(result.J),
        root=np.array([result.root_pose, result.root_node], dtype=np.int64),
        mapped=result.mapped,
        configs=result.configs,
        nodes=result.nodes,
        path_cost=result.path_cost,
        pair_index=pair_index,
        pair_pose_a=np.asarray(node_pose[np.asarray(reader.array("pairs_a")[pair_index])]),
        pair_pose_b=np.asarray(node_pose[np.asarray(reader.array("pairs_b")[pair_index])]),
    )
    return dict(
        J=np.array(result.J),
        digest=np.frombuffer(bytes.fromhex(array_digest(result.mapped, result.configs)), dtype=np.uint8),
        seconds=np.array([time.perf_counter() - start]),
    )


def read_run(path) -> dict:
    """The arrays of a run's file."""
    with np.load(path, allow_pickle=False) as data:
        return {key: data[key] for key in data.files}


def run_edges_chunk(task: dict) -> dict:
    """Worker: collision checks of the candidate pairs `pairs` between the configurations of run `run`.

    Args:
        task: dict with `scratch`, `run`, `pairs` (pair indices), `scenario` (ScenarioSpec), `parallelize`.

    Returns:
        the dict of `map_chunks.edges_chunk`.
    """
    # lazy: map_chunks brings the collision checker's modules (pydrake), needed only by a worker that checks edges
    from glfd_drake.gha.map_chunks import (
        _maybe_crash_once,
        check_motions,
        worker_context,
    )  # lazy: map_chunks imports this module

    context = worker_context(task["scenario"], task["parallelize"])
    _maybe_crash_once()
    reader = _reader(task["scratch"])
    if reader.run_name != task["run"]:
        reader.run = read_run(Path(task["scratch"]) / f"{task['run']}.npz")
        reader.run_name = task["run"]
    run = reader.run
    pairs = np.asarray(task["pairs"], dtype=np.int64)
    node_pose = reader.array("node_pose")
    pose_a = np.asarray(node_pose[np.asarray(reader.array("pairs_a")[pairs])])
    pose_b = np.asarray(node_pose[np.asarray(reader.array("pairs_b")[pairs])])
    q_a = run["configs"][np.searchsorted(run["mapped"], pose_a)]
    q_b = run["configs"][np.searchsorted(run["mapped"], pose_b)]
    return check_motions(context.collision, q_a, q_b)


class ScratchPairs:
    """The driver's side of the candidate pairs: their count and collision knowledge, not their arrays.

    Attributes mirror `CandidatePairs` where the planner reads them: checked, free (P,) bool,
    num_pose_pairs, pose_offsets, num_poses, num_nodes, node_pose.
    """

    def __init__(self, num_pairs, num_pose_pairs, pose_offsets, node_pose, num_poses):
        self.num_pairs = int(num_pairs)
        self.num_pose_pairs = int(num_pose_pairs)
        self.pose_offsets = pose_offsets
        self.node_pose = node_pose
        self.num_poses = int(num_poses)
        self.num_nodes = len(node_pose)
        self.checked = np.zeros(self.num_pairs, dtype=bool)
        self.free = np.zeros(self.num_pairs, dtype=bool)

    def __len__(self):
        return self.num_pairs


class ChunkedWavefronts:
    """The planner's wavefront stages as chunks (see the module doc); `plan_subspaces(wavefronts=...)`.

    Args:
        stages: the build's `map_chunks.ChunkedMapStages` (its executor, scenario and edge checks).
        task_space_params: the scenario's task space (grid bounds and step).
        num_poses, ball_radius: of the task space.
        allowed: (M,M) bool, the orientation pairs the neighbour graph joins (`neighbor_orientation_mask`).
        node_pose, node_config: the candidates.
        lower, upper: joint limits.
        params: PlannerParams.
        lattice: the `roadmap="lattice"` rule (else every kept pair is stored).
        scratch_dir: where the stages' files go (a directory shared by the workers; None: the system's
            temporary directory); each build makes a fresh sub-directory there and removes it on `close`.
        block_poses: poses per pairs / directed block.
        edge_chunk_size: pairs per edge-check chunk.
    """

    def __init__(
        self,
        stages,
        task_space_params,
        num_poses,
        allowed,
        ball_radius,
        node_pose,
        node_config,
        lower,
        upper,
        params: PlannerParams,
        lattice: bool,
        scratch_dir=None,
        block_poses=2048,
        edge_chunk_size=4096,
    ):
        start = time.perf_counter()
        self.stages = stages
        self.params = params
        self.lower = [float(value) for value in lower]
        self.upper = [float(value) for value in upper]
        self.lattice = bool(lattice)
        self.edge_chunk_size = int(edge_chunk_size)
        # A fresh directory per build: workers cache the files they mapped by directory.
        if scratch_dir is not None:
            Path(scratch_dir).mkdir(parents=True, exist_ok=True)
        self.scratch = Path(tempfile.mkdtemp(prefix="glfd_wavefronts_", dir=scratch_dir))
        self.runner = ChunkRunner(stages.executor, None, None)
        try:
            pose_offsets, pair_starts, blocks, pair_results = self._prepare(
                task_space_params,
                num_poses,
                allowed,
                ball_radius,
                node_pose,
                node_config,
                block_poses,
            )
        except BaseException:
            self.close()
            raise
        self.num_blocks = len(blocks)
        self.pairs = ScratchPairs(
            pair_starts[-1],
            sum(int(result["num_pose_pairs"]) for result in pair_results),
            pose_offsets,
            np.asarray(node_pose, dtype=np.int64),
            num_poses,
        )
        self.pieces = PairPieces()
        self._run_digests = {}
        self.setup_seconds = time.perf_counter() - start

    def _prepare(self, task_space_params, num_poses, allowed, ball_radius, node_pose, node_config, block_poses):
        """The pairs and directed stages: (pose_offsets, pair_starts, blocks, pair chunk results)."""
        node_pose = np.asarray(node_pose, dtype=np.int64)
        counts = np.bincount(node_pose, minlength=num_poses)
        pose_offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        save_npy_atomically(self.scratch / "node_pose.npy", node_pose)
        save_npy_atomically(self.scratch / "node_config.npy", np.asarray(node_config, dtype=float))
        save_npy_atomically(self.scratch / "pose_offsets.npy", pose_offsets)
        blocks = [
            (first, min(first + int(block_poses), int(num_poses)))
            for first in range(0, int(num_poses), int(block_poses))
        ]
        grid = dict(
            lower=[float(v) for v in task_space_params.lower],
            upper=[float(v) for v in task_space_params.upper],
            step=float(task_space_params.step),
        )
        pair_tasks = [
            (
                f"pairs-{index:06d}",
                dict(
                    scratch=str(self.scratch),
                    index=index,
                    first_pose=first,
                    end_pose=end,
                    allowed=np.asarray(allowed, dtype=bool),
                    ball_radius=float(ball_radius),
                    epsilon=float(self.params.epsilon),
                    **grid,
                ),
            )
            for index, (first, end) in enumerate(blocks)
        ]
        pair_results = self.runner.run("pairs", pairs_chunk, pair_tasks)
        pair_counts = np.array([int(result["num_pairs"]) for result in pair_results], dtype=np.int64)
        pair_starts = np.concatenate([[0], np.cumsum(pair_counts)]).astype(np.int64)
        for name, dtype in (("a", np.int64), ("b", np.int64), ("w", float), ("roadmap", bool)):
            paths = [self.scratch / f"pairs-{index:06d}-{name}.npy" for index in range(len(blocks))]
            concatenate_npy_files(paths, self.scratch / f"pairs_{name}.npy", dtype)
            for path in paths:
                os.remove(path)
        self.runner.run("backward", backward_chunk, [("backward", dict(scratch=str(self.scratch)))])
        directed_tasks = [
            (
                f"directed-{index:06d}",
                dict(
                    scratch=str(self.scratch),
                    index=index,
                    first_node=int(pose_offsets[first]),
                    end_node=int(pose_offsets[end]),
                    first_pair=int(pair_starts[index]),
                    end_pair=int(pair_starts[index + 1]),
                ),
            )
            for index, (first, end) in enumerate(blocks)
        ]
        self.runner.run("directed", directed_chunk, directed_tasks)
        for name in ("backward_order", "backward_b"):
            os.remove(self.scratch / f"{name}.npy")
        return pose_offsets, pair_starts, blocks, pair_results

    def node_config(self) -> np.ndarray:
        """(L,6) the candidates' configurations, mapped from the scratch directory (read where indexed)."""
        return np.load(self.scratch / "node_config.npy", mmap_mode="r")

    def _remove_unrecorded_runs(self) -> None:
        """Deletes the files of runs whose edges were never checked (only checked runs' configurations are
        read again, by `PairPieces.of_edges`): a run's file of a million poses is about 200 MB."""
        recorded = {record[4] for record in self.pieces._records}
        for name in self._run_digests:
            if name not in recorded:
                (self.scratch / f"{name}.npz").unlink(missing_ok=True)

    def begin_subspace(self, subspace_id, active_node, num_active) -> None:
        self._remove_unrecorded_runs()
        self._subspace_id = int(subspace_id)
        self._active = f"active-{self._subspace_id:03d}"
        save_npy_atomically(self.scratch / f"{self._active}.npy", np.asarray(active_node, dtype=bool))
        self._num_active = int(num_active)

    def _run_name(self, run_index, knowledge) -> str:
        return f"run-{self._subspace_id:03d}-{int(run_index):04d}-{int(knowledge):04d}"

    def score(self, roots, run_indices, knowledge) -> list:
        forbidden = np.flatnonzero(self.pairs.checked & ~self.pairs.free)
        graph_key = f"{knowledge}-{array_digest(forbidden)}"
        common = dict(
            scratch=str(self.scratch),
            active=self._active,
            graph_key=graph_key,
            forbidden=forbidden,
            num_pairs=self.pairs.num_pairs,
            num_blocks=self.num_blocks,
            num_poses=self.pairs.num_poses,
            num_active=self._num_active,
            params=dict(
                epsilon=self.params.epsilon,
                c_max=self.params.c_max,
                zeta=self.params.zeta,
                num_roots=self.params.num_roots,
                max_subspaces=self.params.max_subspaces,
                seed=self.params.seed,
            ),
            lower=self.lower,
            upper=self.upper,
            roadmap=self.lattice,
        )
        names = [self._run_name(k, knowledge) for k in run_indices]
        tasks = [
            (name, dict(common, run=name, root=(int(root[0]), int(root[1]), np.asarray(root[2], dtype=float))))
            for name, root in zip(names, roots)
        ]
        results = self.runner.run("runs", run_chunk, tasks)
        scored = []
        for name, result in zip(names, results):
            self._run_digests[name] = bytes(result["digest"]).hex()
            scored.append((float(result["J"]), name))
        return scored

    def pair_poses(self, result):
        """(pose_a, pose_b) of the run's stored pairs (written by its worker)."""
        return result.pair_poses

    def result(self, handle) -> _RunResult:
        run = read_run(self.scratch / f"{handle}.npz")
        result = _RunResult(
            J=float(run["J"]),
            root_pose=int(run["root"][0]),
            root_node=int(run["root"][1]),
            mapped=run["mapped"],
            configs=run["configs"],
            nodes=run["nodes"],
            path_cost=run["path_cost"],
            pair_index=run["pair_index"],
        )
        result.run_name = handle
        result.pair_poses = (run["pair_pose_a"], run["pair_pose_b"])
        return result

    def check_edges(self, result, unchecked) -> np.ndarray:
        """Checks the run's unchecked pairs on the workers; records the certified pieces of the free ones."""
        unchecked = np.asarray(unchecked, dtype=np.int64)
        size = self.edge_chunk_size
        digest = self._run_digests.get(result.run_name, result.run_name)
        named_tasks = [
            (
                f"edges-{digest}-{array_digest(unchecked[first : first + size])}",
                dict(
                    scratch=str(self.scratch),
                    run=result.run_name,
                    pairs=unchecked[first : first + size],
                    scenario=self.stages.spec,
                    parallelize=self.stages.executor.worker_parallelize,
                ),
            )
            for first in range(0, len(unchecked), size)
        ]
        results = self.stages._run("edges", run_edges_chunk, named_tasks)
        free = np.concatenate([r["free"].astype(bool) for r in results]) if results else np.zeros(0, dtype=bool)
        self.stages.count_edge_results(results)
        if results and all("piece_offsets" in r for r in results):
            # The pieces go to a file at once (about 8 breaks of 8 bytes per edge: the largest arrays of
            # a verification), without joining them in memory.
            counts = np.concatenate([np.diff(r["piece_offsets"].astype(np.int64)) for r in results])
            path = self.scratch / f"pieces-{len(self.pieces._records):05d}.npy"
            write_npy_from_parts([r["piece_breaks"] for r in results], path, float)
            del results
            self.pieces.record(unchecked, result.run_name, free, np.concatenate([[0], np.cumsum(counts)]), path)
        return free

    def edge_pieces(self, configs, edges, edge_pairs):
        """(offsets, breaks, certified) of the stored edges (see `map_build.EdgePieces.of_edges`)."""
        return self.pieces.of_edges(self.scratch, configs, edges, edge_pairs, self.stages.edge_certificates)

    def statistics(self) -> dict:
        statistics = self.runner.statistics()
        return dict(
            stage_seconds=statistics["stage_seconds"],
            chunks_computed=statistics["chunks_computed"],
            chunk_seconds=statistics["chunk_seconds"],
            call_seconds=statistics["call_seconds"],
            setup_seconds=self.setup_seconds,
            scratch_directory=str(self.scratch),
        )

    def close(self) -> None:
        _SCRATCH_READERS.pop(str(self.scratch), None)
        shutil.rmtree(self.scratch, ignore_errors=True)


def _copy_pieces(out_breaks, out_offsets, edges, source_breaks, source_starts, counts) -> None:
    """Copies the breaks of `edges` (their counts, from `source_starts` in `source_breaks`) into their
    places in `out_breaks` (from `out_offsets[edges]`)."""
    if len(edges) == 0:
        return
    within = np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
    out_breaks[np.repeat(out_offsets[edges], counts) + within] = source_breaks[
        np.repeat(source_starts, counts) + within
    ]


class PairPieces:
    """The certified pieces of the checked pairs, recorded per verification with the run that asked for it.

    The serial build keys the pieces by the checked configurations (`map_build.EdgePieces`); here a pair
    is checked once, between the configurations of the run that asked, and the stored edge reuses its
    pieces exactly when the stored configurations are that run's, byte for byte (read back from the
    run's file): the serial build's rule, without holding every checked configuration in the driver.
    """

    def __init__(self):
        self._records = []  # (pairs, free, piece offsets, piece breaks file, run name), one per verification
        self.num_recertified = 0

    def record(self, pairs, run_name, free, offsets, breaks_path) -> None:
        """Records one verification: its pairs, which are free, their pieces' offsets and the `.npy` file
        of their breaks (read again, one verification at a time, by `of_edges`)."""
        self._records.append(
            (np.asarray(pairs, dtype=np.int64), np.asarray(free, dtype=bool), offsets, breaks_path, run_name)
        )

    def of_edges(self, scratch, configs, edges, edge_pairs, edge_certificates):
        """(offsets (E+1,), breaks (K,), certified (E,)) of the stored edges `edges` (pose pairs) whose
        candidate pairs are `edge_pairs`; edges stored with other configurations than the ones they were
        checked with are certified again through `edge_certificates(q_a, q_b)`."""
        num_edges = len(edges)
        edge_pairs = np.asarray(edge_pairs, dtype=np.int64)
        batch_of = np.full(num_edges, -1, dtype=np.int64)
        row_of = np.full(num_edges, -1, dtype=np.int64)
        configs_bits = np.ascontiguousarray(configs).view(np.uint64)
        for batch, (pairs, free, _, _, run_name) in enumerate(self._records):
            if len(pairs) == 0:
                continue
            order = np.argsort(pairs, kind="stable")
            position = np.minimum(np.searchsorted(pairs[order], edge_pairs), len(pairs) - 1)
            row = order[position]
            hit = np.flatnonzero((pairs[row] == edge_pairs) & free[row])
            if len(hit) == 0:
                continue
            # Reuse only where the stored configurations are, bit for bit, those the pair was checked with.
            run = read_run(Path(scratch) / f"{run_name}.npz")
            run_bits = np.ascontiguousarray(run["configs"]).view(np.uint64)
            same = np.ones(len(hit), dtype=bool)
            for column in (0, 1):
                poses = edges[hit, column]
                same &= np.all(run_bits[np.searchsorted(run["mapped"], poses)] == configs_bits[poses], axis=1)
            batch_of[hit[same]] = batch
            row_of[hit[same]] = row[hit[same]]
        found = batch_of >= 0
        counts = np.zeros(num_edges, dtype=np.int64)
        for batch, (_, _, offsets, _, _) in enumerate(self._records):
            mine = np.flatnonzero(batch_of == batch)
            counts[mine] = np.diff(offsets)[row_of[mine]]
        certified = np.ones(num_edges, dtype=bool)
        missing = np.flatnonzero(~found)
        self.num_recertified = len(missing)
        again = None
        if len(missing):
            again = edge_certificates(configs[edges[missing, 0]], configs[edges[missing, 1]])
            certified[missing] = again[0]
            counts[missing] = np.where(again[0], np.diff(again[1]), 0)
        offsets_out = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        breaks_out = np.zeros(int(offsets_out[-1]))
        for batch, (_, _, offsets, breaks_path, _) in enumerate(self._records):
            mine = np.flatnonzero(batch_of == batch)
            if len(mine):
                breaks = np.load(breaks_path)
                _copy_pieces(breaks_out, offsets_out, mine, breaks, offsets[row_of[mine]], counts[mine])
                del breaks
        if again is not None:
            kept = np.flatnonzero(again[0])
            _copy_pieces(breaks_out, offsets_out, missing[kept], again[2], again[1][kept], counts[missing[kept]])
        # Edges that failed their second certification have no pieces (count 0): dropping them leaves
        # the offsets of the kept edges.
        offsets_out = np.concatenate([[0], np.cumsum(counts[certified])]).astype(np.int64)
        return offsets_out, breaks_out, certified
