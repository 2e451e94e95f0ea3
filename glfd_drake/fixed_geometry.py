"""The scene's fixed geometry as oriented boxes: the work surface (in pieces, at any height), the obstacles,
and an exact box-box overlap test.

Everything welded to the world (table, walls, fixtures, the robot's base) is read from the scenario's plant
as `OrientedBox` es: a `Box` exactly, any other shape (cylinder, capsule, sphere, ellipsoid, a mesh's convex
hull) by its bounding box in its own frame, so a box turned 35 degrees blocks its own footprint, not its
world-aligned bounds.
The work surface (`WorkSurface`) is the set of upward faces of the model the scenario names as its
workbench (``scenario.workbench``) that lie at that model's highest level: one piece on a plain table,
several around a notch.

Placement (`experiments.placement`), the user study (which places people at the bench), the Sawyer's
default place (`sawyer_model.sawyer_base_pose`) and the validation's wall read the cell through here.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from glfd_drake.errors import GlfdInputError

#: Two faces within this height (m) of each other count as one work-surface level.
SURFACE_LEVEL_TOLERANCE = 2e-3
#: A face counts as horizontal when its normal is within this angle (rad) of world z.
_HORIZONTAL_TOLERANCE = math.radians(1.0)


@dataclasses.dataclass(frozen=True)
class OrientedBox:
    """A box of fixed geometry in the world.

    Attributes:
        name: "model::body" of the geometry's body, for messages.
        model: its model instance's name.
        X_WB: (4, 4) pose of the box's centre and axes in the world.
        half: (3,) half sizes along the box's axes.
        exact: True for a Box geometry, False for the bounding box of another shape.
    """

    name: str
    model: str
    X_WB: np.ndarray
    half: np.ndarray
    exact: bool = True

    @property
    def centre(self) -> np.ndarray:
        return self.X_WB[:3, 3]

    @property
    def axes(self) -> np.ndarray:
        """(3, 3) the box's axes as columns, in the world."""
        return self.X_WB[:3, :3]

    def corners(self) -> np.ndarray:
        """(8, 3) world corners."""
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
        return self.centre + (signs * self.half) @ self.axes.T

    @property
    def top(self) -> float:
        return float(self.corners()[:, 2].max())

    @property
    def bottom(self) -> float:
        return float(self.corners()[:, 2].min())

    def vertical_axis(self) -> int | None:
        """Index of the box axis along world z (either sign), or None when the box is tilted."""
        cosines = np.abs(self.axes[2, :])
        best = int(np.argmax(cosines))
        return best if cosines[best] >= math.cos(_HORIZONTAL_TOLERANCE) else None

    def top_face_xy(self) -> np.ndarray:
        """(4, 2) world xy corners of the upward face, counter-clockwise (the box must stand upright)."""
        axis = self.vertical_axis()
        if axis is None:
            raise GlfdInputError(f"{self.name}: the box is tilted; it has no horizontal top face")
        u, v = [k for k in range(3) if k != axis]
        a, b = self.axes[:2, u] * self.half[u], self.axes[:2, v] * self.half[v]
        c = self.centre[:2]
        corners = np.array([c - a - b, c + a - b, c + a + b, c - a + b])
        (ax, ay), (bx, by) = corners[1] - corners[0], corners[2] - corners[0]
        if ax * by - ay * bx < 0:
            corners = corners[::-1]
        return corners


def _shape_bounding_box(shape) -> tuple[np.ndarray, np.ndarray, bool] | None:
    """(centre and half sizes of the shape's bounding box in its own frame, whether that box is the shape);
    None for a shape with no finite box (a half space)."""
    from pydrake.geometry import Box, Capsule, Convex, Cylinder, Ellipsoid, Mesh, Sphere

    centre = np.zeros(3)
    if isinstance(shape, Box):
        return centre, 0.5 * np.array([shape.width(), shape.depth(), shape.height()]), True
    if isinstance(shape, Cylinder):
        return centre, np.array([shape.radius(), shape.radius(), 0.5 * shape.length()]), False
    if isinstance(shape, Capsule):
        return centre, np.array([shape.radius(), shape.radius(), 0.5 * shape.length() + shape.radius()]), False
    if isinstance(shape, Sphere):
        return centre, np.full(3, shape.radius()), False
    if isinstance(shape, Ellipsoid):
        return centre, np.array([shape.a(), shape.b(), shape.c()]), False
    if isinstance(shape, (Mesh, Convex)):  # the box around its convex hull (Drake scales the vertices)
        hull = shape.GetConvexHull()
        vertices = np.array([hull.vertex(i) for i in range(hull.num_vertices())])
        lower, upper = vertices.min(axis=0), vertices.max(axis=0)
        return 0.5 * (lower + upper), 0.5 * (upper - lower), False
    return None


def fixed_boxes(scenario, robot_diagram=None) -> list[OrientedBox]:
    """Every collision geometry of the bodies welded to the world, as oriented boxes (a mesh by the box
    around its convex hull; a half space, which has no box, is left out).

    Args:
        scenario: the scenario.
        robot_diagram: its `make_robot_diagram` (built here when None).
    """
    from glfd_drake.scenario import make_robot_diagram

    robot_diagram = robot_diagram if robot_diagram is not None else make_robot_diagram(scenario)
    plant = robot_diagram.plant()
    inspector = robot_diagram.scene_graph().model_inspector()
    context = plant.CreateDefaultContext()
    boxes = []
    for body in plant.GetBodiesWeldedTo(plant.world_body()):
        if body.index() == plant.world_body().index():
            continue
        model = plant.GetModelInstanceName(body.model_instance())
        X_WBody = plant.EvalBodyPoseInWorld(context, body).GetAsMatrix4()
        for geometry_id in plant.GetCollisionGeometriesForBody(body):
            bounding = _shape_bounding_box(inspector.GetShape(geometry_id))
            if bounding is None:
                continue
            centre, half, exact = bounding
            X_WG = X_WBody @ inspector.GetPoseInFrame(geometry_id).GetAsMatrix4()
            X_WG[:3, 3] += X_WG[:3, :3] @ centre
            boxes.append(OrientedBox(f"{model}::{body.name()}", model, X_WG, half, exact))
    return boxes


def boxes_overlap(centre_a, axes_a, half_a, centre_b, axes_b, half_b, margin: float = 0.0) -> np.ndarray:
    """Whether oriented boxes overlap (separating-axis test over the 15 candidate axes), broadcast over
    leading dimensions: centres (..., 3), axes (..., 3, 3) as columns, half sizes (..., 3).

    Boxes that only touch, or are farther apart than `margin` along some axis, do not overlap.
    """
    centre_a, centre_b = np.asarray(centre_a, float), np.asarray(centre_b, float)
    axes_a, axes_b = np.asarray(axes_a, float), np.asarray(axes_b, float)
    half_a, half_b = np.asarray(half_a, float), np.asarray(half_b, float)
    offset = centre_b - centre_a
    candidates = [axes_a[..., :, k] for k in range(3)] + [axes_b[..., :, k] for k in range(3)]
    for i in range(3):
        for j in range(3):
            candidates.append(np.cross(axes_a[..., :, i], axes_b[..., :, j]))
    separated = np.zeros(np.broadcast_shapes(offset.shape[:-1], axes_a.shape[:-2], axes_b.shape[:-2]), dtype=bool)
    for axis in candidates:
        length = np.linalg.norm(axis, axis=-1)
        usable = length > 1e-9  # parallel edge pairs give no axis; a face axis covers them
        unit = axis / np.where(usable, length, 1.0)[..., None]
        radius_a = np.sum(half_a * np.abs(np.einsum("...ik,...i->...k", axes_a, unit)), axis=-1)
        radius_b = np.sum(half_b * np.abs(np.einsum("...ik,...i->...k", axes_b, unit)), axis=-1)
        distance = np.abs(np.sum(offset * unit, axis=-1))
        separated |= usable & (distance >= radius_a + radius_b + margin - 1e-12)
    return ~separated


@dataclasses.dataclass(frozen=True)
class WorkSurface:
    """The work surface: the upward faces of the workbench model at its highest level.

    Attributes:
        height: world z (m) of the surface.
        pieces: the `OrientedBox` es whose top faces make it (one on a plain table, several around a notch).
        X_WBench: (4, 4) pose of the workbench body that holds the first piece (its axes are the bench's).
        far_direction: (2,) unit world xy direction from the robot's base toward the surface's centre:
            "away from the robot", the demonstrator's side of the bench.
    """

    height: float
    pieces: tuple
    X_WBench: np.ndarray
    far_direction: np.ndarray

    def piece_polygons(self) -> np.ndarray:
        """(S, 4, 2) counter-clockwise world xy corners of each piece's top face."""
        return np.stack([piece.top_face_xy() for piece in self.pieces])

    def extent(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower xy, upper xy) of all pieces together, world-aligned."""
        corners = self.piece_polygons().reshape(-1, 2)
        return corners.min(axis=0), corners.max(axis=0)

    def bench_extent(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower xy, upper xy) of all pieces together in the bench body's frame."""
        corners = self.piece_polygons().reshape(-1, 2)
        local = (corners - self.X_WBench[:2, 3]) @ self.X_WBench[:2, :2]
        return local.min(axis=0), local.max(axis=0)

    def centre(self) -> np.ndarray:
        """(2,) world xy centre of the pieces' extent in the bench frame."""
        lower, upper = self.bench_extent()
        return self.X_WBench[:2, 3] + self.X_WBench[:2, :2] @ (0.5 * (lower + upper))

    def reach_along_far_direction(self) -> float:
        """How far (m) the surface extends from `centre` along `far_direction` (to its far edge)."""
        corners = self.piece_polygons().reshape(-1, 2)
        return float(((corners - self.centre()) @ self.far_direction).max())

    def covers(self, points_xy) -> np.ndarray:
        """(...,) whether each world xy point lies on some piece (edges included)."""
        points = np.asarray(points_xy, dtype=float)
        inside = np.zeros(points.shape[:-1], dtype=bool)
        for polygon in self.piece_polygons():
            edges = np.roll(polygon, -1, axis=0) - polygon
            relative = points[..., None, :] - polygon
            cross = edges[:, 0] * relative[..., 1] - edges[:, 1] * relative[..., 0]
            inside |= np.all(cross >= -1e-9, axis=-1)
        return inside


def work_surface(scenario, boxes=None, robot_diagram=None) -> WorkSurface:
    """The scenario's work surface (see `WorkSurface`), from the model named ``scenario.workbench``.

    Raises:
        GlfdInputError: when the scene has no such model, or it has no upright box whose top is its highest.
    """
    from glfd_drake.scenario import make_robot_diagram

    robot_diagram = robot_diagram if robot_diagram is not None else make_robot_diagram(scenario)
    boxes = fixed_boxes(scenario, robot_diagram) if boxes is None else boxes
    name = getattr(scenario, "workbench", "workbench")
    candidates = [box for box in boxes if box.model == name and box.exact and box.vertical_axis() is not None]
    where = scenario.path if scenario.path is not None else "<scenario>"
    if not candidates:
        models = sorted({box.model for box in boxes})
        raise GlfdInputError(
            f"{where}: scenario.workbench '{name}' names no fixed model with an upright box (the work surface); "
            f"fixed models: {models}"
        )
    height = max(box.top for box in candidates)
    pieces = tuple(box for box in candidates if abs(box.top - height) <= SURFACE_LEVEL_TOLERANCE)
    plant = robot_diagram.plant()
    body = plant.GetBodyByName(pieces[0].name.split("::", 1)[1], plant.GetModelInstanceByName(name))
    X_WBench = plant.EvalBodyPoseInWorld(plant.CreateDefaultContext(), body).GetAsMatrix4()
    base = plant.GetFrameByName("base_link", robot_diagram.robot_model_instance)
    p_W_base = base.CalcPoseInWorld(plant.CreateDefaultContext()).translation()[:2]
    surface = WorkSurface(float(height), pieces, X_WBench, np.array([1.0, 0.0]))
    away = surface.centre() - p_W_base
    if np.linalg.norm(away) < 1e-9:  # the robot stands at the bench's centre: the bench's own x
        away = X_WBench[:2, 0]
    return dataclasses.replace(surface, far_direction=away / np.linalg.norm(away))
