"""The Sawyer joint trajectory CSV: what `SawyerPoseSource` plays and kinaesthetic teaching records.

Header ``t,q0,q1,q2,q3,q4,q5,q6``, one row per sample: the time in seconds (strictly increasing) and the
Sawyer's seven joint angles in radians. Blank lines are ignored; anything else wrong is an error naming the
file and line.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from glfd_drake.atomic_files import write_text_atomically
from glfd_drake.errors import GlfdInputError
from glfd_drake.input_files import read_text_input
from glfd_drake.sawyer_model import SAWYER_NUM_JOINTS

__all__ = ["read_sawyer_trajectory_csv", "write_sawyer_trajectory_csv"]


def read_sawyer_trajectory_csv(path) -> tuple[np.ndarray, np.ndarray]:
    """Reads a Sawyer joint trajectory CSV with header ``t,q0,q1,q2,q3,q4,q5,q6`` (seconds, radians).

    Args:
        path: the CSV file.

    Returns:
        (t (N,), q (N, 7)), t strictly increasing.

    Raises:
        GlfdInputError: naming the file and line of a wrong header, a wrong number of fields, a value that is
            not a finite number, or a time that does not increase.
    """
    path = Path(path)
    expected = ["t"] + [f"q{j}" for j in range(SAWYER_NUM_JOINTS)]
    text = read_text_input(path, "Sawyer trajectory")
    rows = list(csv.reader(text.splitlines()))
    header_line = next((n for n, row in enumerate(rows) if any(f.strip() for f in row)), None)
    if header_line is None:
        raise GlfdInputError(f"{path}: empty file; expected header {','.join(expected)}")
    header = [f.strip() for f in rows[header_line]]
    if header != expected:
        raise GlfdInputError(
            f"{path}:{header_line + 1}: header is {','.join(header)!r}; expected {','.join(expected)!r}"
        )
    times, positions = [], []
    for n in range(header_line + 1, len(rows)):
        row = rows[n]
        if not any(f.strip() for f in row):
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
    if not times:
        raise GlfdInputError(f"{path}: no samples after the header")
    return np.asarray(times), np.asarray(positions).reshape(-1, SAWYER_NUM_JOINTS)


def write_sawyer_trajectory_csv(path, t, q) -> Path:
    """Writes a Sawyer joint trajectory CSV (header ``t,q0,...,q6``) atomically, readable by
    `read_sawyer_trajectory_csv` with the same values (17 significant digits).

    Args:
        path: destination file.
        t: (N,) strictly increasing times, s.
        q: (N, 7) joint angles, rad.

    Returns:
        The path written.
    """
    path = Path(path)
    t = np.asarray(t, dtype=float).reshape(-1)
    q = np.asarray(q, dtype=float).reshape(len(t), SAWYER_NUM_JOINTS)
    lines = ["t," + ",".join(f"q{j}" for j in range(SAWYER_NUM_JOINTS))]
    lines += [",".join(f"{v:.17g}" for v in row) for row in np.column_stack([t, q])]
    return write_text_atomically(path, "\n".join(lines) + "\n")
