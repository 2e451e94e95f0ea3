"""The true status of the tool itself: an exact live check of the actual pose, not of its grid voxel.

The voxels of the guidance are the map's grid poses; the tool is almost never exactly on one (another
position, an orientation between the map's layers), and the class of the nearest voxel need not hold for
the actual pose (issue 12: 6 % of green demonstrations did not reproduce). So the tool's own status is
computed from the actual pose X_WT, exactly as `reproduce` would treat it:

1. *outside the task space* (`NO_VOXEL`): the TCP position is outside the map's position grid by more
   than half a grid step (the map knows nothing there);
2. *unreachable*: no analytic IK solution has an equivalent inside the joint limits;
3. *collision*: every such solution collides (the reproduction's own collision checker, with the objects
   placed on the map);
4. the solution `reproduce` would choose for this pose -- the collision-free one nearest the mapped
   configurations of the k nearest R* poses (`GhaMap.nearest_mapped`, `select_solutions`, no previous
   configuration) -- is *large configuration change* when it is farther than the map's epsilon (L-infinity,
   2pi-aware) from every one of those configurations: the arm would be on a branch the map does not have
   there, and joining the map's branch costs a jump;
5. otherwise *inside R-star* (`REPRODUCIBLE`): reproducing this pose lands on the map's configuration.

Codes are those of `PoseClass` (0 inside R*, 1 unreachable, 2 collision, 3 large configuration change)
and `guidance.NO_VOXEL` (-1). One pose costs the batched IK, one k-d tree query and the collision checks
of the solutions in order of preference until a free one is found (usually one), about 0.1-0.3 ms.
Arrays in, arrays out; no LeafSystem (the `GuidanceVoxelFilter` wraps it).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from glfd_drake.gha.pose_class import PoseClass
from glfd_drake.gha.region import GhaMap
from glfd_drake.guidance import NO_VOXEL
from glfd_drake.reproduction.selection import (
    DEFAULT_CONTINUITY_WEIGHT,
    admissible_solutions,
    map_distances,
    select_solutions,
    wrapped_difference,
)

#: Neighbours compared with, as `reproduce`'s default k.
DEFAULT_K = 5


@dataclasses.dataclass(frozen=True)
class ToolStatus:
    """The exact status of M tool poses (see the module docstring).

    Attributes:
        code: (M,) int, `PoseClass` code or NO_VOXEL (-1) outside the task space.
        configuration: (M, 6) the configuration `reproduce` would choose (wrapped angles), NaN if none.
        map_distance: (M,) L-infinity distance (rad, 2pi-aware) of that configuration to the nearest of the
            mapped configurations of the k nearest R* poses; inf when there is none.
        num_solutions: (M,) IK solutions inside the joint limits.
        num_free: (M,) of them known collision-free (checked in order of preference, so at most 1 unless
            the preferred ones collide; equal to num_solutions only when every one was checked).
        epsilon: the bound (rad) the map distance is compared with.
    """

    code: np.ndarray
    configuration: np.ndarray
    map_distance: np.ndarray
    num_solutions: np.ndarray
    num_free: np.ndarray
    epsilon: float

    def __len__(self) -> int:
        return len(self.code)

    def words(self, index: int = 0) -> str:
        """ "inside R*", "outside R*: collision", ... or "outside the mapped task space" for pose `index`."""
        return status_words(int(self.code[index]))


def status_words(code: int) -> str:
    """Words of a tool-status code for the GUI's status line."""
    if code == NO_VOXEL:
        return "outside the mapped task space"
    if code == PoseClass.REPRODUCIBLE:
        return "inside R*"
    return f"outside R*: {PoseClass(code).reason.replace('_', ' ')}"


def map_epsilon(gha_map) -> float:
    """The map's epsilon (rad): the configuration change its R* guarantee is stated in."""
    parameters = (getattr(gha_map, "metadata", None) or {}).get("map_params") or {}
    return float(parameters.get("epsilon", 1.0))


def task_space_bounds(gha_map) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) corners of the map's position grid grown by half a grid step: the mapped space."""
    positions = np.asarray(gha_map.positions, dtype=float)
    half = 0.5 * float(gha_map.grid_resolution)
    return positions.min(axis=0) - half, positions.max(axis=0) + half


class MapSnapshot:
    """A frozen copy of what `tool_status` and the preview read of a `GhaMap`.

    The R* poses, their configurations and classes are copied (so a later update of the map cannot
    change a cached status silently), and the list of placed objects is kept (their shapes enter the
    robot's collision checker through `ReproductionRobot.sync_objects`). Every other attribute and
    query (`nearest_mapped`, `metadata`, `grid_resolution`, ...) is the copied map's own.
    """

    def __init__(self, gha_map):
        self._copy = GhaMap(
            np.array(gha_map.poses),
            np.array(gha_map.configs),
            np.array(gha_map.subspace),
            np.array(gha_map.region),
            np.array(gha_map.pose_class),
            np.array(gha_map.edges),
            dict(gha_map.metadata),
            scenario=getattr(gha_map, "scenario", None),
        )
        self.objects = list(getattr(gha_map, "objects", []))

    def __getattr__(self, name):
        if name.startswith("__") or name == "_copy":  # not set yet (copy protocols probe before __init__)
            raise AttributeError(name)
        return getattr(self._copy, name)

    def __deepcopy__(self, memo):
        return self  # frozen by contract: Drake copies parameter values when it clones a context


def tool_status(
    X_WT,
    robot,
    gha_map,
    *,
    k: int = DEFAULT_K,
    continuity_weight: float = DEFAULT_CONTINUITY_WEIGHT,
    bounds=None,
    epsilon: float | None = None,
) -> ToolStatus:
    """The exact status of each tool pose (see the module docstring).

    Args:
        X_WT: (M, 4, 4) or (4, 4) tool (TCP) poses in the world.
        robot: the `reproduction.ReproductionRobot` of the map's scenario (IK, limits, collision checker).
        gha_map: the `GhaMap` (or a snapshot with `nearest_mapped`, `objects`, `metadata`, `positions`,
            `grid_resolution`); its placed objects are mirrored into the robot's checker first.
        k: R* neighbours compared with (as `reproduce`).
        continuity_weight: passed to `select_solutions` (no previous configuration here, so unused
            unless a later version adds one; kept so the call is the reproduction's).
        bounds: (lower, upper) of the mapped space; default `task_space_bounds(gha_map)` (pass it: faster).
        epsilon: the nearness bound (rad); default the map's epsilon.

    Returns:
        The `ToolStatus` of the M poses.
    """
    X_WT = np.asarray(X_WT, dtype=float).reshape(-1, 4, 4)
    num_poses = len(X_WT)
    epsilon = map_epsilon(gha_map) if epsilon is None else float(epsilon)
    lower, upper = task_space_bounds(gha_map) if bounds is None else bounds
    robot.sync_objects(gha_map)
    Q, valid = robot.arm.ik_world(X_WT)
    candidates, admissible = admissible_solutions(Q, valid, robot.lower, robot.upper)
    _, _, neighbour_configs = gha_map.nearest_mapped(X_WT, k)
    neighbour_configs = np.asarray(neighbour_configs, dtype=float).reshape(num_poses, -1, 6)
    distance, _ = map_distances(candidates, neighbour_configs)
    known_free = np.zeros(admissible.shape, dtype=bool)
    known_colliding = np.zeros(admissible.shape, dtype=bool)
    checking = robot.collision_checker is not None
    # The preferred solution of each pose first (usually free: one check per pose); where it collides, every
    # other admissible solution of that pose in one batch, then the choice among the free ones.
    chosen = select_solutions(candidates, admissible, distance, None, continuity_weight, None)
    if checking:
        rows = np.flatnonzero(chosen >= 0)
        free = robot.collision_free(candidates[rows, chosen[rows]])
        known_free[rows, chosen[rows]] = free
        known_colliding[rows, chosen[rows]] = ~free
        retry = rows[~free]
        if retry.size:
            rest = admissible[retry] & ~known_colliding[retry]
            pose_rows, slots = np.nonzero(rest)
            rest_free = robot.collision_free(candidates[retry[pose_rows], slots])
            known_free[retry[pose_rows], slots] = rest_free
            known_colliding[retry[pose_rows], slots] = ~rest_free
            chosen = select_solutions(candidates, admissible, distance, None, continuity_weight, ~known_colliding)
    code = np.full(num_poses, int(PoseClass.REPRODUCIBLE), dtype=np.int64)
    configuration = np.full((num_poses, 6), np.nan)
    map_distance = np.full(num_poses, np.inf)
    reachable = chosen >= 0
    code[~reachable] = int(PoseClass.UNREACHABLE)
    rows = np.flatnonzero(reachable)
    solutions = chosen[rows]
    configuration[rows] = candidates[rows, solutions]
    all_collide = np.zeros(num_poses, dtype=bool)
    all_collide[rows] = known_colliding[rows, solutions]  # the choice collides only when every solution does
    code[all_collide] = int(PoseClass.COLLISION)
    # L-infinity (2pi-aware) from the chosen solution to each of the k mapped configurations; the nearest
    gap = np.abs(wrapped_difference(candidates[rows, solutions][:, None, :], neighbour_configs[rows])).max(axis=2)
    gap = np.where(np.isnan(gap), np.inf, gap).min(axis=1) if len(rows) else np.zeros(0)
    map_distance[rows] = gap
    far = np.zeros(num_poses, dtype=bool)
    far[rows] = ~(map_distance[rows] <= epsilon)
    code[far & ~all_collide] = int(PoseClass.LARGE_CONFIGURATION_CHANGE)
    p = X_WT[:, :3, 3]
    outside = np.any((p < lower - 1e-9) | (p > upper + 1e-9), axis=1)
    code[outside] = NO_VOXEL
    return ToolStatus(
        code=code,
        configuration=configuration,
        map_distance=map_distance,
        num_solutions=admissible.sum(axis=1),
        num_free=known_free.sum(axis=1),
        epsilon=epsilon,
    )
