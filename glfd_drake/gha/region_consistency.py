"""R* that means what it says: neighbouring poses of a subspace are one short certified motion apart.

The planner grows each subspace as a tree of wavefront paths, so two poses of one subspace that are
neighbours in the task space can sit on different IK branches where two branches meet (a *seam*): their
mapped configurations are far apart (1-2 rad and more), or the straight motion between them collides,
although both are green. With the map parameter ``region_guarantee: neighbours`` (the default) the map
promises, for every subspace and so for R*:

    every two poses of the subspace that are neighbours in the task space's neighbour graph have mapped
    configurations within epsilon (L-infinity, on the stored configurations, ``< epsilon`` as the
    planner's edges) and are joined by a stored edge: a certified collision-free straight joint motion.

`enforce_region_guarantee` makes a planned map satisfy it: the cheap epsilon test first over every
neighbour pair inside a subspace, then the within-epsilon pairs that are not stored edges yet are
certified in batches (they become stored edges, with their certified pieces, so the guarantee is
checkable from the file and object updates keep it); the pairs that fail either test are the seams. A
deterministic greedy vertex cover of the seam graph (`seam_cover`) picks the poses to give up, and each
subspace then keeps its largest connected component of what remains (`remove_seams`): the removed poses
leave their subspace and become class 3 (large configuration change), R* is the largest subspace. No
seam can survive: a pair inside what is left was a pair before, and every pair that was not a seam is
a stored edge. Object updates (`object_updates.update_for_object`) call `remove_seams` with the pairs
whose edge the object took away.

``region_guarantee: tree`` keeps the planner's (the reference's) semantics: only the paths are promised.
"""

from __future__ import annotations

import heapq
import time
from types import SimpleNamespace

import numpy as np
import scipy.sparse
from scipy.sparse.csgraph import connected_components

from glfd_drake.taskspace import TaskSpace

#: Pairs certified per batch of the motion checker (its leaves and boxes grow with the batch).
CERTIFY_BATCH = 20_000


def guarantees_neighbours(map_params) -> bool:
    """Whether map parameters (a dict, e.g. a map's ``metadata["map_params"]``) ask for the neighbour
    guarantee; maps built before the parameter existed have the planner's semantics."""
    return (map_params or {}).get("region_guarantee", "tree") == "neighbours"


def neighbor_graph_of_metadata(metadata) -> scipy.sparse.csr_matrix:
    """The task space's neighbour graph a map was built on, from its metadata (task space and map params)."""
    params = metadata["map_params"]
    return TaskSpace.from_params(SimpleNamespace(**metadata["task_space"]), params["ball_radius"], params).neighbors


def subspace_neighbour_pairs(neighbors, subspace) -> np.ndarray:
    """(K,2) pose pairs (i < j, sorted) that are neighbours and lie in the same subspace (>= 0)."""
    upper = scipy.sparse.triu(neighbors, k=1, format="coo")
    a, b = upper.row.astype(np.int64), upper.col.astype(np.int64)
    same = (subspace[a] >= 0) & (subspace[a] == subspace[b])
    pairs = np.stack([a[same], b[same]], axis=1)
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]


def pair_keys(pairs, num_poses) -> np.ndarray:
    """One int64 key per pose pair (i < j): i * N + j."""
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    return pairs[:, 0] * num_poses + pairs[:, 1]


def seam_cover(seams, num_poses) -> np.ndarray:
    """The poses a deterministic greedy vertex cover of the seam graph takes (sorted).

    Repeatedly the pose on most uncovered seams (ties: the lowest index) is taken: every seam then has a
    taken end. Greedy, so at most ln(degree) + 1 times the smallest cover; seams are few and local.
    """
    seams = np.asarray(seams, dtype=np.int64).reshape(-1, 2)
    if len(seams) == 0:
        return np.zeros(0, dtype=np.int64)
    incidence = scipy.sparse.csr_matrix(
        (np.ones(2 * len(seams)), (seams.T.reshape(-1), np.tile(np.arange(len(seams)), 2))),
        shape=(num_poses, len(seams)),
    )
    degree = np.bincount(seams.reshape(-1), minlength=num_poses)
    covered = np.zeros(len(seams), dtype=bool)
    heap = [(-int(degree[v]), int(v)) for v in np.flatnonzero(degree)]
    heapq.heapify(heap)
    taken = []
    while heap:
        negative_degree, pose = heapq.heappop(heap)
        if -negative_degree != degree[pose]:
            if degree[pose] > 0:
                heapq.heappush(heap, (-int(degree[pose]), pose))
            continue
        if degree[pose] == 0:
            continue
        taken.append(pose)
        seam_ids = incidence.indices[incidence.indptr[pose] : incidence.indptr[pose + 1]]
        seam_ids = seam_ids[~covered[seam_ids]]
        covered[seam_ids] = True
        others = seams[seam_ids].reshape(-1)
        others = others[others != pose]
        np.subtract.at(degree, others, 1)
        degree[pose] = 0
        for other in np.unique(others):
            if degree[other] > 0:
                heapq.heappush(heap, (-int(degree[other]), int(other)))
    return np.sort(np.array(taken, dtype=np.int64))


def largest_components(subspace, edges) -> np.ndarray:
    """`subspace` with every subspace cut to its largest connected component over `edges` (ties: the
    component with the lowest label); the poses cut off get -1."""
    subspace = np.array(subspace, dtype=np.int64)
    N = len(subspace)
    edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    graph = scipy.sparse.coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(N, N))
    _, component = connected_components(graph, directed=False)
    for subspace_id in np.unique(subspace[subspace >= 0]):
        members = np.flatnonzero(subspace == subspace_id)
        labels, counts = np.unique(component[members], return_counts=True)
        subspace[members[component[members] != labels[np.argmax(counts)]]] = -1
    return subspace


def remove_seams(subspace, edges, seams) -> np.ndarray:
    """The subspaces once the seams are gone: the seam cover leaves, then each subspace keeps its largest
    connected component over the stored edges between poses that stay (-1 for every pose that left)."""
    subspace = np.array(subspace, dtype=np.int64)
    subspace[seam_cover(seams, len(subspace))] = -1
    edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    inside = (subspace[edges[:, 0]] >= 0) & (subspace[edges[:, 0]] == subspace[edges[:, 1]])
    return largest_components(subspace, edges[inside])


def missing_pair_seams(neighbors, subspace, edges) -> np.ndarray:
    """(S,2) the neighbour pairs inside a subspace that are not stored edges: under the guarantee, the
    pairs whose edge an update took away (its motion collides, or it was not certified)."""
    pairs = subspace_neighbour_pairs(neighbors, subspace)
    N = len(subspace)
    return pairs[~np.isin(pair_keys(pairs, N), pair_keys(edges, N))]


def enforce_region_guarantee(configs, subspace, edges, edge_pieces, neighbors, epsilon, certify):
    """Makes planned subspaces satisfy the neighbour guarantee (see the module doc).

    Args:
        configs: (N,6) stored configurations (NaN where unmapped).
        subspace: (N,) subspace ids (-1 unmapped).
        edges: (E,2) stored edges (i < j, sorted), each certified free.
        edge_pieces: (offsets (E+1,), breaks (K,)) of `edges`, or None (sampled edge checks).
        neighbors: (N,N) the task space's neighbour graph.
        epsilon: the map's epsilon (rad).
        certify: callable(q_a (B,6), q_b (B,6)) -> (free (B,) bool, offsets (B+1,) or None, breaks or None),
            the map's certified motion check (ends known free).

    Returns:
        SimpleNamespace(subspace, configs, edges, edge_pieces, seams (S,2), removed (R,) poses that left
        their subspace, statistics dict).
    """
    start = time.perf_counter()
    N = len(subspace)
    pairs = subspace_neighbour_pairs(neighbors, subspace)
    stored = np.isin(pair_keys(pairs, N), pair_keys(edges, N))
    others = pairs[~stored]
    length = np.abs(configs[others[:, 0]] - configs[others[:, 1]]).max(axis=1)
    close = length < epsilon
    to_certify = others[close]
    free = np.zeros(len(to_certify), dtype=bool)
    piece_lists = []
    for begin in range(0, len(to_certify), CERTIFY_BATCH):
        batch = to_certify[begin : begin + CERTIFY_BATCH]
        batch_free, offsets, breaks = certify(configs[batch[:, 0]], configs[batch[:, 1]])
        free[begin : begin + len(batch)] = batch_free
        if offsets is not None:
            piece_lists.extend(breaks[offsets[m] : offsets[m + 1]] for m in np.flatnonzero(batch_free))
    seams = np.concatenate([others[~close], to_certify[~free]])
    seams = seams[np.lexsort((seams[:, 1], seams[:, 0]))] if len(seams) else np.zeros((0, 2), dtype=np.int64)
    new_edges = to_certify[free]
    all_edges = np.concatenate([edges.reshape(-1, 2), new_edges])
    order = np.argsort(pair_keys(all_edges, N), kind="stable")
    all_pieces = None
    if edge_pieces is not None:
        old_offsets, old_breaks = edge_pieces
        lists = [old_breaks[old_offsets[e] : old_offsets[e + 1]] for e in range(len(edges))] + piece_lists
        all_pieces = [lists[k] for k in order]
    all_edges = all_edges[order]
    new_subspace = remove_seams(subspace, all_edges, seams)
    inside = new_subspace >= 0
    keep = inside[all_edges[:, 0]] & inside[all_edges[:, 1]]
    pieces = None
    if all_pieces is not None:
        kept_lists = [b for b, k in zip(all_pieces, keep) if k]
        counts = np.array([len(b) for b in kept_lists], dtype=np.int64)
        pieces = (
            np.concatenate([[0], np.cumsum(counts)]).astype(np.int64),
            np.concatenate(kept_lists) if kept_lists else np.zeros(0),
        )
    removed = np.flatnonzero((subspace >= 0) & ~inside)
    new_configs = np.array(configs)
    new_configs[removed] = np.nan
    statistics = dict(
        num_neighbour_pairs=int(len(pairs)),
        num_pairs_beyond_epsilon=int((~close).sum()),
        num_pairs_certified=int(len(to_certify)),
        num_pairs_colliding=int((~free).sum()),
        num_seams=int(len(seams)),
        num_edges_added=int(keep[np.isin(order, np.arange(len(edges), len(all_edges)))].sum()),
        num_poses_removed=int(len(removed)),
        seconds=time.perf_counter() - start,
    )
    return SimpleNamespace(
        subspace=new_subspace,
        configs=new_configs,
        edges=all_edges[keep],
        edge_pieces=pieces,
        seams=seams,
        removed=removed,
        statistics=statistics,
    )


def keep_guarantee_after_update(gha_map, subspace, kept_edges) -> np.ndarray:
    """The subspaces of an object update once its seams are gone (`object_updates` calls it after each
    subspace kept its largest component; a no-op for maps without the neighbour guarantee).

    Before the object every neighbour pair inside a subspace was a stored edge, so the pairs inside a
    subspace that are no longer stored edges are exactly those whose motion the object blocks (or, with
    the conservative edge policy, that it could not clear): they are the seams, removed as at the build
    (`remove_seams`). A full re-check -- every edge certified with the object, components, seams, cover --
    ends with the same subspaces, because the update decided every such edge.

    Args:
        gha_map: the GhaMap being updated (its metadata gives the neighbour graph, cached on it).
        subspace: (N,) subspace ids after the update's component step.
        kept_edges: (E,2) the stored edges the update keeps.
    """
    if not guarantees_neighbours(gha_map.metadata.get("map_params")):
        return subspace
    cached = getattr(gha_map, "_neighbor_graph", None)
    if cached is None:
        cached = neighbor_graph_of_metadata(gha_map.metadata)
        gha_map._neighbor_graph = cached
    seams = missing_pair_seams(cached, subspace, kept_edges)
    return remove_seams(subspace, kept_edges, seams)


def decides_every_edge(gha_map, edge_policy) -> bool:
    """Whether an object update must certify every uncertain edge, not only those joining components:
    under the neighbour guarantee an undecided edge inside a subspace would count as a seam, so the exact
    ("bridging") policy decides them all."""
    return edge_policy == "bridging" and guarantees_neighbours(gha_map.metadata.get("map_params"))
