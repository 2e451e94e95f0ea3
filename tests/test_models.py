"""The robot and tool models: kinematics against independent oracles, geometry where the real links are."""

import math

import numpy as np
import pytest
from pydrake.math import RollPitchYaw
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.framework import DiagramBuilder

from glfd_drake.kinematics import ur
from glfd_drake.scenario import glfd_package_map, models_directory

UR5_JOINTS = [
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
]
UR5_LINKS = [
    "base_link",
    "shoulder_link",
    "upper_arm_link",
    "forearm_link",
    "wrist_1_link",
    "wrist_2_link",
    "wrist_3_link",
    "tool0",
]

# Published Sawyer joint origins (xyz m, rpy rad) in the parent link, limits (rad) and velocities (rad/s).
SAWYER_JOINTS = [
    ("right_j0", (0, 0, 0.08), (0, 0, 0), -3.0503, 3.0503, 1.74),
    ("right_j1", (0.081, 0.05, 0.237), (-math.pi / 2, math.pi / 2, 0), -3.8095, 2.2736, 1.328),
    ("right_j2", (0, -0.14, 0.1425), (math.pi / 2, 0, 0), -3.0426, 3.0426, 1.957),
    ("right_j3", (0, -0.042, 0.26), (-math.pi / 2, 0, 0), -3.0439, 3.0439, 1.957),
    ("right_j4", (0, -0.125, -0.1265), (math.pi / 2, 0, 0), -2.9761, 2.9761, 3.485),
    ("right_j5", (0, 0.031, 0.275), (-math.pi / 2, 0, 0), -2.9761, 2.9761, 3.485),
    ("right_j6", (0, -0.11, 0.1053), (-math.pi / 2, -0.17453, math.pi), -4.7124, 4.7124, 4.545),
]
SAWYER_HAND = ((0, 0, 0.0245), (0, 0, math.pi / 2))


def _load(model_file, weld_frame):
    """A plant + scene graph with one model welded to the world; returns (diagram, plant, scene_graph, instance)."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    parser = Parser(plant)
    parser.package_map().AddMap(glfd_package_map())
    (instance,) = parser.AddModels(str(models_directory() / model_file))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(weld_frame, instance))
    plant.Finalize()
    return builder.Build(), plant, scene_graph, instance


@pytest.fixture(scope="module")
def ur5():
    diagram, plant, scene_graph, instance = _load("ur5/ur5.urdf", "base_link")
    context = diagram.CreateDefaultContext()
    return dict(
        diagram=diagram,
        plant=plant,
        scene_graph=scene_graph,
        instance=instance,
        context=context,
        plant_context=plant.GetMyContextFromRoot(context),
        scene_graph_context=scene_graph.GetMyContextFromRoot(context),
    )


def _penetrating_body_pairs(ur5_model, q):
    plant = ur5_model["plant"]
    plant.SetPositions(ur5_model["plant_context"], q)
    query = ur5_model["scene_graph"].get_query_output_port().Eval(ur5_model["scene_graph_context"])
    inspector = query.inspector()
    pairs = set()
    for penetration in query.ComputePointPairPenetration():
        names = [
            plant.GetBodyFromFrameId(inspector.GetFrameId(geometry_id)).name()
            for geometry_id in (penetration.id_A, penetration.id_B)
        ]
        pairs.add(tuple(sorted(names)))
    return pairs


def test_ur5_plant_fk_matches_analytic_dh_fk_on_10k_configurations(ur5):
    plant, context = ur5["plant"], ur5["plant_context"]
    tool0 = plant.GetFrameByName("tool0")
    rng = np.random.default_rng(20261212)
    q = rng.uniform(plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits(), size=(10_000, 6))
    X_drake = np.empty((len(q), 4, 4))
    for i, q_i in enumerate(q):
        plant.SetPositions(context, q_i)
        X_drake[i] = tool0.CalcPoseInWorld(context).GetAsMatrix4()
    np.testing.assert_allclose(ur.fk(q, ur.UR5), X_drake, rtol=0.0, atol=1e-9)


def test_ur5_has_universal_robots_names_limits_and_velocities(ur5):
    plant, instance = ur5["plant"], ur5["instance"]
    assert plant.GetModelInstanceName(instance) == "ur5"
    for link in UR5_LINKS:
        assert plant.HasBodyNamed(link, instance), link
    joints = [
        plant.get_joint(index)
        for index in plant.GetJointIndices(instance)
        if plant.get_joint(index).num_positions() == 1
    ]
    assert [joint.name() for joint in joints] == UR5_JOINTS
    expected_upper = np.array([2, 2, 1, 2, 2, 2]) * math.pi
    np.testing.assert_allclose([joint.position_upper_limits()[0] for joint in joints], expected_upper)
    np.testing.assert_allclose([joint.position_lower_limits()[0] for joint in joints], -expected_upper)
    np.testing.assert_allclose([joint.velocity_upper_limits()[0] for joint in joints], [math.pi] * 6)
    # Published UR5 (CB3) link masses.
    masses = [plant.GetBodyByName(link, instance).default_mass() for link in UR5_LINKS[1:7]]
    np.testing.assert_allclose(masses, [3.7, 8.393, 2.33, 1.219, 1.219, 0.1879])


# Points (in the DH link frames) that lie inside the real UR5 links, from the published link layout:
# the upper arm runs at the shoulder offset 0.13585 m along its joint axis, the forearm 0.1197 m back
# from it (0.01615 m), the wrist-2 axis is d4 = 0.10915 m along the joint-4 axis.
_INSIDE_REAL_LINKS = [
    ("upper_arm_link", (-0.2125, 0.0, 0.13585)),
    ("upper_arm_link", (-0.425, 0.0, 0.13585)),
    ("forearm_link", (0.0, 0.0, 0.01615)),
    ("forearm_link", (-0.196, 0.0, 0.01615)),
    ("forearm_link", (-0.39225, 0.0, 0.01615)),
    ("wrist_1_link", (0.0, 0.0, 0.10915)),
    ("wrist_2_link", (0.0, 0.0, 0.09465)),
    ("wrist_3_link", (0.0, 0.0, 0.055)),
    ("shoulder_link", (0.0, 0.0, 0.089159)),
]
# Points where the real links are not: the mirror side of the offsets.
_OUTSIDE_REAL_LINKS = [
    ("upper_arm_link", (-0.2125, 0.0, -0.13585)),
    ("forearm_link", (-0.196, 0.0, 0.13585)),
    ("forearm_link", (-0.196, 0.0, -0.1)),
]


@pytest.mark.parametrize("link, p_LQ", _INSIDE_REAL_LINKS + _OUTSIDE_REAL_LINKS)
def test_ur5_collision_geometry_sits_where_the_real_link_is(ur5, link, p_LQ):
    plant = ur5["plant"]
    q = np.array([0.3, -1.1, 1.2, -0.7, 0.9, 0.4])
    plant.SetPositions(ur5["plant_context"], q)
    X_WL = plant.GetFrameByName(link).CalcPoseInWorld(ur5["plant_context"])
    p_WQ = X_WL.multiply(np.asarray(p_LQ, dtype=float))
    query = ur5["scene_graph"].get_query_output_port().Eval(ur5["scene_graph_context"])
    inspector = query.inspector()
    link_frame_id = plant.GetBodyFrameIdOrThrow(plant.GetBodyByName(link).index())
    distances = [
        d.distance
        for d in query.ComputeSignedDistanceToPoint(p_WQ, threshold=1.0)
        if inspector.GetFrameId(d.id_G) == link_frame_id
    ]
    assert distances, f"{link} has no collision geometry"
    if (link, p_LQ) in _INSIDE_REAL_LINKS:
        assert min(distances) < -0.015, f"{p_LQ} should be well inside {link}'s geometry"
    else:
        assert min(distances) > 0.0, f"{p_LQ} should be outside {link}'s geometry"


def test_ur5_has_no_self_collision_near_a_working_configuration(ur5):
    # Elbow up, tool down over the table (the default scene's home) and a +-0.5 rad neighbourhood of it.
    home = np.array([0.0, -1.3481, -1.3207, -2.0436, math.pi / 2, -math.pi / 2])
    rng = np.random.default_rng(1)
    for q in np.vstack([home, home + rng.uniform(-0.5, 0.5, size=(300, 6))]):
        assert _penetrating_body_pairs(ur5, q) == set(), q


def test_ur5_wrist_2_clears_forearm_through_a_full_wrist_1_turn(ur5):
    # The forearm tube radius (0.045 m) is chosen so that the wrist-2 housing, which sweeps over the
    # forearm when wrist 1 turns, clears it as on the real arm; no collision filter hides this pair.
    for q4 in np.linspace(-math.pi, math.pi, 181):
        for q5 in (-math.pi / 2, 0.0, math.pi / 2):
            pairs = _penetrating_body_pairs(ur5, np.array([0.0, -1.0, 1.5, q4, q5, 0.0]))
            assert ("forearm_link", "wrist_2_link") not in pairs, (q4, q5)


def test_ur5_folded_elbow_is_reported_as_self_collision(ur5):
    # Non-adjacent links do collide: folding the elbow to its limit drives the wrist into the upper arm.
    pairs = _penetrating_body_pairs(ur5, np.array([0.0, -1.0, math.pi, 0.0, 0.0, 0.0]))
    assert any("upper_arm_link" in pair and any(name.startswith("wrist") for name in pair) for pair in pairs)


def _rpy_matrix(rpy):
    return RollPitchYaw(rpy).ToRotationMatrix().matrix()


def _sawyer_chain_fk(q):
    """right_hand in base from the published joint origins, composed independently of Drake's parser."""
    X = np.eye(4)
    for (_name, xyz, rpy, *_), angle in zip(SAWYER_JOINTS, q):
        X_origin = np.eye(4)
        X_origin[:3, :3] = _rpy_matrix(rpy)
        X_origin[:3, 3] = xyz
        X_joint = np.eye(4)
        X_joint[:2, :2] = [[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]]
        X = X @ X_origin @ X_joint
    X_hand = np.eye(4)
    X_hand[:3, :3] = _rpy_matrix(SAWYER_HAND[1])
    X_hand[:3, 3] = SAWYER_HAND[0]
    return X @ X_hand


def test_sawyer_loads_with_published_joints_limits_and_hand_kinematics():
    plant = MultibodyPlant(0.0)
    parser = Parser(plant)
    (instance,) = parser.AddModels(str(models_directory() / "sawyer" / "sawyer.urdf"))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base", instance))
    plant.Finalize()
    assert plant.GetModelInstanceName(instance) == "sawyer"
    assert plant.num_positions() == 7
    assert plant.HasFrameNamed("right_hand", instance)
    for name, _, _, lower, upper, velocity in SAWYER_JOINTS:
        joint = plant.GetJointByName(name, instance)
        assert joint.position_lower_limits()[0] == pytest.approx(lower)
        assert joint.position_upper_limits()[0] == pytest.approx(upper)
        assert joint.velocity_upper_limits()[0] == pytest.approx(velocity)
    for link in ["base"] + [f"right_l{i}" for i in range(7)]:
        assert plant.HasBodyNamed(link, instance), link
    context = plant.CreateDefaultContext()
    hand = plant.GetFrameByName("right_hand", instance)
    rng = np.random.default_rng(7)
    for q in np.vstack(
        [np.zeros(7), rng.uniform(plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits(), size=(50, 7))]
    ):
        plant.SetPositions(context, q)
        np.testing.assert_allclose(
            hand.CalcPoseInWorld(context).GetAsMatrix4(), _sawyer_chain_fk(q), rtol=0.0, atol=1e-12
        )


def test_weld_tool_tcp_is_at_the_nozzle_tip_pointing_forward():
    diagram, plant, scene_graph, instance = _load("tools/weld_tool.sdf", "body")
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    X_BT = plant.GetFrameByName("tcp", instance).CalcPose(plant_context, plant.GetFrameByName("body", instance))
    np.testing.assert_allclose(X_BT.rotation().matrix(), np.eye(3), atol=1e-12)
    np.testing.assert_allclose(X_BT.translation(), [0.0, 0.0, 0.20], atol=1e-12)
    query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
    # The TCP lies on the tool's surface (the tip face) and nothing of the tool is ahead of it.
    at_tip = query.ComputeSignedDistanceToPoint(X_BT.translation(), threshold=1.0)
    assert min(d.distance for d in at_tip) == pytest.approx(0.0, abs=1e-9)
    ahead = query.ComputeSignedDistanceToPoint(X_BT.multiply(np.array([0.0, 0.0, 0.01])), threshold=1.0)
    assert min(d.distance for d in ahead) == pytest.approx(0.01, abs=1e-9)
