"""The README's generated results: blocks between markers that `scripts/make_figures.py` rewrites.

Numbers in the README's Results are never typed in: each block lives between a pair of HTML comments,

    <!-- generated:NAME begin -->
    ...
    <!-- generated:NAME end -->

and `update_readme` replaces what is between them (the markers stay), writing the file atomically. A
block whose markers are missing is an error naming the block, so a README edit cannot silently stop the
numbers from being regenerated.
"""

from __future__ import annotations

import re
from pathlib import Path

from glfd_drake.atomic_files import write_text_atomically
from glfd_drake.errors import GlfdInputError


def markers(name: str) -> tuple[str, str]:
    """The begin and end markers of block `name`."""
    return f"<!-- generated:{name} begin -->", f"<!-- generated:{name} end -->"


def replace_block(text: str, name: str, content: str) -> str:
    """`text` with block `name`'s content replaced by `content` (markers kept, one newline around it)."""
    begin, end = markers(name)
    pattern = re.compile(re.escape(begin) + r".*?" + re.escape(end), re.DOTALL)
    found = pattern.findall(text)
    if len(found) != 1:
        raise GlfdInputError(f"README: expected one generated block {name!r} ({begin} ... {end}), found {len(found)}")
    return pattern.sub(lambda _: f"{begin}\n{content.strip()}\n{end}", text)


def update_readme(path, blocks: dict) -> Path:
    """Replaces every {name: content} block of the README at `path` and writes it atomically."""
    path = Path(path)
    text = path.read_text()
    for name, content in blocks.items():
        text = replace_block(text, name, content)
    return write_text_atomically(path, text)
