"""Text in Drake's Meshcat, drawn as a triangle mesh (Meshcat has no text object).

Each lit pixel of a 5 x 7 bitmap font is a small square; a line of text is one `SetTriangleColorMesh`.
Drawn as a child of Meshcat's default camera (``/Cameras/default/rotated/<object>/...``), the text is a
head-up display: it stays in the corner of the view however the user orbits, it appears in every browser
connected to the server, and it is part of the scene tree that `Meshcat.StaticHtml` saves, so a replay page
shows it too (switch lines with the ``visible`` property, which recordings can animate).
"""

from __future__ import annotations

import numpy as np

_GLYPH_ROWS = {
    "A": ".###. #...# #...# ##### #...# #...# #...#",
    "B": "####. #...# #...# ####. #...# #...# ####.",
    "C": ".###. #...# #.... #.... #.... #...# .###.",
    "D": "####. #...# #...# #...# #...# #...# ####.",
    "E": "##### #.... #.... ####. #.... #.... #####",
    "F": "##### #.... #.... ####. #.... #.... #....",
    "G": ".###. #...# #.... #.### #...# #...# .####",
    "H": "#...# #...# #...# ##### #...# #...# #...#",
    "I": ".###. ..#.. ..#.. ..#.. ..#.. ..#.. .###.",
    "J": "..### ...#. ...#. ...#. ...#. #..#. .##..",
    "K": "#...# #..#. #.#.. ##... #.#.. #..#. #...#",
    "L": "#.... #.... #.... #.... #.... #.... #####",
    "M": "#...# ##.## #.#.# #.#.# #...# #...# #...#",
    "N": "#...# #...# ##..# #.#.# #..## #...# #...#",
    "O": ".###. #...# #...# #...# #...# #...# .###.",
    "P": "####. #...# #...# ####. #.... #.... #....",
    "Q": ".###. #...# #...# #...# #.#.# #..#. .##.#",
    "R": "####. #...# #...# ####. #.#.. #..#. #...#",
    "S": ".#### #.... #.... .###. ....# ....# ####.",
    "T": "##### ..#.. ..#.. ..#.. ..#.. ..#.. ..#..",
    "U": "#...# #...# #...# #...# #...# #...# .###.",
    "V": "#...# #...# #...# #...# #...# .#.#. ..#..",
    "W": "#...# #...# #...# #.#.# #.#.# #.#.# .#.#.",
    "X": "#...# #...# .#.#. ..#.. .#.#. #...# #...#",
    "Y": "#...# #...# .#.#. ..#.. ..#.. ..#.. ..#..",
    "Z": "##### ....# ...#. ..#.. .#... #.... #####",
    "0": ".###. #...# #..## #.#.# ##..# #...# .###.",
    "1": "..#.. .##.. ..#.. ..#.. ..#.. ..#.. .###.",
    "2": ".###. #...# ....# ...#. ..#.. .#... #####",
    "3": "####. ....# ....# .###. ....# ....# ####.",
    "4": "...#. ..##. .#.#. #..#. ##### ...#. ...#.",
    "5": "##### #.... ####. ....# ....# #...# .###.",
    "6": ".###. #.... #.... ####. #...# #...# .###.",
    "7": "##### ....# ...#. ..#.. .#... .#... .#...",
    "8": ".###. #...# #...# .###. #...# #...# .###.",
    "9": ".###. #...# #...# .#### ....# ....# .###.",
    "*": "..... ..#.. #.#.# .###. #.#.# ..#.. .....",
    ":": "..... ..#.. ..#.. ..... ..#.. ..#.. .....",
    "-": "..... ..... ..... ##### ..... ..... .....",
    ",": "..... ..... ..... ..... .##.. ..#.. .#...",
    ".": "..... ..... ..... ..... ..... .##.. .##..",
    "(": "...#. ..#.. .#... .#... .#... ..#.. ...#.",
    ")": ".#... ..#.. ...#. ...#. ...#. ..#.. .#...",
    "=": "..... ..... ##### ..... ##### ..... .....",
    "/": "....# ...#. ...#. ..#.. .#... .#... #....",
    "?": ".###. #...# ....# ...#. ..#.. ..... ..#..",
    " ": "..... ..... ..... ..... ..... ..... .....",
}
# (row, column) of every lit pixel per character, row 0 at the top.
GLYPHS = {
    character: np.argwhere(np.array([[c == "#" for c in row] for row in rows.split()]))
    for character, rows in _GLYPH_ROWS.items()
}
GLYPH_COLUMNS, GLYPH_ROWS, ADVANCE = 5, 7, 6  # a glyph is 5 x 7 pixels, characters 6 pixels apart

# Camera-attached path, in front of the default camera (three.js cameras look along their -z, y up).
HUD_PATH = "/Cameras/default/rotated/<object>/glfd_hud"


def text_pixels(text: str) -> np.ndarray:
    """(K, 2) (column, row) pixel coordinates of the lit pixels of `text` (upper-cased; unknown
    characters drawn as '?'), row 0 at the top of the line."""
    pixels = []
    for index, character in enumerate(text.upper()):
        glyph = GLYPHS.get(character, GLYPHS["?"])
        if len(glyph):
            pixels.append(np.column_stack([glyph[:, 1] + ADVANCE * index, glyph[:, 0]]))
    return np.concatenate(pixels) if pixels else np.zeros((0, 2), dtype=int)


def text_mesh_arrays(
    text: str, pixel_size: float, rgb, origin=(0.0, 0.0, 0.0), background_rgb=None, background_depth: float = 1e-4
):
    """Vertices (3, V), faces (3, F) and colours (3, V) of `text` in the x-y plane, facing +z.

    Args:
        text: the line to draw.
        pixel_size: side of one font pixel (m).
        rgb: text colour.
        origin: top-left corner of the line.
        background_rgb: if given, a backing rectangle `background_depth` behind the text (toward -z).
    """
    pixels = text_pixels(text)
    corners = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    xy = (pixels[:, None, :] + corners[None, :, :]).reshape(-1, 2) * pixel_size
    vertices = np.column_stack([xy[:, 0], -xy[:, 1], np.zeros(len(xy))])
    quads = np.arange(len(pixels), dtype=np.int32)[:, None] * 4
    faces = np.concatenate([quads + [0, 2, 1], quads + [0, 3, 2]]).reshape(-1, 3)
    colours = np.tile(np.asarray(rgb, dtype=float), (len(vertices), 1))
    if background_rgb is not None:
        margin = pixel_size
        width = (ADVANCE * max(len(text), 1) - 1) * pixel_size
        height = GLYPH_ROWS * pixel_size
        back = np.array(
            [
                [-margin, margin, -background_depth],
                [width + margin, margin, -background_depth],
                [width + margin, -height - margin, -background_depth],
                [-margin, -height - margin, -background_depth],
            ]
        )
        start = len(vertices)
        vertices = np.vstack([vertices, back])
        faces = np.vstack([faces, start + np.array([[0, 2, 1], [0, 3, 2]], dtype=np.int32)])
        colours = np.vstack([colours, np.tile(np.asarray(background_rgb, dtype=float), (4, 1))])
    vertices = vertices + np.asarray(origin, dtype=float)
    return (np.asfortranarray(vertices.T), np.asfortranarray(faces.T.astype(np.int32)), np.asfortranarray(colours.T))


def SetHudText(
    meshcat,
    name: str,
    text: str,
    line: int = 0,
    rgb=(0.1, 0.1, 0.1),
    background_rgb=None,
    pixel_size: float = 0.0009,
    distance: float = 0.25,
    top_left=(-0.16, 0.14),
) -> str:
    """Draws one line of text in the top-left of the default camera's view; returns its Meshcat path.

    Args:
        meshcat: the Meshcat.
        name: the line's name (its path is ``HUD_PATH/<name>``); drawing the same name again replaces it.
        text: the line.
        line: line number, 0 at the top.
        rgb, background_rgb: text and backing colours (None: no backing).
        pixel_size: side of one font pixel (m) at `distance` in front of the camera.
        distance: how far in front of the camera the text floats (m); nearer than the scene.
        top_left: (x, y) of line 0's top-left corner in the camera frame at `distance` (m); the default
            fits a 75-degree vertical field of view at aspect ratios from 1 up.
    """
    path = f"{HUD_PATH}/{name}"
    origin = (top_left[0], top_left[1] - line * (GLYPH_ROWS + 3) * pixel_size, -distance)
    vertices, faces, colours = text_mesh_arrays(text, pixel_size, rgb, origin, background_rgb)
    meshcat.SetTriangleColorMesh(path, vertices, faces, colours)
    return path
