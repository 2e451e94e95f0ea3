"""Placement suggestion: where on the workbench to put a weld object so that its seam lies inside R*.

The user study's participants asked for "more suggestive guidance, for example recommended object
placements" (paper, qualitative feedback). This module answers it with the map alone:

1. *Candidates*: a grid over (x, y, yaw) of the object standing on the work surface (the top faces of the
   scenario's workbench model at its highest level, at any height, in one piece or several:
   `fixed_geometry.WorkSurface`), kept when the object's footprint is over the surface (pieces that meet
   count as one; a notch does not) and clear of every other fixed obstacle (wall, fixtures, robot base,
   as oriented boxes: a turned wall blocks its own footprint) by `clearance`. See `Workbench`.
2. *Seam poses*: the seam (two endpoints in the object frame O) sampled every `spacing` metres, each
   sample a TCP pose with the *expected tool orientation*: the tool z axis points at the seam along the
   inward bisector of the box faces the seam lies on (`seam_tool_axis_O`; e.g. 45 degrees between the
   top and a side face for a top edge), tool x the projection of world +x (the task space's roll
   convention), the TCP `standoff` metres in front of the seam (the nozzle does not touch the work).
3. *Score*: the fraction of seam samples that lie in R* *with margin*: the sample's voxel (the grid cube
   containing it, among the poses whose tool axis is similar to the sample's -- the same cone as the GUI,
   `glfd_drake.guidance`) is in R*, and the L-infinity distance from the sample to the nearest blocked
   cube (a similar pose outside R*) or to the edge of the task space is at least `required_margin`.
   The placement's `margin` is the smallest such distance along the seam (0 where a sample is outside).
4. *The object itself*: R* is updated for the object at each evaluated candidate with
   `GhaMap.update_for_object` and restored with `remove_object`. Poses that left R* because of the
   object and whose voxel the object itself fills (position inside the box or within half a voxel of it:
   the grid pose would put the tool into the box, the weld approaches the seam from outside) still count
   as R* (`object_occupied_poses`); every other removal counts. An update only removes poses from R*
   (unless R* switches to another subspace, which is detected), so the object-free score and margin are
   upper bounds of the exact ones: candidates are evaluated in order of their bound and the search stops
   as soon as no unevaluated bound can beat the `count`-th suggestion (exact top-k, usually after a few
   updates), or after `max_evaluations` (then `PlacementResult.exhaustive` is False).

Object frame O (the same as `glfd guide --object`): origin at the centre of the box's bottom face, z up,
x along the box's first size LX; yaw rotates it about world z. A seam ``x,y,z:x,y,z`` gives its two
endpoints in O, e.g. the top edge on the -y face of a 0.3 x 0.15 x 0.1 box: ``-0.15,-0.075,0.1:0.15,-0.075,0.1``.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
from scipy.spatial import cKDTree

from glfd_drake.errors import GlfdInputError
from glfd_drake.fixed_geometry import WorkSurface, boxes_overlap, fixed_boxes, work_surface
from glfd_drake.guidance import DEFAULT_AXIS_SIMILARITY_THRESHOLD
from glfd_drake.size_limits import MAX_ABS_POSITION, MAX_PLACEMENT_CANDIDATES, MAX_SEAM_SAMPLES, check_size

#: Default TCP distance from the seam along the tool axis (m): a welding torch's contact-tip-to-work
#: distance is 10-20 mm; the mock tool's nozzle must not touch the object.
DEFAULT_STANDOFF = 0.015
#: Tolerance (m) for deciding that a seam endpoint lies on a face of the box.
_ON_FACE_TOLERANCE = 1e-6
# Factor on z in the blocked-voxel trees: makes voxels of other layers farther than any in the same layer.
_LAYER_STRETCH = 1.0e4


# ------------------------------------------------------------------------------------------------
# The seam and its tool poses


@dataclasses.dataclass(frozen=True)
class Seam:
    """A straight weld seam between two points of the object frame O (m)."""

    p_OS_start: np.ndarray
    p_OS_end: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "p_OS_start", np.asarray(self.p_OS_start, dtype=float).reshape(3))
        object.__setattr__(self, "p_OS_end", np.asarray(self.p_OS_end, dtype=float).reshape(3))
        if not np.all(np.isfinite(self.p_OS_start)) or not np.all(np.isfinite(self.p_OS_end)):
            raise GlfdInputError("seam endpoints must be finite")
        if self.length <= 1e-6:
            raise GlfdInputError("seam endpoints coincide: the seam needs a length")

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.p_OS_end - self.p_OS_start))

    def points_O(self, spacing: float) -> np.ndarray:
        """(M, 3) points along the seam, both ends included, at most `spacing` apart."""
        implied = self.length / spacing + 1
        check_size(implied, MAX_SEAM_SAMPLES, f"seam samples ({self.length:g} m every {spacing:g} m)", "check --seam")
        count = max(2, int(math.ceil(self.length / spacing - 1e-9)) + 1)
        s = np.linspace(0.0, 1.0, count)[:, None]
        return (1.0 - s) * self.p_OS_start + s * self.p_OS_end


def parse_seam_spec(text: str, option: str = "--seam") -> Seam:
    """Parses ``x,y,z:x,y,z`` (the seam's endpoints in the object frame, m).

    Raises:
        GlfdInputError: naming the option and what is wrong.
    """
    parts = text.split(":")
    if len(parts) != 2:
        raise GlfdInputError(f"{option} {text!r}: expected two endpoints x,y,z:x,y,z")
    endpoints = []
    for which, part in zip(("start", "end"), parts):
        try:
            values = [float(v) for v in part.split(",")]
        except ValueError:
            raise GlfdInputError(
                f"{option} {text!r}: the {which} point {part!r} is not comma-separated numbers"
            ) from None
        if len(values) != 3 or not np.all(np.isfinite(values)):
            raise GlfdInputError(f"{option} {text!r}: the {which} point needs 3 finite numbers, got {part!r}")
        if max(abs(value) for value in values) > MAX_ABS_POSITION:
            raise GlfdInputError(f"{option} {text!r}: the {which} point must be within {MAX_ABS_POSITION:g} m")
        endpoints.append(values)
    try:
        return Seam(*endpoints)
    except GlfdInputError as error:
        raise GlfdInputError(f"{option} {text!r}: {error}") from None


def box_sizes(shape) -> np.ndarray:
    """(3,) full sizes of a pydrake Box; GlfdInputError for other shapes."""
    from pydrake.geometry import Box

    if not isinstance(shape, Box):
        raise GlfdInputError(f"placement suggestions are for box objects, got {type(shape).__name__}")
    return np.array([shape.width(), shape.depth(), shape.height()])


def seam_tool_axis_O(shape, seam: Seam) -> np.ndarray:
    """The expected tool z axis in O: the inward bisector of the faces of the box the seam lies on.

    A seam on one face gets the inward face normal (the torch perpendicular to the face); on an edge,
    the bisector of the two faces (45 degrees to each: the usual work angle of an outside-corner weld).
    O is the frame at the centre of the bottom face (faces x = +-LX/2, y = +-LY/2, z = 0 and z = LZ).

    Raises:
        GlfdInputError: when the seam does not lie on the box surface.
    """
    size = box_sizes(shape)
    lower = np.array([-0.5 * size[0], -0.5 * size[1], 0.0])
    upper = np.array([0.5 * size[0], 0.5 * size[1], size[2]])
    outward = np.zeros(3)
    ends = np.stack([seam.p_OS_start, seam.p_OS_end])
    for axis in range(3):
        if np.all(np.abs(ends[:, axis] - upper[axis]) <= _ON_FACE_TOLERANCE + 1e-9 * size.max()):
            outward[axis] += 1.0
        if np.all(np.abs(ends[:, axis] - lower[axis]) <= _ON_FACE_TOLERANCE + 1e-9 * size.max()):
            outward[axis] -= 1.0
    inside = np.all((ends >= lower - 1e-9) & (ends <= upper + 1e-9))
    if not inside or not np.any(outward):
        raise GlfdInputError(
            f"the seam {seam.p_OS_start.tolist()} -> {seam.p_OS_end.tolist()} does not lie on a face of the "
            f"box {size.tolist()} (object frame: bottom-face centre, faces x=+-{size[0] / 2:g}, "
            f"y=+-{size[1] / 2:g}, z=0 and z={size[2]:g})"
        )
    return -outward / np.linalg.norm(outward)


def tool_rotation_for_axis(z_W: np.ndarray) -> np.ndarray:
    """(..., 3, 3) R_WT with z = z_W and x the projection of world +x (world +y when z is along x).

    The roll convention of the task space (`glfd_drake.scenario`), so a tool pose built here has the
    same roll as the map pose with the same axis.
    """
    z = np.asarray(z_W, dtype=float)
    z = z / np.linalg.norm(z, axis=-1, keepdims=True)
    reference = np.broadcast_to(np.array([1.0, 0.0, 0.0]), z.shape).copy()
    parallel = np.abs(z[..., 0]) > 1.0 - 1e-9
    reference[parallel] = np.array([0.0, 1.0, 0.0])
    x = reference - np.sum(reference * z, axis=-1, keepdims=True) * z
    x /= np.linalg.norm(x, axis=-1, keepdims=True)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=-1)


def object_pose(x: float, y: float, yaw_rad: float, z: float = 0.0) -> np.ndarray:
    """(4, 4) X_WO of an object standing at (x, y, z) (bottom-face centre) turned by yaw about world z."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    X = np.eye(4)
    X[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    X[:3, 3] = [x, y, z]
    return X


def seam_poses(
    X_WO: np.ndarray, seam: Seam, tool_axis_O: np.ndarray, standoff: float = DEFAULT_STANDOFF, spacing: float = 0.01
) -> np.ndarray:
    """(M, 4, 4) TCP poses X_WT along the seam with the expected tool orientation (module docstring)."""
    X_WO = np.asarray(X_WO, dtype=float)
    points_W = seam.points_O(spacing) @ X_WO[:3, :3].T + X_WO[:3, 3]
    z_W = X_WO[:3, :3] @ np.asarray(tool_axis_O, dtype=float)
    X = np.tile(np.eye(4), (len(points_W), 1, 1))
    X[:, :3, :3] = tool_rotation_for_axis(z_W)
    X[:, :3, 3] = points_W - standoff * z_W
    return X


# ------------------------------------------------------------------------------------------------
# The workbench: where an object can physically stand


#: Spacing (m) of the footprint points that must each lie over a piece of the work surface.
FOOTPRINT_SUPPORT_SPACING = 0.01


@dataclasses.dataclass
class Workbench:
    """The fixed world as an object placement sees it: the work surface and the obstacles on it.

    Attributes:
        surface: the scenario's `fixed_geometry.WorkSurface` (its pieces at one height, any height).
        obstacles: every other fixed geometry (walls, fixtures, the robot's base) as `OrientedBox` es.
    """

    surface: WorkSurface
    obstacles: list

    @property
    def surface_z(self) -> float:
        """Height (m) of the surface objects stand on."""
        return self.surface.height

    @property
    def obstacle_names(self) -> list:
        """ "model::body" of each obstacle, for messages."""
        return [obstacle.name for obstacle in self.obstacles]

    @staticmethod
    def from_scenario(scenario) -> Workbench:
        """Reads the work surface (``scenario.workbench``) and every other fixed geometry from the plant."""
        boxes = fixed_boxes(scenario)
        surface = work_surface(scenario, boxes)
        pieces = {id(piece) for piece in surface.pieces}
        return Workbench(surface, [box for box in boxes if id(box) not in pieces])

    def footprint_corners(self, size, x, y, yaw) -> np.ndarray:
        """(M, 4, 2) world xy corners of a box footprint of size (LX, LY, LZ) at poses (x, y, yaw) (M,)."""
        x, y, yaw = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (x, y, yaw))
        half = 0.5 * np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]]) * np.asarray(size[:2])
        c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
        corners_x = x[:, None] + c * half[:, 0] - s * half[:, 1]
        corners_y = y[:, None] + s * half[:, 0] + c * half[:, 1]
        return np.stack([corners_x, corners_y], axis=-1)

    def on_surface(self, size, x, y, yaw) -> np.ndarray:
        """(M,) whether the whole footprint stands on the surface: every point of it on a grid at most
        `FOOTPRINT_SUPPORT_SPACING` apart (edges and corners included) lies over some piece, so a box may
        span pieces that meet but not a gap such as a notch."""
        x, y, yaw = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (x, y, yaw))
        counts = [max(2, int(math.ceil(length / FOOTPRINT_SUPPORT_SPACING)) + 1) for length in size[:2]]
        u, v = np.meshgrid(*(np.linspace(-0.5, 0.5, n) * length for n, length in zip(counts, size[:2])))
        u, v = u.reshape(-1), v.reshape(-1)
        c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
        supported = np.ones(len(x), dtype=bool)
        for start in range(0, len(x), 256):  # bounded memory: 256 placements x the footprint points at a time
            rows = slice(start, start + 256)
            points_x = x[rows, None] + c[rows] * u - s[rows] * v
            points_y = y[rows, None] + s[rows] * u + c[rows] * v
            supported[rows] = self.surface.covers(np.stack([points_x, points_y], axis=-1)).all(axis=1)
        return supported

    def placement_valid(self, size, x, y, yaw, clearance: float = 0.01) -> np.ndarray:
        """(M,) whether a box of `size` stands at (x, y, yaw) on the surface, clear of the obstacles by
        `clearance` (an exact oriented-box test, whatever the obstacles' orientation)."""
        x, y, yaw = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (x, y, yaw))
        size = np.asarray(size, dtype=float)
        free = np.ones(len(x), dtype=bool)
        if self.obstacles:
            c, s = np.cos(yaw), np.sin(yaw)
            axes = np.zeros((len(x), 3, 3))
            axes[:, 0, 0], axes[:, 0, 1], axes[:, 1, 0], axes[:, 1, 1], axes[:, 2, 2] = c, -s, s, c, 1.0
            centres = np.column_stack([x, y, np.full(len(x), self.surface_z + 0.5 * size[2])])
            for obstacle in self.obstacles:
                free &= ~boxes_overlap(
                    centres, axes, 0.5 * size, obstacle.centre, obstacle.axes, obstacle.half, margin=clearance
                )
        valid = free.copy()
        valid[free] = self.on_surface(size, x[free], y[free], yaw[free])
        return valid

    def support_extent(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower xy, upper xy) of all supports together."""
        return self.surface.extent()


# ------------------------------------------------------------------------------------------------
# Seam clearance in R*


class RegionClearance:
    """Where seam samples lie relative to R*, for one region array (see the module docstring, step 3).

    Precomputes, per distinct tool axis asked about, the positions of the similar poses and a KD-tree
    (L-infinity) of the blocked ones; `evaluate` is then vectorised over the samples.

    Args:
        poses: (N, 4, 4) the map's task-space poses.
        region: (N,) bool, R* membership.
        voxel_size: the grid step (m).
        axis_similarity_threshold: the guidance cone (dot product of tool axes).
    """

    def __init__(
        self, poses, region, voxel_size: float, axis_similarity_threshold: float = DEFAULT_AXIS_SIMILARITY_THRESHOLD
    ):
        poses = np.asarray(poses, dtype=float)
        self._positions = poses[:, :3, 3]
        self._axes = poses[:, :3, 2]
        self._region = np.asarray(region, dtype=bool)
        self._half = 0.5 * float(voxel_size)
        self._threshold = float(axis_similarity_threshold)
        self._lower = self._positions.min(axis=0) - self._half
        self._upper = self._positions.max(axis=0) + self._half
        self._origin = self._positions.min(axis=0)
        self._layers = {}

    def _layer(self, axis):
        key = tuple(np.round(axis, 6))
        if key not in self._layers:
            similar = self._axes @ np.asarray(axis) > self._threshold
            positions = self._positions[similar]
            blocked = ~self._region[similar]
            cells = np.round((positions - self._origin) / (2 * self._half)).astype(np.int64)
            unique_cells, inverse = np.unique(cells, axis=0, return_inverse=True)
            blocked_cell = np.zeros(len(unique_cells), dtype=bool)
            np.logical_or.at(blocked_cell, inverse.reshape(-1), blocked)
            centres = np.zeros((len(unique_cells), 3))
            centres[inverse.reshape(-1)] = positions
            all_tree = cKDTree(centres) if len(centres) else None
            # Same-layer (horizontal) distances: z stretched so that other layers are always farther.
            stretched = centres[blocked_cell] * [1.0, 1.0, _LAYER_STRETCH]
            blocked_tree = cKDTree(stretched) if blocked_cell.any() else None
            self._layers[key] = (all_tree, centres, blocked_cell, blocked_tree)
        return self._layers[key]

    def evaluate(self, X_WT) -> tuple[np.ndarray, np.ndarray]:
        """Per sample pose: (inside (M,) bool, clearance (M,) m; 0 where outside).

        The clearance is horizontal (L-infinity over x, y) within the sample's layer of voxels: how far
        the seam could shift on the table before it reaches a blocked voxel or the task-space edge.
        """
        X_WT = np.asarray(X_WT, dtype=float).reshape(-1, 4, 4)
        inside = np.zeros(len(X_WT), dtype=bool)
        clearance = np.zeros(len(X_WT))
        axes = np.round(X_WT[:, :3, 2], 6)
        for axis in np.unique(axes, axis=0):
            rows = np.flatnonzero(np.all(axes == axis, axis=1))
            p = X_WT[rows, :3, 3]
            all_tree, centres, blocked_cell, blocked_tree = self._layer(axis)
            if all_tree is None:
                continue
            distance, cell = all_tree.query(p, p=np.inf)
            contained = distance <= self._half + 1e-9
            ok = contained & ~blocked_cell[cell]
            margin = np.minimum(p[:, :2] - self._lower[:2], self._upper[:2] - p[:, :2]).min(axis=1)
            if blocked_tree is not None:
                query = np.column_stack([p[:, :2], centres[cell, 2] * _LAYER_STRETCH])
                blocked_distance, _ = blocked_tree.query(query, p=np.inf)
                margin = np.minimum(margin, blocked_distance - self._half)
            inside[rows] = ok
            clearance[rows] = np.where(ok, np.maximum(margin, 0.0), 0.0)
        return inside, clearance


def inside_box(points, size, X_WO, inflate: float = 0.0) -> np.ndarray:
    """(M,) whether world points lie inside the box of `size` at X_WO (bottom-face centre), grown by `inflate`."""
    X_WO = np.asarray(X_WO, dtype=float)
    p_O = (np.asarray(points, dtype=float).reshape(-1, 3) - X_WO[:3, 3]) @ X_WO[:3, :3]
    half = 0.5 * np.asarray(size, dtype=float)
    return (
        np.all(np.abs(p_O[:, :2]) <= half[:2] + inflate, axis=1)
        & (p_O[:, 2] >= -inflate)
        & (p_O[:, 2] <= 2.0 * half[2] + inflate)
    )


def object_occupied_poses(positions, removed, size, X_WO, inflate: float) -> np.ndarray:
    """(N,) the poses that left R* because of the object *and* whose voxel the object fills.

    A grid pose whose position lies inside the box, or within `inflate` (half a voxel) of its surface,
    puts the tool into or against the object; the weld itself approaches the seam from outside. Those
    voxels are the object, not a verdict on the seam, and scoring counts them as R* (the suggested seams
    are then checked by reproduction, see the tests).
    """
    mask = np.zeros(len(positions), dtype=bool)
    removed = np.asarray(removed, dtype=np.int64)
    if len(removed):
        mask[removed[inside_box(np.asarray(positions)[removed], size, X_WO, inflate)]] = True
    return mask


def seam_score(inside, clearance, required_margin: float) -> tuple[float, float, float]:
    """(fraction of samples inside R* with at least `required_margin`, smallest and mean clearance).

    The ranking key, compared lexicographically; all three only shrink when R* shrinks.
    """
    good = np.asarray(inside) & (np.asarray(clearance) >= required_margin - 1e-12)
    return float(good.mean()), float(np.min(clearance)), float(np.mean(clearance))


# ------------------------------------------------------------------------------------------------
# Suggestions


@dataclasses.dataclass
class PlacementSuggestion:
    """One suggested placement of the object.

    Attributes:
        X_WO: (4, 4) pose of the object frame (bottom-face centre) in the world.
        x, y, yaw_deg: the same placement as numbers (m, m, degrees).
        score: fraction of seam samples inside R* (updated for the object) with the required margin.
        margin: smallest clearance (m) of a seam sample to a blocked voxel or the task-space edge.
        mean_clearance: mean clearance (m) over the seam samples (the tie-breaker of the ranking).
        upper_bound: the object-free score (what the ranking bounded it by).
        num_removed: R* poses the object itself removed (`ObjectUpdate.removed`).
        seam_poses: (M, 4, 4) the TCP poses along the seam that were scored.
        standoff: the TCP's distance from the seam along the tool axis in `seam_poses` (m).
    """

    X_WO: np.ndarray
    x: float
    y: float
    yaw_deg: float
    score: float
    margin: float
    mean_clearance: float
    upper_bound: float
    num_removed: int
    seam_poses: np.ndarray = dataclasses.field(repr=False)
    standoff: float = DEFAULT_STANDOFF

    @property
    def seam_points(self) -> np.ndarray:
        """(M, 3) the scored points on the seam itself (world)."""
        return self.seam_poses[:, :3, 3] + self.standoff * self.seam_poses[:, :3, 2]

    def describe(self) -> str:
        return (
            f"x={self.x:+.3f} m  y={self.y:+.3f} m  yaw={self.yaw_deg:6.1f} deg  seam in R* "
            f"{100 * self.score:5.1f} %  margin {1000 * self.margin:5.1f} mm  "
            f"(object removes {self.num_removed} R* poses)"
        )

    def object_spec(self, size) -> str:
        """The ``--object`` argument of `glfd guide` that places a box of `size` here."""
        return (
            f"box:{size[0]:g},{size[1]:g},{size[2]:g}@{self.x:.4g},{self.y:.4g},"
            f"{float(self.X_WO[2, 3]):.4g},{self.yaw_deg:.4g}"
        )


@dataclasses.dataclass
class PlacementResult:
    """The ranked suggestions and how the search went.

    Attributes:
        suggestions: best first (at most `count`, mutually at least `min_separation` apart per yaw).
        num_candidates: grid placements that fit on the workbench.
        num_evaluated: candidates whose R* was updated for the object (exact score).
        exhaustive: True when the ranking is exact (the bound stopped the search).
        seconds: wall time.
    """

    suggestions: list
    num_candidates: int
    num_evaluated: int
    exhaustive: bool
    seconds: float

    def describe(self) -> str:
        lines = [
            f"{len(self.suggestions)} placement(s) from {self.num_candidates} candidates "
            f"({self.num_evaluated} evaluated with the object, "
            f"{'exact ranking' if self.exhaustive else 'evaluation cap reached'}, {self.seconds:.1f} s)"
        ]
        lines += [f"{rank}. {s.describe()}" for rank, s in enumerate(self.suggestions, start=1)]
        return "\n".join(lines)


def candidate_grid(
    workbench: Workbench,
    size,
    gha_map,
    step: float | None = None,
    yaws_deg=(0.0, 90.0, 180.0, 270.0),
    clearance: float = 0.01,
):
    """(x, y, yaw_rad) arrays of the placements on the workbench, inside the task space's xy extent."""
    step = float(step) if step is not None else 0.5 * gha_map.grid_resolution
    support_lower, support_upper = workbench.support_extent()
    positions = gha_map.positions
    lower = np.maximum(support_lower, positions[:, :2].min(axis=0))
    upper = np.minimum(support_upper, positions[:, :2].max(axis=0))
    per_axis = np.maximum(np.floor((upper - lower) / step + 1e-9) + 1, 0)  # floats: a tiny step must not allocate
    check_size(
        float(np.prod(per_axis)) * len(yaws_deg),
        MAX_PLACEMENT_CANDIDATES,
        f"placement candidates ({per_axis[0]:.3g} x {per_axis[1]:.3g} positions every {step:g} m "
        f"x {len(yaws_deg)} yaws)",
        "use a larger --step or --yaw-step",
    )
    xs = lower[0] + step * np.arange(int(math.floor((upper[0] - lower[0]) / step + 1e-9)) + 1)
    ys = lower[1] + step * np.arange(int(math.floor((upper[1] - lower[1]) / step + 1e-9)) + 1)
    X, Y, YAW = np.meshgrid(xs, ys, np.radians(np.asarray(yaws_deg, dtype=float)), indexing="ij")
    X, Y, YAW = X.ravel(), Y.ravel(), YAW.ravel()
    valid = workbench.placement_valid(size, X, Y, YAW, clearance)
    return X[valid], Y[valid], YAW[valid]


def candidate_yaws(step_deg: float) -> np.ndarray:
    """Yaws (degrees) every `step_deg` from 0 up to (not including) 360, refused when there are absurdly many."""
    step_deg = float(step_deg)
    if not (math.isfinite(step_deg) and 0.0 < step_deg <= 360.0):
        raise GlfdInputError(f"--yaw-step must be in (0, 360] degrees, got {step_deg}")
    check_size(360.0 / step_deg, MAX_PLACEMENT_CANDIDATES, f"--yaw-step {step_deg:g}: candidate yaws (360 deg / step)")
    return np.arange(0.0, 360.0 - 1e-9, step_deg)


def _select_diverse(order, x, y, yaw, count, min_separation):
    chosen = []
    for index in order:
        if all(
            abs(math.remainder(yaw[index] - yaw[other], 2 * math.pi)) > 1e-6
            or math.hypot(x[index] - x[other], y[index] - y[other]) >= min_separation - 1e-9
            for other in chosen
        ):
            chosen.append(index)
            if len(chosen) == count:
                break
    return chosen


def suggest_placements(
    gha_map,
    shape,
    seam: Seam,
    *,
    count: int = 5,
    tool_axis_O=None,
    standoff: float = DEFAULT_STANDOFF,
    required_margin: float | None = None,
    step: float | None = None,
    yaws_deg=(0.0, 90.0, 180.0, 270.0),
    clearance: float = 0.01,
    min_separation: float | None = None,
    spacing: float | None = None,
    max_evaluations: int = 40,
    workbench: Workbench | None = None,
    progress: bool = False,
) -> PlacementResult:
    """Ranks placements of a box on the workbench by how much of its seam lies inside R* with margin.

    Args:
        gha_map: a `GhaMap` with its scenario (objects are added to it and removed again).
        shape: the object, a pydrake Box (sizes LX, LY, LZ in its frame).
        seam: the seam endpoints in the object frame O (bottom-face centre, see the module docstring).
        count: how many suggestions to return.
        tool_axis_O: the tool z axis in O; default `seam_tool_axis_O` (bisector of the seam's faces).
        standoff: TCP distance from the seam along the tool axis (m).
        required_margin: clearance (m) a seam sample needs to count; default a quarter voxel.
        step: grid step of the x, y candidates (m); default half the map's grid step.
        yaws_deg: candidate yaws (degrees).
        clearance: distance (m) the object keeps from fixed obstacles (walls, the robot base).
        min_separation: suggestions with the same yaw are at least this far apart (m); default the
            map's grid step.
        spacing: seam sample spacing (m); default a fifth of the grid step.
        max_evaluations: cap on object updates (exact evaluations).
        workbench: a prebuilt `Workbench` of the map's scenario.
        progress: print one line per evaluation.

    Returns:
        The `PlacementResult`.
    """
    start = time.perf_counter()
    if gha_map.scenario is None:
        raise GlfdInputError("placement suggestions need the map's scenario (load the map with it)")
    size = box_sizes(shape)
    tool_axis_O = (
        seam_tool_axis_O(shape, seam)
        if tool_axis_O is None
        else (np.asarray(tool_axis_O, dtype=float) / np.linalg.norm(tool_axis_O))
    )
    voxel = gha_map.grid_resolution
    required_margin = 0.25 * voxel if required_margin is None else float(required_margin)
    min_separation = voxel if min_separation is None else float(min_separation)
    spacing = 0.2 * voxel if spacing is None else float(spacing)
    workbench = workbench or Workbench.from_scenario(gha_map.scenario)
    x, y, yaw = candidate_grid(workbench, size, gha_map, step, yaws_deg, clearance)
    X_WO = (
        np.stack([object_pose(a, b, c, workbench.surface_z) for a, b, c in zip(x, y, yaw)])
        if len(x)
        else np.zeros((0, 4, 4))
    )
    poses = [seam_poses(X, seam, tool_axis_O, standoff, spacing) for X in X_WO]
    free = RegionClearance(gha_map.poses, gha_map.region, voxel)
    bounds = np.array([seam_score(*free.evaluate(P), required_margin) for P in poses]).reshape(-1, 3)
    order = np.lexsort((-bounds[:, 2], -bounds[:, 1], -bounds[:, 0])) if len(bounds) else np.zeros(0, dtype=int)

    from pydrake.math import RigidTransform

    X_OC = RigidTransform([0.0, 0.0, 0.5 * size[2]])  # the Box's own frame is at its centre
    exact = {}
    removed_count = {}
    region_before = gha_map.region.copy()
    bound_valid = True
    exhaustive = True
    chosen = []
    for index in order:
        if len(chosen) == count:
            last = exact[chosen[-1]]
            if bound_valid and tuple(bounds[index]) <= last:
                break
        if len(exact) >= max_evaluations:
            exhaustive = False
            break
        name = "placement_candidate"
        update = gha_map.update_for_object(shape, RigidTransform(X_WO[index]) @ X_OC, name=name)
        try:
            if np.any(gha_map.region & ~region_before):
                bound_valid = False  # R* moved to another subspace: the object-free score is no bound
            occupied = object_occupied_poses(gha_map.positions, update.removed, size, X_WO[index], 0.5 * voxel)
            exact[index] = seam_score(
                *RegionClearance(gha_map.poses, gha_map.region | occupied, voxel).evaluate(poses[index]),
                required_margin,
            )
            removed_count[index] = len(update.removed)
        finally:
            gha_map.remove_object(name)
        if progress:
            print(
                f"  evaluated x={x[index]:+.3f} y={y[index]:+.3f} yaw={math.degrees(yaw[index]):.0f}: "
                f"{exact[index][0]:.3f} (bound {bounds[index][0]:.3f}) in {update.seconds:.2f} s",
                flush=True,
            )
        evaluated = sorted(exact, key=lambda i: exact[i], reverse=True)
        chosen = _select_diverse(evaluated, x, y, yaw, count, min_separation)
    else:
        exhaustive = bound_valid or len(exact) == len(order)
    if not bound_valid:
        exhaustive = len(exact) == len(order)
    suggestions = [
        PlacementSuggestion(
            X_WO=X_WO[i],
            x=float(x[i]),
            y=float(y[i]),
            yaw_deg=float(np.degrees(yaw[i])) % 360.0,
            score=exact[i][0],
            margin=exact[i][1],
            mean_clearance=exact[i][2],
            upper_bound=float(bounds[i][0]),
            num_removed=int(removed_count[i]),
            seam_poses=poses[i],
            standoff=float(standoff),
        )
        for i in chosen
    ]
    return PlacementResult(suggestions, int(len(x)), int(len(exact)), bool(exhaustive), time.perf_counter() - start)
