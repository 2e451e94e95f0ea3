"""Seeded random demonstrations of the kind a person makes at the bench: short seam-like strokes.

The soundness benchmark (`benchmarks/bench_soundness.py`) asks whether the guidance's verdict predicts the
UR5's reproduction for demonstrations nobody designed. This module draws them. Demonstration `i` of a
scene draws everything from `numpy.random.default_rng((seed, i))`, so it is the same in any benchmark size.

A demonstration is one stroke, as when a person welds a seam:

- *Path*: a straight segment of length U(0.10, 0.30) m with a gentle sideways bow (a half sine of
  amplitude U(0, 0.015) m); its direction has a uniform azimuth and an elevation U(-20, 20) degrees (seams
  on a bench run mostly level, some climb). Start and end lie inside the scene's task-space box (the TCP
  position grid), drawn uniformly there; a segment that leaves the box is drawn again.
- *Timing*: 4 s from rest to rest along a minimum-jerk profile (a person's reaching profile), so the peak
  TCP speed is 1.875 L / 4 s: 4.7-14 cm/s, the average 2.5-7.5 cm/s (the study's weld speeds are 2-6 cm/s).
  Sampled at 50 Hz (the reproduction's and the live preview's sample period).
- *Orientation*, two families, alternating (even `i`: on, odd `i`: anywhere):
  *on a mapped orientation*: one of the scene's task-space orientations (uniformly), turned by a random
  rotation of U(0, 8) degrees about a uniformly random axis; *anywhere*: the tool axis uniform by solid
  angle within (largest tilt + 5) degrees of a nominal axis (50 degrees of tool-down for the default
  scene), the tool's roll about it the task space's convention for that axis (`taskspace.nominal_rotation`
  tilted as the task space tilts, see there) plus N(0, 10) degrees. Along the stroke the orientation turns
  by a further U(0, 10) degrees about a random axis (the wrist drifts), on the same minimum-jerk profile.
- *The hand*: slow wander (three sinusoids of 0.2-1 Hz, 1.5 mm rms per axis, 1 degree in angle) and
  physiological tremor (8-12 Hz, 0.7 mm, 0.2 degree), both faded in and out with the stroke (a resting
  hand holds still enough that the tracker sees no motion worth reproducing).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.spatial.transform import Rotation

from glfd_drake.kinematics.poses import make_pose
from glfd_drake.taskspace import nominal_rotation, orientation_set

#: Sample rate of the demonstrations (Hz): the period of the reproduction and of the live preview.
SAMPLE_RATE_HZ = 50.0
STROKE_DURATION_S = 4.0
STROKE_LENGTH_M = (0.10, 0.30)
STROKE_ELEVATION_DEG = 20.0
BOW_AMPLITUDE_M = 0.015
ON_ORIENTATION_SPREAD_DEG = 8.0
ANYWHERE_MARGIN_DEG = 5.0
ROLL_SIGMA_DEG = 10.0
WRIST_DRIFT_DEG = 10.0
WANDER_RMS_M = 0.0015
WANDER_RMS_DEG = 1.0
TREMOR_M = 0.0007
TREMOR_DEG = 0.2

ORIENTATION_FAMILIES = ("on_mapped", "anywhere")


@dataclasses.dataclass(frozen=True)
class RandomDemonstration:
    """One drawn stroke.

    Attributes:
        index: its number in the scene's sequence (its random stream is (seed, index)).
        family: "on_mapped" or "anywhere" (see the module docstring).
        t: (N,) sample times (s).
        X_WT: (N, 4, 4) tool poses in the world.
        length_m: the stroke's chord length.
        tilt_deg: angle between the tool axis at the start and the nearest nominal axis.
        nearest_mapped_deg: angle between the tool axis at the start and the nearest mapped tool axis.
    """

    index: int
    family: str
    t: np.ndarray
    X_WT: np.ndarray
    length_m: float
    tilt_deg: float
    nearest_mapped_deg: float

    def poses(self) -> np.ndarray:
        return self.X_WT


def _minimum_jerk(u):
    u = np.clip(u, 0.0, 1.0)
    return u**3 * (10.0 - 15.0 * u + 6.0 * u**2)


def _uniform_axis_in_cone(rng, half_angle_rad):
    """(tilt, azimuth) of a direction uniform by solid angle within `half_angle_rad` of a pole."""
    cos_tilt = rng.uniform(math.cos(half_angle_rad), 1.0)
    return math.acos(cos_tilt), rng.uniform(0.0, 2.0 * math.pi)


def _tilted_rotation(nominal_axis, tilt_rad, azimuth_rad):
    """The task space's convention for a tilt (angle, azimuth) of a nominal axis (`taskspace`)."""
    return orientation_set([nominal_axis], [math.degrees(tilt_rad)], [math.degrees(azimuth_rad)], False)[0]


def _random_rotation(rng, max_angle_rad) -> np.ndarray:
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    return Rotation.from_rotvec(axis * rng.uniform(0.0, max_angle_rad)).as_matrix()


def _wander(rng, t, rms, dims=3, frequencies=(0.2, 1.0), components=3):
    f = rng.uniform(*frequencies, size=(components, dims))
    phase = rng.uniform(0.0, 2 * np.pi, size=(components, dims))
    signal = np.sin(2 * np.pi * f[None] * t[:, None, None] + phase[None]).sum(axis=1)
    return signal * (rms / math.sqrt(components / 2.0))


def _stroke_path(rng, lower, upper):
    """(start, end, bow direction) of a stroke inside the box [lower, upper]."""
    for _ in range(10_000):
        length = rng.uniform(*STROKE_LENGTH_M)
        azimuth = rng.uniform(0.0, 2.0 * math.pi)
        elevation = math.radians(rng.uniform(-STROKE_ELEVATION_DEG, STROKE_ELEVATION_DEG))
        direction = np.array(
            [math.cos(elevation) * math.cos(azimuth), math.cos(elevation) * math.sin(azimuth), math.sin(elevation)]
        )
        start = rng.uniform(lower, upper)
        end = start + length * direction
        if np.all(end >= lower) and np.all(end <= upper):
            side = np.cross(direction, [0.0, 0.0, 1.0])
            side = side / np.linalg.norm(side) if np.linalg.norm(side) > 1e-9 else np.array([1.0, 0.0, 0.0])
            return start, end, side * rng.choice([-1.0, 1.0])
    raise ValueError(f"the task-space box {lower}..{upper} is too small for strokes of {STROKE_LENGTH_M} m")


def random_demonstration(task_space_params, seed: int, index: int) -> RandomDemonstration:
    """Draws demonstration `index` of the sequence `seed` for a scene (see the module docstring).

    Args:
        task_space_params: the scenario's `TaskSpaceParams` (box, nominal axes, tilts, azimuths).
        seed: the sequence's seed.
        index: which demonstration (its random stream is default_rng((seed, index))).

    Returns:
        The `RandomDemonstration`.
    """
    params = task_space_params
    rng = np.random.default_rng((int(seed), int(index)))
    lower = np.asarray(params.lower, dtype=float)
    upper = np.asarray(params.upper, dtype=float)
    mapped = orientation_set(
        params.nominal_axes, params.tilt_angles_deg, params.tilt_azimuths_deg, params.include_nominal
    )
    nominal_axes = np.atleast_2d(np.asarray(params.nominal_axes, dtype=float))
    nominal_axes = nominal_axes / np.linalg.norm(nominal_axes, axis=1, keepdims=True)
    family = ORIENTATION_FAMILIES[index % 2]
    if family == "on_mapped":
        R_start = _random_rotation(rng, math.radians(ON_ORIENTATION_SPREAD_DEG)) @ mapped[rng.integers(len(mapped))]
    else:
        largest_tilt = max([abs(float(a)) for a in params.tilt_angles_deg] + [0.0])
        tilt, azimuth = _uniform_axis_in_cone(rng, math.radians(largest_tilt + ANYWHERE_MARGIN_DEG))
        axis = nominal_axes[rng.integers(len(nominal_axes))]
        R_start = _tilted_rotation(axis, tilt, azimuth) if tilt > 1e-12 else nominal_rotation(axis)
        roll = Rotation.from_rotvec([0.0, 0.0, math.radians(rng.normal(0.0, ROLL_SIGMA_DEG))]).as_matrix()
        R_start = R_start @ roll
    R_end = _random_rotation(rng, math.radians(WRIST_DRIFT_DEG)) @ R_start
    start, end, bow = _stroke_path(rng, lower, upper)

    t = np.arange(int(round(STROKE_DURATION_S * SAMPLE_RATE_HZ)) + 1) / SAMPLE_RATE_HZ
    s = _minimum_jerk(t / STROKE_DURATION_S)
    p = start + s[:, None] * (end - start) + rng.uniform(0.0, BOW_AMPLITUDE_M) * np.sin(np.pi * s)[:, None] * bow
    # The hand's wander and tremor fade in and out with the stroke: none at rest.
    envelope = np.sin(np.pi * np.clip(t / STROKE_DURATION_S, 0.0, 1.0))[:, None] ** 2
    tremor_hz = rng.uniform(8.0, 12.0)
    tremor_phase = rng.uniform(0.0, 2.0 * np.pi, size=(2, 3))
    p = p + envelope * (
        _wander(rng, t, WANDER_RMS_M) + TREMOR_M * np.sin(2 * np.pi * tremor_hz * t[:, None] + tremor_phase[0])
    )
    p = np.clip(p, lower, upper)
    drift = Rotation.from_matrix(R_start.T @ R_end).as_rotvec()
    angle_noise = envelope * (
        _wander(rng, t, math.radians(WANDER_RMS_DEG))
        + math.radians(TREMOR_DEG) * np.sin(2 * np.pi * tremor_hz * t[:, None] + tremor_phase[1])
    )
    R = (
        Rotation.from_matrix(R_start) * Rotation.from_rotvec(s[:, None] * drift) * Rotation.from_rotvec(angle_noise)
    ).as_matrix()
    axis_start = R[0][:, 2]
    tilt_deg = float(np.degrees(np.arccos(np.clip(nominal_axes @ axis_start, -1.0, 1.0)).min()))
    nearest_mapped_deg = float(np.degrees(np.arccos(np.clip(mapped[:, :, 2] @ axis_start, -1.0, 1.0)).min()))
    return RandomDemonstration(
        index=int(index),
        family=family,
        t=t,
        X_WT=make_pose(p, R),
        length_m=float(np.linalg.norm(end - start)),
        tilt_deg=tilt_deg,
        nearest_mapped_deg=nearest_mapped_deg,
    )


def random_demonstrations(task_space_params, count: int, seed: int = 0) -> list[RandomDemonstration]:
    """The first `count` demonstrations of the sequence `seed` (see `random_demonstration`)."""
    return [random_demonstration(task_space_params, seed, index) for index in range(count)]


def orientations_in_range(task_space_params, count: int, seed: int = 0) -> np.ndarray:
    """(count, 3, 3) tool orientations whose axes are uniform by solid angle in the task space's range.

    The range is the cone of the largest tilt angle around each nominal axis; the roll about the axis is
    the task space's convention for a tilt. Used to count blind directions: axes the guidance has no
    answer for.
    """
    params = task_space_params
    rng = np.random.default_rng((int(seed), 7919))
    axes = np.atleast_2d(np.asarray(params.nominal_axes, dtype=float))
    axes = axes / np.linalg.norm(axes, axis=1, keepdims=True)
    largest_tilt = math.radians(max([abs(float(a)) for a in params.tilt_angles_deg] + [0.0]))
    rotations = np.empty((count, 3, 3))
    for k in range(count):
        tilt, azimuth = _uniform_axis_in_cone(rng, largest_tilt)
        axis = axes[rng.integers(len(axes))]
        rotations[k] = _tilted_rotation(axis, tilt, azimuth) if tilt > 1e-12 else nominal_rotation(axis)
    return rotations
