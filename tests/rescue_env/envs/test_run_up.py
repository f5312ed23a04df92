"""The run-up to the SOS: a rover other than the victim receives it, or the timeout says None."""

from __future__ import annotations

import numpy as np

from rescue_env.envs.approach_goal import ApproachGoalConfig
from rescue_env.envs.mission_env import RoverRescueEnv
from rescue_env.envs.run_up import run_up_to_sos
from rescue_env.mission.drivers import TrafficDrivers

MISSION = ApproachGoalConfig.quick().mission_config.with_overrides(
    scenario="high_centered", terrain="flat", victim="rover_1"
)


def _run(timeout_s: float):
    env = RoverRescueEnv(config=MISSION)
    try:
        obs, _ = env.reset(seed=3)
        traffic = TrafficDrivers.for_config(env.config)
        traffic.reset()
        return run_up_to_sos(env, obs, traffic, np.random.default_rng(0), (1.0, 3.0), 0.3, timeout_s)
    finally:
        env.close()


def test_the_sos_reaches_a_rover_that_is_not_the_victim():
    arrival = _run(40.0)
    assert arrival is not None and arrival.victim == "rover_1" and arrival.rescuer != "rover_1"
    assert "sos_received" in arrival.infos[arrival.rescuer]["events"]
    assert arrival.infos[arrival.victim]["phase"] == "approaching"  # the rescue is under way


def test_no_sos_within_the_timeout_is_none():
    assert _run(0.5) is None
