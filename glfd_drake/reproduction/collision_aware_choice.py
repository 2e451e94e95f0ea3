"""The selection rule among collision-free solutions, with collision checks done lazily.

Apart from `selection` because it is the one part of the choice that needs the collision checker:
checking only the winners (about one configuration per sample instead of eight) is what makes the
collision-aware choice fast, and the verification reuses what it learnt.
"""

from __future__ import annotations

import numpy as np

from glfd_drake.reproduction.selection import _follow_choices


def _choose_collision_aware(
    robot, candidates, admissible, map_distance, continuity_weight, start_previous, avoid_collisions
):
    """`_follow_choices` with the cheapest collision-free solution per sample, checked lazily.

    Treats solutions not yet checked as free, checks the winners in one parallel batch, marks those that
    collide and repeats until every winner is known free (or its sample has no free solution). At the
    fixed point each sample holds the cheapest collision-free solution given its predecessor, which is
    what `select_solutions` returns with the full collision mask (as `GhaIkController` uses it), at the
    cost of checking about one configuration per sample instead of eight.

    Returns:
        (chosen (N,), chosen_free (N,) bool or None when collisions are not considered).
    """
    if not avoid_collisions or robot.collision_checker is None:
        return _follow_choices(candidates, admissible, map_distance, continuity_weight, start_previous), None
    known_free = np.zeros(admissible.shape, dtype=bool)
    known_colliding = np.zeros(admissible.shape, dtype=bool)
    while True:
        chosen = _follow_choices(
            candidates, admissible, map_distance, continuity_weight, start_previous, collision_free=~known_colliding
        )
        samples = np.flatnonzero(chosen >= 0)
        solutions = chosen[samples]
        unknown = ~known_free[samples, solutions] & ~known_colliding[samples, solutions]
        if not unknown.any():
            break
        free = robot.collision_free(candidates[samples[unknown], solutions[unknown]])
        known_free[samples[unknown], solutions[unknown]] = free
        known_colliding[samples[unknown], solutions[unknown]] = ~free
        if free.all():  # nothing newly excluded: the choice cannot change
            break
    chosen_free = np.zeros(chosen.size, dtype=bool)
    samples = np.flatnonzero(chosen >= 0)
    chosen_free[samples] = known_free[samples, chosen[samples]]
    return chosen, chosen_free


def _held_collision_status(chosen, chosen_free, hold):
    """(N,) int8 collision status of each sample's configuration already known from the picking:
    1 free, 0 colliding, -1 unknown (the verification checks those)."""
    status = np.full(chosen.size, -1, dtype=np.int8)
    if chosen_free is None:
        return status
    reachable = chosen >= 0
    last = np.maximum.accumulate(np.where(reachable, np.arange(chosen.size), -1))
    known = last >= 0
    status[known] = chosen_free[last[known]].astype(np.int8)
    if hold is None:  # before the first solution the first solution's configuration is held
        first = np.flatnonzero(reachable)
        if first.size:
            status[~known] = np.int8(chosen_free[first[0]])
    return status
