"""Certified collision checks of straight joint motions: free means free at every configuration, not at samples.

`CertifiedMotionChecker.segments_free(Q_a, Q_b)` is adaptive dynamic collision checking (Schwarzer, Saha
and Latombe, IEEE T-RO 2005) over every pair the checker checks (`CollisionGeometryModel`): a segment
a -> b is free when, for every pair, one of

    clearance(a) + clearance(b) > D(a, b) + CERTIFICATE_MARGIN,
    slab(a) + slab(b) > D_slab(a, b) + CERTIFICATE_MARGIN

holds, where the clearances and slab gaps are sound lower bounds (`ClearanceBounds`: bounding balls,
then boxes and capsules, then Drake's exact distance) and D, D_slab the pair's motion bounds
(`MotionBounds`). Along the segment the pair's clearance (or gap) then stays above half the excess, > 0.
Otherwise the segment is cut at its midpoint, the midpoint is checked (a colliding midpoint makes the
motion colliding), and the halves are checked the same way, breadth-first over all motions of a batch at
once. A piece shorter than `resolution` (L-infinity, rad) that still fails makes the motion colliding:
the conservative answer for a motion that passes closer than about resolution x (the radii) to contact,
counted in `statistics["num_unresolved"]`. Pieces whose largest motion bound exceeds `max_piece_motion`
are cut whatever their clearances, which keeps the pieces a map stores short (`glfd_drake.gha`).

Which bound a decision uses is a function of the configuration and the pair alone, never of the order in
which segments were examined: the ball bound where it certifies, else the boxes and slab gap, else the
capsules too, and Drake's exact distance only where those do not exceed the margin (they cannot tell the
pair from a contact; Drake then also decides whether the configuration collides, exactly as the checker
would). Each level is at least the one before, so a test that passes early passes on the final bounds
too, and a test that fails early is repeated with them: a segment passes or fails on the final bounds of
its ends (computed only where needed), so the whole check -- and the tree of pieces it
ends with -- is a function of the motion and the scene. `segments_free(..., keep_leaves=True)` returns
that tree's leaves (`SegmentCertificates`); a later check after an object was added can start from them
(`start_leaves`) and gets the answer a check from scratch gets.
"""

from __future__ import annotations

import contextlib
import dataclasses
import time

import numpy as np

from glfd_drake.collision.clearance import (
    CERTIFICATE_MARGIN,
    ClearanceBounds,
    ConfigurationPoses,
    DrakePairDistances,
)
from glfd_drake.collision.geometry_model import CollisionGeometryModel
from glfd_drake.collision.motion_bounds import MotionBounds, row_blocks

#: Pieces of a motion shorter than this (rad, L-infinity) are not cut again: still failing, it collides.
DEFAULT_RESOLUTION = 1e-4
#: Motions per breadth-first batch (bounds the memory of the per-node clearance arrays).
_BATCH = 2048
#: Configurations per block of `configs_free`'s bounds.
_CONFIG_BLOCK = 4096

_UNKNOWN, _FREE, _COLLIDING = 0, 1, 2


@dataclasses.dataclass
class SegmentCertificates:
    """The answer of `CertifiedMotionChecker.segments_free` for M motions.

    Attributes:
        free: (M,) bool, certified collision-free.
        unresolved: (M,) bool, called colliding only because a piece shorter than the resolution failed.
        collision_fraction: (M,) where along the motion a colliding configuration (or the unresolved
            piece) was found, NaN for free motions (the first one found, not necessarily the first along it).
        leaf_offsets: (M+1,) and leaf_breaks: (K,) -- for free motions (when asked for), the fractions
            0 = t_0 < t_1 < ... < t_n = 1 of the certified pieces of motion m are
            leaf_breaks[leaf_offsets[m]:leaf_offsets[m + 1]]; empty for colliding motions.
    """

    free: np.ndarray
    unresolved: np.ndarray
    collision_fraction: np.ndarray
    leaf_offsets: np.ndarray | None = None
    leaf_breaks: np.ndarray | None = None


def sorted_unique(values) -> np.ndarray:
    """np.unique of integers by a sort (numpy 2's hashed np.unique is several times slower on these)."""
    values = np.sort(values)
    if len(values) > 1:
        values = values[np.r_[True, values[1:] != values[:-1]]]
    return values


class _Nodes:
    """Configurations met by a breadth-first batch, with per-pair bounds and whether they are final.

    `clearance` holds the best distance bound so far (the ball screen until the entry is refined),
    `slab` the pair's slab gap (-inf until refined), `level` how far the entry got: 0 screened (balls),
    1 boxes and slab gap, 2 capsules too, 3 Drake's exact distance (for entries whose level-2 bounds do
    not exceed the margin). A decision looks at level 2 (or 3) at most, and raises an entry only as far as
    the decision needs, which does not change it: a test passing with lower levels passes with higher ones.
    """

    def __init__(self, num_pairs, capacity=4096):
        self.num_pairs = num_pairs
        self.size = 0
        self.q = np.empty((capacity, 6))
        self.frames = np.empty((capacity, 7, 4, 4))  # the DH frames, computed once per node
        self.clearance = np.empty((capacity, num_pairs))
        self.slab = np.empty((capacity, num_pairs))
        self.level = np.empty((capacity, num_pairs), dtype=np.int8)
        self.status = np.empty(capacity, dtype=np.int8)
        self.partial = np.zeros(capacity, dtype=bool)  # screened on some pairs only (incremental checks)

    def append(self, q, status, partial=False) -> slice:
        """Appends configurations q (count,6) with their status; returns their rows, whose `frames` and
        `clearance` the caller writes (in place: `CertifiedMotionChecker._add_nodes`)."""
        count = len(q)
        if self.size + count > len(self.q):
            # Grown to twice what is needed, copying only the rows in use (the rest is written on append).
            capacity = 2 * (self.size + count)
            for name in ("q", "frames", "clearance", "slab", "level", "status", "partial"):
                old = getattr(self, name)
                new = np.empty((capacity,) + old.shape[1:], dtype=old.dtype)
                new[: self.size] = old[: self.size]
                setattr(self, name, new)
        rows = slice(self.size, self.size + count)
        self.q[rows] = q
        self.slab[rows] = -np.inf
        self.level[rows] = 0
        self.status[rows] = status
        self.partial[rows] = partial
        self.size += count
        return rows


class CertifiedMotionChecker:
    """Certified configuration and straight-motion checks with a Drake `SceneGraphCollisionChecker`.

    Args:
        checker: the SceneGraphCollisionChecker (its robot, environment, filters and padding are what is
            checked; shapes added to it later are picked up before each query).
        arm: the scenario's `UrArm`.
        robot_model_instance_name: the arm's model instance in the checker's plant.
        resolution: the shortest piece (rad, L-infinity) a motion is cut into.
        parallelize: use the checker's threads for the batched configuration checks.

    Attributes:
        statistics: counters since construction: num_motions, num_configurations (screened),
            num_inner_configurations (of those, inside motions: midpoints and earlier pieces' ends),
            num_refined_entries (configuration-pair bounds refined), num_drake_configurations and
            num_drake_pairs (exact distances), num_drake_config_checks (`configs_free` fallbacks),
            num_unresolved, num_pieces (certified leaves), seconds.
    """

    def __init__(
        self,
        checker,
        arm,
        robot_model_instance_name: str = "ur5",
        resolution: float = DEFAULT_RESOLUTION,
        parallelize: bool = True,
        max_piece_motion: float = np.inf,
    ):
        self.checker = checker
        self.model = CollisionGeometryModel(checker, arm, robot_model_instance_name)
        self.motion = MotionBounds(self.model)
        self.bounds = ClearanceBounds(self.model, self.motion.slab_frame)
        self.resolution = float(resolution)
        self.max_piece_motion = float(max_piece_motion)
        self.parallelize = parallelize
        plant = checker.plant()
        robot = plant.GetModelInstanceByName(robot_model_instance_name)
        self._default_positions = plant.GetPositions(plant.CreateDefaultContext()).copy()
        marker = np.zeros(plant.num_positions())
        plant.SetPositionsInArray(robot, np.arange(1.0, 7.0), marker)
        self._arm_slots = np.array([int(np.flatnonzero(marker == k + 1)[0]) for k in range(6)])
        self.drake = DrakePairDistances(checker, self.model, self._full_position)
        self._use_drake = True  # False: entries the bounds cannot decide count as colliding (fast paths)
        self._checker_unchanged = False  # inside `checker_unchanged`: `sync` has nothing to read
        self._separated = {}  # (geometry id, geometry id, padding) -> the pair can never collide
        self._spare_nodes = None  # node storage kept from one batch of motions to the next (`_batch_nodes`)
        self._drop_separated_pairs()
        self.statistics = dict.fromkeys(
            (
                "num_motions",
                "num_configurations",
                "num_inner_configurations",
                "num_refined_entries",
                "num_drake_configurations",
                "num_drake_pairs",
                "num_drake_config_checks",
                "num_unresolved",
                "num_pieces",
            ),
            0,
        )
        self.statistics["seconds"] = 0.0

    # --------------------------------------------------------------------------------------------
    def _full_position(self, q) -> np.ndarray:
        full = self._default_positions.copy()
        full[self._arm_slots] = q
        return full

    def full_positions(self, Q) -> np.ndarray:
        Q = np.asarray(Q, dtype=float).reshape(-1, 6)
        full = np.tile(self._default_positions, (len(Q), 1))
        full[:, self._arm_slots] = Q
        return full

    def sync(self) -> None:
        """Re-reads the checker's geometry, padding and filters if they changed (e.g. an object was added)."""
        if self._checker_unchanged:
            return
        if self.model.refresh():
            self.motion.update_pairs(self.model)
            self.bounds.update(self.motion.slab_frame)
            self._drop_separated_pairs()

    @contextlib.contextmanager
    def checker_unchanged(self):
        """Syncs once; inside, the checks skip reading the checker's signature again (a caller that changes
        nothing in the checker meanwhile, e.g. a map update making many checks with one object added)."""
        self.sync()
        outer, self._checker_unchanged = self._checker_unchanged, True
        try:
            yield self
        finally:
            self._checker_unchanged = outer

    def _drop_separated_pairs(self) -> None:
        """Drops the pairs that can never collide: their distance (or slab gap) cannot change along any
        motion (all their radii are 0, `MotionBounds`), so its value at one configuration is its value
        everywhere; where that is positive the pair is never checked again. Decisions are kept per pair
        (geometries and padding), so re-reading the checker after an object was added costs nothing here."""
        constant = ~self.motion.pair_radii.any(axis=1)
        constant_slab = ~self.motion.slab_radii.any(axis=1)
        candidates = np.flatnonzero(constant | constant_slab)
        if len(candidates) == 0:
            return
        padding = self.model.pair_padding
        keys = [(*(int(g.get_value()) for g in self.drake.pair_ids(int(p))), float(padding[p])) for p in candidates]
        unknown = [k for k, key in enumerate(keys) if key not in self._separated]
        if unknown:
            probe = np.zeros(6)
            pairs = candidates[unknown]
            distance, slab = self.bounds.refine(self.bounds.poses(probe[None]), np.zeros(len(pairs)), pairs)
            exact = self.drake.clearances(probe, pairs)
            decided = (constant[pairs] & (np.maximum(distance, exact) > CERTIFICATE_MARGIN)) | (
                constant_slab[pairs] & (slab > CERTIFICATE_MARGIN)
            )
            for k, value in zip(unknown, decided):
                self._separated[keys[k]] = bool(value)
        separated = np.zeros(self.num_pairs, dtype=bool)
        separated[candidates] = [self._separated[key] for key in keys]
        if separated.any():
            self.model.drop_pairs(separated)
            self.motion.update_pairs(self.model)
            self.bounds.update(self.motion.slab_frame)

    @property
    def num_pairs(self) -> int:
        return self.model.num_pairs

    def _add_nodes(self, nodes: _Nodes, q, status, pairs=None, partial=False) -> np.ndarray:
        """Adds configurations q as nodes: their DH frames and ball screen (on `pairs` (P,) bool, or all)."""
        q = np.asarray(q, dtype=float).reshape(-1, 6)
        rows = nodes.append(q, status, partial=partial)
        poses = self.bounds.poses(q, out=nodes.frames[rows])
        self.bounds.screen(poses, pairs, out=nodes.clearance[rows])
        return np.arange(rows.start, rows.stop)

    def _batch_nodes(self, capacity) -> _Nodes:
        """Empty node storage for one batch of motions, the previous batch's arrays when they fit: a map
        build runs hundreds of batches, and fresh arrays of tens of MB cost their page faults each time."""
        nodes = self._spare_nodes
        if nodes is None or nodes.num_pairs != self.num_pairs or len(nodes.q) < capacity:
            nodes = _Nodes(self.num_pairs, capacity)
        nodes.size = 0
        self._spare_nodes = nodes
        return nodes

    def _poses(self, nodes: _Nodes, index) -> ConfigurationPoses:
        return ConfigurationPoses(nodes.frames[index], self.bounds)

    # --------------------------------------------------------------------------------------------
    def clearances(self, Q):
        """(distance (M,P), slab (M,P)): the final bounds of every pair at Q (Drake where both are not positive).

        Mostly for tests and diagnostics; the checks below compute only what their decisions need.
        """
        self.sync()
        Q = np.asarray(Q, dtype=float).reshape(-1, 6)
        nodes = _Nodes(self.num_pairs, max(len(Q), 1))
        index = self._add_nodes(nodes, Q, _FREE)
        self._refine(nodes, np.repeat(index, self.num_pairs), np.tile(np.arange(self.num_pairs), len(index)))
        return nodes.clearance[index], nodes.slab[index]

    def configs_free(self, Q) -> np.ndarray:
        """(M,) True where the configuration is collision-free, as the checker decides it.

        The bounds decide what they can (every pair's distance bound or slab gap positive: free; an
        inscribed capsule overlapping: colliding); the rest go to the checker's batched, parallel
        `CheckConfigsCollisionFree`.
        """
        start = time.perf_counter()
        self.sync()
        Q = np.asarray(Q, dtype=float).reshape(-1, 6)
        if len(Q) == 0:
            return np.zeros(0, dtype=bool)
        status = np.full(len(Q), _FREE, dtype=np.int8)
        # The bounds block by block (their (M,P) arrays then stay in cache: twice as fast as one pass over
        # a map's candidates), the configurations they cannot decide in one batch for Drake's threads.
        undecided = [
            first + self._bounds_status(Q[first:last], status[first:last])
            for first, last in row_blocks(len(Q), _CONFIG_BLOCK)
        ]
        undecided = np.concatenate(undecided)
        if len(undecided):
            free = self.checker.CheckConfigsCollisionFree(
                list(self.full_positions(Q[undecided])), parallelize=self.parallelize
            )
            status[undecided] = np.where(np.asarray(free, dtype=bool), _FREE, _COLLIDING)
            self.statistics["num_drake_config_checks"] += len(undecided)
        self.statistics["num_configurations"] += len(Q)
        self.statistics["seconds"] += time.perf_counter() - start
        return status == _FREE

    def _bounds_status(self, Q, status) -> np.ndarray:
        """What the bounds decide of configurations Q (M,6) (`configs_free`): sets `status` (M,) to colliding
        where an inscribed capsule overlaps, and returns the rows the bounds leave undecided (sorted)."""
        poses = self.bounds.poses(Q)
        screen = self.bounds.screen(poses)
        rows, pairs = np.nonzero(screen <= CERTIFICATE_MARGIN)
        if len(rows) == 0:
            return np.zeros(0, dtype=np.int64)
        distance, slab = self.bounds.boxes(poses, rows, pairs)
        self.statistics["num_refined_entries"] += len(rows)
        weak = (distance <= CERTIFICATE_MARGIN) & (slab <= CERTIFICATE_MARGIN)
        rows, pairs, distance, slab = rows[weak], pairs[weak], distance[weak], slab[weak]
        distance = np.maximum(distance, self.bounds.capsules(poses, rows, pairs))
        weak = distance <= CERTIFICATE_MARGIN
        rows, pairs = rows[weak], pairs[weak]
        sure = self.bounds.certainly_colliding(poses, rows, pairs)
        status[rows[sure]] = _COLLIDING
        undecided = sorted_unique(rows[~sure])
        return undecided[status[undecided] != _COLLIDING]

    # --------------------------------------------------------------------------------------------
    def _refine(self, nodes: _Nodes, rows, pairs, target: int = 2):
        """Raises entries (rows, pairs) to at least level `target` (1: boxes and slab gap, 2: capsules too).

        An entry neither of whose level-2 bounds exceeds the margin is *weak*: the bounds cannot tell it
        from a contact. It collides certainly (inscribed capsules, for nodes of unknown status) or is
        measured by Drake, whose exact distance then is the entry's clearance (level 3) -- so that a
        configuration is called free exactly when the checker calls it free, also at exact contacts.

        Returns:
            (rows, pairs) of the entries found colliding (certainly, by Drake, or weak without Drake).
        """
        none = (np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64))
        rows = np.asarray(rows, dtype=np.int64)
        pairs = np.asarray(pairs, dtype=np.int64)
        todo = nodes.level[rows, pairs] < target
        rows, pairs = rows[todo], pairs[todo]
        if len(rows) == 0:
            return none
        key = rows * self.num_pairs + pairs
        if len(key) > 1 and not np.all(key[1:] > key[:-1]):  # (already sorted and distinct from `_decide_status`)
            key = sorted_unique(key)
        rows, pairs = key // self.num_pairs, key % self.num_pairs
        poses = ConfigurationPoses(nodes.frames[: nodes.size], self.bounds)  # the bounds read single entries
        first = nodes.level[rows, pairs] == 0
        if first.any():
            distance, slab = self.bounds.boxes(poses, rows[first], pairs[first])
            r, p = rows[first], pairs[first]
            nodes.clearance[r, p] = np.maximum(nodes.clearance[r, p], distance)
            nodes.slab[r, p] = slab
            nodes.level[r, p] = 1
            self.statistics["num_refined_entries"] += int(first.sum())
        if target < 2:
            return none
        distance = self.bounds.capsules(poses, rows, pairs)
        nodes.clearance[rows, pairs] = np.maximum(nodes.clearance[rows, pairs], distance)
        nodes.level[rows, pairs] = 2
        weak = (nodes.clearance[rows, pairs] <= CERTIFICATE_MARGIN) & (nodes.slab[rows, pairs] <= CERTIFICATE_MARGIN)
        if not weak.any():
            return none
        rows, pairs = rows[weak], pairs[weak]
        hit = np.zeros(len(rows), dtype=bool)
        unknown = nodes.status[rows] == _UNKNOWN
        if unknown.any():
            hit[unknown] = self.bounds.certainly_colliding(poses, rows[unknown], pairs[unknown])
            nodes.status[rows[hit]] = _COLLIDING
        ask = ~hit & (nodes.status[rows] != _COLLIDING)
        if not self._use_drake:
            hit |= ask
            nodes.status[rows[ask & (nodes.status[rows] == _UNKNOWN)]] = _COLLIDING
        elif ask.any():
            self._drake(nodes, rows[ask], pairs[ask])
            hit[ask] = nodes.clearance[rows[ask], pairs[ask]] <= 0.0
            nodes.status[rows[ask & hit & (nodes.status[rows] == _UNKNOWN)]] = _COLLIDING
        return rows[hit], pairs[hit]

    def _drake(self, nodes: _Nodes, rows, pairs) -> None:
        """Exact distances for weak entries (one context update per node): the entries' clearances."""
        order = np.argsort(rows, kind="stable")
        rows, pairs = rows[order], pairs[order]
        starts = np.flatnonzero(np.r_[True, rows[1:] != rows[:-1]])
        ends = np.r_[starts[1:], len(rows)]
        for first, last in zip(starts, ends):
            node = rows[first]
            nodes.clearance[node, pairs[first:last]] = self.drake.clearances(nodes.q[node], pairs[first:last])
        nodes.slab[rows, pairs] = -np.inf  # the exact distance decides these entries
        nodes.level[rows, pairs] = 3
        self.statistics["num_drake_configurations"] += len(starts)
        self.statistics["num_drake_pairs"] += len(rows)

    def _decide_status(self, nodes: _Nodes, index, columns=None) -> np.ndarray:
        """Sets free / colliding for new nodes of unknown status (screen, refine, inscribed capsules, Drake).

        `columns` (P,) bool restricts the decision to some pairs (the others are known to be free).

        Returns:
            (len(index), P) bool: the entries found colliding.
        """
        contiguous = len(index) > 0 and index[-1] - index[0] + 1 == len(index)  # (new nodes are)
        block = nodes.clearance[index[0] : index[-1] + 1] if contiguous else nodes.clearance[index]
        screened = block <= CERTIFICATE_MARGIN
        if columns is not None:
            screened &= columns[None, :]
        rows, pairs = np.nonzero(screened)
        colliding = np.zeros((len(index), self.num_pairs), dtype=bool)
        if len(rows):
            # The boxes first; what they leave within the margin gets the capsules (then Drake if weak).
            self._refine(nodes, index[rows], pairs, target=1)
            left = (nodes.clearance[index[rows], pairs] <= CERTIFICATE_MARGIN) & (
                nodes.slab[index[rows], pairs] <= CERTIFICATE_MARGIN
            )
            rows, pairs = rows[left], pairs[left]
            hit_rows, hit_pairs = self._refine(nodes, index[rows], pairs, target=2)
            # Entries refined earlier (level 3) that collide, and those found now.
            earlier = (nodes.level[index[rows], pairs] == 3) & (nodes.clearance[index[rows], pairs] <= 0.0)
            colliding[rows[earlier], pairs[earlier]] = True
            position = np.searchsorted(index, hit_rows)
            colliding[position, hit_pairs] = True
            nodes.status[index[colliding.any(axis=1)]] = _COLLIDING
        undecided = index[nodes.status[index] == _UNKNOWN]
        nodes.status[undecided] = _FREE
        return colliding

    def _failing(self, nodes: _Nodes, a, b, columns=None) -> np.ndarray:
        """(S,) True where segment a -> b (node indices) is not certified with the best bounds of its ends.

        `columns` (S,P) bool restricts the test to some pairs per segment (the others are known to pass).
        """
        if len(a) == 0:
            return np.zeros(0, dtype=bool)
        dq = nodes.q[b] - nodes.q[a]
        D = self.motion.displacement(dq)
        D += CERTIFICATE_MARGIN
        too_long = D.max(axis=1) > self.max_piece_motion + CERTIFICATE_MARGIN
        # A piece too long is cut whatever its clearances: only the others are tested (refining their
        # ends' bounds, which decides nothing else: every decision reads the final bounds).
        tested = np.flatnonzero(~too_long)
        if len(tested) < len(a):
            a, b, dq, D = a[tested], b[tested], dq[tested], D[tested]
        total = nodes.clearance[a]
        total += nodes.clearance[b]
        fail = total <= D
        if columns is not None:
            fail &= columns[tested]
        segments, pairs = np.nonzero(fail)
        if len(segments) == 0:
            return too_long
        D_slab = np.einsum("ij,ij->i", np.abs(dq[segments]), self.motion.slab_radii[pairs]) + CERTIFICATE_MARGIN
        A, B = a[segments], b[segments]
        for target in (1, 2):
            # Raise the failing entries' ends one level (boxes, then capsules and Drake) and test again.
            rows = np.concatenate([A, B])
            both_pairs = np.concatenate([pairs, pairs])
            if (nodes.level[rows, both_pairs] < target).any():
                self._refine(nodes, rows, both_pairs, target=target)
            still = (nodes.clearance[A, pairs] + nodes.clearance[B, pairs] <= D[segments, pairs]) & (
                nodes.slab[A, pairs] + nodes.slab[B, pairs] <= D_slab
            )
            segments, pairs, A, B, D_slab = segments[still], pairs[still], A[still], B[still], D_slab[still]
            if len(segments) == 0:
                break
        result = too_long.copy()
        result[tested[segments]] = True
        return result

    def pairs_of_environment(self, environment_geometries) -> np.ndarray:
        """(P,) bool: the pairs of the given environment geometries (indices into the model's environment)."""
        mask = np.zeros(self.num_pairs, dtype=bool)
        Pe = len(self.model.environment_pairs)
        mask[:Pe] = np.isin(self.model.environment_pairs[:, 1], np.asarray(environment_geometries, dtype=np.int64))
        return mask

    def colliding_pairs(self, Q, pairs_mask, use_drake: bool = True) -> np.ndarray:
        """(M,P) bool: the pairs of `pairs_mask` (P,) colliding at Q (the other pairs are not looked at).

        The same decision as the motion checks make for their configurations (screen, refine, inscribed
        capsules, Drake's exact distance), restricted to some pairs: map updates ask it about the pairs of
        newly added objects. `use_drake=False` counts the entries the bounds cannot decide as colliding.
        """
        self.sync()
        Q = np.asarray(Q, dtype=float).reshape(-1, 6)
        if len(Q) == 0:
            return np.zeros((0, self.num_pairs), dtype=bool)
        pairs_mask = np.asarray(pairs_mask, dtype=bool)
        nodes = self._batch_nodes(len(Q))  # (the motion checks' storage: none runs meanwhile)
        index = self._add_nodes(nodes, Q, _UNKNOWN, pairs_mask)
        self.statistics["num_configurations"] += len(Q)
        self._use_drake = use_drake
        try:
            return self._decide_status(nodes, index, pairs_mask)
        finally:
            self._use_drake = True

    # --------------------------------------------------------------------------------------------
    def segments_free(
        self,
        Q_a,
        Q_b,
        endpoints_known_free: bool = False,
        keep_leaves: bool = False,
        start_leaves: SegmentCertificates | None = None,
        new_pairs=None,
        use_drake: bool = True,
        start_passing=None,
    ) -> SegmentCertificates:
        """Certifies the straight joint motions Q_a[m] -> Q_b[m] (each (M,6)).

        Args:
            Q_a, Q_b: the motions' end configurations.
            endpoints_known_free: the caller knows every end configuration is collision-free (map
                candidates are); otherwise ends are checked too and a colliding end makes its motion colliding.
            keep_leaves: return the certified pieces of every free motion (`SegmentCertificates`).
            start_leaves: the certified pieces of every motion from an earlier check (its
                `SegmentCertificates`, all motions free), made before the pairs `new_pairs` (P,) bool existed
                (an object was added since). The check starts from those pieces, whose ends are free and
                which pass every other pair: only the new pairs are tested there, and a piece failing them is
                cut and checked on every pair as usual. Because every decision depends only on the
                configurations and pairs involved (module docstring), the answer is the one a check from
                scratch gives, at a fraction of the work.

        Returns:
            `SegmentCertificates`.
        """
        start = time.perf_counter()
        self.sync()
        self._use_drake = use_drake
        try:
            return self._segments_free(
                Q_a, Q_b, endpoints_known_free, keep_leaves, start_leaves, new_pairs, start, start_passing
            )
        finally:
            self._use_drake = True

    def _segments_free(
        self, Q_a, Q_b, endpoints_known_free, keep_leaves, start_leaves, new_pairs, start, start_passing=None
    ):
        Q_a = np.asarray(Q_a, dtype=float).reshape(-1, 6)
        Q_b = np.asarray(Q_b, dtype=float).reshape(-1, 6)
        M = len(Q_a)
        free = np.zeros(M, dtype=bool)
        unresolved = np.zeros(M, dtype=bool)
        fraction = np.full(M, np.nan)
        leaf_parts = [] if keep_leaves else None  # per batch: (offsets, breaks) of its motions' leaves
        for first in range(0, M, _BATCH):
            chunk = slice(first, min(first + _BATCH, M))
            breaks = passing = None
            if start_leaves is not None:
                offsets = start_leaves.leaf_offsets[first : min(first + _BATCH, M) + 1]
                breaks = (offsets - offsets[0], start_leaves.leaf_breaks[offsets[0] : offsets[-1]])
                if start_passing is not None:
                    # Pieces of motion m are numbered offsets[m] - m .. offsets[m+1] - m - 2 overall.
                    piece_start = offsets[0] - first
                    passing = np.asarray(start_passing)[
                        piece_start : piece_start + (offsets[-1] - offsets[0]) - (len(offsets) - 1)
                    ]
            result = self._certify_batch(
                Q_a[chunk], Q_b[chunk], endpoints_known_free, keep_leaves, breaks, new_pairs, passing
            )
            free[chunk], unresolved[chunk], fraction[chunk] = result[0], result[1], result[2]
            if keep_leaves:
                leaf_parts.append(result[3])
        self.statistics["num_motions"] += M
        self.statistics["seconds"] += time.perf_counter() - start
        certificates = SegmentCertificates(free, unresolved, fraction)
        if keep_leaves:
            counts = np.concatenate([np.diff(offsets) for offsets, _ in leaf_parts]) if leaf_parts else np.zeros(0)
            certificates.leaf_offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
            certificates.leaf_breaks = (
                np.concatenate([breaks for _, breaks in leaf_parts]) if leaf_parts else np.zeros(0)
            )
        return certificates

    def _certify_batch(
        self, Q_a, Q_b, endpoints_known_free, keep_leaves, start_breaks=None, new_pairs=None, start_passing=None
    ):
        M = len(Q_a)
        nodes = self._batch_nodes(max(4 * M, 64) + (len(start_breaks[1]) if start_breaks is not None else 0))
        ends, inverse = np.unique(np.concatenate([Q_a, Q_b]), axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        # An incremental check screens its earlier pieces' ends on the new pairs only, and the other pairs
        # only where a piece has to be cut (`_complete`).
        only = None if start_breaks is None else np.asarray(new_pairs, dtype=bool)
        index = self._add_nodes(nodes, ends, _FREE if endpoints_known_free else _UNKNOWN, only, only is not None)
        self.statistics["num_configurations"] += len(ends)
        if not endpoints_known_free:
            self._decide_status(nodes, index)
        node_a, node_b = index[inverse[:M]], index[inverse[M:]]
        colliding = np.zeros(M, dtype=bool)
        unresolved = np.zeros(M, dtype=bool)
        fraction = np.full(M, np.nan)
        end_collides = (nodes.status[node_a] == _COLLIDING) | (nodes.status[node_b] == _COLLIDING)
        colliding |= end_collides
        fraction[end_collides] = np.where(nodes.status[node_a[end_collides]] == _COLLIDING, 0.0, 1.0)
        # The queue of pieces: node indices, motion, fractions along the motion.
        columns = None
        if start_breaks is None:
            live = ~colliding
            seg_a, seg_b = node_a[live], node_b[live]
            seg_motion = np.flatnonzero(live)
            seg_t0, seg_t1 = np.zeros(len(seg_motion)), np.ones(len(seg_motion))
        else:
            queue, done = self._start_pieces(
                nodes, Q_a, Q_b, node_a, node_b, start_breaks, new_pairs, colliding, fraction, start_passing
            )
            seg_a, seg_b, seg_motion, seg_t0, seg_t1 = queue
            columns = np.broadcast_to(np.asarray(new_pairs, dtype=bool), (len(seg_a), self.num_pairs))
        leaves = [] if keep_leaves else None
        if start_breaks is not None:
            self.statistics["num_pieces"] += len(done[0])
            if keep_leaves:
                leaves.append(done)
        while len(seg_motion):
            fail = self._failing(nodes, seg_a, seg_b, columns)
            columns = None  # pieces cut from here on are new: every pair is tested on them
            if keep_leaves:
                done = ~fail
                leaves.append((seg_motion[done], seg_t0[done], seg_t1[done]))
            self.statistics["num_pieces"] += int((~fail).sum())
            seg_a, seg_b, seg_motion, seg_t0, seg_t1 = (x[fail] for x in (seg_a, seg_b, seg_motion, seg_t0, seg_t1))
            if len(seg_motion) == 0:
                break
            # A failing piece shorter than the resolution: the motion is called colliding.
            short = np.abs(nodes.q[seg_b] - nodes.q[seg_a]).max(axis=1) < self.resolution
            if short.any():
                hit = seg_motion[short]
                new = np.unique(hit[~colliding[hit]])
                unresolved[new] = True
                first_short = np.full(M, np.inf)
                np.minimum.at(first_short, hit, seg_t0[short])
                fraction[new] = first_short[new]
                colliding[hit] = True
                self.statistics["num_unresolved"] += len(new)
            keep = ~colliding[seg_motion]
            seg_a, seg_b, seg_motion, seg_t0, seg_t1 = (x[keep] for x in (seg_a, seg_b, seg_motion, seg_t0, seg_t1))
            if len(seg_motion) == 0:
                break
            if only is not None:
                self._complete(nodes, np.concatenate([seg_a, seg_b]), only)
            # Midpoints, computed from the motion's ends so that a piece's configurations do not depend on
            # the path that cut it.
            t_mid = 0.5 * (seg_t0 + seg_t1)
            q_mid = Q_a[seg_motion] + t_mid[:, None] * (Q_b[seg_motion] - Q_a[seg_motion])
            mid = self._add_nodes(nodes, q_mid, _UNKNOWN)
            self.statistics["num_configurations"] += len(mid)
            self.statistics["num_inner_configurations"] += len(mid)
            self._decide_status(nodes, mid)
            hit = nodes.status[mid] == _COLLIDING
            if hit.any():
                motions = seg_motion[hit]
                new = ~colliding[motions]
                first_hit = np.full(M, np.inf)
                np.minimum.at(first_hit, motions[new], t_mid[hit][new])
                newly = np.isfinite(first_hit)
                fraction[newly] = first_hit[newly]
                colliding[motions] = True
            keep = ~colliding[seg_motion]
            seg_a, seg_b, seg_motion, seg_t0, seg_t1, t_mid, mid = (
                x[keep] for x in (seg_a, seg_b, seg_motion, seg_t0, seg_t1, t_mid, mid)
            )
            seg_a, seg_b = np.concatenate([seg_a, mid]), np.concatenate([mid, seg_b])
            seg_motion = np.concatenate([seg_motion, seg_motion])
            seg_t0, seg_t1 = np.concatenate([seg_t0, t_mid]), np.concatenate([t_mid, seg_t1])
        free = ~colliding
        leaf_breaks = None
        if keep_leaves:
            motion = np.concatenate([x[0] for x in leaves]) if leaves else np.zeros(0, dtype=np.int64)
            t0 = np.concatenate([x[1] for x in leaves]) if leaves else np.zeros(0)
            t1 = np.concatenate([x[2] for x in leaves]) if leaves else np.zeros(0)
            keep = free[motion]
            motion, t0, t1 = motion[keep], t0[keep], t1[keep]
            order = np.lexsort((t0, motion))
            motion, t0, t1 = motion[order], t0[order], t1[order]
            # Per free motion the starts of its pieces, then the end of its last one: (offsets (M+1,), breaks).
            starts = np.searchsorted(motion, np.arange(M))
            stops = np.searchsorted(motion, np.arange(M), side="right")
            counts = np.where(free, stops - starts + 1, 0)
            offsets = np.zeros(M + 1, dtype=np.int64)
            np.cumsum(counts, out=offsets[1:])
            breaks = np.empty(offsets[-1])
            breaks[offsets[motion] + (np.arange(len(motion)) - starts[motion])] = t0
            last = np.flatnonzero(free)
            breaks[offsets[last + 1] - 1] = t1[stops[last] - 1]
            leaf_breaks = (offsets, breaks)
        return free, unresolved, fraction, leaf_breaks

    def _complete(self, nodes: _Nodes, index, screened) -> None:
        """Screens partially screened nodes `index` on the pairs they lack (those outside `screened`)."""
        index = np.unique(index[nodes.partial[index]])
        if len(index) == 0:
            return
        full = self.bounds.screen(self._poses(nodes, index), ~screened)
        nodes.clearance[np.ix_(index, np.flatnonzero(~screened))] = full[:, ~screened]
        nodes.partial[index] = False

    def _start_pieces(self, nodes, Q_a, Q_b, node_a, node_b, start_breaks, new_pairs, colliding, fraction, passing):
        """The queue of an incremental check: each motion's earlier pieces, their inner ends as new nodes
        whose status is decided on the new pairs only (a colliding one makes its motion colliding).

        Pieces in `passing` (one flag per piece, or None) are known to pass the new pairs too: they are
        returned apart, as finished pieces, and their ends are not computed unless another piece needs them.

        Returns:
            (queue: a, b, motion, t0, t1 of the pieces to test; done: motion, t0, t1 of the passing ones).
        """
        offsets, breaks = start_breaks
        M = len(Q_a)
        counts = np.diff(offsets)
        if np.any(counts < 2):
            raise ValueError("start_leaves must give at least the two ends of every motion")
        motion_of = np.repeat(np.arange(M), counts)
        position = np.arange(len(breaks)) - np.repeat(offsets[:-1], counts)
        last = position == np.repeat(counts, counts) - 1  # the last break of each motion starts no piece
        pieces = np.flatnonzero(~last)
        passes = np.zeros(len(pieces), dtype=bool) if passing is None else np.asarray(passing, dtype=bool)
        needed = np.zeros(len(breaks), dtype=bool)
        needed[pieces[~passes]] = True
        needed[pieces[~passes] + 1] = True
        inner = needed & (position > 0) & ~last
        node_of = np.full(len(breaks), -1, dtype=np.int64)
        node_of[position == 0] = node_a
        node_of[last] = node_b
        if inner.any():
            m, t = motion_of[inner], breaks[inner]
            q = Q_a[m] + t[:, None] * (Q_b[m] - Q_a[m])
            only = np.asarray(new_pairs, dtype=bool)
            index = self._add_nodes(nodes, q, _UNKNOWN, only, partial=True)
            self.statistics["num_configurations"] += len(index)
            self.statistics["num_inner_configurations"] += len(index)
            self._decide_status(nodes, index, np.asarray(new_pairs, dtype=bool))
            node_of[inner] = index
            hit = nodes.status[index] == _COLLIDING
            if hit.any():
                first_hit = np.full(M, np.inf)
                np.minimum.at(first_hit, m[hit], t[hit])
                newly = np.isfinite(first_hit) & ~colliding
                fraction[newly] = first_hit[newly]
                colliding[m[hit]] = True
        done = pieces[passes]
        queue = pieces[~passes]
        queue = queue[~colliding[motion_of[queue]]]
        return (
            (node_of[queue], node_of[queue + 1], motion_of[queue], breaks[queue], breaks[queue + 1]),
            (motion_of[done], breaks[done], breaks[done + 1]),
        )
