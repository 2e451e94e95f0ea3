"""What the study records: every attempt, and per condition the attempts needed and why attempts failed."""

from __future__ import annotations

import dataclasses


@dataclasses.dataclass
class AttemptRecord:
    """One attempt of one participant in one condition.

    Attributes:
        condition, participant, attempt: which attempt (attempts count from 1).
        x, y, yaw_deg: where the object stood (bottom-face centre, m; yaw about world z, degrees).
        work_angle_deg, travel_angle_deg: how the tool was held (see the module docstring).
        reproducible: the reproduction's verdict; reason: the failure's reason word, None on success.
        failing_samples: {reason: number of rollout samples failing for it} (outside_region included).
        outside_region_samples: rollout samples outside R* (not a failure by default).
        object_moves: how often the person moved the object before welding (after seeing red; guided).
        orientation_adjusted: whether they held the tool differently from their habit.
        seam_red_looks: 1 when they welded a plan they had seen turn red (out of patience), else 0.
        detail: the colliding bodies of the first collision, when the reason is a collision.
        evaluations: rehearsals and object moves spent before welding (guided; `search`).
    """

    condition: str
    participant: int
    attempt: int
    x: float
    y: float
    yaw_deg: float
    work_angle_deg: float
    travel_angle_deg: float
    reproducible: bool
    reason: str | None
    failing_samples: dict
    outside_region_samples: int
    object_moves: int = 0
    orientation_adjusted: bool = False
    seam_red_looks: int = 0
    detail: str | None = None
    evaluations: int = 0

    def to_dict(self) -> dict:
        data = dataclasses.asdict(self)
        for key in ("x", "y", "yaw_deg", "work_angle_deg", "travel_angle_deg"):
            data[key] = round(float(data[key]), 6)
        return data


@dataclasses.dataclass
class ConditionResult:
    """Per condition: attempts needed per participant (1..N or "failed"), success rate, failure reasons."""

    name: str
    attempts: list
    success_rate: float
    failures: dict
    records: list

    def to_dict(self) -> dict:
        return {
            "success_rate": self.success_rate,
            "attempts": list(self.attempts),
            "failures": dict(sorted(self.failures.items())),
            "attempt_log": [record.to_dict() for record in self.records],
        }


def _summarise(name, records_by_participant, attempts) -> ConditionResult:
    """One condition's `ConditionResult` from its per-participant attempt records (in participant order)."""
    needed, failures, records = [], {}, []
    for participant_records in records_by_participant:
        records.extend(participant_records)
        success = next((r.attempt for r in participant_records if r.reproducible), None)
        needed.append(success if success is not None else "failed")
        for record in participant_records:
            if not record.reproducible:
                failures[record.reason] = failures.get(record.reason, 0) + 1
    success_rate = sum(1 for a in needed if a != "failed") / max(len(needed), 1)
    return ConditionResult(name, needed, float(success_rate), failures, records)
