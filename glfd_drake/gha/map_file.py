"""The map file: its format version, its arrays, writing it atomically and reading it back safely.

Map file (.npz, written atomically, read with allow_pickle=False), as in DESIGN.md:
`poses (N,4,4)`, `configs (N,6)` (NaN where unmapped), `subspace (N,)` (-1 where unmapped), `region (N,)`
bool (R*), `pose_class (N,)` int8 (see `PoseClass`), `edges (E,2)` pose index pairs inside subspaces, the
optional `ik_free_mask (N,)` uint8, the optional certified pieces of the edges `edge_piece_offsets (E+1,)`
int64 and `edge_piece_breaks (K,)` float64 (edge e's motion configs[a] -> configs[b] is certified free on
each piece between consecutive fractions breaks[offsets[e]:offsets[e+1]], 0 first and 1 last), and
`metadata`, a JSON string with `format_version`, the scenario's path and hash, every map and task-space
parameter, how edges were checked (`edge_check`), the package version and build statistics.

A map belongs to one scenario: reading refuses other format versions and maps whose scenario's content
hash changed (`StaleMapError`). `GhaMap.save` / `GhaMap.load` wrap `write_map_file` / `read_map_file`;
this module knows nothing of how a map is built or updated.

The scenario is recorded portably: `scenario_relative_path`, the scene file relative to the map file's
directory (written at save time), next to the absolute `scenario_path` and the `scenario_hash`; package
directories given to `load_scenario` (``--package-path``) likewise as `package_paths` (absolute and
relative). Reading looks for the scene at the relative path first, then at the absolute one, and takes
the first whose content hash is the map's, so a map and its scene moved together still load, and a map
is never paired with a scene that is not its own: with none of them found, the map loads without a
scenario (`MapFileContents.scenario` is None, `missing_scenario_message` says why) and the callers that
need one refuse.
"""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path

import numpy as np

from glfd_drake.atomic_files import savez_atomically
from glfd_drake.errors import GlfdInputError
from glfd_drake.gha.json_values import json_default
from glfd_drake.input_files import decode_json_object, read_npz_arrays
from glfd_drake.size_limits import MAX_ABS_JOINT_ANGLE, MAX_ABS_POSITION

# 2: stored edges are certified collision-free (`edge_check` in the metadata), not sampled at edge_step.
MAP_FORMAT_VERSION = 2
MAP_ARRAY_NAMES = ("poses", "configs", "subspace", "region", "pose_class", "edges")


class StaleMapError(GlfdInputError):
    """A map file that does not belong to the scenario it is used with (or to this package's format)."""


def load_scenario_argument(scenario, package_paths=()):
    """The Scenario for a Scenario, a scenario YAML path, or None (the default scenario)."""
    if scenario is None or isinstance(scenario, (str, os.PathLike)):
        # Lazy: glfd_drake.scenario imports pydrake (about a second); a map is read, summarised and
        # inspected (`glfd inspect`) without it when no scenario is loaded.
        from glfd_drake.scenario import load_scenario

        return load_scenario(scenario, package_paths=package_paths)
    return scenario


def scenario_hash_of(scenario) -> str:
    """The scenario's content hash, the one a map records and is checked against."""
    if getattr(scenario, "content_hash", None):
        return scenario.content_hash
    # Lazy: glfd_drake.scenario imports pydrake (see load_scenario_argument).
    from glfd_drake.scenario import scenario_hash

    return scenario_hash(scenario)


def scenario_label(scenario) -> str:
    """How messages name a scenario: its YAML path, or <scenario> for one built in code."""
    path = getattr(scenario, "path", None)
    return str(path) if path is not None else "<scenario>"


def map_file_path(path) -> Path:
    """The file a map given `path` is written to: `path` itself, with `.npz` appended when it has another suffix."""
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_suffix(path.suffix + ".npz") if path.suffix else path.with_suffix(".npz")
    return path


def write_map_file(path, arrays: dict, metadata: dict, ik_free_mask=None, edge_pieces=None) -> Path:
    """Writes a map to `path` (.npz added if missing) atomically (temporary file, then rename).

    Args:
        path: the map file; a path without the .npz suffix gets it.
        arrays: {name: array} for every name of MAP_ARRAY_NAMES.
        metadata: the JSON-serialisable metadata (numpy values and paths are converted).
        ik_free_mask: optional (N,) uint8 IK slot mask, stored when known.
        edge_pieces: optional (offsets (E+1,), breaks (K,)) certified pieces of the edges.

    Returns:
        The path written.
    """
    path = map_file_path(path)
    metadata = dict(metadata)
    directory = path.resolve().parent
    if metadata.get("scenario_path"):
        metadata["scenario_relative_path"] = _relative_to(metadata["scenario_path"], directory)
    metadata["package_paths"] = [
        {"absolute": str(Path(entry["absolute"])), "relative": _relative_to(entry["absolute"], directory)}
        for entry in metadata.get("package_paths") or []
    ]
    arrays = {name: arrays[name] for name in MAP_ARRAY_NAMES}
    if ik_free_mask is not None:
        arrays["ik_free_mask"] = ik_free_mask
    if edge_pieces is not None:
        arrays["edge_piece_offsets"] = np.asarray(edge_pieces[0], dtype=np.int64)
        arrays["edge_piece_breaks"] = np.asarray(edge_pieces[1], dtype=float)
    arrays["metadata"] = np.array(json.dumps(metadata, default=json_default, sort_keys=True))
    return savez_atomically(path, **arrays)


@dataclasses.dataclass
class MapFileContents:
    """What a map file holds, checked against its scenario.

    Attributes:
        arrays: {name: array} for every name of MAP_ARRAY_NAMES.
        ik_free_mask: (N,) uint8, or None for files written without it.
        edge_pieces: (offsets, breaks) of the edges' certified pieces, or None (sampled edge checks).
        metadata: the decoded metadata dict.
        scenario: the Scenario loaded (and checked) for the map, or None when none was checked.
    """

    arrays: dict
    ik_free_mask: np.ndarray | None
    metadata: dict
    scenario: object
    edge_pieces: tuple | None = None


def _relative_to(target, directory: Path) -> str:
    """`target` relative to `directory` (POSIX separators), or absolute when on another drive."""
    try:
        return Path(os.path.relpath(Path(target).resolve(), directory)).as_posix()
    except ValueError:  # Windows: another drive
        return str(Path(target).resolve())


def _recorded_locations(map_path: Path, absolute, relative) -> list[Path]:
    """Where a recorded file may be: next to the map (relative) first, then where it was (absolute)."""
    locations = []
    if relative:
        locations.append((map_path.resolve().parent / relative).resolve())
    if absolute and Path(absolute).resolve() not in locations:
        locations.append(Path(absolute).resolve())
    return locations


def _recorded_package_paths(map_path: Path, metadata: dict) -> tuple:
    """The package directories the map was built with, each where it is found (relative first)."""
    found = []
    for entry in metadata.get("package_paths") or []:
        locations = _recorded_locations(map_path, entry.get("absolute"), entry.get("relative"))
        existing = [location for location in locations if (location / "package.xml").is_file()]
        if existing:
            found.append(str(existing[0]))
    return tuple(found)


def recorded_scenario_locations(map_path, metadata: dict) -> list[Path]:
    """The places a map's scenario file may be, in the order they are tried."""
    return _recorded_locations(Path(map_path), metadata.get("scenario_path"), metadata.get("scenario_relative_path"))


def missing_scenario_message(map_path, metadata: dict) -> str:
    """Why a map has no scenario: which files were looked for; how to point at the scene."""
    locations = recorded_scenario_locations(map_path, metadata)
    if not locations:
        return f"{map_path}: the map records no scenario file; pass --scenario"
    looked = " or ".join(f"'{location}'" for location in locations)
    return f"{map_path}: its scenario file {looked} is gone; pass --scenario (the map is never used with another scene)"


def _recorded_scenario(map_path: Path, metadata: dict, package_paths):
    """The first recorded scene location that exists and hashes to the map's hash (or, when none does,
    the first that exists, so that the caller reports the map stale); None when none exists."""
    package_paths = tuple(package_paths) or _recorded_package_paths(map_path, metadata)
    existing = [location for location in recorded_scenario_locations(map_path, metadata) if location.is_file()]
    for location in existing:
        candidate = load_scenario_argument(location, package_paths)
        if scenario_hash_of(candidate) == metadata.get("scenario_hash"):
            return candidate
    return existing[0] if existing else None


def _check_map_arrays(path, arrays: dict, ik_free_mask) -> None:
    """Refuses arrays whose shapes, kinds or edge indices do not make a map (a damaged or foreign file)."""
    poses = arrays["poses"]
    if poses.ndim != 3 or poses.shape[1:] != (4, 4):
        raise GlfdInputError(f"{path}: not a glfd map file: 'poses' has shape {poses.shape}, expected (N, 4, 4)")
    count = poses.shape[0]
    expected = {
        "configs": ((count, 6), "f"),
        "subspace": ((count,), "i"),
        "region": ((count,), "b"),
        "pose_class": ((count,), "i"),
    }
    for name, (shape, kind) in expected.items():
        array = arrays[name]
        if array.shape != shape or array.dtype.kind not in (kind, "u" if kind == "i" else kind):
            raise GlfdInputError(
                f"{path}: not a glfd map file: '{name}' is {array.dtype} {array.shape}, expected shape {shape}"
            )
    if poses.dtype.kind != "f" or not (np.abs(poses) <= MAX_ABS_POSITION).all():
        raise GlfdInputError(f"{path}: not a glfd map file: 'poses' must be finite poses within {MAX_ABS_POSITION:g} m")
    configs = arrays["configs"]
    if np.any(np.abs(configs[np.isfinite(configs)]) > MAX_ABS_JOINT_ANGLE) or np.isinf(configs).any():
        raise GlfdInputError(
            f"{path}: not a glfd map file: 'configs' holds joint angles beyond {MAX_ABS_JOINT_ANGLE:g} rad"
        )
    edges = arrays["edges"]
    if edges.ndim != 2 or edges.shape[1] != 2 or edges.dtype.kind not in "iu":
        raise GlfdInputError(f"{path}: not a glfd map file: 'edges' is {edges.dtype} {edges.shape}, expected (E, 2)")
    if edges.size and (edges.min() < 0 or edges.max() >= count):
        raise GlfdInputError(f"{path}: not a glfd map file: 'edges' index poses outside 0..{count - 1}")
    if ik_free_mask is not None and ik_free_mask.shape != (count,):
        raise GlfdInputError(f"{path}: not a glfd map file: 'ik_free_mask' has shape {ik_free_mask.shape}")


def _edge_pieces(path, data: dict, num_edges: int):
    """The edges' certified pieces of a map file, checked (None when the file has none)."""
    if "edge_piece_offsets" not in data or "edge_piece_breaks" not in data:
        return None
    offsets, breaks = data["edge_piece_offsets"], data["edge_piece_breaks"]
    if offsets.dtype.kind not in "iu" or offsets.shape != (num_edges + 1,) or breaks.ndim != 1:
        raise GlfdInputError(f"{path}: not a glfd map file: 'edge_piece_offsets' do not match the {num_edges} edges")
    offsets = offsets.astype(np.int64)
    breaks = breaks.astype(float)
    counts = np.diff(offsets)
    if offsets[0] != 0 or offsets[-1] != len(breaks) or np.any(counts < 2):
        raise GlfdInputError(f"{path}: not a glfd map file: 'edge_piece_offsets' do not match the {num_edges} edges")
    first, last = offsets[:-1], offsets[1:] - 1
    inner = np.diff(breaks)
    inner[last[:-1]] = 1.0  # the step from one edge's last break to the next edge's first is no piece
    if not (np.all(breaks[first] == 0.0) and np.all(breaks[last] == 1.0) and np.all(inner > 0.0)):
        raise GlfdInputError(f"{path}: not a glfd map file: 'edge_piece_breaks' must run from 0 up to 1 per edge")
    return offsets, breaks


def read_map_file(path, scenario=None, check_scenario=True, package_paths=()) -> MapFileContents:
    """The contents of a map file, refusing other format versions and maps of a different (or changed)
    scenario. The arguments, and the errors raised (GlfdInputError, StaleMapError), are `GhaMap.load`'s."""
    path = Path(path)
    data = read_npz_arrays(
        path, "map file", MAP_ARRAY_NAMES + ("metadata", "ik_free_mask", "edge_piece_offsets", "edge_piece_breaks")
    )
    missing = [name for name in MAP_ARRAY_NAMES + ("metadata",) if name not in data]
    if missing:
        raise GlfdInputError(f"{path}: not a glfd map file (missing arrays {missing})")
    metadata = decode_json_object(data["metadata"], path, "metadata")
    arrays = {name: data[name] for name in MAP_ARRAY_NAMES}
    ik_free_mask = data.get("ik_free_mask")
    _check_map_arrays(path, arrays, ik_free_mask)
    edge_pieces = _edge_pieces(path, data, len(arrays["edges"]))
    version = metadata.get("format_version")
    if version != MAP_FORMAT_VERSION:
        raise StaleMapError(
            f"{path}: map format version {version}, this glfd_drake reads version "
            f"{MAP_FORMAT_VERSION}; rebuild it with `glfd map`"
        )
    loaded_scenario = None
    if check_scenario:
        if scenario is None:
            scenario = _recorded_scenario(path, metadata, package_paths)
        elif not package_paths:
            package_paths = _recorded_package_paths(path, metadata)
        if scenario is not None:
            loaded_scenario = load_scenario_argument(scenario, package_paths)
            actual = scenario_hash_of(loaded_scenario)
            if actual != metadata.get("scenario_hash"):
                raise StaleMapError(
                    f"{path}: the map is stale: it was built for scenario "
                    f"{metadata.get('scenario_path')} (robot '{metadata.get('robot_model_instance')}', "
                    f"hash {str(metadata.get('scenario_hash'))[:12]}), but scenario "
                    f"{scenario_label(loaded_scenario)} (robot '{loaded_scenario.robot_model_instance}') "
                    f"hashes to {actual[:12]}; rebuild it with `glfd map`"
                )
    return MapFileContents(arrays, ik_free_mask, metadata, loaded_scenario, edge_pieces)
