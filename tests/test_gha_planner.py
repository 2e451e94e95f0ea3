"""The epsilon-GHA planner core on synthetic candidate sets where the right answer is known by hand."""

import numpy as np
import scipy.sparse

from glfd_drake.gha.planner import CandidatePairs, PlannerParams, plan_subspaces

LIMITS = (np.full(6, -2 * np.pi), np.full(6, 2 * np.pi))


def chain_neighbors(n):
    """Poses 0..n-1 on a line, each the neighbour of the next."""
    rows = np.arange(n - 1)
    adjacency = scipy.sparse.coo_matrix((np.ones(n - 1), (rows, rows + 1)), shape=(n, n))
    return (adjacency + adjacency.T).tocsr()


def two_branch_chain(n, step=0.1, offset=2.5, step_b=None):
    """Every pose has a branch-A candidate (joint 0 = step * i) and a branch-B one (offset + step_b * i)."""
    step_b = step if step_b is None else step_b
    node_pose = np.repeat(np.arange(n), 2)
    node_config = np.zeros((2 * n, 6))
    node_config[0::2, 0] = step * np.arange(n)
    node_config[1::2, 0] = step_b * np.arange(n) + offset
    return node_pose, node_config


def always_free(q_a, q_b):
    return np.ones(len(q_a), dtype=bool)


def test_candidate_pairs_are_exactly_the_neighbour_pairs_within_epsilon():
    rng = np.random.default_rng(3)
    n = 30
    node_pose = np.sort(rng.integers(0, n, 120))
    node_config = rng.uniform(-np.pi, np.pi, (120, 6)) * 0.3
    neighbors = chain_neighbors(n)
    pairs = CandidatePairs(node_pose, node_config, neighbors, epsilon=0.5)
    expected = set()
    for a in range(120):
        for b in range(a + 1, 120):
            if abs(node_pose[a] - node_pose[b]) == 1:
                difference = np.abs(np.angle(np.exp(1j * (node_config[a] - node_config[b])))).max()
                if difference < 0.5:
                    expected.add((a, b))
    assert set(zip(pairs.a.tolist(), pairs.b.tolist())) == expected
    np.testing.assert_array_less(pairs.w, 0.5)


def test_chain_is_mapped_on_one_branch_with_short_edges():
    node_pose, node_config = two_branch_chain(10)
    params = PlannerParams(epsilon=0.5, c_max=50.0, num_roots=3, max_subspaces=2, seed=1)
    result = plan_subspaces(node_pose, node_config, chain_neighbors(10), *LIMITS, params, always_free)
    region = result.subspace == result.region_id
    assert region.all()
    branch = np.round((result.configs[:, 0] - 0.1 * np.arange(10)) / 2.5)
    assert len(np.unique(branch)) == 1  # one IK branch, no jump between branches
    np.testing.assert_array_equal(result.edges, np.stack([np.arange(9), np.arange(1, 10)], axis=1))
    lengths = np.abs(result.configs[result.edges[:, 0]] - result.configs[result.edges[:, 1]]).max(axis=1)
    np.testing.assert_allclose(lengths, 0.1, atol=1e-12)
    np.testing.assert_allclose(result.path_cost[result.roots[0][0]], 0.0)


def test_a_colliding_edge_is_never_stored_and_the_map_routes_around_it():
    # Branch A has shorter edges, so it wins until its blocked edge is found; then branch B must win.
    node_pose, node_config = two_branch_chain(10, step_b=0.12)
    calls = []

    def branch_a_blocked_between_4_and_5(q_a, q_b):
        calls.append(len(q_a))
        low = np.minimum(q_a[:, 0], q_b[:, 0])
        high = np.maximum(q_a[:, 0], q_b[:, 0])
        return ~((low < 0.45) & (high > 0.45))  # branch A crosses joint 0 = 0.45 between poses 4 and 5

    params = PlannerParams(epsilon=0.5, c_max=50.0, num_roots=2, max_subspaces=2, seed=0)
    result = plan_subspaces(
        node_pose, node_config, chain_neighbors(10), *LIMITS, params, branch_a_blocked_between_4_and_5
    )
    assert sum(calls) == result.stats["num_edge_checks"]  # every check went through the callback
    assert result.stats["num_colliding_edges"] >= 1
    region = result.subspace == result.region_id
    # Branch B is whole, so R* is all 10 poses on branch B; branch A would give at most 5.
    assert region.all()
    np.testing.assert_allclose(result.configs[:, 0], 0.12 * np.arange(10) + 2.5, atol=1e-12)
    q_a, q_b = result.configs[result.edges[:, 0]], result.configs[result.edges[:, 1]]
    assert branch_a_blocked_between_4_and_5(q_a, q_b).all()


def test_stored_configurations_unwrap_across_pi_inside_the_limits():
    n = 8
    node_pose = np.arange(n)
    values = 2.9 + 0.1 * np.arange(n)  # crosses pi: as candidates these are wrapped to (-pi, pi]
    node_config = np.zeros((n, 6))
    node_config[:, 5] = np.angle(np.exp(1j * values))
    params = PlannerParams(epsilon=0.3, c_max=50.0, num_roots=1, max_subspaces=1, seed=0)
    result = plan_subspaces(node_pose, node_config, chain_neighbors(n), *LIMITS, params, always_free)
    assert (result.subspace == 0).all()
    steps = np.diff(result.configs[:, 5])
    np.testing.assert_allclose(np.abs(steps), 0.1, atol=1e-12)  # continuous, no 2 pi jump
    np.testing.assert_allclose(np.mod(result.configs[:, 5] - values, 2 * np.pi), 0.0, atol=1e-12)


def test_path_cost_above_c_max_leaves_poses_unmapped():
    node_pose, node_config = two_branch_chain(10, step=0.3, offset=3.0)
    params = PlannerParams(epsilon=0.5, c_max=1.0, num_roots=1, max_subspaces=1, seed=0)
    result = plan_subspaces(node_pose, node_config, chain_neighbors(10), *LIMITS, params, always_free)
    mapped = result.subspace >= 0
    assert np.all(result.path_cost[mapped] < 1.0)
    assert mapped.sum() <= 7  # 0.3 per hop: at most 3 hops either side of the root
    assert np.isinf(result.path_cost[~mapped]).all()
