"""The synthetic participants' habits: where they put the box and how they hold the torch.

All numbers are drawn per participant from a `numpy.random.Generator` seeded with (seed, participant
index), so a participant does the same in any study size:

* *Placement* (`draw_participant`): a style -- "front" (p 0.5: in front of the demonstrator, about 0.3 m
  from the far edge, sigma 6 cm in x, 10 cm in y), "middle" (p 0.25: the middle of the bench, sigma 8/12
  cm) or "anywhere" (p 0.25: uniform on the bench). The marked edge faces the demonstrator (p 0.6), runs
  across their view (p 0.2) or faces the robot (p 0.2); every placement adds 6 degrees of yaw noise.
  Placements that do not fit (off the bench, into the wall or the robot base: `Workbench`) are redrawn
  (`attempt._Study.draw_placement`); a placement is snapped to 1 cm / 5 degrees (`_snap`: about how
  precisely a box is put down).
* *Tool habits* (`_Technique`): work angle (tilt toward the object) 25-50 degrees (p 0.7) or an upright
  torch 0-15 degrees (p 0.3); travel (push) angle N(10, 7) degrees; roll N(0, 20) degrees; right-handed
  people (p 0.85) weld from their left to their right.
* *Hand and eye*: weld speed, standoff, wander and tremor (used by `hand_motion`), perception error,
  caution and patience (used by `guided_screen` and `guided`).

The demonstrator stands at the far end of the scene's bench, facing the robot (the bench's far direction,
`fixed_geometry.WorkSurface.far_direction`: world +x on the default bench), so "in front of me" means near
that edge.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from glfd_drake.experiments.placement import Workbench

_PLACEMENT_SNAP_M = 0.01
_PLACEMENT_SNAP_DEG = 5.0


@dataclasses.dataclass(frozen=True)
class Participant:
    """One synthetic demonstrator's habits (distributions: this module's, `hand_motion`'s and `guided`'s docstrings)."""

    index: int
    placement_style: str
    preferred_xy: tuple
    placement_sigma: tuple
    preferred_yaw_deg: float
    work_angle_deg: float
    travel_angle_deg: float
    roll_deg: float
    right_handed: bool
    speed: float
    standoff: float
    wander_m: float
    wander_rad: float
    tremor_m: float
    tremor_hz: float
    perception_sigma: float
    caution_voxels: float
    patience: int

    def to_dict(self) -> dict:
        data = dataclasses.asdict(self)
        data["placement_sigma"] = None if math.isinf(self.placement_sigma[0]) else list(self.placement_sigma)
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in data.items()}


def _seam_facing_yaw_deg(tool_axis_O, toward_xy=(1.0, 0.0)) -> float:
    """Yaw that turns the seam's outward side normal toward the world direction `toward_xy` (the demonstrator)."""
    outward = -np.asarray(tool_axis_O, dtype=float)
    facing = float(np.degrees(np.arctan2(toward_xy[1], toward_xy[0])))
    return facing - float(np.degrees(np.arctan2(outward[1], outward[0]))) if np.hypot(*outward[:2]) > 1e-9 else facing


def draw_participant(rng: np.random.Generator, index: int, workbench: Workbench, tool_axis_O) -> Participant:
    """Draws one participant's habits."""
    surface = workbench.surface
    middle, far = surface.centre(), surface.far_direction
    style = rng.choice(["front", "middle", "anywhere"], p=[0.5, 0.25, 0.25])
    if style == "front":
        centre, sigma = middle + (surface.reach_along_far_direction() - 0.30) * far, (0.06, 0.10)
    elif style == "middle":
        centre, sigma = middle, (0.08, 0.12)
    else:
        centre, sigma = middle, (np.inf, np.inf)
    facing = _seam_facing_yaw_deg(tool_axis_O, far)
    yaw = facing + rng.choice([0.0, 90.0, -180.0], p=[0.6, 0.2, 0.2])
    upright = rng.random() < 0.3
    return Participant(
        index=index,
        placement_style=str(style),
        preferred_xy=tuple(float(c) for c in centre),
        placement_sigma=tuple(float(s) for s in sigma),
        preferred_yaw_deg=float(yaw % 360.0),
        work_angle_deg=float(rng.uniform(0.0, 15.0) if upright else rng.uniform(25.0, 50.0)),
        travel_angle_deg=float(rng.normal(10.0, 7.0)),
        roll_deg=float(rng.normal(0.0, 20.0)),
        right_handed=bool(rng.random() < 0.85),
        speed=float(rng.uniform(0.02, 0.06)),
        standoff=float(rng.uniform(0.012, 0.020)),
        wander_m=float(rng.uniform(0.001, 0.004)),
        wander_rad=float(np.radians(rng.uniform(1.0, 4.0))),
        tremor_m=float(rng.uniform(0.001, 0.003)),
        tremor_hz=float(rng.uniform(8.0, 12.0)),
        perception_sigma=float(rng.uniform(0.003, 0.010)),
        caution_voxels=float(rng.uniform(0.0, 0.25)),
        patience=int(rng.integers(3, 7)),
    )


@dataclasses.dataclass(frozen=True)
class _Technique:
    """How the torch is held: the person's habit, or what they changed it to (angles in degrees)."""

    work_angle_deg: float
    travel_angle_deg: float
    roll_deg: float


def _snap(x, y, yaw_deg):
    """The placement as a person puts the box down (1 cm, 5 degrees); also the key of its R* update."""
    return (
        round(round(x / _PLACEMENT_SNAP_M) * _PLACEMENT_SNAP_M, 6),
        round(round(y / _PLACEMENT_SNAP_M) * _PLACEMENT_SNAP_M, 6),
        float((round(yaw_deg / _PLACEMENT_SNAP_DEG) * _PLACEMENT_SNAP_DEG) % 360.0),
    )
