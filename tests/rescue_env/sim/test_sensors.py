"""Sensors on synthetic kinematic trajectories: no physics needed, the truth is known in closed form."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from rescue_env.sim.kinematics import (
    AckermannGeometry,
    ackermann_steer_angles,
    ackermann_wheel_speeds,
    forward_kinematics,
)
from rescue_env.sim.sensors import (
    EncoderConfig,
    Encoders,
    GroundTruth,
    MeasuredVelocitySensor,
    PerRoverVelocitySensor,
    Tracker,
    TrackerConfig,
    VisualOdometry,
    VisualOdometryConfig,
    make_velocity_reference,
)

GEOMETRY = AckermannGeometry(wheelbase_m=0.5, track_m=0.45, wheel_radius_m=0.13)
SENSOR_DT = 0.01


def yaw_quaternions(yaw: np.ndarray) -> np.ndarray:
    yaw = np.asarray(yaw, dtype=float)
    return np.stack([np.zeros_like(yaw), np.zeros_like(yaw), np.sin(yaw / 2), np.cos(yaw / 2)], axis=-1)


class CarOnArc:
    """A car-like rover driving at rear-axle speed ``speed`` on curvature ``curvature`` (0: straight).

    Vectorised over rovers: ``speed`` and ``curvature`` are (N,) arrays. Gives the
    chassis-centre pose, world velocities, wheel angles and steering at any time,
    and the body twist (constant along the arc).
    """

    def __init__(self, speed: np.ndarray, curvature: np.ndarray, geometry: AckermannGeometry = GEOMETRY):
        self.v = np.asarray(speed, dtype=float)
        self.k = np.asarray(curvature, dtype=float)
        self.g = geometry
        self.xc = geometry.rear_axle_offset_m
        self.wheel_speed = ackermann_wheel_speeds(self.v, self.k, geometry)
        self.steer = ackermann_steer_angles(self.k, geometry)

    @property
    def n(self) -> int:
        return self.v.shape[0]

    def yaw(self, t: float) -> np.ndarray:
        return self.v * self.k * t

    def rear_axle(self, t: float) -> np.ndarray:
        s = self.v * t
        yaw = self.yaw(t)
        # sin(k s)/k and (1 - cos(k s))/k with their straight-line limits.
        safe_k = np.where(self.k == 0, 1.0, self.k)
        x = np.where(self.k == 0, s, np.sin(yaw) / safe_k)
        y = np.where(self.k == 0, 0.0, (1 - np.cos(yaw)) / safe_k)
        return np.stack([x, y, np.full_like(x, 0.2)], axis=-1)

    def position(self, t: float) -> np.ndarray:
        yaw = self.yaw(t)
        p = self.rear_axle(t)
        p[:, 0] += self.xc * np.cos(yaw)
        p[:, 1] += self.xc * np.sin(yaw)
        return p

    def quaternion(self, t: float) -> np.ndarray:
        return yaw_quaternions(self.yaw(t))

    def linear_velocity_world(self, t: float) -> np.ndarray:
        yaw = self.yaw(t)
        lateral = self.v * self.k * self.xc
        vx = self.v * np.cos(yaw) - lateral * np.sin(yaw)
        vy = self.v * np.sin(yaw) + lateral * np.cos(yaw)
        return np.stack([vx, vy, np.zeros_like(vx)], axis=-1)

    def angular_velocity_world(self, t: float) -> np.ndarray:
        return np.stack([np.zeros(self.n), np.zeros(self.n), self.v * self.k], axis=-1)

    def wheel_angles(self, t: float) -> np.ndarray:
        return self.wheel_speed * t

    def v_body(self) -> np.ndarray:
        return np.stack([self.v, self.v * self.k * self.xc, np.zeros(self.n)], axis=-1)

    def w_body(self) -> np.ndarray:
        return np.stack([np.zeros(self.n), np.zeros(self.n), self.v * self.k], axis=-1)


def run(sensor, car: CarOnArc, n_samples: int, dt: float = SENSOR_DT, start: int = 1):
    """Call a velocity reference at every ``dt`` and return its readings."""
    return [
        sensor.measure(k * dt, car.position(k * dt), car.quaternion(k * dt))
        for k in range(start, start + n_samples)
    ]


def stacked(readings, field: str) -> np.ndarray:
    return np.stack([getattr(r, field) for r in readings])


# --------------------------------------------------------------------------- configuration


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


def test_bad_constructor_arguments_are_rejected():
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="n_rovers"):
        Tracker(TrackerConfig(), 0, rng)
    with pytest.raises(ValueError, match="rng"):
        Tracker(TrackerConfig(), 2, [rng])
    with pytest.raises(ValueError, match="config"):
        VisualOdometry(TrackerConfig(), 1, rng)
    with pytest.raises(ValueError, match="geometry"):
        Encoders(EncoderConfig(), None, 1, rng)


# --------------------------------------------------------------------------- encoders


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


# --------------------------------------------------------------------------- ground truth


def test_ground_truth_twist_on_an_arc_is_the_car_kinematics():
    car = CarOnArc([0.25, 0.1, -0.2], [0.7, 0.0, -0.4])
    truth = GroundTruth(3)
    for t in (0.0, 1.3, 7.9):
        r = truth.measure(
            car.position(t), car.quaternion(t), car.linear_velocity_world(t), car.angular_velocity_world(t)
        )
        np.testing.assert_allclose(r.v_body_mps, car.v_body(), atol=1e-12)
        np.testing.assert_allclose(r.w_body_radps, car.w_body(), atol=1e-12)
        np.testing.assert_allclose(r.pose_xyyaw[:, :2], car.position(t)[:, :2], atol=1e-12)
        np.testing.assert_allclose(np.cos(r.pose_xyyaw[:, 2] - car.yaw(t)), 1.0, atol=1e-12)
        np.testing.assert_array_equal(r.position_m, car.position(t))


def test_ground_truth_on_a_slope_uses_the_full_orientation():
    # Pitched nose-up by 30 degrees and yawed 90 degrees, driving along its own x axis at 0.3 m/s.
    pitch, yaw = math.radians(30), math.radians(90)
    q_yaw = np.array([0, 0, math.sin(yaw / 2), math.cos(yaw / 2)])
    q_pitch = np.array([0, math.sin(-pitch / 2), 0, math.cos(-pitch / 2)])  # nose up is negative about y
    x1, y1, z1, w1 = q_yaw
    x2, y2, z2, w2 = q_pitch
    q = np.array(
        [
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        ]
    )
    v_world = 0.3 * np.array([0.0, math.cos(pitch), math.sin(pitch)])  # heading +y, climbing
    w_world = np.array([0.0, 0.0, 0.1])
    r = GroundTruth(1).measure([[1.0, 2.0, 0.5]], [q], [v_world], [w_world])
    np.testing.assert_allclose(r.v_body_mps[0], [0.3, 0.0, 0.0], atol=1e-12)
    # World yaw rate seen in the pitched body: z component cos(pitch), x component sin(pitch).
    np.testing.assert_allclose(
        r.w_body_radps[0], [0.1 * math.sin(pitch), 0.0, 0.1 * math.cos(pitch)], atol=1e-12
    )
    assert r.pose_xyyaw[0, 2] == pytest.approx(yaw)


# --------------------------------------------------------------------------- tracker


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


# --------------------------------------------------------------------------- visual odometry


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


# --------------------------------------------------------------------------- determinism, batching, mixing


def velocity_references():
    return [
        lambda n, rng: Tracker(TrackerConfig(dropout_probability=0.05), n, rng),
        lambda n, rng: VisualOdometry(VisualOdometryConfig(failure_probability=0.1), n, rng),
    ]


def assert_same_readings(a, b):
    assert len(a) == len(b)
    for ra, rb in zip(a, b, strict=True):
        for x, y in zip(ra, rb, strict=True):
            np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("make", velocity_references())
def test_same_seed_gives_identical_readings_even_interleaved(make):
    car = CarOnArc([0.25, 0.1], [0.4, -0.2])
    alone = run(make(2, np.random.default_rng(42)), car, 300)
    a, b = make(2, np.random.default_rng(42)), make(2, np.random.default_rng(42))
    ra, rb = [], []
    for k in range(1, 301):
        t = k * SENSOR_DT
        ra.append(a.measure(t, car.position(t), car.quaternion(t)))
        rb.append(b.measure(t, car.position(t), car.quaternion(t)))
    assert_same_readings(alone, ra)
    assert_same_readings(alone, rb)
    other = run(make(2, np.random.default_rng(43)), car, 300)
    assert not np.array_equal(stacked(alone, "v_body_mps"), stacked(other, "v_body_mps"))


@pytest.mark.parametrize("make", velocity_references())
def test_a_batch_of_two_equals_two_singles(make):
    car = CarOnArc([0.25, 0.1], [0.4, -0.2])
    single_cars = [CarOnArc(car.v[i : i + 1], car.k[i : i + 1]) for i in range(2)]
    batch = run(make(2, np.random.default_rng(7)), car, 300)
    children = np.random.default_rng(7).spawn(2)
    for i in range(2):
        single = run(make(1, [children[i]]), single_cars[i], 300)
        for rb, rs in zip(batch, single, strict=True):
            for x, y in zip(rb, rs, strict=True):
                np.testing.assert_array_equal(x[i], y[0])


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


def test_reset_with_a_new_rng_restarts_the_noise():
    car = CarOnArc([0.25], [0.0])
    tracker = Tracker(TrackerConfig(), 1, np.random.default_rng(1))
    tracker.reset(0.0, car.position(0.0), car.quaternion(0.0), rng=np.random.default_rng(5))
    first = run(tracker, car, 50)
    tracker.reset(0.0, car.position(0.0), car.quaternion(0.0), rng=np.random.default_rng(5))
    assert_same_readings(first, run(tracker, car, 50))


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


# --------------------------------------------------------------------------- bad input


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


CASES = [(sensor, field) for sensor, (_, fields) in sensor_calls().items() for field in fields]


@pytest.mark.parametrize(("sensor", "field"), CASES)
@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_input_raises_naming_the_field(sensor, field, bad):
    call, fields = sensor_calls()[sensor]
    value = np.array(fields[field], dtype=float)
    value[1, 0] = bad
    with pytest.raises(ValueError, match=f"{field} must be finite"):
        call(**{field: value})


@pytest.mark.parametrize(("sensor", "field"), CASES)
def test_wrongly_shaped_input_raises_naming_the_field(sensor, field):
    call, fields = sensor_calls()[sensor]
    with pytest.raises(ValueError, match=f"{field} must have shape"):
        call(**{field: np.asarray(fields[field])[:1]})


@pytest.mark.parametrize("sensor", ["tracker", "vo", "truth"])
def test_a_non_unit_quaternion_is_rejected(sensor):
    call, _ = sensor_calls()[sensor]
    with pytest.raises(ValueError, match="unit quaternions"):
        call(quaternion=np.array([[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 0.0]]))


@pytest.mark.parametrize("sensor", ["encoders", "tracker", "vo"])
def test_time_must_not_run_backwards(sensor):
    call, _ = sensor_calls()[sensor]
    call(t_s=0.05)
    with pytest.raises(ValueError, match="t_s must not decrease"):
        call(t_s=0.04)
    with pytest.raises(ValueError, match="t_s must be finite"):
        call(t_s=math.nan)


def test_readings_are_read_only_so_the_sensor_state_cannot_be_corrupted():
    call, _ = sensor_calls()["encoders"]
    reading = call()
    with pytest.raises(ValueError):
        reading.ticks[0, 0] = 5
    call, _ = sensor_calls()["tracker"]
    with pytest.raises(ValueError):
        call().v_body_mps[0, 0] = 1.0


def test_inputs_are_copied_so_the_caller_may_reuse_its_buffers():
    car = CarOnArc([0.25], [0.0])
    tracker_a = Tracker(TrackerConfig(), 1, np.random.default_rng(0))
    tracker_b = Tracker(TrackerConfig(), 1, np.random.default_rng(0))
    buffer_p, buffer_q = np.empty((1, 3)), np.empty((1, 4))
    for k in range(1, 50):
        t = k * SENSOR_DT
        buffer_p[:], buffer_q[:] = car.position(t), car.quaternion(t)
        ra = tracker_a.measure(t, buffer_p, buffer_q)
        rb = tracker_b.measure(t, car.position(t), car.quaternion(t))
        buffer_p[:] = np.nan  # scribbling on the buffer after the call must not matter
        np.testing.assert_array_equal(ra.v_body_mps, rb.v_body_mps)


def test_config_replace_keeps_validation():
    with pytest.raises(ValueError, match="position_noise_std_m"):
        replace(TrackerConfig(), position_noise_std_m=-1.0)
