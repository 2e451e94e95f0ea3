"""The joint trajectory every reproduction method returns, and its `t,q0,...,q5` CSV (DESIGN.md).

Its own module because it is the hand-off to the rest of the package (playback diagrams, the CLI's
`-o joints.csv`) and owns one file format.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from glfd_drake.atomic_files import write_text_atomically
from glfd_drake.errors import GlfdInputError
from glfd_drake.input_files import read_text_input
from glfd_drake.size_limits import MAX_ABS_JOINT_ANGLE, MAX_ABS_TIME


@dataclass
class JointTrajectory:
    """Joint configurations of the UR5 over time.

    Attributes:
        t: (N,) sample times in seconds, strictly increasing.
        q: (N, 6) joint positions in radians (2pi equivalents kept as chosen: they are not wrapped).
    """

    t: np.ndarray
    q: np.ndarray

    CSV_HEADER = "t,q0,q1,q2,q3,q4,q5"

    def __post_init__(self):
        self.t = np.asarray(self.t, dtype=float).reshape(-1)
        self.q = np.asarray(self.q, dtype=float)
        if self.q.ndim != 2 or self.q.shape[1] != 6:
            raise ValueError(f"JointTrajectory.q must be (N, 6), got {self.q.shape}")
        if self.q.shape[0] != self.t.shape[0]:
            raise ValueError(f"JointTrajectory has {self.t.shape[0]} times but {self.q.shape[0]} configurations")

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def duration(self) -> float:
        """Time from the first to the last sample, seconds."""
        return float(self.t[-1] - self.t[0]) if len(self) else 0.0

    def to_csv(self, path) -> None:
        """Writes the `t,q0,...,q5` CSV of DESIGN.md atomically; values read back bit for bit."""
        rows = np.column_stack([self.t, self.q])
        lines = [self.CSV_HEADER]
        lines += [",".join(repr(value) for value in row) for row in rows.tolist()]  # shortest exact
        write_text_atomically(path, "\n".join(lines) + "\n")

    @classmethod
    def from_csv(cls, path) -> JointTrajectory:
        """Reads a `t,q0,...,q5` CSV (blank lines and `#` comment lines after the header are skipped).

        Raises:
            GlfdInputError: naming the file and line for a missing file, a wrong header, a wrong number
                of cells, a non-numeric or non-finite cell, or times that do not increase.
        """
        path = Path(path)
        text = read_text_input(path, "joint trajectory", complete_lines=True)
        lines = text.splitlines()
        if not lines:
            raise GlfdInputError(f"{path}: empty file, expected header '{cls.CSV_HEADER}'")
        header = [cell.strip() for cell in lines[0].split(",")]
        if header != cls.CSV_HEADER.split(","):
            raise GlfdInputError(f"{path} line 1: header {','.join(header)!r}, expected '{cls.CSV_HEADER}'")
        rows = []
        for line_number, line in enumerate(lines[1:], start=2):
            if not line.strip() or line.lstrip().startswith("#"):
                continue
            cells = line.split(",")
            if len(cells) != 7:
                raise GlfdInputError(f"{path} line {line_number}: {len(cells)} cells, expected 7")
            try:
                values = [float(cell) for cell in cells]
            except ValueError:
                raise GlfdInputError(f"{path} line {line_number}: non-numeric cell in {line!r}") from None
            if not all(math.isfinite(value) for value in values):
                raise GlfdInputError(f"{path} line {line_number}: NaN or infinite value")
            if abs(values[0]) > MAX_ABS_TIME or max(abs(value) for value in values[1:]) > MAX_ABS_JOINT_ANGLE:
                raise GlfdInputError(
                    f"{path} line {line_number}: beyond the plausible range (|t| <= {MAX_ABS_TIME:g} s, "
                    f"|q| <= {MAX_ABS_JOINT_ANGLE:g} rad)"
                )
            if rows and values[0] <= rows[-1][0]:
                raise GlfdInputError(
                    f"{path} line {line_number}: time {values[0]} does not increase (previous {rows[-1][0]})"
                )
            rows.append(values)
        if not rows:
            raise GlfdInputError(f"{path}: no samples after the header")
        data = np.asarray(rows)
        return cls(t=data[:, 0], q=data[:, 1:])
