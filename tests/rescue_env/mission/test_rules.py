"""Mission timing, thresholds and reward weights, and the freed test's per-tick check."""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest

from rescue_env.mission.rules import MissionRules, RewardConfig, moving_freely


def test_moving_freely_needs_own_drive_and_true_motion_agreeing_with_odometry():
    rules = MissionRules()
    v_true = np.array([[0.2, 0, 0], [0.2, 0, 0], [0.0, 0, 0], [0.2, 0, 0], [-0.2, 0, 0]])
    # rover 1 is dragged with locked wheels; rover 3 is dragged with rolling wheels and no command;
    # rover 4 is pulled backwards while commanding forwards.
    v_assumed = np.array([[0.21, 0, 0], [0.0, 0, 0], [0.0, 0, 0], [0.2, 0, 0], [-0.2, 0, 0]])
    commanded = np.array([0.25, 0.25, 0.25, 0.0, 0.25])
    crit = np.zeros(5, dtype=bool)
    free = moving_freely(v_assumed, v_true, crit, rules, commanded)
    np.testing.assert_array_equal(free, [True, False, False, False, False])


def test_moving_freely_never_holds_while_the_criterion_does():
    v = np.array([[0.2, 0.0, 0.0], [-0.2, 0.0, 0.0]])
    free = moving_freely(v, v, np.array([True, False]), MissionRules(), np.array([0.25, -0.25]))
    np.testing.assert_array_equal(free, [False, True])  # reversing under its own drive counts


def _moving_freely_on_arrays(v_assumed, v_true, criterion_true, rules, commanded):
    """The freed test as first written, on arrays."""
    speed_true = np.hypot(v_true[:, 0], v_true[:, 1])
    agree = np.hypot(v_assumed[:, 0] - v_true[:, 0], v_assumed[:, 1] - v_true[:, 1])
    moving = speed_true > rules.freed_speed_mps
    driven = (np.abs(commanded) > rules.freed_speed_mps) & (np.sign(commanded) == np.sign(v_true[:, 0]))
    return moving & driven & (agree < rules.freed_odometry_tolerance_mps) & ~criterion_true


def test_moving_freely_on_floats_equals_the_array_rule():
    rng = np.random.default_rng(2)
    rules = MissionRules()
    # Speeds around the thresholds, exact zeros of both signs, NaN; both speeds from np.hypot.
    values = np.array([0.0, -0.0, 0.04, -0.04, 0.05, 0.1, 0.25, -0.25, 0.3, math.nan, 1e-300])
    cases = 0
    for n in (1, 2, 3, 5):
        for _ in range(400):
            v_true = rng.choice(values, (n, 3)) + rng.normal(0, 0.02, (n, 3)) * rng.integers(0, 2, (n, 3))
            v_assumed = v_true + rng.normal(0, 0.05, (n, 3)) * rng.integers(0, 2, (n, 1))
            commanded = rng.choice(values, n)
            crit = rng.random(n) < 0.2
            expected = _moving_freely_on_arrays(v_assumed, v_true, crit, rules, commanded)
            got = moving_freely(v_assumed, v_true, crit, rules, commanded)
            assert got.dtype == bool and got.tolist() == expected.tolist()
            assert moving_freely(v_assumed, v_true, crit, rules, commanded.tolist()).tolist() == got.tolist()
            cases += int(expected.any())
    assert cases > 100


def test_configs_reject_bad_values():
    with pytest.raises(ValueError, match="freed_hold_s"):
        MissionRules(freed_hold_s=0.0)
    with pytest.raises(ValueError, match="dock_bonus"):
        RewardConfig(dock_bonus=float("nan"))


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("sos_repeat_s", 0.0),
        ("position_broadcast_hz", -1.0),
        ("freed_speed_mps", math.inf),
        ("waypoint_reached_m", True),
        ("tow_tension_threshold_n", -0.1),
        ("release_grace_s", math.nan),
    ],
)
def test_mission_rules_errors_name_the_field_and_value(field, value):
    with pytest.raises(ValueError, match=rf"MissionRules\.{field} .*{re.escape(repr(value))}"):
        MissionRules(**{field: value})


def test_zero_is_allowed_where_it_means_immediately_or_touching():
    rules = MissionRules(tow_tension_threshold_n=0.0, release_grace_s=0.0, dock_gap_m=0.0)
    assert rules.release_grace_s == 0.0
    assert RewardConfig(**{f.name: 0.0 for f in dataclasses.fields(RewardConfig)}).success_bonus == 0.0


@pytest.mark.parametrize("field", [f.name for f in dataclasses.fields(RewardConfig)])
def test_every_reward_weight_must_be_non_negative(field):
    with pytest.raises(ValueError, match=rf"RewardConfig\.{field}"):
        RewardConfig(**{field: -1.0})


def test_integer_settings_are_stored_as_floats():
    rules = MissionRules(sos_repeat_s=3, freed_hold_s=np.float64(0.5))
    assert type(rules.sos_repeat_s) is float and rules.sos_repeat_s == 3.0
    assert type(rules.freed_hold_s) is float
