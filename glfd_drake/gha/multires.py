"""Multi-resolution maps: a coarse map first, refined to the scene's own resolution only where it matters.

The paper's future work ("to combat the increase in computation, one could potentially employ a
multi-resolution strategy"). The result is one ordinary map over the scene's full (fine) task space --
the same pose array, index for index, as a uniform map of that scene -- so the GUI (voxels of the grid
step), reproduction (nearest mapped configurations of R*), tool status and object updates use it
unchanged. How it is built:

1. **Coarse map**: the scene with `coarse_step_factor` times the grid step (the coarse grid is part of the
   fine one), the ball radius scaled with it, and a subset of the orientations (`MultiresParams`).
2. **What is refined**: every fine position belongs to the coarse position nearest to it along each axis
   (its cell), every fine orientation to the nearest coarse one; a fine pose belongs to the coarse pose of
   its cell and orientation, and coarse poses are refined or inherited as a whole. Refined: the coarse
   poses outside R* next to one inside (same orientation, within the coarse ball radius) -- R*'s boundary,
   where a finer wavefront can reach further; when the fine set has more orientations, every coarse pose
   of a cell whose coarse orientations disagree; those whose R* configuration comes closer than
   `clearance` to the environment (off unless the scene sets it: step 3 refines near obstacles by itself);
   `margin_cells` cells around those; and the coarse poses of every fine pose inside a scene `refine_boxes`
   box.
3. **Inherited poses** (the fine poses of the other coarse poses) take their coarse pose's verdict. Where
   that is R*, the pose gets a configuration of its own: the IK solution nearest its parent's, where the
   parent is the pose one grid step (or one orientation) closer to the coarse pose, which keeps the coarse
   configuration. The solution must be within epsilon of the parent's, collision-free, its motion from the
   parent certified free and its path cost below c_max; a coarse pose with a fine pose that fails (near
   an obstacle, a seam, the reach) is refined instead, before anything is planned at the fine level. A
   pose without an IK solution inside the limits is unreachable (exact) and fails nothing but its children.
4. **Refined poses** get every collision-free IK solution, and one wavefront (the planner's assignment
   rule: a reached pose takes its candidate nearest the parent's) runs over them from all sources at
   once: the inherited R* poses next to them (their configurations fixed, at their path costs) and the
   coarse R* poses inside refined cells (their coarse configurations, at their coarse path costs), so the
   refined R* continues the coarse one's configurations. Its stored edges (the shortest-path tree and the
   lattice pairs) are certified, and pairs that collide are forbidden until none does (as the planner).
5. **The map**: R* is the largest connected component (over the stored edges) of the inherited and the
   refined R* poses; stored edges are the coarse map's edges between inherited coarse poses, the
   inherited poses' edges to their parents and the refined edges. Other poses are unmapped (one subspace).

Guarantees (as a uniform map's, everywhere): every stored configuration is a collision-free IK solution
of its pose inside the limits; every stored edge is shorter than epsilon (L-infinity) and certified free,
with its certified pieces; R* is connected by stored edges. Inside refined cells the poses are planned as a
uniform fine map plans them; in the others R* is the coarse verdict (the accuracy the benchmark measures).
The edges of the coarse map join poses up to the coarse ball radius apart, the others the fine one.
Classes: refined poses as a uniform map's; inherited poses not in R* keep their coarse class, except
that a pose without an IK solution inside the limits is always unreachable (IK is cheap and exact).
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import scipy.sparse
from scipy.sparse.csgraph import connected_components, dijkstra
from scipy.spatial import cKDTree

from glfd_drake.errors import GlfdInputError
from glfd_drake.gha.candidates import compute_candidates
from glfd_drake.gha.map_build import BuiltMap, EdgePieces, build_map, edge_check_description
from glfd_drake.gha.map_file import load_scenario_argument, scenario_hash_of
from glfd_drake.gha.planner import CandidatePairs, wrapped_difference
from glfd_drake.gha.pose_class import PoseClass
from glfd_drake.kinematics.ur import nearest_equivalent, wrap_to_pi
from glfd_drake.taskspace import grid_positions, neighbor_graph, orientation_set

# csgraph treats explicit zeros as edges only when stored; a tiny floor keeps zero-length edges.
_MIN_WEIGHT = 1e-12


@dataclasses.dataclass
class _Lattice:
    """The fine task space's poses (position-major, as `TaskSpace`) and how they sit in coarse cells."""

    poses: np.ndarray  # (N,4,4)
    positions: np.ndarray  # (P,3) fine positions
    grid_index: np.ndarray  # (P,3) integer fine grid coordinates
    cell: np.ndarray  # (P,) coarse position index of each fine position's cell
    cell_grid_index: np.ndarray  # (P,3) fine grid coordinates of that cell's coarse position
    num_orientations: int  # M fine orientations
    coarse_of_orientation: np.ndarray  # (M,) nearest coarse orientation of each fine orientation
    fine_of_coarse_orientation: np.ndarray  # (Mc,) fine index of each coarse orientation
    coarse_positions: np.ndarray  # (Pc,3)

    def pose(self, position, orientation):
        return np.asarray(position) * self.num_orientations + np.asarray(orientation)


def coarse_scenario(scenario, params):
    """The scenario of the coarse map: the grid step times the factor, the ball radius scaled with it,
    the coarse orientations, no multires (its own content hash, the same file and packages)."""
    from glfd_drake.scenario import with_task_space  # lazy: pydrake

    task_space = scenario.task_space
    factor = int(params.coarse_step_factor)
    coarse_task_space = dataclasses.replace(
        task_space,
        step=task_space.step * factor,
        tilt_angles_deg=list(
            task_space.tilt_angles_deg if params.coarse_tilt_angles_deg is None else params.coarse_tilt_angles_deg
        ),
        tilt_azimuths_deg=list(
            task_space.tilt_azimuths_deg if params.coarse_tilt_azimuths_deg is None else params.coarse_tilt_azimuths_deg
        ),
    )
    coarse_map = dataclasses.replace(scenario.map, ball_radius=scenario.map.ball_radius * factor, multires=None)
    return with_task_space(dataclasses.replace(scenario, map=coarse_map), coarse_task_space)


def _fine_lattice(scenario, coarse_poses, factor) -> _Lattice:
    task_space = scenario.task_space
    orientations = orientation_set(
        task_space.nominal_axes, task_space.tilt_angles_deg, task_space.tilt_azimuths_deg, task_space.include_nominal
    )
    positions = grid_positions(task_space.lower, task_space.upper, task_space.step)
    M = len(orientations)
    poses = np.tile(np.eye(4), (len(positions) * M, 1, 1))
    poses[:, :3, :3] = np.tile(orientations, (len(positions), 1, 1))
    poses[:, :3, 3] = np.repeat(positions, M, axis=0)
    lower = np.asarray(task_space.lower, dtype=float)
    step = float(task_space.step)
    grid_index = np.rint((positions - lower) / step).astype(np.int64)
    coarse_positions = np.unique(coarse_poses[:, :3, 3], axis=0)
    coarse_index = np.rint((coarse_positions - lower) / (step * factor)).astype(np.int64)
    coarse_counts = coarse_index.max(axis=0) + 1
    if np.prod(coarse_counts) != len(coarse_positions):
        raise AssertionError("the coarse positions are not a full grid")
    # Positions are x-major in both grids: the coarse position (i, j, k) is number (i * ny + j) * nz + k.
    cell_coarse = np.minimum((grid_index + factor // 2) // factor, coarse_counts - 1)
    cell = (cell_coarse[:, 0] * coarse_counts[1] + cell_coarse[:, 1]) * coarse_counts[2] + cell_coarse[:, 2]
    coarse_positions = lower + step * factor * coarse_index
    # Orientations: every coarse one is a fine one (checked when the scene loads); the others take the
    # coarse orientation nearest to them (largest trace of R_c^T R_f, the smallest rotation between them).
    coarse_orientations = coarse_poses[: len(coarse_poses) // len(coarse_positions), :3, :3]
    traces = np.einsum("aji,bji->ab", coarse_orientations, orientations)
    fine_of_coarse = np.argmax(traces, axis=1)
    if not np.allclose(traces[np.arange(len(traces)), fine_of_coarse], 3.0, atol=1e-9):
        raise GlfdInputError("scenario.map.multires: the coarse orientations are not a subset of the task space's")
    coarse_of = np.argmax(traces, axis=0)
    coarse_of[fine_of_coarse] = np.arange(len(fine_of_coarse))
    return _Lattice(
        poses=poses,
        positions=positions,
        grid_index=grid_index,
        cell=cell,
        cell_grid_index=cell_coarse * factor,
        num_orientations=M,
        coarse_of_orientation=coarse_of,
        fine_of_coarse_orientation=fine_of_coarse,
        coarse_positions=coarse_positions,
    )


def _coarse_path_costs(coarse: BuiltMap) -> np.ndarray:
    """(Nc,) path cost of every coarse R* pose to its root over the stored edges (inf elsewhere).

    The stored edges hold the planner's shortest-path tree, so these are the planner's path costs.
    """
    num = len(coarse.poses)
    region_id = int(coarse.metadata["region_subspace"])
    if region_id < 0:
        return np.full(num, np.inf)
    root = int(coarse.metadata["statistics"]["roots"][region_id][0])
    a, b = coarse.edges[:, 0], coarse.edges[:, 1]
    keep = coarse.region[a] & coarse.region[b]
    length = np.abs(coarse.configs[a[keep]] - coarse.configs[b[keep]]).max(axis=1)
    graph = scipy.sparse.csr_matrix((np.maximum(length, _MIN_WEIGHT), (a[keep], b[keep])), shape=(num, num))
    return dijkstra(graph, directed=False, indices=root)


def _refined_units(coarse: BuiltMap, lattice: _Lattice, params, collision) -> tuple[np.ndarray, dict]:
    """(Pc, Mc) bool: the coarse poses (cell x coarse orientation) refined by R*'s boundary, clearance and
    the margin; and counts. A fine pose belongs to the coarse pose of its cell with its nearest orientation."""
    Pc = len(lattice.coarse_positions)
    Mc = len(lattice.fine_of_coarse_orientation)
    in_region = coarse.region.reshape(Pc, Mc)
    radius = float(coarse.metadata["map_params"]["ball_radius"])
    pairs = cKDTree(lattice.coarse_positions).query_pairs(radius, output_type="ndarray").reshape(-1, 2)
    # R*'s boundary: the coarse poses outside R* next to one inside (same orientation). The inside ones
    # need no refinement to be right: their fine poses are inherited and checked, and a coarse pose with
    # a fine pose that fails is refined anyway (`build_multires_map`).
    differs = in_region[pairs[:, 0]] != in_region[pairs[:, 1]]  # (pairs, Mc)
    boundary = np.zeros((Pc, Mc), dtype=bool)
    which, orientation = np.nonzero(differs)
    boundary[pairs[which, 0], orientation] = True
    boundary[pairs[which, 1], orientation] = True
    boundary &= ~in_region
    if lattice.num_orientations > Mc:
        # Fine orientations between coarse ones: a cell whose coarse orientations disagree is refined.
        boundary[in_region.any(axis=1) & ~in_region.all(axis=1)] = True
    clearance = 0.0 if params.clearance is None else float(params.clearance)
    near_obstacle = np.zeros(Pc * Mc, dtype=bool)
    members = np.flatnonzero(coarse.region)
    num_environment_pairs = len(collision.motion_checker.model.environment_pairs)
    if len(members) and num_environment_pairs and clearance > 0.0:
        # Obstacles are the environment (the robot's own links are as close everywhere); the distance
        # bounds are lower bounds, so a bound below the clearance refines (never the other way round).
        distance, _ = collision.motion_checker.clearances(coarse.configs[members])
        close = distance[:, :num_environment_pairs].min(axis=1) < clearance
        near_obstacle[members[close]] = True
    near_obstacle = near_obstacle.reshape(Pc, Mc)
    refined = boundary | near_obstacle
    for _ in range(int(params.margin_cells)):
        grown = refined.copy()
        grown[pairs[:, 1]] |= refined[pairs[:, 0]]
        grown[pairs[:, 0]] |= refined[pairs[:, 1]]
        refined = grown
    counts = dict(
        num_boundary_cells=int(boundary.sum()),
        num_near_obstacle_cells=int(near_obstacle.sum()),
        clearance=float(clearance),
    )
    return refined, counts


def coarse_step(coarse: BuiltMap) -> float:
    return float(coarse.metadata["task_space"]["step"])


def _in_boxes(positions, boxes) -> np.ndarray:
    inside = np.zeros(len(positions), dtype=bool)
    for lower, upper in boxes:
        inside |= np.all((positions >= np.asarray(lower) - 1e-9) & (positions <= np.asarray(upper) + 1e-9), axis=1)
    return inside


@dataclasses.dataclass
class _Inherited:
    """What the unrefined cells' poses inherit: configurations of R* poses, their tree edges and pieces."""

    configs: np.ndarray  # (N,6) NaN where not an inherited R* pose
    path_cost: np.ndarray  # (N,)
    pose_class: np.ndarray  # (N,) inherited class (R* = 0)
    ik_free_mask: np.ndarray  # (N,) uint8, the bit of the chosen IK slot of inherited R* poses
    edges: list  # [(parent, child)], the direction of the certified motion
    pieces: list  # certified pieces of each edge
    failed_units: np.ndarray  # coarse poses (cell x orientation) where an inherited pose failed

    def without(self, dropped) -> _Inherited:
        """The inheritance without the poses `dropped` (N,) bool (whole coarse poses: every parent of a
        pose lies in its own coarse pose, so no kept pose loses its parent)."""
        configs = self.configs.copy()
        configs[dropped] = np.nan
        path_cost = np.where(dropped, np.inf, self.path_cost)
        mask = np.where(dropped, 0, self.ik_free_mask).astype(np.uint8)
        keep = [k for k, (_, child) in enumerate(self.edges) if not dropped[child]]
        return _Inherited(
            configs,
            path_cost,
            self.pose_class,
            mask,
            [self.edges[k] for k in keep],
            [self.pieces[k] for k in keep],
            self.failed_units,
        )


def _inherit(lattice, coarse, coarse_cost, unrefined_pose, arm, collision, epsilon, c_max) -> _Inherited:
    """The inherited poses (`unrefined_pose` (N,) bool; see the module doc, step 3)."""
    M = lattice.num_orientations
    N = len(lattice.poses)
    Mc = len(lattice.fine_of_coarse_orientation)
    configs = np.full((N, 6), np.nan)
    path_cost = np.full(N, np.inf)
    pose_class = np.full(N, int(PoseClass.LARGE_CONFIGURATION_CHANGE), dtype=np.int8)
    mask = np.zeros(N, dtype=np.uint8)
    pose = np.flatnonzero(unrefined_pose)
    position_of = pose // M
    orientation_of = pose % M
    positions = np.unique(position_of)
    coarse_pose = lattice.cell[position_of] * Mc + lattice.coarse_of_orientation[orientation_of]
    pose_class[pose] = coarse.pose_class[coarse_pose]
    if len(pose) == 0:
        return _Inherited(configs, path_cost, pose_class, mask, [], [], np.zeros(0, dtype=np.int64))
    Q, valid = arm.ik_world(lattice.poses[pose])
    Q = wrap_to_pi(np.asarray(Q, dtype=float).reshape(len(pose), -1, 6))
    valid = np.asarray(valid, dtype=bool).reshape(len(pose), -1)
    in_limits = nearest_equivalent(Q, Q, arm.lower, arm.upper)
    valid &= ~np.isnan(in_limits).any(axis=2)
    reachable = valid.any(axis=1)
    pose_class[pose[~reachable]] = PoseClass.UNREACHABLE
    failed = np.zeros(len(pose), dtype=bool)
    # A pose the coarse map calls unreachable has no verdict to inherit when IK reaches it: refine there.
    failed |= reachable & (coarse.pose_class[coarse_pose] == PoseClass.UNREACHABLE)
    # Depth in the parent tree: grid steps to the cell's coarse position plus one for a fine orientation.
    offset = lattice.grid_index[position_of] - lattice.cell_grid_index[position_of]
    is_coarse_orientation = lattice.fine_of_coarse_orientation[lattice.coarse_of_orientation[orientation_of]] == (
        orientation_of
    )
    depth = np.abs(offset).sum(axis=1) + (~is_coarse_orientation)
    in_region = coarse.region[coarse_pose]
    position_lookup = np.full(len(lattice.positions), -1, dtype=np.int64)
    position_lookup[positions] = np.arange(len(positions))
    slot_of_pose = np.full(N, -1, dtype=np.int64)
    slot_of_pose[pose] = np.arange(len(pose))
    # The coarse poses themselves (depth 0): the coarse configuration and path cost.
    roots = np.flatnonzero(in_region & (depth == 0))
    configs[pose[roots]] = coarse.configs[coarse_pose[roots]]
    path_cost[pose[roots]] = coarse_cost[coarse_pose[roots]]
    # Their IK slot (the solution equal to the coarse configuration modulo 2pi), for object updates.
    gap = np.abs(wrapped_difference(in_limits[roots], coarse.configs[coarse_pose[roots]][:, None, :])).max(axis=2)
    gap[~valid[roots] | np.isnan(gap)] = np.inf
    root_slot = np.argmin(gap, axis=1)
    mask[pose[roots]] = np.where(gap[np.arange(len(roots)), root_slot] < 1e-6, 1 << root_slot, 0).astype(np.uint8)
    edges, pieces = [], []
    grid_counts = tuple(lattice.grid_index.max(axis=0) + 1)  # positions are x-major: index = raveled grid index
    for level in range(1, int(depth.max(initial=0)) + 1):
        members = np.flatnonzero(in_region & (depth == level))
        if len(members) == 0:
            continue
        # Parent: one orientation back at the coarse position, else one grid step toward it (x, then y, z).
        parent_position = position_of[members].copy()
        parent_orientation = orientation_of[members].copy()
        off = offset[members]
        at_center = np.all(off == 0, axis=1)
        parent_orientation[at_center] = lattice.fine_of_coarse_orientation[
            lattice.coarse_of_orientation[orientation_of[members[at_center]]]
        ]
        moving = np.flatnonzero(~at_center)
        axis = np.argmax(off[moving] != 0, axis=1)
        target = lattice.grid_index[parent_position[moving]].copy()
        target[np.arange(len(moving)), axis] -= np.sign(off[moving, axis])
        parent_position[moving] = np.ravel_multi_index(tuple(target.T), grid_counts)
        parent_pose = parent_position * M + parent_orientation
        q_parent = configs[parent_pose]
        usable = ~np.isnan(q_parent).any(axis=1)
        # The IK solution nearest the parent's configuration, as the 2pi-equivalent nearest it.
        near = nearest_equivalent(in_limits[members], q_parent[:, None, :], arm.lower, arm.upper)
        distance = np.abs(near - q_parent[:, None, :]).max(axis=2)
        distance[~valid[members] | np.isnan(distance)] = np.inf
        slot = np.argmin(distance, axis=1)
        length = distance[np.arange(len(members)), slot]
        q = near[np.arange(len(members)), slot]
        cost = path_cost[parent_pose] + length
        ok = usable & (length < epsilon) & (cost < c_max)
        # No IK solution inside the limits: unreachable for certain (a uniform map says the same); only
        # the poses that hang from it fail.
        unreachable = ~reachable[members]
        check = np.flatnonzero(ok)
        if len(check):
            free = np.asarray(collision.configs_free(q[check]), dtype=bool)
            ok[check[~free]] = False
            check = check[free]
        if len(check):
            certificates = collision.motion_checker.segments_free(
                q_parent[check], q[check], endpoints_known_free=True, keep_leaves=True
            )
            ok[check[~certificates.free]] = False
            for position, k in enumerate(check):
                if certificates.free[position]:
                    edges.append((int(parent_pose[k]), int(pose[members[k]])))  # the motion certified
                    pieces.append(
                        certificates.leaf_breaks[
                            certificates.leaf_offsets[position] : certificates.leaf_offsets[position + 1]
                        ]
                    )
        good = members[ok]
        configs[pose[good]] = q[ok]
        path_cost[pose[good]] = cost[ok]
        mask[pose[good]] = (1 << slot[ok]).astype(np.uint8)
        failed[members[~ok & ~unreachable]] = True
    region_pose = pose[in_region]
    has_config = ~np.isnan(configs[region_pose]).any(axis=1)
    pose_class[region_pose] = np.where(
        has_config,
        PoseClass.REPRODUCIBLE,
        np.where(reachable[in_region], PoseClass.LARGE_CONFIGURATION_CHANGE, PoseClass.UNREACHABLE),
    )
    failed_units = np.unique(coarse_pose[failed])
    return _Inherited(configs, path_cost, pose_class, mask, edges, pieces, failed_units)


def _anchored_wavefront(
    node_pose,
    node_config,
    source_node,
    source_config,
    source_cost,
    num_fixed_sources,
    neighbors,
    lattice_pairs,
    arm,
    params,
    check_edges,
):
    """One wavefront from many sources (fixed configurations at given path costs) over candidate nodes.

    Like the planner's run (`planner._evaluate_run` and its lazy verification loop), but with a virtual
    root joined to every source at its path cost, so the whole coarse R* around the refined poses seeds it.

    Args:
        node_pose: (L,) sorted sub-problem pose of every candidate node.
        node_config: (L,6) candidate configurations.
        source_node: (S,) nodes that are sources; source_config (S,6) their concrete configurations,
            source_cost (S,) their path costs; the first `num_fixed_sources` are inherited poses (their
            only node), the others refined poses seeded with a coarse configuration.
        neighbors: sub-problem pose adjacency; lattice_pairs: callable choosing roadmap pairs.
        params: epsilon and c_max (PlannerParams-like).
        check_edges: callable (q_a, q_b) -> free, as the planner's.

    Returns:
        (configs (n,6) NaN where neither mapped nor a source, edges (E,2) sub-problem pose pairs, stats).
    """
    num_poses = neighbors.shape[0]
    pairs = CandidatePairs(node_pose, node_config, neighbors, params.epsilon)
    roadmap = np.asarray(lattice_pairs(node_pose[pairs.a], node_pose[pairs.b]), dtype=bool)
    inherited_pose = np.zeros(neighbors.shape[0], dtype=bool)
    inherited_pose[node_pose[source_node[:num_fixed_sources]]] = True
    L = pairs.num_nodes
    is_source_node = np.zeros(L, dtype=bool)
    is_source_node[source_node] = True
    source_pose = node_pose[source_node]
    is_source_pose = np.zeros(num_poses, dtype=bool)
    is_source_pose[source_pose] = True
    fixed_config = np.full((num_poses, 6), np.nan)
    fixed_config[source_pose] = source_config
    fixed_cost = np.full(num_poses, np.inf)
    fixed_cost[source_pose] = source_cost
    # A pair between two sources is no edge to plan (both are fixed, and connected through the coarse map).
    between_sources = is_source_pose[node_pose[pairs.a]] & is_source_pose[node_pose[pairs.b]]
    pairs.checked[between_sources] = True  # never checked, never used
    pairs.free[between_sources] = False
    active_node = np.ones(L, dtype=bool)
    stats = dict(
        num_candidate_pairs=len(pairs), num_edge_checks=0, num_colliding_edges=0, num_rounds=0, edge_check_seconds=0.0
    )
    virtual_node = L
    virtual_pose = num_poses
    while True:
        stats["num_rounds"] += 1
        lifted = pairs.lifted_graph(active_node).tocoo()
        rows = np.concatenate([lifted.row, np.full(len(source_node), virtual_node)])
        cols = np.concatenate([lifted.col, source_node])
        data = np.concatenate([lifted.data, np.maximum(source_cost, _MIN_WEIGHT)])
        graph = scipy.sparse.csr_matrix((data, (rows, cols)), shape=(L + 1, L + 1))
        lifted_dist = dijkstra(graph, directed=True, indices=virtual_node, limit=params.c_max)[:L]
        # Per pose, the candidate with the least lifted cost (sources keep their own node).
        reached = np.flatnonzero((lifted_dist < params.c_max) & ~is_source_pose[node_pose])
        order = np.lexsort((lifted_dist[reached], node_pose[reached]))
        reached = reached[order]
        first = np.ones(len(reached), dtype=bool)
        first[1:] = node_pose[reached[1:]] != node_pose[reached[:-1]]
        chosen = np.concatenate([source_node, reached[first]])
        is_chosen = np.zeros(L, dtype=bool)
        is_chosen[chosen] = True
        selected = np.flatnonzero(is_chosen[pairs.a] & is_chosen[pairs.b] & ~pairs.forbidden & ~between_sources)
        pose_a, pose_b = node_pose[pairs.a[selected]], node_pose[pairs.b[selected]]
        chosen_of_pose = np.full(num_poses, -1, dtype=np.int64)
        chosen_of_pose[node_pose[chosen]] = chosen
        # 2pi-equivalents along a spanning tree grown from the sources (a virtual pose joined to each).
        tree = scipy.sparse.csr_matrix(
            (
                np.concatenate([np.maximum(pairs.w[selected], _MIN_WEIGHT), np.full(len(source_pose), _MIN_WEIGHT)]),
                (
                    np.concatenate([pose_a, np.full(len(source_pose), virtual_pose)]),
                    np.concatenate([pose_b, source_pose]),
                ),
            ),
            shape=(num_poses + 1, num_poses + 1),
        )
        tree_dist, predecessor = dijkstra(tree, directed=False, indices=virtual_pose, return_predecessors=True)
        in_tree = np.flatnonzero(np.isfinite(tree_dist[:num_poses]))
        candidate = pairs.node_config[chosen_of_pose[in_tree]]
        is_root = is_source_pose[in_tree]
        candidate[is_root] = fixed_config[in_tree[is_root]]
        position_in_tree = np.full(num_poses + 1, -1, dtype=np.int64)
        position_in_tree[in_tree] = np.arange(len(in_tree))
        parent = predecessor[in_tree]
        ancestor = np.where(is_root, np.arange(len(in_tree)), position_in_tree[np.maximum(parent, 0)])
        accumulated = wrapped_difference(candidate[ancestor], candidate) - (candidate - candidate[ancestor])
        accumulated[is_root] = 0.0
        while not np.all(is_root[ancestor]):
            accumulated = accumulated + accumulated[ancestor]
            ancestor = ancestor[ancestor]
        stored = nearest_equivalent(candidate + accumulated, candidate + accumulated, arm.lower, arm.upper)
        stored[is_root] = candidate[is_root]
        config = np.full((num_poses, 6), np.nan)
        config[in_tree] = stored
        # Kept edges: stored configurations within epsilon; path costs from the sources' costs.
        length = np.abs(config[pose_a] - config[pose_b]).max(axis=1)
        kept = length < params.epsilon
        kept_graph = scipy.sparse.csr_matrix(
            (
                np.concatenate([np.maximum(length[kept], _MIN_WEIGHT), np.maximum(source_cost, _MIN_WEIGHT)]),
                (
                    np.concatenate([pose_a[kept], np.full(len(source_pose), virtual_pose)]),
                    np.concatenate([pose_b[kept], source_pose]),
                ),
            ),
            shape=(num_poses + 1, num_poses + 1),
        )
        path_cost, predecessor = dijkstra(
            kept_graph, directed=False, indices=virtual_pose, limit=params.c_max, return_predecessors=True
        )
        path_cost = path_cost[:num_poses]
        mapped = (path_cost < params.c_max) & ~is_source_pose
        child = np.flatnonzero(mapped)
        parent = predecessor[child]
        tree_keys = np.minimum(child, parent) * (num_poses + 1) + np.maximum(child, parent)
        pair_keys = np.minimum(pose_a, pose_b) * (num_poses + 1) + np.maximum(pose_a, pose_b)
        in_map = mapped | is_source_pose
        edge_selection = kept & in_map[pose_a] & in_map[pose_b]
        # Roadmap pairs with an inherited pose are stored only toward poses whose tree grows from a seed:
        # the inherited side has its own connections (parent edges, the coarse roadmap), and a seed's tree
        # needs one to join it. This saves most of the edge checks at the seam.
        root = np.arange(num_poses + 1)
        root[child] = parent
        while True:
            jumped = root[root]
            if np.array_equal(jumped, root):
                break
            root = jumped
        root = root[:num_poses]  # a source is its own root; every mapped pose's chain ends at one
        from_seed = is_source_pose[root] & ~inherited_pose[root]
        toward_inherited = (inherited_pose[pose_a] & ~from_seed[pose_b]) | (inherited_pose[pose_b] & ~from_seed[pose_a])
        edge_selection &= np.isin(pair_keys, tree_keys) | (roadmap[selected] & ~toward_inherited)
        stored_pairs = selected[edge_selection]
        unchecked = stored_pairs[~pairs.checked[stored_pairs]]
        if len(unchecked) == 0:
            break
        q_a = config[node_pose[pairs.a[unchecked]]]
        q_b = config[node_pose[pairs.b[unchecked]]]
        check_start = time.perf_counter()
        free = np.asarray(check_edges(q_a, q_b), dtype=bool)
        stats["edge_check_seconds"] += time.perf_counter() - check_start
        pairs.checked[unchecked] = True
        pairs.free[unchecked] = free
        stats["num_edge_checks"] += len(unchecked)
        stats["num_colliding_edges"] += int((~free).sum())
        if free.all():
            break
    config[~(mapped | is_source_pose)] = np.nan  # sources keep their fixed configurations
    edges = np.stack([node_pose[pairs.a[stored_pairs]], node_pose[pairs.b[stored_pairs]]], axis=1)
    return config, edges, stats


def multires_params_for(scenario, multires):
    """The `MultiresParams` a build uses, or None for a uniform map (see `GhaMap.build`'s `multires`)."""
    if multires is None:
        return scenario.map.multires
    if multires is False:
        return None
    if multires is True:
        from glfd_drake.scenario import MultiresParams  # lazy: pydrake

        return scenario.map.multires if scenario.map.multires is not None else MultiresParams()
    return multires


def build_multires_map(scenario=None, progress=True, seed=None, roadmap="lattice", params=None) -> BuiltMap:
    """Builds a multi-resolution map of a scenario (see the module doc); `GhaMap.build(multires=...)` wraps it.

    Args:
        scenario: a Scenario, a scenario YAML path, or None for the default scenario. Its task space is
            the fine one.
        progress: show the coarse build's progress bars.
        seed: overrides the scenario's `map.seed` (root draws of the coarse map).
        roadmap: as `build_map` ("lattice" or "all"), for the coarse map and the refined poses.
        params: a `MultiresParams`; None: the scene's `map.multires`, else the defaults.

    Returns:
        The BuiltMap over the scene's full task space, with `metadata["multires"]` saying what was refined.
    """
    from glfd_drake.scenario import MultiresParams  # lazy: pydrake

    start = time.perf_counter()
    scenario = load_scenario_argument(scenario)
    if params is None:
        params = scenario.map.multires if scenario.map.multires is not None else MultiresParams()
    for name, supported in (("neighbor_orientations", "all"), ("region_guarantee", "tree")):
        if getattr(scenario.map, name, supported) != supported:
            raise GlfdInputError(
                f"scenario.map.{name}: multi-resolution maps support only {name}: {supported} for now, "
                f"got {getattr(scenario.map, name)!r}"
            )
    factor = int(params.coarse_step_factor)
    if factor < 1:
        raise GlfdInputError(f"multires: coarse_step_factor must be at least 1, got {factor}")
    coarse = build_map(coarse_scenario(scenario, params), progress=progress, seed=seed, roadmap=roadmap)
    coarse_seconds = time.perf_counter() - start
    arm, collision = coarse.arm, coarse.collision
    if collision.motion_checker is None:
        raise GlfdInputError("multires maps need certified edge checks (scenario.map.edge_check: certified)")
    map_params = dict(coarse.metadata["map_params"], ball_radius=float(scenario.map.ball_radius))
    map_params["multires"] = dataclasses.asdict(params)
    epsilon, c_max = float(map_params["epsilon"]), float(map_params["c_max"])
    lattice = _fine_lattice(scenario, coarse.poses, factor)
    M = lattice.num_orientations
    N = len(lattice.poses)
    coarse_cost = _coarse_path_costs(coarse)
    Pc = len(lattice.coarse_positions)

    # Which fine positions are refined: cells by the coarse verdict, boxes by the scene, then the cells
    # where an inherited pose failed.
    mark_start = time.perf_counter()
    refined_unit, counts = _refined_units(coarse, lattice, params, collision)
    Mc = len(lattice.fine_of_coarse_orientation)
    unit_of_pose = (lattice.cell[:, None] * Mc + lattice.coarse_of_orientation[None, :]).reshape(-1)
    # A box refines the coarse poses of the fine poses inside it (whole: a coarse pose is inherited or
    # refined as a whole, since its fine poses hang from one another).
    in_box = np.repeat(_in_boxes(lattice.positions, params.refine_boxes), M)
    refined_unit = refined_unit.reshape(-1)
    num_box_units = int(np.setdiff1d(unit_of_pose[in_box], np.flatnonzero(refined_unit)).size)
    refined_unit[unit_of_pose[in_box]] = True
    refined_pose = refined_unit[unit_of_pose]
    mark_seconds = time.perf_counter() - mark_start
    inherit_start = time.perf_counter()
    inherited = _inherit(lattice, coarse, coarse_cost, ~refined_pose, arm, collision, epsilon, c_max)
    escalated = np.zeros(Pc * Mc, dtype=bool)
    escalated[inherited.failed_units] = True
    escalated &= ~refined_unit
    if escalated.any():
        refined_pose |= escalated[unit_of_pose]
        inherited = inherited.without(escalated[unit_of_pose])
    inherit_seconds = time.perf_counter() - inherit_start

    # Refined poses: every candidate; sources: inherited R* poses next to them and coarse R* poses inside.
    refine_start = time.perf_counter()
    refined_poses = np.flatnonzero(refined_pose)
    refined_position = np.zeros(len(lattice.positions), dtype=bool)
    refined_position[refined_poses // M] = True
    candidates = compute_candidates(lattice.poses[refined_poses], arm, collision.configs_free)
    candidate_seconds = time.perf_counter() - refine_start
    radius = float(scenario.map.ball_radius)
    inherited_region_pose = np.flatnonzero(~np.isnan(inherited.configs).any(axis=1))
    tree = cKDTree(lattice.positions[refined_position])
    near_refined = np.zeros(len(lattice.positions), dtype=bool)
    inherited_positions = np.unique(inherited_region_pose // M)
    if len(inherited_positions):
        distance, _ = tree.query(lattice.positions[inherited_positions], distance_upper_bound=radius * (1 + 1e-9))
        near_refined[inherited_positions[np.isfinite(distance)]] = True
    anchor_pose = inherited_region_pose[near_refined[inherited_region_pose // M]]
    sub_positions = np.flatnonzero(refined_position | near_refined)
    sub_of_position = np.full(len(lattice.positions), -1, dtype=np.int64)
    sub_of_position[sub_positions] = np.arange(len(sub_positions))

    def to_sub(fine_pose):
        return sub_of_position[fine_pose // M] * M + fine_pose % M

    refined_node_pose = to_sub(refined_poses[candidates.node_pose])
    anchor_sub = to_sub(anchor_pose)
    # Coarse R* poses inside refined cells seed the wavefront with their coarse configurations: the
    # candidate equal to it (modulo 2pi) is their node.
    coarse_members = np.flatnonzero(coarse.region)
    coarse_fine_position = np.full(len(lattice.coarse_positions), -1, dtype=np.int64)
    center = np.flatnonzero(np.all(lattice.grid_index == lattice.cell_grid_index, axis=1))
    coarse_fine_position[lattice.cell[center]] = center
    seed_fine = coarse_fine_position[coarse_members // Mc] * M + lattice.fine_of_coarse_orientation[coarse_members % Mc]
    seed_keep = refined_pose[seed_fine]
    seed_fine, seed_coarse = seed_fine[seed_keep], coarse_members[seed_keep]
    node_pose = np.concatenate([refined_node_pose, anchor_sub])
    node_config = np.concatenate([candidates.node_config, inherited.configs[anchor_pose]])
    order = np.argsort(node_pose, kind="stable")
    node_pose, node_config = node_pose[order], node_config[order]
    node_of_old = np.empty(len(order), dtype=np.int64)
    node_of_old[order] = np.arange(len(order))
    anchor_node = node_of_old[len(refined_node_pose) + np.arange(len(anchor_sub))]
    seed_nodes, seed_configs, seed_costs = [], [], []
    seed_sub = to_sub(seed_fine)
    offsets = np.searchsorted(node_pose, np.arange(len(sub_positions) * M + 1))
    for sub_pose, coarse_pose in zip(seed_sub, seed_coarse):
        nodes = np.arange(offsets[sub_pose], offsets[sub_pose + 1])
        if len(nodes) == 0:
            continue
        gap = np.abs(wrapped_difference(node_config[nodes], coarse.configs[coarse_pose])).max(axis=1)
        if gap.min() < 1e-6:
            seed_nodes.append(nodes[np.argmin(gap)])
            seed_configs.append(coarse.configs[coarse_pose])
            seed_costs.append(coarse_cost[coarse_pose])
    source_node = np.concatenate([anchor_node, np.asarray(seed_nodes, dtype=np.int64)])
    source_config = np.concatenate([inherited.configs[anchor_pose], np.asarray(seed_configs).reshape(-1, 6)])
    source_cost = np.concatenate([inherited.path_cost[anchor_pose], np.asarray(seed_costs, dtype=float)])
    neighbors = neighbor_graph(lattice.positions[sub_positions], M, radius)

    def lattice_pairs(pose_a, pose_b):
        same_orientation = pose_a % M == pose_b % M
        same_position = pose_a // M == pose_b // M
        return same_orientation | same_position if roadmap == "lattice" else np.ones(len(pose_a), dtype=bool)

    pieces = EdgePieces()

    def check_edges(q_a, q_b):
        certificates = collision.motion_checker.segments_free(q_a, q_b, endpoints_known_free=True, keep_leaves=True)
        pieces.record(q_a, q_b, certificates.free, certificates.leaf_offsets, certificates.leaf_breaks)
        return certificates.free

    planner_params = _PlanLimits(epsilon=epsilon, c_max=c_max)
    if len(source_node):
        sub_configs, sub_edges, wave_stats = _anchored_wavefront(
            node_pose,
            node_config,
            source_node,
            source_config,
            source_cost,
            len(anchor_node),
            neighbors,
            lattice_pairs,
            arm,
            planner_params,
            check_edges,
        )
    else:
        sub_configs = np.full((len(sub_positions) * M, 6), np.nan)
        sub_edges, wave_stats = np.zeros((0, 2), dtype=np.int64), dict(num_edge_checks=0)
    refine_seconds = time.perf_counter() - refine_start

    # The map: configurations, edges (coarse, inherited, refined) and their pieces, R* connected.
    fine_of_sub = (sub_positions[np.arange(len(sub_positions) * M) // M]) * M + np.arange(len(sub_positions) * M) % M
    configs = inherited.configs.copy()
    refined_mapped = np.flatnonzero(~np.isnan(sub_configs).any(axis=1))
    configs[fine_of_sub[refined_mapped]] = sub_configs[refined_mapped]
    edge_list, piece_list = [], []
    # Coarse edges between inherited coarse poses (their configurations are the coarse ones).
    coarse_pose_fine = (
        coarse_fine_position[np.arange(len(coarse.poses)) // Mc] * M
        + lattice.fine_of_coarse_orientation[np.arange(len(coarse.poses)) % Mc]
    )
    coarse_offsets, coarse_breaks = coarse.edge_pieces
    for e, (a, b) in enumerate(coarse.edges):
        fa, fb = coarse_pose_fine[a], coarse_pose_fine[b]
        if coarse.region[a] and coarse.region[b] and not refined_pose[fa] and not refined_pose[fb]:
            edge_list.append((fa, fb))
            piece_list.append(coarse_breaks[coarse_offsets[e] : coarse_offsets[e + 1]])
    edge_list.extend(inherited.edges)
    piece_list.extend(inherited.pieces)
    if len(sub_edges):
        fine_edges = fine_of_sub[sub_edges]
        offsets_, breaks_, certified = pieces.of_edges(configs, fine_edges, collision.motion_checker)
        for position, k in enumerate(np.flatnonzero(certified)):
            edge_list.append(tuple(fine_edges[k]))
            piece_list.append(breaks_[offsets_[position] : offsets_[position + 1]])
    # Every entry is (from, to) with the pieces of the motion from -> to; stored edges are (i < j), and a
    # reversed motion's pieces are the mirrored fractions.
    directed = np.asarray(edge_list, dtype=np.int64).reshape(-1, 2)
    reversed_ = directed[:, 0] > directed[:, 1]
    piece_list = [1.0 - p[::-1] if flip else p for p, flip in zip(piece_list, reversed_)]
    edges = np.sort(directed, axis=1)
    order = np.lexsort((edges[:, 1], edges[:, 0]))
    edges = edges[order]
    piece_list = [piece_list[k] for k in order]
    mapped = ~np.isnan(configs).any(axis=1)
    region = _largest_component(mapped, edges, N)
    keep_edge = region[edges[:, 0]] & region[edges[:, 1]]
    edges = edges[keep_edge]
    piece_list = [p for p, keep in zip(piece_list, keep_edge) if keep]
    configs[~region] = np.nan
    counts_per_edge = np.array([len(p) for p in piece_list], dtype=np.int64)
    edge_pieces = (
        np.concatenate([[0], np.cumsum(counts_per_edge)]).astype(np.int64),
        np.concatenate(piece_list) if piece_list else np.zeros(0),
    )
    pose_class = inherited.pose_class.copy()
    refined_class = candidates.candidate_classes()
    has_candidate = candidates.num_collision_free > 0
    refined_class[has_candidate] = PoseClass.LARGE_CONFIGURATION_CHANGE
    pose_class[refined_poses] = refined_class
    pose_class[mapped & ~region] = PoseClass.LARGE_CONFIGURATION_CHANGE
    pose_class[region] = PoseClass.REPRODUCIBLE
    subspace = np.where(region, 0, -1).astype(np.int64)
    ik_free_mask = inherited.ik_free_mask.copy()
    ik_free_mask[refined_poses] = candidates.free_slot_mask

    total_seconds = time.perf_counter() - start
    metadata = dict(coarse.metadata)
    metadata["scenario_hash"] = scenario_hash_of(scenario)
    metadata["scenario_path"] = str(scenario.path) if scenario.path is not None else None
    metadata["map_params"] = map_params
    metadata["task_space"] = dataclasses.asdict(scenario.task_space)
    metadata["region_subspace"] = 0 if region.any() else -1
    metadata["edge_check"] = edge_check_description(collision)
    coarse_statistics = coarse.metadata["statistics"]
    metadata["statistics"] = dict(
        total_seconds=total_seconds,
        coarse_seconds=coarse_seconds,
        setup_seconds=coarse_statistics["setup_seconds"],
        ik_seconds=coarse_statistics["ik_seconds"] + candidates.seconds["ik"],
        config_check_seconds=coarse_statistics["config_check_seconds"] + candidates.seconds["collision"],
        wavefront_seconds=coarse_statistics["wavefront_seconds"],
        edge_check_seconds=coarse_statistics["edge_check_seconds"],
        num_candidates=int(coarse_statistics["num_candidates"] + len(candidates.node_pose)),
        num_config_checks=int(coarse_statistics["num_config_checks"] + candidates.num_config_checks),
        num_edge_checks=int(coarse_statistics["num_edge_checks"] + wave_stats["num_edge_checks"]),
        subspace_costs=[],
        roots=[],
    )
    metadata["multires"] = dict(
        coarse_step=coarse_step(coarse),
        coarse_ball_radius=float(coarse.metadata["map_params"]["ball_radius"]),
        coarse_task_space=coarse.metadata["task_space"],
        num_coarse_poses=int(len(coarse.poses)),
        num_coarse_region_poses=int(coarse.region.sum()),
        num_cells=int(len(lattice.coarse_positions)),
        num_refined_coarse_poses=int(refined_unit.sum()),
        num_escalated_coarse_poses=int(escalated.sum()),
        num_box_coarse_poses=num_box_units,
        num_refined_positions=int(refined_position.sum()),
        num_positions=int(len(lattice.positions)),
        num_refined_poses=int(len(refined_poses)),
        num_inherited_region_poses=int(len(inherited_region_pose)),
        num_sources=int(len(source_node)),
        num_inherited_edges=int(len(inherited.edges)),
        refined_edge_checks=int(wave_stats["num_edge_checks"]),
        refined_candidate_seconds=candidate_seconds,
        refined_edge_check_seconds=float(wave_stats.get("edge_check_seconds", 0.0)),
        refined_rounds=int(wave_stats.get("num_rounds", 0)),
        mark_seconds=mark_seconds,
        inherit_seconds=inherit_seconds,
        refine_seconds=refine_seconds,
        **counts,
    )
    return BuiltMap(
        lattice.poses,
        configs,
        subspace,
        region,
        pose_class,
        edges,
        metadata,
        scenario=scenario,
        arm=arm,
        collision=collision,
        ik_free_mask=ik_free_mask,
        edge_pieces=edge_pieces,
    )


@dataclasses.dataclass(frozen=True)
class _PlanLimits:
    epsilon: float = 1.0
    c_max: float = 5.0


def _largest_component(mapped, edges, num_poses) -> np.ndarray:
    """(N,) bool: the largest connected component of the mapped poses over the edges (R*)."""
    if not mapped.any():
        return np.zeros(num_poses, dtype=bool)
    keep = mapped[edges[:, 0]] & mapped[edges[:, 1]]
    graph = scipy.sparse.csr_matrix(
        (np.ones(int(keep.sum())), (edges[keep, 0], edges[keep, 1])), shape=(num_poses, num_poses)
    )
    _, label = connected_components(graph, directed=False)
    sizes = np.bincount(label[mapped], minlength=label.max() + 1)
    return mapped & (label == np.argmax(sizes))
