"""The sample clock and the two-state outage process behind every clocked sensor."""

from __future__ import annotations

import numpy as np
import pytest

from rescue_env.sim.sensors.clock import Outages, SampleClock


def test_a_sample_is_due_at_each_multiple_of_the_period_within_a_tolerance():
    clock = SampleClock(50.0)
    clock.reset(0.0, sampled=True)  # sample 0 taken at t = 0: sample 1 is due at 0.02 s
    assert not clock.due(0.01)
    assert clock.due(0.02 - 1e-12)  # tick times like k * 0.01 can land a hair early
    assert not clock.due(0.02 - 1e-5)  # but half a millisample early is early
    assert clock.due(0.02) and clock.due(0.05)


def test_a_late_call_takes_one_sample_and_the_clock_stays_on_its_grid():
    clock = SampleClock(50.0)
    clock.reset(0.0, sampled=True)
    clock.advance(0.037)  # a sample taken late, between the grid times 0.02 and 0.04
    assert not clock.due(0.039)
    assert clock.due(0.04)


def test_a_reset_without_a_sample_makes_the_next_grid_time_due():
    clock = SampleClock(100.0)
    clock.reset(0.013, sampled=False)
    assert not clock.due(0.015) and clock.due(0.02)
    clock.reset(0.01, sampled=False)
    assert clock.due(0.01)
    clock.reset(0.01, sampled=True)
    assert not clock.due(0.01) and clock.due(0.02)


@pytest.mark.parametrize("seed", range(5))
def test_all_due_agrees_with_sample_by_sample_and_does_not_move_the_clock(seed):
    rng = np.random.default_rng(seed)
    clock = SampleClock(100.0)
    clock.reset(0.0, sampled=True)
    times = list(np.cumsum(rng.uniform(0.004, 0.03, 8)))
    expected = True
    replay = SampleClock(100.0)
    replay.next_index = clock.next_index
    for t in times:
        if not replay.due(t):
            expected = False
            break
        replay.advance(t)
    before = clock.next_index
    assert clock.all_due(times) is expected
    assert clock.next_index == before


def test_outages_with_zero_probability_are_disabled():
    outages = Outages(0.0, 0.1, 100.0, 3)
    assert not outages.enabled and outages.p_start == 0.0
    assert Outages(0.01, 0.1, 100.0, 3).enabled


def test_an_outage_step_draws_one_uniform_from_each_rovers_stream():
    rngs, copies = np.random.default_rng(1).spawn(3), np.random.default_rng(1).spawn(3)
    Outages(0.2, 0.1, 100.0, 3).step(rngs)
    for g, copy in zip(rngs, copies, strict=True):
        copy.random()
        assert g.random() == copy.random()


def test_one_sample_outages_at_the_largest_probability_alternate():
    # p_end = 1 (outages last one period) and probability 1/2 give p_start = 1: down, up, down, ...
    outages = Outages(0.5, 0.01, 100.0, 2)
    rngs = np.random.default_rng(0).spawn(2)
    ups = [outages.step(rngs).tolist() for _ in range(6)]
    assert ups == [[False, False], [True, True]] * 3


def test_the_down_fraction_and_mean_outage_length_match_the_parameters():
    probability, mean_duration_s, rate_hz = 0.1, 0.05, 100.0
    outages = Outages(probability, mean_duration_s, rate_hz, 4)
    rngs = np.random.default_rng(3).spawn(4)
    down = ~np.array([outages.step(rngs) for _ in range(20000)])
    assert down.mean() == pytest.approx(probability, rel=0.1)
    starts = (down[1:] & ~down[:-1]).sum()
    assert down[1:].sum() / starts == pytest.approx(mean_duration_s * rate_hz, rel=0.15)


def test_a_reset_brings_every_rover_back_up():
    outages = Outages(0.5, 0.01, 100.0, 3)
    up = outages.step(np.random.default_rng(0).spawn(3))
    assert not up.any() and outages.down.all()
    outages.reset()
    assert not outages.down.any()
