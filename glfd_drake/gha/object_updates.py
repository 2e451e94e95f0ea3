"""Objects added to a built map: what now collides leaves R*, and removing the object restores the map.

`update_for_object` adds a shape to the map's (padded) collision checker and removes from the map what now
collides with it, with exactly the R* a full re-check would give (see `GhaMap.update_for_object`). What makes
it cheap: a capsule model of the arm (`proximity.RobotCapsules`) decides most configurations and edge
samples without a Drake query; a spatial index of the capsules' boxes over every mapped configuration and
stored edge (`_prefilter_cache`, built once per map) finds the few near the object; and of the uncertain
edges only those joining two components of the cleared ones are checked (`_check_bridging_edges`).

Each update keeps a snapshot of the map's arrays (`ObjectUpdate._previous`), so `remove_object` restores
the map exactly and re-applies the later objects. The functions work on a GhaMap passed in: its arrays
(read, and replaced through `GhaMap._state` / `GhaMap._restore`) and its object state (`_collision`, `_arm`,
`_proximity`, `_objects`, `_capsule_caches`). This module does not import the map class
(`glfd_drake.gha.region`), which imports it and delegates `update_for_object` / `remove_object` here.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import scipy.sparse
from scipy.sparse.csgraph import connected_components, minimum_spanning_tree

from glfd_drake.errors import GlfdInputError
from glfd_drake.gha.map_collision import make_map_collision_queries
from glfd_drake.gha.pose_class import PoseClass
from glfd_drake.gha.proximity import CERTAINTY_MARGIN, CLEAR, NEAR, OVERLAP, CapsuleBoxIndex, ObjectBound, RobotCapsules
from glfd_drake.kinematics.ur import nearest_equivalent, wrap_to_pi


@dataclasses.dataclass
class ObjectUpdate:
    """What `GhaMap.update_for_object` changed.

    Attributes:
        name: the object's name (its collision-checker geometry group).
        removed: (K,) pose indices that left R* (colliding or cut off from the rest of R*).
        removed_colliding: (K1,) mapped poses whose configuration collides with the object.
        removed_edges: (E1,2) stored edges dropped: their motion collides, an end pose left its subspace,
            or the pre-filter could not clear them and they were not needed for connectivity.
        reclassified: {pose index: new class} of the poses whose class changed.
        num_near_configs: mapped configurations the capsules could not clear (decided geometrically as
            colliding, or checked by Drake).
        num_near_edges: stored edges (with both ends free) the capsule boxes could not clear.
        num_bridging_edges: of those, the ones joining two components of the cleared edges (classified).
        num_unverified_edges: the others, dropped from the roadmap unchecked (connectivity needs none).
        num_config_checks: Drake configuration queries spent (mapped configurations, edge samples, other
            IK solutions of colliding poses).
        num_edge_checks: bridging edges with at least one sample the capsules could not decide.
        seconds: wall time of the update.
    """

    name: str
    shape_description: str
    X_WO: np.ndarray
    removed: np.ndarray
    removed_colliding: np.ndarray
    removed_edges: np.ndarray
    reclassified: dict
    num_near_configs: int
    num_near_edges: int
    num_bridging_edges: int
    num_unverified_edges: int
    num_config_checks: int
    num_edge_checks: int
    seconds: float
    shape: object = dataclasses.field(default=None, repr=False)
    _previous: dict = dataclasses.field(default=None, repr=False)
    edge_policy: str = "bridging"
    exact: bool = True
    bound: object = dataclasses.field(default=None, repr=False)


def ensure_collision(gha_map):
    """The collision queries, arm and capsule model of the map's scenario (created on first use).

    A built map keeps the padded checker and arm of its build; a loaded one makes them on its first object.
    """
    if gha_map.scenario is None:
        raise GlfdInputError(
            "this map was loaded without its scenario; load it with GhaMap.load(path, scenario) to add objects"
        )
    if gha_map._collision is None:
        gha_map._collision = make_map_collision_queries(gha_map.scenario, parallelize=True)
    if gha_map._arm is None:
        # Lazy: glfd_drake.scenario imports pydrake (about a second), which loading a map never needs.
        from glfd_drake.scenario import make_ur_arm

        gha_map._arm = make_ur_arm(gha_map.scenario)
    if gha_map._proximity is None:
        gha_map._proximity = RobotCapsules(
            gha_map._collision.checker, gha_map._arm, gha_map.scenario.robot_model_instance
        )
    return gha_map._collision, gha_map._arm, gha_map._proximity


def update_for_object(gha_map, shape, X_WO, name=None, edge_policy="bridging", exact=True) -> ObjectUpdate:
    """The work of `GhaMap.update_for_object` on `gha_map` (see there for what changes and the arguments).

    Returns:
        ObjectUpdate with what changed; it is also pushed on the map's object stack.
    """
    # Lazy: pydrake takes a quarter of a second to import, which loading a map never needs.
    from pydrake.math import RigidTransform

    start = time.perf_counter()
    collision, arm, capsules = ensure_collision(gha_map)
    X = X_WO if isinstance(X_WO, RigidTransform) else RigidTransform(np.asarray(X_WO, dtype=float))
    if name is None:
        used = {update.name for update in gha_map._objects}
        name = next(f"object_{k}" for k in range(len(used) + 1) if f"object_{k}" not in used)
    if any(update.name == name for update in gha_map._objects):
        raise GlfdInputError(f"an object named '{name}' is already in the map; remove it first")
    checker = collision.checker
    plant = checker.plant()
    added = checker.AddCollisionShapeToFrame(name, plant.world_frame(), shape, X)
    if not added:
        raise GlfdInputError(f"the collision checker refused object '{name}' ({shape})")
    previous = gha_map._state()
    try:
        try:
            bound = None if capsules.exact_only else ObjectBound(shape, X.GetAsMatrix4())
        except ValueError:
            bound = None

        mapped, segments, config_index, edge_index, live, current_of_base = _prefilter_cache(
            gha_map, capsules, collision
        )
        S = capsules.num_capsules
        padding = float(checker.GetPaddingMatrix().max())
        edges = gha_map.edges
        config_checks_before = collision.num_config_checks
        # 1. Mapped configurations: the capsules decide most of them (clear of the object, or certainly
        #    overlapping it); the rest are checked exactly.
        tool_overlap = np.zeros(gha_map.num_poses, dtype=bool)
        if bound is not None:
            lo_O, hi_O = bound.world_box()
            pairs = config_index.near(lo_O, hi_O, padding + CERTAINTY_MARGIN)
            pairs = pairs[live[pairs // S]]
            rows, pair_capsule = pairs // S, pairs % S
            pair_state = capsules.classify_pairs(segments[rows, pair_capsule], pair_capsule, bound, padding)
            config_state = np.zeros(len(mapped), dtype=np.int8)
            np.maximum.at(config_state, rows, pair_state)
            # A geometry fixed to the flange (DH frame 6) sits where the TCP pose puts it, whatever the IK
            # solution: if it overlaps the object, every solution of the pose collides (class 2).
            tool_overlap[mapped[rows[(pair_state == OVERLAP) & (capsules.frame[pair_capsule] == 6)]]] = True
            arm_near = np.zeros(gha_map.num_poses, dtype=bool)  # a geometry off the flange may touch it
            arm_near[mapped[rows[(pair_state != CLEAR) & (capsules.frame[pair_capsule] != 6)]]] = True
        else:
            config_state = np.where(live, NEAR, CLEAR).astype(np.int8)
            arm_near = np.ones(gha_map.num_poses, dtype=bool)
        near_poses = mapped[config_state != CLEAR]
        queried = mapped[config_state == NEAR]
        if exact or bound is None:
            queried_colliding = queried[~collision.configs_free(gha_map.configs[queried])]
        else:  # the fast path: undecided configurations count as colliding
            queried_colliding = queried
        # A queried configuration that collides although only flange geometries can reach the object
        # collides through them. They sit where the TCP pose puts them, in every IK solution of the pose
        # (to ~1e-12 m), so every solution collides too -- unless the flange geometry's distance to the
        # object were within ~1e-12 m of the checker's padding (1e-5 m), where no two checks agree anyway.
        # (On the fast path the same holds for "counts as colliding": the flange is as near in every
        # solution.)
        tool_overlap[queried_colliding[~arm_near[queried_colliding]]] = True
        colliding = np.sort(np.concatenate([mapped[config_state == OVERLAP], queried_colliding]))
        is_colliding = np.zeros(gha_map.num_poses, dtype=bool)
        is_colliding[colliding] = True
        # 2. Stored edges: those touching a colliding pose go; the others are cleared when no capsule's box
        #    over the edge's samples comes near the object, else uncertain. Uncertain edges are checked
        #    (sample by sample: capsules first, Drake for the undecided samples) only where they join two
        #    components of the cleared edges; that gives exactly the connectivity of a full re-check (an
        #    uncertain edge inside a component cannot change it), at a fraction of the work.
        drop = is_colliding[edges[:, 0]] | is_colliding[edges[:, 1]]
        near_edge_capsules = None
        if bound is not None:
            edge_pairs = edge_index.near(lo_O, hi_O, padding + CERTAINTY_MARGIN)
            current = current_of_base[edge_pairs // S]
            near_edge_capsules = np.zeros((len(edges), S), dtype=bool)
            near_edge_capsules[current[current >= 0], (edge_pairs % S)[current >= 0]] = True
            cleared = ~near_edge_capsules.any(axis=1)
        else:
            cleared = np.zeros(len(edges), dtype=bool)
        cleared &= ~drop
        uncertain = np.flatnonzero(~drop & ~cleared)
        keep = cleared.copy()
        bridging = np.zeros(0, dtype=np.int64)
        edge_checks = [0]

        def check_edges(batch):
            free, queried_edges = _edges_free(
                gha_map, edges[batch], near_edge_capsules, batch, bound, padding, collision, capsules, exact
            )
            edge_checks[0] += queried_edges
            return free

        if edge_policy == "bridging":
            bridging = _check_bridging_edges(gha_map, edges, keep, drop, uncertain, collision, check_edges)
        elif edge_policy != "conservative":
            raise GlfdInputError(f"edge_policy must be 'bridging' or 'conservative', got {edge_policy!r}")
        unverified = np.setdiff1d(uncertain, bridging, assume_unique=True)
        removed_edges = edges[~keep]
        kept_edges = edges[keep]

        # 3. Each subspace keeps its largest connected component.
        subspace = gha_map.subspace.copy()
        subspace[colliding] = -1
        graph = scipy.sparse.coo_matrix(
            (np.ones(len(kept_edges)), (kept_edges[:, 0], kept_edges[:, 1])),
            shape=(gha_map.num_poses, gha_map.num_poses),
        )
        _, component = connected_components(graph, directed=False)
        members = np.flatnonzero(subspace >= 0)
        if len(members):
            combined, counts = np.unique(subspace[members] * gha_map.num_poses + component[members], return_counts=True)
            keys = np.stack([combined // gha_map.num_poses, combined % gha_map.num_poses], axis=1)
            # Per subspace, the component with most poses (ties: the lower component label).
            order = np.lexsort((keys[:, 1], -counts, keys[:, 0]))
            keys = keys[order]
            first = np.ones(len(keys), dtype=bool)
            first[1:] = keys[1:, 0] != keys[:-1, 0]
            keep_component = np.full(subspace.max() + 1, -1, dtype=np.int64)
            keep_component[keys[first, 0]] = keys[first, 1]
            cut_off = members[component[members] != keep_component[subspace[members]]]
            subspace[cut_off] = -1
        in_subspace = subspace >= 0
        kept_edges = kept_edges[in_subspace[kept_edges[:, 0]] & in_subspace[kept_edges[:, 1]]]
        sizes = np.bincount(subspace[in_subspace], minlength=max(int(gha_map.subspace.max()) + 1, 1))
        region_id = gha_map._region_id()
        if len(sizes) and (region_id < 0 or sizes[region_id] < sizes.max()):
            region_id = int(np.argmax(sizes))
        region = (subspace == region_id) & in_subspace if region_id >= 0 else np.zeros_like(gha_map.region)

        # 4. Classes.
        pose_class = gha_map.pose_class.copy()
        left_subspace = (gha_map.subspace >= 0) & ~in_subspace
        pose_class[(left_subspace | (gha_map.region & ~region)) & ~region] = PoseClass.LARGE_CONFIGURATION_CHANGE
        if len(colliding):
            bounds = [u.bound for u in gha_map._objects] + [bound]
            undecided = colliding[~tool_overlap[colliding]]
            pose_class[colliding[tool_overlap[colliding]]] = PoseClass.COLLISION
            pose_class[undecided[_all_candidates_collide(gha_map, undecided, bounds, exact)]] = PoseClass.COLLISION
        pose_class[region] = PoseClass.REPRODUCIBLE
        configs = gha_map.configs.copy()
        configs[~in_subspace] = np.nan

        removed = np.flatnonzero(gha_map.region & ~region)
        changed = np.flatnonzero(pose_class != gha_map.pose_class)
        gha_map._restore(
            dict(configs=configs, subspace=subspace, region=region, pose_class=pose_class, edges=kept_edges)
        )
        update = ObjectUpdate(
            name=name,
            shape_description=repr(shape),
            X_WO=X.GetAsMatrix4(),
            removed=removed,
            removed_colliding=colliding,
            removed_edges=removed_edges,
            reclassified={int(i): int(pose_class[i]) for i in changed},
            num_near_configs=int(len(near_poses)),
            num_near_edges=int(len(uncertain)),
            num_bridging_edges=int(len(bridging)),
            num_unverified_edges=int(len(unverified)),
            num_config_checks=int(collision.num_config_checks - config_checks_before),
            num_edge_checks=int(edge_checks[0]),
            seconds=time.perf_counter() - start,
            shape=shape,
            _previous=previous,
            edge_policy=edge_policy,
            exact=exact,
            bound=bound,
        )
        gha_map._objects.append(update)
    except BaseException:
        # Leave the checker and the map as they were: no half-applied object.
        checker.RemoveAllAddedCollisionShapes(name)
        gha_map._restore(previous)
        raise
    return update


def remove_object(gha_map, update_or_name) -> None:
    """The work of `GhaMap.remove_object` on `gha_map`: restore the state before the object, re-apply the
    later objects in order."""
    name = update_or_name.name if isinstance(update_or_name, ObjectUpdate) else str(update_or_name)
    position = next((i for i, update in enumerate(gha_map._objects) if update.name == name), None)
    if position is None:
        raise GlfdInputError(
            f"no object named '{name}' in the map (objects: {[update.name for update in gha_map._objects]})"
        )
    collision, _, _ = ensure_collision(gha_map)
    later = gha_map._objects[position + 1 :]
    for update in gha_map._objects[position:]:
        collision.checker.RemoveAllAddedCollisionShapes(update.name)
    gha_map._restore(gha_map._objects[position]._previous)
    del gha_map._objects[position:]
    for update in later:
        update_for_object(
            gha_map, update.shape, update.X_WO, name=update.name, edge_policy=update.edge_policy, exact=update.exact
        )


def _check_bridging_edges(gha_map, edges, keep, drop, uncertain, collision, check_edges) -> np.ndarray:
    """Checks uncertain edges until none joins two components of the kept edges (updates keep/drop).

    Each round checks, in one batch, a spanning forest of the graph whose nodes are the current
    components and whose edges are the uncertain edges between them (one edge per component pair);
    free edges join their components, colliding ones are dropped. When no uncertain edge joins two
    components, the kept edges connect exactly what all free edges would connect.

    Args:
        check_edges: callable(edge indices (B,)) -> (B,) bool, True where the edge's motion is free.

    Returns:
        The indices of the edges checked.
    """
    N = gha_map.num_poses
    remaining = uncertain
    checked = []
    while len(remaining):
        graph = scipy.sparse.coo_matrix((np.ones(int(keep.sum())), (edges[keep, 0], edges[keep, 1])), shape=(N, N))
        _, component = connected_components(graph, directed=False)
        ca, cb = component[edges[remaining, 0]], component[edges[remaining, 1]]
        remaining = remaining[ca != cb]
        if len(remaining) == 0:
            break
        low = np.minimum(ca[ca != cb], cb[ca != cb])
        high = np.maximum(ca[ca != cb], cb[ca != cb])
        # The cheapest spanning forest: per component pair its edge with fewest samples, then a
        # minimum spanning tree over the components weighted by those sample counts.
        cost = collision.num_edge_samples(gha_map.configs[edges[remaining, 0]], gha_map.configs[edges[remaining, 1]])
        key = low * N + high
        order = np.lexsort((cost, key))
        first = order[np.r_[True, key[order[1:]] != key[order[:-1]]]]
        weight = cost[first] + np.arange(1, len(first) + 1) / (len(first) + 1.0)  # unique, > 0
        forest = minimum_spanning_tree(
            scipy.sparse.coo_matrix((weight, (low[first], high[first])), shape=(N, N))
        ).tocoo()
        lookup = np.argsort(key[first])
        chosen = first[lookup[np.searchsorted(key[first][lookup], forest.row * N + forest.col)]]
        batch = remaining[chosen]
        free = check_edges(batch)
        keep[batch[free]] = True
        drop[batch[~free]] = True
        checked.append(batch)
        remaining = np.setdiff1d(remaining, batch, assume_unique=True)
    return np.concatenate(checked) if checked else np.zeros(0, dtype=np.int64)


def _edges_free(gha_map, pose_pairs, near_edge_capsules, edge_ids, bound, padding, collision, capsules, exact=True):
    """(free (B,), number of edges Drake was asked about) for stored edges whose end configurations are
    collision-free.

    The answer is Drake's discrete edge check (`RobotCollisionQueries.edges_free`): every interior
    sample k / n must be free. Each sample is first classified with the capsules -- only the capsules
    whose box over the edge came near the object (`near_edge_capsules`), the others cannot reach it --
    and only the samples the capsules cannot decide, of edges with no certainly colliding sample, go
    to Drake.
    """
    q_a, q_b = gha_map.configs[pose_pairs[:, 0]], gha_map.configs[pose_pairs[:, 1]]
    if bound is None or near_edge_capsules is None:
        return collision.edges_free(q_a, q_b, endpoints_known_free=True), len(pose_pairs)
    steps = collision.num_edge_samples(q_a, q_b)
    interior = steps - 1
    edge_of = np.repeat(np.arange(len(q_a)), interior)
    k = np.arange(interior.sum()) - np.repeat(np.cumsum(interior) - interior, interior) + 1
    samples = q_a[edge_of] + (k / steps[edge_of])[:, None] * (q_b[edge_of] - q_a[edge_of])
    sample_state = np.zeros(len(samples), dtype=np.int8)
    if len(samples):
        rows, capsule = np.nonzero(near_edge_capsules[edge_ids][edge_of])
        used = np.unique(rows)
        segments = capsules.segments_in_world(samples[used])
        local = np.searchsorted(used, rows)
        np.maximum.at(sample_state, rows, capsules.classify_pairs(segments[local, capsule], capsule, bound, padding))
    colliding = np.bincount(edge_of[sample_state == OVERLAP], minlength=len(q_a)) > 0
    ask = np.flatnonzero((sample_state == NEAR) & ~colliding[edge_of])
    if not exact:  # the fast path: undecided samples count as colliding
        colliding[edge_of[ask]] = True
        return ~colliding, 0
    if len(ask):
        free = collision.configs_free(samples[ask])
        colliding |= np.bincount(edge_of[ask[~free]], minlength=len(q_a)) > 0
    return ~colliding, int(len(np.unique(edge_of[ask])))


def _prefilter_cache(gha_map, capsules, collision):
    """(mapped poses, their capsule segments (n,S,2,3), CapsuleBoxIndex of those capsules (n*S),
    CapsuleBoxIndex of each stored edge's capsules over all its Drake samples (E*S), live (n,) bool: the
    pose is still mapped, current_of_base (E,): index of each indexed edge in `gha_map.edges`, or -1).

    Objects do not move the arm, so these are computed once per map and reused by every update, also
    on the states later updates derive from it (fewer mapped poses and edges, same configurations).
    """
    caches = gha_map.__dict__.setdefault("_capsule_caches", [])
    N = gha_map.num_poses
    for cache in caches:
        configs, edges, mapped, segments, config_index, edge_index = cache
        if configs is gha_map.configs and edges is gha_map.edges:
            return mapped, segments, config_index, edge_index, np.ones(len(mapped), bool), np.arange(len(edges))
    for cache in caches:
        # A state derived from a cached one by object updates (poses unmapped, edges dropped) reuses it.
        configs, edges, mapped, segments, config_index, edge_index = cache
        live = gha_map.subspace[mapped] >= 0
        if (
            len(configs) != N
            or np.count_nonzero(live) != np.count_nonzero(gha_map.subspace >= 0)
            or not np.array_equal(configs[mapped[live]], gha_map.configs[mapped[live]])
        ):
            continue
        base_keys = edges[:, 0] * N + edges[:, 1]
        order = np.argsort(base_keys)
        keys = gha_map.edges[:, 0] * N + gha_map.edges[:, 1]
        position = np.minimum(np.searchsorted(base_keys[order], keys), max(len(order) - 1, 0))
        if len(keys) and (len(order) == 0 or not np.array_equal(base_keys[order][position], keys)):
            continue
        current_of_base = np.full(len(edges), -1, dtype=np.int64)
        current_of_base[order[position]] = np.arange(len(keys))
        return mapped, segments, config_index, edge_index, live, current_of_base
    mapped = np.flatnonzero(gha_map.subspace >= 0)
    segments = capsules.segments_in_world(gha_map.configs[mapped])
    lo, hi = capsules.capsule_boxes(segments)
    config_index = CapsuleBoxIndex(lo.reshape(-1, 3), hi.reshape(-1, 3))
    S = capsules.num_capsules
    E = len(gha_map.edges)
    # Boxes in float32, rounded outward by 10 micrometres (float32 resolution near 2 m is 0.24 um).
    edge_lo = np.empty((E, S, 3), dtype=np.float32)
    edge_hi = np.empty((E, S, 3), dtype=np.float32)
    q_a, q_b = gha_map.configs[gha_map.edges[:, 0]], gha_map.configs[gha_map.edges[:, 1]]
    steps = collision.num_edge_samples(q_a, q_b) if E else np.zeros(0, dtype=np.int64)
    for chunk in np.array_split(np.arange(E), max(1, E // 2000)):
        if len(chunk) == 0:
            continue
        count = steps[chunk] + 1  # samples k / n, k = 0..n
        edge_of = np.repeat(np.arange(len(chunk)), count)
        starts = np.cumsum(count) - count
        k = np.arange(count.sum()) - np.repeat(starts, count)
        ratio = k / steps[chunk][edge_of]
        samples = q_a[chunk][edge_of] + ratio[:, None] * (q_b[chunk] - q_a[chunk])[edge_of]
        sample_lo, sample_hi = capsules.capsule_boxes(capsules.segments_in_world(samples))
        edge_lo[chunk] = np.minimum.reduceat(sample_lo, starts, axis=0) - 1e-5
        edge_hi[chunk] = np.maximum.reduceat(sample_hi, starts, axis=0) + 1e-5
    edge_index = CapsuleBoxIndex(edge_lo.reshape(-1, 3), edge_hi.reshape(-1, 3))
    caches.insert(0, (gha_map.configs, gha_map.edges, mapped, segments, config_index, edge_index))
    del caches[2:]
    return mapped, segments, config_index, edge_index, np.ones(len(mapped), bool), np.arange(E)


def _all_candidates_collide(gha_map, poses, bounds=(), exact=True) -> np.ndarray:
    """(len(poses),) True where every IK solution inside the limits collides (objects included).

    The capsules decide most solutions (certainly overlapping an object, or a former candidate clear of
    every object); the others are checked in two batches: first one per pose (preferring those clear of
    every object), then the other solutions of the poses still without a free one.
    """
    collision, arm, capsules = ensure_collision(gha_map)
    if len(poses) == 0:
        return np.zeros(0, dtype=bool)
    Q, valid = arm.ik_world(gha_map.poses[poses])
    Q = wrap_to_pi(np.asarray(Q, dtype=float))
    inside = nearest_equivalent(Q, Q, arm.lower, arm.upper)
    valid = np.asarray(valid, dtype=bool) & ~np.isnan(inside).any(axis=2)
    pose_of, slot_of = np.nonzero(valid)
    if len(pose_of) == 0:
        return np.ones(len(poses), dtype=bool)
    solutions = inside[pose_of, slot_of]
    sure = np.zeros(len(solutions), dtype=bool)
    clear = np.zeros(len(solutions), dtype=bool)
    if bounds and all(b is not None for b in bounds) and not capsules.exact_only:
        padding = float(collision.checker.GetPaddingMatrix().max())
        segments = capsules.segments_in_world(solutions)
        states = [capsules.classify(segments, b, padding) for b in bounds]
        sure = np.any([state == OVERLAP for state in states], axis=0)
        clear = np.all([state == CLEAR for state in states], axis=0)
    # Solutions certain to collide with an object need no query.
    pose_of, slot_of, solutions, clear = pose_of[~sure], slot_of[~sure], solutions[~sure], clear[~sure]
    if len(pose_of) == 0:
        return np.ones(len(poses), dtype=bool)
    has_free = np.zeros(len(poses), dtype=bool)
    if gha_map.ik_free_mask is not None:
        # A solution that was a candidate before, and that no object can reach, is still free; one that
        # was not collides with the scene anyway.
        was_free = (gha_map.ik_free_mask[poses][pose_of] >> slot_of.astype(np.uint8)) & 1 == 1
        has_free[pose_of[was_free & clear]] = True
        keep = was_free & ~has_free[pose_of]
        pose_of, solutions, clear = pose_of[keep], solutions[keep], clear[keep]
        if len(pose_of) == 0 or not exact:  # fast path: solutions near an object count as colliding
            return ~has_free
    # One query per pose first (the solutions clear of every object first), then the others.
    order = np.lexsort((~clear, pose_of))
    first = np.ones(len(order), dtype=bool)
    first[1:] = pose_of[order[1:]] != pose_of[order[:-1]]
    batch = order[first]
    has_free[pose_of[batch[collision.configs_free(solutions[batch])]]] = True
    rest = order[~first]
    rest = rest[~has_free[pose_of[rest]]]
    if len(rest):
        has_free[pose_of[rest[collision.configs_free(solutions[rest])]]] = True
    return ~has_free
