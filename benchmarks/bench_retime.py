"""Benchmark: retiming a 1,000-sample UR5 joint trajectory made 3x too fast (`reproduction.retiming.retime`).

Ours: `retime` -- Drake's Toppra on the C2 spline through the samples, on Drake's default grid
(`Toppra.CalcGridPoints`), with the virtual clock that keeps it no faster than demonstrated, then the
finite-difference check at the UR5's 8 ms servo period and, where the limits are broken between grid points,
re-solves with the broken joints' limits tightened. Peers measured in the same run on the same path and
limits:

- "toppra at every sample": Drake's Toppra with a grid point at every one of the 1,000 samples, one solve,
  no check (the densest grid the path suggests; how close to the limits it really keeps is printed);
- "uniform": the slowest-needed uniform slow-down of the whole motion (what the CDMP's temporal scaling tau
  does), the duration every retiming is compared with.

Trajectories: smooth rest-to-rest joint motions of the UR5 (sums of sines under a rest-to-rest envelope,
seeded), 1,000 samples, compressed in time until the fastest joint moves at 3x its velocity limit.

Run:  python benchmarks/bench_retime.py [--samples 1000] [--seeds 5] [--repeats 3]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from glfd_drake.kinematics.ur import UR5
from glfd_drake.reproduction import JointTrajectory
from glfd_drake.reproduction import retiming as retiming_module
from glfd_drake.reproduction.retiming import RetimingLimits, finite_difference_ratios, retime

SERVO_PERIOD = UR5.control_period


def too_fast_trajectory(seed: int, samples: int, factor: float = 3.0) -> JointTrajectory:
    rng = np.random.default_rng(seed)
    s = np.linspace(0.0, 1.0, samples)
    envelope = np.sin(np.pi * s) ** 2
    q0 = np.array([0.0, -1.57, 1.57, -1.57, -1.57, 0.0])
    frequencies = rng.uniform(0.5, 3.0, size=(3, 6))
    amplitudes = rng.uniform(0.1, 0.6, size=(3, 6))
    phases = rng.uniform(0, 2 * np.pi, size=(3, 6))
    wave = (amplitudes[None] * np.sin(2 * np.pi * frequencies[None] * s[:, None, None] + phases[None])).sum(axis=1)
    q = q0 + envelope[:, None] * (wave - wave[0])
    t = s * 10.0
    speed = (np.abs(np.diff(q, axis=0)) / np.diff(t)[:, None] / UR5.velocity).max()
    return JointTrajectory(t * speed / factor, q)


def best_time(function, repeats):
    best, result = np.inf, None
    for _ in range(repeats):
        start = time.perf_counter()
        result = function()
        best = min(best, time.perf_counter() - start)
    return best, result


def toppra_at_every_sample(joints, limits):
    spline, s = retiming_module.joint_path(joints)
    path = retiming_module._drake_path(s, spline, np.ones_like(s))
    solution = retiming_module._solve_toppra(path, s, limits.velocity, limits.acceleration)
    scaling = retiming_module._time_scaling_from(solution)
    t = np.arange(int(np.ceil(scaling.duration / SERVO_PERIOD)) + 1) * SERVO_PERIOD
    q = spline(np.clip(scaling.path_time(t), 0.0, s[-1]))
    return scaling.duration, q


def uniform_duration(joints, limits):
    spline, s = retiming_module.joint_path(joints)
    return retiming_module.uniform_scaling_duration(spline, s, limits)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=1000)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    limits = RetimingLimits(UR5.velocity, UR5.acceleration)
    print(f"load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} (2 cores shared with other jobs)")
    retime(too_fast_trajectory(0, 50), limits, sample_period=SERVO_PERIOD)  # import and warm up Drake
    print(
        f"{'seed':>4} {'demo s':>7} | {'ours ms':>8} {'solves':>6} {'grid':>5} {'dur s':>7} {'max v/a':>9} | "
        f"{'every-sample ms':>15} {'dur s':>7} {'max v/a':>9} | {'uniform ms':>10} {'dur s':>7} | "
        f"{'peer/ours time':>14} {'ours/uniform dur':>16} {'ours/every-sample dur':>21}"
    )
    ratios = []
    for seed in range(args.seeds):
        joints = too_fast_trajectory(seed, args.samples)
        ours_s, ours = best_time(lambda j=joints: retime(j, limits, sample_period=SERVO_PERIOD), args.repeats)
        peer_s, (peer_duration, peer_q) = best_time(lambda j=joints: toppra_at_every_sample(j, limits), args.repeats)
        uniform_s, uniform = best_time(lambda j=joints: uniform_duration(j, limits), args.repeats)
        peer_v, peer_a = finite_difference_ratios(peer_q, SERVO_PERIOD, limits.velocity, limits.acceleration)
        ours_worst = max(ours.velocity_ratio.max(), ours.acceleration_ratio.max())
        ratios.append((ours_s, peer_s / ours_s, ours.duration / uniform, ours.duration / peer_duration))
        print(
            f"{seed:>4} {joints.duration:>7.3f} | {1e3 * ours_s:>8.1f} {ours.solves:>6} {ours.gridpoints:>5} "
            f"{ours.duration:>7.3f} {ours_worst:>9.4f} | {1e3 * peer_s:>15.1f} {peer_duration:>7.3f} "
            f"{max(peer_v.max(), peer_a.max()):>9.4f} | {1e3 * uniform_s:>10.2f} {uniform:>7.3f} | "
            f"{peer_s / ours_s:>14.2f} {ours.duration / uniform:>16.3f} {ours.duration / peer_duration:>21.3f}"
        )
    ours_times = np.array([r[0] for r in ratios])
    print(
        f"ours: median {1e3 * np.median(ours_times):.1f} ms per {args.samples}-sample trajectory (goal <= 50 ms), "
        f"{np.median([r[1] for r in ratios]):.2f}x faster than Toppra at every sample; retimed duration "
        f"{np.median([r[2] for r in ratios]):.2f}x the uniform slow-down's (never more than 1: "
        f"{max(r[2] for r in ratios):.3f}), {np.median([r[3] for r in ratios]):.3f}x Toppra's at every sample"
    )


if __name__ == "__main__":
    main()
