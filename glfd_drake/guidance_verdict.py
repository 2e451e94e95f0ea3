"""The GUI's verdict: the exact status of the tool and the verdict of the live reproduction preview.

What the demonstrator is promised is "green means the robot can do it". The GUI says green at an instant
when both hold:

- the tool's own status (`tool_status`: an exact check of the actual pose -- IK, joint limits, collision,
  nearness to the map's configurations as `reproduce` chooses) is "inside R*", and
- the reproduction so far (`reproduction.preview`: the paper's motion generator run on the demonstrated
  poses as they arrive, as the `GhaIkController` does) has not failed; the motion is judged, not the
  map's membership test (``require_inside_region=False``, which the tool status covers).

The voxels remain what the demonstrator sees ahead of the tool; the arrow and the status lines show this
verdict. `judge_demonstration` applies the same two functions to a recorded demonstration, sample by
sample, so the soundness benchmark and the simulated study judge exactly as the GUI does.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from glfd_drake.gha.pose_class import PoseClass
from glfd_drake.guidance import NO_VOXEL
from glfd_drake.reproduction.preview import PreviewState, PreviewVerdict, preview_step
from glfd_drake.reproduction.report import ReproductionStatus
from glfd_drake.reproduction.selection import DEFAULT_CONTINUITY_WEIGHT
from glfd_drake.reproduction.thresholds import ReproductionThresholds
from glfd_drake.tool_status import DEFAULT_K, status_words, task_space_bounds, tool_status

#: What the preview calls a failure in the GUI: the motion's own failures (not `outside_region`).
GUI_PREVIEW_THRESHOLDS = ReproductionThresholds(require_inside_region=False)


@dataclasses.dataclass(frozen=True)
class GuiVerdict:
    """The verdict the GUI shows at one instant.

    Attributes:
        tool_code: the tool's status code (`PoseClass` code, or `NO_VOXEL` outside the task space).
        preview: the `PreviewVerdict` of the reproduction so far.
    """

    tool_code: int
    preview: PreviewVerdict

    @property
    def green(self) -> bool:
        return self.tool_code == int(PoseClass.REPRODUCIBLE) and self.preview.ok

    @property
    def reason(self) -> str | None:
        """Why it is not green: the preview's failure reason first (it has happened), else the tool's."""
        if not self.preview.ok:
            return ReproductionStatus(self.preview.status).reason
        if self.tool_code == NO_VOXEL:
            return "outside_task_space"
        if self.tool_code != int(PoseClass.REPRODUCIBLE):
            return PoseClass(self.tool_code).reason
        return None

    def lines(self) -> list[str]:
        """The two status lines of the GUI: the tool's status and the reproduction so far."""
        return [f"tool: {status_words(self.tool_code)}", self.preview.words()]


@dataclasses.dataclass(frozen=True)
class DemonstrationJudgement:
    """The GUI's verdict along a demonstration, sample by sample.

    Attributes:
        tool_code: (N,) the tool status code of each sample.
        preview_ok: (N,) whether the reproduction so far was still ok after each sample.
        preview: the final `PreviewVerdict` (of the samples previewed).
        samples_judged: how many samples were judged (all, unless stopped at the first flag).
    """

    tool_code: np.ndarray
    preview_ok: np.ndarray
    preview: PreviewVerdict
    samples_judged: int

    @property
    def green(self) -> np.ndarray:
        """(samples_judged,) whether the GUI showed green after each sample."""
        n = self.samples_judged
        return (self.tool_code[:n] == int(PoseClass.REPRODUCIBLE)) & self.preview_ok[:n]

    @property
    def flagged(self) -> bool:
        return not bool(np.all(self.green))

    @property
    def first_flag(self) -> tuple[int, str] | None:
        """(sample index, reason) of the first sample at which the GUI was not green, or None."""
        red = np.flatnonzero(~self.green)
        if red.size == 0:
            return None
        index = int(red[0])
        if not self.preview_ok[index]:
            return index, ReproductionStatus(self.preview.status).reason
        return index, GuiVerdict(int(self.tool_code[index]), PreviewVerdict(samples=1)).reason


def judge_demonstration(
    t,
    X_WT,
    robot,
    gha_map,
    *,
    initial_configuration=None,
    k: int = DEFAULT_K,
    continuity_weight: float = DEFAULT_CONTINUITY_WEIGHT,
    thresholds: ReproductionThresholds = GUI_PREVIEW_THRESHOLDS,
    bounds=None,
    until_first_flag: bool = False,
    until_preview_failure: bool = False,
) -> DemonstrationJudgement:
    """The GUI's verdict on a demonstration: `tool_status` of every sample and `preview_step` along them.

    Args:
        t: (N,) sample times (s), at the preview's period.
        X_WT: (N, 4, 4) the demonstrated tool poses.
        robot: the `ReproductionRobot` of the map's scenario.
        gha_map: the `GhaMap` (placed objects included).
        initial_configuration: what the preview holds before the first reachable sample (default home).
        k, continuity_weight: as for `reproduce` (and the GUI's controller).
        thresholds: what the preview calls a failure (the GUI's: `GUI_PREVIEW_THRESHOLDS`).
        bounds: the mapped space (`tool_status.task_space_bounds`), computed when None.
        until_first_flag: stop the preview at the first sample the GUI does not show green (enough to
            know whether and where a demonstration is flagged).
        until_preview_failure: stop the preview at its first failure (enough to know how long before it
            the tool status turned red).

    Returns:
        The `DemonstrationJudgement`.
    """
    t = np.asarray(t, dtype=float)
    X_WT = np.asarray(X_WT, dtype=float).reshape(-1, 4, 4)
    bounds = task_space_bounds(gha_map) if bounds is None else bounds
    codes = tool_status(X_WT, robot, gha_map, k=k, continuity_weight=continuity_weight, bounds=bounds).code
    initial = robot.home_configuration if initial_configuration is None else initial_configuration
    state = PreviewState.initial(initial)
    preview_ok = np.ones(len(t), dtype=bool)
    last = len(t)
    if until_first_flag:
        bad = np.flatnonzero(codes != int(PoseClass.REPRODUCIBLE))
        last = int(bad[0]) + 1 if bad.size else len(t)
    judged = last
    for index in range(last):
        state, _ = preview_step(
            robot,
            gha_map,
            state,
            float(t[index]),
            X_WT[index],
            k=k,
            continuity_weight=continuity_weight,
            thresholds=thresholds,
        )
        preview_ok[index] = state.verdict.ok
        if (until_first_flag or until_preview_failure) and not state.verdict.ok:
            judged = index + 1
            break
    preview_ok[judged:] = state.verdict.ok
    return DemonstrationJudgement(tool_code=codes, preview_ok=preview_ok, preview=state.verdict, samples_judged=judged)


def warning_lead(judgement: DemonstrationJudgement, t) -> float | None:
    """How long (s) before the preview's first failure the GUI turned red (0 when at the same sample);
    None when the preview did not fail among the judged samples."""
    failed = np.flatnonzero(~judgement.preview_ok[: judgement.samples_judged])
    if failed.size == 0:
        return None
    first = judgement.first_flag
    return float(np.asarray(t)[failed[0]] - np.asarray(t)[first[0]])
