"""GhaIkController and the reproduction diagram: stepping through the samples in a Drake Simulator gives
exactly what reproduce() gives offline (same configurations, same per-sample verdict)."""

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import LogVectorOutput
from reproduction_testing import (
    drake_tcp_poses,
    edge_path_demos,
    reproduction_map,
    reproduction_robot,
    straight_demo,
)

from glfd_drake.cdmp import CartesianDmp
from glfd_drake.demo import Demonstration
from glfd_drake.diagrams import build_reproduction_diagram, simulate_reproduction
from glfd_drake.kinematics.poses import make_pose
from glfd_drake.reproduction import ReproductionStatus, per_sample_status, reproduce
from glfd_drake.systems.gha_ik_controller import GhaIkController


class _SampleReplay(LeafSystem):
    """Outputs the pose of sample round(t / period) (a zero-order hold of the given samples)."""

    def __init__(self, X, period):
        super().__init__()
        self._X = np.asarray(X)
        self._period = period
        self.DeclareAbstractOutputPort("X_WT", lambda: AbstractValue.Make(RigidTransform()), self._CalcPose)

    def _CalcPose(self, context, output):
        index = min(int(round(context.get_time() / self._period)), len(self._X) - 1)
        output.set_value(RigidTransform(self._X[index]))


@pytest.fixture(scope="module")
def gha_map():
    return reproduction_map()


@pytest.fixture(scope="module")
def robot():
    return reproduction_robot()


def _run_controller(gha_map, robot, X, period, initial):
    builder = DiagramBuilder()
    source = builder.AddSystem(_SampleReplay(X, period))
    controller = builder.AddSystem(GhaIkController(gha_map, robot, period, initial))
    builder.Connect(source.get_output_port(), controller.get_X_WT_input_port())
    q_log = LogVectorOutput(controller.get_q_desired_output_port(), builder, period)
    status_log = LogVectorOutput(controller.get_status_output_port(), builder, period)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(len(X) * period)
    context = simulator.get_context()
    # the log at t_(i+1) holds what the update at t_i commanded (publish precedes the update)
    q = q_log.FindLog(context).data()[:, 1 : len(X) + 1].T
    status = status_log.FindLog(context).data()[0, 1 : len(X) + 1].astype(int)
    return q, status


def _tool_down(gha_map):
    return gha_map.poses[np.flatnonzero(gha_map.tool_axes[:, 2] < -0.999)[0], :3, :3]


def _cases(gha_map):
    t, X, _ = edge_path_demos(gha_map, count=1, seed=11, samples_per_edge=25)[0]
    R_down = _tool_down(gha_map)
    _, X_wall = straight_demo(make_pose([0.40, 0.0, 0.12], R_down), make_pose([0.70, 0.0, 0.12], R_down), 61, 1.2)
    _, X_reach = straight_demo(make_pose([0.8, 0.2, 0.3], R_down), make_pose([1.3, 0.2, 0.3], R_down), 41, 0.8)
    # starts out of reach: the controller holds its initial configuration until the first solution
    return {"inside_map": X, "through_wall": X_wall, "out_of_reach": X_reach, "from_out_of_reach": X_reach[::-1]}


@pytest.mark.parametrize("case", ["inside_map", "through_wall", "out_of_reach", "from_out_of_reach"])
def test_controller_in_a_simulator_commands_what_reproduce_returns(gha_map, robot, case):
    X = _cases(gha_map)[case]
    period = 0.02
    t = np.arange(len(X)) * period
    home = np.asarray(gha_map.scenario.home_configuration)
    q, status = _run_controller(gha_map, robot, X, period, home)
    joints, report = reproduce(gha_map, (t, X), robot=robot, initial_configuration=home)
    np.testing.assert_allclose(q, joints.q, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(status, per_sample_status(report))
    expected_reason = {
        "inside_map": None,
        "through_wall": ReproductionStatus.COLLISION,
        "out_of_reach": ReproductionStatus.UNREACHABLE,
        "from_out_of_reach": ReproductionStatus.UNREACHABLE,
    }[case]
    if expected_reason is None:
        assert report.reproducible and np.all(status == ReproductionStatus.OK)
    else:
        assert np.any(status == expected_reason)
    if case == "from_out_of_reach":
        np.testing.assert_array_equal(q[0], home)


def test_controller_declares_named_ports_and_starts_at_its_initial_configuration(gha_map, robot):
    home = np.asarray(gha_map.scenario.home_configuration)
    controller = GhaIkController(gha_map, robot, 0.01, home)
    assert controller.get_X_WT_input_port().get_name() == "X_WT"
    assert controller.get_q_desired_output_port().get_name() == "q_desired"
    assert controller.get_q_desired_output_port().size() == 6
    assert controller.get_status_output_port().get_name() == "status"
    context = controller.CreateDefaultContext()
    np.testing.assert_array_equal(controller.get_q_desired_output_port().Eval(context), home)
    assert controller.get_status_output_port().Eval(context)[0] == ReproductionStatus.OK
    with pytest.raises(ValueError):
        GhaIkController(gha_map, robot, 0.0, home)


def test_reproduction_diagram_run_matches_reproduce_on_the_same_rollout_samples(gha_map, robot):
    t, X, _ = edge_path_demos(gha_map, count=1, seed=5, samples_per_edge=100)[0]
    demo = Demonstration.from_poses(np.linspace(0.0, 2.0, len(t)), X)
    model = CartesianDmp(n_kernels=50).fit(demo)
    diagram = build_reproduction_diagram(gha_map.scenario, gha_map, model, period=0.01, robot=robot)
    for name in ("cdmp_rollout", "gha_ik_controller", "scene_graph", "q_logger", "X_WT_logger"):
        diagram.GetSubsystemByName(name)
    recorded = simulate_reproduction(diagram)
    joints = recorded["joints"]
    assert len(joints) == 201 and joints.t[-1] == pytest.approx(2.0)
    expected, report = reproduce(
        gha_map, (joints.t, recorded["X_WT"]), robot=robot, initial_configuration=gha_map.scenario.home_configuration
    )
    np.testing.assert_allclose(joints.q, expected.q, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(recorded["status"], per_sample_status(report))
    assert report.reproducible, report.describe()
    # the configurations put the plant's tcp frame on the rollout's poses (Drake FK)
    X_drake = drake_tcp_poses(gha_map.scenario, joints.q)
    np.testing.assert_allclose(X_drake, recorded["X_WT"], atol=1e-9)
    # and the rollout is the DMP's motion (Simulator integration vs the model's own rollout)
    reference = model.rollout(dt=0.01)
    np.testing.assert_allclose(recorded["X_WT"][:, :3, 3], reference.p, atol=1e-3)


def test_reproduction_is_drawn_in_meshcat(gha_map, robot):
    from pydrake.geometry import Meshcat

    from glfd_drake.diagrams import play_joint_trajectory

    meshcat = Meshcat()
    t, X, _ = edge_path_demos(gha_map, count=1, seed=5, samples_per_edge=20)[0]
    demo = Demonstration.from_poses(np.linspace(0.0, 0.5, len(t)), X)
    model = CartesianDmp(n_kernels=20).fit(demo)
    diagram = build_reproduction_diagram(gha_map.scenario, gha_map, model, meshcat, period=0.05, robot=robot)
    recorded = simulate_reproduction(diagram)
    assert meshcat.HasPath("/drake/reproduction/ur5/wrist_3_link")
    meshcat.Delete()
    play_joint_trajectory(gha_map.scenario, recorded["joints"], meshcat, prefix="playback")
    assert meshcat.HasPath("/drake/playback/ur5/wrist_3_link")
