"""The explorer: lane driving with yielding and back-off, and the choreography that follows a rescue."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.scripted.behaviours.explorer import ExplorerConfig, ExplorerPolicy, drive_time_s
from agents.scripted.control.path import Path
from agents.scripted.control.pure_pursuit import PursuitConfig
from rescue_env.mission.lane_driving import StallRecoveryConfig
from tests.agents.scripted.scene import DT, SPEC, Rover, flat_map
from tests.rescue_env.mission.test_rover_view import view


def test_explorer_follows_the_leg_then_backs_off_when_stalled():
    recovery = StallRecoveryConfig(stall_time_s=1.0, backoff_time_s=0.5)
    explorer = ExplorerPolicy(SPEC, ExplorerConfig(recovery=recovery))
    moving = explorer.act(view(waypoint=(5.0, -1.0), meas_vx=0.25), DT)
    assert moving[0] > 0.5 and moving[1] < 0  # forward, turning right towards the waypoint
    actions = [explorer.act(view(waypoint=(5.0, -1.0), meas_vx=0.0), DT) for _ in range(12)]
    assert any(a[0] < 0 for a in actions), "a stalled explorer never backed off"
    assert "stall" in explorer.events or any(a[0] < 0 for a in actions[-3:])


def test_explorer_yields_to_a_peer_ahead_and_resumes_after_yield_max_s():
    explorer = ExplorerPolicy(SPEC, ExplorerConfig(yield_max_s=1.5))
    explorer.reset(flat_map(around=((0.0, 0.0), (8.0, 0.0))))
    rover = Rover((0.0, 0.0, 0.0))
    peer = (1.1, 0.1, math.pi)  # a rover 1.1 m ahead, facing this one, not moving off
    throttles, events = [], []
    for _ in range(30):
        out = explorer.act(rover.view(waypoint=(8.0, 0.0), peer=peer), DT)
        rover.apply(out)
        throttles.append(float(out[0]))
        events += explorer.events
    waited = int(np.argmax(np.array(throttles) > 0))
    assert 14 <= waited <= 16 and not any(throttles[:waited])
    assert all(t > 0 for t in throttles[waited:]) and events.count("yield") == 1
    assert rover.chassis[0] > 0.2 and explorer.stage == "legs"


def run_resume(explorer: ExplorerPolicy, rover: Rover, peer, waypoint, steps: int):
    """Stages in order, distance moved when the first one ended, closest approach to the waypoint, events."""
    stages, moved_at_exit, closest, events = [], None, math.inf, []
    start = rover.chassis[:2].copy()
    for _ in range(steps):
        out = explorer.act(rover.view(role="explorer", phase="resumed", waypoint=waypoint, peer=peer), DT)
        events += explorer.events
        if explorer.stage != "separate" and moved_at_exit is None:
            moved_at_exit = float(np.hypot(*(rover.chassis[:2] - start)))
        if not stages or stages[-1] != explorer.stage:
            stages.append(explorer.stage)
        rover.apply(out)
        closest = min(closest, float(np.hypot(*(rover.chassis[:2] - waypoint))))
    return stages, moved_at_exit, closest, events


def test_a_former_rescuer_drives_clear_of_the_victim_then_plans_its_way_back():
    explorer = ExplorerPolicy(SPEC)
    explorer.reset(flat_map(around=((0.0, 0.0), (6.0, 4.0))))
    rover = Rover((0.0, 0.0, 0.0))
    victim = (-1.0, 0.0, 0.0)  # towed out behind the rescuer's rear claw
    explorer.resume("rescuer", gear=1)
    assert explorer.stage == "separate"
    stages, moved_at_exit, closest, events = run_resume(explorer, rover, victim, np.array([6.0, 4.0]), 500)
    assert stages == ["separate", "exit", "planned", "legs"], stages
    assert moved_at_exit == pytest.approx(explorer.config.separation_distance_m, abs=0.05)
    assert events.index("rejoin_planned") < events.index("rejoined")
    assert closest < explorer.config.rejoin_tolerance_m + 0.1


def test_a_former_victim_waits_for_its_rescuer_to_clear_before_moving_on():
    explorer = ExplorerPolicy(SPEC)
    explorer.reset(flat_map(around=((0.0, 0.0), (-6.0, 0.0))))
    explorer.resume("victim", gear=-1)
    rover = Rover((0.0, 0.0, 0.0))
    near = (-1.5, 0.0, math.pi)  # its rescuer, 1.5 m behind: closer than peer_clear_m
    for _ in range(20):
        out = explorer.act(rover.view(phase="resumed", waypoint=(-6.0, 0.5), peer=near), DT)
        rover.apply(out)
        assert out[0] == 0.0 and explorer.stage == "separate"
    far = (-2.5, 0.0, math.pi)
    out = explorer.act(rover.view(phase="resumed", waypoint=(-6.0, 0.5), peer=far), DT)
    assert explorer.stage == "exit" and out[0] < 0, (
        "once the rescuer is clear it moves on in its tow direction"
    )


def test_a_former_victim_waits_at_most_peer_wait_max_s():
    explorer = ExplorerPolicy(SPEC, ExplorerConfig(peer_wait_max_s=1.0))
    explorer.reset(flat_map(around=((0.0, 0.0), (6.0, 0.0))))
    explorer.resume("victim", gear=1)
    rover = Rover((0.0, 0.0, 0.0))
    near = (-1.5, 0.0, 0.0)
    actions = []
    for _ in range(15):
        out = explorer.act(rover.view(phase="resumed", waypoint=(6.0, 0.0), peer=near), DT)
        rover.apply(out)
        actions.append(float(out[0]))
    assert not any(actions[:9]) and actions[-1] > 0


def test_drive_time_counts_reverse_at_the_reverse_speed():
    pursuit = PursuitConfig(cruise_speed_mps=0.25, reverse_speed_mps=0.125)
    path = Path.from_segments([0.0, 0.0, 0.0], [(0.0, 1.0), (0.0, -0.5)], spacing_m=0.1)
    assert drive_time_s(path, pursuit) == pytest.approx(1.0 / 0.25 + 0.5 / 0.125)


def test_resume_and_config_reject_bad_values():
    explorer = ExplorerPolicy(SPEC)
    with pytest.raises(ValueError, match="former_role"):
        explorer.resume("victor", 1)
    with pytest.raises(ValueError, match="gear"):
        explorer.resume("victim", 0)
    with pytest.raises(ValueError, match=r"ExplorerConfig\.peer_clear_m.*-1"):
        ExplorerConfig(peer_clear_m=-1.0)
    with pytest.raises(ValueError, match=r"ExplorerConfig\.yield_max_s.*0"):
        ExplorerConfig(yield_max_s=0.0)
    with pytest.raises(ValueError, match=r"ExplorerConfig\.rejoin_headings_deg"):
        ExplorerConfig(rejoin_headings_deg=())
    with pytest.raises(ValueError, match=r"ExplorerConfig\.rejoin_pursuit"):
        ExplorerConfig(rejoin_pursuit=StallRecoveryConfig())
