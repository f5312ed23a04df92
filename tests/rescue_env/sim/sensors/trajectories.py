"""Synthetic kinematic trajectories for the sensor tests: no physics needed, the truth is in closed form."""

from __future__ import annotations

import numpy as np

from rescue_env.sim.kinematics import AckermannGeometry, ackermann_steer_angles, ackermann_wheel_speeds

GEOMETRY = AckermannGeometry(wheelbase_m=0.5, track_m=0.45, wheel_radius_m=0.13)
SENSOR_DT = 0.01  # s, the env's sensor period


def yaw_quaternions(yaw: np.ndarray) -> np.ndarray:
    yaw = np.asarray(yaw, dtype=float)
    return np.stack([np.zeros_like(yaw), np.zeros_like(yaw), np.sin(yaw / 2), np.cos(yaw / 2)], axis=-1)


class CarOnArc:
    """A car-like rover driving at rear-axle speed ``speed`` on curvature ``curvature`` (0: straight).

    Vectorised over rovers: ``speed`` and ``curvature`` are (N,) arrays. Gives the
    chassis-centre pose, world velocities, wheel angles and steering at any time,
    and the body twist (constant along the arc).
    """

    def __init__(self, speed: np.ndarray, curvature: np.ndarray, geometry: AckermannGeometry = GEOMETRY):
        self.v = np.asarray(speed, dtype=float)
        self.k = np.asarray(curvature, dtype=float)
        self.g = geometry
        self.xc = geometry.rear_axle_offset_m
        self.wheel_speed = ackermann_wheel_speeds(self.v, self.k, geometry)
        self.steer = ackermann_steer_angles(self.k, geometry)

    @property
    def n(self) -> int:
        return self.v.shape[0]

    def yaw(self, t: float) -> np.ndarray:
        return self.v * self.k * t

    def rear_axle(self, t: float) -> np.ndarray:
        s = self.v * t
        yaw = self.yaw(t)
        # sin(k s)/k and (1 - cos(k s))/k with their straight-line limits.
        safe_k = np.where(self.k == 0, 1.0, self.k)
        x = np.where(self.k == 0, s, np.sin(yaw) / safe_k)
        y = np.where(self.k == 0, 0.0, (1 - np.cos(yaw)) / safe_k)
        return np.stack([x, y, np.full_like(x, 0.2)], axis=-1)

    def position(self, t: float) -> np.ndarray:
        yaw = self.yaw(t)
        p = self.rear_axle(t)
        p[:, 0] += self.xc * np.cos(yaw)
        p[:, 1] += self.xc * np.sin(yaw)
        return p

    def quaternion(self, t: float) -> np.ndarray:
        return yaw_quaternions(self.yaw(t))

    def linear_velocity_world(self, t: float) -> np.ndarray:
        yaw = self.yaw(t)
        lateral = self.v * self.k * self.xc
        vx = self.v * np.cos(yaw) - lateral * np.sin(yaw)
        vy = self.v * np.sin(yaw) + lateral * np.cos(yaw)
        return np.stack([vx, vy, np.zeros_like(vx)], axis=-1)

    def angular_velocity_world(self, t: float) -> np.ndarray:
        return np.stack([np.zeros(self.n), np.zeros(self.n), self.v * self.k], axis=-1)

    def wheel_angles(self, t: float) -> np.ndarray:
        return self.wheel_speed * t

    def v_body(self) -> np.ndarray:
        return np.stack([self.v, self.v * self.k * self.xc, np.zeros(self.n)], axis=-1)

    def w_body(self) -> np.ndarray:
        return np.stack([np.zeros(self.n), np.zeros(self.n), self.v * self.k], axis=-1)
