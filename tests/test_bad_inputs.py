"""Bad input and faults through the real `glfd` CLI: every subcommand x every input class, plus signals.

The table (`bad_inputs_table.py`, generated, several hundred cases) runs every case through the CLI's entry
point `glfd_drake.cli.main` (in-process: the same code path as the console script, minus interpreter
start-up) and a representative subset as `python -m glfd_drake.cli` processes. Every case asserts: the exit
code (2 for bad input, 0 for input that is merely unusual), a message naming the file, option or value, no
traceback on stderr, no output created or changed on failure (and no temporary file left), and the inputs
never modified. The signal and fault tests below run `glfd` processes: Ctrl-C, SIGTERM and SIGHUP exit
128 + N after saving the recording (guide) or the finished chunks (map), a UDP stream recovers from a
1e300 timestamp and a tracker clock reset, a Dask address that is not a working cluster times out with a
message, outputs follow the umask.

The cases that load a map's scene, run a command for real or start a process are marked `slow`.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from bad_inputs_table import REPOSITORY, all_cases, make_input_files, prepare_output_directory, resolve, snapshot

from glfd_drake import cli

CASES = all_cases()
IN_PROCESS = [case for case in CASES if not case.subprocess and not case.heavy]
HEAVY_IN_PROCESS = [case for case in CASES if not case.subprocess and case.heavy]
SUBPROCESS = [case for case in CASES if case.subprocess]
ENVIRONMENT = dict(os.environ, PYTHONPATH=str(REPOSITORY), PYTHONUNBUFFERED="1")
GLFD = [sys.executable, "-m", "glfd_drake.cli"]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    return make_input_files(tmp_path_factory.mktemp("bad_inputs"))


def test_the_table_covers_every_subcommand_and_hundreds_of_cases():
    commands = {action for action in cli.make_parser()._subparsers._group_actions[0].choices}
    covered = {case.name.split("-")[0] for case in CASES}
    assert commands <= covered, commands - covered
    assert len(CASES) >= 400
    assert len({case.name for case in CASES}) == len(CASES)


def _run_in_process(argv, capsys):
    """(exit code, stdout, stderr) of `glfd argv` run by `cli.main`; a RuntimeWarning (an overflow or a NaN
    that no check caught) fails the case like a traceback."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RuntimeWarning)
        try:
            code = cli.main(argv)
        except SystemExit as exit:  # argparse's own errors (exit 2) and --help
            code = exit.code
    captured = capsys.readouterr()
    numeric = [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)]
    assert not numeric, f"glfd {' '.join(argv)}: {numeric}"
    return code, captured.out, captured.err


def _run_process(argv, timeout=300, **options):
    result = subprocess.run(
        GLFD + list(argv), capture_output=True, text=True, timeout=timeout, env=ENVIRONMENT, **options
    )
    return result.returncode, result.stdout, result.stderr


def _check_created(path: Path):
    """An output an accepted case wrote reads back with its own reader."""
    from glfd_drake.cdmp import CartesianDmp
    from glfd_drake.demo import Demonstration
    from glfd_drake.gha.region import GhaMap
    from glfd_drake.reproduction.joint_trajectory import JointTrajectory
    from glfd_drake.robot_programs import read_urscript

    readers = {
        "rec.csv": Demonstration.load,
        "model.npz": CartesianDmp.load,
        "joints.csv": JointTrajectory.from_csv,
        "j.csv": JointTrajectory.from_csv,
        "map.npz": lambda p: GhaMap.load(p, check_scenario=False),
        "p.script": read_urscript,
    }
    return readers[path.name](path)


def _run_case(case, files, tmp_path, capsys, in_process: bool):
    out = tmp_path / "out"
    prepare_output_directory(out)
    argv = [resolve(argument, files, out) for argument in case.argv]
    inputs_before = snapshot(files["good"], files["bad"])
    outputs_before = snapshot(out)
    code, stdout, stderr = _run_in_process(argv, capsys) if in_process else _run_process(argv)
    context = f"glfd {' '.join(argv)}\n--- stdout\n{stdout[-3000:]}\n--- stderr\n{stderr[-3000:]}"
    assert "Traceback" not in stderr and "RuntimeWarning" not in stderr, context
    assert code == case.code, context
    for word in case.words:
        assert resolve(word, files, out) in (stderr if case.code == 2 else stdout + stderr), context
    assert snapshot(files["good"], files["bad"]) == inputs_before, "an input was modified\n" + context
    if case.code != 0:
        assert snapshot(out) == outputs_before, "an output was created or changed\n" + context
    for created in case.creates:
        _check_created(Path(resolve(created, files, out)))
    if "epoch_timestamps" in case.name and case.name.startswith("guide"):  # played at once, times kept
        recorded = _check_created(out / "rec.csv")
        assert recorded.t[0] >= 1.7e9 and recorded.duration == pytest.approx(2.0, abs=0.02)


@pytest.mark.parametrize("case", IN_PROCESS, ids=[case.name for case in IN_PROCESS])
def test_bad_input(case, files, tmp_path, capsys):
    _run_case(case, files, tmp_path, capsys, in_process=True)


@pytest.mark.slow
@pytest.mark.parametrize("case", HEAVY_IN_PROCESS, ids=[case.name for case in HEAVY_IN_PROCESS])
def test_bad_input_that_loads_the_scene(case, files, tmp_path, capsys):
    _run_case(case, files, tmp_path, capsys, in_process=True)


@pytest.mark.slow
@pytest.mark.parametrize("case", SUBPROCESS, ids=[case.name for case in SUBPROCESS])
def test_bad_input_in_a_glfd_process(case, files, tmp_path, capsys):
    _run_case(case, files, tmp_path, capsys, in_process=False)


# ---------------------------------------------------------------------------------------------------------
# Signals: what a session or a build keeps, and the exit code


class _GlfdProcess:
    """A `glfd` process whose output lines are collected by threads (so a test can wait for one)."""

    def __init__(self, argv, cwd=None, new_session=False):
        self.process = subprocess.Popen(
            GLFD + [str(a) for a in argv],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=ENVIRONMENT,
            cwd=cwd,
            start_new_session=new_session,
        )
        self.stdout, self.stderr = [], []
        self._threads = [
            threading.Thread(target=self._collect, args=(self.process.stdout, self.stdout), daemon=True),
            threading.Thread(target=self._collect, args=(self.process.stderr, self.stderr), daemon=True),
        ]
        for thread in self._threads:
            thread.start()

    @staticmethod
    def _collect(stream, lines):
        for line in stream:
            lines.append(line)

    def wait_for(self, text, timeout=120.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for line in list(self.stdout):
                if text in line:
                    return line
            if self.process.poll() is not None:
                break
            time.sleep(0.05)
        raise AssertionError(f"{text!r} never printed\n{self.output()}")

    def wait_until_handling(self, number=signal.SIGTERM, timeout=120.0):
        """Waits until the process catches the signal (its handler is installed: /proc/PID/status SigCgt),
        so that a loaded machine's slow interpreter start-up cannot turn a test's signal into a plain kill."""
        status = Path(f"/proc/{self.process.pid}/status")
        deadline = time.monotonic() + timeout
        while status.exists() and time.monotonic() < deadline and self.process.poll() is None:
            caught = next((line for line in status.read_text().splitlines() if line.startswith("SigCgt:")), None)
            if caught is not None and int(caught.split()[1], 16) >> (int(number) - 1) & 1:
                return
            time.sleep(0.02)
        if not status.exists():  # not Linux: give the interpreter time
            time.sleep(5.0)

    def finish(self, timeout=120.0):
        code = self.process.wait(timeout=timeout)
        for thread in self._threads:
            thread.join(timeout=10)
        return code

    def output(self):
        return "".join(self.stdout) + "\n--- stderr\n" + "".join(self.stderr)


SIGNALS = [signal.SIGINT, signal.SIGTERM, signal.SIGHUP]


@pytest.mark.slow
@pytest.mark.parametrize(
    "number, extra",
    [(number, []) for number in SIGNALS] + [(signal.SIGTERM, ["--reproduce"])],
    ids=[s.name for s in SIGNALS] + ["SIGTERM-reproduce"],
)
def test_a_signal_during_a_guided_replay_saves_the_recording_and_the_page(number, extra, files, tmp_path):
    from glfd_drake.demo import Demonstration

    good = files["good"]
    record, page = tmp_path / "rec.csv", tmp_path / "page.html"
    argv = ["guide", good / "map.npz", "--source", f"replay:{good / 'long_demo.csv'}", "--record", record]
    process = _GlfdProcess(argv + ["--html", page] + extra)
    process.wait_for("Meshcat:")
    time.sleep(2.0)
    process.process.send_signal(number)
    code = process.finish()
    assert code == 128 + number, process.output()
    assert "Traceback" not in process.output()
    recorded = Demonstration.load(record)
    assert recorded.num_samples >= 20 and 0.0 <= recorded.t[0] and recorded.t[-1] < 30.0
    assert page.stat().st_size > 1000 and f"wrote {record}" in process.output()
    assert f"interrupted by {number.name}" in process.output()


def _udp_address(process):
    line = process.wait_for("listening for tracker datagrams on")
    host, port = line.rsplit(" ", 1)[1].strip().rsplit(":", 1)
    return host, int(port)


@pytest.mark.slow
@pytest.mark.parametrize("number, code", [(signal.SIGINT, 0), (signal.SIGTERM, 143)], ids=["SIGINT", "SIGTERM"])
def test_a_udp_session_recovers_from_a_bad_timestamp_and_a_clock_reset_and_keeps_its_recording(
    number, code, files, tmp_path
):
    """Ctrl-C is the documented end of a live session (exit 0); SIGTERM is passed on (143). Both save."""
    from glfd_drake.demo import Demonstration
    from glfd_drake.systems.pose_sources import encode_udp_ascii

    record = tmp_path / "rec.csv"
    process = _GlfdProcess(["guide", files["good"] / "map.npz", "--source", "udp:0", "--record", record])
    address = _udp_address(process)
    process.wait_for("running until Ctrl-C")
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    p, q = [0.5, 0.0, 0.3], [0.0, 1.0, 0.0, 0.0]
    try:

        def stream(times):
            for t in times:
                sender.sendto(encode_udp_ascii(t, p, q), address)
                time.sleep(0.01)

        stream(100.0 + 0.01 * np.arange(30))
        sender.sendto(encode_udp_ascii(1e300, p, q), address)  # malformed
        stream(100.3 + 0.01 * np.arange(30))
        stream(5.0 + 0.01 * np.arange(60))  # the tracker's clock restarts at 5 s
        time.sleep(0.5)
    finally:
        sender.close()
    process.process.send_signal(number)
    assert process.finish() == code, process.output()
    output = process.output()
    assert "Traceback" not in output
    counters = next(line for line in process.stdout if line.startswith("udp datagrams:"))
    assert "1 malformed" in counters and "1 clock resets" in counters, counters
    recorded = Demonstration.load(record)
    assert recorded.num_samples >= 60 and np.all(np.diff(recorded.t) > 0)
    assert recorded.t[-1] > 100.6  # the samples after the reset continue the clock instead of being lost


@pytest.mark.slow
def test_a_session_shorter_than_a_demonstration_still_writes_the_recording_and_the_page(files, tmp_path, capsys):
    from glfd_drake.input_files import read_text_input

    record, page = tmp_path / "rec.csv", tmp_path / "page.html"
    good = files["good"]
    argv = ["guide", str(good / "map.npz"), "--source", f"replay:{good / 'demo.csv'}", "--realtime", "0"]
    code, stdout, stderr = _run_in_process(
        argv + ["--duration", "0.03", "--record", str(record), "--html", str(page)], capsys
    )
    assert code == 0, stderr
    lines = read_text_input(record, "recording").splitlines()
    assert lines[0] == "t,x,y,z,qw,qx,qy,qz" and 2 <= len(lines) - 1 < 5
    assert "fewer than the 5 samples" in stdout and page.stat().st_size > 1000


def _chunk_files(directory: Path):
    return sorted(directory.glob("*/*.npz")) if directory.exists() else []


@pytest.mark.slow
@pytest.mark.parametrize("number", SIGNALS, ids=[s.name for s in SIGNALS])
def test_an_interrupted_map_build_says_what_it_kept_and_resumes(number, files, tmp_path):
    resume, output = tmp_path / "chunks", tmp_path / "map.npz"
    argv = ["map", files["good"] / "scene.yaml", "-o", output, "--resume", resume, "--quiet"]
    argv += ["--chunk-poses", "16", "--chunk-edges", "32"]
    process = _GlfdProcess(argv)
    deadline = time.monotonic() + 120
    while len(_chunk_files(resume)) < 3 and process.process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    process.process.send_signal(number)
    assert process.finish() == 128 + number, process.output()
    assert "Traceback" not in process.output() and not output.exists()
    kept = len(_chunk_files(resume))
    assert f"{kept} finished chunk file(s) are kept in {resume}" in process.output()
    if number == signal.SIGINT:
        code, stdout, stderr = _run_process(argv)
        assert code == 0 and output.exists(), stderr
        assert "resumed" in stdout


def test_a_signal_while_the_parser_is_built_exits_143_without_a_traceback(monkeypatch, capsys):
    """The race CI met: SIGTERM after `glfd` handles signals but before argparse has finished building the
    parser (argparse asks for the terminal size there) is reported, not raised."""
    build = cli.make_parser

    def make_parser_then_receive_sigterm():
        os.kill(os.getpid(), signal.SIGTERM)  # delivered to the main thread at once
        return build()

    monkeypatch.setattr(cli, "make_parser", make_parser_then_receive_sigterm)
    before = signal.getsignal(signal.SIGTERM)
    assert cli.main(["inspect", "no-such-map.npz"]) == 143
    stderr = capsys.readouterr().err
    assert "interrupted by SIGTERM before the command started; nothing was kept" in stderr
    assert signal.getsignal(signal.SIGTERM) == before  # the previous handler is back


@pytest.mark.slow
@pytest.mark.parametrize("delay", [0.0, 0.15, 0.3, 0.5, 0.8, 1.2])
def test_a_signal_while_the_command_is_still_importing_exits_cleanly(delay, files, tmp_path):
    """From the moment `glfd` handles signals, through the imports of pydrake and the scene, to the build:
    a signal held during an import is raised when it has finished (no broken pydrake, no traceback)."""
    output = tmp_path / "map.npz"
    process = _GlfdProcess(["map", files["good"] / "scene.yaml", "-o", output, "--quiet"])
    process.wait_until_handling(signal.SIGTERM)
    time.sleep(delay)
    process.process.send_signal(signal.SIGTERM)
    assert process.finish() == 143, process.output()
    assert "Traceback" not in process.output() and "Could not initialize" not in process.output()
    assert "nothing was kept" in process.output() and not output.exists()


@pytest.mark.slow
def test_ctrl_c_to_a_map_build_with_worker_processes_leaves_no_traceback(files, tmp_path):
    resume, output = tmp_path / "chunks", tmp_path / "map.npz"
    argv = ["map", files["good"] / "scene.yaml", "-o", output, "--resume", resume, "--quiet", "--workers", "2"]
    process = _GlfdProcess(argv + ["--chunk-poses", "16", "--chunk-edges", "32"], new_session=True)
    deadline = time.monotonic() + 180
    while len(_chunk_files(resume)) < 3 and process.process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    os.killpg(process.process.pid, signal.SIGINT)  # what a terminal does: the whole process group
    assert process.finish() == 130, process.output()
    assert "Traceback" not in process.output() and not output.exists()
    assert "are kept in" in process.output()


@pytest.mark.slow
def test_an_interrupted_build_without_resume_says_nothing_was_kept(files, tmp_path):
    output = tmp_path / "map.npz"
    process = _GlfdProcess(["map", files["good"] / "scene.yaml", "-o", output])
    process.wait_until_handling(signal.SIGINT)
    time.sleep(1.0)  # pydrake and the scene: the build is under way
    process.process.send_signal(signal.SIGINT)
    code = process.finish()
    assert code == 130 and "nothing was kept" in process.output(), process.output()
    assert "Traceback" not in process.output() and not output.exists()


@pytest.mark.slow
@pytest.mark.parametrize(
    "argv, unwritten",
    [
        (["study", "--map", "{good}/map.npz", "--out", "{out}/study", "--participants", "6"], "{out}/study/study.json"),
        (
            ["reproduce", "{good}/map.npz", "{good}/long_demo.csv", "--fit", "--dt", "0.002", "--method", "optimal"]
            + ["-o", "{out}/j.csv", "--report", "{out}/r.json"],
            "{out}/j.csv",
        ),
    ],
    ids=["study", "reproduce"],
)
def test_sigterm_during_a_long_command_exits_143_without_a_traceback_or_a_half_written_output(
    argv, unwritten, files, tmp_path
):
    """Both run for well over 10 s (study: 6 participants; reproduce: 15,001 ladder-graph samples)."""
    argv = [resolve(argument, files, tmp_path) for argument in argv]
    process = _GlfdProcess(argv)
    process.wait_until_handling(signal.SIGTERM)
    time.sleep(2.0)
    assert process.process.poll() is None, process.output()
    process.process.send_signal(signal.SIGTERM)
    code = process.finish()
    assert code == 143, process.output()
    assert "Traceback" not in process.output() and "interrupted by SIGTERM" in process.output()
    assert not any(path.name.startswith(".") for path in tmp_path.rglob("*")), "a temporary file was left"
    assert not Path(resolve(unwritten, files, tmp_path)).exists()


@pytest.mark.slow
def test_reproduce_writes_only_the_reached_samples_and_nothing_when_none_was_reached(files, tmp_path, capsys):
    from glfd_drake.demo import Demonstration
    from glfd_drake.reproduction.joint_trajectory import JointTrajectory

    demo = Demonstration.load(files["good"] / "demo.csv")
    far = Demonstration(demo.t, demo.p + [3.0, 0.0, 0.0], demo.q)  # 3 m away: beyond the UR5's reach
    half = Demonstration(demo.t, np.where((demo.t > 1.0)[:, None], far.p, demo.p), demo.q)
    far.to_csv(tmp_path / "far.csv")
    half.to_csv(tmp_path / "half.csv")
    argv = ["reproduce", str(files["good"] / "map.npz")]
    code, stdout, _ = _run_in_process(argv + [str(tmp_path / "far.csv"), "-o", str(tmp_path / "far_q.csv")], capsys)
    assert code == 3 and "no sample of the motion is reachable" in stdout and not (tmp_path / "far_q.csv").exists()
    code, stdout, _ = _run_in_process(argv + [str(tmp_path / "half.csv"), "-o", str(tmp_path / "half_q.csv")], capsys)
    reached = JointTrajectory.from_csv(tmp_path / "half_q.csv")
    assert code == 3 and "unreachable ones are left out" in stdout
    np.testing.assert_array_equal(reached.t, demo.t[demo.t <= 1.0])


def test_execute_to_a_controller_that_does_not_answer_exits_2_naming_the_address(files, capsys):
    probe = socket.socket()
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()  # nothing listens there now: the connection is refused
    argv = ["execute", str(files["good"] / "program.script"), "--robot", "127.0.0.1", "--port", str(port)]
    code, _, stderr = _run_in_process(argv + ["--confirm"], capsys)
    assert code == 2 and f"127.0.0.1:{port}" in stderr and "Traceback" not in stderr, stderr


# ---------------------------------------------------------------------------------------------------------
# Dask: an address that is not a working cluster


@pytest.mark.slow
def test_a_listener_that_is_not_a_dask_scheduler_times_out_with_a_message(files, tmp_path, capsys):
    listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    listener.bind(("127.0.0.1", 0))
    listener.listen()
    stop = threading.Event()

    def answer_like_a_web_server():
        listener.settimeout(0.2)
        while not stop.is_set():
            try:
                connection, _ = listener.accept()
            except OSError:
                continue
            connection.sendall(b"HTTP/1.1 200 OK\r\nContent-Length: 1000000000000\r\n\r\n" + b"\xff" * 64)

    thread = threading.Thread(target=answer_like_a_web_server, daemon=True)
    thread.start()
    address = f"tcp://127.0.0.1:{listener.getsockname()[1]}"
    try:
        argv = ["map", str(files["good"] / "scene.yaml"), "-o", str(tmp_path / "m.npz"), "--quiet"]
        started = time.monotonic()
        code, _, stderr = _run_in_process(argv + ["--scheduler", address, "--scheduler-timeout", "2"], capsys)
    finally:
        stop.set()
        listener.close()
    assert code == 2 and address in stderr and "Traceback" not in stderr, stderr
    assert time.monotonic() - started < 30 and not (tmp_path / "m.npz").exists()


@pytest.mark.slow
def test_a_scheduler_without_workers_times_out_with_a_message(files, tmp_path):
    probe = socket.socket()
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()
    scheduler = subprocess.Popen(
        [sys.executable, "-m", "distributed.cli.dask_scheduler", "--port", str(port), "--no-dashboard"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=ENVIRONMENT,
    )
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:  # until the scheduler listens
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                time.sleep(0.2)
        argv = ["map", files["good"] / "scene.yaml", "-o", tmp_path / "m.npz", "--quiet", "--scheduler"]
        code, _, stderr = _run_process(argv + [f"tcp://127.0.0.1:{port}", "--scheduler-timeout", "4"])
    finally:
        scheduler.terminate()
        scheduler.wait(timeout=30)
    assert code == 2 and "no Dask worker joined within 4 s" in stderr, stderr
    assert "dask worker tcp://127.0.0.1" in stderr and not (tmp_path / "m.npz").exists()


# ---------------------------------------------------------------------------------------------------------
# Files written: permissions


@pytest.mark.slow
def test_outputs_follow_the_umask_and_keep_the_mode_of_a_replaced_file(files, tmp_path):
    fresh, shared = tmp_path / "fresh.npz", tmp_path / "shared.npz"
    shared.write_bytes(b"old")
    shared.chmod(0o644)
    for output in (fresh, shared):
        result = subprocess.run(
            GLFD + ["learn", str(files["good"] / "demo.csv"), "-o", str(output)],
            env=ENVIRONMENT,
            capture_output=True,
            text=True,
            preexec_fn=lambda: os.umask(0o027),
            timeout=120,
        )
        assert result.returncode == 0, result.stderr
    assert fresh.stat().st_mode & 0o777 == 0o640
    assert shared.stat().st_mode & 0o777 == 0o644
