"""Scheduled outages of a velocity reference (an injected fault): missing, held, only in the windows."""

from __future__ import annotations

import numpy as np
import pytest

from rescue_env.sim.sensors import (
    Tracker,
    TrackerConfig,
    VisualOdometry,
    VisualOdometryConfig,
    make_velocity_reference,
)
from tests.rescue_env.sim.sensors.harness import run, stacked
from tests.rescue_env.sim.sensors.trajectories import SENSOR_DT, CarOnArc

WINDOW = (0.5, 0.8)  # s: samples 50..79 of rover 1 are missing
REFERENCES = {
    "tracker": lambda n, rng: Tracker(TrackerConfig(), n, rng),
    "vo": lambda n, rng: VisualOdometry(VisualOdometryConfig(failure_probability=0.0), n, rng),
    "mixed": lambda n, rng: make_velocity_reference([TrackerConfig(), VisualOdometryConfig()], rng),
}


def _times(n_samples: int) -> np.ndarray:
    return np.arange(1, n_samples + 1) * SENSOR_DT


def _started(sensor, car: CarOnArc):
    """The sensor reset at the car's pose at t = 0, as the env starts its sensors."""
    sensor.reset(0.0, car.position(0.0), car.quaternion(0.0))
    return sensor


@pytest.mark.parametrize("kind", REFERENCES)
def test_samples_inside_the_window_are_missing_and_hold_the_last_estimate(kind):
    car = CarOnArc([0.25, 0.25], [0.2, -0.3])
    plain = run(_started(REFERENCES[kind](2, np.random.default_rng(5)), car), car, 120)
    sensor = _started(REFERENCES[kind](2, np.random.default_rng(5)), car)
    sensor.schedule_outages([(), (WINDOW,)])
    faulty = run(sensor, car, 120)
    t = _times(120)
    inside = (t >= WINDOW[0] - 1e-9) & (t < WINDOW[1] - 1e-9)
    valid = stacked(faulty, "valid")
    assert not valid[inside, 1].any() and valid[~inside, 1].all() and valid[:, 0].all()
    v = stacked(faulty, "v_body_mps")
    first = int(np.flatnonzero(inside)[0])
    # Missing, not zero: every missing sample holds the estimate of the last sample before the window,
    # a rover driving at 0.25 m/s.
    np.testing.assert_array_equal(v[inside, 1], np.broadcast_to(v[first - 1, 1], v[inside, 1].shape))
    assert np.all(v[inside, 1, 0] > 0.2)
    np.testing.assert_array_equal(
        stacked(faulty, "pose_xyyaw")[inside, 1],
        stacked(faulty, "pose_xyyaw")[first - 1, 1][None].repeat(inside.sum(), 0),
    )
    # Before the window, and for the other rover throughout, nothing changes.
    np.testing.assert_array_equal(v[:first], stacked(plain, "v_body_mps")[:first])
    np.testing.assert_array_equal(v[:, 0], stacked(plain, "v_body_mps")[:, 0])


def test_a_tracker_window_with_a_scheduled_outage_matches_its_ticks():
    car = CarOnArc([0.25, 0.2], [0.0, 0.4])
    ticks, windows = (
        Tracker(TrackerConfig(), 2, np.random.default_rng(1)),
        Tracker(TrackerConfig(), 2, np.random.default_rng(1)),
    )
    for sensor in (ticks, windows):
        _started(sensor, car)
        sensor.schedule_outages([((0.33, 0.61),), ()])
    by_tick = run(ticks, car, 100)
    t = _times(100)
    parts = []
    for k in range(0, 100, 10):  # the env's windows: 10 ticks per control step
        times = t[k : k + 10]
        parts.append(
            windows.measure_window(
                times,
                np.stack([car.position(x) for x in times]),
                np.stack([car.quaternion(x) for x in times]),
            )
        )
    for field in ("v_body_mps", "w_body_radps", "pose_xyyaw", "valid"):
        np.testing.assert_allclose(
            np.concatenate([getattr(p, field) for p in parts]), stacked(by_tick, field), rtol=0, atol=1e-12
        )


def test_the_schedule_is_checked_and_can_be_cleared():
    sensor = Tracker(TrackerConfig(), 2, np.random.default_rng(0))
    with pytest.raises(ValueError, match="one entry per rover"):
        sensor.schedule_outages([((0.0, 1.0),)])
    with pytest.raises(ValueError, match=r"windows_s\[1\].*\(2\.0, 1\.0\)"):
        sensor.schedule_outages([(), ((2.0, 1.0),)])
    car = CarOnArc([0.25, 0.25], [0.0, 0.0])
    _started(sensor, car)
    sensor.schedule_outages([((0.0, 10.0),), ()])
    sensor.schedule_outages([(), ()])
    assert stacked(run(sensor, car, 20), "valid").all()
