"""The paper's selection rule (Sec. III-D): which IK solution, and which 2pi equivalent of it.

Pure numpy functions shared by `reproduce`, `reproduce_naive` and the `GhaIkController` LeafSystem, so
that the offline methods and the controller stepping through the same samples choose the same
configurations: admissible solutions, their distance to the map, the per-step choice
(`select_solutions`), that choice followed along a trajectory (`_follow_choices`), and the lift to
the 2pi equivalent nearest the previous configuration (`lift_near`, `_lift_sequence`).
"""

from __future__ import annotations

import math

import numpy as np

TWO_PI = 2.0 * math.pi


#: Weight of the continuity term (distance to the previous configuration) against the distance to the
#: map in `reproduce`. Below 1 so the map dominates: a branch that is 3 rad from the map but continuous
#: loses against one 0.3 rad from the map that needs a 3 rad jump (3 > 0.3 + 0.5 * 3), i.e. the arm
#: rejoins the map's branch as soon as the trajectory enters R*; between two branches equally close
#: to the map it keeps the one it is on.
DEFAULT_CONTINUITY_WEIGHT = 0.5

#: Map distance used for a solution with no mapped neighbour (finite, so admissibility still decides).
_NO_MAP_DISTANCE = 1.0e6


def wrapped_difference(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a - b per joint, wrapped to [-pi, pi]: the joint motion ignoring 2pi equivalents.

    Computed as d - 2 pi round(d / 2 pi) in place (about 4x faster than np.mod on these arrays).
    """
    difference = np.subtract(a, b)
    turns = difference * (1.0 / TWO_PI)
    np.round(turns, out=turns)
    turns *= TWO_PI
    difference -= turns
    return difference


def map_distances(candidates: np.ndarray, mapped_configs: np.ndarray):
    """Distance of each IK solution to the nearest of the mapped configurations (paper Sec. III-D).

    Args:
        candidates: (B, S, 6) IK solutions (wrapped angles).
        mapped_configs: (B, k, 6) configurations of the k nearest R* poses (NaN rows ignored).

    Returns:
        (distance (B, S), nearest (B, S) int): the Euclidean joint distance from each solution to its
        nearest mapped configuration, comparing each joint with its 2pi equivalent nearest the mapped
        value, and which of the k neighbours that is. Infinite when no neighbour is mapped.
    """
    difference = wrapped_difference(candidates[:, :, None, :], mapped_configs[:, None, :, :])
    squared = np.einsum("bskj,bskj->bsk", difference, difference)
    squared = np.where(np.isnan(squared), np.inf, squared)
    nearest = np.argmin(squared, axis=2)
    distance = np.sqrt(np.take_along_axis(squared, nearest[:, :, None], axis=2)[:, :, 0])
    return distance, nearest


def select_solutions(
    candidates: np.ndarray,
    admissible: np.ndarray,
    map_distance: np.ndarray | None,
    previous: np.ndarray | None,
    continuity_weight: float = DEFAULT_CONTINUITY_WEIGHT,
    collision_free: np.ndarray | None = None,
) -> np.ndarray:
    """The one per-step choice among IK solutions, shared by `reproduce` and `GhaIkController`.

    cost(s) = map_distance(s) + continuity_weight * || wrap(candidate_s - previous) ||_2

    The first term is the paper's criterion (nearness to the epsilon-GHA map), the second keeps the arm
    on its current branch when the map does not prefer another. Either term may be absent (None):
    without a previous configuration only the map decides; without a map (the naive baseline) only
    continuity does. The cheapest collision-free solution wins; only when every admissible solution
    collides is the cheapest colliding one taken (and the sample is then reported `collision`).

    Args:
        candidates: (B, S, 6) IK solutions (wrapped angles; inadmissible rows may hold anything finite).
        admissible: (B, S) bool, solutions that exist and have an equivalent inside the joint limits.
        map_distance: (B, S) from `map_distances`, or None.
        previous: (B, 6) the previous configuration of each row, or (B, P, 6) P alternative previous
            configurations per row (answered at once, as `reproduce` does for every solution the
            previous sample might have taken), or None.
        continuity_weight: weight of the continuity term.
        collision_free: (B, S) bool or None (= all free). `reproduce` passes "not known to collide"
            and checks the winners lazily, which gives the same choice as checking every solution.

    Returns:
        (B,) index of the chosen solution of each row ((B, P) for (B, P, 6) `previous`), -1 where no
        solution is admissible.
    """
    alternatives = previous is not None and np.ndim(previous) == 3
    shape = (admissible.shape[0], previous.shape[1] if alternatives else 1, admissible.shape[1])
    cost = np.zeros(shape, dtype=float)
    if map_distance is not None:
        # no mapped neighbour at all (an empty R*): the map cannot decide, continuity still can
        cost = cost + np.where(np.isfinite(map_distance), map_distance, _NO_MAP_DISTANCE)[:, None, :]
    if previous is not None:
        before = previous if alternatives else previous[:, None, :]
        step = wrapped_difference(candidates[:, None, :, :], before[:, :, None, :])
        cost = cost + continuity_weight * np.sqrt(np.einsum("bpsj,bpsj->bps", step, step))
    usable = admissible
    if collision_free is not None:
        usable = admissible & collision_free
        usable = np.where(usable.any(axis=1, keepdims=True), usable, admissible)
    cost = np.where(usable[:, None, :], cost, np.inf)
    index = np.argmin(cost, axis=2)
    index[~admissible.any(axis=1)] = -1
    return index if alternatives else index[:, 0]


def _turns_near(theta, reference, lower, upper):
    """Integer turns n (per joint) so that theta + 2 pi n is nearest `reference` inside the limits."""
    turns = np.round((reference - theta) / TWO_PI)
    value = theta + TWO_PI * turns
    turns = turns - (value > upper)
    value = theta + TWO_PI * turns
    turns = turns + (value < lower)
    return turns


def lift_near(theta: np.ndarray, reference: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Per joint, the 2pi equivalent of `theta` nearest `reference` that lies inside the limits.

    Shared by `reproduce` (as a cumulative unwrap, which is this rule applied sample after sample)
    and `GhaIkController`. Assumes each joint's range spans at least 2pi, or that theta is inside it.

    Args:
        theta: (..., 6) wrapped joint angles.
        reference: (..., 6) configuration to stay near (e.g. the previous one).
        lower, upper: (6,) joint limits.

    Returns:
        (..., 6) theta + 2 pi n.
    """
    return theta + TWO_PI * _turns_near(theta, reference, lower, upper)


def admissible_solutions(Q: np.ndarray, valid: np.ndarray, lower: np.ndarray, upper: np.ndarray):
    """IK solutions that exist and have a 2pi equivalent inside the joint limits.

    Returns:
        (candidates (N, S, 6) with inadmissible rows zeroed, admissible (N, S) bool).
    """
    Q = np.asarray(Q, dtype=float)
    finite = np.all(np.isfinite(Q), axis=-1)
    safe = np.where(finite[..., None], Q, 0.0)
    # theta lies in (-pi, pi]; an equivalent exists when theta + 2 pi n hits [lower, upper] for some n.
    lowest = safe + TWO_PI * np.ceil((lower - safe) / TWO_PI - 1e-12)
    inside = np.all(lowest <= upper + 1e-12, axis=-1)
    admissible = np.asarray(valid, dtype=bool) & finite & inside
    return np.where(admissible[..., None], safe, 0.0), admissible


def _follow_choices(candidates, admissible, map_distance, continuity_weight, start_previous, collision_free=None):
    """Applies `select_solutions` sample after sample, vectorised.

    The choice at a sample depends on the previous configuration only through which IK solution of the
    previous reachable sample was taken (the continuity term ignores 2pi equivalents), so the choice for
    every (sample, previous solution) pair is evaluated in one batch and the chain is then walked with
    integer look-ups.

    Returns:
        (N,) chosen solution per sample, -1 where none is admissible.
    """
    num_samples = candidates.shape[0]
    chosen = np.full(num_samples, -1, dtype=int)
    reachable = np.flatnonzero(admissible.any(axis=1))
    if reachable.size == 0:
        return chosen

    def rows_of(array, rows):
        return None if array is None else array[rows]

    first = reachable[:1]
    start = None if start_previous is None else np.asarray(start_previous, dtype=float)[None, :]
    chosen[first[0]] = select_solutions(
        candidates[first],
        admissible[first],
        rows_of(map_distance, first),
        start,
        continuity_weight,
        rows_of(collision_free, first),
    )[0]
    if reachable.size == 1:
        return chosen
    before, after = reachable[:-1], reachable[1:]
    num_steps = after.size
    # each later sample against every solution the sample before it might have taken
    table = select_solutions(
        candidates[after],
        admissible[after],
        rows_of(map_distance, after),
        candidates[before],
        continuity_weight,
        rows_of(collision_free, after),
    )
    walk = table.tolist()
    solution = int(chosen[first[0]])
    path = []
    for step in range(num_steps):
        solution = walk[step][solution]
        path.append(solution)
    chosen[after] = path
    return chosen


def _lift_sequence(theta, first_reference, lower, upper):
    """Applies `lift_near` along a sequence: each row nearest the previous one, the first nearest
    `first_reference`, always inside the limits. Vectorised as a cumulative unwrap whose tail is
    shifted by one turn wherever the limits force a wrap."""
    num = theta.shape[0]
    turns = np.empty_like(theta)
    turns[0] = _turns_near(theta[0], first_reference, lower, upper)
    if num > 1:
        increments = np.round((theta[:-1] - theta[1:]) / TWO_PI)
        turns[1:] = turns[0] + np.cumsum(increments, axis=0)
    for _ in range(4 * num + 4):
        value = theta + TWO_PI * turns
        above = value > upper
        below = value < lower
        bad = above | below
        if not bad.any():
            break
        for joint in np.flatnonzero(bad.any(axis=0)):
            index = int(np.argmax(bad[:, joint]))
            turns[index:, joint] += -1.0 if above[index, joint] else 1.0
    return theta + TWO_PI * turns


def _configurations_from_choices(candidates, chosen, first_reference, lower, upper, hold):
    """Joint trajectory from chosen solutions: lifted near each other; samples without a solution hold
    the previous configuration (before the first solution: `hold`, or the first configuration)."""
    num_samples = chosen.size
    reachable = np.flatnonzero(chosen >= 0)
    q = np.empty((num_samples, 6))
    if reachable.size == 0:
        q[:] = hold if hold is not None else 0.0
        return q
    theta = candidates[reachable, chosen[reachable]]
    lifted = _lift_sequence(theta, first_reference, lower, upper)
    # forward fill: sample i takes the configuration of the last reachable sample at or before i
    last = np.maximum.accumulate(np.where(chosen >= 0, np.arange(num_samples), -1))
    position = np.searchsorted(reachable, last)
    q[:] = lifted[np.clip(position, 0, reachable.size - 1)]
    if hold is not None:
        q[last < 0] = hold
    return q
