"""Benchmark: glfd_drake.cdmp.CartesianDmp against movement_primitives' CartesianDMP (Ude et al. 2014).

Same demonstrations, same kernel count, same rate (2 s at 1 kHz). For each demo: fit time, rollout
time (best of several runs), position RMSE (mm) and orientation RMSE (deg) of the reproduction, and
the ratios peer / ours. Then a far-goal case (new goal orientation >= 90 degrees from the demonstrated
one): overshoot past the goal of both formulations, printed and plotted to benchmarks/out/.

Run:  python benchmarks/bench_cdmp.py [--kernels 50] [--repeats 7]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))  # the analytic demos shared with the tests

from cdmp_demos import make_demo, rmse_mm_deg  # noqa: E402

from glfd_drake import quaternions  # noqa: E402
from glfd_drake.cdmp import CartesianDmp  # noqa: E402
from glfd_drake.demo import Demonstration  # noqa: E402


def best_time(function, repeats):
    """Best wall time of `repeats` calls (s) and the last result: the least disturbed by other load."""
    best, result = np.inf, None
    for _ in range(repeats):
        start = time.perf_counter()
        result = function()
        best = min(best, time.perf_counter() - start)
    return best, result


def tracker_demo(rng):
    """The weld seam as a 100 Hz tracker would give it (1 mm / ~0.2 deg noise), resampled to 1 kHz
    and low-passed at 4 Hz: the preprocessing `glfd learn --resample 1000 --smooth 4` does."""
    clean = make_demo("weld_seam", duration=2.0, rate_hz=100.0)
    noisy = Demonstration(
        clean.t, clean.p + rng.normal(0.0, 1e-3, clean.p.shape), clean.q + rng.normal(0.0, 2e-3, clean.q.shape)
    )
    return noisy.resampled(rate_hz=1000.0).smoothed(cutoff_hz=4.0)


def peer_dmp(demo, n_kernels):
    from movement_primitives.dmp import CartesianDMP

    return CartesianDMP(
        execution_time=demo.duration, dt=float(np.mean(np.diff(demo.t))), n_weights_per_dim=n_kernels, int_dt=0.001
    )


def run_peer(demo, n_kernels, repeats):
    dmp = peer_dmp(demo, n_kernels)
    Y = np.hstack([demo.p, demo.q])
    fit_time, _ = best_time(lambda: dmp.imitate(demo.t, Y, allow_final_velocity=True), repeats)
    rollout_time, (_, Y_out) = best_time(dmp.open_loop, repeats)
    n = demo.num_samples
    reproduced = Demonstration(demo.t, Y_out[:n, :3], Y_out[:n, 3:])
    return fit_time, rollout_time, rmse_mm_deg(demo, reproduced)


def run_ours(demo, n_kernels, repeats):
    model = CartesianDmp(n_kernels)
    dt = float(np.mean(np.diff(demo.t)))
    fit_time, _ = best_time(lambda: model.fit(demo), repeats)
    rollout_time, trajectory = best_time(lambda: model.rollout(dt=dt), repeats)
    return fit_time, rollout_time, rmse_mm_deg(demo, trajectory)


def overshoot_profile(q, q_goal):
    """Angle to the goal (deg) and signed progress along the initial error direction (deg)."""
    e = quaternions.log(quaternions.shortest(quaternions.product(q_goal, quaternions.conjugate(q))))
    along = e @ (e[0] / np.linalg.norm(e[0]))
    return np.degrees(np.linalg.norm(e, axis=1)), np.degrees(along)


def far_goal_case(demo, angle_deg, axis, n_kernels, settle=1.0):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    R_goal = Rotation.from_rotvec(np.radians(angle_deg) * axis) * Rotation.from_quat(demo.q[-1], scalar_first=True)
    goal = np.concatenate([demo.p[-1], R_goal.as_quat(scalar_first=True)])
    ours = CartesianDmp(n_kernels).fit(demo).rollout(dt=0.001, goal=goal, settle_time=settle)
    peer = peer_dmp(demo, n_kernels)
    peer.imitate(demo.t, np.hstack([demo.p, demo.q]), allow_final_velocity=True)
    peer.configure(goal_y=goal)
    t_peer, Y = peer.open_loop(run_t=demo.duration + settle)
    return goal, (ours.t, ours.q), (t_peer, Y[:, 3:])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kernels", type=int, default=50)
    parser.add_argument("--repeats", type=int, default=7, help="timing repeats for ours")
    parser.add_argument("--peer-repeats", type=int, default=3, help="timing repeats for the peer")
    parser.add_argument("--plot", default=str(HERE / "out" / "cdmp_far_goal.png"))
    args = parser.parse_args(argv)

    import movement_primitives

    rng = np.random.default_rng(0)
    demos = {
        kind: make_demo(kind, duration=2.0, rate_hz=1000.0) for kind in ("weld_seam", "rotation_170", "moving_ends")
    }
    demos["tracker_weld_seam"] = tracker_demo(rng)
    print(
        f"CartesianDmp vs movement_primitives {movement_primitives.__version__} CartesianDMP, "
        f"{args.kernels} kernels, 2 s demos at 1 kHz (times: best of {args.repeats} / {args.peer_repeats})"
    )
    header = f"{'demo':18s} {'':6s} {'fit ms':>9s} {'rollout ms':>11s} {'pos RMSE mm':>12s} {'ori RMSE deg':>13s}"
    print(header)
    print("-" * len(header))
    goals_met = True
    for name, demo in demos.items():
        ours = run_ours(demo, args.kernels, args.repeats)
        peer = run_peer(demo, args.kernels, args.peer_repeats)
        for label, (fit, rollout, (pos, ori)) in (("ours", ours), ("peer", peer)):
            print(f"{name:18s} {label:6s} {1e3 * fit:9.2f} {1e3 * rollout:11.2f} {pos:12.5f} {ori:13.6f}")
        ratios = [
            peer[0] / ours[0],
            peer[1] / ours[1],
            peer[2][0] / max(ours[2][0], 1e-12),
            peer[2][1] / max(ours[2][1], 1e-12),
        ]
        print(
            f"{name:18s} {'ratio':6s} {ratios[0]:8.1f}x {ratios[1]:10.1f}x {ratios[2]:11.0f}x {ratios[3]:12.0f}x"
            "   (peer / ours)"
        )
        accurate = ours[2][0] <= 1.0 and ours[2][1] <= 0.5 and ours[2][0] <= peer[2][0] and ours[2][1] <= peer[2][1]
        fast = ours[0] <= 0.010 and ours[1] <= 0.020 and ratios[0] >= 10 and ratios[1] >= 10
        goals_met &= accurate and fast
        print(
            f"{name:18s} goals: accuracy (<=1 mm, <=0.5 deg, <= peer) {'met' if accurate else 'MISSED'}; "
            f"speed (fit <=10 ms, rollout <=20 ms, >=10x) {'met' if fast else 'MISSED'}"
        )

    print("\nFar goal: new goal orientation rotated beyond the demonstrated one; overshoot = how far the")
    print("orientation rotates past the goal along the initial error direction (deg).")
    cases = [
        ("rotation_170", 90.0, [1, 0, 0]),
        ("rotation_170", 150.0, [0, 0, 1]),
        ("weld_seam", 150.0, [0, 0, 1]),
        ("weld_seam", 120.0, [0, 1, 0]),
    ]
    plotted = []
    for name, angle, axis in cases:
        goal, (t_ours, q_ours), (t_peer, q_peer) = far_goal_case(demos[name], angle, axis, args.kernels)
        angle_ours, along_ours = overshoot_profile(q_ours, goal[3:])
        angle_peer, along_peer = overshoot_profile(q_peer, goal[3:])
        k_ours = np.searchsorted(t_ours, 2.0 - 1e-9)
        k_peer = np.searchsorted(t_peer, 2.0 - 1e-9)
        # Ablation: the same Koutras error-space DMP without spatial scaling of its forcing term
        # (K = I), i.e. what the attractor alone does when the demonstrated rotation is replayed.
        unscaled = (
            CartesianDmp(args.kernels, orientation_scaling="none")
            .fit(demos[name])
            .rollout(dt=0.001, goal=goal, settle_time=1.0)
        )
        _, along_unscaled = overshoot_profile(unscaled.q, goal[3:])
        print(
            f"{name:13s} +{angle:5.1f} deg about {axis}: start {angle_ours[0]:6.1f} deg from goal | "
            f"overshoot ours {max(0.0, -along_ours.min()):6.2f}  peer {max(0.0, -along_peer.min()):6.2f}"
            f"  (ours with K=I {max(0.0, -along_unscaled.min()):6.2f}) | "
            f"error at tau ours {angle_ours[k_ours]:6.3f}  peer {angle_peer[k_peer]:6.3f}"
        )
        plotted.append((f"{name} +{angle:.0f} deg", t_ours, angle_ours, along_ours, t_peer, angle_peer, along_peer))

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(2, len(plotted), figsize=(4.2 * len(plotted), 6.5), sharex=True)
    for column, (title, t_o, a_o, s_o, t_p, a_p, s_p) in enumerate(plotted):
        axes[0, column].plot(t_o, a_o, label="ours (Koutras & Doulgeri)")
        axes[0, column].plot(t_p, a_p, "--", label="movement_primitives (Ude)")
        axes[0, column].set_title(title)
        axes[0, column].set_ylabel("angle to goal [deg]")
        axes[1, column].plot(t_o, s_o)
        axes[1, column].plot(t_p, s_p, "--")
        axes[1, column].axhline(0.0, color="k", lw=0.6)
        axes[1, column].set_ylabel("error along initial direction [deg]")
        axes[1, column].set_xlabel("t [s]")
        for row in range(2):
            axes[row, column].axvline(2.0, color="grey", lw=0.6, ls=":")
    axes[0, 0].legend(fontsize=8)
    figure.suptitle("Far goal: below 0 in the lower row = rotated past the goal (overshoot)")
    figure.tight_layout()
    plot_path = Path(args.plot)
    plot_path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(plot_path, dpi=110)
    print(f"plot -> {plot_path}")
    print(f"all goals {'met' if goals_met else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
