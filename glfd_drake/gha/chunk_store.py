"""ChunkStore: finished chunks of a map build kept on disk, so an interrupted build resumes where it stopped.

A build directory holds one sub-directory per build key (a hash of the scenario's content hash, the
map and task-space parameters, the seed and the chunk sizes -- everything a chunk's result depends on),
and in it one `.npz` file per finished chunk. Each file is written atomically (`glfd_drake.atomic_files`: a
temporary file in the same directory, then `os.replace`), so a build killed while writing leaves either the
whole chunk or nothing. Files hold plain numeric arrays and are read with `allow_pickle=False`; one that
does not read back (a power cut before the data reached the disk) counts as missing and is recomputed.

A chunk's name says what it is and, for chunks whose inputs depend on earlier results (the edge checks of a
planner round), includes a hash of those inputs: a resumed build recomputes its deterministic driver-side
steps, arrives at the same chunk inputs, and finds their results here instead of recomputing them.
"""

from __future__ import annotations

import hashlib
import json
import re
import zipfile
from pathlib import Path

import numpy as np

from glfd_drake.atomic_files import savez_atomically, write_text_atomically
from glfd_drake.errors import GlfdInputError
from glfd_drake.gha.json_values import json_default

CHUNK_STORE_FORMAT_VERSION = 1
_NAME_PATTERN = re.compile(r"^[A-Za-z0-9_.-]+$")


def build_key(description: dict) -> str:
    """A stable hex key (24 characters of SHA-256) of a JSON-serialisable build description."""
    text = json.dumps(description, sort_keys=True, separators=(",", ":"), default=json_default)
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def array_digest(*arrays) -> str:
    """A hex digest (16 characters) of the exact bytes, dtypes and shapes of some arrays."""
    digest = hashlib.sha256()
    for array in arrays:
        array = np.ascontiguousarray(array)
        digest.update(f"{array.dtype.str}{array.shape}".encode())
        digest.update(array.tobytes())
    return digest.hexdigest()[:16]


class ChunkStore:
    """Finished chunks of one build, as atomic `.npz` files under `root / key`.

    Args:
        root: the build directory given by the user (`--resume DIR`); created if missing.
        description: what the build's results depend on (JSON-serialisable); its hash is the key, and it
            is written next to the chunks as `build.json` so a directory says what it belongs to.

    Attributes:
        directory: `root / key`, where the chunk files live.
        num_saved: chunks written by this store object (computed in this process's build).
        num_loaded: chunks read back by this store object (finished by an earlier build).
    """

    def __init__(self, root, description: dict):
        self.root = Path(root)
        self.key = build_key(description)
        self.directory = self.root / self.key
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise GlfdInputError(f"{self.root}: cannot create the build directory ({error})") from error
        self.num_saved = 0
        self.num_loaded = 0
        manifest = self.directory / "build.json"
        if not manifest.exists():
            write_text_atomically(
                manifest,
                json.dumps(
                    dict(format_version=CHUNK_STORE_FORMAT_VERSION, description=description),
                    indent=1,
                    sort_keys=True,
                    default=json_default,
                ),
            )

    def _path(self, name: str) -> Path:
        if not _NAME_PATTERN.match(name):
            raise ValueError(f"chunk name {name!r} must be letters, digits, '_', '-' or '.'")
        return self.directory / f"{name}.npz"

    def has(self, name: str) -> bool:
        """Whether chunk `name` is finished (its file exists)."""
        return self._path(name).exists()

    def load(self, name: str) -> dict | None:
        """The arrays of a finished chunk, or None if it is missing or unreadable (then it is recomputed)."""
        path = self._path(name)
        if not path.exists():
            return None
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {key: data[key] for key in data.files}
        except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile):
            # A file that is not a valid npz (e.g. a disk error) is treated as missing and replaced.
            return None
        self.num_loaded += 1
        return arrays

    def save(self, name: str, arrays: dict) -> None:
        """Writes a finished chunk atomically (numeric arrays only).

        No fsync: a file torn by a power cut reads as invalid, and `load` treats it as missing.
        """
        savez_atomically(self._path(name), **{key: np.asarray(value) for key, value in arrays.items()})
        self.num_saved += 1

    def chunk_names(self) -> list[str]:
        """Names of the finished chunks on disk, sorted."""
        return sorted(path.stem for path in self.directory.glob("*.npz"))
