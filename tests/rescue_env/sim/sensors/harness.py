"""How the sensor tests drive sensors: tick by tick and in windows, comparisons, every sensor's calls."""

from __future__ import annotations

import numpy as np

from rescue_env.sim.sensors import (
    EncoderConfig,
    Encoders,
    GroundTruth,
    Tracker,
    TrackerConfig,
    VisualOdometry,
    VisualOdometryConfig,
    make_velocity_reference,
)
from tests.rescue_env.sim.sensors.trajectories import GEOMETRY, SENSOR_DT, CarOnArc, yaw_quaternions


def run(sensor, car: CarOnArc, n_samples: int, dt: float = SENSOR_DT, start: int = 1):
    """Call a velocity reference at every ``dt`` and return its readings."""
    return [
        sensor.measure(k * dt, car.position(k * dt), car.quaternion(k * dt))
        for k in range(start, start + n_samples)
    ]


def stacked(readings, field: str) -> np.ndarray:
    return np.stack([getattr(r, field) for r in readings])


def assert_same_readings(a, b):
    assert len(a) == len(b)
    for ra, rb in zip(a, b, strict=True):
        for x, y in zip(ra, rb, strict=True):
            np.testing.assert_array_equal(x, y)


def velocity_references():
    return [
        lambda n, rng: Tracker(TrackerConfig(dropout_probability=0.05), n, rng),
        lambda n, rng: VisualOdometry(VisualOdometryConfig(failure_probability=0.1), n, rng),
    ]


def sensor_calls():
    """(name, callable taking overrides) for every sensor's measure, with valid defaults."""
    rng = np.random.default_rng(0)
    pos, quat, vel = np.zeros((2, 3)), yaw_quaternions([0.0, 1.0]), np.zeros((2, 3))
    angles, steer = np.zeros((2, 4)), np.zeros((2, 2))
    encoders = Encoders(EncoderConfig(), GEOMETRY, 2, rng)
    tracker = Tracker(TrackerConfig(), 2, rng)
    vo = VisualOdometry(VisualOdometryConfig(), 2, rng)
    truth = GroundTruth(2)
    return {
        "encoders": (
            lambda wheel_angle_rad=angles, steer_angle_rad=steer, t_s=0.01: encoders.measure(
                t_s, wheel_angle_rad, steer_angle_rad
            ),
            {"wheel_angle_rad": angles, "steer_angle_rad": steer},
        ),
        "tracker": (
            lambda position=pos, quaternion=quat, t_s=0.01: tracker.measure(t_s, position, quaternion),
            {"position": pos, "quaternion": quat},
        ),
        "vo": (
            lambda position=pos, quaternion=quat, t_s=0.01: vo.measure(t_s, position, quaternion),
            {"position": pos, "quaternion": quat},
        ),
        "truth": (
            lambda position=pos, quaternion=quat, linear_velocity=vel, angular_velocity=vel: truth.measure(
                position, quaternion, linear_velocity, angular_velocity
            ),
            {"position": pos, "quaternion": quat, "linear_velocity": vel, "angular_velocity": vel},
        ),
    }


# Window lengths of one run: a mix, so windows start and end at arbitrary ticks.
WINDOWS = (10, 3, 1, 10, 7, 5, 10)


def encoder_inputs(car: CarOnArc):
    return lambda t: (car.wheel_angles(t), np.broadcast_to(car.steer, (car.n, 2)))


def pose_inputs(car: CarOnArc):
    return lambda t: (car.position(t), car.quaternion(t))


def make_encoders(config: EncoderConfig):
    return lambda n, rng: Encoders(config, GEOMETRY, n, rng)


SENSORS = {
    # name: (constructor (n, rng) -> sensor, inputs for a car, whether reset takes a pose)
    "encoders": (make_encoders(EncoderConfig(wheel_angle_noise_std_rad=0.001)), encoder_inputs),
    "encoders_slower": (make_encoders(EncoderConfig(rate_hz=50.0)), encoder_inputs),
    "tracker": (lambda n, rng: Tracker(TrackerConfig(), n, rng), pose_inputs),
    "tracker_unfiltered": (
        lambda n, rng: Tracker(TrackerConfig(velocity_filter_time_constant_s=0.0), n, rng),
        pose_inputs,
    ),
    "tracker_dropouts": (lambda n, rng: Tracker(TrackerConfig(dropout_probability=0.1), n, rng), pose_inputs),
    "tracker_slower": (lambda n, rng: Tracker(TrackerConfig(rate_hz=50.0), n, rng), pose_inputs),
    "visual_odometry": (
        lambda n, rng: VisualOdometry(VisualOdometryConfig(failure_probability=0.1), n, rng),
        pose_inputs,
    ),
    "mixed": (
        lambda n, rng: make_velocity_reference([TrackerConfig(), VisualOdometryConfig()] * (n // 2), rng),
        pose_inputs,
    ),
}


def run_windows(sensor, inputs, windows=WINDOWS, start_tick: int = 1, dt: float = SENSOR_DT):
    """Feed ``sensor`` windows of these lengths; returns the list of window readings."""
    out, k = [], start_tick
    for steps in windows:
        ticks = np.arange(k, k + steps)
        values = [inputs(tick * dt) for tick in ticks]
        arrays = [np.stack([v[j] for v in values]) for j in range(2)]
        out.append(sensor.measure_window(ticks * dt, *arrays))
        k += steps
    return out


def run_ticks(sensor, inputs, n_ticks: int, start_tick: int = 1, dt: float = SENSOR_DT):
    return [sensor.measure(k * dt, *inputs(k * dt)) for k in range(start_tick, start_tick + n_ticks)]


def assert_window_matches_ticks(windows, ticks, rtol: float = 1e-12, atol: float = 1e-15):
    k = 0
    for window in windows:
        steps = np.asarray(window[0]).shape[0]
        for j in range(steps):
            tick = ticks[k + j]
            for name, expected, got in zip(tick._fields, tick, window, strict=True):
                np.testing.assert_allclose(
                    np.asarray(got[j], dtype=float),
                    np.asarray(expected, dtype=float),
                    rtol,
                    atol,
                    err_msg=name,
                )
        k += steps
    assert k == len(ticks)


def fresh_pair(name: str, n: int, seed: int, car: CarOnArc, reset: bool = True):
    make, inputs = SENSORS[name]
    a, b = make(n, np.random.default_rng(seed)), make(n, np.random.default_rng(seed))
    if reset:
        first = inputs(car)(0.0)
        a.reset(0.0, *first)
        b.reset(0.0, *first)
    return a, b, inputs(car)
