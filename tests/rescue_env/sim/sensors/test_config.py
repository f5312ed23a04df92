"""Sensor configurations: every bad field is rejected by name, the outage rule ties probability to rate."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from rescue_env.sim.sensors import EncoderConfig, TrackerConfig, VisualOdometryConfig


@pytest.mark.parametrize(
    ("cls", "field", "value"),
    [
        (EncoderConfig, "rate_hz", 0.0),
        (EncoderConfig, "rate_hz", math.nan),
        (EncoderConfig, "ticks_per_rev", 0),
        (EncoderConfig, "ticks_per_rev", 12.5),
        (EncoderConfig, "wheel_angle_noise_std_rad", -1e-3),
        (EncoderConfig, "steer_noise_std_rad", math.inf),
        (TrackerConfig, "rate_hz", -100.0),
        (TrackerConfig, "rate_hz", True),
        (TrackerConfig, "position_noise_std_m", -0.001),
        (TrackerConfig, "orientation_noise_std_rad", math.nan),
        (TrackerConfig, "velocity_filter_time_constant_s", -0.1),
        (TrackerConfig, "dropout_probability", 1.0),
        (TrackerConfig, "dropout_probability", -0.1),
        (TrackerConfig, "dropout_mean_duration_s", 0.001),  # shorter than one 10 ms sample
        (VisualOdometryConfig, "rate_hz", math.inf),
        (VisualOdometryConfig, "linear_noise_fraction", -0.1),
        (VisualOdometryConfig, "linear_noise_floor_mps", math.nan),
        (VisualOdometryConfig, "angular_noise_fraction", -1.0),
        (VisualOdometryConfig, "angular_noise_floor_radps", -1e-3),
        (VisualOdometryConfig, "failure_probability", 1.5),
        (VisualOdometryConfig, "failure_mean_duration_s", 0.0),
    ],
)
def test_bad_config_is_rejected_naming_the_field(cls, field, value):
    with pytest.raises(ValueError, match=field):
        cls(**{field: value})


def test_outage_probability_must_be_reachable_with_its_duration():
    # One-sample outages need a good sample between them: at most half the samples can be missing.
    TrackerConfig(dropout_probability=0.5, dropout_mean_duration_s=0.01)
    with pytest.raises(ValueError, match="dropout_probability"):
        TrackerConfig(dropout_probability=0.6, dropout_mean_duration_s=0.01)


def test_configs_are_frozen():
    with pytest.raises(AttributeError):
        TrackerConfig().rate_hz = 5.0


def test_config_replace_keeps_validation():
    with pytest.raises(ValueError, match="position_noise_std_m"):
        replace(TrackerConfig(), position_noise_std_m=-1.0)


@pytest.mark.parametrize(
    ("cls", "field", "value"),
    [
        (EncoderConfig, "ticks_per_rev", -3),
        (TrackerConfig, "rate_hz", -100.0),
        (VisualOdometryConfig, "failure_probability", 1.5),
    ],
)
def test_errors_name_the_owner_the_field_and_the_value(cls, field, value):
    with pytest.raises(ValueError, match=rf"{cls.__name__}\.{field} .*{value!r}"):
        cls(**{field: value})


def test_outage_duration_must_cover_one_sample_period_naming_the_period():
    with pytest.raises(ValueError, match=r"VisualOdometryConfig\.failure_mean_duration_s .*0\.05 s"):
        VisualOdometryConfig(rate_hz=20.0, failure_mean_duration_s=0.01)
    VisualOdometryConfig(rate_hz=20.0, failure_mean_duration_s=0.05)


def test_numbers_are_stored_as_floats_and_counts_as_ints():
    config = EncoderConfig(rate_hz=100, ticks_per_rev=np.int64(512))
    assert type(config.rate_hz) is float and type(config.ticks_per_rev) is int
    assert config.tick_rad == pytest.approx(2 * math.pi / 512)
    assert TrackerConfig(rate_hz=100) == TrackerConfig()
