"""GuidanceVoxelFilter and the guidance diagram: the filter system against the brute-force oracle on a real
map, map swaps invalidating the cache, and the whole diagram (replay, Sawyer, ghost UR5, CLI) in a Simulator.
"""

import types

import numpy as np
import pytest
from guidance_testing import brute_force_voxels, cached_reference_map, map_cache_directory, random_tool_poses
from pydrake.geometry import Meshcat, MeshcatParams
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator

from glfd_drake.demo import Demonstration
from glfd_drake.diagrams import build_guidance_diagram
from glfd_drake.errors import GlfdInputError
from glfd_drake.guidance import similarity_threshold_for_map, visible_voxels
from glfd_drake.kinematics.ur import UR5, fk
from glfd_drake.systems.guidance_voxel_filter import GuidanceVoxelFilter
from glfd_drake.systems.pose_sources import DemoPoseSource
from glfd_drake.tool_status import status_words, tool_status
from glfd_drake.visualization.guidance_meshcat import parse_object_spec


@pytest.fixture(scope="module")
def reference_map(request):
    return cached_reference_map(map_cache_directory(request))


@pytest.fixture(scope="module")
def robot(reference_map):
    from glfd_drake.reproduction import ReproductionRobot

    return ReproductionRobot.from_scenario(reference_map.scenario)


@pytest.fixture(scope="module")
def meshcat():
    return Meshcat(MeshcatParams(host="localhost"))


def _quaternion_wxyz(R):
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(R).as_quat()
    return [w, x, y, z]


def _line_demo(p_start, p_end, R_WT, duration=2.0, hold=0.0, samples=41):
    """A demonstration moving in a straight line at a fixed orientation, then holding still for `hold` s."""
    t = np.linspace(0.0, duration, samples)
    X = np.tile(np.eye(4), (samples, 1, 1))
    X[:, :3, :3] = R_WT
    X[:, :3, 3] = np.linspace(p_start, p_end, samples)
    if hold > 0:
        t = np.r_[t, duration + hold]
        X = np.concatenate([X, X[-1:]])
    return Demonstration.from_poses(t, X)


def test_filter_system_matches_brute_force_on_a_real_map(reference_map):
    guidance_filter = GuidanceVoxelFilter(reference_map)
    context = guidance_filter.CreateDefaultContext()
    step = reference_map.grid_resolution
    rng = np.random.default_rng(11)
    positions = reference_map.positions
    tool_poses = random_tool_poses(rng, 12, positions.min(axis=0), positions.max(axis=0))
    tool_poses[:6] = reference_map.poses[rng.choice(reference_map.num_poses, 6, replace=False)]
    saw_red = 0
    for X_WT in tool_poses:
        guidance_filter.get_X_WT_input_port().FixValue(context, RigidTransform(X_WT))
        voxels = guidance_filter.get_voxels_output_port().Eval(context)
        expected, tool_class = brute_force_voxels(
            X_WT, reference_map.poses, reference_map.pose_class, similarity_threshold_for_map(reference_map), step
        )
        shown = {v[0]: v for v in expected.values() if not v[3]}
        assert sorted(voxels.indices.tolist()) == sorted(shown)
        np.testing.assert_allclose(voxels.opacity, [shown[i][2] for i in voxels.indices], atol=1e-12)
        assert voxels.classes.tolist() == [shown[i][1] for i in voxels.indices]
        assert guidance_filter.get_tool_inside_red_output_port().Eval(context)[0] == float(tool_class > 0)
        assert guidance_filter.get_tool_class_output_port().Eval(context)[0] == tool_class
        saw_red += len(voxels) > 0
    assert saw_red >= 3


def test_set_gha_map_invalidates_the_cached_voxels_and_copies_the_map(reference_map):
    guidance_filter = GuidanceVoxelFilter(reference_map)
    context = guidance_filter.CreateDefaultContext()
    other_context = guidance_filter.CreateDefaultContext()
    red = np.flatnonzero(reference_map.pose_class != 0)
    X_WT = RigidTransform(reference_map.poses[red[0]])
    for c in (context, other_context):
        guidance_filter.get_X_WT_input_port().FixValue(c, X_WT)
    before = guidance_filter.get_voxels_output_port().Eval(context)
    assert before.tool_inside_red and len(before) > 0
    cleared = types.SimpleNamespace(
        positions=reference_map.positions,
        tool_axes=reference_map.tool_axes,
        pose_class=np.zeros_like(reference_map.pose_class),
        grid_resolution=reference_map.grid_resolution,
    )
    guidance_filter.SetGhaMap(context, cleared)
    after = guidance_filter.get_voxels_output_port().Eval(context)
    assert len(after) == 0 and not after.tool_inside_red and after.tool_class == 0
    assert guidance_filter.get_tool_inside_red_output_port().Eval(context)[0] == 0.0
    # The other context keeps its own map, and changing the cleared arrays later changes nothing.
    assert guidance_filter.get_voxels_output_port().Eval(other_context).same_voxels_as(before)
    cleared.pose_class[:] = 2
    assert len(guidance_filter.get_voxels_output_port().Eval(context)) == 0


@pytest.mark.slow
def test_guidance_diagram_follows_a_replay_demo_in_a_simulator(reference_map, robot, meshcat, tmp_path):
    scenario = reference_map.scenario
    R_down = (
        reference_map.poses[0][:3, :3] if abs(reference_map.tool_axes[0, 2] + 1) < 1e-9 else np.diag([1.0, -1.0, -1.0])
    )
    demo = _line_demo([0.35, -0.35, 0.25], [0.75, 0.35, 0.25], R_down, duration=2.0, hold=1.0)
    source = DemoPoseSource.replay(demo)
    diagram = build_guidance_diagram(scenario, reference_map, source, meshcat, record=True)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    simulator.Initialize()
    gui = diagram.GetSubsystemByName("guidance_meshcat")
    statuses, tool_codes = set(), set()
    for t in np.arange(0.05, 2.0, 0.1):
        simulator.AdvanceTo(t)
        X_WT = diagram.GetOutputPort("X_WT").Eval(context).GetAsMatrix4()
        np.testing.assert_allclose(X_WT[:3, 3], [0.35 + 0.2 * t, -0.35 + 0.35 * t, 0.25], atol=1e-9)
        expected = visible_voxels(
            X_WT,
            reference_map.poses,
            reference_map.pose_class,
            voxel_size=0.1,
            axis_similarity_threshold=similarity_threshold_for_map(reference_map),
        )
        voxels = diagram.GetOutputPort("voxels").Eval(context)
        assert voxels.same_voxels_as(expected)
        assert diagram.GetOutputPort("tool_inside_red").Eval(context)[0] == float(expected.tool_inside_red)
        statuses.add(voxels.status_text)
        tool = diagram.GetOutputPort("tool_status").Eval(context)
        code = tool_status(X_WT, robot, reference_map).code[0]
        assert tool.code[0] == code == diagram.GetOutputPort("tool_status_code").Eval(context)[0]
        tool_codes.add(int(code))
        diagram.ForcedPublish(context)
        assert gui.status == status_words(int(code))  # the GUI draws the tool's exact status
    assert len(statuses) >= 2, statuses  # the line crosses R* and red voxels
    assert len(tool_codes) >= 2, tool_codes  # and the tool itself leaves R* on the way
    # Holding still: publishes continue at 60 Hz, but no mesh is re-sent.
    simulator.AdvanceTo(2.2)
    sends = gui.num_mesh_sends
    simulator.AdvanceTo(3.0)
    assert gui.num_mesh_sends == sends
    recorder = diagram.GetSubsystemByName("demo_recorder")
    recorded = recorder.demonstration()
    np.testing.assert_allclose(recorded.poses()[-1], demo.poses()[-1], atol=1e-9)
    assert recorder.num_samples >= 2.0 / 0.01


def test_sawyer_source_draws_the_sawyer_and_ghost_follows_ghost_q(reference_map, meshcat, tmp_path):
    csv = tmp_path / "sawyer.csv"
    csv.write_text("t,q0,q1,q2,q3,q4,q5,q6\n0,0,0,0,0,0,0,0\n1,0.2,0,0,0.1,0,0,0\n")
    source = DemoPoseSource.sawyer(str(csv), X_W_SawyerBase=RigidTransform([0.0, 0.8, 0.0]))
    diagram = build_guidance_diagram(reference_map.scenario, reference_map, source, meshcat, ghost=True)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    q = np.array([0.3, -1.2, 1.1, -1.4, -1.5, 0.2])
    diagram.GetInputPort("ghost_q").FixValue(context, q)
    simulator.Initialize()
    simulator.AdvanceTo(1.0)
    assert meshcat.HasPath("/drake/scene/sawyer") and meshcat.HasPath("/drake/ghost/ur5")
    assert not meshcat.HasPath("/drake/ghost/wall")  # the ghost is the robot and its tool only
    # The Sawyer drawn is the one whose FK gives the demonstrated pose: its hand is where the source's plant
    # puts it for the same joint angles.
    scene_graph = diagram.GetSubsystemByName("scene_graph")
    scene_query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
    scene_inspector = scene_query.inspector()
    hand = [f for f in scene_inspector.GetAllFrameIds() if scene_inspector.GetName(f).endswith("sawyer::right_hand")]
    assert len(hand) == 1
    sawyer_plant = source.plant
    sawyer_context = sawyer_plant.CreateDefaultContext()
    sawyer_plant.SetPositions(sawyer_context, [0.2, 0, 0, 0.1, 0, 0, 0])  # the CSV's sample at t = 1
    X_W_hand = sawyer_plant.GetBodyByName("right_hand").EvalPoseInWorld(sawyer_context)
    np.testing.assert_allclose(scene_query.GetPoseInWorld(hand[0]).GetAsMatrix4(), X_W_hand.GetAsMatrix4(), atol=1e-9)
    # The ghost's tool0 is where the analytic FK puts it for ghost_q (base_link at the world origin).
    ghost_scene_graph = diagram.GetSubsystemByName("ghost_scene_graph")
    query = ghost_scene_graph.get_query_output_port().Eval(ghost_scene_graph.GetMyContextFromRoot(context))
    inspector = query.inspector()
    tool0 = [f for f in inspector.GetAllFrameIds() if inspector.GetName(f).endswith("ur5::tool0")]
    assert len(tool0) == 1
    np.testing.assert_allclose(query.GetPoseInWorld(tool0[0]).GetAsMatrix4(), fk(q[None], UR5)[0], atol=1e-9)


@pytest.mark.parametrize(
    "spec, message",
    [
        ("box:0.1,0.1@0.5,0,0", "needs 3 size"),
        ("box:0.1,0.1,0.2", "missing '@"),
        ("cone:0.1@0,0,0", "unknown shape 'cone'"),
        ("box:0.1,x,0.2@0,0,0", "not comma-separated numbers"),
        ("sphere:-0.1@0,0,0", "must be positive"),
        ("cylinder:0.1,0.2@0,0", "X,Y,Z or X,Y,Z,YAW"),
        ("box0.1", "expected SHAPE:SIZES"),
    ],
)
def test_object_spec_errors_name_the_argument_and_field(spec, message):
    with pytest.raises(GlfdInputError, match=message) as error:
        parse_object_spec(spec)
    assert spec in str(error.value)


def test_object_spec_places_a_box_standing_on_its_position():
    placed = parse_object_spec("box:0.1,0.2,0.3@0.5,0.1,0.0,90", index=2)
    assert placed.name == "box_2"
    np.testing.assert_allclose(placed.X_W_ShapeCentre.translation(), [0.5, 0.1, 0.15])
    np.testing.assert_allclose(placed.X_WO.rotation().matrix() @ [1, 0, 0], [0, 1, 0], atol=1e-12)


@pytest.mark.slow
def test_placing_an_object_updates_r_star_and_refreshes_the_drawn_voxels(request, meshcat):
    from glfd_drake.visualization.guidance_meshcat import place_object

    gha_map = cached_reference_map(map_cache_directory(request))  # a fresh copy
    nominal = np.flatnonzero((np.abs(gha_map.tool_axes[:, 2] + 1) < 1e-9) & (gha_map.pose_class == 0))
    # Tool at a reproducible nominal pose; a box placed just below it on the table.
    target = nominal[np.argmin(np.linalg.norm(gha_map.positions[nominal] - [0.45, -0.25, 0.25], axis=1))]
    X_WT = gha_map.poses[target]
    demo = Demonstration.from_poses(np.linspace(0.0, 1.0, 5), np.stack([X_WT] * 5))
    diagram = build_guidance_diagram(gha_map.scenario, gha_map, DemoPoseSource.replay(demo), meshcat)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    simulator.Initialize()
    gui = diagram.GetSubsystemByName("guidance_meshcat")
    before = diagram.GetOutputPort("voxels").Eval(context)
    assert before.tool_class == 0
    sends_before = gui.num_mesh_sends
    placed = parse_object_spec(f"box:0.2,0.2,0.3@{X_WT[0, 3]:.3f},{X_WT[1, 3]:.3f},0.0,0")
    update = place_object(gha_map, diagram.GetSubsystemByName("guidance_voxel_filter"), context, meshcat, placed)
    assert len(update.removed) > 0 and target in update.removed
    after = diagram.GetOutputPort("voxels").Eval(context)
    expected = visible_voxels(
        X_WT,
        gha_map.poses,
        gha_map.pose_class,
        voxel_size=gha_map.grid_resolution,
        axis_similarity_threshold=similarity_threshold_for_map(gha_map),
    )
    assert after.same_voxels_as(expected) and not after.same_voxels_as(before)
    assert after.tool_inside_red and len(after) > len(before)
    simulator.AdvanceTo(0.1)  # the next publish draws the new set
    assert gui.num_mesh_sends > sends_before and gui.status == after.status_text
    assert meshcat.HasPath("/guidance/objects/box_0")


def test_guidance_diagram_with_a_udp_stream_shows_bad_packets_as_no_valid_pose(reference_map, meshcat):
    import socket

    from glfd_drake.systems.pose_sources import encode_udp_ascii, encode_udp_binary

    source = DemoPoseSource.udp(port=0, timeout=5.0)
    diagram = build_guidance_diagram(reference_map.scenario, reference_map, source, meshcat)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    simulator.Initialize()
    gui = diagram.GetSubsystemByName("guidance_meshcat")
    red = np.flatnonzero(reference_map.pose_class != 0)[0]
    X_red = reference_map.poses[red]
    q_red = _quaternion_wxyz(X_red[:3, :3])
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:

        def send_and_draw(datagram, until):
            sender.sendto(datagram, source.address)
            simulator.AdvanceTo(until)
            diagram.ForcedPublish(context)

        send_and_draw(encode_udp_binary(10.0, X_red[:3, 3], q_red), 0.05)
        assert diagram.GetOutputPort("valid").Eval(context)[0] == 1.0
        assert diagram.GetOutputPort("tool_inside_red").Eval(context)[0] == 1.0
        assert gui.status.startswith("outside R*")
        send_and_draw(b"11.0,0.4,nan,0.3,1,0,0,0\n", 0.10)  # malformed
        assert diagram.GetOutputPort("valid").Eval(context)[0] == 0.0 and gui.status == "no valid tool pose"
        send_and_draw(encode_udp_ascii(12.0, X_red[:3, 3], q_red), 0.15)
        assert gui.status.startswith("outside R*")
        send_and_draw(encode_udp_ascii(11.5, X_red[:3, 3], q_red), 0.20)  # stale: older timestamp
        assert gui.status == "no valid tool pose"
        counters = source.GetPacketCounters(context)
        assert (counters.accepted, counters.malformed, counters.stale) == (2, 1, 1)
        # The held pose is still filtered (the voxels do not vanish while the tracker hiccups).
        assert diagram.GetOutputPort("voxels").Eval(context).tool_inside_red
    finally:
        sender.close()
        source.close()


def test_guidance_diagram_with_teleop_follows_the_meshcat_sliders(reference_map, meshcat):
    source = DemoPoseSource.teleop(meshcat, name_prefix="Guide")
    try:
        diagram = build_guidance_diagram(reference_map.scenario, reference_map, source, meshcat)
        simulator = Simulator(diagram)
        context = simulator.get_mutable_context()
        simulator.Initialize()
        names = source.slider_names
        for name, value in zip(names, [0.45, 0.05, 0.25, 180.0, 0.0, 0.0]):
            meshcat.SetSliderValue(name, value)
        simulator.AdvanceTo(0.1)
        X_WT = diagram.GetOutputPort("X_WT").Eval(context).GetAsMatrix4()
        np.testing.assert_allclose(X_WT[:3, 3], [0.45, 0.05, 0.25], atol=1e-9)
        np.testing.assert_allclose(X_WT[:3, 2], [0.0, 0.0, -1.0], atol=1e-9)
        expected = visible_voxels(
            X_WT,
            reference_map.poses,
            reference_map.pose_class,
            voxel_size=0.1,
            axis_similarity_threshold=similarity_threshold_for_map(reference_map),
        )
        assert diagram.GetOutputPort("voxels").Eval(context).same_voxels_as(expected)
    finally:
        source.DeleteControls()


def test_cli_guide_rejects_bad_input_with_exit_code_2(tmp_path, capsys):
    from glfd_drake.cli import main

    assert main(["guide", str(tmp_path / "missing.npz"), "--source", "teleop"]) == 2
    assert "no such map file" in capsys.readouterr().err
    assert main(["guide", str(tmp_path / "missing.npz"), "--source", "teleop", "--object", "box:1,2@0,0,0"]) == 2
    assert "--object 'box:1,2@0,0,0': a box needs 3 size(s)" in capsys.readouterr().err


def test_hud_text_mesh_has_one_square_per_lit_font_pixel():
    from glfd_drake.visualization.meshcat_text import ADVANCE, GLYPHS, text_mesh_arrays, text_pixels

    pixels = text_pixels("inside R*")
    assert len(pixels) == sum(len(GLYPHS[c]) for c in "INSIDE R*")
    assert pixels[:, 0].max() < ADVANCE * len("inside R*") and pixels[:, 1].max() <= 6
    assert len(text_pixels("~")) == len(GLYPHS["?"])  # unknown characters are drawn as '?'
    vertices, faces, colours = text_mesh_arrays("R*", pixel_size=0.001, rgb=(1, 0, 0), origin=(0.1, 0.2, -0.3))
    lit = len(GLYPHS["R"]) + len(GLYPHS["*"])
    assert vertices.shape == (3, 4 * lit) and faces.shape == (3, 2 * lit) and colours.shape == (3, 4 * lit)
    np.testing.assert_allclose(vertices[2], -0.3)
    assert vertices[0].min() == pytest.approx(0.1) and vertices[1].max() == pytest.approx(0.2)
    # Every triangle faces the camera (+z), so the text is never back-face culled.
    a, b, c = (vertices[:, faces[k]] for k in range(3))
    assert np.all(np.cross((b - a).T, (c - a).T)[:, 2] > 0)


def test_ghost_follows_the_gha_controller_to_the_demonstrated_pose(reference_map, meshcat):
    from glfd_drake.scenario import make_ur_arm

    in_region = np.flatnonzero(reference_map.pose_class == 0)
    X_WT = reference_map.poses[in_region[len(in_region) // 2]]
    demo = Demonstration.from_poses(np.linspace(0.0, 0.5, 5), np.stack([X_WT] * 5))
    diagram = build_guidance_diagram(
        reference_map.scenario, reference_map, DemoPoseSource.replay(demo), meshcat, ghost_follows_controller=True
    )
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    simulator.Initialize()
    simulator.AdvanceTo(0.1)
    q = diagram.GetOutputPort("ghost_q").Eval(context)
    assert diagram.GetOutputPort("ghost_status").Eval(context)[0] == 0.0
    # The ghost reaches the demonstrated pose (independent FK of the UR arm).
    np.testing.assert_allclose(make_ur_arm(reference_map.scenario).fk_world(q[None])[0], X_WT, atol=1e-6)
    # ... and is drawn there: the ghost scene graph's tool0 is at the FK of the commanded q.
    ghost_scene_graph = diagram.GetSubsystemByName("ghost_scene_graph")
    query = ghost_scene_graph.get_query_output_port().Eval(ghost_scene_graph.GetMyContextFromRoot(context))
    inspector = query.inspector()
    (tool0,) = [f for f in inspector.GetAllFrameIds() if inspector.GetName(f).endswith("ur5::tool0")]
    np.testing.assert_allclose(query.GetPoseInWorld(tool0).GetAsMatrix4(), fk(q[None], UR5)[0], atol=1e-9)
