"""Ackermann geometry and the odometry forward kinematics against closed forms."""

import math

import numpy as np
import pytest

from rescue_env.sim.kinematics import (
    AckermannGeometry,
    ackermann_steer_angles,
    ackermann_wheel_speeds,
    forward_kinematics,
    forward_kinematics_floats,
)

GEOMETRY = AckermannGeometry(wheelbase_m=0.55, track_m=0.45, wheel_radius_m=0.13)


def test_inner_wheel_steers_more_and_axes_meet_at_the_turn_centre():
    radius = 1.5
    left, right = ackermann_steer_angles(1.0 / radius, GEOMETRY)
    assert left > right > 0
    L, half = GEOMETRY.wheelbase_m, GEOMETRY.track_m / 2
    assert math.tan(left) == pytest.approx(L / (radius - half))
    assert math.tan(right) == pytest.approx(L / (radius + half))
    # A right turn mirrors the left one.
    mirrored = ackermann_steer_angles(-1.0 / radius, GEOMETRY)
    np.testing.assert_allclose(mirrored, [-right, -left])


def test_wheel_speeds_match_each_contact_point_radius():
    radius, speed = 2.0, 0.25
    omega = ackermann_wheel_speeds(speed, 1.0 / radius, GEOMETRY)
    L, half, r = GEOMETRY.wheelbase_m, GEOMETRY.track_m / 2, GEOMETRY.wheel_radius_m
    yaw_rate = speed / radius
    expected = (
        np.array(
            [
                math.hypot(radius - half, L),
                math.hypot(radius + half, L),
                radius - half,
                radius + half,
            ]
        )
        * yaw_rate
        / r
    )
    np.testing.assert_allclose(omega, expected)


@pytest.mark.parametrize("speed, curvature", [(0.25, 0.0), (0.25, 0.8), (-0.2, -0.9), (0.3, -0.3)])
def test_forward_kinematics_inverts_the_steering_model(speed, curvature):
    delta = ackermann_steer_angles(curvature, GEOMETRY)
    omega = ackermann_wheel_speeds(speed, curvature, GEOMETRY)
    v_body, w_body = forward_kinematics(omega, delta, GEOMETRY)
    yaw_rate = speed * curvature
    np.testing.assert_allclose(v_body, [speed, yaw_rate * GEOMETRY.rear_axle_offset_m, 0.0], atol=1e-12)
    np.testing.assert_allclose(w_body, [0.0, 0.0, yaw_rate], atol=1e-12)


def test_forward_kinematics_is_least_squares_over_disagreeing_wheels():
    # One rear wheel spinning fast (slip) pulls the estimate half-way, not all the way.
    omega = np.full(4, 0.25 / GEOMETRY.wheel_radius_m)
    omega[2] *= 3.0
    v_body, _ = forward_kinematics(omega, np.zeros(2), GEOMETRY)
    assert 0.25 < v_body[0] < 0.75


def test_batch_equals_singles():
    rng = np.random.default_rng(3)
    omega = rng.normal(size=(5, 4))
    delta = rng.normal(scale=0.3, size=(5, 2))
    v_batch, w_batch = forward_kinematics(omega, delta, GEOMETRY)
    for i in range(5):
        v_i, w_i = forward_kinematics(omega[i], delta[i], GEOMETRY)
        np.testing.assert_allclose(v_batch[i], v_i, rtol=0, atol=1e-15)
        np.testing.assert_allclose(w_batch[i], w_i, rtol=0, atol=1e-15)


def test_bad_shapes_and_geometry_are_rejected():
    with pytest.raises(ValueError, match="wheel_speed_radps"):
        forward_kinematics(np.zeros(3), np.zeros(2), GEOMETRY)
    with pytest.raises(ValueError, match="steer_angle_rad"):
        forward_kinematics(np.zeros(4), np.zeros(3), GEOMETRY)
    with pytest.raises(ValueError, match="wheel_radius_m"):
        AckermannGeometry(wheelbase_m=0.5, track_m=0.4, wheel_radius_m=0.0)
    with pytest.raises(ValueError, match="track_m"):
        AckermannGeometry(wheelbase_m=0.5, track_m=float("nan"), wheel_radius_m=0.1)


def test_forward_kinematics_on_floats_gives_the_array_bits():
    rng = np.random.default_rng(0)
    for _ in range(300):
        m = int(rng.integers(1, 25))
        speed = rng.normal(0, 10, (m, 4)) * rng.integers(0, 2, (m, 4))
        steer = rng.normal(0, 0.4, (m, 2)) * rng.integers(0, 2, (m, 2))
        speed[rng.random((m, 4)) < 0.1] = -0.0
        steer[rng.random((m, 2)) < 0.1] = -0.0
        v, w = forward_kinematics(speed, steer, GEOMETRY)
        got = np.array(forward_kinematics_floats(speed.tolist(), steer, GEOMETRY)).reshape(m, 2, 3)
        assert got[:, 0].tobytes() == v.tobytes() and got[:, 1].tobytes() == w.tobytes()
