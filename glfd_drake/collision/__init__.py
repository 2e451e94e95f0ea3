"""Certified collision checks of a UR arm: configurations, and straight joint motions free at every point.

Used by the map build and its object updates (`glfd_drake.gha`), the reproduction's verification and the
ladder-graph baseline (`glfd_drake.reproduction`), and through them the `GhaIkController` and placement
scoring. One module per concept, each importing only those above it:

- `distance_kernels`: exact vectorised segment-box, segment-segment and point-segment distances.
- `shape_bounds`: what the checks know of one Drake shape (support, enclosing and inscribed capsules,
  extreme points; the bounding box of an environment shape).
- `geometry_model`: `CollisionGeometryModel`, the checker's robot and environment geometry and the pairs it
  checks (filters, padding), with the DH frame each robot geometry is fixed in; `dh_frames`.
- `motion_bounds`: per-joint radii derived from the geometry (`joint_radii`) and `MotionBounds`: how far a
  pair's distance (or slab gap) can change along a straight joint motion.
- `clearance`: `ClearanceBounds` (sound lower bounds of every pair's clearance, numpy) and
  `DrakePairDistances` (Drake's exact distances where the bounds cannot decide).
- `certified_motion`: `CertifiedMotionChecker` -- adaptive dynamic collision checking (Schwarzer, Saha and
  Latombe, IEEE T-RO 2005) of many motions at once, and configuration checks decided by the bounds first.
"""

from glfd_drake.collision.certified_motion import DEFAULT_RESOLUTION, CertifiedMotionChecker, SegmentCertificates
from glfd_drake.collision.clearance import CERTIFICATE_MARGIN

__all__ = ["CERTIFICATE_MARGIN", "DEFAULT_RESOLUTION", "CertifiedMotionChecker", "SegmentCertificates"]
