"""Ackermann steering geometry and the wheel-odometry forward kinematics.

Frames follow ROS REP-103: the body frame has x forward, y left, z up, with its
origin at the chassis centre. The kinematic reference point of a car-like
vehicle is the rear-axle centre (no lateral slip there), which sits
``wheelbase_m / 2`` behind the chassis centre.

Wheel order everywhere in the package: front-left, front-right, rear-left,
rear-right (``FL, FR, RL, RR``). Steering angles: front-left, front-right,
positive to the left.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from detector.validation import positive_float, required, validate_fields

WHEEL_NAMES = ("front_left", "front_right", "rear_left", "rear_right")
STEER_NAMES = ("front_left", "front_right")


@dataclass(frozen=True)
class AckermannGeometry:
    """Geometry the kinematics needs; ``RoverConfig.geometry`` builds one.

    Attributes:
        wheelbase_m: front-to-rear axle distance.
        track_m: left-to-right wheel centre distance.
        wheel_radius_m: rolling radius of every wheel.
    """

    wheelbase_m: float = required(positive_float)
    track_m: float = required(positive_float)
    wheel_radius_m: float = required(positive_float)

    def __post_init__(self) -> None:
        validate_fields(self)

    def wheel_positions_m(self) -> np.ndarray:
        """(4, 2) contact positions (x, y) relative to the rear-axle centre."""
        half = self.track_m / 2
        L = self.wheelbase_m
        return np.array([[L, half], [L, -half], [0.0, half], [0.0, -half]])

    @property
    def rear_axle_offset_m(self) -> float:
        """x of the chassis centre relative to the rear-axle centre."""
        return self.wheelbase_m / 2


def ackermann_steer_angles(curvature_1pm: np.ndarray | float, geometry: AckermannGeometry) -> np.ndarray:
    """Front wheel angles (rad; ..., 2) for a path curvature (1/m, positive left).

    Each wheel's axis passes through the instantaneous centre of rotation, so the
    inner wheel steers more than the outer one.
    """
    k = np.asarray(curvature_1pm, dtype=float)
    L, half = geometry.wheelbase_m, geometry.track_m / 2
    left = np.arctan2(L * k, 1.0 - k * half)
    right = np.arctan2(L * k, 1.0 + k * half)
    # arctan2 keeps the sign of the numerator; the denominator stays positive
    # as long as the turning radius exceeds half the track.
    return np.stack([left, right], axis=-1)


def ackermann_wheel_speeds(
    speed_mps: np.ndarray | float, curvature_1pm: np.ndarray | float, geometry: AckermannGeometry
) -> np.ndarray:
    """Wheel angular speeds (rad/s; ..., 4) for a rear-axle speed and curvature.

    Each wheel rolls at the speed of its own contact point, so no wheel scrubs
    in a steady turn.
    """
    v = np.asarray(speed_mps, dtype=float)
    k = np.asarray(curvature_1pm, dtype=float)
    pos = geometry.wheel_positions_m()
    # Contact-point velocity of a rigid body moving at (v, 0) with yaw rate v k.
    vx = v[..., None] * (1.0 - k[..., None] * pos[:, 1])
    vy = v[..., None] * k[..., None] * pos[:, 0]
    return np.hypot(vx, vy) * np.sign(v)[..., None] / geometry.wheel_radius_m


def forward_kinematics(
    wheel_speed_radps: np.ndarray, steer_angle_rad: np.ndarray, geometry: AckermannGeometry
) -> tuple[np.ndarray, np.ndarray]:
    """The twist the wheels imply: the paper's x_a = J(q) q_dot.

    Each wheel's rolling speed ``r * q_dot_i`` is the projection of its contact
    point's velocity on its heading; with the no-lateral-slip rear axle that is
    linear in the rear-axle speed ``v`` and yaw rate ``w``. The four equations
    are solved in the least-squares sense (the pseudo-inverse of J), so wheels
    that disagree, as they do when some of them slip, are averaged rather than
    ignored.

    Args:
        wheel_speed_radps: (..., 4) wheel angular speeds, FL FR RL RR.
        steer_angle_rad: (..., 2) front-left and front-right steering angles.

    Returns:
        ``(v_body, w_body)``: (..., 3) linear velocity (m/s) of the chassis
        centre and angular velocity (rad/s), both in the body frame.
    """
    q_dot = np.asarray(wheel_speed_radps, dtype=float)
    delta = np.asarray(steer_angle_rad, dtype=float)
    if q_dot.shape[-1:] != (4,):
        raise ValueError(f"wheel_speed_radps must have last dimension 4, got shape {q_dot.shape}")
    if delta.shape[-1:] != (2,):
        raise ValueError(f"steer_angle_rad must have last dimension 2, got shape {delta.shape}")
    L, half = geometry.wheelbase_m, geometry.track_m / 2
    # Rows of J: front wheels a_v = cos(delta), a_w = -y cos(delta) + L sin(delta)
    # with y = +half (FL) and -half (FR); rear wheels a_v = 1, a_w = -y. The
    # normal equations are written out per term because this runs at sensor
    # rate for every rover and generic reductions cost several times more.
    c, s = np.cos(delta), np.sin(delta)
    a_w = c * np.array([-half, half]) + L * s
    rolling = q_dot * geometry.wheel_radius_m
    front, rear = rolling[..., :2], rolling[..., 2:]
    s_vv = (c * c).sum(-1) + 2.0
    s_vw = (c * a_w).sum(-1)  # the rear wheels' terms cancel (-half + half)
    s_ww = (a_w * a_w).sum(-1) + 2.0 * half * half
    b_v = (c * front).sum(-1) + rear.sum(-1)
    b_w = (a_w * front).sum(-1) + half * (rear[..., 1] - rear[..., 0])
    det = s_vv * s_ww - s_vw * s_vw
    v = (s_ww * b_v - s_vw * b_w) / det
    w = (s_vv * b_w - s_vw * b_v) / det
    out = np.zeros(v.shape + (2, 3))
    out[..., 0, 0] = v
    out[..., 0, 1] = w * geometry.rear_axle_offset_m
    out[..., 1, 2] = w
    return out[..., 0, :], out[..., 1, :]


def forward_kinematics_floats(
    wheel_speed_radps: list[list[float]], steer_angle_rad: np.ndarray, geometry: AckermannGeometry
) -> list[float]:
    """:func:`forward_kinematics` of ``M`` samples on Python floats, bit for bit.

    For a handful of samples, where numpy's cost per call dominates: the same
    operations in the same order (numpy's two-term sums start from +0.0, as
    here), with the cosines and sines taken by numpy on the whole array.

    Args:
        wheel_speed_radps: ``M`` rows of 4 wheel speeds (rad/s), FL FR RL RR.
        steer_angle_rad: (..., 2) steering angles of the ``M`` samples (rad), FL FR.

    Returns:
        The ``M`` twists concatenated, ``vx vy vz wx wy wz`` each (m/s, rad/s; body frame).
    """
    L, half, radius = geometry.wheelbase_m, geometry.track_m / 2, geometry.wheel_radius_m
    offset, minus_half, rear_ww = geometry.rear_axle_offset_m, -half, 2.0 * half * half
    cosines, sines = np.cos(steer_angle_rad).ravel().tolist(), np.sin(steer_angle_rad).ravel().tolist()
    out: list[float] = []
    for j, (q0, q1, q2, q3) in enumerate(wheel_speed_radps):
        c0, c1, s0, s1 = cosines[2 * j], cosines[2 * j + 1], sines[2 * j], sines[2 * j + 1]
        a0, a1 = c0 * minus_half + L * s0, c1 * half + L * s1
        f0, f1, r0, r1 = q0 * radius, q1 * radius, q2 * radius, q3 * radius
        s_vv = (0.0 + c0 * c0 + c1 * c1) + 2.0
        s_vw = 0.0 + c0 * a0 + c1 * a1
        s_ww = (0.0 + a0 * a0 + a1 * a1) + rear_ww
        b_v = (0.0 + c0 * f0 + c1 * f1) + (0.0 + r0 + r1)
        b_w = (0.0 + a0 * f0 + a1 * f1) + half * (r1 - r0)
        det = s_vv * s_ww - s_vw * s_vw
        v = (s_ww * b_v - s_vw * b_w) / det
        w = (s_vv * b_w - s_vw * b_v) / det
        out += (v, w * offset, 0.0, 0.0, 0.0, w)
    return out
