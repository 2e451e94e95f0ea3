"""What the certified collision checks know of one Drake shape, in the shape's own frame G.

A robot geometry is described three ways, each a sound statement about every point of the shape:

* its *support*: G contains the shape in C + (box + segment + disk + ball) (a Minkowski sum of a box with
  half extents along G's axes, a segment along G's z axis, a disk normal to z and a ball). Boxes,
  cylinders, capsules and spheres are exactly their support; ellipsoids and meshes are enclosed by a box.
  The support's half width along any direction is closed-form (`ShapeSupport.extent`), which gives exact
  slab distances to boxes and half-spaces;
* its *enclosing capsule* (a segment and a radius), for capsule-box and capsule-capsule distances;
* its *inscribed capsule*, inside the shape, for "certainly colliding" (None where there is none);
* its *extreme points*: finitely many points and a slack such that the largest value over the shape of
  any 1-Lipschitz convex function (a distance to a point or to a line) is at most its largest value over
  the points plus the slack -- the per-joint motion radii (`motion_bounds`) are computed from them.

An environment geometry is described by an oriented box that encloses it (a Box is its own), a box that
it encloses (for boxes and cylinders; None otherwise), or exactly as a half-space.

Meshes and convex shapes are taken by their convex hull, as Drake's distance queries take them.
"""

from __future__ import annotations

import dataclasses

import numpy as np

#: Samples on a cylinder's rim when its extreme points are listed; the slack covers the rest of the rim.
RIM_SAMPLES = 2048


@dataclasses.dataclass(frozen=True)
class ShapeSupport:
    """The set C + box(box_half) + segment(+-segment_half z) + disk(disk_radius, normal z) + ball(ball_radius).

    Attributes:
        center: (3,) C in the shape frame.
        box_half: (3,) half extents of the box part along the frame's axes.
        segment_half: half length of the segment part along z.
        disk_radius: radius of the disk part (normal z).
        ball_radius: radius of the ball part.
        exact: True where the set is the shape itself (not only an enclosure).
    """

    center: np.ndarray
    box_half: np.ndarray
    segment_half: float = 0.0
    disk_radius: float = 0.0
    ball_radius: float = 0.0
    exact: bool = True

    def extent(self, directions_G) -> np.ndarray:
        """(...,) half width of the set along unit directions (...,3) in G, about its centre C."""
        n = np.asarray(directions_G, dtype=float)
        along_z = np.abs(n[..., 2])
        across_z = np.sqrt(np.maximum(1.0 - along_z * along_z, 0.0))
        return np.abs(n) @ self.box_half + self.segment_half * along_z + self.disk_radius * across_z + self.ball_radius

    @property
    def bounding_radius(self) -> float:
        """Radius of a ball about C that contains the set."""
        if not self.box_half.any():
            return float(np.hypot(self.segment_half, self.disk_radius) + self.ball_radius)
        return float(np.linalg.norm(self.box_half) + np.hypot(self.segment_half, self.disk_radius) + self.ball_radius)


def _name(shape) -> str:
    return type(shape).__name__


def _hull_vertices(shape) -> np.ndarray:
    """(V,3) vertices of the convex hull of a Mesh or Convex shape, in its frame (scale applied)."""
    hull = shape.GetConvexHull()
    return np.array([hull.vertex(i) for i in range(hull.num_vertices())], dtype=float)


def shape_support(shape) -> ShapeSupport:
    """The `ShapeSupport` of a Drake shape (ValueError for shapes a robot geometry cannot be, e.g. HalfSpace)."""
    name = _name(shape)
    zero = np.zeros(3)
    if name == "Box":
        return ShapeSupport(zero, 0.5 * np.array([shape.width(), shape.depth(), shape.height()]))
    if name == "Cylinder":
        return ShapeSupport(zero, zero, segment_half=0.5 * shape.length(), disk_radius=shape.radius())
    if name == "Capsule":
        return ShapeSupport(zero, zero, segment_half=0.5 * shape.length(), ball_radius=shape.radius())
    if name == "Sphere":
        return ShapeSupport(zero, zero, ball_radius=shape.radius())
    if name == "Ellipsoid":
        return ShapeSupport(zero, np.array([shape.a(), shape.b(), shape.c()]), exact=False)
    if name in ("Mesh", "Convex"):
        vertices = _hull_vertices(shape)
        low, high = vertices.min(axis=0), vertices.max(axis=0)
        return ShapeSupport(0.5 * (low + high), 0.5 * (high - low), exact=False)
    raise ValueError(f"no support for Drake shape {name}")


def extreme_points(shape, rim_samples: int = RIM_SAMPLES) -> tuple[np.ndarray, float]:
    """(points (V,3) in G, slack): max over the shape of a 1-Lipschitz convex f <= max over points + slack.

    A convex function attains its maximum over a convex set at an extreme point. Box vertices, segment
    ends and the hull's vertices are listed exactly; a disk's rim is sampled at `rim_samples` points, each
    rim point within pi r / rim_samples of a sample (added to the slack, with the ball radius).
    """
    name = _name(shape)
    if name in ("Mesh", "Convex"):
        return _hull_vertices(shape), 0.0
    support = shape_support(shape)
    corners = np.array(np.meshgrid([-1.0, 1.0], [-1.0, 1.0], [-1.0, 1.0], indexing="ij")).reshape(3, -1).T
    points = support.center + corners * support.box_half  # (8,3), repeated points where half is 0
    points = np.unique(points, axis=0)
    ends = np.array([[0.0, 0.0, -support.segment_half], [0.0, 0.0, support.segment_half]])
    points = np.unique((points[:, None] + ends[None]).reshape(-1, 3), axis=0)
    slack = support.ball_radius
    if support.disk_radius > 0.0:
        angle = 2.0 * np.pi * np.arange(rim_samples) / rim_samples
        rim = support.disk_radius * np.stack([np.cos(angle), np.sin(angle), np.zeros_like(angle)], axis=1)
        points = (points[:, None] + rim[None]).reshape(-1, 3)
        slack += np.pi * support.disk_radius / rim_samples
    return points, float(slack)


def enclosing_capsule(shape) -> tuple[np.ndarray, float]:
    """(ends (2,3) in G, radius) of a capsule that contains the shape.

    Cylinders and capsules by their axis; a box by its longest axis and the half diagonal of the other
    two; a sphere or an ellipsoid by a ball; a hull by its longest bounding-box axis through the box's
    centre and the largest vertex distance from that segment.
    """
    name = _name(shape)
    if name in ("Cylinder", "Capsule"):
        half = 0.5 * shape.length()
        return np.array([[0.0, 0.0, -half], [0.0, 0.0, half]]), float(shape.radius())
    if name == "Sphere":
        return np.zeros((2, 3)), float(shape.radius())
    if name == "Ellipsoid":
        return np.zeros((2, 3)), float(max(shape.a(), shape.b(), shape.c()))
    if name == "Box":
        half = 0.5 * np.array([shape.width(), shape.depth(), shape.height()])
        axis = int(np.argmax(half))
        ends = np.zeros((2, 3))
        ends[0, axis], ends[1, axis] = -half[axis], half[axis]
        return ends, float(np.linalg.norm(np.delete(half, axis)))
    if name in ("Mesh", "Convex"):
        from glfd_drake.collision.distance_kernels import point_segment_distance

        vertices = _hull_vertices(shape)
        support = shape_support(shape)
        axis = int(np.argmax(support.box_half))
        ends = np.array([support.center, support.center])
        ends[0, axis] -= support.box_half[axis]
        ends[1, axis] += support.box_half[axis]
        radius = point_segment_distance(vertices, ends[0], ends[1]).max()
        return ends, float(radius)
    raise ValueError(f"no enclosing capsule for Drake shape {name}")


def inscribed_capsule(shape) -> tuple[np.ndarray, float] | None:
    """(ends (2,3) in G, radius) of a capsule inside the shape, or None (ellipsoids, hulls: never certain)."""
    name = _name(shape)
    if name == "Cylinder":
        half, radius = 0.5 * shape.length(), shape.radius()
        inner = max(half - radius, 0.0)
        return np.array([[0.0, 0.0, -inner], [0.0, 0.0, inner]]), float(min(half, radius))
    if name == "Capsule":
        half = 0.5 * shape.length()
        return np.array([[0.0, 0.0, -half], [0.0, 0.0, half]]), float(shape.radius())
    if name == "Sphere":
        return np.zeros((2, 3)), float(shape.radius())
    if name == "Box":
        half = 0.5 * np.array([shape.width(), shape.depth(), shape.height()])
        axis = int(np.argmax(half))
        smallest = float(half.min())
        ends = np.zeros((2, 3))
        ends[0, axis], ends[1, axis] = -(half[axis] - smallest), half[axis] - smallest
        return ends, smallest
    return None


@dataclasses.dataclass(frozen=True)
class EnvironmentBound:
    """An environment geometry as the clearance bounds see it, in its frame G.

    Attributes:
        kind: "box" (an oriented box encloses the shape) or "halfspace" (the shape is z <= 0 in G).
        center: (3,) centre of the enclosing box in G.
        half: (3,) its half extents (zeros for a half-space).
        inner_half: (3,) half extents of a box about the same centre inside the shape, or None.
    """

    kind: str
    center: np.ndarray
    half: np.ndarray
    inner_half: np.ndarray | None


def environment_bound(shape) -> EnvironmentBound:
    """The `EnvironmentBound` of a Drake shape (ValueError for shapes without one)."""
    name = _name(shape)
    zero = np.zeros(3)
    if name == "HalfSpace":
        return EnvironmentBound("halfspace", zero, zero, None)
    if name == "Box":
        half = 0.5 * np.array([shape.width(), shape.depth(), shape.height()])
        return EnvironmentBound("box", zero, half, half)
    if name == "Cylinder":
        r, h = shape.radius(), 0.5 * shape.length()
        return EnvironmentBound("box", zero, np.array([r, r, h]), np.array([r / np.sqrt(2.0), r / np.sqrt(2.0), h]))
    if name == "Capsule":
        r, h = shape.radius(), 0.5 * shape.length()
        return EnvironmentBound("box", zero, np.array([r, r, h + r]), np.array([r / np.sqrt(2.0), r / np.sqrt(2.0), h]))
    if name == "Sphere":
        r = shape.radius()
        return EnvironmentBound("box", zero, np.full(3, r), np.full(3, r / np.sqrt(3.0)))
    if name == "Ellipsoid":
        half = np.array([shape.a(), shape.b(), shape.c()])
        return EnvironmentBound("box", zero, half, half / np.sqrt(3.0))
    if name in ("Mesh", "Convex"):
        support = shape_support(shape)
        return EnvironmentBound("box", support.center, support.box_half, None)
    raise ValueError(f"no environment bound for Drake shape {name}")
