"""Objects that move live: the object-pose datagrams, `UdpObjectPoseSource` on a real UDP socket in the real
guidance diagram, and the map and voxels following each move.

Oracles: a fresh copy of the map (loaded from its file) with the object placed once at the pose the stream
sent last (`update_for_object`, itself pinned to a full certified re-check in test_gha_map.py), and
`guidance.visible_voxels` on that copy's classes.
"""

import time
from pathlib import Path

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.analysis import Simulator

from glfd_drake import cli
from glfd_drake.demo import Demonstration
from glfd_drake.diagrams import build_guidance_diagram
from glfd_drake.errors import GlfdInputError
from glfd_drake.gha.region import GhaMap
from glfd_drake.guidance import visible_voxels
from glfd_drake.systems.pose_sources import DemoPoseSource
from glfd_drake.systems.pose_sources.udp_object_datagrams import encode_object_datagram, parse_object_datagram
from glfd_drake.systems.pose_sources.udp_object_sender import UdpObjectPoseSender
from glfd_drake.systems.pose_sources.udp_object_source import UdpObjectPoseSource
from glfd_drake.visualization.guidance_meshcat import parse_object_spec

SMALL_SCENE = Path(__file__).parent / "data" / "small_scene.yaml"


@pytest.fixture(scope="module")
def small_map_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("moving_objects") / "small.npz"
    GhaMap.build(SMALL_SCENE, progress=False).save(path)
    return path


def test_object_datagrams_round_trip_and_reject_garbage():
    rng = np.random.default_rng(3)
    p = rng.normal(size=3)
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    for binary in (False, True):
        object_id, t, p_out, q_out = parse_object_datagram(encode_object_datagram("box_0", 12.5, p, q, binary=binary))
        assert object_id == "box_0" and t == 12.5
        np.testing.assert_allclose(p_out, p, rtol=0, atol=1e-15)
        np.testing.assert_allclose(q_out, q, rtol=0, atol=1e-15)
    good = encode_object_datagram("box_0", 1.0, p, q)
    for bad in (
        good.partition(b";")[2],
        b";" + good.partition(b";")[2],
        b"box 0;" + good.partition(b";")[2],
        b"x" * 65 + b";" + good.partition(b";")[2],
        b"box_0;1,2,3",
        b"box_0;1,0,0,0,2,0,0,0",
        b"\xff;",
    ):
        assert parse_object_datagram(bad) is None, bad
    with pytest.raises(ValueError, match="object id"):
        encode_object_datagram("a;b", 1.0, p, q)


def _line_demo(duration=3.0):
    t = np.linspace(0.0, duration, 31)
    X = np.tile(np.eye(4), (len(t), 1, 1))
    X[:, :3, :3] = np.diag([1.0, -1.0, -1.0])  # tool pointing down
    X[:, :3, 3] = np.linspace([0.35, -0.25, 0.25], [0.65, 0.25, 0.25], len(t))
    return Demonstration.from_poses(t, X)


def _run_until(simulator, predicate, timeout=60.0):
    """Advances in 20 ms steps of simulated time until predicate() (the stream is wall-clock)."""
    context = simulator.get_context()
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, "timed out"
        simulator.AdvanceTo(context.get_time() + 0.02)


@pytest.mark.slow
def test_a_box_moved_by_udp_datagrams_moves_r_star_and_the_voxels_in_the_guidance_diagram(small_map_path):
    gha_map = GhaMap.load(small_map_path, SMALL_SCENE)
    placed = parse_object_spec("box:0.2,0.2,0.2@0.437,-0.913,0.013,0")  # beside the task space at first
    gha_map.update_for_object(placed.shape, placed.X_W_ShapeCentre, name=placed.name)
    region_at_start = gha_map.region.copy()
    object_source = UdpObjectPoseSource([placed.name], port=0)
    diagram = build_guidance_diagram(
        gha_map.scenario,
        gha_map,
        DemoPoseSource.replay(_line_demo()),
        None,
        object_source=object_source,
        placed_objects=[placed],
    )
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    simulator.Initialize()
    updater = diagram.GetSubsystemByName("object_map_updater")
    guidance_filter = diagram.GetSubsystemByName("guidance_voxel_filter")
    sender = UdpObjectPoseSender(object_source.address)
    raw = __import__("socket").socket(__import__("socket").AF_INET, __import__("socket").SOCK_DGRAM)
    try:
        # Across R* and back, with turns about z (poses of the box's frame O: the centre of its bottom face).
        places = [
            (0.437, -0.313, 0.013, 0.0),
            (0.447, -0.213, 0.013, 10.0),
            (0.457, -0.013, 0.023, 25.0),
            (0.437, -0.913, 0.013, 0.0),
        ]
        removed, shown = [], []
        for k, (x, y, z, yaw) in enumerate(places):
            X_WO = RigidTransform(RotationMatrix.MakeZRotation(np.radians(yaw)), [x, y, z])
            q = X_WO.rotation().ToQuaternion()
            # Noise first: an unknown id, garbage, a stale sample of the box (its clock went back).
            raw.sendto(encode_object_datagram("cylinder_9", 100.0 + k, [x, y, z], [1, 0, 0, 0]), object_source.address)
            raw.sendto(b"box_0;not a pose", object_source.address)
            if k:
                sender.Send(placed.name, 10.0 + k - 1.5, [0.9, 0.9, 0.9])  # before the last accepted one
            sender.Send(placed.name, 10.0 + k, [x, y, z], [q.w(), q.x(), q.y(), q.z()])
            _run_until(simulator, lambda k=k: updater.GetStatistics(context).num_updates == k + 1)
            # The oracle: the map file with the box placed once where the stream put it.
            fresh = GhaMap.load(small_map_path, SMALL_SCENE)
            oracle = fresh.update_for_object(placed.shape, X_WO @ RigidTransform([0, 0, 0.1]), name="box_0")
            np.testing.assert_array_equal(gha_map.region, fresh.region)
            np.testing.assert_array_equal(gha_map.pose_class, fresh.pose_class)
            np.testing.assert_array_equal(np.sort(gha_map.objects[-1].removed), np.sort(oracle.removed))
            removed.append(len(oracle.removed))
            # The filter draws from the moved map: its voxels are those of the oracle's classes.
            arrays = guidance_filter.GetMapArrays(guidance_filter.GetMyContextFromRoot(context))
            np.testing.assert_array_equal(arrays.pose_class, fresh.pose_class)
            X_WT = diagram.GetOutputPort("X_WT").Eval(context).GetAsMatrix4()
            voxels = diagram.GetOutputPort("voxels").Eval(context)
            expected = visible_voxels(
                X_WT,
                fresh.positions,
                fresh.pose_class,
                tool_axes=fresh.tool_axes,
                voxel_size=fresh.grid_resolution,
                axis_similarity_threshold=arrays.axis_similarity_threshold,
                near_distance=0.15,
                far_opacity=0.15,
                near_opacity=0.9,
                hide_radius=0.10,  # the filter's defaults
            )
            np.testing.assert_array_equal(voxels.indices, expected.indices)
            np.testing.assert_array_equal(voxels.classes, expected.classes)
            shown.append(len(voxels.indices))
            np.testing.assert_allclose(
                diagram.GetOutputPort("object_poses").Eval(context).poses["box_0"], X_WO.GetAsMatrix4(), atol=1e-12
            )
        assert max(removed) > 10 and removed[-1] == 0
        assert len(set(shown)) > 1  # the voxels changed with the box
        np.testing.assert_array_equal(gha_map.region, region_at_start)
        counters = object_source.GetPacketCounters(object_source.GetMyContextFromRoot(context))
        assert (counters.accepted, counters.unknown, counters.malformed, counters.stale) == (4, 4, 4, 3)
        np.testing.assert_array_equal(
            diagram.GetOutputPort("object_packet_counters").Eval(context), counters.as_vector()
        )
    finally:
        sender.close()
        raw.close()
        object_source.close()


def test_an_object_source_port_in_use_is_a_user_error_naming_the_address():
    first = UdpObjectPoseSource(["box_0"], port=0)
    try:
        with pytest.raises(GlfdInputError, match=f"cannot bind 127.0.0.1:{first.port}"):
            UdpObjectPoseSource(["box_0"], port=first.port)
    finally:
        first.close()


@pytest.mark.slow
def test_guide_refuses_an_object_source_without_objects_or_with_a_bad_spec(small_map_path, tmp_path, capsys):
    demo = tmp_path / "demo.csv"
    _line_demo().to_csv(demo)
    base = ["guide", str(small_map_path), "--source", f"replay:{demo}", "--duration", "0.1"]
    assert cli.main(base + ["--object-source", "udp:0"]) == 2
    assert "place the objects it moves with --object" in capsys.readouterr().err
    assert cli.main(base + ["--object", "box:0.1,0.1,0.1@0.5,0,0", "--object-source", "tcp:5"]) == 2
    assert "unknown source 'tcp'" in capsys.readouterr().err
    assert cli.main(base + ["--object", "box:0.1,0.1,0.1@0.5,0,0", "--object-source", "udp:99999"]) == 2
    assert "outside 0..65535" in capsys.readouterr().err
