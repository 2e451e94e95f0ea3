"""Demonstration: file round trips, validation messages, pose conversion, resampling and smoothing."""

import numpy as np
import pytest
from cdmp_demos import make_demo, orientation_errors_rad, weld_seam_poses
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform, RotationMatrix

from glfd_drake.demo import CSV_COLUMNS, MIN_SAMPLES, Demonstration
from glfd_drake.errors import GlfdInputError

HEADER = ",".join(CSV_COLUMNS)


def _write(tmp_path, text, name="demo.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _rows(n=6):
    lines = [HEADER]
    for i in range(n):
        lines.append(f"{0.01 * i},{0.1 * i},0.2,0.3,1,0,0,0")
    return lines


def test_csv_round_trip_keeps_every_value(tmp_path):
    demo = make_demo("weld_seam", duration=0.5, rate_hz=200.0)
    path = tmp_path / "weld.csv"
    demo.to_csv(path)
    assert path.read_text().splitlines()[0] == HEADER
    again = Demonstration.from_csv(path)
    np.testing.assert_allclose(again.t, demo.t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(again.p, demo.p, rtol=0, atol=1e-11)
    np.testing.assert_allclose(again.q, demo.q, rtol=0, atol=1e-11)
    assert not list(tmp_path.glob(".*.tmp")), "atomic write left a temporary file"


def test_npz_round_trip_and_load_by_suffix(tmp_path):
    demo = make_demo("rotation_170", duration=0.5, rate_hz=200.0)
    path = tmp_path / "demo.npz"
    demo.to_npz(path)
    with np.load(path, allow_pickle=False) as archive:
        assert sorted(archive.files) == ["p", "q", "t"]
    again = Demonstration.load(path)
    np.testing.assert_array_equal(again.q, demo.q)
    np.testing.assert_array_equal(again.p, demo.p)


def test_csv_columns_may_come_in_any_order_and_comments_are_skipped(tmp_path):
    text = (
        "# exported by a tracker\nqw,qx,qy,qz,t,x,y,z\n"
        + "\n".join(f"1,0,0,0,{0.01 * i},{i},2,3" for i in range(6))
        + "\n\n"
    )
    demo = Demonstration.from_csv(_write(tmp_path, text))
    np.testing.assert_allclose(demo.p[:, 0], np.arange(6))
    np.testing.assert_allclose(demo.t[-1], 0.05)


def test_poses_agree_with_drake_rigid_transforms():
    demo = make_demo("weld_seam", duration=0.2, rate_hz=100.0)
    X = demo.poses()
    for i in range(demo.num_samples):
        X_WT = RigidTransform(Quaternion(demo.q[i]), demo.p[i])
        np.testing.assert_allclose(X[i], X_WT.GetAsMatrix4(), atol=1e-12)
    back = Demonstration.from_poses(demo.t, X)
    np.testing.assert_allclose(orientation_errors_rad(back.q, demo.q), 0.0, atol=1e-7)
    np.testing.assert_allclose(back.p, demo.p, atol=1e-15)


@pytest.mark.parametrize(
    "text_lines, expected",
    [
        ([HEADER.replace(",qz", "")] + ["0,0,0,0,1,0,0"] * 6, "line 1: missing column(s) qz"),
        ([HEADER + ",speed"] + ["0,0,0,0,1,0,0,0,1"] * 6, "line 1: unexpected column(s) speed"),
        (_rows()[:4] + ["0.04,0.4,abc,0.3,1,0,0,0"] + _rows()[5:], "line 5: column 'y' is not a number: 'abc'"),
        (_rows()[:3] + ["0.02,nan,0.2,0.3,1,0,0,0"] + _rows()[4:], "line 4: field 'p' is NaN or infinite"),
        (_rows()[:3] + ["0.01,0.3,0.2,0.3,1,0,0,0"] + _rows()[4:], "line 4: time must be strictly increasing"),
        (_rows()[:MIN_SAMPLES], f"at least {MIN_SAMPLES} samples"),
        (_rows()[:3] + ["0.02,0.3,0.2,0.3,0,0,0,0"] + _rows()[4:], "line 4: quaternion (qw,qx,qy,qz) is zero"),
        (_rows()[:6] + ["0.05,0.3,0.2,0.3,1.5,0,0,0"], "line 7: quaternion (qw,qx,qy,qz) is not a unit"),
        (_rows()[:2] + ["0.01,0.3,0.2"] + _rows()[3:], "line 3: expected 8 values, got 3"),
    ],
)
def test_bad_csv_files_are_rejected_with_file_and_line(tmp_path, text_lines, expected):
    path = _write(tmp_path, "\n".join(text_lines) + "\n")
    with pytest.raises(GlfdInputError) as error:
        Demonstration.from_csv(path)
    message = str(error.value)
    assert str(path) in message
    assert expected in message


def test_missing_file_and_bad_npz_name_the_file(tmp_path):
    with pytest.raises(GlfdInputError, match="nothere.csv"):
        Demonstration.from_csv(tmp_path / "nothere.csv")
    path = tmp_path / "bad.npz"
    np.savez(path, t=np.arange(6.0), p=np.zeros((6, 3)))
    with pytest.raises(GlfdInputError, match=r"bad.npz: missing array\(s\) q"):
        Demonstration.from_npz(path)
    np.savez(path, t=np.arange(6.0), p=np.zeros((6, 3)), q=np.zeros((6, 4)))
    with pytest.raises(GlfdInputError, match=r"bad.npz, sample 0: quaternion .* is zero"):
        Demonstration.from_npz(path)


def test_small_norm_errors_are_normalised_and_sign_flips_made_continuous():
    t = np.linspace(0.0, 1.0, 11)
    angle = np.linspace(0.0, 1.0, 11)
    q = np.stack([np.cos(angle / 2), np.sin(angle / 2), 0 * angle, 0 * angle], axis=1)
    q_stored = q.copy()
    q_stored[3] *= -1.004  # a tracker's sign flip plus CSV rounding of the norm
    q_stored[7:] *= -1.0
    demo = Demonstration(t, np.zeros((11, 3)), q_stored)
    np.testing.assert_allclose(np.linalg.norm(demo.q, axis=1), 1.0, atol=1e-15)
    np.testing.assert_allclose(demo.q, q, atol=1e-15)  # continuous with the first sample's sign


def test_resampling_100hz_tracker_data_to_1khz_follows_the_true_motion():
    coarse = make_demo("weld_seam", duration=2.0, rate_hz=100.0)
    fine = coarse.resampled(rate_hz=1000.0)
    assert fine.num_samples == 2001
    np.testing.assert_allclose(np.diff(fine.t), 1e-3, atol=1e-12)
    p_true, q_true = weld_seam_poses(fine.t)
    assert np.max(np.linalg.norm(fine.p - p_true, axis=1)) < 2e-5  # 20 um from a cubic spline
    assert np.max(orientation_errors_rad(fine.q, q_true)) < 1e-4


def test_low_pass_smoothing_removes_tracker_noise_without_lag():
    rng = np.random.default_rng(0)
    clean = make_demo("weld_seam", duration=2.0, rate_hz=100.0)
    noisy = Demonstration(
        clean.t, clean.p + rng.normal(0.0, 1e-3, clean.p.shape), clean.q + rng.normal(0.0, 2e-3, clean.q.shape)
    )
    smooth = noisy.smoothed(cutoff_hz=5.0)
    noisy_error = np.sqrt(np.mean(np.sum((noisy.p - clean.p) ** 2, axis=1)))
    smooth_error = np.sqrt(np.mean(np.sum((smooth.p - clean.p) ** 2, axis=1)))
    assert smooth_error < 0.4 * noisy_error
    noisy_angle = np.sqrt(np.mean(orientation_errors_rad(noisy.q, clean.q) ** 2))
    smooth_angle = np.sqrt(np.mean(orientation_errors_rad(smooth.q, clean.q) ** 2))
    assert smooth_angle < 0.4 * noisy_angle
    # Zero phase: no delay of the motion (a causal 5 Hz filter would lag by tens of ms = cm here).
    assert np.max(np.linalg.norm(smooth.p - clean.p, axis=1)) < 3e-3
    with pytest.raises(GlfdInputError, match="cutoff_hz"):
        noisy.smoothed(cutoff_hz=80.0)


def test_finite_difference_velocities_match_a_constant_twist():
    t = np.linspace(0.0, 1.0, 1001)
    w_true = np.array([0.3, -0.2, 0.5])
    v_true = np.array([0.1, 0.0, -0.05])
    R = [RotationMatrix.MakeXRotation(0.2) for _ in t]
    from scipy.spatial.transform import Rotation

    rot = Rotation.from_rotvec(t[:, None] * w_true) * Rotation.from_matrix(R[0].matrix())
    demo = Demonstration(t, t[:, None] * v_true, rot.as_quat(scalar_first=True))
    np.testing.assert_allclose(demo.linear_velocity(), np.tile(v_true, (len(t), 1)), atol=1e-12)
    np.testing.assert_allclose(demo.angular_velocity(), np.tile(w_true, (len(t), 1)), atol=1e-6)
