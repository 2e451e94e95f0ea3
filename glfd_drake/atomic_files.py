"""Atomic file output: users keep our files (maps, demos, reports), so a crash never leaves half a file.

Everything is written to a temporary file in the destination folder and renamed over the target with
`os.replace`, which is atomic on POSIX and Windows; on any error the temporary file is removed and the
previous file, if any, is left as it was. The file gets the permissions a plain `open(path, "w")` would
give it: those of the file it replaces, else 0666 minus the umask (`tempfile.mkstemp` alone would make
every output 0600, unreadable for the colleague the map or demonstration is for). `check_output_file` and
`check_output_directory` say before any work starts whether an output can be written at all.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

import numpy as np

from glfd_drake.errors import GlfdInputError


def _current_umask() -> int:
    """The process's umask (read from /proc on Linux, where setting it to read it would race other threads)."""
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _output_mode(path: Path) -> int:
    """The permission bits of a new output file: the replaced file's, else 0666 minus the umask."""
    try:
        return path.stat().st_mode & 0o7777
    except OSError:
        return 0o666 & ~_current_umask()


@contextlib.contextmanager
def atomic_output(path, suffix: str = ".tmp"):
    """Yields a temporary path beside `path`; renames it onto `path` when the block succeeds.

    Args:
        path: The destination file. Its folder is created if missing.
        suffix: Suffix of the temporary name (writers such as matplotlib choose a format by it).

    Yields:
        The temporary file's path (a `Path`), already created and empty.
    """
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    directory.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=directory, prefix=f".{path.name}.", suffix=suffix)
    try:
        try:
            os.fchmod(handle, _output_mode(path))
        finally:
            os.close(handle)
        yield Path(temporary)
        os.replace(temporary, path)
    except BaseException:
        if os.path.exists(temporary):
            os.unlink(temporary)
        raise


def write_bytes_atomically(path, data: bytes) -> Path:
    """Writes `data` to `path` atomically and returns the path."""
    with atomic_output(path) as temporary:
        temporary.write_bytes(data)
    return Path(path)


def write_text_atomically(path, text: str) -> Path:
    """Writes UTF-8 `text` (newlines as given) to `path` atomically and returns the path."""
    return write_bytes_atomically(path, text.encode("utf-8"))


def savez_atomically(path, **arrays) -> Path:
    """Writes an uncompressed `.npz` of `arrays` atomically (exactly `path`: no `.npz` is appended)."""
    with atomic_output(path) as temporary:
        with open(temporary, "wb") as stream:
            np.savez(stream, **arrays)
    return Path(path)


def save_figure_atomically(figure, path, **savefig_options) -> Path:
    """Saves a matplotlib figure atomically, in the format of `path`'s suffix."""
    path = Path(path)
    with atomic_output(path, suffix=path.suffix or ".png") as temporary:
        figure.savefig(temporary, **savefig_options)
    return path


def _nearest_existing(path: Path) -> Path:
    """The path itself or its nearest ancestor that exists (what must accept new files)."""
    path = Path(os.path.abspath(path))
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def _check_can_create_in(directory: Path, label: str, path: Path) -> None:
    """Creates and removes a probe file in `directory`: the only reliable test (ACLs, read-only mounts, root)."""
    try:
        handle, probe = tempfile.mkstemp(dir=directory, prefix=".glfd-write-probe-")
    except OSError as error:
        raise GlfdInputError(f"{label} {path}: cannot write in {directory}: {error.strerror or error}") from None
    os.close(handle)
    os.unlink(probe)


def check_output_file(path, label: str = "output") -> Path:
    """Refuses an output file that could not be written: a directory, under a file, in an unwritable folder.

    Args:
        path: the file to be written (its missing folders are created when it is written).
        label: the option that names it, for the message.

    Returns:
        The path.
    """
    path = Path(path)
    if path.is_dir():
        raise GlfdInputError(f"{label} {path}: is a directory; give the name of a file to write")
    if path.exists() and not path.is_file():
        raise GlfdInputError(f"{label} {path}: exists and is not a regular file")
    existing = _nearest_existing(path.parent)
    if not existing.is_dir():
        raise GlfdInputError(f"{label} {path}: cannot be created: {existing} is not a directory")
    _check_can_create_in(existing, label, path)
    return path


def check_output_directory(path, label: str = "output directory") -> Path:
    """Refuses an output directory that is a file, lies under a file or cannot be written in."""
    path = Path(path)
    existing = _nearest_existing(path)
    if not existing.is_dir():
        what = "is a file, not a directory" if existing == Path(os.path.abspath(path)) else f"{existing} is a file"
        raise GlfdInputError(f"{label} {path}: cannot be used as a directory: {what}")
    _check_can_create_in(existing, label, path)
    return path
