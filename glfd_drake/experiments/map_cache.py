"""A per-user cache of GHA maps, keyed by the scenario's hash, so `glfd demo` builds a map only once.

The cache directory is `$GLFD_CACHE_DIR` if set, else `$XDG_CACHE_HOME/glfd_drake`, else
`~/.cache/glfd_drake`. A map is stored as `map-<first 16 hex digits of scenario_hash>.npz`; the hash
covers the scenario YAML and every model file it references, so editing the wall's size or pose makes a
new key and the old map is simply not used. A cached file is loaded with `GhaMap.load(path, scenario)`
(`allow_pickle=False`, and it re-checks the hash in the file's metadata); a file that is unreadable,
truncated or stale is rebuilt and replaced atomically (`GhaMap.save`).
"""

from __future__ import annotations

import dataclasses
import os
import time
from pathlib import Path

CACHE_ENVIRONMENT_VARIABLE = "GLFD_CACHE_DIR"


def default_cache_dir() -> Path:
    """The user's cache directory for glfd_drake (see the module docstring)."""
    explicit = os.environ.get(CACHE_ENVIRONMENT_VARIABLE)
    if explicit:
        return Path(explicit).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
    return base / "glfd_drake"


def cache_path(scenario, cache_dir=None) -> Path:
    """Where the map of `scenario` lives in the cache."""
    from glfd_drake.scenario import scenario_hash

    digest = scenario.content_hash or scenario_hash(scenario)
    return Path(cache_dir if cache_dir is not None else default_cache_dir()) / f"map-{digest[:16]}.npz"


@dataclasses.dataclass
class CachedMap:
    """A map from the cache and how it was obtained.

    Attributes:
        gha_map: the `GhaMap` (with its scenario).
        path: the cache file.
        built: True when it was built now (cold cache, stale or unreadable file), False when loaded.
        seconds: time spent building or loading.
        reason: why it was built ("no cached map", "unreadable: ...") or "" when loaded.
    """

    gha_map: object
    path: Path
    built: bool
    seconds: float
    reason: str = ""


def cached_map(scenario, cache_dir=None, progress: bool = True) -> CachedMap:
    """Loads the scenario's map from the cache, or builds and stores it.

    Args:
        scenario: a `Scenario` (loaded with `load_scenario`, so its hash is set).
        cache_dir: the cache directory (default `default_cache_dir()`); created when missing. When it cannot
            be written, the map is built and returned uncached (the reason says so).
        progress: tqdm progress bars while building.

    Returns:
        The `CachedMap`.
    """
    from glfd_drake.gha.region import GhaMap

    path = cache_path(scenario, cache_dir)
    start = time.perf_counter()
    reason = "no cached map"
    if path.exists():
        try:
            gha_map = GhaMap.load(path, scenario=scenario)
            return CachedMap(gha_map, path, built=False, seconds=time.perf_counter() - start)
        except Exception as error:  # corrupt, truncated, stale, other format version: rebuild
            reason = f"unreadable cached map ({type(error).__name__}: {error})"
    gha_map = GhaMap.build(scenario, progress=progress)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        gha_map.save(path)
    except OSError as error:  # a read-only or full cache still gives a map, just not a cached one
        reason += f"; not cached ({error.strerror or error})"
    return CachedMap(gha_map, path, built=True, seconds=time.perf_counter() - start, reason=reason)
