"""Ground truth: world-frame state converted to body-frame twists and x, y, yaw poses."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rescue_env.sim.sensors import GroundTruth
from tests.rescue_env.sim.sensors.trajectories import CarOnArc


def test_ground_truth_twist_on_an_arc_is_the_car_kinematics():
    car = CarOnArc([0.25, 0.1, -0.2], [0.7, 0.0, -0.4])
    truth = GroundTruth(3)
    for t in (0.0, 1.3, 7.9):
        r = truth.measure(
            car.position(t), car.quaternion(t), car.linear_velocity_world(t), car.angular_velocity_world(t)
        )
        np.testing.assert_allclose(r.v_body_mps, car.v_body(), atol=1e-12)
        np.testing.assert_allclose(r.w_body_radps, car.w_body(), atol=1e-12)
        np.testing.assert_allclose(r.pose_xyyaw[:, :2], car.position(t)[:, :2], atol=1e-12)
        np.testing.assert_allclose(np.cos(r.pose_xyyaw[:, 2] - car.yaw(t)), 1.0, atol=1e-12)
        np.testing.assert_array_equal(r.position_m, car.position(t))


def test_ground_truth_on_a_slope_uses_the_full_orientation():
    # Pitched nose-up by 30 degrees and yawed 90 degrees, driving along its own x axis at 0.3 m/s.
    pitch, yaw = math.radians(30), math.radians(90)
    q_yaw = np.array([0, 0, math.sin(yaw / 2), math.cos(yaw / 2)])
    q_pitch = np.array([0, math.sin(-pitch / 2), 0, math.cos(-pitch / 2)])  # nose up is negative about y
    x1, y1, z1, w1 = q_yaw
    x2, y2, z2, w2 = q_pitch
    q = np.array(
        [
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        ]
    )
    v_world = 0.3 * np.array([0.0, math.cos(pitch), math.sin(pitch)])  # heading +y, climbing
    w_world = np.array([0.0, 0.0, 0.1])
    r = GroundTruth(1).measure([[1.0, 2.0, 0.5]], [q], [v_world], [w_world])
    np.testing.assert_allclose(r.v_body_mps[0], [0.3, 0.0, 0.0], atol=1e-12)
    # World yaw rate seen in the pitched body: z component cos(pitch), x component sin(pitch).
    np.testing.assert_allclose(
        r.w_body_radps[0], [0.1 * math.sin(pitch), 0.0, 0.1 * math.cos(pitch)], atol=1e-12
    )
    assert r.pose_xyyaw[0, 2] == pytest.approx(yaw)
