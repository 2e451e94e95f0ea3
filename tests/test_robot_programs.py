"""Robot programs: the URScript and ROS 2 files parse back to the trajectory, `glfd export`/`execute` keep the
robot's limits, and `glfd execute` sends exactly the program to a TCP server on loopback (not a robot).
"""

import socket
import threading

import numpy as np
import pytest
import scipy.interpolate
import yaml

from glfd_drake import cli
from glfd_drake.errors import GlfdInputError
from glfd_drake.kinematics.ur import UR5
from glfd_drake.reproduction import JointTrajectory
from glfd_drake.reproduction.retiming import RetimingLimits, finite_difference_ratios, retime
from glfd_drake.robot_programs import (
    UR_JOINT_NAMES,
    ServoSettings,
    read_ros2_trajectory,
    read_urscript,
    servo_samples,
    write_ros2_trajectory,
    write_urscript,
)

PERIOD = 0.008


def _smooth_motion(duration=2.0, rate=100.0, amplitude=0.4):
    """A rest-to-rest joint motion from a UR5 home-like configuration (6 joints moving differently)."""
    t = np.linspace(0.0, duration, int(duration * rate) + 1)
    s = t / duration
    profile = 10 * s**3 - 15 * s**4 + 6 * s**5
    q0 = np.array([0.0, -1.57, 1.57, -1.57, -1.57, 0.0])
    return JointTrajectory(t, q0 + amplitude * np.outer(profile, [1.0, -0.5, 0.7, 0.3, -0.9, 1.2]))


@pytest.fixture(scope="module")
def retimed():
    joints = _smooth_motion(duration=0.6)  # too fast for the UR5's acceleration limits
    return retime(joints, RetimingLimits(UR5.velocity, UR5.acceleration), sample_period=PERIOD).joints


def test_urscript_program_parses_back_to_the_same_trajectory(retimed, tmp_path):
    settings = ServoSettings(period=PERIOD, lookahead_time=0.05, gain=500)
    path = write_urscript(retimed, tmp_path / "motion.script", settings)
    text = path.read_text()
    lines = text.splitlines()
    assert lines[0] == "def glfd_trajectory():" and lines[-1] == "end"
    assert sum(line.startswith("  movej(") for line in lines) == 1
    assert sum(line.startswith("  servoj(") for line in lines) == len(retimed) - 1
    assert "  while glfd_hold < 7:" in lines  # ceil(0.05 / 0.008) periods of holding the last target

    parsed, parsed_settings = read_urscript(path)
    assert parsed_settings == settings
    np.testing.assert_allclose(parsed.t, retimed.t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(parsed.q, retimed.q, rtol=0, atol=1e-9)


def test_ros2_message_parses_back_with_velocities_and_works_as_an_action_goal(retimed, tmp_path):
    path = write_ros2_trajectory(retimed, tmp_path / "motion.yaml")
    parsed, velocities = read_ros2_trajectory(path)
    np.testing.assert_allclose(parsed.t, retimed.t, rtol=0, atol=1e-9)
    np.testing.assert_allclose(parsed.q, retimed.q, rtol=0, atol=1e-9)
    expected_velocities = scipy.interpolate.CubicSpline(retimed.t, retimed.q, bc_type="clamped")(retimed.t, 1)
    np.testing.assert_allclose(velocities, expected_velocities, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(velocities[[0, -1]], 0.0)

    message = yaml.safe_load(path.read_text())
    assert message["joint_names"] == list(UR_JOINT_NAMES)
    assert message["points"][1]["time_from_start"] == {"sec": 0, "nanosec": 8_000_000}
    assert set(message["points"][0]) == {"positions", "velocities", "accelerations", "effort", "time_from_start"}
    # `ros2 action send_goal ... "{trajectory: $(cat OUT.yaml)}"` parses to the same message
    assert yaml.safe_load("{trajectory: " + path.read_text() + "}")["trajectory"] == message

    # a message with the joints in another order and a tf_prefix reads back in the controller's order
    message["joint_names"] = ["ur_" + name for name in reversed(UR_JOINT_NAMES)]
    for point in message["points"]:
        point["positions"] = point["positions"][::-1]
        point["velocities"] = point["velocities"][::-1]
    (tmp_path / "reordered.yaml").write_text(yaml.safe_dump(message))
    reordered, _ = read_ros2_trajectory(tmp_path / "reordered.yaml")
    np.testing.assert_allclose(reordered.q, parsed.q, rtol=0, atol=0)


def test_servo_samples_keep_a_trajectory_at_the_period_and_resample_others():
    joints = _smooth_motion(duration=1.0, rate=100.0)
    resampled = servo_samples(joints, PERIOD)
    np.testing.assert_allclose(np.diff(resampled.t), PERIOD, rtol=0, atol=1e-12)
    assert resampled.t[-1] >= joints.duration
    exact = _smooth_motion(duration=1.0, rate=1.0 / PERIOD * 8)  # the same motion, finely sampled
    fine = np.stack([np.interp(resampled.t, exact.t, exact.q[:, j]) for j in range(6)], axis=1)
    np.testing.assert_allclose(resampled.q, fine, atol=1e-5)
    again = servo_samples(resampled, PERIOD)
    np.testing.assert_array_equal(again.q, resampled.q)


def test_bad_program_settings_and_files_are_refused(retimed, tmp_path):
    with pytest.raises(GlfdInputError, match="lookahead_time"):
        ServoSettings(period=PERIOD, lookahead_time=0.5)
    with pytest.raises(GlfdInputError, match="gain"):
        ServoSettings(period=PERIOD, gain=50)
    with pytest.raises(GlfdInputError, match="apart"):
        write_urscript(_smooth_motion(rate=100.0), tmp_path / "x.script", ServoSettings(period=PERIOD))
    bad = tmp_path / "bad.script"
    bad.write_text("movej([0,0,0,0,0,0])\n")
    with pytest.raises(GlfdInputError, match="bad.script line 1"):
        read_urscript(bad)
    path = write_urscript(retimed, tmp_path / "motion.script", ServoSettings(period=PERIOD))
    lines = path.read_text().splitlines()
    lines[10] = lines[10].replace("t=0.008", "t=0.002")
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(GlfdInputError, match="line 11: servoj t/lookahead_time/gain"):
        read_urscript(path)


def test_glfd_export_writes_programs_within_limits_and_refuses_a_too_fast_trajectory(retimed, tmp_path, capsys):
    retimed_csv = tmp_path / "retimed.csv"
    retimed.to_csv(retimed_csv)
    script, message = tmp_path / "out.script", tmp_path / "out.yaml"
    code = cli.main(["export", str(retimed_csv), "--urscript", str(script), "--ros2", str(message)])
    assert code == 0, capsys.readouterr().out
    np.testing.assert_allclose(read_urscript(script)[0].q, retimed.q, atol=1e-9)
    np.testing.assert_allclose(read_ros2_trajectory(message)[0].q, retimed.q, atol=1e-9)

    too_fast = tmp_path / "fast.csv"
    _smooth_motion(duration=0.6).to_csv(too_fast)
    refused = tmp_path / "refused.script"
    code = cli.main(["export", str(too_fast), "--urscript", str(refused)])
    out = capsys.readouterr().out
    assert code == 3 and "acceleration" in out and "--retime" in out and not refused.exists()
    code = cli.main(["export", str(too_fast), "--urscript", str(refused), "--retime"])
    assert code == 0, capsys.readouterr().out
    joints, settings = read_urscript(refused)
    speed, acceleration = finite_difference_ratios(joints.q, settings.period, UR5.velocity, UR5.acceleration)
    assert speed.max() <= 1 + 1e-9 and acceleration.max() <= 1 + 1e-9

    assert cli.main(["export", str(retimed_csv)]) == 2
    assert cli.main(["export", str(retimed_csv), "--urscript", str(script), "--model", "ur99"]) == 2
    assert "ur99" in capsys.readouterr().err


class _LoopbackServer:
    """A TCP server on 127.0.0.1 that records what one client sends and answers with a few bytes."""

    def __init__(self):
        self.socket = socket.create_server(("127.0.0.1", 0))
        self.socket.settimeout(5.0)
        self.port = self.socket.getsockname()[1]
        self.received = None
        self.connections = 0
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self):
        try:
            connection, _ = self.socket.accept()
        except OSError:  # timed out, or closed by close() when no client came
            return
        self.connections += 1
        with connection:
            connection.sendall(b"\x00\x00\x00\x10state")  # a controller streams state messages
            chunks = []
            while chunk := connection.recv(65536):
                chunks.append(chunk)
            self.received = b"".join(chunks)

    def close(self):
        if self.connections == 0:
            try:
                self.socket.shutdown(socket.SHUT_RDWR)  # wakes accept() (close alone does not): nobody is coming
            except OSError:
                pass
        self.thread.join(timeout=10.0)
        self.socket.close()


def test_glfd_execute_is_a_dry_run_unless_confirmed_and_sends_exactly_the_program(retimed, tmp_path, capsys):
    script = write_urscript(retimed, tmp_path / "motion.script", ServoSettings(period=PERIOD))
    server = _LoopbackServer()
    try:
        code = cli.main(["execute", str(script), "--robot", "127.0.0.1", "--port", str(server.port)])
        out = capsys.readouterr().out
        assert code == 0 and "dry run" in out and "nothing sent" in out and "def glfd_trajectory():" in out
        assert server.connections == 0

        code = cli.main(["execute", str(script), "--robot", "127.0.0.1", "--port", str(server.port), "--confirm"])
        out = capsys.readouterr().out
        assert code == 0, out
    finally:
        server.close()
    assert server.received == script.read_bytes()
    assert f"sent {len(server.received)} bytes" in out and "received 9 bytes back" in out
    (tmp_path / "received.script").write_bytes(server.received)
    parsed, _ = read_urscript(tmp_path / "received.script")
    np.testing.assert_allclose(parsed.q, retimed.q, atol=1e-9)


def test_glfd_execute_refuses_programs_that_break_the_limits_or_are_not_programs(tmp_path, capsys):
    fast = servo_samples(_smooth_motion(duration=0.6), PERIOD)
    script = write_urscript(fast, tmp_path / "fast.script", ServoSettings(period=PERIOD))
    server = _LoopbackServer()
    try:
        code = cli.main(["execute", str(script), "--robot", "127.0.0.1", "--port", str(server.port), "--confirm"])
    finally:
        server.close()
    assert code == 3 and "not sent" in capsys.readouterr().out and server.connections == 0
    (tmp_path / "notes.txt").write_text("hello\n")
    assert cli.main(["execute", str(tmp_path / "notes.txt"), "--robot", "127.0.0.1"]) == 2
    assert "notes.txt line 1" in capsys.readouterr().err
    # nobody listens on a closed port: a clear error, exit code 2
    closed = socket.create_server(("127.0.0.1", 0))
    port = closed.getsockname()[1]
    closed.close()
    ok = write_urscript(
        servo_samples(_smooth_motion(duration=4.0), PERIOD), tmp_path / "ok.script", ServoSettings(PERIOD)
    )
    assert cli.main(["execute", str(ok), "--robot", "127.0.0.1", "--port", str(port), "--confirm"]) == 2
    assert f"127.0.0.1:{port}" in capsys.readouterr().err
