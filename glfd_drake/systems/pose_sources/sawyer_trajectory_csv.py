"""The Sawyer joint trajectory CSV: what `SawyerPoseSource` plays and kinaesthetic teaching records.

Header ``t,q0,q1,q2,q3,q4,q5,q6``, one row per sample: the time in seconds (strictly increasing) and the
Sawyer's seven joint angles in radians. Blank lines and lines starting with ``#`` are ignored, except one
comment line before the header that records where the Sawyer's base stood (so that the joint angles mean
the same tool poses wherever the file is replayed)::

    # sawyer_base x,y,z,qw,qx,qy,qz: 0.45,-0.55,0.0,0.7071067811865475,0.0,0.0,0.7071067811865475

(the base's position in the world, m, and its orientation as a unit quaternion). `glfd validate` writes it;
`glfd guide --source sawyer:FILE` compares it with the scene's Sawyer base (see `SawyerPoseSource`).
Anything else wrong is an error naming the file and line.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from pathlib import Path

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform, RotationMatrix

from glfd_drake.atomic_files import write_text_atomically
from glfd_drake.errors import GlfdInputError
from glfd_drake.input_files import read_text_input
from glfd_drake.sawyer_model import SAWYER_NUM_JOINTS

__all__ = [
    "SawyerTrajectory",
    "read_sawyer_trajectory_file",
    "read_sawyer_trajectory_csv",
    "write_sawyer_trajectory_csv",
]

_BASE_PREFIX = "# sawyer_base x,y,z,qw,qx,qy,qz:"


@dataclasses.dataclass(frozen=True)
class SawyerTrajectory:
    """A Sawyer joint trajectory file's contents.

    Attributes:
        t: (N,) strictly increasing times, s.
        q: (N, 7) joint angles, rad.
        lines: (N,) the file line (1-based) of each sample, for messages.
        X_W_SawyerBase: the base pose the file records, or None when it records none.
    """

    t: np.ndarray
    q: np.ndarray
    lines: np.ndarray
    X_W_SawyerBase: RigidTransform | None


def _parse_base_pose(path, line_number: int, text: str) -> RigidTransform:
    given = text[len(_BASE_PREFIX) :].strip()
    fields = given.split(",")
    try:
        values = [float(field) for field in fields]
    except ValueError:
        values = []
    if len(values) != 7 or not all(math.isfinite(v) for v in values):
        raise GlfdInputError(
            f"{path}:{line_number}: sawyer_base needs 7 finite numbers x,y,z,qw,qx,qy,qz, got {given!r}"
        )
    quaternion = np.asarray(values[3:])
    norm = float(np.linalg.norm(quaternion))
    if abs(norm - 1.0) > 1e-6:
        raise GlfdInputError(f"{path}:{line_number}: sawyer_base quaternion has norm {norm:.6g}, not 1")
    return RigidTransform(RotationMatrix(Quaternion(quaternion / norm)), values[:3])


def read_sawyer_trajectory_file(path) -> SawyerTrajectory:
    """Reads a Sawyer joint trajectory CSV with its recorded base pose (see the module docstring).

    Raises:
        GlfdInputError: naming the file and line of a wrong header, a wrong number of fields, a value that is
            not a finite number, a time that does not increase, or a malformed ``# sawyer_base`` line.
    """
    path = Path(path)
    expected = ["t"] + [f"q{j}" for j in range(SAWYER_NUM_JOINTS)]
    text = read_text_input(path, "Sawyer trajectory", complete_lines=True)
    X_W_SawyerBase = None
    header_line = None
    times, positions, lines = [], [], []
    for n, row in enumerate(csv.reader(text.splitlines())):
        raw = ",".join(row).strip()
        if not raw:
            continue
        if raw.startswith("#"):
            if raw.startswith(_BASE_PREFIX):
                if header_line is not None or X_W_SawyerBase is not None:
                    raise GlfdInputError(f"{path}:{n + 1}: the sawyer_base line must come once, before the header")
                X_W_SawyerBase = _parse_base_pose(path, n + 1, raw)
            continue
        if header_line is None:
            header = [f.strip() for f in row]
            if header != expected:
                raise GlfdInputError(f"{path}:{n + 1}: header is {','.join(header)!r}; expected {','.join(expected)!r}")
            header_line = n
            continue
        if len(row) != len(expected):
            raise GlfdInputError(f"{path}:{n + 1}: {len(row)} fields; expected {len(expected)} ({','.join(expected)})")
        values = []
        for name, field in zip(expected, row):
            try:
                value = float(field)
            except ValueError:
                raise GlfdInputError(f"{path}:{n + 1}: {name} = {field.strip()!r} is not a number") from None
            if not math.isfinite(value):
                raise GlfdInputError(f"{path}:{n + 1}: {name} = {field.strip()!r} is not finite")
            values.append(value)
        if times and not values[0] > times[-1]:
            raise GlfdInputError(f"{path}:{n + 1}: t = {values[0]!r} does not increase (previous t = {times[-1]!r})")
        times.append(values[0])
        positions.append(values[1:])
        lines.append(n + 1)
    if header_line is None:
        raise GlfdInputError(f"{path}: empty file; expected header {','.join(expected)}")
    if not times:
        raise GlfdInputError(f"{path}: no samples after the header")
    return SawyerTrajectory(
        np.asarray(times), np.asarray(positions).reshape(-1, SAWYER_NUM_JOINTS), np.asarray(lines), X_W_SawyerBase
    )


def read_sawyer_trajectory_csv(path) -> tuple[np.ndarray, np.ndarray]:
    """Reads a Sawyer joint trajectory CSV with header ``t,q0,q1,q2,q3,q4,q5,q6`` (seconds, radians).

    Args:
        path: the CSV file.

    Returns:
        (t (N,), q (N, 7)), t strictly increasing (`read_sawyer_trajectory_file` also gives the base pose).

    Raises:
        GlfdInputError: as `read_sawyer_trajectory_file`.
    """
    trajectory = read_sawyer_trajectory_file(path)
    return trajectory.t, trajectory.q


def write_sawyer_trajectory_csv(path, t, q, X_W_SawyerBase=None) -> Path:
    """Writes a Sawyer joint trajectory CSV (header ``t,q0,...,q6``) atomically, readable by
    `read_sawyer_trajectory_file` with the same values (17 significant digits).

    Args:
        path: destination file.
        t: (N,) strictly increasing times, s.
        q: (N, 7) joint angles, rad.
        X_W_SawyerBase: the Sawyer's base pose when the joints were recorded (RigidTransform or (4,4)),
            written as the ``# sawyer_base`` line; None writes none.

    Returns:
        The path written.
    """
    path = Path(path)
    t = np.asarray(t, dtype=float).reshape(-1)
    q = np.asarray(q, dtype=float).reshape(len(t), SAWYER_NUM_JOINTS)
    lines = []
    if X_W_SawyerBase is not None:
        X = X_W_SawyerBase if isinstance(X_W_SawyerBase, RigidTransform) else RigidTransform(np.asarray(X_W_SawyerBase))
        quaternion = X.rotation().ToQuaternion()
        values = [*X.translation(), quaternion.w(), quaternion.x(), quaternion.y(), quaternion.z()]
        lines.append(_BASE_PREFIX + " " + ",".join(repr(float(v) + 0.0) for v in values))  # shortest exact text
    lines.append("t," + ",".join(f"q{j}" for j in range(SAWYER_NUM_JOINTS)))
    lines += [",".join(f"{v:.17g}" for v in row) for row in np.column_stack([t, q])]
    return write_text_atomically(path, "\n".join(lines) + "\n")
