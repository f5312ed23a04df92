"""The env's own drivers of the rovers no agent controls: the victim, lane traffic and the random drive."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rescue_env.mission.config import MissionConfig
from rescue_env.mission.drivers import RandomDrive, TrafficDrivers, VictimConfig, VictimPolicy
from rescue_env.mission.geometry import (
    RoverSpec,
    chassis_to_reference,
    integrate_arc,
    motion_from_command,
    reference_to_chassis,
)
from tests.rescue_env.mission.test_rover_view import observation, view

SPEC = RoverSpec()
TOW_OFFSETS = {"front": 0.42, "rear": -0.42}
DT = 0.1
AGENTS = ("rover_0", "rover_1", "rover_2")


def drivers(**kwargs) -> TrafficDrivers:
    return TrafficDrivers(AGENTS, SPEC, TOW_OFFSETS, DT, **kwargs)


# -- the victim -----------------------------------------------------------------------


def test_victim_stops_waits_and_drives_with_the_line():
    victim = VictimPolicy(SPEC, {"front": 0.42, "rear": -0.42}, VictimConfig(rock_cycles=1, rock_pulse_s=0.3))
    first = victim.act(view(role="victim", phase="sos_sent", alarm=True), DT)
    assert first[0] == 0.0 and victim.stage == "stop"
    rocked = [victim.act(view(role="victim", phase="sos_sent"), DT)[0] for _ in range(20)]
    assert min(rocked) < 0 < max(rocked) and rocked[-1] == 0.0 and victim.stage == "wait"
    # Latched with the claw 15 cm behind the rear hook: no pull yet, then the line takes the load.
    slack = victim.act(view(role="victim", phase="docked", latched=True, target=(-0.15, 0.0)), DT)
    assert slack[0] == 0.0
    pulled = victim.act(
        view(role="victim", phase="towing", latched=True, target=(-0.15, 0.0), tension=0.3), DT
    )
    assert pulled[0] < 0 and victim.tow_gear == -1
    assert abs(pulled[0]) * SPEC.max_speed_mps < 0.2  # slower than the rescuer tows
    freed_latched = victim.act(view(role="victim", phase="freed", latched=True, target=(-0.2, 0.0)), DT)
    assert freed_latched[0] < 0  # still driving with the line until the rescuer lets go
    freed = victim.act(view(role="victim", phase="freed"), DT)
    assert freed[0] == 0.0 and victim.stage == "freed"


def test_victim_stops_rocking_once_a_rescuer_is_in_sensor_range():
    victim = VictimPolicy(SPEC, TOW_OFFSETS, VictimConfig(rock_cycles=3, rock_pulse_s=0.5, stop_s=0.2))
    for _ in range(3):
        victim.act(view(role="victim", phase="sos_sent"), DT)
    assert victim.stage == "rock"
    assert victim.act(view(role="victim", phase="approaching", target=(1.2, 0.1)), DT)[0] == 0.0
    assert victim.stage == "wait" and victim.events == ["wait"]


def test_a_line_that_comes_off_early_sends_the_victim_back_to_waiting():
    victim = VictimPolicy(SPEC, TOW_OFFSETS)
    victim.act(view(role="victim", phase="towing", latched=True, target=(0.3, 0.0), tension=0.5), DT)
    assert victim.stage == "assist" and victim.tow_gear == 1
    out = victim.act(view(role="victim", phase="approaching"), DT)
    assert out[0] == 0.0 and victim.stage == "wait"


def test_victim_config_names_the_field_and_the_value():
    with pytest.raises(ValueError, match=r"VictimConfig\.rock_cycles.*True"):
        VictimConfig(rock_cycles=True)
    with pytest.raises(ValueError, match=r"VictimConfig\.rock_throttle.*0\.0"):
        VictimConfig(rock_throttle=0.0)
    with pytest.raises(ValueError, match=r"VictimConfig\.rock_throttle.*1\.5"):
        VictimConfig(rock_throttle=1.5)
    with pytest.raises(ValueError, match=r"VictimConfig\.assist_min_gap_m.*-0\.1"):
        VictimConfig(assist_min_gap_m=-0.1)


# -- traffic --------------------------------------------------------------------------


def test_traffic_drives_explorers_stops_a_victim_on_its_alarm_and_holds_a_rescuer():
    traffic = drivers()
    traffic.reset()
    lanes = {a: observation(pose=(0.0, 5.0 * i, 0.0), waypoint=(6.0, 5.0 * i)) for i, a in enumerate(AGENTS)}
    driving = traffic.act(lanes)
    assert all(driving[a][0] > 0 for a in AGENTS)
    # rover_1's alarm rose: the mission made it the victim and rover_2 its rescuer.
    lanes["rover_1"] = observation(pose=(1.0, 5.0, 0.0), role="victim", phase="sos_sent", alarm=True)
    lanes["rover_2"] = observation(pose=(1.0, 10.0, 0.0), role="rescuer", phase="approaching")
    for _ in range(30):
        out = traffic.act(lanes)
        assert out["rover_1"].tolist() == [0.0, 0.0, 0.0], "a victim stands still"
        assert out["rover_2"].tolist() == [0.0, 0.0, 0.0], "a rescuer is its agent's to drive"
        assert out["rover_0"][0] > 0
    assert all(a.dtype == np.float32 for a in out.values())
    ended = {a: observation(phase="done", waypoint=(6.0, 0.0)) for a in AGENTS}
    assert not np.any(np.stack(list(traffic.act(ended).values())))


def test_traffic_follows_the_lane_to_the_waypoint():
    traffic = drivers()
    waypoint = (5.0, 2.0)
    ref = chassis_to_reference([0.0, 0.0, 0.0], SPEC)
    speed = 0.0
    for _ in range(300):
        chassis = reference_to_chassis(ref, SPEC)
        if math.hypot(chassis[0] - waypoint[0], chassis[1] - waypoint[1]) < 0.3:
            break
        obs = observation(pose=tuple(chassis), waypoint=waypoint, meas_vx=speed)
        out = traffic.act({"rover_0": obs})["rover_0"]
        speed, curvature = motion_from_command(float(out[0]), float(out[1]), SPEC)
        ref = integrate_arc(ref, curvature, speed * DT)
    else:
        pytest.fail(f"never reached the waypoint; ended at {reference_to_chassis(ref, SPEC)}")


def test_traffic_rejects_unknown_agents_and_builds_from_a_mission_config():
    with pytest.raises(ValueError, match="rover_9"):
        drivers().act({"rover_9": observation()})
    config = MissionConfig(num_rovers=3)
    traffic = TrafficDrivers.for_config(config)
    assert traffic.agents == config.agents and traffic.control_dt_s == pytest.approx(
        1.0 / config.control_rate_hz
    )
    out = traffic.act({a: observation(waypoint=(4.0, 0.0)) for a in config.agents})
    assert set(out) == set(config.agents)


# -- the random drive -----------------------------------------------------------------


def random_commands(seed: int, steps: int = 60, agents=("rover_0", "rover_1"), scale: float = 1.0):
    drive = RandomDrive(agents, np.random.default_rng(seed), (0.5, 1.5), DT, throttle_scale=scale)
    return [drive.act() for _ in range(steps)]


def test_the_same_seed_draws_the_same_drive():
    a, b = random_commands(3), random_commands(3)
    for x, y in zip(a, b, strict=True):
        assert x.keys() == y.keys()
        for agent in x:
            np.testing.assert_array_equal(x[agent], y[agent])
    other = random_commands(4)
    assert any(not np.array_equal(x["rover_0"], y["rover_0"]) for x, y in zip(a, other, strict=True))


def test_random_commands_hold_for_a_segment_and_stay_in_range():
    steps = random_commands(5, steps=200, agents=("rover_0",), scale=0.3)
    commands = np.array([s["rover_0"] for s in steps])
    assert np.all(np.abs(commands[:, 0]) <= 0.3) and np.all(np.abs(commands[:, 1]) <= 1.0)
    assert not commands[:, 2].any(), "the random drive never works the claw"
    changes = np.flatnonzero(np.any(np.diff(commands, axis=0) != 0, axis=1)) + 1
    held = np.diff(np.concatenate([[0], changes]))
    # Segments of 0.5 to 1.5 s at 10 Hz hold for 5 to 15 steps.
    assert len(changes) > 5 and held.min() >= 5 and held.max() <= 15


def test_random_drive_checks_its_arguments():
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="segment_s"):
        RandomDrive(AGENTS, rng, (2.0, 1.0), DT)
    with pytest.raises(ValueError, match=r"segment_s\[0\]"):
        RandomDrive(AGENTS, rng, (0.0, 1.0), DT)
    with pytest.raises(ValueError, match="control_dt_s"):
        RandomDrive(AGENTS, rng, (1.0, 2.0), 0.0)
    with pytest.raises(ValueError, match="throttle_scale"):
        RandomDrive(AGENTS, rng, (1.0, 2.0), DT, throttle_scale=1.5)
