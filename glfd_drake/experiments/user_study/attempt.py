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
"""

from __future__ import annotations

import math

import numpy as np

from glfd_drake.cdmp import CartesianDmp
from glfd_drake.errors import GlfdInputError
from glfd_drake.experiments.placement import Workbench, seam_tool_axis_O
from glfd_drake.experiments.user_study.guided_screen import _GuidedScreen
from glfd_drake.experiments.user_study.habits import _snap
from glfd_drake.experiments.user_study.hand_motion import _demonstrate, _planned_motion
from glfd_drake.experiments.user_study.placed_object_maps import _OBJECT_NAME, _PlacedObjectMaps
from glfd_drake.reproduction import ReproductionRobot, ReproductionThresholds, primary_status, reproduce
from glfd_drake.scenario import make_collision_checker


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

    # -- placements
    def valid(self, placement) -> bool:
        """Whether the object fits at `placement` (x, y, yaw_deg): on the bench, clear of wall and robot."""
        x, y, yaw_deg = placement
        return bool(self.workbench.placement_valid(self.size, [x], [y], [math.radians(yaw_deg)])[0])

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
    def attempt(self, rng, participant, placement, technique):
        """Welds once: returns (reproducible, reason, {reason: failing samples}, samples outside R*, detail)."""
        view, X_WC, _ = self.maps.view(placement)
        t, p, R = _planned_motion(
            placement, technique, participant, self.seam, self.tool_axis_O, self.workbench.surface_z, rng
        )
        demo = _demonstrate(rng, t, p, R, participant)
        # Zero-phase low-pass of the tracker data first (what `glfd learn --smooth` does): fitted raw,
        # the DMP takes its start velocity from the first, noisy samples and swerves by centimetres.
        model = CartesianDmp(self.kernels).fit(demo.smoothed(cutoff_hz=self.smoothing_hz))
        rollout = model.rollout(dt=self.reproduction_dt)
        self.checker.AddCollisionShapeToFrame(_OBJECT_NAME, self.checker.plant().world_frame(), self.shape, X_WC)
        try:
            _, report = reproduce(view, rollout, robot=self.robot, thresholds=self.thresholds)
        finally:
            self.checker.RemoveAllAddedCollisionShapes(_OBJECT_NAME)
        failing = {}
        for failure in report.failures:
            failing.setdefault(failure.reason, set()).add(failure.index)
        counting = {r for r in failing if self.thresholds.require_inside_region or r != "outside_region"}
        reason = None if report.reproducible else primary_status(counting).reason
        detail = next((f.detail for f in report.failures if f.reason == reason and f.detail), None)
        return (
            report.reproducible,
            reason,
            {k: len(v) for k, v in sorted(failing.items())},
            len(failing.get("outside_region", ())),
            detail,
        )

    # -- what a guided person sees (the screen is the study's: its shown voxels are cached per study)
    def shown_voxels(self, view, placement, technique, participant):
        """The red voxels on screen along the planned motion (`guided_screen._GuidedScreen.shown_voxels`)."""
        return self.screen.shown_voxels(view, placement, technique, participant)

    def red_looks(self, rng, participant, view, placement, technique, caution, shown=None) -> int:
        """The person's red looks along the planned motion (`guided_screen._GuidedScreen.red_looks`)."""
        return self.screen.red_looks(rng, participant, view, placement, technique, caution, shown)
