"""One attempt of the study: the object placed, the demonstration tracked, fitted, reproduced, judged.

Every attempt runs the paper's pipeline: tool poses at 100 Hz (`hand_motion`) -> `Demonstration` ->
`CartesianDmp.fit` -> rollout -> `reproduce` on the map with the object added (R* updated with
`GhaMap.update_for_object`, `placed_object_maps`; the reproduction's collision checker holding the object
too) -> success, or the failure's reason.

The tracker data are low-pass filtered at 5 Hz (zero phase, `Demonstration.smoothed`) before the CDMP
fit, as `glfd learn --smooth 5` would do. The verdict is the reproduction's
(`ReproductionReport.reproducible`) with ``require_inside_region=False``: what counts is what the UR5
would do (joint jumps, unreachable poses, collisions with the scene and the object, speed), not the map's
membership test, so both conditions are judged alike; samples outside R* are still counted per attempt.
An attempt's reason is the first of the failing samples' reasons in `reproduction.STATUS_PRIORITY`.

A guided person also watches the GUI while welding (and while rehearsing, `_Study.rehearse`): its verdict
along the tracked motion is `guidance_verdict.judge_demonstration` on the samples the GUI's preview sees (the
100 Hz tracker stream at the preview's 50 Hz), with the object in the reproduction's collision checker.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math

import numpy as np

from glfd_drake.cdmp import CartesianDmp
from glfd_drake.errors import GlfdInputError
from glfd_drake.experiments.placement import Workbench, seam_tool_axis_O
from glfd_drake.experiments.user_study.guided_screen import _GuidedScreen
from glfd_drake.experiments.user_study.habits import _snap
from glfd_drake.experiments.user_study.hand_motion import TRACKER_RATE_HZ, _demonstrate, _planned_motion
from glfd_drake.experiments.user_study.placed_object_maps import _OBJECT_NAME, _PlacedObjectMaps
from glfd_drake.guidance_verdict import judge_demonstration
from glfd_drake.reproduction import ReproductionRobot, ReproductionThresholds, primary_status, reproduce
from glfd_drake.scenario import make_collision_checker
from glfd_drake.tool_status import task_space_bounds

#: The GUI's preview runs at this period (s): what it sees of the 100 Hz tracker stream.
GUI_PREVIEW_PERIOD = 0.02


@dataclasses.dataclass(frozen=True)
class AttemptResult:
    """One attempt's outcome.

    Attributes:
        reproducible: the UR5 reproduction's verdict.
        reason: the failure's reason word, None on success.
        failing: {reason: failing samples}.
        outside: samples outside R*.
        detail: the colliding bodies of the first collision, when the reason is a collision.
        gui: what the GUI showed while the person welded (`guidance_verdict.DemonstrationJudgement`), when
            watched; None otherwise.
    """

    reproducible: bool
    reason: str | None
    failing: dict
    outside: int
    detail: str | None
    gui: object = None


class _Study:
    """The study's setting (scene, map, object, seam, UR5, screen) and one attempt in it.

    Both behaviours (`unguided`, `guided`) place the object and weld through this one setting, so that
    they are judged alike and share the R* updates of the placements they have in common.

    Args:
        gha_map: the map, with its scenario.
        shape: the weld object (a Drake `Box`).
        seam: the marked edge in the object frame.
        attempts: attempts per condition.
        kernels: CDMP kernels per channel.
        require_inside_region: count samples outside R* as failures.
        reproduction_dt: sample period (s) of the reproduced rollout.
        seed: the study's seed (participant i's conditions draw from Generator((seed, i, condition))).
        smoothing_hz: cutoff of the low-pass applied to the tracker data before the fit.
    """

    def __init__(
        self, gha_map, shape, seam, attempts, kernels, require_inside_region, reproduction_dt, seed=0, smoothing_hz=5.0
    ):
        self.map = gha_map
        self.scenario = gha_map.scenario
        self.shape = shape
        self.size = np.array([shape.width(), shape.depth(), shape.height()])
        self.seam = seam
        self.tool_axis_O = seam_tool_axis_O(shape, seam)
        self.attempts = attempts
        self.kernels = kernels
        self.reproduction_dt = float(reproduction_dt)
        self.seed = int(seed)
        self.smoothing_hz = float(smoothing_hz)
        self.workbench = Workbench.from_scenario(self.scenario)
        self.maps = _PlacedObjectMaps(gha_map, shape, self.workbench.surface_z)
        self.checker = make_collision_checker(self.scenario)
        self.robot = ReproductionRobot.from_scenario(self.scenario, collision_checker=self.checker)
        self.thresholds = ReproductionThresholds(require_inside_region=require_inside_region)
        self.voxel = gha_map.grid_resolution
        self.screen = _GuidedScreen(gha_map, self.size, seam, self.tool_axis_O, self.workbench.surface_z)
        self.bounds = task_space_bounds(gha_map)

    @contextlib.contextmanager
    def _object_in_checker(self, X_WC):
        """The reproduction robot's checker holds the weld object while inside the block."""
        self.checker.AddCollisionShapeToFrame(_OBJECT_NAME, self.checker.plant().world_frame(), self.shape, X_WC)
        try:
            yield
        finally:
            self.checker.RemoveAllAddedCollisionShapes(_OBJECT_NAME)

    def _tracked(self, rng, participant, placement, technique):
        """A tracked weld motion (100 Hz) of the plan: the intended motion plus the hand and the tracker."""
        t, p, R = _planned_motion(
            placement, technique, participant, self.seam, self.tool_axis_O, self.workbench.surface_z, rng
        )
        return _demonstrate(rng, t, p, R, participant)

    def gui_verdict(self, view, X_WC, demo):
        """What the GUI shows along a tracked motion: `judge_demonstration` on the samples its preview sees."""
        step = max(1, int(round(GUI_PREVIEW_PERIOD * TRACKER_RATE_HZ)))
        t, X = demo.t[::step], demo.poses()[::step]
        with self._object_in_checker(X_WC):
            return judge_demonstration(t - t[0], X, self.robot, view, bounds=self.bounds, until_first_flag=True)

    def rehearse(self, rng, participant, placement, technique):
        """The person rehearses the weld with the tracked tool, watching the GUI; returns its judgement."""
        view, X_WC, _ = self.maps.view(placement)
        return self.gui_verdict(view, X_WC, self._tracked(rng, participant, placement, technique))

    # -- placements
    def valid(self, placement) -> bool:
        """Whether the object fits at `placement` (x, y, yaw_deg): on the bench, clear of wall and robot."""
        return bool(self.valid_many([placement])[0])

    def valid_many(self, placements) -> np.ndarray:
        """(M,) `valid` of many placements in one vectorised test (a person scanning the bench judges
        hundreds of spots; one test per spot cost most of a study's time)."""
        placements = np.asarray(placements, dtype=float).reshape(-1, 3)
        yaw = np.array([math.radians(v) for v in placements[:, 2]])
        return self.workbench.placement_valid(self.size, placements[:, 0], placements[:, 1], yaw)

    def draw_placement(self, rng, participant, avoid=None):
        """A placement from the participant's habit (redrawn until it fits, at least 15 cm from `avoid`)."""
        lower, upper = self.workbench.support_extent()
        for _ in range(1000):
            if math.isinf(participant.placement_sigma[0]):
                x, y = rng.uniform(lower, upper)
            else:
                x, y = rng.normal(participant.preferred_xy, participant.placement_sigma)
            yaw = participant.preferred_yaw_deg + rng.normal(0.0, 6.0)
            placement = _snap(x, y, yaw)
            if avoid is not None and math.hypot(placement[0] - avoid[0], placement[1] - avoid[1]) < 0.15:
                continue
            if self.valid(placement):
                return placement
        raise GlfdInputError(
            "could not place the weld object on the workbench in 1000 tries; is it larger than the free table?"
        )

    # -- an attempt
    def attempt(self, rng, participant, placement, technique, watch: bool = False) -> AttemptResult:
        """Welds once (tracked, fitted, reproduced on the UR5); with `watch`, also what the GUI showed."""
        view, X_WC, _ = self.maps.view(placement)
        demo = self._tracked(rng, participant, placement, technique)
        gui = self.gui_verdict(view, X_WC, demo) if watch else None
        # Zero-phase low-pass of the tracker data first (what `glfd learn --smooth` does): fitted raw,
        # the DMP takes its start velocity from the first, noisy samples and swerves by centimetres.
        model = CartesianDmp(self.kernels).fit(demo.smoothed(cutoff_hz=self.smoothing_hz))
        rollout = model.rollout(dt=self.reproduction_dt)
        with self._object_in_checker(X_WC):
            _, report = reproduce(view, rollout, robot=self.robot, thresholds=self.thresholds)
        failing = {}
        for failure in report.failures:
            failing.setdefault(failure.reason, set()).add(failure.index)
        counting = {r for r in failing if self.thresholds.require_inside_region or r != "outside_region"}
        reason = None if report.reproducible else primary_status(counting).reason
        detail = next((f.detail for f in report.failures if f.reason == reason and f.detail), None)
        return AttemptResult(
            report.reproducible,
            reason,
            {k: len(v) for k, v in sorted(failing.items())},
            len(failing.get("outside_region", ())),
            detail,
            gui,
        )

    # -- what a guided person sees (the screen is the study's: its shown voxels are cached per study)
    def shown_voxels(self, view, placement, technique, participant):
        """The red voxels on screen along the planned motion (`guided_screen._GuidedScreen.shown_voxels`)."""
        return self.screen.shown_voxels(view, placement, technique, participant)

    def red_looks(self, rng, participant, view, placement, technique, caution, shown=None) -> int:
        """The person's red looks along the planned motion (`guided_screen._GuidedScreen.red_looks`)."""
        return self.screen.red_looks(rng, participant, view, placement, technique, caution, shown)
