"""The pose tracker on synthetic arcs: noise statistics, differencing, filtering, dropouts, rates, windows."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rescue_env.sim.sensors import Tracker, TrackerConfig
from tests.rescue_env.sim.sensors.harness import fresh_pair, run, run_windows, stacked
from tests.rescue_env.sim.sensors.trajectories import SENSOR_DT, CarOnArc


def test_tracker_noise_statistics_match_the_configuration():
    config = TrackerConfig(position_noise_std_m=0.001, orientation_noise_std_rad=0.002)
    n_rovers, n_samples = 4, 5000
    car = CarOnArc(np.zeros(n_rovers), np.zeros(n_rovers))  # parked
    tracker = Tracker(config, n_rovers, np.random.default_rng(3))
    tracker.reset(0.0, car.position(0.0), car.quaternion(0.0))
    readings = run(tracker, car, n_samples)
    pose = stacked(readings, "pose_xyyaw")
    v = stacked(readings, "v_body_mps")[200:]  # past the filter's start-up
    w = stacked(readings, "w_body_radps")[200:]
    assert np.std(pose[..., :2] - car.position(0.0)[:, :2]) == pytest.approx(0.001, rel=0.03)
    assert np.std(pose[..., 2]) == pytest.approx(0.002, rel=0.03)
    # Differencing then low-pass filtering: 2 s^2 a^2 / (dt^2 (2 - a)) per axis.
    assert np.std(v) == pytest.approx(config.velocity_noise_std_mps(), rel=0.06)
    assert np.std(w) == pytest.approx(config.angular_velocity_noise_std_radps(), rel=0.06)
    assert abs(np.mean(v)) < 0.1 * config.velocity_noise_std_mps()


def test_tracker_default_noise_is_millimetre_level_and_near_the_papers_stopped_model():
    config = TrackerConfig()
    assert 1e-4 <= config.position_noise_std_m <= 2e-3
    # The paper's stopped model: |v_m| half-normal with variance 0.000137, i.e. 3 sigma^2 over three axes.
    assert config.velocity_noise_std_mps() == pytest.approx(math.sqrt(0.000137 / 3), rel=0.5)


def test_tracker_without_filter_differences_exactly():
    config = TrackerConfig(
        position_noise_std_m=0.0, orientation_noise_std_rad=0.0, velocity_filter_time_constant_s=0.0
    )
    car = CarOnArc([0.25, 0.25], [0.0, 0.8])
    tracker = Tracker(config, 2, np.random.default_rng(0))
    tracker.reset(0.0, car.position(0.0), car.quaternion(0.0))
    readings = run(tracker, car, 300)
    v = stacked(readings, "v_body_mps")
    w = stacked(readings, "w_body_radps")
    # A constant yaw rate differences exactly; the chord of the arc lags the tangent by half a sample.
    np.testing.assert_allclose(w, np.broadcast_to(car.w_body(), w.shape), atol=1e-9)
    np.testing.assert_allclose(v[:, 0], np.broadcast_to(car.v_body()[0], v[:, 0].shape), atol=1e-12)
    yaw_step = car.v[1] * car.k[1] * SENSOR_DT
    np.testing.assert_allclose(
        v[:, 1], np.broadcast_to(car.v_body()[1], v[:, 1].shape), atol=car.v[1] * yaw_step
    )
    assert np.all(stacked(readings, "valid")) and np.all(stacked(readings, "fresh"))


def test_tracker_rotates_into_the_body_frame_with_its_measured_orientation():
    # Exact positions, noisy orientation, no filter: the true world velocity seen through a heading
    # that is off by e shows up as a sideways velocity of about -v e.
    sigma = 0.05
    config = TrackerConfig(
        position_noise_std_m=0.0, orientation_noise_std_rad=sigma, velocity_filter_time_constant_s=0.0
    )
    car = CarOnArc(np.full(4, 0.25), np.zeros(4))
    tracker = Tracker(config, 4, np.random.default_rng(8))
    tracker.reset(0.0, car.position(0.0), car.quaternion(0.0))
    readings = run(tracker, car, 2000)
    lateral = stacked(readings, "v_body_mps")[..., 1]
    yaw_error = stacked(readings, "pose_xyyaw")[..., 2]
    # Roll and pitch noise blur the relation at second order only.
    assert np.corrcoef(lateral.ravel(), -np.sin(yaw_error).ravel())[0, 1] > 0.99
    assert np.std(lateral) == pytest.approx(0.25 * sigma, rel=0.05)


def test_tracker_filter_settles_on_the_true_body_twist():
    config = TrackerConfig(position_noise_std_m=0.0, orientation_noise_std_rad=0.0)
    car = CarOnArc([0.25, 0.2], [0.0, -0.6])
    tracker = Tracker(config, 2, np.random.default_rng(0))
    tracker.reset(0.0, car.position(0.0), car.quaternion(0.0))
    readings = run(tracker, car, 400)
    v = stacked(readings, "v_body_mps")
    # The rover starts "at rest" for the filter: the estimate rises with time constant tau ...
    assert v[2, 0, 0] < 0.5 * car.v[0]
    # ... and settles; a world-frame low-pass of a turning velocity lags by about w (tau + dt / 2).
    lag = np.abs(car.v * car.k) * (config.velocity_filter_time_constant_s + SENSOR_DT / 2)
    np.testing.assert_allclose(v[-1], car.v_body(), atol=float((car.v * lag).max()) + 1e-4)
    np.testing.assert_allclose(readings[-1].w_body_radps, car.w_body(), atol=1e-6)


def test_tracker_dropouts_occur_at_the_configured_rate_and_hold_the_last_estimate():
    config = TrackerConfig(dropout_probability=0.1, dropout_mean_duration_s=0.05)
    n_rovers = 4
    car = CarOnArc(np.full(n_rovers, 0.2), np.zeros(n_rovers))
    tracker = Tracker(config, n_rovers, np.random.default_rng(11))
    tracker.reset(0.0, car.position(0.0), car.quaternion(0.0))
    readings = run(tracker, car, 6000)
    valid = stacked(readings, "valid")
    fresh = stacked(readings, "fresh")
    np.testing.assert_array_equal(valid, fresh)
    assert 1 - valid.mean() == pytest.approx(0.1, rel=0.15)
    # Mean outage length: 0.05 s = 5 samples.
    starts = (~valid[1:] & valid[:-1]).sum()
    assert (~valid[1:]).sum() / starts == pytest.approx(5.0, rel=0.15)
    v = stacked(readings, "v_body_mps")
    pose = stacked(readings, "pose_xyyaw")
    held = ~valid[1:]
    np.testing.assert_array_equal(v[1:][held], v[:-1][held])
    np.testing.assert_array_equal(pose[1:][held], pose[:-1][held])
    # After outages the estimate is still right: the next good sample differences across the gap.
    good = valid[500:]
    assert np.abs(v[500:, :, 0][good] - 0.2).max() < 0.05


def test_tracker_samples_at_its_rate_and_flags_freshness():
    car = CarOnArc([0.2], [0.0])
    tracker = Tracker(TrackerConfig(rate_hz=50.0), 1, np.random.default_rng(0))
    tracker.reset(0.0, car.position(0.0), car.quaternion(0.0))
    readings = run(tracker, car, 20)  # 100 Hz calls
    assert [bool(r.fresh[0]) for r in readings] == [k % 2 == 0 for k in range(1, 21)]
    assert all(r.valid[0] for r in readings)
    assert readings[2].v_body_mps is readings[2].v_body_mps
    np.testing.assert_array_equal(readings[2].v_body_mps, readings[1].v_body_mps)


def test_tracker_without_reset_pose_is_invalid_until_it_has_two_samples():
    car = CarOnArc([0.2], [0.0])
    tracker = Tracker(TrackerConfig(), 1, np.random.default_rng(0))
    first, second = run(tracker, car, 2)
    assert not first.valid[0] and not first.fresh[0]
    assert second.valid[0] and second.fresh[0]


def test_the_same_seed_gives_the_same_windows_and_another_seed_does_not():
    car = CarOnArc([0.25, 0.1], [0.4, -0.2])
    a, b, inputs = fresh_pair("tracker", 2, 42, car)
    other, _, _ = fresh_pair("tracker", 2, 43, car)
    wa, wb, wo = (run_windows(sensor, inputs) for sensor in (a, b, other))
    for ra, rb in zip(wa, wb, strict=True):
        for xa, xb in zip(ra, rb, strict=True):
            np.testing.assert_array_equal(xa, xb)
    assert not np.array_equal(wo[0].v_body_mps, wa[0].v_body_mps)


def test_a_non_unit_quaternion_in_a_window_is_rejected():
    tracker = Tracker(TrackerConfig(), 2, np.random.default_rng(0))
    car = CarOnArc([0.25, 0.1], [0.4, -0.2])
    tracker.reset(0.0, car.position(0.0), car.quaternion(0.0))
    t = np.arange(1, 4) * SENSOR_DT
    quaternion = np.stack([car.quaternion(x) for x in t])
    quaternion[1, 0] *= 2.0
    with pytest.raises(ValueError, match="unit quaternions"):
        tracker.measure_window(t, np.stack([car.position(x) for x in t]), quaternion)
