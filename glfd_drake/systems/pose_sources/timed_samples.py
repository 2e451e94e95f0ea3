"""TimedSamples: the clock of the sources that play recorded samples (replay and Sawyer).

Both sources are pure functions of the simulator time: they locate the sample time on their own strictly
increasing time grid and interpolate between the two samples around it, each in its own space (poses for
the replay, joint angles for the Sawyer).
"""

from __future__ import annotations

import numpy as np

__all__ = ["TimedSamples", "CLOCK_SLACK"]

CLOCK_SLACK = 1e-9  # s


class TimedSamples:
    """Samples on a strictly increasing time grid, located by the context time shifted by an offset.

    The shared clock of `ReplayPoseSource` and `SawyerPoseSource`: sample time tau = t - start_time + t0, so
    the first sample plays at simulator time `start_time` (default t0: the source's clock is the simulator's).
    """

    def __init__(self, t: np.ndarray, start_time: float | None):
        self.t = np.asarray(t, dtype=float)
        self.start_time = float(self.t[0]) if start_time is None else float(start_time)

    def locate(self, context_time: float):
        """Returns (tau, i, s, valid): sample time, segment index, fraction in [0,1], tau within [t0,tN]."""
        t = self.t
        tau = context_time - self.start_time + t[0]
        # A nanosecond of slack: event times such as 30 * 0.1 land an ulp past the sample time they mean.
        valid = bool(t[0] - CLOCK_SLACK <= tau <= t[-1] + CLOCK_SLACK)
        if len(t) == 1 or tau <= t[0]:
            return tau, 0, 0.0, valid
        if tau >= t[-1]:
            return tau, len(t) - 2, 1.0, valid
        i = int(np.searchsorted(t, tau, side="right")) - 1
        s = (tau - t[i]) / (t[i + 1] - t[i])
        return tau, i, float(s), valid

    def end_time(self) -> float:
        return self.start_time + float(self.t[-1] - self.t[0])

    def clamp(self, tau: float) -> float:
        """The sample time tau clamped to [t0, tN]: the timestamp of the sample shown at tau."""
        t = self.t
        return float(min(max(tau, t[0]), t[-1]))
