"""The claw, winch and tow line: latch rule, unilateral spring, force limit, break."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from rescue_env.sim.tow_line import (
    ClawState,
    TowCommand,
    TowConfig,
    TowLine,
    WinchState,
    capture_geometry,
    tow_band,
)

DT_CONTROL = 0.1
DT_PHYSICS = 0.005


def latched_line(config: TowConfig | None = None, distance_m: float = 0.2) -> TowLine:
    line = TowLine(config or TowConfig())
    steps = math.ceil(line.config.claw_close_time_s / DT_CONTROL) + 1
    for _ in range(steps):
        line.command(TowCommand.LATCH_OR_RETRACT, distance_m, 0.0, DT_CONTROL)
        if line.latched:
            break
    assert line.latched
    return line


def test_bands():
    assert tow_band(-1.0) is TowCommand.RELEASE
    assert tow_band(-0.34) is TowCommand.RELEASE
    assert tow_band(-1 / 3) is TowCommand.HOLD
    assert tow_band(0.0) is TowCommand.HOLD
    assert tow_band(1 / 3) is TowCommand.HOLD
    assert tow_band(0.34) is TowCommand.LATCH_OR_RETRACT
    with pytest.raises(ValueError, match="tow command"):
        tow_band(float("nan"))


def test_capture_geometry_facing_and_misaligned():
    d, a = capture_geometry(np.zeros(2), np.array([1.0, 0.0]), np.array([0.2, 0.0]), np.array([-1.0, 0.0]))
    assert d == pytest.approx(0.2)
    assert a == pytest.approx(0.0, abs=1e-9)
    _, a = capture_geometry(np.zeros(2), np.array([1.0, 0.0]), np.array([0.2, 0.0]), np.array([0.0, 1.0]))
    assert a == pytest.approx(math.pi / 2)


def test_latch_needs_capture_distance_and_angle_and_time():
    cfg = TowConfig()
    line = TowLine(cfg)
    line.command(TowCommand.LATCH_OR_RETRACT, cfg.capture_distance_m + 0.01, 0.0, DT_CONTROL)
    assert line.claw is ClawState.OPEN
    line.command(TowCommand.LATCH_OR_RETRACT, 0.1, cfg.capture_angle_rad + 0.01, DT_CONTROL)
    assert line.claw is ClawState.OPEN
    line.command(TowCommand.LATCH_OR_RETRACT, 0.1, 0.0, DT_CONTROL)
    assert line.claw is ClawState.CLOSING and not line.latched
    # The hook leaves the jaws while closing: the latch is missed.
    line.command(TowCommand.HOLD, 0.5, 0.0, DT_CONTROL)
    assert line.claw is ClawState.OPEN
    assert line.drain_events() == ["latch_missed"]
    line = latched_line(cfg, 0.15)
    assert line.length_m == pytest.approx(0.15)
    assert line.drain_events() == ["latched"]


def test_line_is_unilateral_and_stiff():
    cfg = TowConfig()
    line = latched_line(cfg, 0.2)
    assert line.tension(0.15, 0.0, DT_PHYSICS) == 0.0  # slack: a rope cannot push
    assert line.tension(0.2, -1.0, DT_PHYSICS) == 0.0  # never negative from damping
    t = line.tension(0.22, 0.0, DT_PHYSICS)
    assert t == pytest.approx(cfg.stiffness_n_per_m * 0.02)


def test_winch_slips_at_force_limit_and_breaks_above_breaking_force():
    cfg = TowConfig()
    line = latched_line(cfg, 0.2)
    t = line.tension(1.0, 0.0, DT_PHYSICS)
    assert t == pytest.approx(cfg.winch_force_limit_n)
    assert line.winch is WinchState.EXTENDING
    assert line.length_m > 0.2
    # Keep pulling: once all line is out nothing pays out, the spring takes it and the line breaks.
    broke_at = None
    for d in np.arange(1.0, 5.0, 0.01):
        t = line.tension(float(d), 0.0, DT_PHYSICS)
        if not line.latched:
            broke_at = float(d)
            break
        if line.length_m < cfg.max_length_m:
            assert t <= cfg.winch_force_limit_n + 1e-9
    expected = cfg.max_length_m + cfg.breaking_force_n / cfg.stiffness_n_per_m
    assert broke_at == pytest.approx(expected, abs=0.02)
    assert "line_broken" in line.drain_events()
    assert line.claw is ClawState.OPEN and not line.exhausted  # one spare left by default


def test_weak_line_breaks_and_spares_run_out():
    cfg = TowConfig(breaking_force_n=20.0, spare_lines=1)
    line = latched_line(cfg, 0.2)
    for expected_left in (1, 0):
        if not line.latched:  # the spare line: latch again
            for _ in range(10):
                line.command(TowCommand.LATCH_OR_RETRACT, 0.2, 0.0, DT_CONTROL)
        assert line.latched
        line.tension(0.5, 0.0, DT_PHYSICS)
        assert "line_broken" in line.drain_events()
        assert line.lines_left == expected_left
    assert line.exhausted
    line.command(TowCommand.LATCH_OR_RETRACT, 0.1, 0.0, DT_CONTROL)
    assert line.claw is ClawState.OPEN


def test_retract_rate_is_limited_and_release_drops_line():
    cfg = TowConfig()
    line = latched_line(cfg, 0.25)
    line.command(TowCommand.LATCH_OR_RETRACT, 0.25, 0.0, DT_CONTROL)
    for _ in range(100):  # 0.5 s, the victim held in place
        line.tension(0.25, 0.0, DT_PHYSICS)
    assert line.length_m == pytest.approx(0.25 - cfg.retract_rate_mps * 0.5)
    assert line.winch is WinchState.RETRACTING
    assert line.tension_n == pytest.approx(cfg.stiffness_n_per_m * cfg.retract_rate_mps * 0.5)
    line.command(TowCommand.HOLD, 0.25, 0.0, DT_CONTROL)
    length = line.length_m
    line.tension(0.25, 0.0, DT_PHYSICS)
    assert line.length_m == pytest.approx(length)
    line.command(TowCommand.RELEASE, 0.25, 0.0, DT_CONTROL)
    assert not line.latched and line.tension(0.25, 0.0, DT_PHYSICS) == 0.0
    assert line.drain_events() == ["latched", "released"]


@pytest.mark.parametrize(
    "field,value",
    [
        ("capture_distance_m", 0.0),
        ("stiffness_n_per_m", float("nan")),
        ("damping_n_s_per_m", -1.0),
        ("capture_angle_rad", 4.0),
        ("min_length_m", 5.0),
        ("spare_lines", -1),
        ("victim_side", "left"),
        ("rescuer_side", "auto"),
        ("capture_angle_rad", 0.0),
        ("spare_lines", True),
        ("claw_close_time_s", "0.5"),
    ],
)
def test_bad_config_rejected(field, value):
    with pytest.raises(ValueError, match=f"TowConfig.{field}"):
        replace(TowConfig(), **{field: value})


def test_by_default_the_rescuer_hooks_the_rear_even_when_it_answers_from_past_the_victim():
    from tests.rescue_env.mission.test_mission import Scripted

    # rover_1 is stuck at x = -3.5 facing +x; rover_0 hears the SOS 3.5 m past it, where "auto"
    # would pick the front hook (the sand trap's back bank is in front of a trapped victim).
    for victim_side, expected in ((TowConfig().victim_side, "rear"), ("auto", "front")):
        s = Scripted(victim_side=victim_side)
        s.pose[0] = [0.0, -2.5, 0.0]
        assignments = s.step(rose=(False, True)).assignments  # no latency: heard at once
        assert assignments == [("rover_0", "rover_1", expected)], victim_side


def test_a_limited_grip_slips_off_above_its_limit_and_keeps_the_line():
    line = latched_line()
    line.drain_events()
    line.grip_limit_n = 10.0
    # 800 N/m * 0.01 m = 8 N: held.
    assert line.tension(0.21, 0.0, DT_PHYSICS) == pytest.approx(8.0)
    assert line.latched and line.drain_events() == []
    # 800 N/m * 0.02 m = 16 N > 10 N: the claw loses the hook, no force this substep, no spare used.
    assert line.tension(0.22, 0.0, DT_PHYSICS) == 0.0
    assert line.drain_events() == ["claw_slipped"]
    assert line.claw is ClawState.OPEN and not line.exhausted
    assert line.lines_left == line.config.spare_lines + 1
    # The claw can latch again; a reset (a new rescue) keeps the grip, which is the hardware's state.
    line = latched_line()
    line.grip_limit_n = 10.0
    line.reset()
    assert line.grip_limit_n == 10.0


def test_of_a_weak_grip_and_a_weak_line_the_weaker_gives_first():
    config = TowConfig(breaking_force_n=12.0, winch_force_limit_n=100.0)
    line = latched_line(config)
    line.drain_events()
    line.grip_limit_n = 20.0  # the line (12 N) is weaker
    line.tension(0.23, 0.0, DT_PHYSICS)  # 24 N
    assert line.drain_events() == ["line_broken"]
    line = latched_line(config)
    line.drain_events()
    line.grip_limit_n = 11.0  # the grip is weaker
    line.tension(0.23, 0.0, DT_PHYSICS)
    assert line.drain_events() == ["claw_slipped"] and line.lines_left == config.spare_lines + 1
