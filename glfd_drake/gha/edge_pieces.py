"""The certified pieces of a map's stored edges, as arrays: select them, replace some, hand them to a check.

A certified edge check (`glfd_drake.collision.CertifiedMotionChecker.segments_free`) ends with a partition
0 = t_0 < t_1 < ... < t_n = 1 of the edge's motion into pieces, each certified free on every checked pair.
A map keeps them per stored edge as `(offsets (E+1,), breaks (K,))`: edge e's fractions are
breaks[offsets[e]:offsets[e + 1]] (the map file's `edge_piece_offsets` / `edge_piece_breaks`). Object
updates clear most edges with them and start the check of the others from them.
"""

from __future__ import annotations

import numpy as np

from glfd_drake.collision.certified_motion import SegmentCertificates


def piece_counts(edge_pieces) -> np.ndarray:
    """(E,) number of fractions (pieces + 1) of each edge."""
    return np.diff(edge_pieces[0])


def select_pieces(edge_pieces, edges) -> tuple[np.ndarray, np.ndarray]:
    """The pieces of the edges `edges` (indices or a bool mask), in that order."""
    offsets, breaks = edge_pieces
    edges = np.flatnonzero(edges) if np.asarray(edges).dtype == bool else np.asarray(edges, dtype=np.int64)
    counts = np.diff(offsets)[edges]
    new_offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    starts = np.repeat(offsets[edges], counts)
    within = np.arange(new_offsets[-1]) - np.repeat(new_offsets[:-1], counts)
    return new_offsets, breaks[starts + within]


def as_certificates(edge_pieces, edges) -> SegmentCertificates:
    """The pieces of `edges` as the `SegmentCertificates` of free motions (a check's `start_leaves`)."""
    offsets, breaks = select_pieces(edge_pieces, edges)
    count = len(offsets) - 1
    return SegmentCertificates(
        free=np.ones(count, dtype=bool),
        unresolved=np.zeros(count, dtype=bool),
        collision_fraction=np.full(count, np.nan),
        leaf_offsets=offsets,
        leaf_breaks=breaks,
    )


def kept_pieces(edge_pieces, kept, replaced, certificates: SegmentCertificates) -> tuple[np.ndarray, np.ndarray]:
    """The pieces of the edges `kept` (indices, in order), those of edges `replaced` (a subset of `kept`)
    taken from `certificates` (one row per edge of `replaced`, in its order) -- one pass over the breaks."""
    offsets, breaks = edge_pieces
    kept = np.asarray(kept, dtype=np.int64)
    replaced = np.asarray(replaced, dtype=np.int64)
    counts = np.diff(offsets)[kept]
    position_of = np.searchsorted(kept, replaced) if len(replaced) else np.zeros(0, dtype=np.int64)
    if not np.all(np.diff(kept) > 0):
        position_of = np.array([int(np.flatnonzero(kept == edge)[0]) for edge in replaced], dtype=np.int64)
    new_counts = np.diff(certificates.leaf_offsets) if len(replaced) else np.zeros(0, dtype=np.int64)
    counts[position_of] = new_counts
    result_offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    # Where every output break comes from: the edge's old breaks, or the certificates' for replaced edges.
    source = np.repeat(offsets[kept], counts) + (np.arange(result_offsets[-1]) - np.repeat(result_offsets[:-1], counts))
    result = breaks[np.minimum(source, len(breaks) - 1)] if len(breaks) else np.zeros(result_offsets[-1])
    if len(replaced):
        positions = np.repeat(result_offsets[position_of], new_counts) + (
            np.arange(certificates.leaf_offsets[-1]) - np.repeat(certificates.leaf_offsets[:-1], new_counts)
        )
        result[positions] = certificates.leaf_breaks
    return result_offsets, result
