"""Visual odometry on synthetic arcs: speed-dependent noise, frame rate, dead reckoning, drift, failures."""

from __future__ import annotations

import numpy as np
import pytest

from rescue_env.sim.sensors import VisualOdometry, VisualOdometryConfig
from tests.rescue_env.sim.sensors.harness import run, stacked
from tests.rescue_env.sim.sensors.trajectories import CarOnArc


def test_visual_odometry_noise_grows_with_speed():
    config = VisualOdometryConfig(failure_probability=0.0)
    dt = 1.0 / config.rate_hz
    stds = {}
    for speed in (0.05, 0.3):
        car = CarOnArc(np.full(4, speed), np.zeros(4))
        vo = VisualOdometry(config, 4, np.random.default_rng(5))
        vo.reset(0.0, car.position(0.0), car.quaternion(0.0))
        v = stacked(run(vo, car, 1500, dt=dt), "v_body_mps")
        err = v - car.v_body()
        stds[speed] = err.std(axis=(0, 1))
        np.testing.assert_allclose(stds[speed], config.linear_noise_std_mps(speed), rtol=0.06)
    assert np.all(stds[0.3] > 1.5 * stds[0.05])


def test_visual_odometry_angular_noise_grows_with_turn_rate():
    config = VisualOdometryConfig(failure_probability=0.0)
    dt = 1.0 / config.rate_hz
    car = CarOnArc(np.full(4, 0.25), np.full(4, 0.9))
    vo = VisualOdometry(config, 4, np.random.default_rng(5))
    vo.reset(0.0, car.position(0.0), car.quaternion(0.0))
    w = stacked(run(vo, car, 1500, dt=dt), "w_body_radps")
    rate = 0.25 * 0.9
    assert (w - car.w_body()).std() == pytest.approx(float(config.angular_noise_std_radps(rate)), rel=0.06)


def test_visual_odometry_runs_at_its_lower_rate_and_holds_between_frames():
    car = CarOnArc([0.25], [0.3])
    vo = VisualOdometry(
        VisualOdometryConfig(rate_hz=20.0, failure_probability=0.0), 1, np.random.default_rng(0)
    )
    vo.reset(0.0, car.position(0.0), car.quaternion(0.0))
    readings = run(vo, car, 50)  # 100 Hz calls
    assert [bool(r.fresh[0]) for r in readings] == [k % 5 == 0 for k in range(1, 51)]
    for k in range(1, 50):
        if not readings[k].fresh[0]:
            assert readings[k].v_body_mps is readings[k - 1].v_body_mps
            assert readings[k].valid[0] == readings[k - 1].valid[0]


def test_visual_odometry_without_noise_dead_reckons_the_true_pose():
    config = VisualOdometryConfig(
        linear_noise_fraction=0.0,
        linear_noise_floor_mps=0.0,
        angular_noise_fraction=0.0,
        angular_noise_floor_radps=0.0,
        failure_probability=0.0,
    )
    car = CarOnArc([0.25, 0.1], [0.5, 0.0])
    vo = VisualOdometry(config, 2, np.random.default_rng(0))
    vo.reset(0.0, car.position(0.0), car.quaternion(0.0))
    readings = run(vo, car, 400, dt=0.05)  # 20 s, most of a circle
    t = 400 * 0.05
    last = readings[-1]
    np.testing.assert_allclose(last.pose_xyyaw[:, :2], car.position(t)[:, :2], atol=1e-9)
    np.testing.assert_allclose(np.cos(last.pose_xyyaw[:, 2] - car.yaw(t)), 1.0, atol=1e-12)
    # Mean velocity over the frame, in the body axes at its start: the chord of the arc.
    half = car.v * car.k * 0.05 / 2
    chord = np.where(half == 0, 1.0, np.sin(half) / np.where(half == 0, 1.0, half))
    np.testing.assert_allclose(
        np.hypot(last.v_body_mps[:, 0], last.v_body_mps[:, 1]),
        np.hypot(car.v_body()[:, 0], car.v_body()[:, 1]) * chord,
        rtol=1e-9,
    )


def test_visual_odometry_pose_drifts_like_a_random_walk():
    n_rovers = 32
    car = CarOnArc(np.full(n_rovers, 0.25), np.zeros(n_rovers))
    vo = VisualOdometry(VisualOdometryConfig(failure_probability=0.0), n_rovers, np.random.default_rng(9))
    vo.reset(0.0, car.position(0.0), car.quaternion(0.0))
    pose = stacked(run(vo, car, 1200, dt=0.05), "pose_xyyaw")

    def rms_error(frame):
        return np.sqrt(
            np.mean(np.sum((pose[frame, :, :2] - car.position((frame + 1) * 0.05)[:, :2]) ** 2, axis=1))
        )

    early, late = rms_error(99), rms_error(1199)  # 5 s and 60 s
    assert late > 2.0 * early > 0


def test_visual_odometry_failures_occur_at_the_configured_rate():
    config = VisualOdometryConfig(failure_probability=0.05, failure_mean_duration_s=0.1)
    car = CarOnArc(np.full(8, 0.25), np.zeros(8))
    vo = VisualOdometry(config, 8, np.random.default_rng(2))
    vo.reset(0.0, car.position(0.0), car.quaternion(0.0))
    readings = run(vo, car, 3000, dt=0.05)
    valid = stacked(readings, "valid")
    assert 1 - valid.mean() == pytest.approx(0.05, rel=0.15)
    v = stacked(readings, "v_body_mps")
    held = ~valid[1:]
    np.testing.assert_array_equal(v[1:][held], v[:-1][held])
    # The next good frame is matched against the last good one: still the right speed.
    assert np.abs(v[..., 0][valid] - 0.25).max() < 0.1
