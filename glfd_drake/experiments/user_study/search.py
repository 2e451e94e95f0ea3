"""The one search procedure both conditions follow: try a plan, read what you see, change it by one rule.

A *plan* is where the box stands and how the torch is held (`Plan`). A participant starts from their habits
-- the same placement draw and the same grip in both conditions (the placement from the stream (seed, index,
2), which both conditions share) -- and for each of their attempts:

1. *evaluates* the plan with what they can see before welding, up to their patience (3-6 evaluations that
   cost effort: a rehearsal of the weld, or moving the box); after a failed evaluation they change the plan
   by the rule below and evaluate again; when patience runs out they weld the plan that looked best;
2. *welds* (the attempt: tracked, fitted, reproduced on the UR5, `attempt._Study.attempt`);
3. after a failed attempt, changes the plan by the same rule, using what they saw of the failure.

The rule (`next_plan`), whatever the condition: a failure for "unreachable" or "outside the task space" moves
the box; any other failure tries the next grip from the habit and its pitch variants (`pitch_variants`,
closest to the habit first) not yet tried at this placement, once per placement (one thing at a time: the
grip, then the place), and moves the box after that. Which grip
is next and where the box goes are the best by what the person sees (`Eyes.rank_grips`, `Eyes.move`).

The only difference between the conditions is what the person sees (`Eyes`):

- *unguided* (`unguided.UnguidedEyes`): nothing before welding (so they weld at once), and after an attempt
  only its verdict (the reproduction's failure reason); grips in the rule's order, and moving the box is a
  guess from that reason;
- *guided* (`guided.GuidedEyes`): what the GUI shows. Before welding, the red voxels along the planned motion
  (a glance, free: a grip whose path looks red is set aside for one that looks clear) and, rehearsing the
  weld with the tracked tool, the GUI's verdict (`guidance_verdict`: the tool's exact status and the live
  reproduction preview, with where and why it turned red); while welding the same live verdict; grips whose
  path looks clear come first, and moving the box goes to the spot whose path crosses the fewest red voxels
  on screen.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from glfd_drake.experiments.user_study.habits import _Technique
from glfd_drake.experiments.user_study.records import AttemptRecord

#: The random stream both conditions draw the first placement from (the placement habit is shared).
PLACEMENT_STREAM = 2
#: Failure reasons that make a person move the box rather than change the grip.
MOVE_FIRST_REASONS = frozenset({"unreachable", "outside_task_space"})
#: Grip changes a person makes at one placement before moving the box (one thing at a time: the grip
#: once, then the place).
GRIP_CHANGES_PER_PLACEMENT = 1


@dataclasses.dataclass(frozen=True)
class Plan:
    """Where the box stands (x, y, yaw_deg) and how the torch is held."""

    placement: tuple
    technique: _Technique


@dataclasses.dataclass(frozen=True)
class Seen:
    """What a person saw fail: the reason word, and how far along the motion (0..1, None if unknown)."""

    reason: str
    fraction: float | None = None


def pitch_variants(habit: _Technique) -> list:
    """The grips a person tries instead of their habit, closest to it first: work angle in 15-degree steps
    (0-60 degrees), with their travel angle or none."""
    options = set()
    for k in range(-4, 5):
        work = habit.work_angle_deg + 15.0 * k
        if 0.0 <= work <= 60.0:
            options.add((round(work, 6), round(habit.travel_angle_deg, 6)))
            options.add((round(work, 6), 0.0))
    options.discard((round(habit.work_angle_deg, 6), round(habit.travel_angle_deg, 6)))
    ordered = sorted(
        options,
        key=lambda wt: (abs(wt[0] - habit.work_angle_deg) + 0.5 * abs(wt[1] - habit.travel_angle_deg), wt[0], wt[1]),
    )
    return [dataclasses.replace(habit, work_angle_deg=w, travel_angle_deg=t) for w, t in ordered]


def untried_grips(plan: Plan, habit: _Technique, tried: dict) -> list:
    """The habit's pitch variants (and the habit) not yet tried at the plan's placement, closest first;
    none once the person has changed the grip there `GRIP_CHANGES_PER_PLACEMENT` times."""
    tried_here = tried.get(plan.placement, set())
    if len(tried_here) > GRIP_CHANGES_PER_PLACEMENT:
        return []
    return [t for t in [habit] + pitch_variants(habit) if t not in tried_here and t != plan.technique]


def next_plan(study, eyes, rng, participant, plan: Plan, seen: Seen, habit: _Technique, tried: dict, caution: float):
    """The rule of the module docstring: the plan after `seen` failed (and whether the box moved)."""
    if seen.reason not in MOVE_FIRST_REASONS:
        grips = eyes.rank_grips(study, rng, participant, plan.placement, untried_grips(plan, habit, tried), caution)
        if grips:
            return Plan(plan.placement, grips[0]), False
    placement, technique = eyes.move(study, rng, participant, plan, seen, habit, caution, set(tried))
    return Plan(placement, technique), placement != plan.placement


def run_condition(study, participant, eyes, avoid=None) -> list:
    """One participant's attempts in one condition (`AttemptRecord`s), up to the first success.

    Args:
        study: the `attempt._Study`.
        participant: whose habits.
        eyes: what they see (`unguided.UnguidedEyes` or `guided.GuidedEyes`).
        avoid: (x, y) to start at least 15 cm from (the paper's protocol after an unguided success), or None.
    """
    rng = np.random.default_rng([study.seed, participant.index, eyes.stream])
    placement_rng = np.random.default_rng([study.seed, participant.index, PLACEMENT_STREAM])
    habit = _Technique(participant.work_angle_deg, participant.travel_angle_deg, participant.roll_deg)
    plan = Plan(study.draw_placement(placement_rng, participant, avoid=avoid), habit)
    caution = participant.caution_voxels * study.voxel
    tried: dict = {}
    records = []
    for attempt in range(1, study.attempts + 1):
        efforts = moves = 0
        best = None  # (how far the motion looked fine, plan)
        seen = None
        while efforts < participant.patience:
            seen, effort = eyes.evaluate(study, rng, participant, plan, caution, untried_grips(plan, habit, tried))
            tried.setdefault(plan.placement, set()).add(plan.technique)
            efforts += effort
            if seen is None:
                break
            score = -1.0 if seen.fraction is None else seen.fraction
            if best is None or score > best[0]:
                best = (score, plan)
            plan, moved = next_plan(study, eyes, rng, participant, plan, seen, habit, tried, caution)
            moves += moved
            efforts += moved
        if seen is not None and best is not None:
            plan = best[1]  # out of patience: weld what looked best
        tried.setdefault(plan.placement, set()).add(plan.technique)
        result = study.attempt(rng, participant, plan.placement, plan.technique, watch=eyes.watches_while_welding)
        records.append(
            AttemptRecord(
                eyes.name,
                participant.index,
                attempt,
                *plan.placement,
                plan.technique.work_angle_deg,
                plan.technique.travel_angle_deg,
                result.reproducible,
                result.reason,
                result.failing,
                result.outside,
                moves,
                plan.technique != habit,
                0 if seen is None else 1,
                result.detail,
                efforts,
            )
        )
        if result.reproducible:
            break
        failure = eyes.after_attempt(result)
        caution += 0.25 * study.voxel
        plan, _ = next_plan(study, eyes, rng, participant, plan, failure, habit, tried, caution)
    return records
