"""The URScript program of a joint trajectory: `movej` to the first configuration, then `servoj` every period.

What the UR controller expects (UR Script Manual, CB3 3.x and e-Series 5.x):

* joint positions in radians, in the controller's order base, shoulder, elbow, wrist 1, wrist 2, wrist 3 --
  the order and the Denavit-Hartenberg zero of `glfd_drake.kinematics.ur` and of the trajectory CSV;
* ``movej(q, a, v)`` moves from wherever the arm is to q in joint space (here with URScript's defaults
  a = 1.4 rad/s^2, v = 1.05 rad/s): the one move of the program that retiming did not plan, so clear
  the way to the first configuration before running it;
* ``servoj(q, t, lookahead_time, gain)`` blocks for t seconds while servoing towards q: one target per
  controller period (t = 0.008 s on a CB3 UR5, 0.002 s on the e-Series). ``lookahead_time`` (0.03-0.2 s)
  smooths the target stream by looking that far ahead, and ``gain`` (100-2000) is the proportional
  gain of the position servo; we use URScript's defaults 0.1 s and 300 because the stream is already
  smooth and within the joint limits. The controller lags the stream by about the lookahead time, so the
  last target is servoed for that long again before ``stopj``.

The program is one ``def ...: ... end`` block, which is what the controller's secondary interface runs
when it receives it (`secondary_interface`). Numbers are written with 9 decimals (1e-9 rad).
`read_urscript` parses the programs written here back to the trajectory (it is not a URScript parser).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from glfd_drake import __version__
from glfd_drake.atomic_files import write_text_atomically
from glfd_drake.errors import GlfdInputError
from glfd_drake.input_files import read_text_input
from glfd_drake.reproduction.joint_trajectory import JointTrajectory
from glfd_drake.robot_programs.servo_samples import is_sampled_at
from glfd_drake.size_limits import MAX_ABS_JOINT_ANGLE

#: URScript's movej defaults (joint acceleration rad/s^2, joint speed rad/s).
MOVEJ_DEFAULT_ACCELERATION = 1.4
MOVEJ_DEFAULT_SPEED = 1.05
#: URScript's servoj defaults and documented ranges.
SERVOJ_DEFAULT_LOOKAHEAD = 0.1
SERVOJ_DEFAULT_GAIN = 300.0
SERVOJ_LOOKAHEAD_RANGE = (0.03, 0.2)
SERVOJ_GAIN_RANGE = (100.0, 2000.0)
_DIGITS = 9


@dataclass(frozen=True)
class ServoSettings:
    """How the program servos the trajectory.

    Attributes:
        period: servoj's t: the controller's period (s), the spacing of the trajectory's samples.
        lookahead_time: servoj's lookahead time (s), in [0.03, 0.2].
        gain: servoj's proportional gain, in [100, 2000].
        movej_acceleration, movej_speed: of the movej to the first configuration (rad/s^2, rad/s).
    """

    period: float
    lookahead_time: float = SERVOJ_DEFAULT_LOOKAHEAD
    gain: float = SERVOJ_DEFAULT_GAIN
    movej_acceleration: float = MOVEJ_DEFAULT_ACCELERATION
    movej_speed: float = MOVEJ_DEFAULT_SPEED

    def __post_init__(self):
        if not (math.isfinite(self.period) and self.period > 0.0):
            raise GlfdInputError(f"servoj period must be positive, got {self.period}")
        low, high = SERVOJ_LOOKAHEAD_RANGE
        if not low <= self.lookahead_time <= high:
            raise GlfdInputError(f"servoj lookahead_time must be in [{low}, {high}] s, got {self.lookahead_time}")
        low, high = SERVOJ_GAIN_RANGE
        if not low <= self.gain <= high:
            raise GlfdInputError(f"servoj gain must be in [{low:g}, {high:g}], got {self.gain}")
        for name in ("movej_acceleration", "movej_speed"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise GlfdInputError(f"{name} must be positive, got {value}")

    @property
    def hold_steps(self) -> int:
        """Periods the last target is servoed again so the arm settles (the lookahead time)."""
        return int(math.ceil(self.lookahead_time / self.period - 1e-9))

    def _servoj_arguments(self) -> str:
        return f"t={_number(self.period)}, lookahead_time={_number(self.lookahead_time)}, gain={_number(self.gain)}"


def _number(value: float) -> str:
    text = f"{value:.{_DIGITS}f}".rstrip("0")
    return text + "0" if text.endswith(".") else text


def _vector(q) -> str:
    return "[" + ", ".join(f"{value:.{_DIGITS}f}" for value in q) + "]"


def urscript_text(joints: JointTrajectory, settings: ServoSettings, program_name: str = "glfd_trajectory") -> str:
    """The URScript program of `joints`, whose samples must be `settings.period` apart.

    Raises:
        GlfdInputError: samples not `period` apart (resample with `servo_samples` first), non-finite
            positions, or a program name that is not a URScript identifier.
    """
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", program_name):
        raise GlfdInputError(f"program name {program_name!r} is not a URScript identifier")
    if not np.all(np.isfinite(joints.q)):
        raise GlfdInputError("the joint trajectory has non-finite positions")
    if not is_sampled_at(joints, settings.period):
        raise GlfdInputError(f"the samples are not {settings.period} s apart (the servo period); resample them first")
    servo = settings._servoj_arguments()
    lines = [
        f"def {program_name}():",
        f"  # glfd_drake {__version__}: {len(joints)} configurations, servoj every {_number(settings.period)} s, "
        f"{joints.duration:.3f} s",
        "  # joints in rad, in the controller's order: base, shoulder, elbow, wrist 1, wrist 2, wrist 3",
        f"  # servoj lookahead_time {_number(settings.lookahead_time)} s, gain {_number(settings.gain)}; "
        f"movej a={_number(settings.movej_acceleration)} rad/s^2, v={_number(settings.movej_speed)} rad/s",
        f'  textmsg("{program_name}: movej to the first configuration")',
        f"  movej({_vector(joints.q[0])}, a={_number(settings.movej_acceleration)}, v={_number(settings.movej_speed)})",
        f'  textmsg("{program_name}: servoj, {len(joints) - 1} targets")',
    ]
    lines += [f"  servoj({_vector(q)}, {servo})" for q in joints.q[1:]]
    lines += [
        "  glfd_hold = 0",
        f"  while glfd_hold < {settings.hold_steps}:",
        f"    servoj({_vector(joints.q[-1])}, {servo})",
        "    glfd_hold = glfd_hold + 1",
        "  end",
        f"  stopj({_number(settings.movej_acceleration)})",
        f'  textmsg("{program_name}: done")',
        "end",
    ]
    return "\n".join(lines) + "\n"


def write_urscript(joints: JointTrajectory, path, settings: ServoSettings, program_name: str = "glfd_trajectory"):
    """Writes `urscript_text` atomically; returns the path."""
    return write_text_atomically(path, urscript_text(joints, settings, program_name))


_FLOAT = r"[-+]?\d+(?:\.\d*)?"
_MOVEJ = re.compile(r"^  movej\(\[([^\]]*)\], a=(" + _FLOAT + r"), v=(" + _FLOAT + r")\)\s*$")
_SERVOJ = re.compile(
    r"^  servoj\(\[([^\]]*)\], t=(" + _FLOAT + r"), lookahead_time=(" + _FLOAT + r"), gain=(" + _FLOAT + r")\)\s*$"
)


def _parse_vector(text: str, where: str) -> np.ndarray:
    try:
        values = [float(cell) for cell in text.split(",")]
    except ValueError:
        raise GlfdInputError(f"{where}: joint positions {text!r} are not numbers") from None
    if len(values) != 6 or not all(math.isfinite(value) and abs(value) <= MAX_ABS_JOINT_ANGLE for value in values):
        raise GlfdInputError(
            f"{where}: expected 6 finite joint positions within {MAX_ABS_JOINT_ANGLE:g} rad, got {text!r}"
        )
    return np.asarray(values)


def read_urscript(path) -> tuple[JointTrajectory, ServoSettings]:
    """Reads a program written by `write_urscript` back to its trajectory and servo settings.

    The first configuration is the movej target (t = 0), then one sample per top-level servoj, `period`
    apart; the hold loop at the end is not part of the trajectory.

    Raises:
        GlfdInputError: naming the file and line, for a file that is not such a program.
    """
    path = Path(path)
    lines = read_text_input(path, "URScript program").splitlines()
    code = [(number, line) for number, line in enumerate(lines, start=1) if line.strip()]
    if not code or not re.fullmatch(r"def [A-Za-z_][A-Za-z0-9_]*\(\):", code[0][1].strip()):
        raise GlfdInputError(f"{path} line {code[0][0] if code else 1}: expected 'def NAME():' (a URScript program)")
    if code[-1][1].strip() != "end" or code[-1][1].startswith(" "):
        raise GlfdInputError(f"{path} line {code[-1][0]}: the program must close with 'end'")
    first = None
    movej = None
    targets = []
    servo = None
    for number, line in code:
        where = f"{path} line {number}"
        match = _MOVEJ.match(line)
        if match:
            if first is not None:
                raise GlfdInputError(f"{where}: a second movej (expected one, to the first configuration)")
            first = _parse_vector(match.group(1), where)
            movej = (float(match.group(2)), float(match.group(3)))
            continue
        match = _SERVOJ.match(line)
        if match is None and re.search(r"\b(servoj|movej)\(", line):
            # Every motion command is sent to the robot: one the reader does not understand (the hold loop's
            # servoj is parsed at its own indentation) would go out unchecked.
            nested = _SERVOJ.match("  " + line.strip()) if line.startswith("    ") else None
            if nested is None:
                raise GlfdInputError(f"{where}: a motion command this reader does not understand: {line.strip()!r}")
            _parse_vector(nested.group(1), where)
            continue
        if match:
            if first is None:
                raise GlfdInputError(f"{where}: servoj before the movej to the first configuration")
            arguments = tuple(float(match.group(k)) for k in (2, 3, 4))
            if servo is not None and arguments != servo:
                raise GlfdInputError(f"{where}: servoj t/lookahead_time/gain {arguments} differ from {servo}")
            servo = arguments
            targets.append(_parse_vector(match.group(1), where))
    if first is None:
        raise GlfdInputError(f"{path}: no movej to a first configuration")
    if servo is None:
        raise GlfdInputError(f"{path}: no servoj targets")
    settings = ServoSettings(
        period=servo[0], lookahead_time=servo[1], gain=servo[2], movej_acceleration=movej[0], movej_speed=movej[1]
    )
    q = np.vstack([first] + targets)
    return JointTrajectory(np.arange(len(q)) * settings.period, q), settings
