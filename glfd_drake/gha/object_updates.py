"""Objects added to a built map: what now collides leaves R*, and removing the object restores the map.

`update_for_object` adds a shape to the map's (padded) collision checker and removes from the map what now
collides with it, with exactly the R* a full certified re-check would give (see `GhaMap.update_for_object`).
What makes it cheap:

* configurations: only the new object's pairs can collide (the mapped configurations were free); the
  cached capsules of every mapped configuration (`_update_cache`, built once per map) clear most of them
  (`_ObjectClearance`); the others are decided as every certified check decides a configuration
  (`CertifiedMotionChecker.colliding_pairs`: bounds, Drake's exact distance where they cannot);
* edges: every stored edge keeps the certified pieces of its check (`edge_pieces`). Over a piece a
  geometry stays within its capsules at the piece's ends inflated by half its motion bound, so an
  object farther than the padding from all of them cannot fail the new pairs there: the edge stays free
  -- and a full certified re-check, which reaches the same pieces (its decisions depend on the
  configurations and pairs only), would pass them too. Per (edge, geometry) a box over those inflated
  capsules (`_EdgeBoxes`) finds the entries the object may reach, the pieces' distances from the ends'
  capsules clear most of those (`_ObjectClearance.pieces_passing`), and of the edges left only the ones
  joining two components of the cleared edges are checked (`_check_bridging_edges`), by a certified
  check that starts from their pieces and tests the new pairs there
  (`segments_free(..., start_leaves=...)`), whose answer is the full re-check's.

Each update keeps a snapshot of the map's arrays (`ObjectUpdate._previous`), so `remove_object` restores
the map exactly and re-applies the later objects. The functions work on a GhaMap passed in: its arrays
(read, and replaced through `GhaMap._state` / `GhaMap._restore`) and its object state (`_collision`, `_arm`,
`_objects`, `_update_caches`, `_edge_box_caches`). This module does not import the map class
(`glfd_drake.gha.region`), which imports it and delegates `update_for_object` / `remove_object` here.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import scipy.sparse
from scipy.sparse.csgraph import connected_components, minimum_spanning_tree

from glfd_drake.collision.certified_motion import CertifiedMotionChecker, sorted_unique
from glfd_drake.collision.clearance import CERTIFICATE_MARGIN
from glfd_drake.collision.distance_kernels import segment_box_distance_by_coordinate
from glfd_drake.errors import GlfdInputError
from glfd_drake.gha.edge_pieces import as_certificates, kept_pieces, select_pieces
from glfd_drake.gha.map_collision import make_map_collision_queries, map_motion_checker
from glfd_drake.gha.pose_class import PoseClass
from glfd_drake.gha.region_consistency import decides_every_edge, keep_guarantee_after_update
from glfd_drake.kinematics.ur import nearest_equivalent, wrap_to_pi

#: DH frame of the flange: a geometry fixed there sits where the TCP pose puts it, in every IK solution.
_FLANGE_FRAME = 6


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
        num_near_configs: mapped configurations the capsule index could not clear (decided by the bounds,
            or by Drake's exact distance).
        num_near_edges: stored edges (with both ends free) the inflated boxes could not clear.
        num_bridging_edges: of those, the ones joining two components of the cleared edges (checked).
        num_unverified_edges: the others, dropped from the roadmap unchecked (connectivity needs none).
        num_config_checks: Drake queries spent (exact pair distances and configuration checks).
        num_edge_checks: bridging edges whose certified check needed more than their stored pieces.
        seconds: wall time of the update.
        geometry_ids: the checker's GeometryIds of the object.
        stage_seconds: {stage: seconds} where the time went (setup, configurations, edges cleared, bridging
            edges, components, classes).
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
    geometry_ids: list = dataclasses.field(default_factory=list, repr=False)
    stage_seconds: dict = dataclasses.field(default_factory=dict, repr=False)


def ensure_collision(gha_map):
    """The collision queries (with their certified motion checker) and arm of the map's scenario.

    A built map keeps the padded checker and arm of its build; a loaded one makes them on its first
    object. Updates always decide with certified checks (a map built with sampled edge checks gets a
    motion checker here too).
    """
    if gha_map.scenario is None:
        raise GlfdInputError(
            "this map was loaded without its scenario; load it with GhaMap.load(path, scenario) to add objects"
        )
    if gha_map._arm is None:
        # Lazy: glfd_drake.scenario imports pydrake (about a second), which loading a map never needs.
        from glfd_drake.scenario import make_ur_arm

        gha_map._arm = make_ur_arm(gha_map.scenario)
    if gha_map._collision is None:
        gha_map._collision = make_map_collision_queries(gha_map.scenario, parallelize=True, arm=gha_map._arm)
    collision = gha_map._collision
    if collision.motion_checker is None:
        collision.motion_checker = map_motion_checker(
            collision.checker, gha_map._arm, gha_map.scenario.robot_model_instance
        )
    return collision, gha_map._arm, collision.motion_checker


def _proximity_geometry_ids(checker) -> set:
    """The ids (ints) of every proximity geometry in the checker's model."""
    from pydrake.geometry import Role  # lazy, see update_for_object

    inspector = checker.model_context().GetQueryObject().inspector()
    return {int(gid.get_value()) for gid in inspector.GetAllGeometryIds(Role.kProximity)}


def _drake_queries(motion: CertifiedMotionChecker) -> int:
    statistics = motion.statistics
    return int(statistics["num_drake_pairs"] + statistics["num_drake_config_checks"])


def _object_pairs(motion: CertifiedMotionChecker, geometry_ids) -> np.ndarray:
    """(P,) bool: the checker's pairs with the environment geometries `geometry_ids`."""
    wanted = {int(gid.get_value()) for gid in geometry_ids}
    environment = [
        index for index, gid in enumerate(motion.model.environment.geometry_id) if int(gid.get_value()) in wanted
    ]
    return motion.pairs_of_environment(environment)


def update_for_object(gha_map, shape, X_WO, name=None, edge_policy="bridging", exact=True) -> ObjectUpdate:
    """The work of `GhaMap.update_for_object` on `gha_map` (see there for what changes and the arguments).

    Returns:
        ObjectUpdate with what changed; it is also pushed on the map's object stack.
    """
    # Lazy: pydrake takes a quarter of a second to import, which loading a map never needs.
    from pydrake.math import RigidTransform

    start = time.perf_counter()
    collision, arm, motion = ensure_collision(gha_map)
    X = X_WO if isinstance(X_WO, RigidTransform) else RigidTransform(np.asarray(X_WO, dtype=float))
    if name is None:
        used = {update.name for update in gha_map._objects}
        name = next(f"object_{k}" for k in range(len(used) + 1) if f"object_{k}" not in used)
    if any(update.name == name for update in gha_map._objects):
        raise GlfdInputError(f"an object named '{name}' is already in the map; remove it first")
    if edge_policy not in ("bridging", "conservative"):
        raise GlfdInputError(f"edge_policy must be 'bridging' or 'conservative', got {edge_policy!r}")
    checker = collision.checker
    plant = checker.plant()
    # The geometries before the object, read from the checker (the motion checker re-reads its model once,
    # after the object is added: a move removed the object's old shape just before).
    ids_before = _proximity_geometry_ids(checker)
    cache = _update_cache(gha_map, motion)  # of the map as it is, without the object
    added = checker.AddCollisionShapeToFrame(name, plant.world_frame(), shape, X)
    if not added:
        raise GlfdInputError(f"the collision checker refused object '{name}' ({shape})")
    previous = gha_map._state()
    try:
        # One read of the checker with the object; the checks below change nothing in it.
        with motion.checker_unchanged():
            environment = motion.model.environment
            new_ids = [gid for gid in environment.geometry_id if int(gid.get_value()) not in ids_before]
            new_pairs = _object_pairs(motion, new_ids)
            queries_before = _drake_queries(motion)
            stages = {"setup": time.perf_counter() - start}
            mark = time.perf_counter()

            def stage(label):
                nonlocal mark
                now = time.perf_counter()
                stages[label] = now - mark
                mark = now

            edges = gha_map.edges
            bounds = _ObjectClearance(gha_map, motion, cache, new_pairs)
            # 1. Mapped configurations: only the new object's pairs can make them collide. Where the capsules'
            #    boxes keep clear of the object's box by more than the margin they cannot; the others are
            #    decided as every certified check decides a configuration.
            near_rows = np.flatnonzero(bounds.near_poses())
            near_poses = cache.mapped[near_rows]
            tool_overlap = np.zeros(gha_map.num_poses, dtype=bool)
            colliding = np.zeros(0, dtype=np.int64)
            # A geometry fixed to the flange sits where the TCP pose puts it, whatever the IK solution: if it
            # collides with the object, every solution of the pose does (class 2).
            flange_column = motion.model.robot.frame[bounds.robot_of] == _FLANGE_FRAME
            if len(near_poses):
                # Entries whose inscribed capsule (cached, no kinematics) overlaps the object collide for certain
                # -- as every certified check would find; the other near poses are decided by the checker.
                rows, columns = np.nonzero(bounds.pose_clearance[near_rows] <= CERTIFICATE_MARGIN)
                certain = motion.bounds.certainly_colliding_environment(
                    cache.inscribed_ends[near_rows[rows], bounds.robot_of[columns]], bounds.columns[columns]
                )
                certain_row = np.zeros(len(near_rows), dtype=bool)
                certain_row[rows[certain]] = True
                tool_overlap[near_poses[rows[certain & flange_column[columns]]]] = True
                ask = np.flatnonzero(~certain_row)
                hits = motion.colliding_pairs(gha_map.configs[near_poses[ask]], new_pairs, use_drake=exact)
                hit_rows = ask[hits.any(axis=1)]
                colliding = np.sort(near_poses[np.concatenate([np.flatnonzero(certain_row), hit_rows])])
                Pe = len(motion.model.environment_pairs)
                flange_pair = np.zeros(motion.num_pairs, dtype=bool)
                flange_pair[:Pe] = motion.model.robot.frame[motion.model.environment_pairs[:, 0]] == _FLANGE_FRAME
                tool_overlap[near_poses[ask[hits[:, flange_pair].any(axis=1)]]] = True
            is_colliding = np.zeros(gha_map.num_poses, dtype=bool)
            is_colliding[colliding] = True
            stage("configurations")
            # 2. Stored edges: those touching a colliding pose go; the others are cleared when none of their
            #    geometries' boxes over their certified pieces (`_edge_boxes`) comes near the object, else
            #    uncertain. Uncertain edges are checked only where they join two components of the cleared
            #    edges; that gives exactly the connectivity of a full re-check (an uncertain edge inside a
            #    component cannot change it).
            drop = is_colliding[edges[:, 0]] | is_colliding[edges[:, 1]]
            entry_edges, entry_columns = bounds.near_entries(cache.edge_boxes())
            keep_entry = ~drop[entry_edges]
            entry_edges, entry_columns = entry_edges[keep_entry], entry_columns[keep_entry]
            # Most entries the boxes could not clear are cleared piece by piece from the ends' capsules.
            passing_pieces, failing_breaks = bounds.pieces_passing(entry_edges, entry_columns)
            offsets = gha_map.edge_pieces[0]
            # Per edge, its pieces that may fail (their first breaks, sorted and unique: each names one edge).
            failing_pieces = np.bincount(
                np.searchsorted(offsets, failing_breaks, side="right") - 1, minlength=len(edges)
            ).astype(np.int64)
            near_edge = failing_pieces > 0
            cleared = ~near_edge & ~drop & ~cache.uncertified
            uncertain = np.flatnonzero(~drop & ~cleared)
            keep = cleared.copy()
            new_pieces = {}
            edge_checks = [0]

            def check_edges(batch):
                free, pieces, needed_more = _certified_edges(
                    gha_map, batch, new_pairs, motion, exact, passing_pieces, cache.uncertified
                )
                edge_checks[0] += needed_more
                new_pieces.update(pieces)
                return free

            stage("edges cleared")
            bridging, component = np.zeros(0, dtype=np.int64), None
            if edge_policy == "bridging":
                bridging, component = _check_bridging_edges(
                    gha_map, edges, keep, drop, uncertain, failing_pieces, check_edges
                )
            unverified = np.setdiff1d(uncertain, bridging, assume_unique=True)
            if decides_every_edge(gha_map, edge_policy) and len(unverified):
                # The neighbour guarantee (region_consistency): every pair inside a subspace is decided.
                free = check_edges(unverified)
                keep[unverified[free]], drop[unverified[~free]] = True, True
                bridging, unverified = np.concatenate([bridging, unverified]), unverified[:0]
            removed_edges = edges[~keep]
            kept_index = np.flatnonzero(keep)

            stage("bridging edges")
            # 3. Each subspace keeps its largest connected component.
            subspace = gha_map.subspace.copy()
            subspace[colliding] = -1
            kept_edges = edges[kept_index]
            # The bridging check's last components are those of the kept edges: edges decided after it (the
            # neighbour guarantee's) lie inside its components, so the partition and its labels are the same.
            if component is None:
                component = _components(gha_map.num_poses, kept_edges)
            members = np.flatnonzero(subspace >= 0)
            if len(members):
                combined, counts = np.unique(
                    subspace[members] * gha_map.num_poses + component[members], return_counts=True
                )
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
            subspace = keep_guarantee_after_update(gha_map, subspace, kept_edges)
            in_subspace = subspace >= 0
            kept_index = kept_index[in_subspace[kept_edges[:, 0]] & in_subspace[kept_edges[:, 1]]]
            kept_edges = edges[kept_index]
            was_rechecked = np.zeros(len(edges), dtype=bool)
            was_rechecked[np.fromiter(new_pieces, dtype=np.int64, count=len(new_pieces))] = True
            rechecked = kept_index[was_rechecked[kept_index]]
            kept = kept_pieces(
                gha_map.edge_pieces, kept_index, rechecked, _certificates_of([new_pieces[int(e)] for e in rechecked])
            )
            sizes = np.bincount(subspace[in_subspace], minlength=max(int(gha_map.subspace.max()) + 1, 1))
            region_id = gha_map._region_id()
            if len(sizes) and (region_id < 0 or sizes[region_id] < sizes.max()):
                region_id = int(np.argmax(sizes))
            region = (subspace == region_id) & in_subspace if region_id >= 0 else np.zeros_like(gha_map.region)

            stage("components")
            # 4. Classes.
            pose_class = gha_map.pose_class.copy()
            left_subspace = (gha_map.subspace >= 0) & ~in_subspace
            pose_class[(left_subspace | (gha_map.region & ~region)) & ~region] = PoseClass.LARGE_CONFIGURATION_CHANGE
            if len(colliding):
                object_ids = [gid for update in gha_map._objects for gid in update.geometry_ids] + new_ids
                undecided = colliding[~tool_overlap[colliding]]
                pose_class[colliding[tool_overlap[colliding]]] = PoseClass.COLLISION
                pose_class[undecided[_all_candidates_collide(gha_map, undecided, object_ids, exact)]] = (
                    PoseClass.COLLISION
                )
            pose_class[region] = PoseClass.REPRODUCIBLE
            configs = gha_map.configs.copy()
            configs[~in_subspace] = np.nan

            stage("classes")
            removed = np.flatnonzero(gha_map.region & ~region)
            changed = np.flatnonzero(pose_class != gha_map.pose_class)
            gha_map._restore(
                dict(
                    configs=configs,
                    subspace=subspace,
                    region=region,
                    pose_class=pose_class,
                    edges=kept_edges,
                    edge_pieces=kept,
                )
            )
            _derive_cache(gha_map, motion, cache, kept_index, rechecked)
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
                num_config_checks=int(_drake_queries(motion) - queries_before),
                num_edge_checks=int(edge_checks[0]),
                seconds=time.perf_counter() - start,
                stage_seconds=stages,
                shape=shape,
                _previous=previous,
                edge_policy=edge_policy,
                exact=exact,
                geometry_ids=new_ids,
            )
            gha_map._objects.append(update)
    except BaseException:
        # Leave the checker and the map as they were: no half-applied object.
        checker.RemoveAllAddedCollisionShapes(name)
        gha_map._restore(previous)
        raise
    return update


def _certificates_of(break_lists):
    """The `SegmentCertificates` of free motions with the given fractions (one array per motion)."""
    counts = np.array([len(b) for b in break_lists], dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    breaks = np.concatenate(break_lists) if break_lists else np.zeros(0)
    return as_certificates((offsets, breaks), np.arange(len(break_lists)))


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


def move_object(gha_map, name, X_WO) -> ObjectUpdate:
    """The work of `GhaMap.move_object`: the object `name` at its new place X_WO, reusing its last update.

    The object's update kept the map state before it (`ObjectUpdate._previous`, the object-free state of
    the map when it is the newest object) and that state's caches (capsules of the mapped configurations,
    boxes over the edges' pieces). A move restores that state -- so what only the old place touched comes
    back as it was without the object -- and applies the object at its new place from it: what the new
    place touches is decided as in `update_for_object` (bounds first, certified checks where they cannot
    tell), with the caches of the restored state, which the move does not rebuild. The result is the
    update of the object-free state at the new place, i.e. exactly a full certified re-check with the
    object there. An object that is not the newest is removed and re-added (`remove_object`: the later
    objects are re-applied), so it becomes the newest. The newest object moved to exactly where it is
    already changes nothing: its update is returned as it is.

    Returns:
        The object's new `ObjectUpdate` (it replaces the old one on the map's object stack).
    """
    position = next((i for i, update in enumerate(gha_map._objects) if update.name == name), None)
    if position is None:
        raise GlfdInputError(
            f"no object named '{name}' in the map to move (objects: {[update.name for update in gha_map._objects]})"
        )
    old = gha_map._objects[position]
    X_new = X_WO.GetAsMatrix4() if hasattr(X_WO, "GetAsMatrix4") else np.asarray(X_WO, dtype=float)
    if position == len(gha_map._objects) - 1 and np.array_equal(X_new, old.X_WO):
        return old  # not moved (a tracker streaming a still object): the map is already its update there
    if position < len(gha_map._objects) - 1:
        remove_object(gha_map, name)
        return update_for_object(gha_map, old.shape, X_WO, name=name, edge_policy=old.edge_policy, exact=old.exact)
    collision, _, _ = ensure_collision(gha_map)
    placed = gha_map._state()
    collision.checker.RemoveAllAddedCollisionShapes(name)
    gha_map._restore(old._previous)
    gha_map._objects.pop()
    try:
        return update_for_object(gha_map, old.shape, X_WO, name=name, edge_policy=old.edge_policy, exact=old.exact)
    except BaseException:
        # The object stays where it was (its shape again in the checker, the map as it was with it).
        from pydrake.math import RigidTransform  # lazy, see update_for_object

        motion = collision.motion_checker
        collision.checker.RemoveAllAddedCollisionShapes(name)
        motion.sync()
        before = {int(gid.get_value()) for gid in motion.model.environment.geometry_id}
        collision.checker.AddCollisionShapeToFrame(
            name, collision.checker.plant().world_frame(), old.shape, RigidTransform(old.X_WO)
        )
        motion.sync()
        old.geometry_ids = [gid for gid in motion.model.environment.geometry_id if int(gid.get_value()) not in before]
        gha_map._restore(placed)
        gha_map._objects.append(old)
        raise


def _check_bridging_edges(gha_map, edges, keep, drop, uncertain, failing_pieces, check_edges) -> np.ndarray:
    """Checks uncertain edges until none joins two components of the kept edges (updates keep/drop).

    Each round checks, in one batch, a spanning forest of the graph whose nodes are the current
    components and whose edges are the uncertain edges between them (one edge per component pair);
    free edges join their components, colliding ones are dropped. When no uncertain edge joins two
    components, the kept edges connect exactly what all free edges would connect.

    Any forest gives the same connectivity; the cheapest to check is chosen: per component pair the edge
    with fewest pieces the bounds could not pass (`failing_pieces`), which the check starts from, then the
    shortest motion.

    Args:
        failing_pieces: (E,) per edge, its stored pieces the bounds could not pass for the object.
        check_edges: callable(edge indices (B,)) -> (B,) bool, True where the edge's motion is free.

    Returns:
        (the indices of the edges checked, the component of every pose under the kept edges at the end, or
        None when no edge was uncertain).
    """
    N = gha_map.num_poses
    remaining = uncertain
    checked = []
    component = _components(N, edges[keep]) if len(remaining) else None
    while len(remaining):
        ca, cb = component[edges[remaining, 0]], component[edges[remaining, 1]]
        remaining = remaining[ca != cb]
        if len(remaining) == 0:
            break
        low = np.minimum(ca[ca != cb], cb[ca != cb])
        high = np.maximum(ca[ca != cb], cb[ca != cb])
        # The cheapest spanning forest: per component pair its edge with fewest failing pieces (then the
        # shortest), then a minimum spanning tree over the components weighted by those costs.
        length = np.abs(gha_map.configs[edges[remaining, 1]] - gha_map.configs[edges[remaining, 0]]).sum(axis=1)
        cost = failing_pieces[remaining] + length / (1.0 + length.max(initial=0.0))  # pieces first, then length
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
        component = _merged_components(component, edges[batch[free]])
        remaining = np.setdiff1d(remaining, batch, assume_unique=True)
    return (np.concatenate(checked) if checked else np.zeros(0, dtype=np.int64)), component


def _components(num_poses, edges) -> np.ndarray:
    """(N,) connected-component label of every pose under the undirected edges (E,2).

    The labels number the components in the order of their smallest pose (`connected_components`), so
    they depend on the partition only; edges sorted by their first pose (a map's are) make the sparse
    graph's rows directly, without a conversion."""
    shape = (num_poses, num_poses)
    if len(edges) and np.all(edges[1:, 0] >= edges[:-1, 0]):
        rows = np.zeros(num_poses + 1, dtype=np.int64)
        np.cumsum(np.bincount(edges[:, 0], minlength=num_poses), out=rows[1:])
        graph = scipy.sparse.csr_matrix((np.ones(len(edges)), edges[:, 1], rows), shape=shape)
    else:
        graph = scipy.sparse.coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=shape)
    return connected_components(graph, directed=False)[1]


def _merged_components(component, joining_edges) -> np.ndarray:
    """The labels `_components` gives once `joining_edges` (E,2) are added to the edges of `component`, from a
    graph over the components only (a few edges instead of the whole map's).

    `connected_components` numbers components in the order of their smallest pose; the graph over the old
    labels numbers the merged ones in the order of their smallest old label, which is the same order: the
    labels are identical to a recomputation's.
    """
    if len(joining_edges) == 0:
        return component
    count = int(component.max()) + 1
    between = component[joining_edges]
    graph = scipy.sparse.coo_matrix((np.ones(len(between)), (between[:, 0], between[:, 1])), shape=(count, count))
    return connected_components(graph, directed=False)[1][component]


@dataclasses.dataclass
class _UpdateCache:
    """What updates of one map state share (built once, reused by every update of that state and of the
    states later updates derive from it: fewer mapped poses and edges, the same configurations).

    Attributes:
        mapped: (n,) the poses mapped when the cache was built; live (n,) bool: still mapped now.
        row_of_pose: (N,) row of each pose in `mapped`, -1 for the others.
        capsule_ends: (n,G,2,3) world ends of every robot geometry's enclosing capsule at those poses.
        capsule_lo, capsule_hi: (n,G,3) the capsules' axis-aligned boxes; whole_lo, whole_hi (n,3) their union.
        inscribed_ends: (n,G,2,3) world ends of every robot geometry's inscribed capsule (certain collisions).
        memo: arrays derived from these for the updates of one object shape (its moves ask again and again),
            kept with the cache.
        edge_boxes: callable returning the `_EdgeBoxes` of the current edges (built or derived on first use).
        uncertified: (E,) bool, current edges whose pieces are not a certificate (a map built with sampled
            edge checks): never cleared without a check from scratch.
    """

    mapped: np.ndarray
    live: np.ndarray
    row_of_pose: np.ndarray
    capsule_ends: np.ndarray
    capsule_lo: np.ndarray
    capsule_hi: np.ndarray
    whole_lo: np.ndarray
    whole_hi: np.ndarray
    inscribed_ends: np.ndarray
    edge_boxes: object
    uncertified: np.ndarray
    memo: dict = dataclasses.field(default_factory=dict, repr=False)


def _update_cache(gha_map, motion: CertifiedMotionChecker) -> _UpdateCache:
    """The capsules of the mapped configurations and the edges' motion bounds (see `_UpdateCache`),
    cached per map state."""
    caches = gha_map.__dict__.setdefault("_update_caches", [])
    N = gha_map.num_poses
    entry = next((e for e in caches if e["configs"] is gha_map.configs), None)
    if entry is None:
        for candidate in caches:
            # A state derived from a cached one by object updates: fewer mapped poses, same configurations.
            mapped = candidate["mapped"]
            live = gha_map.subspace[mapped] >= 0
            if (
                len(candidate["configs"]) == N
                and np.count_nonzero(live) == np.count_nonzero(gha_map.subspace >= 0)
                and np.array_equal(candidate["configs"][mapped[live]], gha_map.configs[mapped[live]])
            ):
                entry = candidate
                break
    if entry is None:
        mapped = np.flatnonzero(gha_map.subspace >= 0)
        ends = motion.bounds.capsules_world(motion.bounds.poses(gha_map.configs[mapped]))  # (n,G,2,3)
        radius = motion.bounds.capsule_radius[None, :, None]
        row_of_pose = np.full(N, -1, dtype=np.int64)
        row_of_pose[mapped] = np.arange(len(mapped))
        entry = dict(
            configs=gha_map.configs,
            mapped=mapped,
            row_of_pose=row_of_pose,
            capsule_ends=ends,
            capsule_lo=ends.min(axis=2) - radius,
            capsule_hi=ends.max(axis=2) + radius,
        )
        entry["whole_lo"], entry["whole_hi"] = entry["capsule_lo"].min(axis=1), entry["capsule_hi"].max(axis=1)
        entry["inscribed_ends"] = motion.bounds.poses(gha_map.configs[mapped]).inscribed()  # (n,G,2,3)
        caches.insert(0, entry)
        del caches[2:]
    edges = gha_map.edges
    if gha_map.edge_pieces is None:
        _certify_stored_edges(gha_map, motion)
    boxes = gha_map.__dict__.setdefault("_edge_box_caches", [])

    def edge_boxes():
        found = next((b for b in boxes if b.edges is edges), None)
        if found is None:
            found = _EdgeBoxes(edges, *_edge_boxes(gha_map, motion, np.arange(len(edges))))
            boxes.insert(0, found)
            _forget_old_boxes(boxes)
        return found.materialised(gha_map, motion)

    uncertified = np.zeros(len(edges), dtype=bool)
    known = gha_map.__dict__.get("_uncertified_edges")
    if known is not None and len(known) and len(edges):
        uncertified = np.isin(edges[:, 0] * N + edges[:, 1], known[:, 0] * N + known[:, 1])
    live = gha_map.subspace[entry["mapped"]] >= 0
    return _UpdateCache(
        entry["mapped"],
        live,
        entry["row_of_pose"],
        entry["capsule_ends"],
        entry["capsule_lo"],
        entry["capsule_hi"],
        entry["whole_lo"],
        entry["whole_hi"],
        entry["inscribed_ends"],
        edge_boxes,
        uncertified,
        entry.setdefault("memo", {}),
    )


def _edge_boxes(gha_map, motion: CertifiedMotionChecker, edge_indices):
    """(lo, hi) (K,G,3) float32: per edge of `edge_indices` and robot geometry, a box around the geometry
    over the edge.

    Over a certified piece t0 -> t1 every point of geometry g moves at most D_g = r[g] . |q1 - q0|
    (`MotionBounds`), so until the middle of the piece g stays within D_g / 2 of g(t0) and after it within
    D_g / 2 of g(t1): inside the capsules at both ends inflated by D_g / 2. The box covers those over all
    pieces, rounded outward by 10 micrometres (float32 resolution near 2 m is 0.24 um).
    """
    edges = gha_map.edges[edge_indices]
    K, G = len(edges), len(motion.model.robot)
    bounds = motion.bounds
    radii = motion.motion.geometry_radii  # (G,6)
    capsule_radius = bounds.capsule_radius
    edge_lo = np.empty((K, G, 3), dtype=np.float32)
    edge_hi = np.empty((K, G, 3), dtype=np.float32)
    Q_a, Q_b = gha_map.configs[edges[:, 0]], gha_map.configs[edges[:, 1]]
    for chunk in np.array_split(np.arange(K), max(1, K // 2000)):
        if len(chunk) == 0:
            continue
        offsets, breaks = select_pieces(gha_map.edge_pieces, np.asarray(edge_indices)[chunk])
        counts = np.diff(offsets)
        edge_of = np.repeat(np.arange(len(chunk)), counts)
        # The configuration at every break (the ends are the edge's own), one FK each, as the check has them.
        q = Q_a[chunk][edge_of] + breaks[:, None] * (Q_b[chunk] - Q_a[chunk])[edge_of]
        q[offsets[:-1]] = Q_a[chunk]
        q[offsets[1:] - 1] = Q_b[chunk]
        ends = bounds.capsules_world(bounds.poses(q))  # (B,G,2,3)
        node_lo, node_hi = ends.min(axis=2), ends.max(axis=2)  # (B,G,3)
        first = np.ones(len(breaks), dtype=bool)
        first[offsets[1:] - 1] = False  # a piece starts at every break but the last of its edge
        piece = np.flatnonzero(first)
        inflate = 0.5 * np.abs(q[piece + 1] - q[piece]) @ radii.T + capsule_radius[None, :]  # (pieces,G)
        lo = np.minimum(node_lo[piece], node_lo[piece + 1]) - inflate[..., None]
        hi = np.maximum(node_hi[piece], node_hi[piece + 1]) + inflate[..., None]
        piece_starts = np.searchsorted(piece, offsets[:-1])
        edge_lo[chunk] = np.minimum.reduceat(lo, piece_starts, axis=0) - 1e-5
        edge_hi[chunk] = np.maximum.reduceat(hi, piece_starts, axis=0) + 1e-5
    return edge_lo, edge_hi


class _EdgeBoxes:
    """Per edge and robot geometry, a box around the geometry over the edge (`_edge_boxes`), stored per
    geometry and coordinate (lo[g, i], hi[g, i]: (E,) float32), which is what a scan for one object reads.

    A state made by an update holds its parent's boxes and what changed; they are put together only if
    an update of that state asks for them (placement search never does: it removes every object again).
    """

    def __init__(self, edges, lo=None, hi=None, parent=None, kept_index=None, rechecked=None):
        self.edges = edges
        self.num_edges = len(edges)
        self._parts = (parent, kept_index, rechecked)
        if lo is not None:
            self._set(lo, hi)

    def _set(self, lo, hi) -> None:
        self.lo = np.ascontiguousarray(np.transpose(lo, (1, 2, 0)))  # (G,3,E): one contiguous row per coordinate
        self.hi = np.ascontiguousarray(np.transpose(hi, (1, 2, 0)))
        self._parts = None
        self._union = None

    @property
    def union_lo(self) -> np.ndarray:
        """(G,3) per geometry, the box around all its edge boxes (lower corner): an object outside it is
        near none of them."""
        return self._unions()[0]

    @property
    def union_hi(self) -> np.ndarray:
        """(G,3) the upper corner of `union_lo`'s boxes."""
        return self._unions()[1]

    def _unions(self):
        if self._union is None:
            empty = self.num_edges == 0
            self._union = (
                np.full(self.lo.shape[:2], np.inf, np.float32) if empty else self.lo.min(axis=2),
                np.full(self.hi.shape[:2], -np.inf, np.float32) if empty else self.hi.max(axis=2),
            )
        return self._union

    def boxes_of(self, edge_indices):
        """(lo, hi) (K,G,3) of some edges."""
        return np.transpose(self.lo[:, :, edge_indices], (2, 0, 1)), np.transpose(
            self.hi[:, :, edge_indices], (2, 0, 1)
        )

    def materialised(self, gha_map, motion) -> _EdgeBoxes:
        if self._parts is not None:
            parent, kept_index, rechecked = self._parts
            lo, hi = parent.boxes_of(kept_index)
            lo, hi = lo.copy(), hi.copy()
            changed = np.flatnonzero(np.isin(kept_index, rechecked))
            if len(changed):
                lo[changed], hi[changed] = _edge_boxes(gha_map, motion, changed)
            self._set(lo, hi)
        return self


def _forget_old_boxes(boxes) -> None:
    """Keeps the newest states' boxes and the oldest one's (the map as built or loaded, which every
    `remove_object` of a placement search returns to)."""
    if len(boxes) > 5:
        del boxes[4:-1]


def _derive_cache(gha_map, motion, cache: _UpdateCache, kept_index, rechecked) -> None:
    """Registers the edge boxes of the map's new state (after an update): derived lazily from the parent's
    (kept edges; those whose pieces the update changed are computed again), see `_EdgeBoxes`."""
    boxes = gha_map.__dict__.setdefault("_edge_box_caches", [])
    parent = cache.edge_boxes()
    boxes.insert(0, _EdgeBoxes(gha_map.edges, parent=parent, kept_index=kept_index, rechecked=rechecked))
    _forget_old_boxes(boxes)


def _certify_stored_edges(gha_map, motion: CertifiedMotionChecker) -> None:
    """Gives a map built with sampled edge checks the certified pieces of its edges (once, before its
    first object). An edge that is not certifiable (the sampled check let a collision through) gets the
    single piece [0, 1] and is marked uncertified, so that updates check it from scratch."""
    edges = gha_map.edges
    q_a, q_b = gha_map.configs[edges[:, 0]], gha_map.configs[edges[:, 1]]
    certificates = motion.segments_free(q_a, q_b, endpoints_known_free=True, keep_leaves=True)
    lists = [
        certificates.leaf_breaks[certificates.leaf_offsets[e] : certificates.leaf_offsets[e + 1]]
        if certificates.free[e]
        else np.array([0.0, 1.0])
        for e in range(len(edges))
    ]
    counts = np.array([len(b) for b in lists], dtype=np.int64)
    gha_map.edge_pieces = (np.concatenate([[0], np.cumsum(counts)]), np.concatenate(lists) if lists else np.zeros(0))
    gha_map.__dict__["_uncertified_edges"] = edges[~certificates.free]


class _ObjectClearance:
    """Lower bounds of the new object's pairs' clearances from the cached capsules and boxes (no kinematics).

    For each mapped pose and pair (g, o) of the object: the distance between g's capsule box and o's box,
    minus the padding (`pose_clearance`), replaced by the exact capsule-box distance where that decides
    more (`near_poses`). Any certified check's clearance of the pair is at least these.
    """

    def __init__(self, gha_map, motion: CertifiedMotionChecker, cache: _UpdateCache, new_pairs):
        model = motion.model
        Pe = len(model.environment_pairs)
        self.columns = np.flatnonzero(new_pairs[:Pe])
        self.robot_of = model.environment_pairs[self.columns, 0]
        other = model.environment_pairs[self.columns, 1]
        environment = model.environment
        self.R_o, self.p_o = environment.X_WO[other, :3, :3], environment.X_WO[other, :3, 3]
        self.half_o = environment.half[other]
        self.halfspace = environment.is_halfspace[other]
        self.padding = model.environment_padding[self.columns]
        reach = np.einsum("pij,pj->pi", np.abs(self.R_o), self.half_o)
        self.lo_o = np.where(self.halfspace[:, None], -np.inf, self.p_o - reach)  # (pairs,3) world boxes
        self.hi_o = np.where(self.halfspace[:, None], np.inf, self.p_o + reach)
        # Box-box distances (n, pairs), computed where the pose's whole arm box comes within the margin of the
        # objects' box (elsewhere the whole box's distance bounds every pair; exact distances replace it
        # where a decision needs more, `_exact`).
        reach = (float(self.padding.max()) if len(self.padding) else 0.0) + CERTIFICATE_MARGIN
        whole_gap = np.maximum(
            np.maximum(cache.whole_lo - self.hi_o.max(axis=0), self.lo_o.min(axis=0) - cache.whole_hi), 0.0
        )
        whole = np.sqrt(np.einsum("nk,nk->n", whole_gap, whole_gap))
        is_near = whole <= reach
        near = np.flatnonzero(is_near)
        key = ("capsule boxes of the geometries by axis", self.robot_of.tobytes())
        if key not in cache.memo:  # (3, pairs, n): the boxes of the geometries paired with the object
            cache.memo[key] = tuple(
                np.ascontiguousarray(np.transpose(boxes[:, self.robot_of], (2, 1, 0)))
                for boxes in (cache.capsule_lo, cache.capsule_hi)
            )
        lo, hi = cache.memo[key]
        # Most poses are near an object in the workspace: then every row is measured and the whole box's
        # bound kept where it is not near (a gather of the near rows' boxes costs more than the rest).
        gather = len(near) <= len(whole) // 2
        if gather:
            lo, hi = lo[:, :, near], hi[:, :, near]
        squared = None
        for axis in (0, 2, 1):  # the order einsum("npk,npk->np") sums the axes in (these are its values)
            gap = np.subtract(lo[axis], self.hi_o[:, axis, None])
            np.maximum(gap, np.subtract(self.lo_o[:, axis, None], hi[axis]), out=gap)
            np.maximum(gap, 0.0, out=gap)
            gap *= gap
            squared = gap if squared is None else np.add(squared, gap, out=squared)
        boxes = np.sqrt(squared, out=squared).T - self.padding  # (near or all poses, pairs)
        if gather:
            self.pose_clearance = np.repeat(whole[:, None], len(self.columns), axis=1) - self.padding
            self.pose_clearance[near] = boxes
        else:
            self.pose_clearance = np.where(is_near[:, None], boxes, whole[:, None] - self.padding)
        self.pose_clearance = np.ascontiguousarray(self.pose_clearance)  # (pieces_passing reads it flat)
        self._is_exact = np.zeros(self.pose_clearance.shape, dtype=bool)  # entries `_exact` raised already
        self.gha_map, self.motion, self.cache = gha_map, motion, cache

    def near_poses(self) -> np.ndarray:
        """(n,) bool over the cached poses: still mapped and possibly colliding with the object (a pair's
        bound, exact capsule-box distance where the boxes were not enough, is not above the margin)."""
        rows, columns = np.nonzero(self.cache.live[:, None] & (self.pose_clearance <= CERTIFICATE_MARGIN))
        if len(rows):
            self._exact(rows, columns)
        return self.cache.live & (self.pose_clearance <= CERTIFICATE_MARGIN).any(axis=1)

    def near_entries(self, boxes) -> tuple[np.ndarray, np.ndarray]:
        """(edges, columns): the (edge, object pair) entries whose geometry's box over the edge
        (`_EdgeBoxes`) overlaps the object's box grown by the padding and margin (a superset of the
        boxes within that distance; six comparisons per box)."""
        if boxes.num_edges == 0 or len(self.columns) == 0:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        found_edges, found_columns = [], []
        for column, g in enumerate(self.robot_of):
            reach = self.padding[column] + CERTIFICATE_MARGIN
            lo_o = (self.lo_o[column] - reach).astype(np.float32)
            hi_o = (self.hi_o[column] + reach).astype(np.float32)
            if np.any(boxes.union_lo[g] > hi_o) or np.any(boxes.union_hi[g] < lo_o):
                continue  # not even the box around all of g's edge boxes comes near the object
            lo, hi = boxes.lo[g], boxes.hi[g]
            overlap = (lo[0] <= hi_o[0]) & (hi[0] >= lo_o[0])
            for axis in (1, 2):
                overlap &= (lo[axis] <= hi_o[axis]) & (hi[axis] >= lo_o[axis])
            near = np.flatnonzero(overlap)
            found_edges.append(near)
            found_columns.append(np.full(len(near), column, dtype=np.int64))
        if not found_edges:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        return np.concatenate(found_edges), np.concatenate(found_columns)

    def _exact(self, rows, columns) -> None:
        """Replaces the box bounds of pose entries (rows, columns) by the exact capsule-box distances."""
        key = sorted_unique(rows * len(self.columns) + columns)
        key = key[~self._is_exact.reshape(-1)[key]]  # each entry once (near_poses and pieces_passing ask)
        self._is_exact.reshape(-1)[key] = True
        rows, columns = key // len(self.columns), key % len(self.columns)
        g = self.robot_of[columns]
        offset = self.cache.capsule_ends[rows, g] - self.p_o[columns][:, None]  # (K,2,3)
        R = self.R_o[columns]
        # The ends in the object's frame, coordinate-major ((2,3,K): end, axis), each coordinate summed
        # x_0 R_0i + x_1 R_1i + x_2 R_2i in that order (as einsum("knj,kji->kni") does).
        local = np.empty((2, 3, len(rows)))
        for n in range(2):
            for i in range(3):
                value = offset[:, n, 0] * R[:, 0, i]
                value += offset[:, n, 1] * R[:, 1, i]
                value += offset[:, n, 2] * R[:, 2, i]
                local[n, i] = value
        distance = segment_box_distance_by_coordinate(local[0], local[1], self.half_o[columns].T)
        distance = np.where(self.halfspace[columns], np.minimum(local[0, 2], local[1, 2]), distance)
        self.pose_clearance[rows, columns] = np.maximum(
            self.pose_clearance[rows, columns], distance - self.motion.bounds.capsule_radius[g] - self.padding[columns]
        )

    def pieces_passing(self, entry_edges, entry_columns) -> tuple[np.ndarray, np.ndarray]:
        """((K,) bool over the map's piece breaks: False where the piece starting there may fail one of the
        entries (edge, object pair) given -- the other entries pass everywhere; the sorted breaks where it
        is False).

        The capsule of geometry g moves at most Dc = c[g] . |dq| over the whole edge
        (`MotionBounds.capsule_radii`), so at fraction t the pair's clearance is at least
        L(t) = max(d_a - t Dc, d_b - (1 - t) Dc), d_a and d_b its bounds at the edge's ends (exact
        capsule-box distances here). A certified check passes a piece t0 -> t1 for the pair when its
        clearances at the ends are positive and sum to more than (t1 - t0) D plus the margin, D = r[g] . |dq|
        the pair's motion bound over the edge -- which L guarantees, the check's own bounds being at
        least the capsule's.
        """
        gha_map, cache = self.gha_map, self.cache
        offsets, breaks = gha_map.edge_pieces
        passing = np.ones(len(breaks), dtype=bool)
        if len(entry_edges) == 0:
            return passing, np.zeros(0, dtype=np.int64)
        edges = gha_map.edges[entry_edges]
        rows_a, rows_b = cache.row_of_pose[edges[:, 0]], cache.row_of_pose[edges[:, 1]]
        g = self.robot_of[entry_columns]
        per_edge = _edge_motions(gha_map)
        dq = per_edge.dq[entry_edges]
        D = np.einsum("kj,kj->k", dq, self.motion.motion.geometry_radii[g])
        Dc = np.einsum("kj,kj->k", dq, self.motion.motion.capsule_radii[g])
        rounding = 1e-9 * (D + Dc) + 1e-12  # the check computes the same sums with other roundings
        piece_counts = per_edge.piece_counts[entry_edges]
        # The longest piece of each entry's edge: L(t) >= (d_a + d_b - Dc) / 2 everywhere, so an entry
        # passes on every piece when that and twice that minus its longest piece's D do.
        longest = per_edge.longest[entry_edges]
        # The entries' bounds at the edge's ends, as positions in the (flat) pose_clearance, which _exact raises.
        clearance = self.pose_clearance.reshape(-1)
        flat_a = rows_a * len(self.columns) + entry_columns
        flat_b = rows_b * len(self.columns) + entry_columns

        def entries_pass(entries):
            d_a, d_b = clearance.take(flat_a[entries]), clearance.take(flat_b[entries])
            low = 0.5 * (d_a + d_b - Dc[entries]) - 2.0 * rounding[entries]
            return (low > 0.0) & (
                2.0 * low - longest[entries] * D[entries] - CERTIFICATE_MARGIN - rounding[entries] > 0.0
            )

        def piece_passes(entries):
            """(pieces' first breaks, passes) of every piece of the given entries."""
            counts = piece_counts[entries]
            first_break = np.arange(counts.sum()) + np.repeat(
                offsets[entry_edges[entries]] - (np.cumsum(counts) - counts), counts
            )
            t0, t1 = breaks[first_break], breaks[first_break + 1]
            # Per entry first, then spread over its pieces (the same values as gathering per piece).
            d_a = np.repeat(clearance.take(flat_a[entries]), counts)
            d_b = np.repeat(clearance.take(flat_b[entries]), counts)
            Dc_k, rounding_k = np.repeat(Dc[entries], counts), np.repeat(rounding[entries], counts)

            def lower_bound(t):  # max(d_a - t Dc, d_b - (1 - t) Dc) - rounding, the same operations in place
                from_a = t * Dc_k
                np.subtract(d_a, from_a, out=from_a)
                from_b = 1.0 - t
                np.multiply(from_b, Dc_k, out=from_b)
                np.subtract(d_b, from_b, out=from_b)
                np.maximum(from_a, from_b, out=from_a)
                return np.subtract(from_a, rounding_k, out=from_a)

            L0, L1 = lower_bound(t0), lower_bound(t1)
            gap = L0 + L1
            length = np.subtract(t1, t0, out=t1)
            length *= np.repeat(D[entries], counts)
            gap -= length
            gap -= CERTIFICATE_MARGIN
            gap -= rounding_k
            passes = L0 > 0.0
            passes &= L1 > 0.0
            passes &= gap > 0.0
            return first_break, passes

        # Per entry first (one test for all its pieces) with the boxes' bounds, then with the exact capsule
        # distances, then piece by piece. A piece passes here exactly when the piece-by-piece test with the
        # exact distances passes it (each earlier test implies that one).
        todo = np.flatnonzero(~entries_pass(np.arange(len(entry_edges))))
        if len(todo):
            self._exact(np.concatenate([rows_a[todo], rows_b[todo]]), np.tile(entry_columns[todo], 2))
            todo = todo[~entries_pass(todo)]
        first_break, passes = piece_passes(todo)
        passing[first_break[~passes]] = False
        return passing, np.flatnonzero(~passing)


@dataclasses.dataclass
class _EdgeMotions:
    """What the bounds read of every stored edge of one map state, whatever the object (`_edge_motions`).

    Attributes:
        dq: (E,6) |q_b - q_a| of every edge.
        piece_counts: (E,) its number of certified pieces.
        longest: (E,) its longest piece (as a fraction).
    """

    dq: np.ndarray
    piece_counts: np.ndarray
    longest: np.ndarray


def _edge_motions(gha_map) -> _EdgeMotions:
    """The `_EdgeMotions` of the map's current edges, kept per map state (every update and move of that state
    reads them)."""
    key = (gha_map.edges, gha_map.edge_pieces, gha_map.configs)
    cached = gha_map.__dict__.get("_edge_motions")
    if cached is not None and all(a is b for a, b in zip(cached[0], key)):
        return cached[1]
    offsets, breaks = gha_map.edge_pieces
    piece_length = np.diff(breaks)
    piece_length[offsets[1:-1] - 1] = 0.0  # across two edges: no piece
    longest = np.maximum.reduceat(piece_length, offsets[:-1]) if len(offsets) > 1 else np.zeros(0)
    edges = gha_map.edges
    motions = _EdgeMotions(
        dq=np.abs(gha_map.configs[edges[:, 1]] - gha_map.configs[edges[:, 0]]),
        piece_counts=np.diff(offsets) - 1,
        longest=longest,
    )
    gha_map.__dict__["_edge_motions"] = (key, motions)
    return motions


def _certified_edges(gha_map, batch, new_pairs, motion: CertifiedMotionChecker, exact, passing_pieces, uncertified):
    """(free (B,), {edge: fractions} the certified pieces of the free ones, number of edges that needed more
    than their stored pieces) of stored edges `batch` (indices), whose ends are free with the new object.

    The certified check starts from an edge's stored pieces and tests the new object's pairs there
    (`segments_free(start_leaves=...)`, the answer of a check from scratch; pieces `passing_pieces` proved to
    pass are kept as they are). Edges marked `uncertified` (their pieces certify nothing, `_UpdateCache`)
    are checked from scratch on every pair.
    """
    free = np.zeros(len(batch), dtype=bool)
    pieces = {}
    needed_more = 0
    offsets = gha_map.edge_pieces[0]
    for subset, incremental in (
        (np.flatnonzero(~uncertified[batch]), True),
        (np.flatnonzero(uncertified[batch]), False),
    ):
        if len(subset) == 0:
            continue
        edges = batch[subset]
        q_a, q_b = gha_map.configs[gha_map.edges[edges, 0]], gha_map.configs[gha_map.edges[edges, 1]]
        options = {}
        if incremental:
            counts = np.diff(offsets)[edges] - 1
            first_break = np.repeat(offsets[edges], counts) + (
                np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
            )
            options = dict(
                start_leaves=as_certificates(gha_map.edge_pieces, edges),
                new_pairs=new_pairs,
                start_passing=passing_pieces[first_break],
            )
        result = motion.segments_free(q_a, q_b, endpoints_known_free=True, keep_leaves=True, use_drake=exact, **options)
        free[subset] = result.free
        new_counts = np.diff(result.leaf_offsets)
        needed_more += (
            int(np.sum(~result.free | (new_counts != np.diff(offsets)[edges]))) if incremental else len(edges)
        )
        for position in np.flatnonzero(result.free):
            pieces[int(edges[position])] = result.leaf_breaks[
                result.leaf_offsets[position] : result.leaf_offsets[position + 1]
            ]
    return free, pieces, needed_more


def _all_candidates_collide(gha_map, poses, object_ids, exact=True) -> np.ndarray:
    """(len(poses),) True where every IK solution inside the limits collides (objects included).

    A solution that was a candidate when the map was built (its bit in `ik_free_mask`) is free unless an
    object's pair collides (`colliding_pairs`, only those pairs); one that was not collides with the scene
    anyway. Without the mask every solution is checked against everything.
    """
    collision, arm, motion = ensure_collision(gha_map)
    if len(poses) == 0:
        return np.zeros(0, dtype=bool)
    Q, valid = arm.ik_world(gha_map.poses[poses])
    Q = wrap_to_pi(np.asarray(Q, dtype=float))
    inside = nearest_equivalent(Q, Q, arm.lower, arm.upper)
    valid = np.asarray(valid, dtype=bool) & ~np.isnan(inside).any(axis=2)
    pose_of, slot_of = np.nonzero(valid)
    has_free = np.zeros(len(poses), dtype=bool)
    if len(pose_of) == 0:
        return ~has_free
    solutions = inside[pose_of, slot_of]
    if gha_map.ik_free_mask is None:
        has_free[pose_of[collision.configs_free(solutions)]] = True
        return ~has_free
    was_free = (gha_map.ik_free_mask[poses][pose_of] >> slot_of.astype(np.uint8)) & 1 == 1
    pose_of, solutions = pose_of[was_free], solutions[was_free]
    if len(pose_of):
        hits = motion.colliding_pairs(solutions, _object_pairs(motion, object_ids), use_drake=exact)
        has_free[pose_of[~hits.any(axis=1)]] = True
    return ~has_free
