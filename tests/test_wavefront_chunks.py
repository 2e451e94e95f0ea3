"""The wavefront stages cut into blocks give the serial planner's arrays, bit for bit.

Oracles: the serial structures themselves -- `neighbor_graph` (the whole graph), `CandidatePairs` (pairs,
directed order and lifted graph of the whole map), scipy's `csr_matrix((data, (row, col)))` and its
multi-source `dijkstra` -- against which each blocked computation of `wavefront_chunks` must be equal.
"""

from pathlib import Path

import numpy as np
import pytest
import scipy.sparse
from scipy.sparse.csgraph import dijkstra

from glfd_drake.gha.planner import (
    CandidatePairs,
    directed_order,
    first_usable_of_groups,
    lifted_csr,
    pose_pair_candidates,
)
from glfd_drake.gha.wavefront_chunks import concatenate_npy_files, write_npy_from_parts
from glfd_drake.taskspace import (
    grid_positions,
    neighbor_graph,
    neighbor_orientation_mask,
    orientation_set,
    upper_neighbor_pairs,
)

SMALL_SCENE = Path(__file__).parent / "data" / "small_scene.yaml"


@pytest.mark.parametrize(
    "tilts, max_rotation_deg, radius, block",
    [([45.0], None, 0.16, 37), ([45.0], 50.0, 0.1, 64), ([], None, 0.15, 1), ([20.0, 40.0], 25.0, 0.3, 500)],
)
def test_neighbour_rows_in_blocks_are_the_upper_triangle_of_the_graph(tilts, max_rotation_deg, radius, block):
    grid = grid_positions([0.0, -0.2, 0.1], [0.4, 0.2, 0.3], 0.1)
    orientations = orientation_set([[0.0, 0.0, -1.0]], tilts, [0.0, 90.0, 180.0, 270.0])
    max_rotation = None if max_rotation_deg is None else np.deg2rad(max_rotation_deg)
    graph = neighbor_graph(grid, len(orientations), radius, orientations, max_rotation)
    upper = scipy.sparse.triu(graph, k=1, format="coo")
    allowed = neighbor_orientation_mask(orientations, max_rotation)
    num_poses = len(grid) * len(orientations)
    blocks = [
        upper_neighbor_pairs(grid, allowed, radius, first, min(first + block, num_poses))
        for first in range(0, num_poses, block)
    ]
    np.testing.assert_array_equal(np.concatenate([b[0] for b in blocks]), upper.row)
    np.testing.assert_array_equal(np.concatenate([b[1] for b in blocks]), upper.col)
    assert len(upper.row) > 0
    if max_rotation is not None:
        assert not allowed.all(), "the orientation rule should leave some orientation pairs out"


def _random_candidates(rng, num_poses, max_candidates=4):
    counts = rng.integers(0, max_candidates + 1, size=num_poses)
    node_pose = np.repeat(np.arange(num_poses), counts)
    # Clustered configurations (a few branches), so that many pairs fall within epsilon.
    branches = rng.uniform(-np.pi, np.pi, size=(3, 6))
    node_config = branches[rng.integers(0, 3, size=len(node_pose))] + rng.normal(0.0, 0.3, size=(len(node_pose), 6))
    return node_pose, node_config


@pytest.fixture(scope="module")
def planner_problem():
    rng = np.random.default_rng(7)
    grid = grid_positions([0.0, 0.0, 0.0], [0.5, 0.4, 0.2], 0.1)
    orientations = 3
    neighbors = neighbor_graph(grid, orientations, 0.16)
    node_pose, node_config = _random_candidates(rng, neighbors.shape[0])
    pairs = CandidatePairs(node_pose, node_config, neighbors, epsilon=0.8)
    return grid, orientations, neighbors, pairs


def test_candidate_pairs_of_pose_blocks_concatenate_to_the_whole(planner_problem):
    grid, orientations, neighbors, pairs = planner_problem
    num_poses = neighbors.shape[0]
    assert len(pairs) > 1000
    parts = []
    for first in range(0, num_poses, 29):
        allowed = np.ones((orientations, orientations), dtype=bool)
        pose_i, pose_j = upper_neighbor_pairs(grid, allowed, 0.16, first, min(first + 29, num_poses))
        parts.append(pose_pair_candidates(pose_i, pose_j, pairs.pose_offsets, pairs.node_config, 0.8, chunk=50))
    for k, whole in enumerate((pairs.a, pairs.b, pairs.w)):
        blocked = np.concatenate([part[k] for part in parts])
        assert blocked.dtype == whole.dtype and blocked.tobytes() == whole.tobytes()


def _blocked_lifted_graph(pairs, active_node, block_poses):
    """The lifted graph as `wavefront_chunks` assembles it: directed edges sorted per block of source poses."""
    a, b, w = pairs.a, pairs.b, pairs.w
    backward_order = np.argsort(b, kind="stable")
    backward_b = b[backward_order]
    sources, targets, weights = [], [], []
    pose_of_a = pairs.node_pose[a]
    for first in range(0, pairs.num_poses, block_poses):
        end = min(first + block_poses, pairs.num_poses)
        first_node, end_node = pairs.pose_offsets[first], pairs.pose_offsets[end]
        forward = np.flatnonzero((pose_of_a >= first) & (pose_of_a < end))
        lo, hi = np.searchsorted(backward_b, [first_node, end_node])
        backward = np.sort(backward_order[lo:hi])
        source = np.concatenate([a[forward], b[backward]])
        target = np.concatenate([b[forward], a[backward]])
        weight = np.concatenate([w[forward], w[backward]])
        pair = np.concatenate([forward, backward])
        source, target, weight, pair, group = directed_order(source, target, weight, pair, pairs.node_pose[target])
        usable = ~pairs.forbidden[pair] & active_node[source] & active_node[target]
        chosen = first_usable_of_groups(usable, group)
        sources.append(source[chosen])
        targets.append(target[chosen])
        weights.append(weight[chosen])
    return lifted_csr(np.concatenate(sources), np.concatenate(targets), np.concatenate(weights), pairs.num_nodes)


def _same_csr(actual, expected):
    assert actual.shape == expected.shape
    np.testing.assert_array_equal(actual.indptr, expected.indptr)
    np.testing.assert_array_equal(actual.indices, expected.indices)
    assert actual.data.tobytes() == expected.data.tobytes()


def test_lifted_graph_from_source_blocks_is_the_serial_graph(planner_problem):
    _, _, _, pairs = planner_problem
    rng = np.random.default_rng(3)
    # Some pairs known to collide and some nodes already mapped, as in a later planner round.
    pairs.checked[:] = False
    pairs.free[:] = False
    checked = rng.random(len(pairs)) < 0.2
    pairs.checked[checked] = True
    pairs.free[checked] = rng.random(int(checked.sum())) < 0.7
    active_node = rng.random(pairs.num_nodes) < 0.8
    serial = pairs.lifted_graph(active_node)
    assert serial.nnz > 1000
    for block_poses in (1, 17, 1000):
        _same_csr(_blocked_lifted_graph(pairs, active_node, block_poses), serial)
    pairs.checked[:] = False
    pairs.free[:] = False


def test_lifted_csr_is_what_csr_matrix_builds_from_the_same_edges(planner_problem):
    _, _, _, pairs = planner_problem
    source, target, weight, pair, group = pairs._directed_order()
    chosen = first_usable_of_groups(np.ones(len(source), dtype=bool), group)
    expected = scipy.sparse.csr_matrix(
        (np.maximum(weight[chosen], 1e-12), (source[chosen], target[chosen])), shape=(pairs.num_nodes, pairs.num_nodes)
    )
    _same_csr(lifted_csr(source[chosen], target[chosen], weight[chosen], pairs.num_nodes), expected)


def test_single_source_wavefronts_are_the_rows_of_the_multi_source_call(planner_problem):
    _, _, _, pairs = planner_problem
    graph = pairs.lifted_graph(np.ones(pairs.num_nodes, dtype=bool))
    roots = [0, 5, pairs.num_nodes // 2, pairs.num_nodes - 1]
    together = dijkstra(graph, directed=True, indices=roots, limit=2.0)
    for row, root in enumerate(roots):
        alone = dijkstra(graph, directed=True, indices=[root], limit=2.0)[0]
        assert alone.tobytes() == together[row].tobytes()
        assert np.isfinite(alone).sum() > 1


def test_npy_files_concatenate_and_parts_are_written_one_after_another(tmp_path):
    parts = [np.arange(5, dtype=np.int64), np.zeros(0, dtype=np.int64), np.arange(100, 3_000_000, dtype=np.int64)]
    for index, part in enumerate(parts):
        np.save(tmp_path / f"part{index}.npy", part)
    total = concatenate_npy_files([tmp_path / f"part{i}.npy" for i in range(3)], tmp_path / "all.npy", np.int64)
    joined = np.load(tmp_path / "all.npy")
    assert total == len(joined) == 5 + 3_000_000 - 100
    np.testing.assert_array_equal(joined, np.concatenate(parts))
    assert write_npy_from_parts(parts, tmp_path / "parts.npy", float) == total
    written = np.load(tmp_path / "parts.npy")
    assert written.dtype == float
    np.testing.assert_array_equal(written, np.concatenate(parts).astype(float))


@pytest.mark.slow  # two builds of the small scene
def test_distributed_build_never_builds_the_whole_neighbour_graph_or_pairs_in_the_driver(tmp_path, monkeypatch):
    """In-process chunks (a resumable build) run the distributed stages; the whole-map structures of the
    serial planner must not be built at all, and the map must still be the serial one."""
    from pydrake.common.yaml import yaml_dump_typed

    from glfd_drake import taskspace
    from glfd_drake.gha import planner
    from glfd_drake.gha.map_chunks import ChunkOptions
    from glfd_drake.gha.region import GhaMap
    from glfd_drake.scenario import _SCENARIO_KEY, load_scenario

    # Without the neighbour guarantee (the reference's semantics): its post-pass still reads the whole
    # neighbour graph in the driver.
    scenario = load_scenario(SMALL_SCENE)
    scenario.map.region_guarantee = "tree"
    scene = tmp_path / "small_scene_tree.yaml"
    scene.write_text(yaml_dump_typed(scenario, child_name=_SCENARIO_KEY))
    serial = GhaMap.build(scene, progress=False)

    def refuse(*args, **kwargs):
        raise AssertionError("a whole-map structure was built in a distributed build")

    monkeypatch.setattr(taskspace, "neighbor_graph", refuse)
    monkeypatch.setattr(planner, "CandidatePairs", refuse)
    chunked = GhaMap.build(
        scene,
        progress=False,
        resume_dir=tmp_path / "resume",
        chunk_options=ChunkOptions(pose_chunk_size=100, edge_chunk_size=500, scratch_dir=tmp_path / "scratch"),
    )
    for name in ("configs", "subspace", "region", "pose_class", "edges"):
        assert getattr(chunked, name).tobytes() == getattr(serial, name).tobytes(), name
    assert chunked.edge_pieces[0].tobytes() == serial.edge_pieces[0].tobytes()
    assert chunked.edge_pieces[1].tobytes() == serial.edge_pieces[1].tobytes()
    planner_statistics = chunked.metadata["statistics"]["distributed"]["planner"]
    assert planner_statistics["chunks_computed"]["pairs"] == 6  # ceil(525 / 100)
    assert planner_statistics["chunks_computed"]["runs"] == chunked.metadata["statistics"]["num_runs"]
    assert list((tmp_path / "scratch").iterdir()) == [], "the build's scratch files were left behind"
