"""What an unguided person sees: nothing before welding, and after an attempt only its verdict.

The search itself is the one both conditions follow (`search`); this module is the unguided person's eyes.
With nothing on screen they weld their plan at once (`evaluate` sees nothing), learn after an attempt only
the reproduction's failure reason (`after_attempt`), and, when the rule says to move the box, guess where
from that reason (`move`): after "unreachable", with p 0.8, 10-25 cm toward the robot (having seen it fall
short), else a random step of N(0, 12 cm) per axis, with a quarter turn with p 0.3.
"""

from __future__ import annotations

import math

import numpy as np

from glfd_drake.experiments.user_study.habits import _snap
from glfd_drake.experiments.user_study.search import Seen


class UnguidedEyes:
    """What an unguided participant sees (module docstring)."""

    name = "unguided"
    stream = 0  # their own random stream (seed, index, 0): welding noise and guesses
    watches_while_welding = False

    def evaluate(self, study, rng, participant, plan, caution, other_grips):
        """Nothing to see before welding: the plan is welded as it is (no effort)."""
        return None, 0

    def rank_grips(self, study, rng, participant, placement, grips, caution):
        """Nothing on screen to rank by: the rule's order."""
        return list(grips)

    def after_attempt(self, result) -> Seen:
        return Seen(result.reason)

    def move(self, study, rng, participant, plan, seen, habit, caution, visited):
        """A guess from the failure's reason; the grip stays."""
        return _perturb_placement(study, rng, plan.placement, seen.reason), plan.technique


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
