"""The demonstrator's hand: the weld motion they mean to make, and what the tracker records of it.

*Motion*: approach from 8 cm above the seam start (1.0-1.6 s, minimum jerk), a short dwell, the weld at
2-6 cm/s with 0.3 s ramps, a dwell, a 6 cm retreat; the TCP 12-20 mm in front of the seam (the numbers
are each participant's, `habits.Participant`). Noise: slow hand wander (three sinusoids of 0.2-1 Hz,
1-4 mm rms per axis, 1-4 degrees in angle), physiological tremor (8-12 Hz, 1-3 mm, 0.3 degrees), and the
tracker's white noise (0.5 mm, 0.1 degree) at 100 Hz. The planned motion without noise is also what a
guided person looks along before welding (`guided_screen`).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from glfd_drake.demo import Demonstration
from glfd_drake.experiments.placement import Seam, object_pose, tool_rotation_for_axis
from glfd_drake.experiments.user_study.habits import Participant, _Technique

TRACKER_RATE_HZ = 100.0


def _weld_geometry(placement, seam: Seam, tool_axis_O, right_handed: bool, surface_z: float):
    """World seam start/end (in the person's welding direction), travel direction, outward normals."""
    x, y, yaw_deg = placement
    X_WO = object_pose(x, y, math.radians(yaw_deg), surface_z)
    a = X_WO[:3, :3] @ seam.p_OS_start + X_WO[:3, 3]
    b = X_WO[:3, :3] @ seam.p_OS_end + X_WO[:3, 3]
    # The demonstrator faces -x; their right is +y. Right-handers weld toward their right.
    if (b[1] < a[1]) == right_handed:
        a, b = b, a
    travel = (b - a) / np.linalg.norm(b - a)
    outward = -(X_WO[:3, :3] @ tool_axis_O)
    side = outward - outward[2] * np.array([0.0, 0.0, 1.0])
    if np.linalg.norm(side) < 1e-9:
        side = np.cross([0.0, 0.0, 1.0], travel)
    side /= np.linalg.norm(side)
    return a, b, travel, side


def _tool_rotation(technique: _Technique, travel, side) -> np.ndarray:
    w = math.radians(technique.work_angle_deg)
    z = -(math.cos(w) * np.array([0.0, 0.0, 1.0]) + math.sin(w) * side)
    t = math.radians(technique.travel_angle_deg)
    z = math.cos(t) * z + math.sin(t) * travel
    R = tool_rotation_for_axis(z)
    return R @ Rotation.from_rotvec([0.0, 0.0, math.radians(technique.roll_deg)]).as_matrix()


def _minimum_jerk(u):
    u = np.clip(u, 0.0, 1.0)
    return u**3 * (10.0 - 15.0 * u + 6.0 * u**2)


def _planned_motion(
    placement, technique, participant, seam, tool_axis_O, surface_z, rng=None, approach_height=0.08, retreat_height=0.06
):
    """(t (N,), p (N,3), R (3,3)) the intended TCP motion at the tracker rate; t None for look paths."""
    a, b, travel, side = _weld_geometry(placement, seam, tool_axis_O, participant.right_handed, surface_z)
    R = _tool_rotation(technique, travel, side)
    z_T = R[:, 2]
    start, end = a - participant.standoff * z_T, b - participant.standoff * z_T
    up = np.array([0.0, 0.0, 1.0])
    length = float(np.linalg.norm(b - a))
    approach_time = 1.3 if rng is None else float(rng.uniform(1.0, 1.6))
    dwell = 0.3
    weld_time = length / participant.speed
    retreat_time = 0.8
    dt = 1.0 / TRACKER_RATE_HZ
    pieces = []
    t_approach = np.arange(0.0, approach_time, dt)
    pieces.append(start + approach_height * up * (1.0 - _minimum_jerk(t_approach / approach_time))[:, None])
    pieces.append(np.repeat(start[None], int(round(dwell / dt)), axis=0))
    t_weld = np.arange(0.0, weld_time, dt)
    ramp = 0.3
    speed_profile = np.clip(np.minimum(t_weld, weld_time - t_weld) / ramp, 0.0, 1.0)
    speed_profile = 0.5 - 0.5 * np.cos(np.pi * speed_profile)
    s = np.cumsum(speed_profile)
    s = (s - s[0]) / max(s[-1] - s[0], 1e-12)
    pieces.append(start + (end - start) * s[:, None])
    pieces.append(np.repeat(end[None], int(round(dwell / dt)), axis=0))
    t_retreat = np.arange(dt, retreat_time + 0.5 * dt, dt)
    pieces.append(end + retreat_height * up * _minimum_jerk(t_retreat / retreat_time)[:, None])
    p = np.concatenate(pieces)
    return np.arange(len(p)) * dt, p, R


def _sinusoid_sum(rng, t, rms, frequencies=(0.2, 1.0), components=3, dims=3):
    """Slow random wander (N, dims): a sum of sinusoids of random frequency and phase, `rms` per axis."""
    f = rng.uniform(*frequencies, size=(components, dims))
    phase = rng.uniform(0.0, 2 * np.pi, size=(components, dims))
    signal = np.sin(2 * np.pi * f[None] * t[:, None, None] + phase[None]).sum(axis=1)
    return signal * (rms / math.sqrt(components / 2.0))


def _demonstrate(rng, t, p, R, participant: Participant):
    """The tracked demonstration: the intended motion plus wander, tremor and tracker noise."""
    n = len(t)
    wander = _sinusoid_sum(rng, t, participant.wander_m)
    tremor_phase = rng.uniform(0, 2 * np.pi, size=3)
    modulation = 1.0 + 0.3 * np.sin(2 * np.pi * 0.3 * t + rng.uniform(0, 2 * np.pi))
    tremor = (
        participant.tremor_m
        * modulation[:, None]
        * np.sin(2 * np.pi * participant.tremor_hz * t[:, None] + tremor_phase[None])
    )
    noisy_p = p + wander + tremor + rng.normal(0.0, 0.0005, size=(n, 3))
    angle_noise = (
        _sinusoid_sum(rng, t, participant.wander_rad)
        + np.radians(0.3)
        * np.sin(2 * np.pi * participant.tremor_hz * t[:, None] + rng.uniform(0, 2 * np.pi, size=3)[None])
        + rng.normal(0.0, np.radians(0.1), size=(n, 3))
    )
    rotations = Rotation.from_matrix(R) * Rotation.from_rotvec(angle_noise)
    return Demonstration(t, noisy_p, rotations.as_quat(scalar_first=True))
