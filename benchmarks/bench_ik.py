"""Batched analytic UR5 IK (glfd_drake.kinematics.ur.ik) vs ur_analytic_ik called once per pose.

Both solve the same 100k random reachable flange poses (from uniformly random configurations) in the same run
on one core; the goal of the foundation issue is >= 1,000,000 poses/s with all 8 branches and >= 20x the
per-pose loop. Usage:

    python benchmarks/bench_ik.py [--poses 100000] [--rounds 3]
"""

import argparse
import os
import time

# One core for numpy (the batched solver is single-threaded anyway; this keeps BLAS from spreading out).
for _variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")

import numpy as np  # noqa: E402
import ur_analytic_ik  # noqa: E402

from glfd_drake.kinematics.ur import UR5, fk, ik  # noqa: E402


def timed(function):
    start = time.perf_counter()
    result = function()
    return time.perf_counter() - start, result


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=100_000)
    parser.add_argument(
        "--rounds",
        type=int,
        default=3,
        help="interleaved rounds (ours x3, then the peer once); the best time of each is kept, "
        "so load from other processes on a shared machine hits both alike",
    )
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    rng = np.random.default_rng(args.seed)
    q = rng.uniform(-np.pi, np.pi, size=(args.poses, 6))
    X = fk(q, UR5)
    poses = [np.ascontiguousarray(pose) for pose in X]
    solve = ur_analytic_ik.ur5.inverse_kinematics

    ik(X[:1000], UR5)  # warm-up
    ours_seconds = peer_seconds = np.inf
    round_ratios = []
    for _ in range(args.rounds):
        round_ours = np.inf
        for _ in range(3):
            seconds, (Q, valid) = timed(lambda: ik(X, UR5))
            round_ours = min(round_ours, seconds)
        round_peer, peer_solutions = timed(lambda: [solve(pose) for pose in poses])
        ours_seconds = min(ours_seconds, round_ours)
        peer_seconds = min(peer_seconds, round_peer)
        round_ratios.append(round_peer / round_ours)

    ours_rate = args.poses / ours_seconds
    peer_rate = args.poses / peer_seconds
    ours_solutions = int(valid.sum())
    peer_count = sum(len(s) for s in peer_solutions)
    print(f"poses: {args.poses} random reachable UR5 flange poses (seed {args.seed})")
    print(
        f"glfd_drake ik (batched numpy): {ours_seconds * 1e3:8.1f} ms  {ours_rate:12,.0f} poses/s  "
        f"{ours_solutions / ours_seconds:12,.0f} solutions/s  ({ours_solutions} solutions)"
    )
    print(
        f"ur_analytic_ik (per pose)    : {peer_seconds * 1e3:8.1f} ms  {peer_rate:12,.0f} poses/s  "
        f"{peer_count / peer_seconds:12,.0f} solutions/s  ({peer_count} solutions)"
    )
    print(
        f"ratio (ours / ur_analytic_ik): {ours_rate / peer_rate:.1f}x  (best times of {args.rounds} interleaved "
        f"rounds; per-round ratios {', '.join(f'{r:.1f}' for r in round_ratios)})"
    )
    print(
        f"goal: >= 1,000,000 poses/s: {'met' if ours_rate >= 1e6 else 'NOT met'}; "
        f">= 20x: {'met' if ours_rate >= 20 * peer_rate else 'NOT met'}"
    )


if __name__ == "__main__":
    main()
