"""CdmpLearner: records only the valid samples a source streams and fits the very CDMP `CartesianDmp.fit` fits to
them, when the source ends or on a learn edge; the rollout plays what it learnt."""

import dataclasses

import numpy as np
import pytest
from cdmp_demos import make_demo
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from glfd_drake.cdmp import CartesianDmp
from glfd_drake.systems.cdmp_learner import AddCdmpLearner, LearntCdmp
from glfd_drake.systems.cdmp_rollout import CdmpRollout
from glfd_drake.systems.pose_sources import AddDemoRecorder, ReplayPoseSource


class _FlickeringReplay(ReplayPoseSource):
    """A replay whose samples are invalid 30 ms of every 100 ms (a tracker losing the tool), the window's
    edges half-way between the 10 ms sampling instants."""

    def _CalcPoseSample(self, context):
        sample = super()._CalcPoseSample(context)
        if 0.005 <= (context.get_time() % 0.1) < 0.035:
            return dataclasses.replace(sample, valid=False)
        return sample


def _diagram(source, **learner_options):
    builder = DiagramBuilder()
    builder.AddSystem(source)
    learner = AddCdmpLearner(builder, source, **learner_options)
    recorder = AddDemoRecorder(builder, source, period=learner_options.get("period", 0.01))
    builder.ExportInput(learner.get_learn_input_port(), "learn")
    diagram = builder.Build()
    return diagram, learner, recorder


def _learnt(learner, simulator) -> LearntCdmp:
    return learner.GetLearntCdmp(learner.GetMyContextFromRoot(simulator.get_context()))


def test_learnt_model_equals_cartesian_dmp_fit_on_the_recorded_valid_samples():
    demo = make_demo("weld_seam", duration=2.0, rate_hz=100.0)
    source = _FlickeringReplay(demo, start_time=0.25)
    diagram, learner, recorder = _diagram(source, period=0.01, n_kernels=40)
    simulator = Simulator(diagram)
    simulator.AdvanceTo(source.end_time() + 0.05)
    learnt = _learnt(learner, simulator)
    assert learnt.version == 1 and learnt.error is None
    assert learnt.learnt_at == pytest.approx(source.end_time(), abs=0.011)

    recorded = recorder.demonstration()  # an independent recording of the same stream
    assert learnt.num_samples == recorded.num_samples
    # exactly the valid instants: the 10 ms sampling instants of the replay outside the invalid windows
    instants = np.arange(25, 226)  # simulator time in 10 ms steps, while the replay plays
    valid = instants[~np.isin(instants % 10, [1, 2, 3])]
    np.testing.assert_array_equal(np.round((recorded.t + 0.25) * 100).astype(int), valid)
    expected = CartesianDmp(40).fit(recorded)
    for name in ("weights", "tau", "p_start", "p_goal", "q_start", "q_goal", "e_start", "z_start"):
        np.testing.assert_array_equal(getattr(learnt.model, name), getattr(expected, name), err_msg=name)


def test_learn_edges_fit_each_take_and_too_few_samples_fit_nothing():
    demo = make_demo("rotation_170", duration=2.0, rate_hz=100.0)
    source = ReplayPoseSource(demo)
    diagram, learner, recorder = _diagram(source, period=0.01, end_time=None, n_kernels=20)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    learn = diagram.get_input_port(0)
    learn.FixValue(context, [0.0])
    simulator.AdvanceTo(0.02)
    learn.FixValue(context, [1.0])  # only 2-3 samples so far
    simulator.AdvanceTo(0.035)
    assert _learnt(learner, simulator).version == 0
    assert "at least 5" in _learnt(learner, simulator).error

    simulator.AdvanceTo(0.8)
    first_take = recorder.demonstration()
    learn.FixValue(context, [2.0])  # a click counter: every increase is an edge
    simulator.AdvanceTo(0.805)
    learnt = _learnt(learner, simulator)
    assert learnt.version == 1 and learnt.num_samples == first_take.num_samples
    np.testing.assert_array_equal(learnt.model.weights, CartesianDmp(20).fit(first_take).weights)

    simulator.AdvanceTo(1.6)
    learn.FixValue(context, [3.0])
    simulator.AdvanceTo(1.605)
    learnt = _learnt(learner, simulator)
    everything = recorder.demonstration()
    second_take = everything.t > first_take.t[-1]
    assert learnt.version == 2 and learnt.num_samples == int(second_take.sum())  # the second take only
    np.testing.assert_allclose(learnt.model.p_start, everything.p[second_take][0], atol=1e-12)


def test_rollout_plays_each_model_the_learner_outputs_from_when_it_arrives():
    demo = make_demo("weld_seam", duration=1.5, rate_hz=100.0)
    source = ReplayPoseSource(demo)
    builder = DiagramBuilder()
    builder.AddSystem(source)
    learner = AddCdmpLearner(builder, source, period=0.01, n_kernels=30)
    rollout = builder.AddSystem(CdmpRollout())
    builder.Connect(learner.get_model_output_port(), rollout.GetInputPort("model"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    integrator = simulator.get_mutable_integrator()
    integrator.set_target_accuracy(1e-8)
    integrator.set_maximum_step_size(0.005)
    rollout_context = rollout.GetMyContextFromRoot(simulator.get_context())
    simulator.AdvanceTo(1.0)
    assert rollout.GetOutputPort("motion_start").Eval(rollout_context)[0] == -1.0
    simulator.AdvanceTo(source.end_time() + 0.05)
    start = rollout.GetOutputPort("motion_start").Eval(rollout_context)[0]
    assert source.end_time() <= start <= source.end_time() + 0.02
    model = _learnt(learner, simulator).model
    offline = model.rollout(dt=0.001)
    for fraction in (0.25, 0.5, 1.0):
        simulator.AdvanceTo(start + fraction * model.tau)
        X = rollout.GetOutputPort("X_WT").Eval(rollout_context)
        index = int(round(fraction * model.tau / 0.001))
        np.testing.assert_allclose(X.translation(), offline.p[index], atol=2e-5)
