"""TeleopPoseSource: demonstrate without a tracker; the tool pose from Meshcat sliders, keys and gamepad."""

from __future__ import annotations

import math

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.systems.framework import EventStatus

from glfd_drake.kinematics.poses import as_rigid_transform
from glfd_drake.systems.pose_sources.base import DemoPoseSource, PoseSample

__all__ = ["TeleopPoseSource"]

# Drake's MeshcatPoseSliders keyboard layout, so Drake users' fingers already know it:
# roll Q/E, pitch S/W, yaw A/D, x J/L, y K/I, z U/O (decrement/increment).
_TELEOP_AXES = ("x", "y", "z", "roll", "pitch", "yaw")
_TELEOP_DECREMENT_KEYS = ("KeyJ", "KeyK", "KeyU", "KeyQ", "KeyS", "KeyA")
_TELEOP_INCREMENT_KEYS = ("KeyL", "KeyI", "KeyO", "KeyE", "KeyW", "KeyD")


class TeleopPoseSource(DemoPoseSource, kind="teleop"):
    """Demonstrate without a tracker: the tool pose from Meshcat sliders, keyboard and gamepad.

    Six sliders (x, y, z in metres; roll, pitch, yaw in degrees, Drake's `RollPitchYaw`: R = Rz(yaw) Ry(pitch)
    Rx(roll)) set the pose. With ``keyboard=True`` each slider also steps with a key (Drake's
    `MeshcatPoseSliders` layout: x J/L, y K/I, z U/O, roll Q/E, pitch S/W, yaw A/D). A ``Reset tool pose``
    button (key H) returns to the initial pose. With ``gamepad=True`` a browser gamepad (Meshcat's
    `GetGamepad`, standard mapping) moves the tool at a rate: left stick x/y, right stick vertical z, right
    stick horizontal yaw, d-pad left/right roll, d-pad up/down pitch; the sliders follow.

    The pose lives in declared discrete state [x, y, z (m), roll, pitch, yaw (deg), the six slider values last
    seen, reset clicks, t_sample], updated in a periodic discrete update (and at initialization) that reads
    Meshcat. ``valid`` is always true.
    """

    def __init__(
        self,
        meshcat,
        X_WT_initial=None,
        period: float = 1.0 / 60.0,
        position_lower=(-1.5, -1.5, -0.5),
        position_upper=(1.5, 1.5, 2.0),
        position_step: float = 0.005,
        angle_step_deg: float = 1.0,
        keyboard: bool = True,
        gamepad: bool = True,
        gamepad_linear_speed: float = 0.15,
        gamepad_angular_speed_deg: float = 45.0,
        gamepad_deadzone: float = 0.15,
        name_prefix: str = "Tool",
    ):
        """
        Args:
            meshcat: the `pydrake.geometry.Meshcat` to add the controls to.
            X_WT_initial: initial tool pose (RigidTransform or (4,4); default 0.5 m above the origin, tool z
                down).
            period: slider/gamepad polling period in seconds.
            position_lower, position_upper: slider ranges of x, y, z (m).
            position_step, angle_step_deg: slider (and key) increments.
            keyboard: bind keys to the sliders.
            gamepad: integrate gamepad sticks as velocities.
            gamepad_linear_speed, gamepad_angular_speed_deg: full-stick rates (m/s, deg/s).
            gamepad_deadzone: stick values below this magnitude are ignored (sticks never rest at exactly 0).
            name_prefix: slider label prefix, so several controls can share one Meshcat.
        """
        self._meshcat = meshcat
        if X_WT_initial is None:
            X_WT_initial = RigidTransform(RotationMatrix.MakeXRotation(math.pi), [0.0, 0.0, 0.5])
        X_WT_initial = as_rigid_transform(X_WT_initial)
        rpy = RollPitchYaw(X_WT_initial.rotation()).vector()
        self._initial = np.concatenate([X_WT_initial.translation(), rpy])
        self._lower = np.concatenate([np.asarray(position_lower, float), np.full(3, -180.0)])
        self._upper = np.concatenate([np.asarray(position_upper, float), np.full(3, 180.0)])
        self._steps = np.array([position_step] * 3 + [angle_step_deg] * 3, dtype=float)
        self._period = float(period)
        self._gamepad = bool(gamepad)
        self._gamepad_rates = np.array([gamepad_linear_speed] * 3 + [gamepad_angular_speed_deg] * 3)
        self._gamepad_deadzone = float(gamepad_deadzone)
        units = ("m", "m", "m", "deg", "deg", "deg")
        self._slider_names = tuple(f"{name_prefix} {axis} [{unit}]" for axis, unit in zip(_TELEOP_AXES, units))
        self._reset_button = f"Reset {name_prefix.lower()} pose"
        for k, name in enumerate(self._slider_names):
            keys = (_TELEOP_DECREMENT_KEYS[k], _TELEOP_INCREMENT_KEYS[k]) if keyboard else ("", "")
            meshcat.AddSlider(
                name,
                self._lower[k],
                self._upper[k],
                self._steps[k],
                self._to_slider_units(self._initial)[k],
                keys[0],
                keys[1],
            )
        meshcat.AddButton(self._reset_button, "KeyH" if keyboard else "")
        super().__init__([self.xd_ticket()])
        initial_sliders = np.array([meshcat.GetSliderValue(name) for name in self._slider_names])
        self._state_index = self.DeclareDiscreteState(
            np.concatenate([self._to_slider_units(self._initial), initial_sliders, [0.0, 0.0]])
        )
        self.DeclareInitializationDiscreteUpdateEvent(self._ReadMeshcat)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._ReadMeshcat)
        self.set_name("demo_pose_source_teleop")

    @property
    def slider_names(self) -> tuple[str, ...]:
        """Slider labels in the order x, y, z, roll, pitch, yaw."""
        return self._slider_names

    @property
    def reset_button_name(self) -> str:
        return self._reset_button

    def DeleteControls(self):
        """Removes this source's sliders and button from Meshcat."""
        for name in self._slider_names:
            self._meshcat.DeleteSlider(name)
        self._meshcat.DeleteButton(self._reset_button)

    @staticmethod
    def _to_slider_units(pose6: np.ndarray) -> np.ndarray:
        return np.concatenate([pose6[:3], np.degrees(pose6[3:])])

    def _gamepad_velocity(self) -> np.ndarray:
        """Slider-unit velocity (m/s, deg/s) commanded by the gamepad (zero when none is connected)."""
        pad = self._meshcat.GetGamepad()
        if pad.index is None:
            return np.zeros(6)
        axes = np.zeros(4)
        axes[: min(4, len(pad.axes))] = np.asarray(pad.axes, dtype=float)[:4]
        axes[np.abs(axes) < self._gamepad_deadzone] = 0.0
        buttons = np.zeros(16)
        buttons[: min(16, len(pad.button_values))] = np.asarray(pad.button_values, dtype=float)[:16]
        # Standard mapping: axes 0/1 left stick x/y (y down positive), 2/3 right stick; buttons 12-15 d-pad
        # up, down, left, right.
        command = np.array([axes[0], -axes[1], -axes[3], buttons[15] - buttons[14], buttons[12] - buttons[13], axes[2]])
        return command * self._gamepad_rates

    def _ReadMeshcat(self, context, discrete_state):
        # State: pose in slider units (6, not rounded to the slider step), the slider values last seen (6),
        # the reset button's click count and t_sample. A slider that differs from what was last seen was
        # moved by the user and wins; otherwise the unrounded pose is kept, so a slow gamepad rate is not
        # lost to the sliders' rounding.
        old = context.get_discrete_state(self._state_index).CopyToVector()
        pose, seen, old_clicks = old[:6].copy(), old[6:12], old[12]
        clicks = float(self._meshcat.GetButtonClicks(self._reset_button))
        sliders = np.array([self._meshcat.GetSliderValue(name) for name in self._slider_names])
        moved = sliders != seen
        pose[moved] = sliders[moved]
        if clicks != old_clicks:
            pose = self._to_slider_units(self._initial)
            sliders = self._SetSliders(pose)
        elif self._gamepad:
            velocity = self._gamepad_velocity()
            if np.any(velocity != 0.0):
                pose = pose + velocity * self._period
                pose[:3] = np.clip(pose[:3], self._lower[:3], self._upper[:3])
                # Angles wrap rather than clip: a tool pointing down sits at roll = 180 deg.
                pose[3:] = np.where(np.abs(pose[3:]) > 180.0, (pose[3:] + 180.0) % 360.0 - 180.0, pose[3:])
                sliders = self._SetSliders(pose)
        discrete_state.get_mutable_vector(self._state_index).SetFromVector(
            np.concatenate([pose, sliders, [clicks, context.get_time()]])
        )
        return EventStatus.Succeeded()

    def _SetSliders(self, values: np.ndarray) -> np.ndarray:
        """Moves the sliders to `values`; returns what they show (rounded to their steps)."""
        for name, value in zip(self._slider_names, values):
            self._meshcat.SetSliderValue(name, float(value))
        return np.array([self._meshcat.GetSliderValue(name) for name in self._slider_names])

    def _CalcPoseSample(self, context) -> PoseSample:
        x = context.get_discrete_state(self._state_index).CopyToVector()
        X_WT = RigidTransform(RollPitchYaw(np.radians(x[3:6])), x[:3])
        return PoseSample(X_WT, True, float(x[13]))
