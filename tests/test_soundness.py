"""The soundness benchmark's pieces: the random demonstrations are what their docstring promises, the
independent verifier catches what it must (checked against the analytic kinematics and known collisions),
the rates are computed as issue 12 defines them, and `bench_soundness.py --quick` runs end to end."""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from reproduction_testing import SCENE, reproduction_map, reproduction_robot

from glfd_drake.experiments import random_demonstrations, soundness
from glfd_drake.experiments.independent_verification import IndependentVerifier
from glfd_drake.gha.pose_class import PoseClass
from glfd_drake.scenario import load_scenario
from glfd_drake.taskspace import orientation_set

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(ROOT / "models" / "scenes" / "workbench_wall.yaml")


def test_random_strokes_stay_in_the_box_rest_to_rest_at_human_speeds(scenario):
    params = scenario.task_space
    demos = random_demonstrations.random_demonstrations(params, 40, seed=3)
    lower, upper = np.asarray(params.lower), np.asarray(params.upper)
    mapped_axes = orientation_set(
        params.nominal_axes, params.tilt_angles_deg, params.tilt_azimuths_deg, params.include_nominal
    )[:, :, 2]
    for demo in demos:
        p = demo.X_WT[:, :3, 3]
        assert np.all(p >= lower - 1e-12) and np.all(p <= upper + 1e-12)
        assert demo.t[0] == 0.0 and demo.t[-1] == pytest.approx(4.0)
        np.testing.assert_allclose(np.diff(demo.t), 1.0 / random_demonstrations.SAMPLE_RATE_HZ)
        speed = np.linalg.norm(np.diff(p, axis=0), axis=1) / np.diff(demo.t)
        assert speed[0] < 0.005 and speed[-1] < 0.005  # at rest at both ends
        assert 0.03 < speed.max() < 0.20  # 10-30 cm in 4 s, minimum jerk: 4.7-14 cm/s plus the hand
        assert 0.095 <= np.linalg.norm(p[-1] - p[0]) <= 0.305
        rotations = demo.X_WT[:, :3, :3]
        gram = np.einsum("nji,njk->nik", rotations, rotations)
        np.testing.assert_allclose(gram, np.tile(np.eye(3), (len(p), 1, 1)), atol=1e-9)
        axis = rotations[0][:, 2]
        nearest_mapped = np.degrees(np.arccos(np.clip(mapped_axes @ axis, -1, 1)).min())
        assert nearest_mapped == pytest.approx(demo.nearest_mapped_deg, abs=1e-9)
        tilt = np.degrees(np.arccos(np.clip(-axis[2], -1, 1)))
        if demo.family == "on_mapped":
            assert nearest_mapped <= 8.0 + 1.5  # the 8-degree spread plus the hand's angle noise at t=0 (none)
        else:
            assert tilt <= 50.0 + 1e-9
    families = [d.family for d in demos]
    assert families.count("on_mapped") == families.count("anywhere") == 20
    # The "anywhere" family does reach between the layers (the point of it).
    assert max(d.nearest_mapped_deg for d in demos if d.family == "anywhere") > 15.0


def test_a_demonstration_is_the_same_in_any_benchmark_size(scenario):
    a = random_demonstrations.random_demonstrations(scenario.task_space, 5, seed=1)[4]
    b = random_demonstrations.random_demonstration(scenario.task_space, seed=1, index=4)
    np.testing.assert_array_equal(a.X_WT, b.X_WT)
    c = random_demonstrations.random_demonstration(scenario.task_space, seed=2, index=4)
    assert not np.allclose(a.X_WT, c.X_WT)


def test_orientations_in_range_are_within_the_largest_tilt(scenario):
    R = random_demonstrations.orientations_in_range(scenario.task_space, 500, seed=0)
    tilt = np.degrees(np.arccos(np.clip(-R[:, 2, 2], -1, 1)))
    assert tilt.max() <= 45.0 + 1e-9 and tilt.max() > 40.0
    # uniform by solid angle: about (1 - cos 22.5) / (1 - cos 45) = 26 % within half the range
    assert 0.20 < np.mean(tilt < 22.5) < 0.33


def test_independent_verifier_agrees_with_the_analytic_model_and_catches_jumps_and_collisions():
    gha_map = reproduction_map()
    robot = reproduction_robot()
    verifier = IndependentVerifier(gha_map.scenario)
    region = np.flatnonzero(gha_map.region)[:40]
    q = gha_map.configs[region]
    # Drake's FK of the tcp is the analytic model's (and the map's poses).
    np.testing.assert_allclose(verifier.tcp_poses(q), robot.arm.fk_world(q), atol=1e-9)
    np.testing.assert_allclose(verifier.tcp_poses(q), gha_map.poses[region], atol=1e-9)
    # A still arm at a mapped configuration is fine.
    t = np.arange(10) * 0.02
    still = np.repeat(q[:1], 10, axis=0)
    verdict = verifier.check(t, still, np.repeat(gha_map.poses[region[:1]], 10, axis=0))
    assert verdict.ok and verdict.reasons == ()
    # Half a turn of wrist 3 in one 20 ms step: far over pi rad/s.
    jump = still.copy()
    jump[5:, 5] += math.pi / 2
    verdict = verifier.check(t, jump, robot.arm.fk_world(jump))
    assert not verdict.ok and "speed" in verdict.reasons and verdict.first_failure_index == 5
    # A target 5 mm off is a tracking failure.
    off = np.repeat(gha_map.poses[region[:1]], 10, axis=0)
    off[3:, 0, 3] += 0.005
    assert verifier.check(t, still, off).reasons == ("tracking",)
    # Every IK solution of a class-2 pose collides: the verifier says so at the first sample.
    colliding = np.flatnonzero(gha_map.pose_class == PoseClass.COLLISION)[0]
    Q, valid = robot.arm.ik_world(gha_map.poses[colliding : colliding + 1])
    q_bad = Q[0][valid[0]][0]
    assert not robot.collision_free(q_bad[None])[0]
    verdict = verifier.check(t[:2], np.stack([q_bad, q_bad]), robot.arm.fk_world(np.stack([q_bad, q_bad])))
    assert "collision" in verdict.reasons and verdict.first_failure_index == 0


def _outcome(flagged, reproduces, other):
    return soundness.DemonstrationOutcome(
        index=0,
        family="anywhere",
        tilt_deg=0.0,
        nearest_mapped_deg=0.0,
        length_m=0.2,
        flagged={"j": flagged},
        first_flag={"j": None},
        warning_lead_s={"j": None},
        gha_report_ok=reproduces,
        gha_verified_ok=reproduces,
        gha_reasons=[],
        other_method="optimal" if other else None,
    )


def test_rates_follow_the_definitions_of_issue_12():
    outcomes = (
        [_outcome(False, True, False)] * 6  # green, reproduces
        + [_outcome(False, False, True)] * 1  # green, only the optimum reproduces: a false green
        + [_outcome(False, False, False)] * 1  # green, nothing reproduces: false green and a miss
        + [_outcome(True, True, False)] * 2  # flagged, reproduces: false alarms
        + [_outcome(True, False, False)] * 6  # flagged, nothing reproduces
    )
    m = soundness.metrics(outcomes, "j")
    assert m["green"] == 8 and m["flagged"] == 8
    assert m["false_green"] == pytest.approx(2 / 8)
    assert m["recall"] == pytest.approx(6 / 7)
    assert m["false_alarms"] == pytest.approx(2 / 8)
    assert m["confusion"]["green"] == {"reproduces": 6, "other_method_only": 1, "no_method": 1}
    assert m["confusion"]["flagged"] == {"reproduces": 2, "other_method_only": 0, "no_method": 6}


@pytest.mark.slow
def test_bench_soundness_quick_runs_and_writes_its_json(tmp_path):
    out = tmp_path / "soundness.json"
    completed = subprocess.run(
        [
            sys.executable,
            str(ROOT / "benchmarks" / "bench_soundness.py"),
            "--quick",
            "--scene",
            str(SCENE),
            "--cache-dir",
            str(tmp_path / "maps"),
            "--json",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert completed.returncode == 0, completed.stderr[-2000:]
    assert "false green" in completed.stdout and "load average" in completed.stdout
    data = json.loads(out.read_text())
    (scene,) = data["scenes"]
    for judge in data["settings"]["judges"]:
        m = scene["metrics"][judge]
        assert m["demonstrations"] == 6 == m["green"] + m["flagged"]
        assert 0.0 <= scene["blind_directions"][judge] <= 1.0
    assert len(scene["outcomes"]) == 6
