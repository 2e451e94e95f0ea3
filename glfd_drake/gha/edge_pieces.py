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
    if np.all(np.diff(kept) > 0):
        return _kept_pieces_in_order(edge_pieces, kept, replaced, certificates)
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


def _kept_pieces_in_order(edge_pieces, kept, replaced, certificates: SegmentCertificates):
    """`kept_pieces` for `kept` in increasing order (an update's case): a mask over the old breaks and one
    insertion of the few replaced edges' breaks, no index array over all breaks."""
    offsets, breaks = edge_pieces
    counts = np.diff(offsets)
    copied = np.zeros(len(counts), dtype=bool)
    copied[kept] = True
    copied[replaced] = False
    result = breaks[np.repeat(copied, counts)]
    kept_counts = counts[kept]
    if len(replaced):
        new_counts = np.diff(certificates.leaf_offsets)
        # Where each replaced edge's breaks go in the copied ones: after every copied break of the edges
        # before it (the replaced edge copies none itself).
        copied_before = np.cumsum(np.where(copied, counts, 0))[replaced]
        result = np.insert(result, np.repeat(copied_before, new_counts), certificates.leaf_breaks)
        kept_counts[np.searchsorted(kept, replaced)] = new_counts
    result_offsets = np.zeros(len(kept) + 1, dtype=np.int64)
    np.cumsum(kept_counts, out=result_offsets[1:])
    return result_offsets, result
