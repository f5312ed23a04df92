"""Frames: world-to-body rotation, quaternion continuity, poses differentiated into body twists."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rescue_env.data.bags.frames import (
    body_twist_from_pose,
    low_pass,
    normalised_quaternions,
    rotate_to_body,
    yaw_quaternions,
)


def test_a_world_velocity_along_the_heading_is_forward_in_the_body_frame():
    yaw = np.array([0.0, 0.6, -2.0, math.pi])
    world = np.column_stack([0.3 * np.cos(yaw), 0.3 * np.sin(yaw), np.zeros(4), np.zeros((4, 2)), np.ones(4)])
    body = rotate_to_body(world, yaw_quaternions(yaw))
    np.testing.assert_allclose(body[:, 0], 0.3, atol=1e-12)
    np.testing.assert_allclose(body[:, 1:5], 0.0, atol=1e-12)
    np.testing.assert_allclose(body[:, 5], 1.0, atol=1e-12)  # a yaw rate is the same in both frames


def test_quaternions_are_normalised_and_their_signs_made_continuous():
    q = yaw_quaternions(np.array([0.1, 0.2, 0.3]))
    q[1] *= -2.0  # the same rotation, scaled and with the other sign
    out = normalised_quaternions(q, "pose:/p")
    np.testing.assert_allclose(np.linalg.norm(out, axis=1), 1.0)
    assert (np.sum(out[1:] * out[:-1], axis=1) > 0).all()
    with pytest.raises(ValueError, match="pose:/p.*zero"):
        normalised_quaternions(np.zeros((2, 4)), "pose:/p")


def test_a_pose_on_a_circle_gives_the_forward_speed_and_the_yaw_rate():
    # 0.5 m/s on a circle of 2 m radius: yaw rate 0.25 rad/s, all forward in the body frame.
    dt, speed, radius = 0.01, 0.5, 2.0
    t = np.arange(2000) * dt
    heading = speed / radius * t
    position = np.column_stack([radius * np.sin(heading), radius * (1 - np.cos(heading)), np.zeros_like(t)])
    twist = body_twist_from_pose(position, yaw_quaternions(heading), dt, cutoff_hz=5.0)
    settled = slice(200, -2)  # after the low-pass has converged, before the one-sided end
    np.testing.assert_allclose(twist[settled, 0], speed, rtol=1e-4)
    np.testing.assert_allclose(twist[settled, 1], 0.0, atol=1e-4)
    np.testing.assert_allclose(twist[settled, 5], speed / radius, rtol=1e-4)


def test_the_low_pass_is_causal_and_settles_on_a_step():
    x = np.concatenate([np.zeros(10), np.ones(200)])[:, None]
    y = low_pass(x, cutoff_hz=5.0, interval_s=0.01)
    assert (y[:10] == 0).all()  # nothing before the step
    assert 0 < y[10, 0] < 0.5 and abs(y[-1, 0] - 1.0) < 1e-6
