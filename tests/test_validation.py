"""The validation experiment on the default scene: (a) tool down fails with a wrist flip, (b) pitched back
reproduces -- checked against Drake FK, a fresh collision checker, the analytic IK and a brute-force guidance
lookup, not only against the experiment's own report."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from experiments_testing import default_cached_map

from glfd_drake.experiments.validation import (
    PITCH_BACK_DEG,
    ValidationEffectError,
    run_validation,
)
from glfd_drake.gha.pose_class import PoseClass
from glfd_drake.gha.region import GhaMap

pytestmark = pytest.mark.slow  # the module's fixture runs the whole validation experiment

EPSILON = 1.0  # the default scene's map epsilon (rad): the reproduction's joint-step bound


@pytest.fixture(scope="module")
def gha_map(pytestconfig):
    return default_cached_map(pytestconfig).gha_map


@pytest.fixture(scope="module")
def result(gha_map, tmp_path_factory):
    return run_validation(gha_map, tmp_path_factory.mktemp("validation"), check=False)


@pytest.fixture(scope="module")
def fresh_checker(gha_map):
    from glfd_drake.scenario import make_collision_checker

    return make_collision_checker(gha_map.scenario, parallelize=False)


@pytest.fixture(scope="module")
def drake_fk(gha_map):
    """FK of the `tcp` frame on a plant parsed afresh from the scenario (not the analytic kinematics)."""
    from glfd_drake.scenario import make_plant, tcp_frame

    plant, robot = make_plant(gha_map.scenario)
    context = plant.CreateDefaultContext()
    frame = tcp_frame(gha_map.scenario, plant)

    def fk(q):
        plant.SetPositions(context, robot, q)
        return plant.CalcRelativeTransform(context, plant.world_frame(), frame).GetAsMatrix4()

    return fk


def _tracking_errors(drake_fk, joints, X_WT):
    X = np.stack([drake_fk(q) for q in joints.q])
    position = np.linalg.norm(X[:, :3, 3] - X_WT[:, :3, 3], axis=1)
    relative = np.einsum("nji,njk->nik", X[:, :3, :3], X_WT[:, :3, :3])
    angle = np.arccos(np.clip((np.trace(relative, axis1=1, axis2=2) - 1) / 2, -1, 1))
    return position, angle


def test_effect_holds_on_the_default_scene(result):
    assert result.effect_holds, result.describe()


def test_tool_down_demonstration_fails_for_a_large_wrist_change(result, gha_map, fresh_checker, drake_fk):
    from glfd_drake.kinematics import ur
    from glfd_drake.scenario import make_ur_arm

    case = result.cases["a"]
    assert not case.report.reproducible
    assert "large_configuration_change" in case.report.reason_counts
    # The joint trajectory still puts the tool where the demonstration was (Drake FK): the failure is a
    # configuration change at the same tool pose, not a tracking error.
    position, angle = _tracking_errors(drake_fk, case.joints, case.sawyer.X_WT)
    assert position.max() < 1e-6 and angle.max() < 1e-6
    # Measured from the joints: one step exceeds epsilon, and every joint that exceeds it is a wrist joint.
    steps = np.abs(np.diff(case.joints.q, axis=0))
    jump = int(np.argmax(steps.max(axis=1))) + 1
    assert steps[jump - 1].max() > 2.5
    assert set(np.flatnonzero(steps[jump - 1] > EPSILON)) <= {3, 4, 5}
    assert jump in case.report.failures_with_reason("large_configuration_change")
    # The flip is forced: at that sample every IK solution within epsilon of the previous configuration
    # collides (fresh checker), and a collision-free one exists only a wrist flip away.
    arm = make_ur_arm(gha_map.scenario)
    Q, valid = arm.ik_world(case.sawyer.X_WT[jump][None])
    Q = Q[0][valid[0]]
    Q = ur.nearest_equivalent(Q, np.broadcast_to(case.joints.q[jump - 1], Q.shape), arm.lower, arm.upper)
    near = np.abs(Q - case.joints.q[jump - 1]).max(axis=1) <= EPSILON
    free = np.array([fresh_checker.CheckConfigCollisionFree(q) for q in Q])
    assert near.any() and not free[near].any()
    assert free[~near].any()
    # The tool entered a red voxel before (or when) the arm had to flip: the guidance warned.
    assert case.guidance.first_red_index is not None and case.guidance.first_red_index <= jump


def test_tool_down_demonstration_needs_a_large_change_even_for_the_ladder_graph_optimum(result):
    optimal = result.cases["a"].optimal_report
    assert optimal is not None and not optimal.reproducible
    assert "large_configuration_change" in optimal.reason_counts


def test_pitched_back_demonstration_reproduces_on_the_ur5(result, gha_map, fresh_checker, drake_fk):
    case = result.cases["b"]
    assert case.report.reproducible, case.report.describe()
    assert case.optimal_report.reproducible
    position, angle = _tracking_errors(drake_fk, case.joints, case.sawyer.X_WT)
    assert position.max() < 1e-3 and angle.max() < math.radians(0.5)
    dq = np.abs(np.diff(case.joints.q, axis=0))
    assert dq.max() < 0.1 * EPSILON
    assert (dq / np.diff(case.joints.t)[:, None]).max() < math.pi  # UR5: pi rad/s on every joint
    for q_from, q_to in zip(case.joints.q[:-1], case.joints.q[1:]):
        assert fresh_checker.CheckEdgeCollisionFree(q_from, q_to)
    # The demonstration really pitches back: down at the start, the map's -x tilt at the end.
    np.testing.assert_allclose(case.sawyer.X_WT[0, :3, 2], [0, 0, -1], atol=1e-3)
    tilt = math.radians(PITCH_BACK_DEG)
    np.testing.assert_allclose(case.sawyer.X_WT[-1, :3, 2], [-math.sin(tilt), 0, -math.cos(tilt)], atol=1e-3)


def _brute_force_inside_red(gha_map, X_WT, threshold):
    """Per sample: is the tool's own voxel (nearest grid position whose cube holds the TCP, among poses with
    a similar tool axis) outside R*? Plain loops over the map, no shared code with `visible_voxels`."""
    step = gha_map.grid_resolution
    inside = []
    for X in X_WT:
        similar = gha_map.tool_axes @ X[:3, 2] > threshold
        offsets = gha_map.positions - X[:3, 3]
        in_cube = similar & np.all(np.abs(offsets) <= step / 2 + 1e-9, axis=1)
        if not in_cube.any():
            inside.append(False)
            continue
        candidates = np.flatnonzero(in_cube)
        nearest = candidates[np.argmin(np.linalg.norm(offsets[candidates], axis=1))]
        here = similar & np.all(np.abs(gha_map.positions - gha_map.positions[nearest]) < 1e-9, axis=1)
        inside.append(bool(np.any(gha_map.pose_class[here] != PoseClass.REPRODUCIBLE)))
    return np.array(inside)


def test_guidance_red_voxels_match_brute_force_and_lie_behind_the_wall(result, gha_map):
    from glfd_drake.guidance import DEFAULT_AXIS_SIMILARITY_THRESHOLD

    wall = result.wall
    for name, case in result.cases.items():
        expected = _brute_force_inside_red(gha_map, case.sawyer.X_WT, DEFAULT_AXIS_SIMILARITY_THRESHOLD)
        np.testing.assert_array_equal(case.guidance.inside_red, expected, err_msg=name)
    crossed = gha_map.positions[result.cases["a"].guidance.crossed]
    assert len(crossed) >= 1
    # Behind the wall (independent geometry: past its far face, within its width, below its top).
    far_face = wall.p_W_bottom[0] + wall.size[0] / 2
    assert np.all(crossed[:, 0] > far_face)
    assert np.all(np.abs(crossed[:, 1] - wall.p_W_bottom[1]) <= wall.size[1] / 2)
    assert np.all(crossed[:, 2] < wall.top)
    assert len(result.cases["b"].guidance.crossed) == 0


def test_sawyer_demonstrations_are_the_sawyer_fk_clear_of_the_scene(result, gha_map):
    from pydrake.geometry import CollisionFilterDeclaration, GeometrySet
    from pydrake.math import RigidTransform
    from pydrake.multibody.parsing import ModelDirectives, ProcessModelDirectives
    from pydrake.planning import RobotDiagramBuilder

    from glfd_drake.experiments.sawyer_demonstration import environment_directives
    from glfd_drake.sawyer_model import AddSawyerWithTool
    from glfd_drake.scenario import glfd_package_map
    from glfd_drake.systems.pose_sources import DemoPoseSource

    for case in result.cases.values():
        # What `glfd guide --source sawyer:` replays is exactly the demonstration that was reproduced.
        source = DemoPoseSource.sawyer((case.sawyer.t, case.sawyer.q), X_W_SawyerBase=case.sawyer.X_W_SawyerBase)
        context = source.CreateDefaultContext()
        for index in (0, len(case.sawyer.t) // 2, len(case.sawyer.t) - 1):
            context.SetTime(case.sawyer.t[index])
            X = source.get_X_WT_output_port().Eval(context).GetAsMatrix4()
            np.testing.assert_allclose(X, case.sawyer.X_WT[index], atol=1e-9)
        assert np.abs(np.diff(case.sawyer.q, axis=0)).max() < 0.05  # a hand-guided, continuous motion
    # Distances from the Sawyer to the workbench and the wall with Drake's own queries on a new diagram.
    builder = RobotDiagramBuilder(time_step=0.0)
    builder.parser().package_map().AddMap(glfd_package_map())
    ProcessModelDirectives(
        ModelDirectives(directives=environment_directives(gha_map.scenario)), builder.plant(), builder.parser()
    )
    plant = builder.plant()
    sawyer, tool = AddSawyerWithTool(plant, RigidTransform(result.cases["a"].sawyer.X_W_SawyerBase))
    plant.Finalize()
    arm = {
        g
        for instance in (sawyer, tool)
        for b in plant.GetBodyIndices(instance)
        for g in plant.GetCollisionGeometriesForBody(plant.get_body(b))
    }
    builder.scene_graph().collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeWithin(GeometrySet(list(arm)))
    )
    diagram = builder.Build()
    root = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(root)
    for case in result.cases.values():
        lowest = np.inf
        for q in case.sawyer.q[::5]:
            plant.SetPositions(plant_context, q)
            query = diagram.scene_graph().get_query_output_port().Eval(diagram.scene_graph().GetMyContextFromRoot(root))
            for pair in query.ComputeSignedDistancePairwiseClosestPoints(0.2):
                if (pair.id_A in arm) != (pair.id_B in arm):
                    lowest = min(lowest, pair.distance)
        assert lowest >= 0.01 - 1e-6


def test_validation_writes_report_figures_and_replay_pages(result):
    import matplotlib.image

    files = result.files
    report = json.loads(files["report"].read_text())
    assert report["effect_holds"] is True
    assert report["cases"]["a"]["failure_reasons"].count("large_configuration_change") == 1
    assert report["cases"]["a"]["jump"]["joint"] in (3, 4, 5)
    assert report["cases"]["b"]["reproducible"] is True
    for key in ("figure_paths", "figure_joints"):
        image = matplotlib.image.imread(files[key])
        assert image.shape[0] > 300 and image.shape[1] > 600
        assert image[..., :3].std() > 0.05  # not a blank canvas
    for key in ("html_a", "html_b"):
        page = files[key].read_text()
        assert "<html" in page.lower() and "meshcat" in page.lower()
        assert "glfd validation" in page and len(page) > 100_000


def test_validation_reports_the_effect_missing_when_the_gui_turns_red_on_the_pitched_path(result, pytestconfig):
    # A fresh copy of the real map with a 3 cm box placed around the tool tip at the end of path (b): every
    # IK solution of that pose now collides, so the GUI's verdict (the tool's exact status) turns red on (b)
    # and the experiment must say the effect does not hold.
    from pydrake.geometry import Box
    from pydrake.math import RigidTransform

    cached = default_cached_map(pytestconfig)
    broken = GhaMap.load(cached.path, scenario=cached.gha_map.scenario)
    end = result.cases["b"].sawyer.X_WT[-1]
    broken.update_for_object(Box(0.03, 0.03, 0.03), RigidTransform(end[:3, 3]), name="box_at_the_end_of_b")
    with pytest.raises(ValidationEffectError, match="b_gui_green_throughout"):
        run_validation(broken, None, compare_optimal=False)
