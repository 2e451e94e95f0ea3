"""DemoPoseSource: every source runs in a real Simulator inside a built diagram and is checked against an
independent oracle (scipy Slerp for replay, a separately built plant and a hand-written product of the URDF's
joint origins for the Sawyer, the values set on Meshcat for teleop, the datagrams sent for UDP)."""

from __future__ import annotations

import socket
import threading
import time
from pathlib import Path

import msgpack
import numpy as np
import pytest
from pydrake.geometry import Meshcat
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from scipy.spatial.transform import Rotation, Slerp

from glfd_drake.demo import Demonstration
from glfd_drake.errors import GlfdInputError
from glfd_drake.systems.pose_sources import (
    AddDemoRecorder,
    DemoPoseSource,
    UdpPacketCounters,
    UdpPoseSender,
    encode_udp_ascii,
    encode_udp_binary,
    parse_udp_datagram,
    read_sawyer_trajectory_csv,
    write_sawyer_trajectory_csv,
)


def _build(source, record_period=None):
    """A diagram with the source (and optionally a recorder); returns (simulator, source context, recorder)."""
    builder = DiagramBuilder()
    builder.AddSystem(source)
    recorder = AddDemoRecorder(builder, source, period=record_period) if record_period else None
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.Initialize()
    return simulator, source.GetMyContextFromRoot(simulator.get_mutable_context()), recorder


def _outputs(source, context):
    X_WT = source.get_X_WT_output_port().Eval(context)
    valid = source.get_valid_output_port().Eval(context)[0]
    t_sample = source.get_t_sample_output_port().Eval(context)[0]
    return X_WT, valid, t_sample


def _rotation_angle(R_a: np.ndarray, R_b: np.ndarray) -> float:
    return float(np.arccos(np.clip((np.trace(R_a.T @ R_b) - 1.0) / 2.0, -1.0, 1.0)))


@pytest.fixture(scope="module")
def demo() -> Demonstration:
    """2 s at 10 Hz: a curved path while the tool tilts and turns about a changing axis (not a plane slerp)."""
    t = np.linspace(0.0, 2.0, 21)
    p = np.column_stack([0.4 + 0.1 * np.sin(2 * t), 0.2 * t, 0.3 + 0.05 * t**2])
    rotations = Rotation.from_euler("xyz", np.column_stack([np.pi - 0.3 * t, 0.4 * np.sin(t), 0.8 * t]))
    return Demonstration(t, p, rotations.as_quat(scalar_first=True))


# ---- replay ---------------------------------------------------------------------------------------------


def test_replay_reproduces_samples_and_slerps_between(demo):
    source = DemoPoseSource.replay(demo)
    simulator, context, _ = _build(source)
    oracle_rotation = Slerp(demo.t, demo.rotations())
    query_times = np.concatenate([demo.t, demo.t[:-1] + 0.037, demo.t[:-1] + 0.05])
    for t in np.sort(query_times):
        simulator.AdvanceTo(t)
        X_WT, valid, t_sample = _outputs(source, context)
        assert valid == 1.0
        assert t_sample == pytest.approx(t, abs=1e-12)
        p_expected = np.array([np.interp(t, demo.t, demo.p[:, k]) for k in range(3)])
        np.testing.assert_allclose(X_WT.translation(), p_expected, atol=1e-12)
        R_expected = oracle_rotation([t]).as_matrix()[0]
        assert _rotation_angle(X_WT.rotation().matrix(), R_expected) < 1e-7


def test_replay_sample_poses_match_demonstration_exactly(demo):
    source = DemoPoseSource.replay(demo)
    simulator, context, _ = _build(source)
    poses = demo.poses()
    for i, t in enumerate(demo.t):
        simulator.AdvanceTo(t)
        np.testing.assert_allclose(_outputs(source, context)[0].GetAsMatrix4(), poses[i], atol=1e-12)


def test_replay_is_invalid_outside_demo_and_holds_end_poses(demo, tmp_path):
    path = tmp_path / "demo.csv"
    demo.to_csv(path)
    source = DemoPoseSource.replay(path, start_time=0.5)  # from a file, first sample at simulator time 0.5
    assert source.end_time() == pytest.approx(2.5)
    simulator, context, _ = _build(source)
    X_WT, valid, t_sample = _outputs(source, context)  # t = 0: before the start
    assert valid == 0.0 and t_sample == demo.t[0]
    np.testing.assert_allclose(X_WT.GetAsMatrix4(), demo.poses()[0], atol=1e-9)
    simulator.AdvanceTo(0.5)
    assert _outputs(source, context)[1] == 1.0
    simulator.AdvanceTo(1.5)  # demonstration time 1.0 = sample 10
    np.testing.assert_allclose(_outputs(source, context)[0].GetAsMatrix4(), demo.poses()[10], atol=1e-9)
    simulator.AdvanceTo(2.5)
    assert _outputs(source, context)[1] == 1.0
    simulator.AdvanceTo(3.0)
    X_WT, valid, t_sample = _outputs(source, context)
    assert valid == 0.0 and t_sample == demo.t[-1]
    np.testing.assert_allclose(X_WT.GetAsMatrix4(), demo.poses()[-1], atol=1e-9)


def test_replay_in_real_time_is_paced_by_target_realtime_rate(demo):
    source = DemoPoseSource.replay(demo)
    simulator, context, _ = _build(source, record_period=0.02)
    simulator.set_target_realtime_rate(1.0)
    start = time.monotonic()
    simulator.AdvanceTo(0.3)
    elapsed = time.monotonic() - start
    assert 0.28 < elapsed < 1.5
    simulator.set_target_realtime_rate(0.0)
    start = time.monotonic()
    simulator.AdvanceTo(2.0)
    assert time.monotonic() - start < 0.5  # simulated time: as fast as it computes


# ---- Sawyer ---------------------------------------------------------------------------------------------

MODELS = Path(__file__).resolve().parents[1] / "models"
SAWYER_URDF = MODELS / "sawyer" / "sawyer.urdf"
WELD_TOOL_SDF = MODELS / "tools" / "weld_tool.sdf"
X_W_SAWYER_BASE = RigidTransform(RollPitchYaw(0.0, 0.0, -np.pi / 2), [0.9, 0.6, 0.0])


def _write_sawyer_csv(path, t, q):
    lines = ["t," + ",".join(f"q{j}" for j in range(7))]
    lines += [",".join(repr(float(v)) for v in (t_k, *q_k)) for t_k, q_k in zip(t, q)]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture(scope="module")
def oracle_sawyer_plant():
    """The Sawyer and tool built directly with Drake's Parser, independently of build_sawyer_plant."""
    plant = MultibodyPlant(time_step=0.0)
    parser = Parser(plant)
    parser.package_map().Add("glfd_drake", str(MODELS))
    (sawyer,) = parser.AddModels(str(SAWYER_URDF))
    (tool,) = parser.AddModels(str(WELD_TOOL_SDF))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base", sawyer), X_W_SAWYER_BASE)
    plant.WeldFrames(plant.GetFrameByName("right_hand", sawyer), plant.GetFrameByName("body", tool))
    plant.Finalize()
    return plant, plant.GetFrameByName("tcp", tool)


@pytest.fixture(scope="module")
def sawyer_trajectory(oracle_sawyer_plant):
    plant, _ = oracle_sawyer_plant
    rng = np.random.default_rng(5)
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    t = np.linspace(0.0, 0.5, 6)
    q = rng.uniform(np.maximum(lower, -2.5), np.minimum(upper, 2.5), size=(6, 7))
    return t, q


def test_sawyer_fk_matches_separately_built_plant(oracle_sawyer_plant, sawyer_trajectory, tmp_path):
    plant, tcp = oracle_sawyer_plant
    plant_context = plant.CreateDefaultContext()
    t, q = sawyer_trajectory
    source = DemoPoseSource.sawyer(_write_sawyer_csv(tmp_path / "sawyer.csv", t, q), X_W_SawyerBase=X_W_SAWYER_BASE)
    simulator, context, _ = _build(source)
    for k in range(len(t)):
        for s in (0.0, 0.3) if k < len(t) - 1 else (0.0,):
            t_query = t[k] + s * (t[1] - t[0])
            q_expected = q[k] if s == 0.0 else (1 - s) * q[k] + s * q[k + 1]
            simulator.AdvanceTo(t_query)
            X_WT, valid, t_sample = _outputs(source, context)
            assert valid == 1.0 and t_sample == pytest.approx(t_query, abs=1e-12)
            np.testing.assert_allclose(source.get_sawyer_positions_output_port().Eval(context), q_expected, atol=1e-12)
            plant.SetPositions(plant_context, q_expected)
            X_expected = plant.CalcRelativeTransform(plant_context, plant.world_frame(), tcp)
            np.testing.assert_allclose(X_WT.GetAsMatrix4(), X_expected.GetAsMatrix4(), atol=1e-12)
    simulator.AdvanceTo(t[-1] + 0.2)
    X_WT, valid, _ = _outputs(source, context)
    assert valid == 0.0
    np.testing.assert_allclose(source.get_sawyer_positions_output_port().Eval(context), q[-1], atol=0)


def _published_sawyer_tcp_pose(q: np.ndarray, X_W_Base: np.ndarray) -> np.ndarray:
    """Rethink Robotics' published Sawyer joint origins (sawyer_description), chained by hand: each joint is
    a fixed origin (xyz, rpy = Rz(y) Ry(p) Rx(r)) followed by a rotation q_i about its z axis; then the fixed
    right_hand frame and the weld tool's tcp 0.20 m along the hand's z."""

    def origin(xyz, rpy):
        X = np.eye(4)
        X[:3, :3] = Rotation.from_euler("ZYX", rpy[::-1]).as_matrix()
        X[:3, 3] = xyz
        return X

    def rot_z(angle):
        X = np.eye(4)
        X[:2, :2] = [[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]]
        return X

    joints = [
        ([0, 0, 0.08], [0, 0, 0]),
        ([0.081, 0.05, 0.237], [-np.pi / 2, np.pi / 2, 0]),
        ([0, -0.14, 0.1425], [np.pi / 2, 0, 0]),
        ([0, -0.042, 0.26], [-np.pi / 2, 0, 0]),
        ([0, -0.125, -0.1265], [np.pi / 2, 0, 0]),
        ([0, 0.031, 0.275], [-np.pi / 2, 0, 0]),
        ([0, -0.11, 0.1053], [-np.pi / 2, -0.17453, np.pi]),
    ]
    X = X_W_Base.copy()
    for (xyz, rpy), q_i in zip(joints, q):
        X = X @ origin(xyz, rpy) @ rot_z(q_i)
    X = X @ origin([0, 0, 0.0245], [0, 0, np.pi / 2])  # right_l6 -> right_hand
    return X @ origin([0, 0, 0.20], [0, 0, 0])  # right_hand = tool body -> tcp


def test_sawyer_fk_matches_product_of_published_joint_origins(sawyer_trajectory, tmp_path):
    t, q = sawyer_trajectory
    q = np.vstack([np.zeros(7), q[:3]])  # the zero configuration and three random ones
    t = np.arange(len(q)) * 0.1
    source = DemoPoseSource.sawyer((t, q), X_W_SawyerBase=X_W_SAWYER_BASE)
    simulator, context, _ = _build(source)
    for k in range(len(t)):
        simulator.AdvanceTo(t[k])
        X_expected = _published_sawyer_tcp_pose(q[k], X_W_SAWYER_BASE.GetAsMatrix4())
        np.testing.assert_allclose(_outputs(source, context)[0].GetAsMatrix4(), X_expected, atol=1e-12)


def test_sawyer_recording_round_trips_with_fk_poses(oracle_sawyer_plant, sawyer_trajectory, tmp_path):
    plant, tcp = oracle_sawyer_plant
    plant_context = plant.CreateDefaultContext()
    t, q = sawyer_trajectory
    source = DemoPoseSource.sawyer((t, q), X_W_SawyerBase=X_W_SAWYER_BASE)
    simulator, _, recorder = _build(source, record_period=0.05)
    simulator.AdvanceTo(source.end_time() + 0.1)
    recorded = Demonstration.from_csv(recorder.Save(tmp_path / "sawyer_demo.csv"))
    assert recorded.num_samples == 11  # 0.0, 0.05, ..., 0.5
    for t_k, X_k in zip(recorded.t, recorded.poses()):
        plant.SetPositions(plant_context, [np.interp(t_k, t, q[:, j]) for j in range(7)])
        X_expected = plant.CalcRelativeTransform(plant_context, plant.world_frame(), tcp).GetAsMatrix4()
        np.testing.assert_allclose(X_k, X_expected, atol=1e-9)


def test_sawyer_added_to_the_scenario_scene_draws_where_the_source_says(sawyer_trajectory):
    """AddSawyerWithTool puts the Sawyer into the UR5 scene's plant (with SceneGraph, as a diagram that
    draws it would); fed with the source's sawyer_positions, its tool tcp is the source's X_WT."""
    from pydrake.multibody.parsing import ModelDirectives, ProcessModelDirectives
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph

    from glfd_drake.sawyer_model import AddSawyerWithTool
    from glfd_drake.scenario import default_scenario_path, glfd_package_map, load_scenario

    t, q = sawyer_trajectory
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    parser = Parser(plant)
    parser.package_map().AddMap(glfd_package_map())
    ProcessModelDirectives(ModelDirectives(directives=load_scenario(default_scenario_path()).directives), plant, parser)
    sawyer, tool = AddSawyerWithTool(plant, X_W_SAWYER_BASE)
    plant.Finalize()
    assert plant.GetModelInstanceName(sawyer) == "sawyer"
    assert plant.HasModelInstanceNamed("weld_tool")  # the UR5's tool keeps its name
    assert (
        len(
            scene_graph.model_inspector().GetGeometries(
                plant.GetBodyFrameIdOrThrow(plant.GetBodyByName("right_l3", sawyer).index())
            )
        )
        > 0
    )
    source = builder.AddSystem(DemoPoseSource.sawyer((t, q), X_W_SawyerBase=X_W_SAWYER_BASE))
    diagram = builder.Build()
    # Evaluated, not simulated: the drawing plant is continuous and would fall under gravity.
    context = diagram.CreateDefaultContext()
    context.SetTime(t[2] + 0.3 * (t[3] - t[2]))
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositions(
        plant_context, sawyer, source.get_sawyer_positions_output_port().Eval(source.GetMyContextFromRoot(context))
    )
    X_expected = plant.CalcRelativeTransform(plant_context, plant.world_frame(), plant.GetFrameByName("tcp", tool))
    X_WT = source.get_X_WT_output_port().Eval(source.GetMyContextFromRoot(context))
    np.testing.assert_allclose(X_WT.GetAsMatrix4(), X_expected.GetAsMatrix4(), atol=1e-12)


@pytest.mark.parametrize(
    "content, message",
    [
        ("t,q0,q1,q2,q3,q4,q5\n0,0,0,0,0,0,0\n", r"sawyer\.csv:1: header"),
        ("t,q0,q1,q2,q3,q4,q5,q6\n0,0,0,0,0,0,0,0\n0.1,0,0,0,0,0,0\n", r"sawyer\.csv:3: 7 fields"),
        ("t,q0,q1,q2,q3,q4,q5,q6\n0,0,0,0,zero,0,0,0\n", r"sawyer\.csv:2: q3 = 'zero' is not a number"),
        ("t,q0,q1,q2,q3,q4,q5,q6\n0,0,0,0,0,0,0,nan\n", r"sawyer\.csv:2: q6 = 'nan' is not finite"),
        ("t,q0,q1,q2,q3,q4,q5,q6\n0,0,0,0,0,0,0,0\n\n0,0,0,0,0,0,0,0\n", r"sawyer\.csv:4: t = 0\.0 does not"),
        ("t,q0,q1,q2,q3,q4,q5,q6\n0,0,0,0,0,0,0,0\n0.1,0,0,0,0,0,0,9\n", r"sawyer\.csv:3: q6 = 9 rad is outside"),
        ("t,q0,q1,q2,q3,q4,q5,q6\n", r"sawyer\.csv: no samples"),
        ("", r"sawyer\.csv: empty file"),
    ],
)
def test_sawyer_csv_errors_name_file_and_line(tmp_path, content, message):
    path = tmp_path / "sawyer.csv"
    path.write_text(content)
    with pytest.raises(GlfdInputError, match=message):
        DemoPoseSource.sawyer(path)


def test_sawyer_csv_writer_round_trips_exactly(sawyer_trajectory, tmp_path):
    t, q = sawyer_trajectory
    t_read, q_read = read_sawyer_trajectory_csv(write_sawyer_trajectory_csv(tmp_path / "w.csv", t, q))
    np.testing.assert_array_equal(t_read, t)
    np.testing.assert_array_equal(q_read, q)
    assert not list(tmp_path.glob(".*tmp"))


def test_sawyer_csv_reader_accepts_spaces_and_blank_lines(tmp_path):
    path = tmp_path / "sawyer.csv"
    path.write_text("t, q0, q1, q2, q3, q4, q5, q6\n\n0, 0,0,0,0,0,0,0\n0.5, 0.1,0,0,0,0,0,-0.2\n")
    t, q = read_sawyer_trajectory_csv(path)
    np.testing.assert_array_equal(t, [0.0, 0.5])
    np.testing.assert_array_equal(q[1], [0.1, 0, 0, 0, 0, 0, -0.2])


# ---- teleop ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def meshcat():
    return Meshcat()


def test_teleop_follows_slider_values(meshcat):
    X_WT_initial = RigidTransform(RotationMatrix.MakeXRotation(np.pi), [0.3, -0.1, 0.4])
    source = DemoPoseSource.teleop(meshcat, X_WT_initial=X_WT_initial, name_prefix="A")
    try:
        simulator, context, _ = _build(source)
        X_WT, valid, _ = _outputs(source, context)
        assert valid == 1.0
        np.testing.assert_allclose(X_WT.GetAsMatrix4(), X_WT_initial.GetAsMatrix4(), atol=1e-9)
        values = {"x": 0.55, "y": -0.25, "z": 0.65, "roll": 150.0, "pitch": -20.0, "yaw": 35.0}
        for name, axis in zip(source.slider_names, ("x", "y", "z", "roll", "pitch", "yaw")):
            meshcat.SetSliderValue(name, values[axis])
        simulator.AdvanceTo(0.05)
        X_WT, valid, t_sample = _outputs(source, context)
        expected = RigidTransform(RollPitchYaw(np.radians([150.0, -20.0, 35.0])), [0.55, -0.25, 0.65])
        np.testing.assert_allclose(X_WT.GetAsMatrix4(), expected.GetAsMatrix4(), atol=1e-9)
        assert valid == 1.0 and 0.0 < t_sample <= 0.05
        # What the browser sends when the user drags a slider (or presses its key): a websocket message.
        meshcat._InjectWebsocketMessage(msgpack.packb({"type": "slider", "name": source.slider_names[2], "value": 0.2}))
        simulator.AdvanceTo(0.1)
        assert _outputs(source, context)[0].translation()[2] == pytest.approx(0.2, abs=1e-12)
        # The reset button (key H) returns to the initial pose and moves the sliders there.
        meshcat._InjectWebsocketMessage(msgpack.packb({"type": "button", "name": source.reset_button_name}))
        simulator.AdvanceTo(0.15)
        np.testing.assert_allclose(_outputs(source, context)[0].GetAsMatrix4(), X_WT_initial.GetAsMatrix4(), atol=1e-9)
        assert meshcat.GetSliderValue(source.slider_names[0]) == pytest.approx(0.3)
    finally:
        source.DeleteControls()


def test_teleop_gamepad_stick_moves_tool_at_its_rate(meshcat):
    source = DemoPoseSource.teleop(
        meshcat, X_WT_initial=RigidTransform([0.0, 0.0, 0.5]), gamepad_linear_speed=0.2, name_prefix="B"
    )
    try:
        simulator, context, _ = _build(source)
        # Left stick fully right (+x) and a little up (-axis 1 -> +y), as the browser reports it.
        meshcat._InjectWebsocketMessage(
            msgpack.packb(
                {
                    "type": "gamepad",
                    "name": "",
                    "gamepad": {"index": 0, "button_values": [0.0] * 16, "axes": [1.0, -0.5, 0.0, 0.0]},
                }
            )
        )
        t_start = simulator.get_context().get_time()
        simulator.AdvanceTo(t_start + 0.5)
        p = _outputs(source, context)[0].translation()
        # 0.5 s at 0.2 m/s (x) and 0.1 m/s (y); the sliders round to their 5 mm step after each update.
        assert p[0] == pytest.approx(0.1, abs=0.02)
        assert p[1] == pytest.approx(0.05, abs=0.02)
        assert p[2] == pytest.approx(0.5, abs=1e-9)
        assert meshcat.GetSliderValue(source.slider_names[0]) == pytest.approx(p[0], abs=1e-9)
        meshcat._InjectWebsocketMessage(
            msgpack.packb(
                {
                    "type": "gamepad",
                    "name": "",
                    "gamepad": {"index": 0, "button_values": [0.0] * 16, "axes": [0.05, 0.0, 0.0, 0.0]},
                }
            )
        )  # inside dead zone
        simulator.AdvanceTo(simulator.get_context().get_time() + 0.05)
        p_rest = _outputs(source, context)[0].translation()
        simulator.AdvanceTo(simulator.get_context().get_time() + 0.2)
        np.testing.assert_allclose(_outputs(source, context)[0].translation(), p_rest, atol=1e-12)
        # D-pad right rolls the tool (45 deg/s) through roll = +-180 deg without sticking at the limit.
        roll_slider = source.slider_names[3]
        meshcat.SetSliderValue(roll_slider, 170.0)
        simulator.AdvanceTo(simulator.get_context().get_time() + 0.05)
        R_before = _outputs(source, context)[0].rotation().matrix()
        meshcat._InjectWebsocketMessage(
            msgpack.packb(
                {
                    "type": "gamepad",
                    "name": "",
                    "gamepad": {"index": 0, "button_values": [0.0] * 15 + [1.0], "axes": [0.0] * 4},
                }
            )
        )
        simulator.AdvanceTo(simulator.get_context().get_time() + 0.5)
        R_after = _outputs(source, context)[0].rotation().matrix()
        assert np.degrees(_rotation_angle(R_before, R_after)) == pytest.approx(22.5, abs=1.5)
        assert -180.0 < meshcat.GetSliderValue(roll_slider) < -165.0
    finally:
        source.DeleteControls()


def test_teleop_recording_keeps_the_poses_the_user_set(meshcat, tmp_path):
    source = DemoPoseSource.teleop(meshcat, X_WT_initial=RigidTransform([0.1, 0.0, 0.3]), period=0.02, name_prefix="C")
    try:
        simulator, _, recorder = _build(source, record_period=0.01)
        set_x = [0.1, 0.15, 0.2, 0.25, 0.3, 0.35]
        for k, x in enumerate(set_x):
            meshcat.SetSliderValue(source.slider_names[0], x)
            simulator.AdvanceTo(0.1 * k + 0.09)  # between reads: no tie with a read time
        recorded = Demonstration.from_csv(recorder.Save(tmp_path / "teleop.csv"))
        # One sample per 0.02 s slider read (t = 0, 0.02, ..., 0.58), each with the x that was set when it
        # was read: the reads at 0.1 k ... 0.1 k + 0.08 see set_x[k].
        np.testing.assert_allclose(recorded.t, np.arange(30) * 0.02, atol=1e-9)
        expected_x = np.array(set_x)[np.floor(recorded.t / 0.1 + 1e-9).astype(int)]
        np.testing.assert_allclose(recorded.p[:, 0], expected_x, atol=1e-12)
        np.testing.assert_allclose(recorded.p[:, 1:], np.tile([0.0, 0.3], (30, 1)), atol=1e-12)
    finally:
        source.DeleteControls()


# ---- UDP ------------------------------------------------------------------------------------------------


def _random_pose(rng):
    return rng.uniform(-1, 1, 3), Rotation.random(random_state=rng).as_quat(scalar_first=True)


def test_udp_datagram_formats_round_trip_and_reject_garbage():
    rng = np.random.default_rng(3)
    p, q = _random_pose(rng)
    for encode in (encode_udp_ascii, encode_udp_binary):
        t, p_out, q_out = parse_udp_datagram(encode(12.5, p, q))
        assert t == 12.5
        np.testing.assert_array_equal(p_out, p)
        np.testing.assert_allclose(q_out, q, atol=1e-15)
    assert parse_udp_datagram(b"1,2,3,4,1,0,0,0\r\n")[0] == 1.0
    for bad in (
        b"",
        b"1,2,3",
        b"1,2,3,4,1,0,0,0,9",
        b"t,x,y,z,qw,qx,qy,qz",
        b"1,2,3,nan,1,0,0,0",
        b"1,2,3,4,2,0,0,0",
        b"1,2,3,4,0,0,0,0",
        b"\xff\xfe",
        encode_udp_binary(1, p, q)[:-1],
        b"GLP1" + b"\x00" * 10,
    ):
        assert parse_udp_datagram(bad) is None, bad


def test_udp_stream_poses_validity_and_counters():
    rng = np.random.default_rng(7)
    X_WS = RigidTransform(RollPitchYaw(0.1, -0.2, 0.3), [0.5, 0.0, 0.1])
    X_BT = RigidTransform([0.0, 0.0, 0.12])
    source = DemoPoseSource.udp(port=0, timeout=0.15, X_WS=X_WS, X_BT=X_BT)
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        simulator, context, _ = _build(source)
        assert _outputs(source, context)[1] == 0.0  # nothing received yet
        step = iter(np.arange(1, 1000) * 0.02)

        def send_and_step(datagram):
            sender.sendto(datagram, source.address)
            simulator.AdvanceTo(next(step))
            return _outputs(source, context)

        def expected_X_WT(p, q):
            return (
                X_WS @ RigidTransform(RotationMatrix(Rotation.from_quat(q, scalar_first=True).as_matrix()), p) @ X_BT
            ).GetAsMatrix4()

        last_good = None
        for k, encode in enumerate([encode_udp_ascii, encode_udp_binary, encode_udp_ascii]):
            p, q = _random_pose(rng)
            X_WT, valid, t_sample = send_and_step(encode(100.0 + k, p, q))
            assert valid == 1.0 and t_sample == 100.0 + k
            np.testing.assert_allclose(X_WT.GetAsMatrix4(), expected_X_WT(p, q), atol=1e-12)
            last_good = X_WT.GetAsMatrix4()
        X_WT, valid, t_sample = send_and_step(b"102.5,0.1,0.2,oops,1,0,0,0\n")  # malformed
        assert valid == 0.0 and t_sample == 102.0
        np.testing.assert_allclose(X_WT.GetAsMatrix4(), last_good, atol=0)  # held, not garbage
        p, q = _random_pose(rng)
        assert send_and_step(encode_udp_ascii(103.0, p, q))[1] == 1.0
        X_WT, valid, t_sample = send_and_step(encode_udp_binary(101.0, *_random_pose(rng)))  # stale
        assert valid == 0.0 and t_sample == 103.0
        np.testing.assert_allclose(X_WT.GetAsMatrix4(), expected_X_WT(p, q), atol=1e-12)
        p, q = _random_pose(rng)
        X_WT, valid, _ = send_and_step(encode_udp_binary(104.0, p, q))
        assert valid == 1.0
        # Several datagrams within one update: all are counted, the latest one wins.
        for k in range(5):
            sender.sendto(encode_udp_ascii(105.0 + k, *_random_pose(rng)), source.address)
        p, q = _random_pose(rng)
        X_WT, valid, t_sample = send_and_step(encode_udp_ascii(110.0, p, q))
        assert valid == 1.0 and t_sample == 110.0
        np.testing.assert_allclose(X_WT.GetAsMatrix4(), expected_X_WT(p, q), atol=1e-12)
        # Silence longer than the timeout (wall clock): stale, counted once however long it lasts.
        time.sleep(0.2)
        simulator.AdvanceTo(next(step))
        assert _outputs(source, context)[1] == 0.0
        time.sleep(0.2)
        simulator.AdvanceTo(next(step))
        expected = UdpPacketCounters(received=13, accepted=11, malformed=1, stale=1, timeouts=1)
        assert source.GetPacketCounters(context) == expected
        np.testing.assert_array_equal(source.get_packet_counters_output_port().Eval(context), expected.as_vector())
        p, q = _random_pose(rng)
        assert send_and_step(encode_udp_ascii(111.0, p, q))[1] == 1.0  # the stream comes back
    finally:
        sender.close()
        source.close()


def test_udp_stream_recovers_from_a_stray_timestamp_and_from_a_tracker_clock_reset():
    """The documented rule: |t| > 1e10 is malformed; one out-of-sequence timestamp costs only itself;
    out-of-sequence datagrams for longer than the timeout, or one after a silence, reset the clock, and
    t_sample (hence the recording) continues from the last sample by the wall-clock time between them."""
    timeout = 0.05
    source = DemoPoseSource.udp(port=0, timeout=timeout)
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        simulator, context, recorder = _build(source, record_period=0.005)
        step = iter(np.arange(1, 10000) * 0.01)

        def send_and_step(t, z=0.3):
            sender.sendto(encode_udp_ascii(t, [0.5, 0.0, z], [1, 0, 0, 0]), source.address)
            simulator.AdvanceTo(next(step))
            return _outputs(source, context)[1:]

        assert send_and_step(100.0) == (1.0, 100.0)
        assert send_and_step(1e300) == (0.0, 100.0)  # malformed, not a timestamp the stream must exceed
        assert send_and_step(100.02) == (1.0, 100.02)
        assert send_and_step(5e9) == (0.0, 100.02)  # a stray jump ahead: out of sequence, costs only itself
        assert send_and_step(100.04) == (1.0, 100.04)
        assert source.GetPacketCounters(context).clock_resets == 0
        # The tracker's clock restarts at 3 s while it keeps streaming: stale until the run outlasts the timeout.
        assert send_and_step(3.0)[0] == 0.0
        time.sleep(1.5 * timeout)
        before = time.monotonic()
        valid, t_reset = send_and_step(3.01)
        assert valid == 1.0 and source.GetPacketCounters(context).clock_resets == 1
        assert 100.04 + 1.5 * timeout <= t_reset <= 100.04 + (time.monotonic() - before) + 1.5 * timeout + 1.0
        assert send_and_step(3.02) == (1.0, pytest.approx(t_reset + 0.01, abs=1e-9))  # the tracker's steps again
        # A silence longer than the timeout, then a restarted tracker: accepted at once.
        time.sleep(2 * timeout)
        simulator.AdvanceTo(next(step))
        valid, t_restart = send_and_step(0.5)
        assert valid == 1.0 and t_restart > t_reset + 0.01
        counters = source.GetPacketCounters(context)
        assert (counters.accepted, counters.malformed, counters.stale, counters.clock_resets) == (6, 1, 2, 2)
        assert "2 clock resets" in counters.describe()
        recorded = recorder.demonstration()  # every accepted sample, in one strictly increasing clock
        assert recorded.num_samples == 6 and np.all(np.diff(recorded.t) > 0)
        np.testing.assert_allclose(recorded.t[:3], [100.0, 100.02, 100.04])
    finally:
        sender.close()
        source.close()


def test_udp_source_survives_a_closed_socket_and_a_flood():
    source = DemoPoseSource.udp(port=0, max_datagrams_per_update=50)
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        simulator, context, _ = _build(source)
        for k in range(120):
            sender.sendto(encode_udp_ascii(float(k), [0, 0, k], [1, 0, 0, 0]), source.address)
        simulator.AdvanceTo(0.006)  # two updates (t = 0, 0.005) of at most 50 datagrams each
        assert source.GetPacketCounters(context).received == 100
        simulator.AdvanceTo(0.011)
        assert source.GetPacketCounters(context).accepted == 120
        assert _outputs(source, context)[0].translation()[2] == 119.0
        source.close()
        time.sleep(0.15)
        simulator.AdvanceTo(0.5)  # no exception from a closed socket; the stream timed out
        assert _outputs(source, context)[1] == 0.0
    finally:
        sender.close()
        source.close()


def test_udp_source_follows_a_live_100_hz_stream_in_real_time(demo):
    """A sender thread streams a demonstration at 100 Hz while the diagram runs at real-time rate 1."""
    stream = demo.resampled(rate_hz=100.0)  # 201 samples over 2 s
    stream = Demonstration(stream.t[:61], stream.p[:61], stream.q[:61])  # 0.6 s of it
    source = DemoPoseSource.udp(port=0, timeout=0.05)
    sender = UdpPoseSender(source.address, binary=True)
    try:
        simulator, context, recorder = _build(source, record_period=0.005)
        simulator.set_target_realtime_rate(1.0)
        thread = threading.Thread(target=sender.SendDemonstration, args=(stream,))
        thread.start()
        simulator.AdvanceTo(0.8)
        thread.join()
        counters = source.GetPacketCounters(context)
        assert counters.received == counters.accepted == 61
        assert counters.malformed == counters.stale == 0
        recorded = recorder.demonstration()
        # Each recorded sample is exactly one that was sent; at most a few were superseded within one 5 ms
        # update by scheduling jitter.
        index = np.searchsorted(stream.t, recorded.t)
        np.testing.assert_allclose(stream.t[index], recorded.t, atol=0)
        np.testing.assert_allclose(recorded.poses(), stream.poses()[index], atol=1e-12)
        assert recorded.num_samples >= 50  # 61 sent; margin for a loaded 2-core machine
    finally:
        sender.close()
        source.close()


def test_udp_port_in_use_is_a_user_error_naming_the_address():
    first = DemoPoseSource.udp(port=0)
    try:
        with pytest.raises(GlfdInputError, match=f"cannot bind 127.0.0.1:{first.port}"):
            DemoPoseSource.udp(port=first.port)
    finally:
        first.close()


# ---- recording ------------------------------------------------------------------------------------------


def test_replay_recording_round_trips_through_csv(demo, tmp_path):
    source = DemoPoseSource.replay(demo, start_time=1.0)
    simulator, _, recorder = _build(source, record_period=0.1)
    simulator.AdvanceTo(source.end_time() + 0.5)
    path = recorder.Save(tmp_path / "recorded.csv")
    recorded = Demonstration.from_csv(path)
    assert recorded.num_samples == demo.num_samples  # invalid samples before and after are not recorded
    np.testing.assert_allclose(recorded.t, demo.t, atol=1e-9)
    np.testing.assert_allclose(recorded.poses(), demo.poses(), atol=1e-9)
    assert not list(tmp_path.glob(".*tmp"))  # atomic write left no temporary behind


def test_udp_recording_keeps_tracker_timestamps_once_each(tmp_path):
    rng = np.random.default_rng(11)
    source = DemoPoseSource.udp(port=0)
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        simulator, _, recorder = _build(source, record_period=0.005)
        sent_t, sent_X = [], []
        for k in range(8):
            t, (p, q) = 50.0 + 0.01 * k, _random_pose(rng)
            sender.sendto(encode_udp_binary(t, p, q), source.address)
            sent_t.append(t)
            sent_X.append(
                RigidTransform(RotationMatrix(Rotation.from_quat(q, scalar_first=True).as_matrix()), p).GetAsMatrix4()
            )
            simulator.AdvanceTo(0.02 * (k + 1))  # the recorder looks 4 times per datagram
        sender.sendto(b"junk", source.address)
        simulator.AdvanceTo(0.2)
        recorded = Demonstration.from_csv(recorder.Save(tmp_path / "udp.csv"))
        np.testing.assert_allclose(recorded.t, sent_t, atol=1e-9)
        np.testing.assert_allclose(recorded.poses(), np.array(sent_X), atol=1e-9)
    finally:
        sender.close()
        source.close()


# ---- spec strings ---------------------------------------------------------------------------------------


def test_from_spec_builds_sources_and_rejects_bad_specs(demo, tmp_path, meshcat):
    path = tmp_path / "demo.csv"
    demo.to_csv(path)
    assert isinstance(DemoPoseSource.from_spec(f"replay:{path}"), DemoPoseSource)
    udp = DemoPoseSource.from_spec("udp:0")
    assert udp.port > 0
    udp.close()
    for spec, message in [
        ("replay", "needs a file"),
        (f"replay:{tmp_path / 'missing.csv'}", "does not exist"),
        ("udp:eighty", "not an integer"),
        ("udp:70000", "outside"),
        ("teleop", "Meshcat"),
        ("vicon:1", "unknown source"),
    ]:
        with pytest.raises(GlfdInputError, match=message):
            DemoPoseSource.from_spec(spec)


def test_each_factory_builds_its_own_source_class(demo, tmp_path, meshcat, sawyer_trajectory):
    """The factories find the subclasses by kind, without importing their modules: each kind must build the
    class of its own module, from the factory and from the CLI spec string alike."""
    from glfd_drake.systems.pose_sources import (
        ReplayPoseSource,
        SawyerPoseSource,
        TeleopPoseSource,
        UdpPoseSource,
    )

    path = tmp_path / "demo.csv"
    demo.to_csv(path)
    sawyer_path = _write_sawyer_csv(tmp_path / "sawyer.csv", *sawyer_trajectory)
    assert type(DemoPoseSource.replay(demo)) is ReplayPoseSource
    assert type(DemoPoseSource.from_spec(f"replay:{path}")) is ReplayPoseSource
    assert type(DemoPoseSource.sawyer(sawyer_trajectory)) is SawyerPoseSource
    assert type(DemoPoseSource.from_spec(f"sawyer:{sawyer_path}")) is SawyerPoseSource
    teleop = DemoPoseSource.teleop(meshcat, name_prefix="Factory")
    assert type(teleop) is TeleopPoseSource
    teleop.DeleteControls()
    udp = DemoPoseSource.from_spec("udp:0")
    try:
        assert type(udp) is UdpPoseSource
    finally:
        udp.close()


def test_the_first_import_path_still_names_every_public_object_of_the_new_homes():
    """`glfd_drake.systems.demo_pose_source` was the module before the split: scripts and notebooks written
    against it keep working, with the very objects of the new homes (not copies)."""
    import glfd_drake.systems.demo_pose_source as first_path
    from glfd_drake import sawyer_model
    from glfd_drake.systems import pose_sources

    names_before_the_split = {
        "PoseSample",
        "DemoPoseSource",
        "ReplayPoseSource",
        "SawyerPoseSource",
        "TeleopPoseSource",
        "UdpPoseSource",
        "UdpPacketCounters",
        "UdpPoseSender",
        "UDP_BINARY_MAGIC",
        "encode_udp_ascii",
        "encode_udp_binary",
        "parse_udp_datagram",
        "read_sawyer_trajectory_csv",
        "write_sawyer_trajectory_csv",
        "build_sawyer_plant",
        "AddSawyerWithTool",
        "SAWYER_BASE_BESIDE_WORKBENCH",
        "DemoRecorder",
        "AddDemoRecorder",
        "SAWYER_NUM_JOINTS",
    }
    assert names_before_the_split <= set(first_path.__all__)
    for name in names_before_the_split:
        home = pose_sources if name in pose_sources.__all__ else sawyer_model
        assert getattr(first_path, name) is getattr(home, name), name
