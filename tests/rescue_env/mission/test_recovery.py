"""The mission's recovery rules on synthetic tow statuses: missed dockings, stalled tows, hook switches."""

from __future__ import annotations

import numpy as np
import pytest

from rescue_env.mission.mission import Mission
from rescue_env.mission.phases import Event, Phase
from rescue_env.mission.recovery import RescueAttempts, other_side, timeout_reason
from rescue_env.mission.rules import MissionRules
from rescue_env.mission.step_io import TowStatus
from tests.rescue_env.mission.test_faults import _rescue_in_progress


def _open(distance_m: float, *events: str) -> dict[str, TowStatus]:
    """The rescuer's open claw ``distance_m`` from the hook, facing it."""
    return {"rover_0": TowStatus(False, 0.0, events, False, 0.0, distance_m, 0.1)}


def _latched(fraction: float, *events: str, line_m: float = 0.2) -> dict[str, TowStatus]:
    return {"rover_0": TowStatus(True, 60.0 * fraction, events, False, fraction, 0.2, 0.1, line_m)}


def _miss(s) -> list:
    """One docking attempt: the claw comes in close and goes back out without a latch."""
    s.step(tow=_open(0.3))
    return s.step(tow=_open(1.5))


def test_missed_dockings_are_events_switch_the_hook_and_end_in_a_docking_failure():
    s = _rescue_in_progress(MissionRules(dock_attempts_per_hook=2, max_dock_attempts=3))
    m = s.mission
    side = m.rescue_for_rescuer(0).side
    r = _miss(s)
    assert r.events["rover_0"] == [Event.DOCKING_MISSED] and r.events["rover_1"] == [Event.DOCKING_MISSED]
    assert not r.hook_switches and m.rescue_for_rescuer(0).side == side
    # Passing by far out is no attempt; the second miss on the hook moves the rescue to the other one.
    assert not s.step(tow=_open(2.0)).events["rover_0"]
    r = _miss(s)
    assert Event.HOOK_SWITCHED in r.events["rover_0"] and Event.HOOK_SWITCHED in r.events["rover_1"]
    assert r.hook_switches == [("rover_0", "rover_1", other_side(side))]
    assert m.rescue_for_rescuer(0).side == other_side(side)
    goal = m.docking_goal(m.rescue_for_rescuer(0))
    assert goal is not None  # the docking goal follows the new hook
    # The counter runs across hooks: the third miss is the rule's bound.
    r = _miss(s)
    assert r.terminated and r.failure_reason.startswith(
        "docking_failed: rover_0 missed docking on rover_1 3 times"
    )
    assert m.phase == [Phase.FAILED, Phase.FAILED]


def test_a_closing_claw_that_loses_the_hook_a_stuck_claw_and_a_docking_that_lasts_too_long_are_misses():
    rules = MissionRules(dock_attempt_max_s=3.0, dock_attempt_stall_s=1.0, dock_attempts_per_hook=5)
    s = _rescue_in_progress(rules)
    s.step(tow=_open(0.3))
    r = s.step(tow=_open(0.35, "latch_missed"))
    assert Event.DOCKING_MISSED in r.events["rover_0"]
    events = [e for _ in range(11) for e in s.step(tow=_open(0.35)).events["rover_0"]]
    assert events == [Event.DOCKING_MISSED]  # stuck 0.35 m out for 1 s (dock_attempt_stall_s)
    # Creeping in by 3 mm a step (2 cm in 0.7 s) is progress, but 3 s without a latch is the limit.
    missed = [k for k in range(40) if s.step(tow=_open(0.32 - 0.003 * k)).events["rover_0"]]
    assert missed == [28]  # 3 s after the attempt began, at the previous miss
    # A latch ends the attempt: no miss as the latched claw moves off with the victim.
    s.step(tow=_latched(0.1, "latched"))
    assert s.mission.rescue_for_rescuer(0).attempts.dock_misses == 3


def test_a_tow_that_pulls_at_the_winch_limit_without_moving_the_victim_stalls():
    s = _rescue_in_progress(MissionRules(tow_stall_s=1.0, max_tow_stalls=2))
    m = s.mission
    side = m.rescue_for_rescuer(0).side
    s.step(tow=_latched(0.2, "latched"))
    # A slack line (below the stall fraction) never stalls, however long.
    assert not [
        e for _ in range(30) for e in s.step(tow=_latched(0.1)).events["rover_0"] if e == "tow_stalled"
    ]
    # Nor does a slipping drum that pays out line: the rescuer still gets somewhere.
    for k in range(30):
        assert Event.TOW_STALLED not in s.step(tow=_latched(1.0, line_m=0.2 + 0.06 * k)).events["rover_0"]
    # At the limit with a victim that moves: no stall either.
    for _ in range(20):
        s.pose[1, 0] += 0.06
        assert Event.TOW_STALLED not in s.step(tow=_latched(0.95)).events["rover_0"]
    stalled = [k for k in range(15) if Event.TOW_STALLED in s.step(tow=_latched(0.95)).events["rover_1"]]
    assert stalled == [9]  # the victim still for 1 s (10 steps after the last move) under a full pull
    assert m.rescue_for_rescuer(0).side == side  # the hook cannot switch while the claw holds it
    r = s.step(tow=_open(0.2, "released"))
    assert Event.TOW_STALLED not in r.events["rover_0"]  # the release after a stall is not a second one
    assert r.hook_switches == [("rover_0", "rover_1", other_side(side))] and m.phase[1] == Phase.APPROACHING
    # Re-docked on the other hook, the rescuer gives up on the tow by opening the claw: the bound.
    s.step(tow=_latched(0.2, "latched"))
    r = s.step(tow=_open(0.2, "released"))
    assert r.terminated and r.failure_reason.startswith(
        "tow_stalled: the tow of rover_1 by rover_0 stalled 2 times"
    )


def test_nothing_is_counted_once_the_victim_is_out():
    attempts = RescueAttempts()
    rules = MissionRules(max_dock_attempts=1)
    for phase in (Phase.FREED, Phase.RESUMED):
        for distance in (0.2, 2.0):
            step = attempts.update(
                TowStatus(False, 0.0, ("released",), False, 0.0, distance, 0.0),
                np.zeros(2),
                phase,
                rules,
                0.1,
                ("rover_0", "rover_1"),
            )
            assert step.events == [] and step.failure is None and not step.switch_hook


def test_an_episode_cut_off_by_the_time_limit_names_the_stage():
    s = _rescue_in_progress()
    _miss(s)
    reason = s.mission.truncation_reason()
    assert reason.startswith(
        "docking_failed: max_cycles reached with rover_1 still entrapped (phase approaching"
    )
    assert "1 missed dockings" in reason
    assert timeout_reason("rover_1", Phase.TOWING, RescueAttempts()).startswith("tow_stalled: max_cycles")
    assert timeout_reason("rover_1", Phase.SOS_SENT, RescueAttempts()).startswith(
        "sos_unanswered: max_cycles"
    )


def test_the_recovery_rules_check_their_fields():
    with pytest.raises(ValueError, match=r"MissionRules\.dock_attempt_far_m must be above"):
        MissionRules(dock_attempt_near_m=1.0, dock_attempt_far_m=0.5)
    with pytest.raises(ValueError, match=r"MissionRules\.tow_stall_tension_fraction.*1\.5"):
        MissionRules(tow_stall_tension_fraction=1.5)
    with pytest.raises(ValueError, match=r"MissionRules\.max_dock_attempts.*0"):
        MissionRules(max_dock_attempts=0)
    assert isinstance(_rescue_in_progress().mission, Mission)
