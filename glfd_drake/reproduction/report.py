"""What a reproduction's verification concludes: per-sample status codes, failures and the report.

One module owns the report's vocabulary (the `ReproductionStatus` codes and their words, the order
`STATUS_PRIORITY` that picks one code per sample) and its JSON file (DESIGN.md), so the offline report,
the `GhaIkController`'s `status` output, the CLI and the user study all speak the same words.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np

from glfd_drake.atomic_files import write_text_atomically
from glfd_drake.errors import GlfdInputError
from glfd_drake.input_files import read_text_input

#: Human names of the six UR joints, for messages ("wrist 3 joint").
JOINT_NAMES = ("shoulder pan", "shoulder lift", "elbow", "wrist 1", "wrist 2", "wrist 3")


class ReproductionStatus(IntEnum):
    """Why a sample of a reproduction failed; the codes of `GhaIkController`'s `status` output.

    The values 1-3 are those of `PoseClass` (same words). A sample can fail for several reasons: the
    report lists each one, the controller's `status` output gives the first in `STATUS_PRIORITY`.
    """

    OK = 0
    UNREACHABLE = 1  # no IK solution inside the joint limits: the arm holds its last configuration
    COLLISION = 2  # the configuration, or the interpolated motion into it, collides
    LARGE_CONFIGURATION_CHANGE = 3  # the joint step from the previous sample exceeds the bound
    OUTSIDE_REGION = 4  # no R* pose within the grid resolution (position) and orientation tolerance
    VELOCITY_LIMIT = 5  # the joint step over the sample spacing exceeds the UR5 velocity limits
    TRACKING_ERROR = 6  # FK of the configuration misses the target (only when held, or a bug)

    @property
    def reason(self) -> str:
        """Snake-case word used in reports and JSON (`large_configuration_change`)."""
        return self.name.lower()


#: Order in which a single status code is chosen when a sample fails for several reasons.
STATUS_PRIORITY = (
    ReproductionStatus.UNREACHABLE,
    ReproductionStatus.COLLISION,
    ReproductionStatus.LARGE_CONFIGURATION_CHANGE,
    ReproductionStatus.VELOCITY_LIMIT,
    ReproductionStatus.TRACKING_ERROR,
    ReproductionStatus.OUTSIDE_REGION,
)

_REASON_WORDS = {
    "unreachable": "unreachable",
    "collision": "collision",
    "large_configuration_change": "large configuration change",
    "outside_region": "outside the region of reproducible motions",
    "velocity_limit": "joint velocity limit exceeded",
    "tracking_error": "tracking error",
}


@dataclass
class ReproductionFailure:
    """One reason why one sample is not reproduced well.

    Attributes:
        index: sample index in the trajectory.
        t: sample time, seconds.
        reason: a `ReproductionStatus.reason` word.
        joint: the joint concerned (largest step / speed ratio), when the reason has one.
        value: the measured quantity: the joint step in rad (large_configuration_change), the ratio of
            speed to limit (velocity_limit), the distance in m to the nearest R* pose (outside_region),
            the position error in m (tracking_error), the fraction along the motion into the sample
            where the first colliding configuration lies, 1.0 at the sample itself (collision).
        detail: free words, e.g. the colliding bodies (named at the first sample of each run of
            consecutive colliding samples and quoted by the rest of the run).
    """

    index: int
    t: float
    reason: str
    joint: int | None = None
    value: float | None = None
    detail: str | None = None

    def to_dict(self) -> dict:
        """The JSON object: always index, t, reason; the optional fields only when set."""
        result = {"index": int(self.index), "t": float(self.t), "reason": self.reason}
        if self.joint is not None:
            result["joint"] = int(self.joint)
        if self.value is not None:
            result["value"] = float(self.value)
        if self.detail is not None:
            result["detail"] = self.detail
        return result

    @classmethod
    def from_dict(cls, data: dict) -> ReproductionFailure:
        return cls(
            index=int(data["index"]),
            t=float(data["t"]),
            reason=str(data["reason"]),
            joint=None if data.get("joint") is None else int(data["joint"]),
            value=None if data.get("value") is None else float(data["value"]),
            detail=data.get("detail"),
        )

    def words(self) -> str:
        """The failure as a sentence fragment: 'large configuration change, wrist 3 joint 2.90 rad'."""
        text = _REASON_WORDS.get(self.reason, self.reason.replace("_", " "))
        joint = JOINT_NAMES[self.joint] + " joint" if self.joint is not None else None
        if self.reason == "large_configuration_change" and joint is not None:
            text += f", {joint} {self.value:.2f} rad"
        elif self.reason == "velocity_limit" and joint is not None:
            text += f", {joint} at {self.value:.1f}x its limit"
        elif self.reason == "outside_region" and self.value is not None:
            text += f", nearest R* pose {self.value * 1000:.0f} mm away"
        elif self.reason == "tracking_error" and self.value is not None:
            text += f", {self.value * 1000:.2f} mm"
        if self.detail:
            text += f" ({self.detail})"
        return text


@dataclass
class ReproductionReport:
    """The verdict on a joint trajectory reproducing a tool-pose trajectory (JSON of DESIGN.md).

    Attributes:
        reproducible: True when no sample failed (see `ReproductionThresholds`).
        max_joint_step: largest L-infinity joint change between consecutive samples, rad.
        max_tracking_error_m: largest FK position error over the samples that had an IK solution, m.
        max_tracking_error_rad: largest FK rotation error over those samples, rad.
        collisions: number of samples whose configuration or incoming motion collides.
        failures: every (sample, reason) pair, ordered by sample index.
        method: "gha", "naive" or "optimal".
        num_samples: number of samples.
        max_joint_velocity_ratio: largest |dq/dt| / velocity limit over joints and samples.
        summed_joint_motion: sum over samples of the L-infinity joint step, rad (the optimal's cost).
        joint_step_bound: the L-infinity bound (rad) every step is checked against -- along interpolated
            poses for samples farther apart than the densification spacing (`reproduction.densification`).
        thresholds: the thresholds used, resolved to numbers.
        timing_s: seconds spent choosing configurations ("pick") and verifying them ("verify").
        retiming: empty, or what retiming the path to the robot's limits did (`retiming.Retiming.summary`:
            the demonstrated and retimed durations, the slowed parts and the limits active on each); a
            retimed report counts no `velocity_limit` failures.
    """

    reproducible: bool
    max_joint_step: float
    max_tracking_error_m: float
    max_tracking_error_rad: float
    collisions: int
    failures: list[ReproductionFailure] = field(default_factory=list)
    method: str = "gha"
    num_samples: int = 0
    max_joint_velocity_ratio: float = 0.0
    summed_joint_motion: float = 0.0
    joint_step_bound: float = 0.0
    thresholds: dict = field(default_factory=dict)
    timing_s: dict = field(default_factory=dict)
    retiming: dict = field(default_factory=dict)

    def failures_with_reason(self, reason: str) -> np.ndarray:
        """Sorted sample indices that failed for `reason` (a word or a `ReproductionStatus`)."""
        word = reason.reason if isinstance(reason, ReproductionStatus) else str(reason)
        return np.array(sorted({f.index for f in self.failures if f.reason == word}), dtype=int)

    @property
    def reason_counts(self) -> dict:
        """Number of failing samples per reason."""
        counts = {}
        for failure in self.failures:
            counts[failure.reason] = counts.get(failure.reason, 0) + 1
        return counts

    def to_dict(self) -> dict:
        data = dataclasses.asdict(self)
        data["failures"] = [failure.to_dict() for failure in self.failures]
        return data

    def to_json(self, path=None) -> str:
        """Returns the report as JSON text and, when `path` is given, writes it there atomically."""
        text = json.dumps(self.to_dict(), indent=2, allow_nan=False)
        if path is not None:
            write_text_atomically(path, text + "\n")
        return text

    @classmethod
    def from_dict(cls, data: dict) -> ReproductionReport:
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise GlfdInputError(f"reproduction report: unknown field(s) {', '.join(unknown)}")
        values = dict(data)
        values["failures"] = [ReproductionFailure.from_dict(f) for f in data.get("failures", [])]
        return cls(**values)

    @classmethod
    def from_json(cls, path_or_text) -> ReproductionReport:
        """Reads a report from a JSON file path, or from JSON text."""
        text = str(path_or_text)
        if not text.lstrip().startswith("{"):
            text = read_text_input(path_or_text, "reproduction report")
        try:
            return cls.from_dict(json.loads(text))
        except (json.JSONDecodeError, KeyError, TypeError) as error:
            raise GlfdInputError(f"{path_or_text}: not a reproduction report ({error})") from error

    def describe(self, max_lines: int = 20) -> str:
        """The verdict and the failures in words, one line per run of consecutive failing samples.

        Example line: "t=1.24 s: large configuration change, wrist 3 joint 2.90 rad". Consecutive
        samples failing for the same reasons share one line "t=1.24-1.31 s (8 samples): ...", which
        quotes the worst sample of the run for each reason.
        """
        verdict = "reproducible" if self.reproducible else "NOT reproducible"
        lines = [
            f"{self.method}: {verdict} ({self.num_samples} samples); max joint step "
            f"{self.max_joint_step:.3f} rad (bound {self.joint_step_bound:.3f}), joint speed "
            f"{self.max_joint_velocity_ratio:.2f}x limit, tracking {self.max_tracking_error_m * 1000:.3g} mm"
            f" / {math.degrees(self.max_tracking_error_rad):.3g} deg, {self.collisions} colliding samples"
        ]
        runs = _failure_runs(self.failures)
        for run in runs[:max_lines]:
            first, last = run[0][0].t, run[-1][0].t
            digits = 2 if len(run) == 1 or round(first, 2) != round(last, 2) else 3
            when = (
                f"t={first:.{digits}f} s"
                if len(run) == 1
                else f"t={first:.{digits}f}-{last:.{digits}f} s ({len(run)} samples)"
            )
            words = []
            for position in range(len(run[0])):
                failures = [sample[position] for sample in run]
                worst = max(failures, key=lambda f: abs(f.value or 0.0))
                if worst.detail is None:  # e.g. the colliding bodies, named at the first sample of a run
                    detail = next((f.detail for f in failures if f.detail), None)
                    worst = dataclasses.replace(worst, detail=detail)
                words.append(worst.words())
            lines.append(f"  {when}: " + "; ".join(words))
        if len(runs) > max_lines:
            lines.append(f"  ... and {len(runs) - max_lines} more")
        return "\n".join(lines)


def _failure_runs(failures) -> list[list[list[ReproductionFailure]]]:
    """Groups failures per sample, then samples into runs of consecutive indices with the same reasons.

    Returns:
        runs; each run a list of samples; each sample the list of its failures in `STATUS_PRIORITY` order.
    """
    order = [status.reason for status in STATUS_PRIORITY]
    per_sample = {}
    for failure in failures:
        per_sample.setdefault(failure.index, []).append(failure)
    runs = []
    for index in sorted(per_sample):
        sample = sorted(per_sample[index], key=lambda f: order.index(f.reason) if f.reason in order else 99)
        reasons = [f.reason for f in sample]
        if runs and runs[-1][-1][0].index == index - 1 and [f.reason for f in runs[-1][-1]] == reasons:
            runs[-1].append(sample)
        else:
            runs.append([sample])
    return runs


def primary_status(reasons) -> ReproductionStatus:
    """The single status code for a set of reason words (first in `STATUS_PRIORITY`), OK when empty."""
    reasons = set(reasons)
    for status in STATUS_PRIORITY:
        if status.reason in reasons:
            return status
    return ReproductionStatus.OK


def per_sample_status(report: ReproductionReport) -> np.ndarray:
    """(N,) int status code per sample from a report, as `GhaIkController` would output it."""
    reasons = [set() for _ in range(report.num_samples)]
    for failure in report.failures:
        reasons[failure.index].add(failure.reason)
    return np.array([int(primary_status(r)) for r in reasons], dtype=int)
