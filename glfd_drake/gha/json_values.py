"""JSON for the values a map's metadata and a chunk store's build description hold (numpy, paths)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def json_default(value):
    """`json.dumps(default=...)` hook: numpy arrays and scalars as lists and numbers, paths as strings."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value)}")
