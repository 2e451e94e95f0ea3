"""Batched analytic UR5 IK (glfd_drake.kinematics.ur.ik) vs ur_analytic_ik called once per pose.

Both solve the same 100k random reachable flange poses (from uniformly random configurations) in the same run
on one core; the goal of the foundation issue is >= 1,000,000 poses/s with all 8 branches and >= 20x the
per-pose loop. Usage:

    python benchmarks/bench_ik.py [--poses 100000] [--repeats 5]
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


def best_time(function, repeats):
    best = np.inf
    result = None
    for _ in range(repeats):
        start = time.perf_counter()
        result = function()
        best = min(best, time.perf_counter() - start)
    return best, result


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=100_000)
    parser.add_argument("--repeats", type=int, default=5, help="best of this many runs of the batched ik")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    rng = np.random.default_rng(args.seed)
    q = rng.uniform(-np.pi, np.pi, size=(args.poses, 6))
    X = fk(q, UR5)

    ours_seconds, (Q, valid) = best_time(lambda: ik(X, UR5), args.repeats)
    poses = [np.ascontiguousarray(pose) for pose in X]
    solve = ur_analytic_ik.ur5.inverse_kinematics
    peer_seconds, peer_solutions = best_time(lambda: [solve(pose) for pose in poses], 1)

    ours_rate = args.poses / ours_seconds
    peer_rate = args.poses / peer_seconds
    ours_solutions = int(valid.sum())
    peer_count = sum(len(s) for s in peer_solutions)
    print(f"poses: {args.poses} random reachable UR5 flange poses (seed {args.seed})")
    print(f"glfd_drake ik (batched numpy): {ours_seconds * 1e3:8.1f} ms  {ours_rate:12,.0f} poses/s  "
          f"{ours_solutions / ours_seconds:12,.0f} solutions/s  ({ours_solutions} solutions, best of {args.repeats})")
    print(f"ur_analytic_ik (per pose)    : {peer_seconds * 1e3:8.1f} ms  {peer_rate:12,.0f} poses/s  "
          f"{peer_count / peer_seconds:12,.0f} solutions/s  ({peer_count} solutions)")
    print(f"ratio (ours / ur_analytic_ik): {ours_rate / peer_rate:.1f}x")
    print(f"goal: >= 1,000,000 poses/s: {'met' if ours_rate >= 1e6 else 'NOT met'}; "
          f">= 20x: {'met' if ours_rate >= 20 * peer_rate else 'NOT met'}")


if __name__ == "__main__":
    main()
