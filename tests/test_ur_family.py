"""The UR family as target robots: every model's URDF against the analytic DH kinematics (Drake FK), the
analytic IK against ur_analytic_ik, published limits, collision geometry that behaves like the arm, and
scenes that choose the model with `robot:`."""

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest
import ur_analytic_ik
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder
from scipy.spatial.transform import Rotation
from test_models import _penetrating_body_pairs as penetrating_pairs

from glfd_drake.errors import GlfdInputError
from glfd_drake.kinematics import ur
from glfd_drake.scenario import load_scenario, make_ur_arm, models_directory

MODELS = tuple(ur.UR_MODELS)
JOINTS = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"]
# Elbow up, tool pointing down in front of the base: a working configuration of every model.
WORKING = np.array([0.0, -1.3481, -1.3207, -2.0436, math.pi / 2, -math.pi / 2])


def load_generator():
    path = Path(__file__).resolve().parent.parent / "scripts" / "make_ur_models.py"
    spec = importlib.util.spec_from_file_location("make_ur_models", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up while it runs
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module", params=MODELS)
def model(request):
    name = request.param
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    (instance,) = Parser(plant).AddModels(str(models_directory() / name / f"{name}.urdf"))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base_link", instance))
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    return dict(
        name=name,
        params=ur.ur_model(name),
        plant=plant,
        scene_graph=scene_graph,
        instance=instance,
        plant_context=plant.GetMyContextFromRoot(context),
        scene_graph_context=scene_graph.GetMyContextFromRoot(context),
    )


def test_every_generated_urdf_is_what_the_generator_writes():
    generator = load_generator()
    assert generator.main(["--check", "--models-dir", str(models_directory())]) == 0
    assert set(generator.GENERATED_MODELS) | {"ur5"} == set(MODELS)


def test_plant_fk_of_each_model_matches_its_dh_parameters(model):
    plant, context = model["plant"], model["plant_context"]
    tool0 = plant.GetFrameByName("tool0")
    q = np.random.default_rng(7).uniform(plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits(), (2000, 6))
    X_drake = np.empty((len(q), 4, 4))
    for row, q_row in enumerate(q):
        plant.SetPositions(context, q_row)
        X_drake[row] = tool0.CalcPoseInWorld(context).GetAsMatrix4()
    np.testing.assert_allclose(ur.fk(q, model["params"]), X_drake, rtol=0.0, atol=1e-9)


def test_each_model_has_ur_joint_names_and_the_published_limits(model):
    plant, instance, params = model["plant"], model["instance"], model["params"]
    joints = [plant.get_joint(i) for i in plant.GetJointIndices(instance) if plant.get_joint(i).num_positions() == 1]
    assert [joint.name() for joint in joints] == JOINTS
    np.testing.assert_allclose([j.position_upper_limits()[0] for j in joints], np.array([2, 2, 1, 2, 2, 2]) * math.pi)
    np.testing.assert_allclose([j.position_lower_limits()[0] for j in joints], -np.array([2, 2, 1, 2, 2, 2]) * math.pi)
    np.testing.assert_allclose([j.velocity_upper_limits()[0] for j in joints], params.velocity)
    # Speeds of the data sheets: 180 deg/s on a UR5/UR5e; larger models' base joints are slower.
    assert params.velocity[0] <= math.pi + 1e-12 and params.velocity[5] >= params.velocity[0]


def test_analytic_ik_of_each_model_finds_the_same_solution_sets_as_ur_analytic_ik(model):
    params = model["params"]
    reference_module = getattr(ur_analytic_ik, model["name"])
    rng = np.random.default_rng(11)
    reach = abs(params.a2) + abs(params.a3) + params.d5 + params.d6
    X = np.tile(np.eye(4), (1200, 1, 1))
    X[:600] = ur.fk(rng.uniform(-math.pi, math.pi, (600, 6)), params)
    X[600:, :3, :3] = Rotation.random(600, random_state=12).as_matrix()
    X[600:, :3, 3] = rng.uniform(-reach, reach, (600, 3))
    Q, valid = ur.ik(X, params)
    matched_ours = np.zeros_like(valid)
    for row, pose in enumerate(X):
        reference = np.asarray(reference_module.inverse_kinematics(np.ascontiguousarray(pose))).reshape(-1, 6)
        if len(reference) == 0:
            continue
        distance = np.abs(ur.wrap_to_pi(Q[row][:, None, :] - reference[None, :, :])).max(axis=-1)
        close = distance < 1e-7
        assert close.any(axis=0).all(), f"{model['name']}: an ur_analytic_ik solution of pose {row} is missing"
        matched_ours[row] = close.any(axis=1)
    np.testing.assert_array_equal(matched_ours, valid)
    assert valid[:600].any(axis=1).all() and not valid[600:].any(axis=1).all()


def test_each_model_is_free_near_a_working_configuration_and_its_folded_elbow_collides(model):
    rng = np.random.default_rng(1)
    for q in np.vstack([WORKING, WORKING + rng.uniform(-0.4, 0.4, size=(100, 6))]):
        assert penetrating_pairs(model, q) == set(), (model["name"], q)
    pairs = penetrating_pairs(model, np.array([0.0, -1.0, math.pi, 0.0, 0.0, 0.0]))
    assert any("upper_arm_link" in pair and any(name.startswith("wrist") for name in pair) for pair in pairs), pairs


def test_each_models_wrist_2_clears_its_forearm_through_a_full_wrist_1_turn(model):
    for q4 in np.linspace(-math.pi, math.pi, 61):
        for q5 in (-math.pi / 2, 0.0, math.pi / 2):
            pairs = penetrating_pairs(model, np.array([0.0, -1.0, 1.5, q4, q5, 0.0]))
            assert ("forearm_link", "wrist_2_link") not in pairs, (model["name"], q4, q5)


def ur_scene_text(model_name, robot=None):
    text = (models_directory() / "scenes" / "workbench_wall.yaml").read_text()
    text = text.replace("package://glfd_drake/ur5/ur5.urdf", f"package://glfd_drake/{model_name}/{model_name}.urdf")
    return text.replace("robot_model_instance: ur5", f"robot_model_instance: ur5\n  robot: {robot or model_name}")


def test_a_scene_chooses_its_ur_model_with_robot_and_a_mismatch_is_refused(tmp_path):
    (tmp_path / "ur10e.yaml").write_text(ur_scene_text("ur10e"))
    scenario = load_scenario(tmp_path / "ur10e.yaml")
    arm = make_ur_arm(scenario)
    assert arm.params.name == "ur10e" and arm.params.a2 == ur.UR10E.a2
    (tmp_path / "mismatch.yaml").write_text(ur_scene_text("ur10e", robot="ur5"))
    with pytest.raises(GlfdInputError, match=r"do not match the ur5 DH model \(scenario\.robot: ur5"):
        load_scenario(tmp_path / "mismatch.yaml")
    (tmp_path / "unknown.yaml").write_text(ur_scene_text("ur10e", robot="ur7"))
    with pytest.raises(GlfdInputError, match=r"scenario\.robot 'ur7' is not a UR model .*ur10e"):
        load_scenario(tmp_path / "unknown.yaml")
