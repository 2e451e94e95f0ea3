"""The unguided behaviour: weld from habit, and after a failure change something at random.

After a failure the person moves the object at random (p 0.7: a step of N(0, 12 cm) per axis, and a
quarter turn with p 0.3; after an "unreachable" verdict, with p 0.8, 10-25 cm toward the robot instead,
having seen it fall short) and/or picks a new work angle (p 0.5). Nothing on screen tells them where the
robot can weld, which is what the guided condition (`guided`) changes.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from glfd_drake.experiments.user_study.habits import _snap, _Technique
from glfd_drake.experiments.user_study.records import AttemptRecord


def _run_unguided(study, participant) -> list:
    """The participant's unguided attempts (`AttemptRecord`s), up to the first success.

    Args:
        study: the `attempt._Study` (scene, map views, the attempt itself).
        participant: whose habits (`habits.Participant`); their random stream is (seed, index, 0).
    """
    rng = np.random.default_rng([study.seed, participant.index, 0])
    placement = study.draw_placement(rng, participant)
    technique = _Technique(participant.work_angle_deg, participant.travel_angle_deg, participant.roll_deg)
    records = []
    for attempt in range(1, study.attempts + 1):
        ok, reason, failing, outside, detail = study.attempt(rng, participant, placement, technique)
        records.append(
            AttemptRecord(
                "unguided",
                participant.index,
                attempt,
                *placement,
                technique.work_angle_deg,
                technique.travel_angle_deg,
                ok,
                reason,
                failing,
                outside,
                detail=detail,
            )
        )
        if ok:
            break
        move = rng.random() < 0.7
        turn = rng.random() < 0.5
        if not move and not turn:
            move = True
        if move:
            placement = _perturb_placement(study, rng, placement, reason)
        if turn:
            technique = dataclasses.replace(technique, work_angle_deg=float(rng.uniform(0.0, 50.0)))
    return records


def _perturb_placement(study, rng, placement, reason):
    """Where the person moves the object after a failure with `reason` (unchanged if nothing fits)."""
    x, y, yaw = placement
    for _ in range(1000):
        if reason == "unreachable" and rng.random() < 0.8:
            toward = -np.array([x, y]) / max(math.hypot(x, y), 1e-9)
            nx, ny = np.array([x, y]) + rng.uniform(0.10, 0.25) * toward
        else:
            nx, ny = rng.normal([x, y], 0.12)
        nyaw = yaw + (rng.choice([-90.0, 90.0]) if rng.random() < 0.3 else 0.0) + rng.normal(0.0, 6.0)
        candidate = _snap(nx, ny, nyaw)
        if study.valid(candidate):
            return candidate
    return placement
