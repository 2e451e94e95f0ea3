"""Size limits and plausible ranges: absurd requests are refused, with the size in the message, before allocating.

A typo in a period or a rate (`--dt 1e-9`, `--resample 1e9`, `--yaw-step 1e-6`) asks for billions of
samples; numpy would try to allocate them, the machine would swap, and the kernel would kill the process
minutes later without a word. Each core computes the size a request implies from its arguments first and
calls `check_size`, which refuses sizes above these limits. The limits are far above any real use (a
demonstration at 1 kHz for over half an hour; a placement search over a million candidate poses of a
box) and far below what would exhaust a workstation's memory. The plausible ranges of times and positions
do the same for values read from files: a 1e308 cell is finite, and would overflow every later computation.
"""

from __future__ import annotations

import math

from glfd_drake.errors import GlfdInputError

__all__ = [
    "MAX_ABS_TIME",
    "MAX_ABS_POSITION",
    "MAX_ABS_JOINT_ANGLE",
    "MAX_TRAJECTORY_SAMPLES",
    "MAX_KERNEL_MATRIX_ELEMENTS",
    "MAX_PLACEMENT_CANDIDATES",
    "MAX_SEAM_SAMPLES",
    "MAX_NEAREST_RESULTS",
    "check_size",
]

MAX_ABS_TIME = 1e10
"""Largest |t| of a timestamp (demonstrations, tracker datagrams), s: epoch seconds (about 1.7e9 now) fit
until the year 2286; anything larger is a time column in another unit (milliseconds, microseconds) or a
damaged cell, and would lose the sub-millisecond resolution a demonstration needs."""

MAX_ABS_POSITION = 1e3
"""Largest |x|, |y|, |z| of a position (demonstrations, models, maps, placed objects), m: no workcell is a
kilometre across; larger is a unit error or a damaged cell (1e308 would overflow every later computation)."""

MAX_ABS_JOINT_ANGLE = 1e3
"""Largest |q| of a joint angle read from a file, rad: a UR joint turns +-2 pi; 1000 rad is a damaged cell."""

MAX_TRAJECTORY_SAMPLES = 2_000_000
"""Samples of a resampled demonstration or a DMP rollout: 33 minutes at 1 kHz (about 200 MB of arrays)."""

MAX_KERNEL_MATRIX_ELEMENTS = 100_000_000
"""Samples x kernels of a DMP fit or rollout's basis matrix, its largest array: 800 MB of float64."""

MAX_PLACEMENT_CANDIDATES = 200_000
"""Placements (x, y, yaw) a `glfd suggest` search scores: each one scores every seam pose against R*."""

MAX_SEAM_SAMPLES = 100_000
"""Samples along one weld seam."""

MAX_NEAREST_RESULTS = 10_000_000
"""Query poses x k of one `GhaMap.nearest_mapped` call (each result holds a configuration: 640 MB)."""


def check_size(count: float, limit: int, what: str, advice: str = "") -> int:
    """Refuses a request of `count` items when it exceeds `limit`; returns the count as an int.

    Args:
        count: the size the request implies (a float is fine: it may be infinite or astronomically large).
        limit: the largest size allowed.
        what: what is counted, with the request that implies it, e.g. "rollout samples (duration 4 s / dt 1e-09 s)".
        advice: what to change, appended to the message.

    Raises:
        GlfdInputError: with the size and the limit in the message.
    """
    if not (math.isfinite(count) and count <= limit):
        size = f"{count:,.0f}" if math.isfinite(count) and count < 1e21 else f"{count:.3g}"
        message = f"{what}: {size} is more than the {limit:,} allowed"
        raise GlfdInputError(f"{message}; {advice}" if advice else message)
    return int(count)
