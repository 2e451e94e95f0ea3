"""What "reproducible" means: `ReproductionThresholds` and the numbers they resolve to.

Apart from the verification because the thresholds are a user-facing setting (the CLI, the
experiments) whose defaults come from the map and the robot (epsilon, ball radius, grid step, tilt).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from glfd_drake.reproduction.robot import ReproductionRobot


@dataclass(frozen=True)
class ReproductionThresholds:
    """What "reproducible" means. A trajectory is reproducible when no sample fails any of these.

    Attributes:
        max_joint_step: bound (rad, L-infinity over the joints) on the configuration change between
            consecutive samples. None = the map's epsilon (1.0 rad by default): the epsilon-GHA map joins
            every two neighbouring R* poses (positions within the ball radius r, orientations within the
            map's neighbour angle) by configurations within epsilon and a certified collision-free motion
            (`map.region_guarantee: neighbours`, the default; `glfd_drake.gha.region_consistency`), so a
            motion that follows the map never needs a larger step between samples that close. A step above it
            is a `large_configuration_change` (a wrist flip, an elbow switch, a 2pi wrap forced by a joint
            limit). The bound never grows with the samples' spacing: samples farther apart than
            `densify_spacing_m` (or turned by more than `densify_angle_rad`) are checked along poses
            interpolated between them (`reproduction.densification`), so a 3 rad jump is a large
            configuration change however far apart its samples are.
        densify_spacing_m: largest position step (m) between two samples checked directly; None = half the
            map's ball radius.
        densify_angle_rad: largest tool rotation (rad) between two samples checked directly; None = half
            the smallest tilt angle of the scenario's orientation set.
        velocity_scale: joint speeds |dq|/dt must stay at or below this fraction of the robot's velocity
            limits (UR5: pi rad/s on every joint); otherwise `velocity_limit`.
        max_tracking_error_m: FK of the configuration vs the target, position (default 1 mm).
        max_tracking_error_rad: same, rotation angle (default 0.5 degree).
        region_tolerance_m: a pose is inside R* when one of its k nearest R* poses lies within this
            distance; None = the map's grid resolution (its position step).
        region_tolerance_rad: ... and within this angle between tool axes; None = 0.6 x the smallest tilt
            angle of the scenario's orientation set (27 degrees for the default 45 degree tilts: a pose
            halfway between two R* orientations counts as inside).
        require_inside_region: whether `outside_region` counts as a failure (it is the map's
            guarantee that is missing, not necessarily a bad motion).
        check_collisions: whether to re-check collisions: every sample's configuration and every straight
            joint motion between consecutive samples, certified (free at every configuration along it,
            `glfd_drake.collision`), as the map's own edges are.
    """

    max_joint_step: float | None = None
    densify_spacing_m: float | None = None
    densify_angle_rad: float | None = None
    velocity_scale: float = 1.0
    max_tracking_error_m: float = 1.0e-3
    max_tracking_error_rad: float = math.radians(0.5)
    region_tolerance_m: float | None = None
    region_tolerance_rad: float | None = None
    require_inside_region: bool = True
    check_collisions: bool = True


def resolved_thresholds(thresholds: ReproductionThresholds, robot: ReproductionRobot, gha_map=None) -> dict:
    """The thresholds with every None replaced by the number it stands for."""
    grid = getattr(gha_map, "grid_resolution", None) if gha_map is not None else None
    ball_radius = float(_map_parameter(gha_map, "ball_radius", robot.ball_radius))
    return {
        "max_joint_step": float(
            thresholds.max_joint_step if thresholds.max_joint_step is not None else _map_epsilon(gha_map, robot)
        ),
        "ball_radius": ball_radius,
        "densify_spacing_m": float(
            thresholds.densify_spacing_m if thresholds.densify_spacing_m is not None else 0.5 * ball_radius
        ),
        "densify_angle_rad": float(
            thresholds.densify_angle_rad if thresholds.densify_angle_rad is not None else 0.5 * robot.min_tilt_rad
        ),
        "velocity_scale": float(thresholds.velocity_scale),
        "max_tracking_error_m": float(thresholds.max_tracking_error_m),
        "max_tracking_error_rad": float(thresholds.max_tracking_error_rad),
        "region_tolerance_m": None
        if grid is None and thresholds.region_tolerance_m is None
        else float(thresholds.region_tolerance_m if thresholds.region_tolerance_m is not None else grid),
        "region_tolerance_rad": float(
            thresholds.region_tolerance_rad if thresholds.region_tolerance_rad is not None else 0.6 * robot.min_tilt_rad
        ),
        "require_inside_region": bool(thresholds.require_inside_region),
        "check_collisions": bool(thresholds.check_collisions and robot.collision_checker is not None),
    }


def _map_parameter(gha_map, name, default):
    """A map parameter (`epsilon`, `ball_radius`) from the map's metadata, else `default`."""
    metadata = getattr(gha_map, "metadata", None) or {}
    parameters = metadata.get("map_params")
    if isinstance(parameters, dict) and name in parameters:
        return float(parameters[name])
    return default


def _map_epsilon(gha_map, robot):
    return _map_parameter(gha_map, "epsilon", robot.epsilon)
