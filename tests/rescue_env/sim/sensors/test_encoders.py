"""Wheel encoders on synthetic arcs: quantization, the assumed twist, noise, rates and batching."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rescue_env.sim.kinematics import forward_kinematics
from rescue_env.sim.sensors import EncoderConfig, Encoders
from rescue_env.sim.sensors import encoders as encoders_module
from tests.rescue_env.sim.sensors.harness import stacked
from tests.rescue_env.sim.sensors.trajectories import GEOMETRY, SENSOR_DT, CarOnArc


def encoder_bound(car: CarOnArc, config: EncoderConfig, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Worst-case |error| of the assumed (v, w) when each wheel speed is off by less than one count per dt.

    Forward kinematics is linear in the wheel speeds, so the bound is the sum of
    the absolute responses to one count on each wheel.
    """
    eye = np.broadcast_to(np.eye(4), (car.n, 4, 4))
    steer = np.broadcast_to(car.steer[:, None, :], (car.n, 4, 2))
    v_unit, w_unit = forward_kinematics(eye, steer, GEOMETRY)
    count = config.tick_rad / dt
    return np.abs(v_unit).sum(axis=1) * count, np.abs(w_unit).sum(axis=1) * count


def test_encoder_ticks_are_floor_quantized_and_speed_is_their_difference_over_the_period():
    config = EncoderConfig(ticks_per_rev=512, steer_noise_std_rad=0.0)
    car = CarOnArc([0.25, 0.1], [0.0, 0.5])
    encoders = Encoders(config, GEOMETRY, 2, np.random.default_rng(0))
    encoders.reset(0.0, car.wheel_angles(0.0), car.steer)
    previous = np.zeros((2, 4), dtype=np.int64)
    for k in range(1, 200):
        t = k * SENSOR_DT
        reading = encoders.measure(t, car.wheel_angles(t), car.steer)
        expected = np.floor(car.wheel_angles(t) / config.tick_rad).astype(np.int64)
        np.testing.assert_array_equal(reading.ticks, expected)
        np.testing.assert_allclose(
            reading.wheel_speed_radps, (expected - previous) * config.tick_rad / SENSOR_DT, rtol=1e-12
        )
        previous = expected
    assert reading.ticks.dtype == np.int64


def test_encoder_speed_averages_to_the_true_speed():
    config = EncoderConfig(ticks_per_rev=1024, steer_noise_std_rad=0.0)
    car = CarOnArc([0.25, 0.05], [0.0, -0.8])
    encoders = Encoders(config, GEOMETRY, 2, np.random.default_rng(0))
    encoders.reset(0.0, car.wheel_angles(0.0), car.steer)
    n = 1000
    speeds = np.stack(
        [
            encoders.measure(k * SENSOR_DT, car.wheel_angles(k * SENSOR_DT), car.steer).wheel_speed_radps
            for k in range(1, n + 1)
        ]
    )
    # Counts telescope: the mean over T is exact to one count over T.
    np.testing.assert_allclose(speeds.mean(axis=0), car.wheel_speed, atol=config.tick_rad / (n * SENSOR_DT))
    # And each sample is within one count per period of the truth.
    assert np.abs(speeds - car.wheel_speed).max() < config.tick_rad / SENSOR_DT


@pytest.mark.parametrize("curvature", [0.0, 0.6, -0.9])
def test_assumed_twist_matches_truth_on_straight_and_circular_paths(curvature):
    config = EncoderConfig(steer_noise_std_rad=0.0)
    car = CarOnArc([0.25, 0.15], [curvature, curvature])
    encoders = Encoders(config, GEOMETRY, 2, np.random.default_rng(0))
    encoders.reset(0.0, car.wheel_angles(0.0), car.steer)
    readings = [
        encoders.measure(k * SENSOR_DT, car.wheel_angles(k * SENSOR_DT), car.steer) for k in range(1, 501)
    ]
    v = stacked(readings, "v_body_mps")
    w = stacked(readings, "w_body_radps")
    v_bound, w_bound = encoder_bound(car, config, SENSOR_DT)
    assert np.all(np.abs(v - car.v_body()) <= v_bound + 1e-12)
    assert np.all(np.abs(w - car.w_body()) <= w_bound + 1e-12)
    # Over 5 s the quantization averages out to far below one count.
    np.testing.assert_allclose(v.mean(axis=0), car.v_body(), atol=2e-4)
    np.testing.assert_allclose(w.mean(axis=0), car.w_body(), atol=2e-4)
    # The bound is meaningful: one count per period is a few percent of the speed, not a free pass.
    assert v_bound[0, 0] < 0.1 * car.v[0]


def test_encoder_noise_matches_its_configuration_and_is_reproducible():
    config = EncoderConfig(ticks_per_rev=1 << 20, wheel_angle_noise_std_rad=0.002, steer_noise_std_rad=0.004)
    car = CarOnArc([0.2], [0.3])

    def record(seed):
        enc = Encoders(config, GEOMETRY, 1, np.random.default_rng(seed))
        enc.reset(0.0, car.wheel_angles(0.0), car.steer)
        return [
            enc.measure(k * SENSOR_DT, car.wheel_angles(k * SENSOR_DT), car.steer) for k in range(1, 4001)
        ]

    a, b, c = record(1), record(1), record(2)
    steer_a = stacked(a, "steer_angle_rad")
    np.testing.assert_array_equal(steer_a, stacked(b, "steer_angle_rad"))
    np.testing.assert_array_equal(stacked(a, "ticks"), stacked(b, "ticks"))
    assert not np.array_equal(steer_a, stacked(c, "steer_angle_rad"))
    assert np.std(steer_a - car.steer) == pytest.approx(0.004, rel=0.05)
    # Differenced angle noise: std sqrt(2) sigma / dt on each wheel speed.
    speed = stacked(a, "wheel_speed_radps")[1:]
    assert np.std(speed - car.wheel_speed) == pytest.approx(math.sqrt(2) * 0.002 / SENSOR_DT, rel=0.05)


def test_encoders_sample_at_their_own_rate_and_hold_in_between():
    car = CarOnArc([0.25], [0.0])
    encoders = Encoders(EncoderConfig(rate_hz=50.0), GEOMETRY, 1, np.random.default_rng(0))
    encoders.reset(0.0, car.wheel_angles(0.0), car.steer)
    readings = [
        encoders.measure(k * 0.005, car.wheel_angles(k * 0.005), car.steer) for k in range(1, 41)
    ]  # 200 Hz calls
    fresh = [r.fresh for r in readings]
    assert fresh == [k % 4 == 0 for k in range(1, 41)]
    for k in range(1, 40):
        if not readings[k].fresh:
            assert readings[k].ticks is readings[k - 1].ticks


def test_encoders_without_a_reference_start_at_zero_on_the_first_sample():
    car = CarOnArc([0.25], [0.0])
    encoders = Encoders(EncoderConfig(), GEOMETRY, 1, np.random.default_rng(0))
    first = encoders.measure(0.5, car.wheel_angles(0.5), car.steer)
    assert first.fresh and np.all(first.ticks == 0) and np.all(first.wheel_speed_radps == 0)
    second = encoders.measure(0.51, car.wheel_angles(0.51), car.steer)
    assert second.v_body_mps[0, 0] == pytest.approx(0.25, abs=0.03)


def test_encoder_batch_of_two_equals_two_singles():
    config = EncoderConfig(wheel_angle_noise_std_rad=0.001)
    car = CarOnArc([0.25, 0.1], [0.4, -0.2])

    def record(encoders, c):
        encoders.reset(0.0, c.wheel_angles(0.0), c.steer)
        return [
            encoders.measure(k * SENSOR_DT, c.wheel_angles(k * SENSOR_DT), c.steer) for k in range(1, 200)
        ]

    batch = record(Encoders(config, GEOMETRY, 2, np.random.default_rng(7)), car)
    children = np.random.default_rng(7).spawn(2)
    for i in range(2):
        single = record(
            Encoders(config, GEOMETRY, 1, [children[i]]), CarOnArc(car.v[i : i + 1], car.k[i : i + 1])
        )
        for rb, rs in zip(batch, single, strict=True):
            for x, y in zip(rb[:-1], rs[:-1], strict=True):
                np.testing.assert_array_equal(x[i], y[0])


def test_encoders_need_a_geometry():
    with pytest.raises(ValueError, match="geometry"):
        Encoders(EncoderConfig(), None, 1, np.random.default_rng(0))


def _window_run(config: EncoderConfig, n: int, seed: int) -> list[bytes]:
    """The bytes of every field of the windows of a random drive (stops, reversals, hard steering)."""
    rng = np.random.default_rng(seed)
    encoders = Encoders(config, GEOMETRY, n, np.random.default_rng(seed))
    angles = rng.uniform(-50, 50, (n, 4))
    encoders.reset(0.0, angles, np.zeros((n, 2)))
    out, t = [], 0.0
    for steps in (5, 10, 1, 3, 5, 16, 5, 2):
        times = [t + k / config.rate_hz for k in range(1, steps + 1)]
        t = times[-1]
        rates = rng.normal(0, 3, (steps, n, 4)) * rng.integers(0, 2, (steps, n, 1))
        wheel = angles + np.cumsum(rates / config.rate_hz, axis=0)
        angles = wheel[-1]
        steer = rng.uniform(-0.7, 0.7, (steps, n, 2)) * rng.integers(0, 2, (steps, n, 1))
        reading = encoders.measure_window(times, wheel, steer)
        out += [np.asarray(x).tobytes() for x in reading] + [str(np.asarray(reading.ticks).dtype).encode()]
    return out


@pytest.mark.parametrize("n", [1, 2, 3])
@pytest.mark.parametrize("noise", [0.0, 0.002])
def test_windows_on_floats_give_the_array_paths_bits(monkeypatch, n, noise):
    config = EncoderConfig(rate_hz=50.0, wheel_angle_noise_std_rad=noise / 2, steer_noise_std_rad=noise)
    for seed in range(4):
        monkeypatch.setattr(encoders_module, "FLOAT_PATH_MAX_SAMPLES", 10**6)
        floats = _window_run(config, n, seed)
        monkeypatch.setattr(encoders_module, "FLOAT_PATH_MAX_SAMPLES", 0)
        assert floats == _window_run(config, n, seed)
