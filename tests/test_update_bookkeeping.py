"""The bookkeeping object updates do incrementally, against recomputing it from scratch: components merged
over the component graph (bridging rounds) and the pieces of the kept edges (one mask and one insertion)."""

import numpy as np
import scipy.sparse
from scipy.sparse.csgraph import connected_components

from glfd_drake.collision.certified_motion import SegmentCertificates
from glfd_drake.gha.edge_pieces import kept_pieces
from glfd_drake.gha.object_updates import _merged_components


def components_from_scratch(num_nodes, edges):
    graph = scipy.sparse.coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(num_nodes, num_nodes))
    return connected_components(graph, directed=False)[1]


def test_merging_components_gives_the_labels_of_a_recount_with_the_new_edges():
    rng = np.random.default_rng(7)
    merged_any = 0
    for _ in range(300):
        N = int(rng.integers(2, 200))
        edges = rng.integers(0, N, (int(rng.integers(0, N)), 2))
        joining = rng.integers(0, N, (int(rng.integers(0, 6)), 2))
        before = components_from_scratch(N, edges)
        merged = _merged_components(before, joining)
        np.testing.assert_array_equal(merged, components_from_scratch(N, np.concatenate([edges, joining])))
        merged_any += merged.max() < before.max()
    assert merged_any > 100  # most cases joined components (not only relabelled nothing)


def test_kept_pieces_in_order_equal_the_pieces_edge_by_edge():
    rng = np.random.default_rng(3)
    for _ in range(300):
        E = int(rng.integers(1, 40))
        counts = rng.integers(2, 7, E)
        offsets = np.concatenate([[0], np.cumsum(counts)])
        breaks = rng.random(offsets[-1])
        kept = np.flatnonzero(rng.random(E) < 0.7)
        replaced = kept[rng.random(len(kept)) < 0.3]
        new_lists = [np.sort(rng.random(int(c))) for c in rng.integers(2, 9, len(replaced))]
        new_offsets = np.concatenate([[0], np.cumsum([len(b) for b in new_lists])]).astype(np.int64)
        certificates = SegmentCertificates(
            free=np.ones(len(replaced), dtype=bool),
            unresolved=np.zeros(len(replaced), dtype=bool),
            collision_fraction=np.full(len(replaced), np.nan),
            leaf_offsets=new_offsets,
            leaf_breaks=np.concatenate(new_lists) if new_lists else np.zeros(0),
        )
        result_offsets, result_breaks = kept_pieces((offsets, breaks), kept, replaced, certificates)
        expected = [
            new_lists[list(replaced).index(e)] if e in replaced else breaks[offsets[e] : offsets[e + 1]] for e in kept
        ]
        np.testing.assert_array_equal(np.diff(result_offsets), [len(b) for b in expected])
        np.testing.assert_array_equal(result_breaks, np.concatenate(expected) if expected else np.zeros(0))
