"""Argument checks every sensor applies: unit quaternions, tick times that never run backwards."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rescue_env.sim.sensors.checks import check_n_rovers, check_times, rover_generators
from tests.rescue_env.sim.sensors.harness import sensor_calls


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


@pytest.mark.parametrize("bad", [0, -1, True, 2.5, "2"])
def test_the_number_of_rovers_must_be_a_positive_integer(bad):
    with pytest.raises(ValueError, match=f"Tracker: n_rovers must be a positive integer, got {bad!r}"):
        check_n_rovers("Tracker", bad)
    assert check_n_rovers("Tracker", np.int64(3)) == 3


def test_one_generator_is_split_per_rover_and_a_sequence_is_taken_as_given():
    children = rover_generators(np.random.default_rng(7), 3, "Tracker")
    expected = np.random.default_rng(7).spawn(3)
    assert [g.random() for g in children] == [g.random() for g in expected]
    given = [np.random.default_rng(k) for k in range(2)]
    assert rover_generators(given, 2, "Tracker") == given
    with pytest.raises(ValueError, match="Tracker: rng must be a numpy.random.Generator or a sequence of 2"):
        rover_generators(given[:1], 2, "Tracker")


def test_window_times_come_back_as_a_list_of_floats():
    times = [0.01, 0.02, 0.02, 0.03]
    assert check_times("Tracker", times, 0.0) is times  # the env's own list, not copied
    assert check_times("Tracker", np.array([0.01, 0.02]), 0.0) == [0.01, 0.02]
    with pytest.raises(ValueError, match="Tracker: t_s must not decrease, got 0.01 after 0.015"):
        check_times("Tracker", [0.01, 0.02], 0.015)
