"""A kinematic Ackermann (bicycle) rover for tests and quick checks of the navigation code.

State: the rear-axle reference pose ``(x, y, yaw)``. Inputs: speed (m/s) and
path curvature (1/m), clipped to the rover's limits, each optionally reaching
its target through a first-order lag (steering servo, drive ramp) and perturbed
by seeded noise (wheel slip). A ``traction`` factor scales the ground speed so a
test can make the rover spin its wheels in place, the way an entrapped rover
does. This is not the physics simulation; it exists so the planner, followers
and docking can be checked in milliseconds without PyBullet.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from detector.validation import (
    checked,
    finite_float,
    float_in,
    non_negative_float,
    positive_float,
    validate_fields,
)
from rescue_env.mission.geometry import RoverSpec, as_pose, integrate_arc, motion_from_command, wrap_angle

_traction = float_in(0.0, 1.0)


@dataclass(frozen=True)
class KinematicModelConfig:
    """Time step, actuator lags and slip noise of the kinematic rover."""

    dt_s: float = checked(0.05, positive_float)
    steer_time_constant_s: float = checked(0.0, non_negative_float)
    """First-order lag of the executed curvature; 0 = instantaneous."""
    speed_time_constant_s: float = checked(0.0, non_negative_float)
    """First-order lag of the executed speed; 0 = instantaneous."""
    curvature_noise_std_1pm: float = checked(0.0, non_negative_float)
    """Std of white noise added to the executed curvature each step (slip)."""
    speed_noise_frac: float = checked(0.0, non_negative_float)
    """Std of the relative white noise on the executed speed each step."""

    def __post_init__(self) -> None:
        validate_fields(self)

    @property
    def noisy(self) -> bool:
        return self.curvature_noise_std_1pm > 0 or self.speed_noise_frac > 0


class KinematicRover:
    """One kinematic rover; each instance owns its state and its random generator."""

    def __init__(
        self,
        spec: RoverSpec,
        pose: object,
        config: KinematicModelConfig | None = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.spec = spec
        self.config = config or KinematicModelConfig()
        if self.config.noisy and rng is None:
            raise ValueError("rng must be a numpy.random.Generator when the kinematic model has noise")
        self._rng = rng
        self._pose = as_pose(pose, "pose")
        self._speed = 0.0  # executed wheel speed (before traction), m/s
        self._curvature = 0.0  # executed curvature, 1/m
        self._ground_speed = 0.0
        self.time_s = 0.0

    @property
    def pose(self) -> np.ndarray:
        return self._pose.copy()

    @property
    def ground_speed_mps(self) -> float:
        """Signed speed over the ground of the last step: what a tracker would measure."""
        return self._ground_speed

    @property
    def wheel_speed_mps(self) -> float:
        """Signed speed the wheels roll at: what wheel odometry would assume."""
        return self._speed

    def step(self, speed_mps: float, curvature_1pm: float, traction: float = 1.0) -> np.ndarray:
        """Advance one ``dt_s`` toward the commanded speed and curvature; returns the new pose."""
        v_max = self.spec.max_speed_mps
        v_cmd = min(v_max, max(-v_max, finite_float("speed_mps", speed_mps)))
        k_max = self.spec.max_curvature_1pm
        k_cmd = min(k_max, max(-k_max, finite_float("curvature_1pm", curvature_1pm)))
        traction = _traction("traction", traction)
        dt = self.config.dt_s
        self._speed = _lag(self._speed, v_cmd, self.config.speed_time_constant_s, dt)
        self._curvature = _lag(self._curvature, k_cmd, self.config.steer_time_constant_s, dt)
        v, k = self._speed, self._curvature
        if self.config.noisy:
            v *= 1.0 + self.config.speed_noise_frac * self._rng.standard_normal()
            k += self.config.curvature_noise_std_1pm * self._rng.standard_normal()
        self._ground_speed = v * traction
        self._pose = integrate_arc(self._pose, k, self._ground_speed * dt)
        self._pose[2] = wrap_angle(self._pose[2])
        self.time_s += dt
        return self.pose

    def step_command(self, throttle: float, steer: float, traction: float = 1.0) -> np.ndarray:
        """:meth:`step` with a normalized (throttle, steer) command, as a policy emits it."""
        v, k = motion_from_command(throttle, steer, self.spec)
        return self.step(v, k, traction)


def _lag(current: float, target: float, time_constant_s: float, dt_s: float) -> float:
    if time_constant_s == 0.0:
        return target
    # Exact discretisation of a first-order lag, stable for any dt.
    return target + (current - target) * math.exp(-dt_s / time_constant_s)
