"""What every clocked sensor shares: construction checks, seeded noise per rover, resets, and windows."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pytest

from rescue_env.sim.sensors import (
    Encoders,
    Tracker,
    TrackerConfig,
    VisualOdometry,
    make_velocity_reference,
)
from rescue_env.sim.sensors.base import ClockedSensor
from tests.rescue_env.sim.sensors.harness import (
    SENSORS,
    WINDOWS,
    assert_same_readings,
    assert_window_matches_ticks,
    fresh_pair,
    run,
    run_ticks,
    run_windows,
    stacked,
    velocity_references,
)
from tests.rescue_env.sim.sensors.trajectories import GEOMETRY, SENSOR_DT, CarOnArc


def test_bad_constructor_arguments_are_rejected():
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="n_rovers"):
        Tracker(TrackerConfig(), 0, rng)
    with pytest.raises(ValueError, match="rng"):
        Tracker(TrackerConfig(), 2, [rng])
    with pytest.raises(ValueError, match="config"):
        VisualOdometry(TrackerConfig(), 1, rng)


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


def test_reset_with_a_new_rng_restarts_the_noise():
    car = CarOnArc([0.25], [0.0])
    tracker = Tracker(TrackerConfig(), 1, np.random.default_rng(1))
    tracker.reset(0.0, car.position(0.0), car.quaternion(0.0), rng=np.random.default_rng(5))
    first = run(tracker, car, 50)
    tracker.reset(0.0, car.position(0.0), car.quaternion(0.0), rng=np.random.default_rng(5))
    assert_same_readings(first, run(tracker, car, 50))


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


# --------------------------------------------------------------------------- the base class on its own


@dataclass(frozen=True)
class LatchConfig:
    rate_hz: float = 10.0
    outage_probability: float = 0.0
    outage_mean_duration_s: float = 0.1


class LatchReading(NamedTuple):
    value: np.ndarray  # (N, 1) the input at the last sample
    up: np.ndarray  # (N,) the outage mask drawn at the last sample
    fresh: bool


class Latch(ClockedSensor[LatchConfig, LatchReading]):
    """The smallest clocked sensor: it latches its input at each sample, with the base's outages."""

    config_type = LatchConfig
    input_fields = (("value", 1),)
    outage_fields = ("outage_probability", "outage_mean_duration_s")

    def __init__(self, config, n_rovers, rng):
        super().__init__(config, n_rovers, rng)
        self.reset()

    def reset(self, t_s=0.0, rng=None):
        self._restart(t_s, rng, sampled=False)
        self._last = LatchReading(np.zeros((self._n, 1)), np.ones(self._n, dtype=bool), False)

    def measure(self, t_s, value):
        return self._measure(t_s, value)

    def _sample(self, t, x):
        up = self._step_outages()
        self._last_t = t
        self._last = LatchReading(x.copy(), np.ones(self._n, dtype=bool) if up is None else up, True)
        return self._last

    def measure_window(self, t_s, value):
        times = self._window_times(t_s)
        return self._measure_ticks(times, self._inputs.load_window(len(times), value))


def latch_run(latch, n_ticks, start=1, dt=SENSOR_DT):
    return [
        latch.measure(k * dt, np.full((latch.n_rovers, 1), float(k))) for k in range(start, start + n_ticks)
    ]


def test_a_clocked_sensor_samples_on_its_grid_and_holds_the_same_reading_in_between():
    latch = Latch(LatchConfig(rate_hz=10.0), 2, np.random.default_rng(0))
    readings = latch_run(latch, 35)  # 100 Hz calls
    # A reset without a sample makes the first call a sample; then every 0.1 s.
    assert [k for k, r in enumerate(readings, start=1) if r.fresh] == [1, 10, 20, 30]
    for k in range(1, 35):
        if not readings[k].fresh:
            assert readings[k].value is readings[k - 1].value
    assert readings[-1].value[0, 0] == 30.0
    assert latch.rate_hz == 10.0 and latch.n_rovers == 2


def test_outages_draw_from_the_rovers_streams_only_when_enabled():
    for probability, draws_per_sample in ((0.0, 0), (0.2, 1)):
        rngs, copies = np.random.default_rng(4).spawn(2), np.random.default_rng(4).spawn(2)
        latch = Latch(LatchConfig(outage_probability=probability), 2, rngs)
        samples = sum(r.fresh for r in latch_run(latch, 95))
        for g, copy in zip(rngs, copies, strict=True):
            copy.random(samples * draws_per_sample)
            assert g.random() == copy.random()


def test_a_reset_restarts_the_clock_the_outages_and_the_noise_streams():
    config = LatchConfig(rate_hz=100.0, outage_probability=0.3, outage_mean_duration_s=0.02)
    latch = Latch(config, 3, np.random.default_rng(1))
    latch.reset(0.0, rng=np.random.default_rng(5))
    first = [r.up for r in latch_run(latch, 200)]
    assert not np.all(first)  # some outages happened
    latch.reset(0.0, rng=np.random.default_rng(5))
    assert not latch._outages.down.any()
    second = [r.up for r in latch_run(latch, 200)]
    np.testing.assert_array_equal(first, second)
    # A reset at a later time restarts the clock there: the next call samples.
    latch.reset(5.0)
    assert latch.measure(5.001, np.zeros((3, 1))).fresh


def test_a_rejected_call_leaves_the_clock_where_it_was():
    latch = Latch(LatchConfig(), 1, np.random.default_rng(0))
    with pytest.raises(ValueError, match="Latch: value must be finite"):
        latch.measure(0.1, np.array([[math.nan]]))
    assert latch.measure(0.1, np.array([[1.0]])).fresh


def test_times_are_checked_by_the_base_naming_the_sensor():
    latch = Latch(LatchConfig(), 1, np.random.default_rng(0))
    latch.measure(0.5, np.zeros((1, 1)))
    with pytest.raises(ValueError, match="Latch: t_s must not decrease"):
        latch.measure(0.4, np.zeros((1, 1)))
    with pytest.raises(ValueError, match="Latch: t_s must not decrease"):
        latch.measure_window([0.6, 0.55], np.zeros((2, 1, 1)))
    with pytest.raises(ValueError, match="Latch: t_s must be finite"):
        latch.reset(math.inf)


def test_the_config_type_is_checked_naming_the_expected_class():
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="Latch: config must be a LatchConfig"):
        Latch(TrackerConfig(), 1, rng)
    with pytest.raises(ValueError, match="Encoders: config must be an EncoderConfig"):
        Encoders(TrackerConfig(), GEOMETRY, 1, rng)


def test_a_window_of_a_clocked_sensor_is_its_ticks_stacked():
    a = Latch(LatchConfig(outage_probability=0.2), 2, np.random.default_rng(2))
    b = Latch(LatchConfig(outage_probability=0.2), 2, np.random.default_rng(2))
    ticks = latch_run(a, 40)
    times = [k * SENSOR_DT for k in range(1, 41)]
    window = b.measure_window(times, np.stack([np.full((2, 1), float(k)) for k in range(1, 41)]))
    np.testing.assert_array_equal(window.value, np.stack([r.value for r in ticks]))
    np.testing.assert_array_equal(window.up, np.stack([r.up for r in ticks]))
    np.testing.assert_array_equal(window.fresh, [r.fresh for r in ticks])
