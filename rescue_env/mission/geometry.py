"""Poses, frames and the rover facts that the env's drivers and the scripted navigation need.

Every pose they plan and steer with is a *reference pose* ``(x, y, yaw)`` of the
rear-axle centre in the world frame (REP-103: x forward, y left, yaw CCW from
world x, metres and radians). The rear axle is the no-lateral-slip point of a
car-like rover (see ``rescue_env.sim.kinematics``), so its path has exactly the
curvature the steering commands and its heading is tangent to that path: this
is what makes "curvature <= 1 / min_turn_radius_m" an exact feasibility test.
Policies that estimate the chassis-centre pose convert once at the boundary
with :func:`chassis_to_reference` / :func:`reference_to_chassis`.

Normalized commands, as the mission environment takes them: ``throttle`` in
[-1, 1] is the fraction of ``max_speed_mps`` (negative = reverse) and ``steer``
in [-1, 1] is the curvature in units of ``1 / min_turn_radius_m`` (positive =
left).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import overload

import numpy as np

from detector.validation import checked, finite_float, non_negative_float, positive_float, validate_fields
from rescue_env.sim.kinematics import AckermannGeometry
from rescue_env.sim.rover_config import RoverConfig


@dataclass(frozen=True)
class RoverSpec:
    """What the planner and followers must know about a rover.

    Defaults are the AutoKrawler's figures (body about 0.80 x 0.50 m,
    minimum turning radius about 1.0 m, top speed about 0.3 m/s) with the
    simulated rover's 0.54 m wheelbase. In the environment, build it with
    :meth:`from_rover_config` so each figure has one source of truth.
    """

    min_turn_radius_m: float = checked(1.0, positive_float)
    max_speed_mps: float = checked(0.3, positive_float)
    length_m: float = checked(0.80, positive_float)
    width_m: float = checked(0.50, positive_float)
    """Overall width, wheels included (track + wheel width)."""
    rear_axle_offset_m: float = checked(0.27, non_negative_float)
    """x of the chassis centre relative to the rear-axle centre (wheelbase / 2)."""

    def __post_init__(self) -> None:
        validate_fields(self)
        offset = self.rear_axle_offset_m
        if not offset < self.length_m / 2:
            raise ValueError(
                f"RoverSpec.rear_axle_offset_m must be in [0, length_m / 2 = {self.length_m / 2}), "
                f"got {offset!r}"
            )

    @classmethod
    def from_geometry(cls, geometry: AckermannGeometry, **overrides: float) -> RoverSpec:
        """The spec of a rover whose wheelbase is given by ``geometry``."""
        return cls(rear_axle_offset_m=geometry.rear_axle_offset_m, **overrides)

    @classmethod
    def from_rover_config(cls, config: RoverConfig) -> RoverSpec:
        """The spec of a simulated rover, from its configuration (how the env's policies build theirs)."""
        geometry = config.geometry
        return cls.from_geometry(
            geometry,
            min_turn_radius_m=float(config.min_turn_radius_m),
            max_speed_mps=float(config.max_speed_mps),
            length_m=float(config.body_length_m),
            width_m=max(
                float(config.body_width_m),
                float(config.track_m) + float(config.wheel_width_m),
            ),
        )

    @property
    def max_curvature_1pm(self) -> float:
        return 1.0 / self.min_turn_radius_m

    def body_extent_x_m(self) -> tuple[float, float]:
        """(rear, front) x of the body outline in the reference (rear-axle) frame."""
        half = self.length_m / 2
        return (self.rear_axle_offset_m - half, self.rear_axle_offset_m + half)

    def chassis_x_to_reference_x(self, x_chassis_m: float) -> float:
        """A body-frame x measured from the chassis centre, re-measured from the rear axle."""
        return x_chassis_m + self.rear_axle_offset_m


def as_pose(value: object, name: str = "pose") -> np.ndarray:
    """A validated float (3,) copy of ``(x, y, yaw)``."""
    try:
        pose = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be (x, y, yaw), got {value!r}") from None
    if pose.shape != (3,):
        raise ValueError(f"{name} must have shape (3,) as (x, y, yaw), got shape {pose.shape}")
    if not np.all(np.isfinite(pose)):
        raise ValueError(f"{name} must be finite, got {pose.tolist()}")
    return pose


def as_points(value: object, name: str, min_count: int = 1) -> np.ndarray:
    """A validated float (N, 2) copy of a list of (x, y) points."""
    try:
        pts = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a list of (x, y) points, got {value!r}") from None
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"{name} must have shape (N, 2), got shape {pts.shape}")
    if len(pts) < min_count:
        raise ValueError(f"{name} needs at least {min_count} point(s), got {len(pts)}")
    if not np.all(np.isfinite(pts)):
        raise ValueError(f"{name} must be finite")
    return pts


@overload
def wrap_angle(angle: float) -> float: ...


@overload
def wrap_angle(angle: np.ndarray) -> np.ndarray | float: ...


def wrap_angle(angle: np.ndarray | float) -> np.ndarray | float:
    """Angle(s) (rad) wrapped to [-pi, pi); a float for a scalar, an array otherwise."""
    if isinstance(angle, float):
        # The scalar case runs every control step: plain float arithmetic, the same IEEE operations.
        return float((angle + math.pi) % (2 * math.pi) - math.pi)
    wrapped = (np.asarray(angle, dtype=float) + np.pi) % (2 * np.pi) - np.pi
    return float(wrapped) if wrapped.ndim == 0 else wrapped


def pose_within(pose: np.ndarray, goal: np.ndarray, tolerance_m: float, tolerance_rad: float) -> bool:
    """Whether ``pose`` is within ``tolerance_m`` (position) and ``tolerance_rad`` (heading) of ``goal``."""
    dyaw = abs(wrap_angle(pose[2] - goal[2]))
    return math.hypot(pose[0] - goal[0], pose[1] - goal[1]) <= tolerance_m and dyaw <= tolerance_rad


def body_point_world(pose: np.ndarray, x_body_m: float, y_body_m: float = 0.0) -> np.ndarray:
    """World (x, y) of a point given in the body frame of ``pose``."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.array([pose[0] + c * x_body_m - s * y_body_m, pose[1] + s * x_body_m + c * y_body_m])


def world_to_body(pose: np.ndarray, point: np.ndarray) -> np.ndarray:
    """Body-frame (x, y) of a world point (or (N, 2) points) as seen from ``pose``."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    p = np.asarray(point, dtype=float)
    if p.ndim == 1:
        # The common single-point case without array plumbing: it runs every control step.
        dx, dy = float(p[0]) - float(pose[0]), float(p[1]) - float(pose[1])
        return np.array([c * dx + s * dy, -s * dx + c * dy])
    d = p - pose[:2]
    out = np.empty(d.shape)
    out[..., 0] = c * d[..., 0] + s * d[..., 1]
    out[..., 1] = -s * d[..., 0] + c * d[..., 1]
    return out


def chassis_to_reference(chassis_pose: object, spec: RoverSpec) -> np.ndarray:
    """Rear-axle reference pose from a chassis-centre pose (what the env estimates)."""
    p = as_pose(chassis_pose, "chassis_pose")
    xy = body_point_world(p, -spec.rear_axle_offset_m)
    return np.array([xy[0], xy[1], p[2]])


def reference_to_chassis(reference_pose: object, spec: RoverSpec) -> np.ndarray:
    """Chassis-centre pose from a rear-axle reference pose."""
    p = as_pose(reference_pose, "reference_pose")
    xy = body_point_world(p, spec.rear_axle_offset_m)
    return np.array([xy[0], xy[1], p[2]])


def peer_pose_world(own_pose: object, peer_rel_xy_m: object, peer_rel_yaw_rad: float) -> np.ndarray:
    """World pose of a peer seen at a relative position and heading in the own frame.

    This is how a policy rebuilds the victim's pose from its observation (the
    peer's position in its own frame plus the peer's heading relative to its own).
    """
    own = as_pose(own_pose, "own_pose")
    rel = as_points([peer_rel_xy_m], "peer_rel_xy_m")[0]
    yaw = finite_float("peer_rel_yaw_rad", peer_rel_yaw_rad)
    xy = body_point_world(own, rel[0], rel[1])
    return np.array([xy[0], xy[1], wrap_angle(own[2] + yaw)])


def motion_from_command(throttle: float, steer: float, spec: RoverSpec) -> tuple[float, float]:
    """(speed m/s, curvature 1/m) a normalized command asks for, clipped to [-1, 1]."""
    t = min(1.0, max(-1.0, finite_float("throttle", throttle)))
    s = min(1.0, max(-1.0, finite_float("steer", steer)))
    return t * spec.max_speed_mps, s * spec.max_curvature_1pm


def command_from_motion(speed_mps: float, curvature_1pm: float, spec: RoverSpec) -> tuple[float, float]:
    """Normalized (throttle, steer) for a speed and curvature, saturated at the rover's limits."""
    v = finite_float("speed_mps", speed_mps)
    k = finite_float("curvature_1pm", curvature_1pm)
    throttle = min(1.0, max(-1.0, v / spec.max_speed_mps))
    steer = min(1.0, max(-1.0, k * spec.min_turn_radius_m))
    return throttle, steer


def integrate_arc(pose: np.ndarray, curvature_1pm: float, signed_length_m: np.ndarray | float) -> np.ndarray:
    """Pose(s) reached by moving ``signed_length_m`` (negative = reverse) at constant curvature.

    Closed form, so chained arcs have no integration drift: dx/ds = cos(yaw),
    dy/ds = sin(yaw), dyaw/ds = curvature, with s the signed arc length.
    """
    s = np.asarray(signed_length_m, dtype=float)
    x0, y0, yaw0 = float(pose[0]), float(pose[1]), float(pose[2])
    out = np.empty(s.shape + (3,))
    yaw = yaw0 + curvature_1pm * s
    if abs(curvature_1pm) < 1e-12:
        out[..., 0] = x0 + s * math.cos(yaw0)
        out[..., 1] = y0 + s * math.sin(yaw0)
    else:
        out[..., 0] = x0 + (np.sin(yaw) - math.sin(yaw0)) / curvature_1pm
        out[..., 1] = y0 - (np.cos(yaw) - math.cos(yaw0)) / curvature_1pm
    out[..., 2] = yaw
    return out
