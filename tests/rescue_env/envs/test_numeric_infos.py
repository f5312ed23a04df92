"""``numeric_infos=True``: fixed keys and types from reset on, the same content as the string infos."""

from __future__ import annotations

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

import rescue_env
from rescue_env.envs.mission_env import RoverRescueEnv
from rescue_env.envs.numeric_infos import NUMERIC_INFO_KEYS, event_counts, numeric_info
from rescue_env.mission.phases import EVENTS, PHASES, ROLES

FAST = dict(fidelity="fast", settle_s=0.1)
TYPES = {
    "phase": int,
    "role": int,
    "p_entrapped": float,
    "alarm": bool,
    "entrapped_truth": bool,
    "stuck_truth": bool,
    "sos_received": bool,
    "tow_force_n": float,
    "failed": bool,
    "t_s": float,
}


def _check_types(info: dict) -> None:
    assert tuple(info) == NUMERIC_INFO_KEYS
    for key, kind in TYPES.items():
        assert type(info[key]) is kind, (key, type(info[key]))
    assert info["events"].shape == (len(EVENTS),) and info["events"].dtype == np.int64


def test_numeric_info_by_hand():
    info = {
        "phase": "approaching",
        "role": "rescuer",
        "p_entrapped": np.float64(0.25),
        "alarm": np.bool_(False),
        "entrapped_truth": False,
        "stuck_truth": np.bool_(True),
        "sos_received": True,
        "tow_force_n": 0.0,
        "events": ["sos_received", "collision", "collision"],
        "failure_reason": None,
        "t_s": 12.5,
    }
    out = numeric_info(info)
    _check_types(out)
    assert out["phase"] == PHASES.index("approaching") and out["role"] == ROLES.index("rescuer")
    expected = np.zeros(len(EVENTS), np.int64)
    expected[EVENTS.index("sos_received")] = 1
    expected[EVENTS.index("collision")] = 2
    np.testing.assert_array_equal(out["events"], expected)
    assert out["sos_received"] and not out["failed"] and out["p_entrapped"] == 0.25
    assert out["stuck_truth"] is True and out["entrapped_truth"] is False
    assert numeric_info({**info, "failure_reason": "flipped: rover_0 turned over"})["failed"]


def test_an_unknown_event_is_named():
    with pytest.raises(ValueError, match="'teleported'"):
        event_counts(["latched", "teleported"])


def test_same_trajectory_same_content_in_both_modes():
    """A rover driven onto the ridge: events occur, and each numeric info is the string info's form."""
    envs = [rescue_env.parallel_env(scenario="high_centered", numeric_infos=m, **FAST) for m in (False, True)]
    (_, words), (_, numbers) = (env.reset(seed=3) for env in envs)
    seen = np.zeros(len(EVENTS), np.int64)
    for step in range(160):
        for agent in numbers:
            _check_types(numbers[agent])
            expected = numeric_info(words[agent])
            assert {k: v for k, v in expected.items() if k != "events"} == {
                k: v for k, v in numbers[agent].items() if k != "events"
            }, step
            np.testing.assert_array_equal(expected["events"], numbers[agent]["events"])
            seen += numbers[agent]["events"]
        if not envs[0].agents:
            break
        actions = {a: np.array([0.8, 0.0, 0.0], np.float32) for a in envs[0].agents}
        (_, _, _, _, words), (_, _, _, _, numbers) = (env.step(actions) for env in envs)
    assert seen.sum() > 0  # the test saw events, not only zeros
    for env in envs:
        env.close()


def test_parallel_api_with_numeric_infos():
    env = rescue_env.parallel_env(scenario="flat", max_cycles=30, numeric_infos=True, **FAST)
    parallel_api_test(env, num_cycles=30)
    env.close()


def test_numeric_infos_from_an_env_config_mapping():
    env = RoverRescueEnv({"numeric_infos": True, "scenario": "flat", **FAST})
    _, infos = env.reset(seed=0)
    assert env.numeric_infos and all(tuple(i) == NUMERIC_INFO_KEYS for i in infos.values())
    env.close()
    with pytest.raises(ValueError, match="numeric_infos"):
        RoverRescueEnv(numeric_infos="yes")
