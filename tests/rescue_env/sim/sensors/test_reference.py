"""Velocity references per rover: mixed sensor types give each rover its own sensor's readings."""

from __future__ import annotations

import numpy as np
import pytest

from rescue_env.sim.sensors import (
    EncoderConfig,
    MeasuredVelocitySensor,
    PerRoverVelocitySensor,
    Tracker,
    TrackerConfig,
    VisualOdometry,
    VisualOdometryConfig,
    make_velocity_reference,
)
from tests.rescue_env.sim.sensors.harness import run
from tests.rescue_env.sim.sensors.trajectories import CarOnArc


def test_mixed_references_give_each_rover_the_readings_of_its_own_sensor():
    tracker_config, vo_config = TrackerConfig(dropout_probability=0.05), VisualOdometryConfig()
    car = CarOnArc([0.25, 0.1, 0.2], [0.4, -0.2, 0.0])
    mixed = make_velocity_reference([vo_config, tracker_config, vo_config], np.random.default_rng(4))
    assert isinstance(mixed, PerRoverVelocitySensor) and isinstance(mixed, MeasuredVelocitySensor)
    assert mixed.rate_hz == tracker_config.rate_hz
    only_trackers = make_velocity_reference([tracker_config] * 3, np.random.default_rng(4))
    only_vo = make_velocity_reference([vo_config] * 3, np.random.default_rng(4))
    assert isinstance(only_trackers, Tracker) and isinstance(only_vo, VisualOdometry)
    for sensor in (mixed, only_trackers, only_vo):
        sensor.reset(0.0, car.position(0.0), car.quaternion(0.0))
    rm, rt, rv = run(mixed, car, 200), run(only_trackers, car, 200), run(only_vo, car, 200)
    for m, t, v in zip(rm, rt, rv, strict=True):
        for xm, xt, xv in zip(m, t, v, strict=True):
            np.testing.assert_array_equal(xm[1], xt[1])
            np.testing.assert_array_equal(xm[[0, 2]], xv[[0, 2]])


def test_per_rover_sensor_must_cover_each_rover_once():
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="once each"):
        PerRoverVelocitySensor(
            [(Tracker(TrackerConfig(), 1, rng), [0]), (Tracker(TrackerConfig(), 1, rng), [0])], 2
        )
    with pytest.raises(ValueError, match="MeasuredVelocitySensor"):
        PerRoverVelocitySensor([(Tracker(TrackerConfig(), 1, rng), [0, 1])], 2)
    with pytest.raises(ValueError, match="configs\\[1\\]"):
        make_velocity_reference([TrackerConfig(), EncoderConfig()], rng)
