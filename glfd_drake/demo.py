"""Demonstration: a timed sequence of tool poses (t, p, q), validated, with CSV/NPZ reading and writing.

The file formats are those of DESIGN.md, which users keep:

* CSV with header ``t,x,y,z,qw,qx,qy,qz`` (seconds, metres, unit quaternion w,x,y,z of the tool in the
  world frame). Lines starting with ``#`` and blank lines are ignored.
* ``.npz`` with arrays ``t (N,)``, ``p (N,3)`` and ``q (N,4)`` (w,x,y,z), loaded with ``allow_pickle=False``.

Every check that fails raises `GlfdInputError` with a message naming the file and line (CSV), the array
(NPZ) or the sample index (arrays), because demonstrations come from trackers and hand-edited files and
the user has to find the bad row. Small quaternion norm errors (rounding in a CSV) are normalised away;
zero or badly scaled quaternions are rejected; sign flips between samples (q and -q are the same
rotation, trackers flip freely) are removed so that the sequence is continuous, which the orientation
DMP needs for a continuous logarithm.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation, RotationSpline

from glfd_drake import quaternions
from glfd_drake.atomic_files import savez_atomically, write_text_atomically
from glfd_drake.errors import GlfdInputError
from glfd_drake.input_files import read_npz_arrays, read_text_input
from glfd_drake.size_limits import MAX_ABS_POSITION, MAX_ABS_TIME, MAX_TRAJECTORY_SAMPLES, check_size

CSV_COLUMNS = ("t", "x", "y", "z", "qw", "qx", "qy", "qz")
"""Columns of the demonstration CSV, in the order we write them."""

MIN_SAMPLES = 5
"""Fewest samples a demonstration may have: velocities and accelerations need a few neighbours."""

QUATERNION_NORM_TOLERANCE = 1e-2
"""Quaternions whose norm is within this of 1 are normalised; others are rejected as badly scaled."""


def _where(source: str | None, index: int, line_numbers=None) -> str:
    """Names the place of sample `index` for an error message: file and line, or sample index."""
    if line_numbers is not None:
        return f"{source}, line {int(line_numbers[index])}"
    if source is not None:
        return f"{source}, sample {index}"
    return f"sample {index}"


def _validated_arrays(t, p, q, source=None, line_numbers=None):
    """Checks shapes, finiteness, monotonic time and quaternion norms; returns clean float arrays.

    Args:
        t, p, q: candidate arrays (N,), (N,3), (N,4).
        source: file name for messages, or None.
        line_numbers: (N,) line number of each sample in a CSV file, or None.

    Returns:
        (t, p, q) as float arrays, q normalised and sign-continuous.
    """
    where_file = f"{source}: " if source is not None else ""
    try:
        t = np.asarray(t, dtype=float)
        p = np.asarray(p, dtype=float)
        q = np.asarray(q, dtype=float)
    except (TypeError, ValueError) as error:
        raise GlfdInputError(f"{where_file}demonstration arrays are not numeric: {error}") from None
    if t.ndim != 1:
        raise GlfdInputError(f"{where_file}field 't' must have shape (N,), got {t.shape}")
    n = len(t)
    if p.shape != (n, 3):
        raise GlfdInputError(f"{where_file}field 'p' must have shape ({n}, 3), got {p.shape}")
    if q.shape != (n, 4):
        raise GlfdInputError(f"{where_file}field 'q' must have shape ({n}, 4), got {q.shape}")
    if n < MIN_SAMPLES:
        raise GlfdInputError(f"{where_file}a demonstration needs at least {MIN_SAMPLES} samples, got {n}")
    for name, values in (("t", t[:, None]), ("p", p), ("q", q)):
        bad = ~np.isfinite(values).all(axis=1)
        if bad.any():
            i = int(np.argmax(bad))
            raise GlfdInputError(f"{_where(source, i, line_numbers)}: field '{name}' is NaN or infinite")
    for name, values, limit, unit in (("t", t[:, None], MAX_ABS_TIME, "s"), ("p", p, MAX_ABS_POSITION, "m")):
        bad = (np.abs(values) > limit).any(axis=1)
        if bad.any():
            i = int(np.argmax(bad))
            raise GlfdInputError(
                f"{_where(source, i, line_numbers)}: field '{name}' = {np.abs(values[i]).max():.6g} {unit} is "
                f"beyond the plausible range (|{name}| <= {limit:g} {unit}; check the column's unit)"
            )
    steps = np.diff(t)
    if (steps <= 0.0).any():
        i = int(np.argmax(steps <= 0.0)) + 1
        raise GlfdInputError(
            f"{_where(source, i, line_numbers)}: time must be strictly increasing "
            f"(t = {t[i]:.9g} s after {t[i - 1]:.9g} s)"
        )
    norms = np.linalg.norm(q, axis=1)
    bad = np.abs(norms - 1.0) > QUATERNION_NORM_TOLERANCE
    if bad.any():
        i = int(np.argmax(bad))
        kind = "zero" if norms[i] < 1e-9 else "not a unit quaternion"
        raise GlfdInputError(
            f"{_where(source, i, line_numbers)}: quaternion (qw,qx,qy,qz) is {kind} "
            f"(norm {norms[i]:.6g}; within {QUATERNION_NORM_TOLERANCE:g} of 1 is normalised)"
        )
    # Rows already unit to rounding are kept bit for bit, so that write/read round trips are exact.
    q = np.where(np.abs(norms - 1.0)[:, None] > 1e-15, q / norms[:, None], q)
    q = quaternions.make_continuous(q)
    return t, p, q


@dataclass(frozen=True, eq=False)
class Demonstration:
    """A demonstrated tool motion: times t (N,) s, positions p (N,3) m, quaternions q (N,4) w,x,y,z.

    Constructing one validates the arrays (see the module docstring); the stored quaternions are unit
    and sign-continuous. Poses are of the tool frame T in the world W (X_WT).
    """

    t: np.ndarray
    p: np.ndarray
    q: np.ndarray

    def __post_init__(self):
        t, p, q = _validated_arrays(self.t, self.p, self.q)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "p", p)
        object.__setattr__(self, "q", q)

    @classmethod
    def _from_checked(cls, t, p, q, source=None, line_numbers=None) -> Demonstration:
        """Validates with file/line context, then builds without validating a second time."""
        t, p, q = _validated_arrays(t, p, q, source, line_numbers)
        demo = object.__new__(cls)
        object.__setattr__(demo, "t", t)
        object.__setattr__(demo, "p", p)
        object.__setattr__(demo, "q", q)
        return demo

    # ----------------------------------------------------------------------------------------------
    @property
    def num_samples(self) -> int:
        return len(self.t)

    @property
    def duration(self) -> float:
        """Time from the first to the last sample, s."""
        return float(self.t[-1] - self.t[0])

    def rotations(self) -> Rotation:
        """The orientations as a scipy Rotation of length N."""
        return Rotation.from_quat(self.q, scalar_first=True)

    def poses(self) -> np.ndarray:
        """The poses X_WT as homogeneous matrices (N,4,4)."""
        X = np.zeros((self.num_samples, 4, 4))
        X[:, :3, :3] = self.rotations().as_matrix()
        X[:, :3, 3] = self.p
        X[:, 3, 3] = 1.0
        return X

    @classmethod
    def from_poses(cls, t, X_WT) -> Demonstration:
        """Builds a demonstration from times (N,) and homogeneous poses (N,4,4)."""
        X_WT = np.asarray(X_WT, dtype=float)
        if X_WT.ndim != 3 or X_WT.shape[1:] != (4, 4):
            raise GlfdInputError(f"poses must have shape (N, 4, 4), got {X_WT.shape}")
        q = Rotation.from_matrix(X_WT[:, :3, :3]).as_quat(scalar_first=True)
        return cls(np.asarray(t, dtype=float), X_WT[:, :3, 3].copy(), q)

    def linear_velocity(self) -> np.ndarray:
        """Finite-difference linear velocity v_WT (N,3), m/s (second-order accurate)."""
        return np.gradient(self.p, self.t, axis=0)

    def angular_velocity(self) -> np.ndarray:
        """Finite-difference angular velocity w_WT (N,3) in the world frame, rad/s.

        Uses w = 2 q_dot * conj(q), with q_dot from second-order finite differences of the continuous
        quaternion sequence.
        """
        q = self.q
        q_dot = np.gradient(q, self.t, axis=0)
        # vector part of q_dot * conj(q): w0*(-v1) + w1*v0 ... written out for batch speed.
        w0, v0 = q_dot[:, 0], q_dot[:, 1:]
        w1, v1 = q[:, 0], -q[:, 1:]
        vector = w0[:, None] * v1 + w1[:, None] * v0 + np.cross(v0, v1)
        return 2.0 * vector

    # ----------------------------------------------------------------------------------------------
    def resampled(self, rate_hz: float | None = None, dt: float | None = None) -> Demonstration:
        """Resamples to a uniform rate over the same time span.

        Positions use a cubic spline and orientations scipy's C2 `RotationSpline`, so that the velocities
        and accelerations a DMP fit takes from the result stay smooth (linear interpolation would put
        kinks at every original sample).

        Args:
            rate_hz: new sample rate, Hz (give this or `dt`).
            dt: new sample period, s. The period is adjusted slightly so that the first and the last
                sample time are kept.

        Returns:
            A new Demonstration.
        """
        from scipy.interpolate import CubicSpline

        if (rate_hz is None) == (dt is None):
            raise GlfdInputError("give exactly one of rate_hz and dt")
        dt = 1.0 / float(rate_hz) if dt is None else float(dt)
        if not np.isfinite(dt) or dt <= 0.0:
            raise GlfdInputError(f"the sample period must be positive, got {dt}")
        check_size(
            self.duration / dt + 1,
            MAX_TRAJECTORY_SAMPLES,
            f"resampled demonstration samples ({self.duration:g} s at {1.0 / dt:g} Hz)",
            "resample at a lower rate",
        )
        n_steps = max(1, int(round(self.duration / dt)))
        t_new = np.linspace(self.t[0], self.t[-1], n_steps + 1)
        p_new = CubicSpline(self.t, self.p, axis=0)(t_new)
        q_new = RotationSpline(self.t, self.rotations())(t_new).as_quat(scalar_first=True)
        return Demonstration(t_new, p_new, q_new)

    def smoothed(self, cutoff_hz: float, order: int = 4) -> Demonstration:
        """Zero-phase low-pass filtered copy, for noisy tracker data (e.g. VICON at 100 Hz, mm noise).

        A Butterworth filter runs forward and backward (scipy `sosfiltfilt`), so the motion is not
        delayed. Positions are filtered directly; orientations are filtered as rotation vectors
        (quaternion logarithms) relative to the middle sample, which stay continuous through 180
        degrees; the result is mapped back to unit quaternions. The samples must be (nearly) uniform in time:
        resample first otherwise.

        Args:
            cutoff_hz: -3 dB frequency, Hz; must be below the Nyquist frequency.
            order: Butterworth order.

        Returns:
            A new Demonstration with the same times.
        """
        from scipy.signal import butter, sosfiltfilt

        steps = np.diff(self.t)
        dt = float(np.mean(steps))
        if np.max(np.abs(steps - dt)) > 1e-3 * dt:
            raise GlfdInputError("smoothing needs uniformly sampled data: call resampled() first")
        nyquist = 0.5 / dt
        if not 0.0 < cutoff_hz < nyquist:
            raise GlfdInputError(
                f"cutoff_hz must be in (0, {nyquist:g}) Hz for this {1.0 / dt:g} Hz demonstration, got {cutoff_hz}"
            )
        sos = butter(order, cutoff_hz / nyquist, output="sos")
        padlen = min(3 * (2 * len(sos) + 1), self.num_samples - 1)
        p = sosfiltfilt(sos, self.p, axis=0, padlen=padlen)
        # Rotation vectors of the sign-continuous quaternions relative to the middle sample: the
        # quaternion log keeps them continuous through 180 degrees.
        reference = self.q[self.num_samples // 2]
        relative = quaternions.log(quaternions.product(quaternions.conjugate(reference), self.q))
        relative = sosfiltfilt(sos, relative, axis=0, padlen=padlen)
        q = quaternions.product(reference, quaternions.exp(relative))
        return Demonstration(self.t.copy(), p, q)

    # ----------------------------------------------------------------------------------------------
    @classmethod
    def from_csv(cls, path) -> Demonstration:
        """Reads a demonstration CSV (header ``t,x,y,z,qw,qx,qy,qz``, columns in any order).

        Raises:
            GlfdInputError: naming the file and line of a missing/extra column, a non-numeric cell,
                NaN/inf, non-increasing time, too few samples or a bad quaternion.
        """
        path = Path(path)
        text = read_text_input(path, "demonstration", complete_lines=True)
        header = None
        rows, line_numbers = [], []
        for line_number, row in enumerate(csv.reader(io.StringIO(text)), start=1):
            if not row or all(not cell.strip() for cell in row) or row[0].lstrip().startswith("#"):
                continue
            cells = [cell.strip() for cell in row]
            if header is None:
                header = cells
                missing = [name for name in CSV_COLUMNS if name not in header]
                extra = [name for name in header if name not in CSV_COLUMNS]
                duplicated = sorted({name for name in header if header.count(name) > 1})
                problems = []
                if missing:
                    problems.append(f"missing column(s) {', '.join(missing)}")
                if extra:
                    problems.append(f"unexpected column(s) {', '.join(extra)}")
                if duplicated:
                    problems.append(f"duplicated column(s) {', '.join(duplicated)}")
                if problems:
                    raise GlfdInputError(
                        f"{path}, line {line_number}: {'; '.join(problems)} "
                        f"(the header must be {','.join(CSV_COLUMNS)})"
                    )
                order = [header.index(name) for name in CSV_COLUMNS]
                continue
            if len(cells) != len(header):
                raise GlfdInputError(f"{path}, line {line_number}: expected {len(header)} values, got {len(cells)}")
            values = []
            for name in CSV_COLUMNS:
                cell = cells[order[CSV_COLUMNS.index(name)]]
                try:
                    values.append(float(cell))
                except ValueError:
                    raise GlfdInputError(
                        f"{path}, line {line_number}: column '{name}' is not a number: {cell!r}"
                    ) from None
            rows.append(values)
            line_numbers.append(line_number)
        if header is None:
            raise GlfdInputError(f"{path}: empty file, expected the header {','.join(CSV_COLUMNS)}")
        data = np.array(rows, dtype=float).reshape(-1, len(CSV_COLUMNS))
        return cls._from_checked(data[:, 0], data[:, 1:4], data[:, 4:8], str(path), np.array(line_numbers))

    def to_csv(self, path) -> None:
        """Writes the DESIGN.md CSV atomically (temporary file in the same folder, then rename)."""
        write_samples(path, self.t, self.p, self.q)

    @classmethod
    def from_npz(cls, path) -> Demonstration:
        """Reads a demonstration `.npz` with arrays t, p, q (loaded with allow_pickle=False)."""
        path = Path(path)
        arrays = read_npz_arrays(path, "demonstration", ("t", "p", "q"))
        missing = [name for name in ("t", "p", "q") if name not in arrays]
        if missing:
            raise GlfdInputError(f"{path}: missing array(s) {', '.join(missing)}")
        for name, array in arrays.items():
            if not np.issubdtype(array.dtype, np.number):
                raise GlfdInputError(f"{path}: array '{name}' is not numeric ({array.dtype})")
        return cls._from_checked(arrays["t"], arrays["p"], arrays["q"], str(path))

    def to_npz(self, path) -> None:
        """Writes the `.npz` format atomically."""
        write_samples(path, self.t, self.p, self.q)

    @classmethod
    def load(cls, path) -> Demonstration:
        """Reads a `.csv` or `.npz` demonstration, chosen by the file suffix."""
        suffix = Path(path).suffix.lower()
        if suffix == ".npz":
            return cls.from_npz(path)
        if suffix == ".csv":
            return cls.from_csv(path)
        raise GlfdInputError(f"{path}: unknown demonstration format (expected .csv or .npz)")


def write_samples(path, t, p, q) -> Path:
    """Writes tool-pose samples in the demonstration format of `path`'s suffix (`.npz`, else CSV), atomically.

    The one writer of both forms. `Demonstration.to_csv` / `to_npz` call it with validated arrays; a recorder
    calls it directly for a recording too short to be a `Demonstration` (fewer than `MIN_SAMPLES`), which is
    still the user's data and is kept.

    Args:
        path: destination file.
        t, p, q: (N,), (N, 3), (N, 4) arrays (w, x, y, z quaternions).

    Returns:
        The path written.
    """
    path = Path(path)
    t, p, q = (np.asarray(a, dtype=float) for a in (t, p, q))
    if path.suffix.lower() == ".npz":
        return savez_atomically(path, t=t, p=p.reshape(-1, 3), q=q.reshape(-1, 4))
    buffer = io.StringIO()
    data = np.column_stack([t, p.reshape(-1, 3), q.reshape(-1, 4)])
    # Times with every digit: epoch timestamps (1.7e9 s) at 12 digits would round to 10 ms and collide.
    formats = ["%.17g"] + ["%.12g"] * (len(CSV_COLUMNS) - 1)
    np.savetxt(buffer, data, delimiter=",", fmt=formats, header=",".join(CSV_COLUMNS), comments="")
    return write_text_atomically(path, buffer.getvalue())
