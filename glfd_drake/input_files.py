"""Reading the files users hand us (text and `.npz`) so that a damaged or odd file is a clear error, not a crash.

Users keep demonstrations, maps and models for years, edit them in spreadsheets and copy them between
machines: a file may be truncated, damaged on disk, saved in another encoding or simply be another kind of
file under the expected name. Every reader of a user file goes through this module, which turns each of
these into a `GlfdInputError` that names the file and says what it is instead:

* text (`read_text_input`): UTF-8, with or without the byte-order mark spreadsheets write ("CSV UTF-8");
  UTF-16/32, NUL bytes (binary data) and bytes that are not UTF-8 are refused with the line and byte.
* `.npz` (`read_npz_arrays`): the archive is recognised by its first bytes (a lone `.npy`, a text file or
  anything else is named as such), every member's header is checked against the member's stored size
  before anything is allocated (a damaged header cannot ask for exabytes), object arrays are refused
  (no pickle), and truncated or CRC-damaged members are reported by name.
"""

from __future__ import annotations

import json
import zipfile
import zlib
from pathlib import Path

import numpy as np

from glfd_drake.errors import GlfdInputError

__all__ = ["read_text_input", "read_npz_arrays", "decode_json_object"]

_UTF8_BOM = b"\xef\xbb\xbf"
_UTF16_BOMS = (b"\xff\xfe", b"\xfe\xff")
_UTF32_BOMS = (b"\xff\xfe\x00\x00", b"\x00\x00\xfe\xff")
_ZIP_MAGICS = (b"PK\x03\x04", b"PK\x05\x06")  # a zip with members, an empty zip
_NPY_MAGIC = b"\x93NUMPY"


def _unreadable(path: Path, what: str, error: OSError) -> GlfdInputError:
    """The error for a file that cannot be opened: missing, a directory, permission denied, ..."""
    if isinstance(error, FileNotFoundError):
        reason = "no such file"
    elif isinstance(error, IsADirectoryError):
        reason = "it is a directory"
    else:
        reason = error.strerror or str(error)
    return GlfdInputError(f"{path}: cannot read {what}: {reason}")


def _read_bytes(path: Path, what: str, limit: int | None = None) -> bytes:
    """The file's bytes (the first `limit` only, if given), or a GlfdInputError saying why they cannot be read."""
    try:
        with open(path, "rb") as stream:
            return stream.read() if limit is None else stream.read(limit)
    except OSError as error:
        raise _unreadable(path, what, error) from None


def read_text_input(path, what: str, complete_lines: bool = False) -> str:
    """The text of a user's text file (CSV, YAML, JSON), decoded as UTF-8 with an optional byte-order mark.

    Args:
        path: the file.
        what: what the file should be ("demonstration", "scenario"), for the messages.
        complete_lines: refuse a file whose last line has no line end. For data tables: a file cut short
            (a copy interrupted, a full disk) most often ends inside a number, which would parse as another
            number; every writer of these tables ends its last line.

    Returns:
        The text, without the byte-order mark.

    Raises:
        GlfdInputError: naming the file (and the line and byte of the first byte that is not UTF-8) when the
            file is missing, unreadable, UTF-16/32, binary or in another 8-bit encoding.
    """
    path = Path(path)
    data = _read_bytes(path, what)
    if data.startswith(_UTF32_BOMS) or data.startswith(_UTF16_BOMS):
        encoding = "UTF-32" if data.startswith(_UTF32_BOMS) else "UTF-16"
        raise GlfdInputError(f"{path}: the {what} file is {encoding} text; save it as UTF-8")
    if data.startswith(_UTF8_BOM):
        data = data[len(_UTF8_BOM) :]
    if b"\x00" in data:
        offset = data.index(b"\x00")
        line = data.count(b"\n", 0, offset) + 1
        raise GlfdInputError(
            f"{path}, line {line}: NUL byte at offset {offset}: this is binary data (or UTF-16 without a "
            f"byte-order mark), not a {what} text file"
        )
    if complete_lines and data and not data.endswith(b"\n"):
        line = data.count(b"\n") + 1
        raise GlfdInputError(
            f"{path}, line {line}: the last line has no line end: the {what} file looks truncated "
            f"(if it was edited by hand, end the last line with a newline)"
        )
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        line = data.count(b"\n", 0, error.start) + 1
        column = error.start - (data.rfind(b"\n", 0, error.start) + 1) + 1
        raise GlfdInputError(
            f"{path}, line {line}, column {column}: byte 0x{data[error.start]:02x} is not UTF-8 (the {what} "
            f"file is in another encoding, e.g. Latin-1, or binary); save it as UTF-8"
        ) from None


def _describe_non_zip(head: bytes) -> str:
    """What a file that is not a zip archive looks like, from its first bytes."""
    if not head:
        return "the file is empty"
    if head.startswith(_NPY_MAGIC):
        return "it is a single .npy array (np.save), not an .npz archive (np.savez)"
    sample = head[:64]
    try:
        text = sample.decode("utf-8")
    except UnicodeDecodeError:
        text = None
    if text is not None and all(c.isprintable() or c in "\r\n\t" for c in text):
        first_line = text.splitlines()[0] if text.splitlines() else text
        return f"it is a text file (starting {first_line[:40]!r}), not an .npz archive"
    return f"it is not an .npz archive (it starts with bytes {head[:8].hex(' ')})"


def _member_header(archive: zipfile.ZipFile, info: zipfile.ZipInfo, path: Path, what: str):
    """(shape, dtype) of one `.npy` member, checked against the member's stored size before any allocation."""
    name = info.filename[: -len(".npy")]
    with archive.open(info) as stream:
        try:
            version = np.lib.format.read_magic(stream)
            if version == (1, 0):
                shape, _, dtype = np.lib.format.read_array_header_1_0(stream)
            elif version == (2, 0):
                shape, _, dtype = np.lib.format.read_array_header_2_0(stream)
            else:
                raise ValueError(f"unsupported .npy format version {version}")
            header_size = stream.tell()
        except (ValueError, OSError, EOFError, zipfile.BadZipFile, zlib.error) as error:
            raise GlfdInputError(f"{path}: array {name!r} of the {what} file has a damaged header ({error})") from None
    if dtype.hasobject:
        raise GlfdInputError(
            f"{path}: array {name!r} of the {what} file holds Python objects (pickled data), which are never loaded"
        )
    count = int(np.prod(shape, dtype=object))
    stored = info.file_size - header_size
    if count * dtype.itemsize != stored:
        raise GlfdInputError(
            f"{path}: array {name!r} of the {what} file is damaged: its header says {count:,} x "
            f"{dtype.itemsize} bytes ({shape}, {dtype}) but {max(stored, 0):,} bytes are stored"
        )
    return shape, dtype


def read_npz_arrays(path, what: str, names) -> dict[str, np.ndarray]:
    """The named arrays of a user's `.npz` file, read without pickle and checked before allocating.

    Args:
        path: the file.
        what: what the file should be ("map", "CDMP model", "demonstration"), for the messages.
        names: the arrays to read; those the archive lacks are left out of the result (the caller says
            which it needs, in its own words).

    Returns:
        {name: array} for the names that are present.

    Raises:
        GlfdInputError: naming the file when it is missing or unreadable, is not an `.npz` archive (and
            what it looks like instead), holds object arrays, or has a truncated,
            inconsistent or CRC-damaged member.
    """
    path = Path(path)
    head = _read_bytes(path, what, limit=64)
    if not head.startswith(_ZIP_MAGICS):
        raise GlfdInputError(f"{path}: cannot read {what}: {_describe_non_zip(head)}")
    arrays = {}
    try:
        with zipfile.ZipFile(path) as archive:
            members = {
                info.filename[: -len(".npy")]: info for info in archive.infolist() if info.filename.endswith(".npy")
            }
            for name in names:
                if name not in members:
                    continue
                info = members[name]
                _member_header(archive, info, path, what)
                with archive.open(info) as stream:
                    arrays[name] = np.lib.format.read_array(stream, allow_pickle=False)
    except GlfdInputError:
        raise
    except (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError, NotImplementedError, RuntimeError) as error:
        # BadZipFile: truncated archive or "Bad CRC-32"; zlib.error: damaged compressed member; EOFError:
        # member cut short; NotImplementedError/RuntimeError: a damaged header naming a compression method
        # or encryption the file never had.
        raise GlfdInputError(
            f"{path}: cannot read {what}: the file is damaged or truncated ({type(error).__name__}: {error})"
        ) from None
    return arrays


def decode_json_object(text, path, field: str) -> dict:
    """A JSON object (dict) stored in a file's field, or a GlfdInputError naming the file and the field."""
    try:
        value = json.loads(str(text))
    except (json.JSONDecodeError, RecursionError) as error:
        raise GlfdInputError(f"{path}: field '{field}' is not valid JSON ({error})") from None
    if not isinstance(value, dict):
        raise GlfdInputError(f"{path}: field '{field}' must be a JSON object, got a {type(value).__name__}")
    return value
