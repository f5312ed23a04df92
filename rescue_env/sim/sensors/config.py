"""Configurations of the sensors: wheel encoders, the pose tracker and visual odometry.

All three live here because the two velocity references share one rule (an
outage process must be reachable at the sensor's rate) and because the mission
and recording configurations take them together without needing the sensors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from detector.validation import (
    checked,
    finite_float,
    non_negative_float,
    positive_float,
    positive_int,
    validate_fields,
)
from rescue_env.sim.sensors.clock import CLOCK_TOLERANCE_TICKS


def _outage_probability(name: str, value: object) -> float:
    """A long-run fraction of missing samples, in [0, 1): a sensor that is always out measures nothing."""
    number = finite_float(name, value)
    if not 0.0 <= number < 1.0:
        raise ValueError(f"{name} must lie in [0, 1), got {value!r}")
    return number


def _check_outage(
    config: TrackerConfig | VisualOdometryConfig, probability_field: str, duration_field: str
) -> None:
    """The rules tying an outage pair to the rate; see :class:`rescue_env.sim.sensors.clock.Outages`."""
    owner = type(config).__name__
    rate_hz = config.rate_hz
    probability = getattr(config, probability_field)
    duration = getattr(config, duration_field)
    if duration * rate_hz < 1.0 - CLOCK_TOLERANCE_TICKS:
        raise ValueError(
            f"{owner}.{duration_field} must be at least one sample period "
            f"(1 / rate_hz = {1.0 / rate_hz:g} s), got {duration!r}"
        )
    # Outages are separated by at least one good sample, which bounds the missing fraction.
    p_end = min(1.0, 1.0 / (duration * rate_hz))
    if probability > 1.0 / (1.0 + p_end):
        raise ValueError(
            f"{owner}.{probability_field} must be at most {1.0 / (1.0 + p_end):g} when outages last "
            f"{duration:g} s on average at {rate_hz:g} Hz, got {probability!r}"
        )


@dataclass(frozen=True)
class EncoderConfig:
    """Incremental wheel encoders and steering-angle sensors.

    The defaults model a drive motor encoder seen through its gearbox at 4096
    counts per wheel revolution: at the nominal 0.25 m/s on 0.13 m wheels a
    wheel turns about 12 counts per 10 ms, so one count of quantization is
    about 0.02 m/s of one wheel's rolling speed.

    Attributes:
        rate_hz: samples per second.
        ticks_per_rev: encoder counts per wheel revolution.
        wheel_angle_noise_std_rad: Gaussian noise on each wheel angle before
            quantization (encoder eccentricity, backlash).
        steer_noise_std_rad: Gaussian noise on each measured steering angle
            (a potentiometer or servo feedback).
    """

    rate_hz: float = checked(100.0, positive_float)
    ticks_per_rev: int = checked(4096, positive_int)
    wheel_angle_noise_std_rad: float = checked(0.0, non_negative_float)
    steer_noise_std_rad: float = checked(0.002, non_negative_float)

    def __post_init__(self) -> None:
        validate_fields(self)

    @property
    def tick_rad(self) -> float:
        """Wheel angle of one count (rad)."""
        return 2.0 * math.pi / self.ticks_per_rev


@dataclass(frozen=True)
class TrackerConfig:
    """An external pose tracker like the HTC Vive the paper used.

    The defaults give sub-millimetre position jitter and a 50 ms first-order
    low-pass on the differenced velocity; together they leave about 9 mm/s of
    velocity noise per axis on a still rover (see
    :meth:`velocity_noise_std_mps`), close to the spread of the paper's
    "stopped" model (variance 0.000137 of the speed, 6.8 mm/s per axis).

    Dropouts follow a two-state (Gilbert) process: ``dropout_probability`` is
    the long-run fraction of samples that are missing and
    ``dropout_mean_duration_s`` the mean length of one outage. The duration
    must be at least one sample period, and the fraction at most
    ``1 / (1 + p_end)`` with ``p_end = min(1, 1 / (duration * rate_hz))``,
    since outages are separated by at least one good sample.

    Attributes:
        rate_hz: samples per second.
        position_noise_std_m: Gaussian noise per world axis of the measured position.
        orientation_noise_std_rad: small-angle rotation noise per body axis of the
            measured orientation.
        velocity_filter_time_constant_s: time constant of the first-order
            low-pass on the differenced velocities; 0 disables it.
        dropout_probability: long-run fraction of missing samples, in [0, 1).
        dropout_mean_duration_s: mean length of one dropout.
    """

    rate_hz: float = checked(100.0, positive_float)
    position_noise_std_m: float = checked(0.0005, non_negative_float)
    orientation_noise_std_rad: float = checked(0.001, non_negative_float)
    velocity_filter_time_constant_s: float = checked(0.05, non_negative_float)
    dropout_probability: float = checked(0.0, _outage_probability)
    dropout_mean_duration_s: float = checked(0.1, positive_float)

    def __post_init__(self) -> None:
        validate_fields(self)
        _check_outage(self, "dropout_probability", "dropout_mean_duration_s")

    @property
    def filter_gain(self) -> float:
        """Low-pass gain per sample at the nominal period: ``dt / (tau + dt)``."""
        dt = 1.0 / self.rate_hz
        return dt / (self.velocity_filter_time_constant_s + dt)

    def _differenced_noise_std(self, per_sample_std: float) -> float:
        # White noise of std s, differenced over dt and passed through y += a (x - y), has the
        # stationary variance 2 s^2 a^2 / (dt^2 (2 - a)) (sum of the squared impulse response).
        a = self.filter_gain
        return per_sample_std * self.rate_hz * math.sqrt(2.0 * a * a / (2.0 - a))

    def velocity_noise_std_mps(self) -> float:
        """Stationary std (m/s, per axis) of the linear velocity estimate of a still rover."""
        return self._differenced_noise_std(self.position_noise_std_m)

    def angular_velocity_noise_std_radps(self) -> float:
        """Stationary std (rad/s, per axis) of the angular velocity estimate of a still rover."""
        return self._differenced_noise_std(self.orientation_noise_std_rad)


@dataclass(frozen=True)
class VisualOdometryConfig:
    """Frame-to-frame visual odometry, the reference the paper proposes for real missions.

    At each frame the relative motion since the last good frame is measured
    with Gaussian noise whose std per axis grows with speed:
    ``floor + fraction * |true velocity|`` (linear and angular separately).
    A failed frame (texture loss, blur) yields no estimate; the next good frame
    is matched against the last good one. Failures follow the same two-state
    process, with the same limits, as the tracker's dropouts.

    Attributes:
        rate_hz: frames per second.
        linear_noise_fraction: linear noise std per m/s of true speed (dimensionless).
        linear_noise_floor_mps: linear noise std at rest.
        angular_noise_fraction: angular noise std per rad/s of true turn rate (dimensionless).
        angular_noise_floor_radps: angular noise std at rest.
        failure_probability: long-run fraction of failed frames, in [0, 1).
        failure_mean_duration_s: mean length of one failure.
    """

    rate_hz: float = checked(20.0, positive_float)
    linear_noise_fraction: float = checked(0.03, non_negative_float)
    linear_noise_floor_mps: float = checked(0.003, non_negative_float)
    angular_noise_fraction: float = checked(0.03, non_negative_float)
    angular_noise_floor_radps: float = checked(0.003, non_negative_float)
    failure_probability: float = checked(0.02, _outage_probability)
    failure_mean_duration_s: float = checked(0.1, positive_float)

    def __post_init__(self) -> None:
        validate_fields(self)
        _check_outage(self, "failure_probability", "failure_mean_duration_s")

    def linear_noise_std_mps(self, speed_mps: float | np.ndarray) -> float | np.ndarray:
        """Per-axis std (m/s) of the linear velocity estimate at a true speed (m/s)."""
        return self.linear_noise_floor_mps + self.linear_noise_fraction * np.abs(speed_mps)

    def angular_noise_std_radps(self, rate_radps: float | np.ndarray) -> float | np.ndarray:
        """Per-axis std (rad/s) of the angular velocity estimate at a true angular speed (rad/s)."""
        return self.angular_noise_floor_radps + self.angular_noise_fraction * np.abs(rate_radps)
