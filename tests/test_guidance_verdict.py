"""The GUI's verdict: `judge_demonstration` is the reproduction (its preview fails exactly where `reproduce`'s
report first fails) plus the tool's exact status, and the live guidance diagram shows exactly that verdict
(the controller's preview, the filter's tool status, the status lines and the failure marker)."""

import numpy as np
import pytest
from pydrake.geometry import Meshcat, MeshcatParams
from pydrake.systems.analysis import Simulator
from reproduction_testing import reproduction_map, reproduction_robot

from glfd_drake.demo import Demonstration
from glfd_drake.diagrams import build_guidance_diagram
from glfd_drake.experiments.random_demonstrations import random_demonstrations
from glfd_drake.guidance_verdict import GUI_PREVIEW_THRESHOLDS, GuiVerdict, judge_demonstration
from glfd_drake.reproduction import STATUS_PRIORITY, ReproductionStatus, reproduce
from glfd_drake.reproduction.preview import PreviewVerdict
from glfd_drake.systems.pose_sources import DemoPoseSource
from glfd_drake.tool_status import status_words, tool_status


@pytest.fixture(scope="module")
def demos():
    gha_map = reproduction_map()
    return random_demonstrations(gha_map.scenario.task_space, 24, seed=4)


def _first_failure(report):
    """(index, reason) of the first failing sample of a report, its reason the first by STATUS_PRIORITY."""
    failures = [f for f in report.failures if f.reason != "outside_region"]
    if not failures:
        return None
    index = min(f.index for f in failures)
    reasons = {f.reason for f in failures if f.index == index}
    return index, next(s.reason for s in STATUS_PRIORITY if s.reason in reasons)


@pytest.mark.slow
def test_the_preview_fails_where_the_reproduction_first_fails(demos):
    gha_map, robot = reproduction_map(), reproduction_robot()
    failed = passed = 0
    for demo in demos:
        judgement = judge_demonstration(demo.t, demo.X_WT, robot, gha_map)
        _, report = reproduce(gha_map, (demo.t, demo.X_WT), robot=robot, thresholds=GUI_PREVIEW_THRESHOLDS)
        expected = _first_failure(report)
        np.testing.assert_array_equal(judgement.tool_code, tool_status(demo.X_WT, robot, gha_map).code)
        if expected is None:
            assert judgement.preview.ok and judgement.preview_ok.all()
            passed += 1
        else:
            index, reason = expected
            verdict = judgement.preview
            assert (ReproductionStatus(verdict.status).reason, verdict.t) == (reason, pytest.approx(demo.t[index]))
            np.testing.assert_allclose(verdict.p_WT, demo.X_WT[index, :3, 3])
            assert judgement.preview_ok[:index].all() and not judgement.preview_ok[index:].any()
            failed += 1
        # flagged exactly when some sample was not green, first where the GUI first turned red
        green = (judgement.tool_code == 0) & judgement.preview_ok
        assert judgement.flagged == (not green.all())
        if judgement.flagged:
            assert judgement.first_flag[0] == int(np.flatnonzero(~green)[0])
        stopped = judge_demonstration(demo.t, demo.X_WT, robot, gha_map, until_first_flag=True)
        assert (stopped.flagged, stopped.first_flag) == (judgement.flagged, judgement.first_flag)
    assert failed >= 3 and passed >= 3, (failed, passed)


def test_gui_verdict_is_green_only_when_tool_and_preview_are():
    ok = PreviewVerdict(samples=3)
    failed = PreviewVerdict(status=3, t=1.0, p_WT=(0.5, 0.0, 0.1), joint=5, value=2.9, failed_samples=1, samples=9)
    assert GuiVerdict(0, ok).green and GuiVerdict(0, ok).reason is None
    assert not GuiVerdict(2, ok).green and GuiVerdict(2, ok).reason == "collision"
    assert GuiVerdict(-1, ok).reason == "outside_task_space"
    assert not GuiVerdict(0, failed).green and GuiVerdict(2, failed).reason == "large_configuration_change"
    assert failed.words() == (
        "reproduction fails at t=1.00 s (0.50, 0.00, 0.10) m: large configuration change, wrist 3 joint 2.90 rad"
    )
    assert GuiVerdict(0, failed).lines()[0] == "tool: inside R*"


@pytest.mark.slow
def test_the_live_gui_shows_the_verdict_judge_demonstration_computes(demos):
    gha_map, robot = reproduction_map(), reproduction_robot()
    meshcat = Meshcat(MeshcatParams(host="localhost"))
    shown = set()
    for demo in demos[:12]:
        expected = judge_demonstration(demo.t, demo.X_WT, robot, gha_map)
        source = DemoPoseSource.replay(Demonstration.from_poses(demo.t, demo.X_WT))
        diagram = build_guidance_diagram(gha_map.scenario, gha_map, source, meshcat, robot=robot)
        simulator = Simulator(diagram)
        context = simulator.get_mutable_context()
        simulator.Initialize()
        simulator.AdvanceTo(float(demo.t[-1]))
        diagram.ForcedPublish(context)
        gui = diagram.GetSubsystemByName("guidance_meshcat")
        assert gui.status == status_words(int(expected.tool_code[-1]))  # the last pose's exact status
        simulator.AdvanceTo(float(demo.t[-1]) + 0.025)  # the controller's update at the last sample is done
        verdict = diagram.GetOutputPort("preview_verdict").Eval(context)
        assert (verdict.status, verdict.samples) == (expected.preview.status, len(demo.t))
        if not verdict.ok:
            assert verdict.t == pytest.approx(expected.preview.t, abs=1e-9)
            np.testing.assert_allclose(verdict.p_WT, expected.preview.p_WT, atol=1e-9)
        diagram.ForcedPublish(context)
        assert gui.preview_status == expected.preview.words()
        assert gui.status == "no valid tool pose"  # the replay has ended; the preview's verdict stays
        if verdict.ok:
            assert gui.preview_marker is None
        else:
            np.testing.assert_allclose(gui.preview_marker, expected.preview.p_WT, atol=1e-12)
        shown.add(verdict.ok)
        # A new demonstration starts the preview again: nothing previewed, nothing failed.
        diagram.GetSubsystemByName("reproduction_preview").ResetPreview(context)
        restarted = diagram.GetOutputPort("preview_verdict").Eval(context)
        assert (restarted.samples, restarted.status, restarted.failed_samples) == (0, 0, 0)
    assert shown == {True, False}
