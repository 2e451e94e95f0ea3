"""Shared by the experiment tests: the default scene's real map, built once per machine.

The map of the embedded default scene (11,050 poses, about 35 s to build on 2 cores) lives in pytest's
cache directory through `map_cache.cached_map`, keyed by the scenario hash, so it is rebuilt exactly when
the scenario or its model files change (the same mechanism `glfd demo` uses under the user cache dir).
"""

from __future__ import annotations

import functools
from pathlib import Path


def map_cache_directory(pytestconfig) -> Path:
    """pytest's cache directory for maps (created on first use)."""
    return Path(pytestconfig.cache.mkdir("glfd_map_cache"))


@functools.cache
def _default_map(cache_directory: str):
    from glfd_drake.experiments.map_cache import cached_map
    from glfd_drake.scenario import load_scenario

    return cached_map(load_scenario(None), cache_directory, progress=False)


def default_cached_map(pytestconfig):
    """The `CachedMap` of the default scene (one per test process)."""
    return _default_map(str(map_cache_directory(pytestconfig)))
