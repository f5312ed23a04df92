"""Sensor windows: ``measure_window`` over T ticks equals T calls of ``measure``, in every regime."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rescue_env.sim.sensors import (
    EncoderConfig,
    Encoders,
    Tracker,
    TrackerConfig,
    VisualOdometry,
    VisualOdometryConfig,
    make_velocity_reference,
)
from tests.rescue_env.sim.test_sensors import GEOMETRY, SENSOR_DT, CarOnArc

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


@pytest.mark.parametrize("name", sorted(SENSORS))
def test_windows_equal_tick_by_tick_measurements(name):
    car = CarOnArc([0.25, 0.1], [0.4, -0.2])
    a, b, inputs = fresh_pair(name, 2, 3, car)
    ticks = run_ticks(a, inputs, sum(WINDOWS))
    windows = run_windows(b, inputs)
    assert_window_matches_ticks(windows, ticks)
    # The state after the windows is the state after the ticks: the next per-tick call agrees.
    t = (sum(WINDOWS) + 1) * SENSOR_DT
    assert_window_matches_ticks(
        [tuple(np.asarray(x)[None] for x in b.measure(t, *inputs(t)))], [a.measure(t, *inputs(t))]
    )


@pytest.mark.parametrize("name", ["encoders", "tracker", "tracker_unfiltered"])
def test_windows_equal_ticks_at_irregular_tick_times(name):
    # Periods between 1 and 3 sample periods: every tick is still a sample, each with its own dt.
    car = CarOnArc([0.25, 0.1], [0.4, -0.2])
    a, b, inputs = fresh_pair(name, 2, 8, car)
    times = np.cumsum(np.random.default_rng(1).uniform(1.0, 3.0, sum(WINDOWS))) * SENSOR_DT
    ticks = [a.measure(t, *inputs(t)) for t in times]
    windows, k = [], 0
    for steps in WINDOWS:
        t = times[k : k + steps]
        values = [inputs(x) for x in t]
        windows.append(b.measure_window(t, *(np.stack([v[j] for v in values]) for j in range(2))))
        k += steps
    assert_window_matches_ticks(windows, ticks)


@pytest.mark.parametrize("name", ["encoders", "tracker"])
def test_a_window_right_after_construction_equals_ticks(name):
    # No reset pose: the first sample only initialises the sensor.
    car = CarOnArc([0.2, 0.3], [0.0, 0.5])
    a, b, inputs = fresh_pair(name, 2, 5, car, reset=False)
    assert_window_matches_ticks(run_windows(b, inputs), run_ticks(a, inputs, sum(WINDOWS)))


@pytest.mark.parametrize("name", ["encoders", "tracker", "mixed"])
def test_windows_of_a_batch_of_two_equal_two_single_rover_sensors(name):
    make, inputs = SENSORS[name]
    n = 4 if name == "mixed" else 2
    car = CarOnArc(np.linspace(0.1, 0.3, n), np.linspace(-0.3, 0.4, n))
    batch = make(n, np.random.default_rng(11))
    batch.reset(0.0, *inputs(car)(0.0))
    batch_windows = run_windows(batch, inputs(car))
    children = np.random.default_rng(11).spawn(n)
    for i in range(n if name != "mixed" else 0):
        single_car = CarOnArc(car.v[i : i + 1], car.k[i : i + 1])
        single = make(1, [children[i]])
        single.reset(0.0, *inputs(single_car)(0.0))
        for wb, ws in zip(batch_windows, run_windows(single, inputs(single_car)), strict=True):
            for xb, xs in zip(wb, ws, strict=True):
                xb, xs = np.asarray(xb), np.asarray(xs)
                if xb.ndim >= 2:  # per-rover fields (the encoders' fresh flag is per tick)
                    np.testing.assert_array_equal(xb[:, i], xs[:, 0])
    if name == "mixed":  # a mixed sensor gives each rover its own sensor's readings
        trackers = make_velocity_reference([TrackerConfig()] * n, np.random.default_rng(11))
        trackers.reset(0.0, *inputs(car)(0.0))
        for wm, wt in zip(batch_windows, run_windows(trackers, inputs(car)), strict=True):
            for xm, xt in zip(wm, wt, strict=True):
                np.testing.assert_array_equal(np.asarray(xm)[:, 0::2], np.asarray(xt)[:, 0::2])


def test_the_same_seed_gives_the_same_windows_and_another_seed_does_not():
    car = CarOnArc([0.25, 0.1], [0.4, -0.2])
    a, b, inputs = fresh_pair("tracker", 2, 42, car)
    other, _, _ = fresh_pair("tracker", 2, 43, car)
    wa, wb, wo = (run_windows(sensor, inputs) for sensor in (a, b, other))
    for ra, rb in zip(wa, wb, strict=True):
        for xa, xb in zip(ra, rb, strict=True):
            np.testing.assert_array_equal(xa, xb)
    assert not np.array_equal(wo[0].v_body_mps, wa[0].v_body_mps)


def test_window_readings_are_read_only_and_inputs_are_copied():
    car = CarOnArc([0.25], [0.0])
    a, b, inputs = fresh_pair("tracker", 1, 0, car)
    t = np.arange(1, 6) * SENSOR_DT
    position = np.stack([car.position(x) for x in t])
    quaternion = np.stack([car.quaternion(x) for x in t])
    window = a.measure_window(t, position, quaternion)
    reference = b.measure_window(t, position.copy(), quaternion.copy())
    position[:] = np.nan  # scribbling on the caller's buffers afterwards must not matter
    np.testing.assert_array_equal(window.v_body_mps, reference.v_body_mps)
    for field in window:
        with pytest.raises(ValueError, match="read-only"):
            np.asarray(field).flat[0] = 0
    encoders = Encoders(EncoderConfig(), GEOMETRY, 1, np.random.default_rng(0))
    reading = encoders.measure_window(t, np.zeros((5, 1, 4)), np.zeros((5, 1, 2)))
    with pytest.raises(ValueError, match="read-only"):
        reading.ticks[0, 0, 0] = 1


@pytest.mark.parametrize("name", ["encoders", "tracker", "visual_odometry", "mixed"])
def test_bad_windows_are_rejected_naming_the_problem(name):
    make, inputs = SENSORS[name]
    sensor = make(2, np.random.default_rng(0))
    car = CarOnArc([0.25, 0.1], [0.4, -0.2])
    field = "wheel_angle_rad" if name == "encoders" else "position"
    t = np.arange(1, 7) * SENSOR_DT  # includes a visual odometry frame (20 Hz)
    values = [inputs(car)(x) for x in t]
    arrays = [np.stack([v[j] for v in values]) for j in range(2)]
    bad = arrays[0].copy()
    bad[2, 1, 0] = math.nan
    with pytest.raises(ValueError, match=f"{field} must be finite.*tick 2"):
        sensor.measure_window(t, bad, arrays[1])
    with pytest.raises(ValueError, match=f"{field} must have shape"):
        sensor.measure_window(t, arrays[0][:, :1], arrays[1])
    with pytest.raises(ValueError, match="t_s must be a 1-d array"):
        sensor.measure_window(np.array([]), arrays[0][:0], arrays[1][:0])
    with pytest.raises(ValueError, match="t_s must be finite"):
        sensor.measure_window(np.array([0.01, math.nan, 0.03, 0.04, 0.05, 0.06]), *arrays)
    with pytest.raises(ValueError, match="t_s must not decrease"):
        sensor.measure_window(t[::-1], *arrays)
    sensor.measure_window(t, *arrays)
    with pytest.raises(ValueError, match="t_s must not decrease"):
        sensor.measure_window(t, *arrays)  # the same times again: before the last tick


def test_a_non_unit_quaternion_in_a_window_is_rejected():
    tracker = Tracker(TrackerConfig(), 2, np.random.default_rng(0))
    car = CarOnArc([0.25, 0.1], [0.4, -0.2])
    tracker.reset(0.0, car.position(0.0), car.quaternion(0.0))
    t = np.arange(1, 4) * SENSOR_DT
    quaternion = np.stack([car.quaternion(x) for x in t])
    quaternion[1, 0] *= 2.0
    with pytest.raises(ValueError, match="unit quaternions"):
        tracker.measure_window(t, np.stack([car.position(x) for x in t]), quaternion)
