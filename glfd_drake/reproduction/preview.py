"""The live reproduction preview: `reproduce`'s choice one sample at a time, and the verdict so far.

While a person demonstrates, the GUI runs the paper's motion generator on the poses as they arrive (the
`GhaIkController` system, one step per control period) and shows the verdict of the reproduction so far:
green until a sample fails, then where (the time and TCP position of the first failing sample) and why
(its reason and joint). `preview_step` is that step as a pure function on a `PreviewState`, so the
controller, the soundness benchmark and the simulated study's rehearsals compute exactly the same thing;
with the same samples it reproduces `reproduce`'s joint trajectory and per-sample failures
(`choose_configuration`, `step_failures`; tests/test_gha_ik_controller.py).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from glfd_drake.reproduction.gha_method import choose_configuration
from glfd_drake.reproduction.report import ReproductionFailure, ReproductionStatus, primary_status
from glfd_drake.reproduction.verification import step_failures


@dataclasses.dataclass(frozen=True)
class PreviewVerdict:
    """The verdict of the reproduction so far.

    Attributes:
        status: `ReproductionStatus` code of the first failing sample (0: no sample failed yet).
        t: time (s) of that sample (nan before any failure).
        p_WT: (3,) its target TCP position in the world (nan before any failure).
        joint, value: the failure's joint and value where its reason has them (None otherwise).
        failed_samples: how many samples have failed so far.
        samples: how many samples were previewed so far.
    """

    status: int = 0
    t: float = float("nan")
    p_WT: tuple = (float("nan"),) * 3
    joint: int | None = None
    value: float | None = None
    failed_samples: int = 0
    samples: int = 0

    @property
    def ok(self) -> bool:
        return self.status == int(ReproductionStatus.OK)

    def words(self) -> str:
        """One line for the GUI: "reproduction so far: ok" or "reproduction fails at t=1.24 s: ..."."""
        if self.samples == 0:
            return "reproduction preview: waiting for the tool"
        if self.ok:
            return "reproduction so far: ok"
        failure = ReproductionFailure(
            index=0, t=self.t, reason=ReproductionStatus(self.status).reason, joint=self.joint, value=self.value
        )
        where = ", ".join(f"{v:.2f}" for v in self.p_WT)
        return f"reproduction fails at t={self.t:.2f} s ({where}) m: {failure.words()}"


@dataclasses.dataclass(frozen=True)
class PreviewState:
    """What the preview remembers between samples.

    Attributes:
        q: (6,) the last commanded configuration (held while a pose is unreachable).
        has_solution: some sample had an IK solution (the continuity term needs a previous one).
        has_sample: some sample was processed (the step checks need a previous sample).
        t_previous, p_previous: time and target TCP position of the previous sample.
        status: `ReproductionStatus` code of the last sample.
        q_free: collision status of `q`: 1 free, 0 colliding, -1 unknown.
        verdict: the `PreviewVerdict` so far.
    """

    q: np.ndarray
    has_solution: bool = False
    has_sample: bool = False
    t_previous: float = 0.0
    p_previous: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))
    status: int = 0
    q_free: int = -1
    verdict: PreviewVerdict = dataclasses.field(default_factory=PreviewVerdict)

    @classmethod
    def initial(cls, initial_configuration) -> PreviewState:
        """The state before the first sample: `initial_configuration` held, nothing previewed."""
        return cls(q=np.asarray(initial_configuration, dtype=float).reshape(6).copy())


def preview_step(
    robot,
    gha_map,
    state: PreviewState,
    t: float,
    X_WT: np.ndarray,
    *,
    k: int = 5,
    continuity_weight: float,
    thresholds=None,
    avoid_collisions: bool = True,
):
    """One sample of the live reproduction: the configuration `reproduce` chooses and the sample's failures.

    Args:
        robot: the `ReproductionRobot`.
        gha_map: the `GhaMap` (R* and its configurations; its placed objects are in the checker).
        state: the `PreviewState` before this sample.
        t: the sample's time (s).
        X_WT: (4, 4) the demonstrated TCP pose.
        k, continuity_weight, avoid_collisions: as for `reproduce`.
        thresholds: what counts as a failure (`ReproductionThresholds`).

    Returns:
        (the new PreviewState, the sample's list of `ReproductionFailure`).
    """
    X_WT = np.asarray(X_WT, dtype=float)
    previous_solution = state.q if state.has_solution else None
    q, free, neighbours = choose_configuration(
        robot, gha_map, X_WT, previous_solution, k, continuity_weight, avoid_collisions
    )
    reachable = q is not None
    if not reachable:
        q = state.q
        free = None if state.q_free < 0 else bool(state.q_free > 0)
    failures = step_failures(
        robot,
        state.t_previous if state.has_sample else None,
        state.q if state.has_sample else None,
        state.p_previous if state.has_sample else None,
        t,
        q,
        X_WT,
        reachable,
        thresholds,
        gha_map,
        neighbours,
        free,
    )
    status = int(primary_status(f.reason for f in failures))
    verdict = state.verdict
    counted = [f for f in failures if _counts(f, thresholds)]
    if counted:
        if verdict.ok:
            first = next(f for f in counted if f.reason == ReproductionStatus(_primary(counted)).reason)
            verdict = dataclasses.replace(
                verdict,
                status=_primary(counted),
                t=float(t),
                p_WT=tuple(float(v) for v in X_WT[:3, 3]),
                joint=first.joint,
                value=first.value,
            )
        verdict = dataclasses.replace(verdict, failed_samples=verdict.failed_samples + 1)
    verdict = dataclasses.replace(verdict, samples=verdict.samples + 1)
    new_state = PreviewState(
        q=np.asarray(q, dtype=float).copy(),
        has_solution=reachable or state.has_solution,
        has_sample=True,
        t_previous=float(t),
        p_previous=X_WT[:3, 3].copy(),
        status=status,
        q_free=(-1 if free is None else int(bool(free))) if reachable else state.q_free,
        verdict=verdict,
    )
    return new_state, failures


def _counts(failure, thresholds) -> bool:
    """Whether a failure counts for the verdict (`outside_region` only when the thresholds require it)."""
    require = True if thresholds is None else bool(thresholds.require_inside_region)
    return require or failure.reason != ReproductionStatus.OUTSIDE_REGION.reason


def _primary(failures) -> int:
    return int(primary_status(f.reason for f in failures))
