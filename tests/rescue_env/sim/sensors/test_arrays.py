"""Array helpers of the sensors: read-only readings, ticks stacked into windows, x-y-yaw poses."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rescue_env.sim.rotations import rotation_matrices
from rescue_env.sim.sensors import EncoderReading
from rescue_env.sim.sensors.arrays import pose_xyyaw, stack
from tests.rescue_env.sim.sensors.harness import sensor_calls


def test_readings_are_read_only_so_the_sensor_state_cannot_be_corrupted():
    call, _ = sensor_calls()["encoders"]
    reading = call()
    with pytest.raises(ValueError):
        reading.ticks[0, 0] = 5
    call, _ = sensor_calls()["tracker"]
    with pytest.raises(ValueError):
        call().v_body_mps[0, 0] = 1.0


def test_stacked_ticks_have_a_leading_time_axis_and_are_read_only():
    def reading(k):
        n = np.full((2, 4), k)
        return EncoderReading(n, n * 0.5, np.zeros((2, 2)), np.zeros((2, 3)), np.zeros((2, 3)), k % 2 == 0)

    window = stack([reading(k) for k in range(3)])
    assert isinstance(window, EncoderReading)
    assert window.ticks.shape == (3, 2, 4) and window.ticks[2, 1, 3] == 2
    np.testing.assert_array_equal(window.fresh, [True, False, True])  # one flag per tick
    for field in window:
        with pytest.raises(ValueError, match="read-only"):
            field.flat[0] = 0


def test_pose_is_the_position_and_the_heading_of_the_body_x_axis():
    yaw = np.array([0.3, -2.0, math.pi / 2])
    q = np.stack([np.zeros(3), np.zeros(3), np.sin(yaw / 2), np.cos(yaw / 2)], axis=1)
    position = np.array([[1.0, 2.0, 0.2], [-1.0, 0.5, 0.0], [0.0, 0.0, 3.0]])
    pose = pose_xyyaw(position, rotation_matrices(q))
    np.testing.assert_allclose(pose[:, :2], position[:, :2])
    np.testing.assert_allclose(pose[:, 2], yaw, atol=1e-12)
