"""CdmpRollout LeafSystem: Drake's own integrator reproduces CartesianDmp.rollout, with temporal
scaling and a reset that re-anchors start and goal."""

import numpy as np
import pytest
from cdmp_demos import make_demo, orientation_errors_rad
from pydrake.common.eigen_geometry import Quaternion
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource
from scipy.spatial.transform import Rotation

from glfd_drake.cdmp import CartesianDmp
from glfd_drake.systems.cdmp_rollout import CdmpRollout

SAMPLE_TIMES = np.linspace(0.0, 2.4, 13)


@pytest.fixture(scope="module")
def model():
    return CartesianDmp(30).fit(make_demo("rotation_170", duration=2.0, rate_hz=500.0))


def _accurate_simulator(system_or_diagram, context=None):
    simulator = Simulator(system_or_diagram, context)
    integrator = simulator.get_mutable_integrator()
    integrator.set_target_accuracy(1e-7)
    integrator.set_maximum_step_size(0.01)
    simulator.Initialize()
    return simulator


def _sample(system, simulator, times):
    """Advances the simulator through `times` and reads (p, q, V) from the system's outputs."""
    context = system.GetMyContextFromRoot(simulator.get_context())
    p, q, V = [], [], []
    for t in times:
        simulator.AdvanceTo(t)
        X = system.GetOutputPort("X_WT").Eval(context)
        p.append(X.translation().copy())  # Eval returns a view into the cache
        q.append(X.rotation().ToQuaternion().wxyz())
        V.append(system.GetOutputPort("V_WT").Eval(context).copy())
    return np.array(p), np.array(q), np.array(V)


def _rollout_at(model, times, **kwargs):
    """The numeric rollout (1 kHz grid) at the sample times."""
    trajectory = model.rollout(dt=0.001, settle_time=max(0.0, times[-1] - kwargs.get("duration", model.tau)), **kwargs)
    index = np.rint(np.asarray(times) / (trajectory.t[1] - trajectory.t[0])).astype(int)
    return trajectory.p[index], trajectory.q[index], trajectory.spatial_velocities()[index]


def _assert_matches(actual, expected, position_tol=1e-7, angle_tol=5e-7, velocity_tol=1e-6):
    p, q, V = actual
    p_ref, q_ref, V_ref = expected
    np.testing.assert_allclose(p, p_ref, atol=position_tol)
    assert np.max(orientation_errors_rad(q, q_ref)) < angle_tol
    np.testing.assert_allclose(V, V_ref, atol=velocity_tol)


def test_ports_are_named_and_typed(model):
    system = CdmpRollout(model)
    assert [system.get_input_port(i).get_name() for i in range(system.num_input_ports())] == ["reset", "X_WS", "X_WG"]
    assert system.GetOutputPort("V_WT").size() == 6
    context = system.CreateDefaultContext()
    X = system.GetOutputPort("X_WT").Eval(context)
    assert isinstance(X, RigidTransform)
    np.testing.assert_allclose(X.translation(), model.p_start, atol=1e-12)


def test_simulated_system_matches_rollout(model):
    system = CdmpRollout(model)
    simulator = _accurate_simulator(system)
    actual = _sample(system, simulator, SAMPLE_TIMES)
    _assert_matches(actual, _rollout_at(model, SAMPLE_TIMES))


def test_duration_parameter_scales_time(model):
    system = CdmpRollout(model)
    context = system.CreateDefaultContext()
    system.SetDuration(context, 2.0 * model.tau)
    simulator = _accurate_simulator(system, context)
    times = 2.0 * SAMPLE_TIMES[:9]
    actual = _sample(system, simulator, times)
    _assert_matches(actual, _rollout_at(model, times, duration=2.0 * model.tau))


def test_reset_re_anchors_start_and_goal_in_a_diagram(model):
    R_goal = Rotation.from_euler("y", 100, degrees=True) * Rotation.from_quat(model.q_goal, scalar_first=True)
    X_WG = RigidTransform(Quaternion(R_goal.as_quat(scalar_first=True)), model.p_goal + [0.1, 0.0, -0.05])
    X_WS = RigidTransform(Quaternion(model.q_start), model.p_start + [0.0, 0.08, 0.0])
    builder = DiagramBuilder()
    system = builder.AddSystem(CdmpRollout(model))
    goal_source = builder.AddSystem(ConstantValueSource(AbstractValue.Make(X_WG)))
    start_source = builder.AddSystem(ConstantValueSource(AbstractValue.Make(X_WS)))
    builder.Connect(goal_source.get_output_port(), system.GetInputPort("X_WG"))
    builder.Connect(start_source.get_output_port(), system.GetInputPort("X_WS"))
    builder.ExportInput(system.GetInputPort("reset"), "reset")
    diagram = builder.Build()
    simulator = _accurate_simulator(diagram)
    root = simulator.get_mutable_context()
    diagram.get_input_port(0).FixValue(root, [0.0])
    simulator.AdvanceTo(0.7)  # part way through the demonstrated motion: no reset yet
    diagram.get_input_port(0).FixValue(root, [1.0])  # rising edge: restart from X_WS to X_WG
    t_reset = 0.7
    times = t_reset + SAMPLE_TIMES
    p, q, V = _sample(system, simulator, times)
    expected = _rollout_at(model, SAMPLE_TIMES, start=X_WS, goal=X_WG)
    _assert_matches((p, q, V), expected)
    np.testing.assert_allclose(p[0], X_WS.translation(), atol=1e-9)
    # Holding reset high does not restart again; the motion ends at the new goal.
    simulator.AdvanceTo(t_reset + model.tau + 1.0)
    X = system.GetOutputPort("X_WT").Eval(system.GetMyContextFromRoot(simulator.get_context()))
    assert np.linalg.norm(X.translation() - X_WG.translation()) < 1e-4
    angle = orientation_errors_rad(X.rotation().ToQuaternion().wxyz()[None], R_goal.as_quat(scalar_first=True)[None])[0]
    assert angle < 1e-3
