"""The reading tuples and the velocity reference's interface, which logs and the env rely on."""

from __future__ import annotations

import numpy as np

from rescue_env.sim.sensors import (
    EncoderReading,
    GroundTruth,
    MeasuredVelocitySensor,
    Tracker,
    TrackerConfig,
    TruthReading,
    VelocityMeasurement,
    VisualOdometry,
    VisualOdometryConfig,
    make_velocity_reference,
)


def test_readings_have_their_documented_fields_in_order():
    assert EncoderReading._fields == (
        "ticks",
        "wheel_speed_radps",
        "steer_angle_rad",
        "v_body_mps",
        "w_body_radps",
        "fresh",
    )
    assert VelocityMeasurement._fields == ("v_body_mps", "w_body_radps", "pose_xyyaw", "valid", "fresh")
    assert TruthReading._fields == ("v_body_mps", "w_body_radps", "pose_xyyaw", "position_m")


def test_every_velocity_reference_implements_the_interface():
    rng = np.random.default_rng(0)
    references = [
        Tracker(TrackerConfig(), 2, rng),
        VisualOdometry(VisualOdometryConfig(), 2, rng),
        make_velocity_reference([TrackerConfig(), VisualOdometryConfig()], rng),
    ]
    for reference in references:
        assert isinstance(reference, MeasuredVelocitySensor)
        assert reference.n_rovers == 2
    assert not isinstance(GroundTruth(2), MeasuredVelocitySensor)  # rate-free: no clock, no windows
