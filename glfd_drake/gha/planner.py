"""The epsilon-GHA wavefront planner (HAP): roots, subspaces and the choice of R*, on plain arrays.

What is planned (the HAP method, restated): every task-space pose has a set of candidate configurations
(collision-free IK solutions inside the joint limits). A *map* from a root (pose, candidate) assigns one
configuration to each reached pose, so that neighbouring mapped poses are joined by *kept edges*: their
configurations are closer than epsilon in the L-infinity joint metric and the straight joint motion between
them is collision-free. The path cost of a mapped pose is its shortest path length (summed L-infinity edge
lengths) to the root over kept edges; poses whose path cost is not below c_max, and poses not reached, cost
c_max. The objective J of a map is the sum over all candidate poses. For each subspace, `num_roots` random
roots (not yet mapped) times every candidate of each root (for later subspaces only candidates within zeta
of the first subspace's mean configuration, in the Euclidean joint norm as in HAP-py) are tried, the map
with the least J is kept. R* is the largest subspace.

How it is computed, and why it is fast. The reference implementation runs a Python Dijkstra per root and
candidate and collision-checks every edge it looks at, in every run. Here:

1. The *candidate pairs* -- pairs of candidates on neighbouring poses within epsilon (wrapped L-infinity) --
   are computed once, with array operations.
2. The *lifted graph* has one node per (pose, candidate). From a node (u, a) there is, for every neighbouring
   pose v, one directed edge: to the candidate of v nearest to a (if within epsilon), weighted by the
   distance. This is the wavefront's assignment rule ("a reached neighbour gets the candidate nearest to the
   parent's configuration"). One `scipy.sparse.csgraph.dijkstra` call (C code) runs the wavefronts of all
   roots x candidates of a subspace, cut off at c_max.
3. Each pose is then assigned its candidate with the least lifted path cost (assigned poses keep this one
   configuration). 2pi-equivalents are chosen along a spanning tree of the chosen candidates grown from the
   root (per joint, the equivalent nearest to the parent's configuration, inside the limits), so stored
   configurations are concrete joint vectors. The kept edges are the neighbouring pairs whose *stored*
   configurations are within epsilon and are not known to collide; the map is the set of poses whose
   shortest path over kept edges to the root is below c_max. J is evaluated on this final map.
4. No edge is collision-checked during the search. The *stored* edges of a map are its shortest-path tree
   (which realises every path cost, so J is exact once the tree is verified) plus the kept pairs the caller
   asks for (`roadmap_pose_pairs`; by default every kept pair, as in the reference). A kept pair that is
   not stored is simply not an edge of the map. Only the stored edges of the best map are checked, once, in one
   parallel batch, and the result is cached per candidate pair (a pair's motion is the same geometric motion
   whichever 2pi-equivalents are stored, because stored edges are shorter than epsilon < pi). If some of its
   edges collide, those candidate pairs are forbidden (removed from the lifted graph and from kept edges),
   every run's score becomes stale, and stale runs are re-scored lazily, as in lazy PRM: only a stale run
   that is the best is re-scored; this repeats until the best run is current and has no unchecked stored
   edge. Each verification that finds a collision forbids at least one new pair, so it terminates.

Guarantees of the result (each holds by construction, because the final map is computed from the stored
configurations and only checked-free pairs survive the acceptance test):

* every configuration is one of its pose's candidates (a collision-free IK solution inside the limits);
* every stored edge joins neighbouring poses of one subspace, has L-infinity length < epsilon between the
  stored configurations, and was collision-checked free (at the checker's edge step);
* every subspace is connected by its stored edges (its shortest-path tree is stored: every pose has a
  path below c_max to the root);
* subspaces are disjoint: later subspaces are planned on the poses not yet mapped (the paper's "penalty on
  previously mapped poses", taken to the limit, so that each pose has one configuration in the map file).

The accepted map is the least-J run among the runs of its subspace as evaluated with the collision knowledge
at the time (runs whose own edges were never checked are scored assuming their unchecked edges are free,
as in lazy PRM); the accepted map's J is exact.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse
from scipy.sparse.csgraph import dijkstra

from glfd_drake.kinematics.ur import nearest_equivalent, wrap_to_pi

_TWO_PI = 2.0 * np.pi
# csgraph treats explicit zeros in sparse matrices as edges; a tiny floor keeps zero-length edges explicit.
_MIN_WEIGHT = 1e-12


def wrapped_difference(q_a, q_b) -> np.ndarray:
    """Per-joint difference q_b - q_a wrapped to [-pi, pi) (the distance to the nearest 2pi-equivalent)."""
    return np.mod(np.asarray(q_b) - np.asarray(q_a) + np.pi, _TWO_PI) - np.pi


@dataclass(frozen=True)
class PlannerParams:
    """Parameters of the epsilon-GHA planner (the scenario's MapParams, without the geometric ones).

    Attributes:
        epsilon: bound on the L-infinity joint distance of an edge (rad).
        c_max: path cost of an unreached pose; poses with a path cost >= c_max are not mapped.
        zeta: Euclidean bound between a later root's configuration and the first subspace's mean (rad).
        num_roots: random roots tried per subspace.
        max_subspaces: number of subspace iterations.
        seed: seed of the root draws.
    """

    epsilon: float = 1.0
    c_max: float = 5.0
    zeta: float = 6.0
    num_roots: int = 5
    max_subspaces: int = 5
    seed: int = 0


@dataclass
class PlannerResult:
    """The planned subspaces.

    Attributes:
        configs: (N,6) stored configuration of each mapped pose, NaN where unmapped.
        node: (N,) chosen candidate node of each mapped pose, -1 where unmapped.
        subspace: (N,) subspace id of each pose, -1 where unmapped.
        path_cost: (N,) path cost to the subspace's root, inf where unmapped.
        edges: (E,2) pose index pairs (i < j) of the stored edges, sorted.
        subspace_sizes: poses per subspace id.
        subspace_costs: J of the accepted map of each subspace.
        roots: (pose, candidate node) of each subspace's accepted root.
        region_id: id of the largest subspace (R*), -1 if nothing was mapped.
        stats: counts and timings (runs, rounds, edge checks, colliding edges, seconds).
        edge_pairs: (E,) the candidate pair of each stored edge (same order as `edges`).
    """

    configs: np.ndarray
    node: np.ndarray
    subspace: np.ndarray
    path_cost: np.ndarray
    edges: np.ndarray
    subspace_sizes: list
    subspace_costs: list
    roots: list
    region_id: int
    stats: dict = field(default_factory=dict)
    edge_pairs: np.ndarray | None = None  # (E,) candidate pair index of each stored edge, in edges' order


@dataclass
class _RunResult:
    J: float
    root_pose: int
    root_node: int
    mapped: np.ndarray  # (n,) pose indices
    configs: np.ndarray  # (n,6)
    nodes: np.ndarray  # (n,)
    path_cost: np.ndarray  # (n,)
    pair_index: np.ndarray  # candidate pairs of the stored edges


def pose_pair_candidates(pose_i, pose_j, pose_offsets, node_config, epsilon, chunk=2_000_000):
    """(a (P,), b (P,), w (P,)) the candidate pairs within epsilon of some pose pairs, in their order.

    For each pose pair (i, j) in the given order, every candidate a of i and b of j whose wrapped
    L-infinity distance w is below epsilon, ordered by (slot of a, slot of b). Each pose pair's result
    depends on its two poses only, so any split of the pose pairs into blocks (the serial build's, or the
    chunks of a distributed build) concatenates to the same arrays.

    Args:
        pose_i, pose_j: (Q,) pose indices of the pose pairs.
        pose_offsets: (N+1,) first candidate node of each pose (candidates sorted by pose).
        node_config: (L,6) candidate configurations (any 2pi-equivalent); only the nodes of the poses
            between the smallest and the largest pose index given are read.
        epsilon: edge bound (rad).
        chunk: candidate combinations processed per array block (memory bound).
    """
    pose_i = np.asarray(pose_i, dtype=np.int64)
    pose_j = np.asarray(pose_j, dtype=np.int64)
    counts = np.diff(pose_offsets)
    keep = (counts[pose_i] > 0) & (counts[pose_j] > 0)
    pose_i, pose_j = pose_i[keep], pose_j[keep]
    empty_i = np.zeros(0, dtype=np.int64)
    if len(pose_i) == 0:
        return empty_i, empty_i.copy(), np.zeros(0)
    # Candidates of the poses lo..hi-1 padded per pose, (n, K, 6), NaN where absent: distances of all
    # K x K candidate combinations of a pose pair in one broadcast (NaN compares False, so padding never
    # pairs).
    lo = int(min(pose_i.min(), pose_j.min()))
    hi = int(max(pose_i.max(), pose_j.max())) + 1
    local_counts = counts[lo:hi]
    K = int(local_counts.max())
    local_pose = np.repeat(np.arange(hi - lo), local_counts)
    first_node = int(pose_offsets[lo])
    slot = np.arange(len(local_pose)) + first_node - pose_offsets[lo + local_pose]
    padded = np.full((hi - lo, max(K, 1), 6), np.nan)
    padded[local_pose, slot] = wrap_to_pi(np.asarray(node_config[first_node : int(pose_offsets[hi])], dtype=float))
    flat = padded.reshape(-1, 6)
    pair_a, pair_b, pair_w = [], [], []
    block_size = max(1, chunk // max(K * K, 1))
    for start in range(0, len(pose_i), block_size):
        block_i = pose_i[start : start + block_size] - lo
        block_j = pose_j[start : start + block_size] - lo
        # Joint by joint, keeping only combinations still within epsilon (most fail on the first
        # joints). Inputs lie in (-pi, pi], so |d| <= 2pi and the wrapped distance is min(|d|, 2pi-|d|).
        difference = np.abs(padded[block_i, :, None, 0] - padded[block_j, None, :, 0])
        w = np.minimum(difference, _TWO_PI - difference)
        which, slot_a, slot_b = np.nonzero(w < epsilon)
        w = w[which, slot_a, slot_b]
        row_a = block_i[which] * K + slot_a
        row_b = block_j[which] * K + slot_b
        for joint in range(1, 6):
            difference = np.abs(flat[row_a, joint] - flat[row_b, joint])
            w = np.maximum(w, np.minimum(difference, _TWO_PI - difference))
            within = w < epsilon
            w, row_a, row_b = w[within], row_a[within], row_b[within]
        pair_a.append(pose_offsets[lo + row_a // K] + row_a % K)
        pair_b.append(pose_offsets[lo + row_b // K] + row_b % K)
        pair_w.append(w)
    return (
        np.concatenate(pair_a).astype(np.int64),
        np.concatenate(pair_b).astype(np.int64),
        np.concatenate(pair_w),
    )


def directed_order(source, target, weight, pair, target_pose):
    """Directed candidate edges sorted by (source, target pose, weight), stably, and their group ids.

    A group is one (source, target pose): the lifted graph takes the first usable edge of each group.
    Sorting a subset of the edges whose sources form a contiguous range, kept in the order of the whole,
    gives the whole's sorted order restricted to that range (the sort is stable and source comes first),
    which is what lets a distributed build sort the directed edges range by range.

    Returns:
        (source, target, weight, pair, group), sorted; group counts from 0 within the given edges.
    """
    order = np.lexsort((weight, target_pose, source))
    source, target, weight, pair, target_pose = (
        source[order],
        target[order],
        weight[order],
        pair[order],
        target_pose[order],
    )
    new_group = np.ones(len(source), dtype=bool)
    new_group[1:] = (source[1:] != source[:-1]) | (target_pose[1:] != target_pose[:-1])
    return source, target, weight, pair, np.cumsum(new_group) - 1


def first_usable_of_groups(usable, group) -> np.ndarray:
    """Positions of the first usable directed edge of each group (groups contiguous, sorted)."""
    candidates = np.flatnonzero(usable)
    first = np.ones(len(candidates), dtype=bool)
    first[1:] = group[candidates[1:]] != group[candidates[:-1]]
    return candidates[first]


def lifted_csr(source, target, weight, num_nodes) -> scipy.sparse.csr_matrix:
    """The lifted graph (L,L) CSR of chosen directed edges sorted by source, then target node.

    Built from its arrays directly (the same arrays `csr_matrix((data, (row, col)))` builds from these
    edges: one edge per (source, target) and, within a source, targets ascending), so that a graph
    assembled from the chunks of a distributed build is the serial one, array for array.
    """
    counts = np.bincount(np.asarray(source, dtype=np.int64), minlength=num_nodes)
    indptr = np.concatenate([[0], np.cumsum(counts)])
    index_dtype = np.int32 if num_nodes < 2**31 and len(target) < 2**31 else np.int64
    return scipy.sparse.csr_matrix(
        (np.maximum(weight, _MIN_WEIGHT), np.asarray(target, dtype=index_dtype), indptr.astype(index_dtype)),
        shape=(num_nodes, num_nodes),
    )


class CandidatePairs:
    """Candidate pairs within epsilon on neighbouring poses, with a per-pair collision cache.

    Args:
        node_pose: (L,) pose of each candidate node, sorted.
        node_config: (L,6) candidate configurations (any 2pi-equivalent).
        neighbors: (N,N) symmetric pose adjacency (structure only).
        epsilon: edge bound (rad).
        chunk: candidate combinations processed per array block (memory bound).
    """

    def __init__(self, node_pose, node_config, neighbors, epsilon, chunk=2_000_000):
        node_pose = np.asarray(node_pose, dtype=np.int64)
        node_config = np.asarray(node_config, dtype=float)
        num_poses = neighbors.shape[0]
        counts = np.bincount(node_pose, minlength=num_poses)
        offsets = np.concatenate([[0], np.cumsum(counts)])
        upper = scipy.sparse.triu(neighbors, k=1, format="coo")
        self.a, self.b, self.w = pose_pair_candidates(
            upper.row.astype(np.int64), upper.col.astype(np.int64), offsets, node_config, epsilon, chunk
        )
        self.node_pose = node_pose
        self.node_config = node_config
        self.num_nodes = len(node_pose)
        self.num_poses = num_poses
        self.pose_offsets = offsets
        self.num_pose_pairs = len(upper.row)
        self.checked = np.zeros(len(self.a), dtype=bool)
        self.free = np.zeros(len(self.a), dtype=bool)
        # Lookup of a pair index from its (a, b) node key.
        self._keys = self.a * self.num_nodes + self.b
        order = np.argsort(self._keys, kind="stable")
        self._sorted_keys = self._keys[order]
        self._sorted_index = order

    def __len__(self):
        return len(self.a)

    @property
    def forbidden(self) -> np.ndarray:
        """(num_pairs,) pairs known to collide."""
        return self.checked & ~self.free

    def lookup(self, node_a, node_b) -> np.ndarray:
        """Pair indices of node pairs (in either order); -1 where the pair is not a candidate pair."""
        node_a = np.asarray(node_a, dtype=np.int64)
        node_b = np.asarray(node_b, dtype=np.int64)
        low = np.minimum(node_a, node_b)
        high = np.maximum(node_a, node_b)
        keys = low * self.num_nodes + high
        position = np.searchsorted(self._sorted_keys, keys)
        position = np.minimum(position, len(self._sorted_keys) - 1)
        found = len(self._sorted_keys) > 0
        if not found:
            return np.full(keys.shape, -1, dtype=np.int64)
        hit = self._sorted_keys[position] == keys
        return np.where(hit, self._sorted_index[position], -1)

    def _directed_order(self):
        """Directed candidate edges (both ways of every pair) sorted by (source, target pose, weight), once."""
        if getattr(self, "_directed", None) is None:
            source = np.concatenate([self.a, self.b])
            target = np.concatenate([self.b, self.a])
            weight = np.concatenate([self.w, self.w])
            pair = np.concatenate([np.arange(len(self.a)), np.arange(len(self.a))])
            self._directed = directed_order(source, target, weight, pair, self.node_pose[target])
        return self._directed

    def lifted_graph(self, active_node) -> scipy.sparse.csr_matrix:
        """The directed nearest-candidate graph over active nodes, without forbidden pairs (L,L).

        From each node, for each neighbouring pose, the edge to that pose's nearest usable candidate.
        """
        source, target, weight, pair, group = self._directed_order()
        usable = ~self.forbidden[pair] & active_node[source] & active_node[target]
        chosen = first_usable_of_groups(usable, group)
        return lifted_csr(source[chosen], target[chosen], weight[chosen], self.num_nodes)


def _evaluate_run(
    pairs: CandidatePairs,
    lifted_dist,
    root_pose,
    root_node,
    root_config,
    lower,
    upper,
    params: PlannerParams,
    num_active_poses,
    roadmap_pairs=None,
) -> _RunResult:
    """Turns one root's lifted wavefront into a concrete map and its objective J (see module doc, step 3)."""
    num_poses = pairs.num_poses
    c_max = params.c_max
    node_pose = pairs.node_pose
    # Per pose, the candidate with the least lifted path cost.
    reached = np.flatnonzero(lifted_dist < c_max)
    order = np.lexsort((lifted_dist[reached], node_pose[reached]))
    reached = reached[order]
    first = np.ones(len(reached), dtype=bool)
    first[1:] = node_pose[reached[1:]] != node_pose[reached[:-1]]
    chosen_nodes = reached[first]
    chosen_nodes = chosen_nodes[node_pose[chosen_nodes] != root_pose]
    chosen_nodes = np.concatenate([[root_node], chosen_nodes])
    is_chosen = np.zeros(pairs.num_nodes, dtype=bool)
    is_chosen[chosen_nodes] = True
    selected = np.flatnonzero(is_chosen[pairs.a] & is_chosen[pairs.b] & ~pairs.forbidden)
    pose_a = node_pose[pairs.a[selected]]
    pose_b = node_pose[pairs.b[selected]]
    chosen_of_pose = np.full(num_poses, -1, dtype=np.int64)
    chosen_of_pose[node_pose[chosen_nodes]] = chosen_nodes

    # Spanning tree of the chosen candidates, to pick concrete 2pi-equivalents.
    weight = np.maximum(pairs.w[selected], _MIN_WEIGHT)
    tree_graph = scipy.sparse.csr_matrix((weight, (pose_a, pose_b)), shape=(num_poses, num_poses))
    tree_dist, predecessor = dijkstra(tree_graph, directed=False, indices=root_pose, return_predecessors=True)
    in_tree = np.flatnonzero(np.isfinite(tree_dist))
    config = np.full((num_poses, 6), np.nan)
    candidate = pairs.node_config[chosen_of_pose[in_tree]]
    parent = predecessor[in_tree]
    is_root = in_tree == root_pose
    parent[is_root] = root_pose
    position_in_tree = np.full(num_poses, -1, dtype=np.int64)
    position_in_tree[in_tree] = np.arange(len(in_tree))
    ancestor = position_in_tree[parent]
    parent_candidate = candidate[ancestor]
    # 2pi offset each tree edge adds; path sums by pointer jumping (log2(depth) array steps).
    accumulated = wrapped_difference(parent_candidate, candidate) - (candidate - parent_candidate)
    accumulated[is_root] = 0.0
    root_index = position_in_tree[root_pose]
    while np.any(ancestor != root_index):
        accumulated = accumulated + accumulated[ancestor]
        ancestor = ancestor[ancestor]
    root_offset = root_config - pairs.node_config[root_node]
    stored = candidate + root_offset + accumulated
    stored = nearest_equivalent(stored, stored, lower, upper)
    stored[is_root] = root_config
    config[in_tree] = stored

    # Kept edges: stored configurations within epsilon (and not known to collide, excluded above).
    length = np.abs(config[pose_a] - config[pose_b]).max(axis=1)
    kept = length < params.epsilon  # NaN (off-tree) compares False
    kept_graph = scipy.sparse.csr_matrix(
        (np.maximum(length[kept], _MIN_WEIGHT), (pose_a[kept], pose_b[kept])), shape=(num_poses, num_poses)
    )
    path_cost, predecessor = dijkstra(
        kept_graph, directed=False, indices=root_pose, limit=c_max, return_predecessors=True
    )
    mapped = np.flatnonzero(path_cost < c_max)
    is_mapped = np.zeros(num_poses, dtype=bool)
    is_mapped[mapped] = True
    edge_selection = kept & is_mapped[pose_a] & is_mapped[pose_b]
    if roadmap_pairs is not None:
        # Store the shortest-path tree (it realises every path cost, so J is exact once it is verified)
        # plus the kept pairs the roadmap asks for.
        child = mapped[mapped != root_pose]
        parent = predecessor[child]
        tree_keys = np.minimum(child, parent) * num_poses + np.maximum(child, parent)
        pair_keys = np.minimum(pose_a, pose_b) * num_poses + np.maximum(pose_a, pose_b)
        is_tree = np.isin(pair_keys, tree_keys)
        edge_selection &= is_tree | roadmap_pairs[selected]
    J = float(path_cost[mapped].sum() + c_max * (num_active_poses - len(mapped)))
    return _RunResult(
        J=J,
        root_pose=int(root_pose),
        root_node=int(root_node),
        mapped=mapped,
        configs=config[mapped],
        nodes=chosen_of_pose[mapped],
        path_cost=path_cost[mapped],
        pair_index=selected[edge_selection],
    )


class LocalWavefronts:
    """The planner's runs scored in this process, the stored edges checked through a callable (serial build).

    The planner talks to its runs through this interface (`begin_subspace`, `score`, `result`,
    `check_edges`, `pairs`); `glfd_drake.gha.wavefront_chunks.ChunkedWavefronts` implements it with the
    runs and their edge checks on a cluster's workers.

    Args:
        pairs: CandidatePairs.
        lower, upper: (6,) joint limits.
        params: PlannerParams.
        roadmap_pairs: optional (P,) bool, the kept pairs stored besides the shortest-path tree.
        check_edges: callable (q_a (M,6), q_b (M,6)) -> (M,) bool (see `plan_subspaces`).
    """

    def __init__(self, pairs: CandidatePairs, lower, upper, params: PlannerParams, roadmap_pairs, check_edges):
        self.pairs = pairs
        self.lower, self.upper, self.params = lower, upper, params
        self.roadmap_pairs = roadmap_pairs
        self._check_edges = check_edges
        self._graph_key = None
        self._graph = None

    def begin_subspace(self, subspace_id, active_node, num_active) -> None:
        """A new subspace is planned on the nodes `active_node` ((L,) bool) of `num_active` poses."""
        self._subspace_id, self._active_node, self._num_active = subspace_id, active_node, num_active

    def score(self, roots, run_indices, knowledge) -> list:
        """[(J, handle)] of the runs from `roots` ((root pose, root node, root config) each), scored with the
        current collision knowledge (`knowledge` counts the verifications that forbade pairs)."""
        key = (self._subspace_id, knowledge)
        if self._graph_key != key:
            self._graph = self.pairs.lifted_graph(self._active_node)
            self._graph_key = key
        lifted = np.atleast_2d(
            dijkstra(self._graph, directed=True, indices=[root[1] for root in roots], limit=self.params.c_max)
        )
        scored = []
        for row, (root_pose, root_node, root_config) in enumerate(roots):
            result = _evaluate_run(
                self.pairs,
                lifted[row],
                root_pose,
                root_node,
                root_config,
                self.lower,
                self.upper,
                self.params,
                self._num_active,
                self.roadmap_pairs,
            )
            scored.append((result.J, result))
        return scored

    def result(self, handle) -> _RunResult:
        return handle

    def pair_poses(self, result: _RunResult):
        """(pose_a, pose_b) of the run's stored pairs."""
        index = result.pair_index
        return self.pairs.node_pose[self.pairs.a[index]], self.pairs.node_pose[self.pairs.b[index]]

    def check_edges(self, result: _RunResult, unchecked) -> np.ndarray:
        """(U,) True where the motion of candidate pair `unchecked[u]`, between the configurations `result`
        stores for its poses, is collision-free."""
        pairs = self.pairs
        q_of_pose = np.full((pairs.num_poses, 6), np.nan)
        q_of_pose[result.mapped] = result.configs
        q_a = q_of_pose[pairs.node_pose[pairs.a[unchecked]]]
        q_b = q_of_pose[pairs.node_pose[pairs.b[unchecked]]]
        return np.asarray(self._check_edges(q_a, q_b), dtype=bool).reshape(-1)


def plan_subspaces(
    node_pose,
    node_config,
    neighbors,
    lower,
    upper,
    params: PlannerParams,
    check_edges,
    progress=None,
    on_runs=None,
    roadmap_pose_pairs=None,
    wavefronts=None,
) -> PlannerResult:
    """Plans up to `max_subspaces` epsilon-GHA subspaces and picks R* (see the module doc).

    Args:
        node_pose: (L,) pose index of each candidate configuration, sorted ascending.
        node_config: (L,6) candidate configurations (collision-free, inside the limits modulo 2pi).
        neighbors: (N,N) symmetric CSR pose adjacency (unused, may be None, when `wavefronts` is given).
        lower, upper: (6,) joint limits.
        params: PlannerParams.
        check_edges: callable (q_a (M,6), q_b (M,6)) -> (M,) bool, True where the straight joint motion is
            collision-free; called once per batch of not yet checked edges (unused with `wavefronts`).
        progress: optional callable(str) for one-line status messages.
        on_runs: optional callable(int), told how many wavefront runs were just evaluated.
        roadmap_pose_pairs: optional callable (pose_a (P,), pose_b (P,)) -> (P,) bool choosing which kept
            pairs besides the shortest-path tree are verified and stored as roadmap edges. None stores
            (and so collision-checks) every kept pair, as the reference does.
        wavefronts: optional object that computes the candidate pairs, scores the runs and checks their
            edges elsewhere (`wavefront_chunks.ChunkedWavefronts`, on a cluster's workers); None scores
            them in this process (`LocalWavefronts`). The result is the same either way.

    Returns:
        PlannerResult.
    """
    start_time = time.perf_counter()
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    node_pose = np.asarray(node_pose, dtype=np.int64)
    if len(node_pose) and np.any(np.diff(node_pose) < 0):
        raise ValueError("node_pose must be sorted")
    if wavefronts is None:
        pairs = CandidatePairs(node_pose, node_config, neighbors, params.epsilon)
        roadmap_pairs = None
        if roadmap_pose_pairs is not None:
            roadmap_pairs = np.asarray(roadmap_pose_pairs(node_pose[pairs.a], node_pose[pairs.b]), dtype=bool)
        wavefronts = LocalWavefronts(pairs, lower, upper, params, roadmap_pairs, check_edges)
    pairs = wavefronts.pairs
    num_poses = pairs.num_poses
    pairs_time = time.perf_counter() - start_time
    rng = np.random.default_rng(params.seed)

    configs = np.full((num_poses, 6), np.nan)
    chosen_node = np.full(num_poses, -1, dtype=np.int64)
    subspace = np.full(num_poses, -1, dtype=np.int64)
    path_cost = np.full(num_poses, np.inf)
    edge_pairs, edge_poses = [], []
    sizes, costs, roots = [], [], []
    has_candidate = np.zeros(num_poses, dtype=bool)
    has_candidate[node_pose] = True
    stats = dict(
        num_candidate_pairs=len(pairs),
        num_pose_pairs=pairs.num_pose_pairs,
        num_runs=0,
        num_rounds=0,
        num_edge_checks=0,
        num_colliding_edges=0,
        wavefront_seconds=0.0,
        edge_check_seconds=0.0,
        candidate_pair_seconds=pairs_time,
    )
    mean_config = None
    for subspace_id in range(params.max_subspaces):
        open_poses = np.flatnonzero(has_candidate & (subspace < 0))
        if len(open_poses) == 0:
            break
        root_poses = rng.choice(open_poses, size=min(params.num_roots, len(open_poses)), replace=False)
        run_roots = []  # (root pose, root node, root config)
        for root_pose in root_poses:
            for node in range(pairs.pose_offsets[root_pose], pairs.pose_offsets[root_pose + 1]):
                q = node_config[node]
                if mean_config is not None:
                    q = nearest_equivalent(q, mean_config, lower, upper)
                    if not np.linalg.norm(q - mean_config) <= params.zeta:
                        continue
                run_roots.append((int(root_pose), int(node), np.asarray(q, dtype=float)))
        if not run_roots:
            continue
        wavefronts.begin_subspace(subspace_id, subspace[node_pose] < 0, len(open_poses))
        # Lazy evaluation: every run is scored once without collision knowledge; then the best run is
        # verified; when its edges reveal collisions, the forbidden pairs make every score stale, and a
        # stale run is re-scored only when it comes out best again. The accepted run is current (its J
        # exact, all its stored edges checked) and no other run's latest score beats it.
        knowledge = 0  # bumped whenever pairs become forbidden
        scored_with = []
        scores, handles = [], []
        while True:
            stale = [k for k in range(len(run_roots)) if k >= len(scores) or scored_with[k] != knowledge]
            if not scores:
                stale_batch = stale
            else:
                best = min(range(len(scores)), key=lambda k: (scores[k], k))
                stale_batch = [best] if best in stale else []
            if stale_batch:
                stats["num_rounds"] += 1
                wave_start = time.perf_counter()
                scored = wavefronts.score([run_roots[k] for k in stale_batch], stale_batch, knowledge)
                for k, (J, handle) in zip(stale_batch, scored):
                    if k < len(scores):
                        scores[k], handles[k], scored_with[k] = J, handle, knowledge
                    else:
                        scores.append(J)
                        handles.append(handle)
                        scored_with.append(knowledge)
                stats["num_runs"] += len(stale_batch)
                if on_runs is not None:
                    on_runs(len(stale_batch))
                stats["wavefront_seconds"] += time.perf_counter() - wave_start
                continue
            result = wavefronts.result(handles[best])
            unchecked = result.pair_index[~pairs.checked[result.pair_index]]
            if len(unchecked) == 0:
                break
            check_start = time.perf_counter()
            free = wavefronts.check_edges(result, unchecked)
            pairs.checked[unchecked] = True
            pairs.free[unchecked] = free
            stats["num_edge_checks"] += len(unchecked)
            stats["num_colliding_edges"] += int((~free).sum())
            stats["edge_check_seconds"] += time.perf_counter() - check_start
            if progress is not None:
                progress(f"subspace {subspace_id}: checked {len(unchecked)} edges, {int((~free).sum())} collide")
            if free.all():
                break
            knowledge += 1
        configs[result.mapped] = result.configs
        chosen_node[result.mapped] = result.nodes
        subspace[result.mapped] = subspace_id
        path_cost[result.mapped] = result.path_cost
        edge_pairs.append(result.pair_index)
        edge_poses.append(wavefronts.pair_poses(result))
        sizes.append(len(result.mapped))
        costs.append(result.J)
        roots.append((result.root_pose, result.root_node))
        if mean_config is None:
            mean_config = result.configs.mean(axis=0)
        if progress is not None:
            progress(f"subspace {subspace_id}: {len(result.mapped)} poses, J = {result.J:.1f}")
    # Subspace ids are the iteration numbers of accepted maps; renumber densely.
    used = sorted(set(subspace[subspace >= 0].tolist()))
    renumber = np.full(max(used) + 1 if used else 1, -1, dtype=np.int64)
    renumber[used] = np.arange(len(used))
    subspace = np.where(subspace >= 0, renumber[np.maximum(subspace, 0)], -1)
    pair_index = np.concatenate(edge_pairs) if edge_pairs else np.zeros(0, dtype=np.int64)
    empty = np.zeros(0, dtype=np.int64)
    edges = np.stack(
        [
            np.concatenate([poses[0] for poses in edge_poses]) if edge_poses else empty,
            np.concatenate([poses[1] for poses in edge_poses]) if edge_poses else empty,
        ],
        axis=1,
    )
    edges.sort(axis=1)  # in place: a million-pose map has millions of edges
    order = np.lexsort((edges[:, 1], edges[:, 0])) if len(edges) else np.zeros(0, dtype=np.int64)
    edges = edges[order] if len(edges) else edges.reshape(0, 2)
    region_id = int(np.argmax(sizes)) if sizes else -1
    stats["total_seconds"] = time.perf_counter() - start_time
    return PlannerResult(
        configs=configs,
        node=chosen_node,
        subspace=subspace,
        path_cost=path_cost,
        edges=edges.astype(np.int64, copy=False),
        subspace_sizes=sizes,
        subspace_costs=costs,
        roots=roots,
        region_id=region_id,
        stats=stats,
        edge_pairs=pair_index[order].astype(np.int64),
    )
