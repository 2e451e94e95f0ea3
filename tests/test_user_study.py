"""The simulated user study: guidance helps, the same seed gives the same study, and the pieces behave
as the behaviour model says (tracker noise and tremor, what a guided person sees, the JSON contract)."""

import json
import subprocess
import sys

import numpy as np
import pytest
from pydrake.geometry import Box
from reproduction_testing import reproduction_map

from glfd_drake.experiments import user_study
from glfd_drake.experiments.placement import Workbench, seam_tool_axis_O
from glfd_drake.guidance import similarity_threshold_for_map, visible_voxels

PARTICIPANTS = 3
SEED = 0


@pytest.fixture(scope="module")
def gha_map():
    return reproduction_map()


@pytest.fixture(scope="module")
def study(gha_map, tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    result = user_study.run_user_study(gha_map, participants=PARTICIPANTS, seed=SEED, out_dir=out)
    return result, out


@pytest.mark.slow
def test_guided_participants_succeed_more_often_than_unguided(study):
    result, _ = study
    assert result.guided.success_rate > result.unguided.success_rate
    # Attempts needed: a number 1..3 per participant, or "failed", consistent with the attempt log.
    for condition in (result.guided, result.unguided):
        assert len(condition.attempts) == PARTICIPANTS
        for participant, needed in enumerate(condition.attempts):
            records = [r for r in condition.records if r.participant == participant]
            if needed == "failed":
                assert len(records) == 3 and not any(r.reproducible for r in records)
            else:
                assert records[-1].attempt == needed and records[-1].reproducible
                assert not any(r.reproducible for r in records[:-1])
        failed_attempts = [r for r in condition.records if not r.reproducible]
        assert sum(condition.failures.values()) == len(failed_attempts)
        assert condition.success_rate == pytest.approx(
            sum(1 for a in condition.attempts if a != "failed") / PARTICIPANTS
        )


@pytest.mark.slow
def test_study_json_follows_the_contract_and_plots_are_png(study):
    result, out = study
    data = json.loads((out / "study.json").read_text())
    assert data["participants"] == PARTICIPANTS and data["seed"] == SEED
    for name in ("guided", "unguided"):
        assert set(data[name]) >= {"success_rate", "attempts", "failures"}
        assert data[name]["success_rate"] == result.conditions[name].success_rate
        assert data[name]["attempts"] == result.conditions[name].attempts
        assert all(isinstance(reason, str) and count > 0 for reason, count in data[name]["failures"].items())
    for key in ("attempts_plot", "failures_plot"):
        with open(result.files[key], "rb") as stream:
            assert stream.read(8) == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_the_same_seed_gives_an_identical_study_and_another_seed_does_not(gha_map, study):
    result, _ = study
    again = user_study.run_user_study(gha_map, participants=PARTICIPANTS, seed=SEED)
    assert again.to_json() == result.to_json()
    other_people = [
        user_study.draw_participant(
            np.random.default_rng([SEED + 1, i]),
            i,
            Workbench.from_scenario(gha_map.scenario),
            seam_tool_axis_O(Box(0.3, 0.15, 0.1), user_study.DEFAULT_SEAM),
        )
        for i in range(PARTICIPANTS)
    ]
    assert [p.to_dict() for p in other_people] != [p.to_dict() for p in result.participant_traits]


def test_demonstration_carries_tracker_noise_and_tremor_at_the_participants_frequency(gha_map):
    workbench = Workbench.from_scenario(gha_map.scenario)
    axis = seam_tool_axis_O(Box(0.3, 0.15, 0.1), user_study.DEFAULT_SEAM)
    participant = user_study.draw_participant(np.random.default_rng([7, 0]), 0, workbench, axis)
    technique = user_study._Technique(participant.work_angle_deg, participant.travel_angle_deg, participant.roll_deg)
    rng = np.random.default_rng(1)
    t, p, R = user_study._planned_motion(
        (0.35, 0.0, 90.0), technique, participant, user_study.DEFAULT_SEAM, axis, 0.0, rng
    )
    np.testing.assert_allclose(np.diff(t), 0.01, atol=1e-12)  # the tracker's 100 Hz
    demo = user_study._demonstrate(rng, t, p, R, participant)
    deviation = demo.p - p
    rms = np.sqrt(np.mean(deviation**2))
    expected = np.sqrt(participant.wander_m**2 + participant.tremor_m**2 / 2 + 0.0005**2)
    assert 0.5 * expected < rms < 2.0 * expected  # millimetres, as the model says
    spectrum = np.abs(np.fft.rfft(deviation[:, 2] - deviation[:, 2].mean()))
    frequency = np.fft.rfftfreq(len(t), 0.01)
    band = frequency > 5.0  # above the hand's slow wander
    assert frequency[band][np.argmax(spectrum[band])] == pytest.approx(participant.tremor_hz, abs=0.3)


@pytest.mark.slow
def test_a_guided_person_sees_exactly_the_voxels_of_the_guidance_filter(gha_map):
    """The red voxels a guided participant judges are the union of what the GUI's filter shows along the motion."""
    from glfd_drake.experiments.user_study import DEFAULT_SEAM, _planned_motion, _Study, _Technique

    shape = Box(0.3, 0.15, 0.1)
    simulated = _Study(gha_map, shape, DEFAULT_SEAM, 3, 50, False, 0.02)
    participant = user_study.draw_participant(
        np.random.default_rng([0, 1]), 1, simulated.workbench, simulated.tool_axis_O
    )
    technique = _Technique(40.0, 0.0, 0.0)
    placement = (0.75, 0.0, 90.0)  # the seam faces the far end: its layer (tilted toward -x) is red there
    view, _, _ = simulated.maps.view(placement)
    shown, off_map = simulated.shown_voxels(view, placement, technique, participant)
    assert not off_map
    _, p, R = _planned_motion(placement, technique, participant, DEFAULT_SEAM, simulated.tool_axis_O, 0.0)
    X = np.eye(4)
    X[:3, :3] = R
    expected, own_box = set(), set()
    for point in p[[0, len(p) // 4, len(p) // 2, (3 * len(p)) // 4, -1]]:
        X[:3, 3] = point
        voxels = visible_voxels(
            X, view.poses, view.pose_class, axis_similarity_threshold=similarity_threshold_for_map(gha_map)
        )  # the GUI's cone for the map's orientation set (GuidanceVoxelFilter's default)
        for position, pose_class in zip(voxels.positions, voxels.classes):
            # Collision voxels the box fills (centre within half a voxel of it) are read as the box.
            p_O = position - [0.75, 0.0, 0.0]
            half = 0.5 * gha_map.grid_resolution
            is_box = (
                pose_class == 2
                and abs(p_O[0]) <= 0.075 + half
                and abs(p_O[1]) <= 0.15 + half
                and -half <= p_O[2] <= 0.1 + half
            )  # turned 90 degrees: 0.15 along x, 0.3 along y
            (own_box if is_box else expected).add(tuple(position))
    assert {tuple(v) for v in shown} == expected - own_box
    assert simulated.red_looks(np.random.default_rng(0), participant, view, placement, technique, 0.0) > 0
    # Upright at a reachable place in front of the robot, the same person sees no red along the weld.
    upright = _Technique(0.0, 0.0, 0.0)
    near = (0.33, 0.0, 90.0)
    near_view, _, _ = simulated.maps.view(near)
    assert simulated.red_looks(np.random.default_rng(0), participant, near_view, near, upright, 0.0) == 0


@pytest.mark.slow
def test_cli_study_writes_study_json(gha_map, tmp_path):
    map_path = gha_map.save(tmp_path / "map.npz")
    out = tmp_path / "out"
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "glfd_drake.cli",
            "study",
            "--participants",
            "1",
            "--seed",
            "3",
            "--attempts",
            "1",
            "--map",
            str(map_path),
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    data = json.loads((out / "study.json").read_text())
    assert data["participants"] == 1 and data["seed"] == 3
    assert len(data["guided"]["attempts"]) == 1 and len(data["unguided"]["attempts"]) == 1
    assert "unguided" in done.stdout and "guided" in done.stdout
    bad = subprocess.run(
        [
            sys.executable,
            "-m",
            "glfd_drake.cli",
            "study",
            "--participants",
            "0",
            "--map",
            str(map_path),
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert bad.returncode == 2 and "--participants" in bad.stderr


class _Watching:
    """Wraps a condition's eyes and records the plans they evaluate and the verdicts they read."""

    def __init__(self, eyes):
        self._eyes = eyes
        self.name, self.stream, self.watches_while_welding = eyes.name, eyes.stream, eyes.watches_while_welding
        self.evaluated, self.seen = [], []

    def evaluate(self, study, rng, participant, plan, caution, other_grips):
        self.evaluated.append(plan)
        seen, effort = self._eyes.evaluate(study, rng, participant, plan, caution, other_grips)
        self.seen.append(seen)
        return seen, effort

    def __getattr__(self, name):
        return getattr(self._eyes, name)


@pytest.mark.slow
def test_both_conditions_start_from_the_same_habits_and_follow_the_same_rule(gha_map):
    from glfd_drake.experiments.user_study import DEFAULT_SEAM, _Study, _Technique
    from glfd_drake.experiments.user_study.guided import GuidedEyes
    from glfd_drake.experiments.user_study.search import Plan, Seen, next_plan, pitch_variants, run_condition
    from glfd_drake.experiments.user_study.unguided import UnguidedEyes

    study = _Study(gha_map, Box(0.3, 0.15, 0.1), DEFAULT_SEAM, 1, 50, False, 0.02, seed=5)
    participant = user_study.draw_participant(np.random.default_rng([5, 2]), 2, study.workbench, study.tool_axis_O)
    habit = _Technique(participant.work_angle_deg, participant.travel_angle_deg, participant.roll_deg)
    unguided = run_condition(study, participant, UnguidedEyes())
    watching = _Watching(GuidedEyes())
    guided = run_condition(study, participant, watching)
    # The same first plan: the shared placement draw and the habitual grip.
    first = watching.evaluated[0]
    assert first.placement == (unguided[0].x, unguided[0].y, unguided[0].yaw_deg)
    assert first.technique == habit and unguided[0].work_angle_deg == habit.work_angle_deg
    # The unguided person sees nothing before welding; the guided one reads the GUI (or a glance at it).
    assert unguided[0].evaluations == 0 and guided[0].evaluations >= 1
    assert all(s is None or s.reason in {"red_voxels"} | _GUI_REASONS for s in watching.seen)
    # The shared rule: a grip problem tries the closest untried grip; "unreachable" moves the box.
    plan = Plan(first.placement, habit)
    grip, moved = next_plan(study, UnguidedEyes(), None, participant, plan, Seen("collision"), habit, {}, 0.0)
    assert grip == Plan(first.placement, pitch_variants(habit)[0]) and not moved
    rng = np.random.default_rng(0)
    moved_plan, moved = next_plan(study, UnguidedEyes(), rng, participant, plan, Seen("unreachable"), habit, {}, 0.0)
    assert moved_plan.technique == habit and (moved or moved_plan.placement == plan.placement)


_GUI_REASONS = {
    "unreachable",
    "collision",
    "large_configuration_change",
    "velocity_limit",
    "tracking_error",
    "outside_task_space",
}


@pytest.mark.slow
def test_a_rehearsal_reads_exactly_the_guis_verdict(gha_map):
    """What a guided person reads off a rehearsal is judge_demonstration on the samples the GUI's preview sees."""
    from glfd_drake.experiments.user_study import DEFAULT_SEAM, _Study, _Technique
    from glfd_drake.guidance_verdict import judge_demonstration

    study = _Study(gha_map, Box(0.3, 0.15, 0.1), DEFAULT_SEAM, 1, 50, False, 0.02, seed=1)
    participant = user_study.draw_participant(np.random.default_rng([1, 0]), 0, study.workbench, study.tool_axis_O)
    technique = _Technique(30.0, 0.0, 0.0)
    for placement in ((0.75, 0.0, 90.0), (0.6, 0.2, 270.0)):
        judgement = study.rehearse(np.random.default_rng(3), participant, placement, technique)
        demo = study._tracked(np.random.default_rng(3), participant, placement, technique)
        view, X_WC, _ = study.maps.view(placement)
        with study._object_in_checker(X_WC):
            expected = judge_demonstration(
                demo.t[::2], demo.poses()[::2], study.robot, view, bounds=study.bounds, until_first_flag=True
            )
        assert judgement.first_flag == expected.first_flag
        np.testing.assert_array_equal(judgement.tool_code, expected.tool_code)
