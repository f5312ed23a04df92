"""Every sensor copies its inputs and rejects non-finite or wrongly shaped ones, naming the field."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rescue_env.sim.sensors import EncoderConfig, Encoders, Tracker, TrackerConfig
from tests.rescue_env.sim.sensors.harness import SENSORS, fresh_pair, sensor_calls
from tests.rescue_env.sim.sensors.trajectories import GEOMETRY, SENSOR_DT, CarOnArc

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
