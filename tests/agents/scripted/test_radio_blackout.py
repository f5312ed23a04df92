"""A 10 s radio blackout over the SOS: the victim re-sends it until it is answered, and is still rescued."""

from __future__ import annotations

import math

import numpy as np
import pytest

import rescue_env
from agents.scripted.behaviours.team import ScriptedTeam
from agents.scripted.episode import run_episode, summarize
from rescue_env.mission.comms import ChannelConfig


def _episode(**config) -> tuple[dict, list[dict]]:
    env = rescue_env.parallel_env(scenario="high_centered", fidelity="fast", **config)
    try:
        record = run_episode(env, ScriptedTeam.for_env(env), seed=0, record_truth=False)
    finally:
        env.close()
    return summarize(record), record.events


def _sand_hollow(seed: int, **config):
    """One sand-hollow mission (victim rover_1, fast preset) and the hooks its rescues chose."""
    env = rescue_env.parallel_env(scenario="jiggling", fidelity="fast", **config)
    sides: list[str] = []

    def note_side(e, _step):
        rescue = e.unwrapped.mission.rescue_for_victim(1)
        if rescue is not None and rescue.rescuer is not None and not sides:
            sides.append(rescue.side)

    try:
        record = run_episode(
            env, ScriptedTeam.for_env(env), seed, {"victim": "rover_1"}, note_side, record_truth=False
        )
    finally:
        env.close()
    return record, summarize(record), sides


@pytest.mark.slow
def test_the_sos_outlasts_a_ten_second_blackout():
    clear, _ = _episode()
    assert clear["success"]
    start = clear["alarm_t_s"] - 0.5
    window = (start, start + 10.0)
    summary, events = _episode(channel=ChannelConfig(blackouts_s=(window,)))
    assert summary["success"], summary["failure_reason"]
    sent = [e["t"] for e in events if e["event"] == "sos_sent"]
    received = [e["t"] for e in events if e["event"] == "sos_received"]
    assert len([t for t in sent if window[0] <= t < window[1]]) >= 4  # re-sent every 2 s, all lost
    assert received and min(received) >= window[1]  # heard only once the radio came back
    assert summary["time_to_free_s"] > clear["time_to_free_s"]


@pytest.mark.slow
def test_a_late_sos_in_the_sand_hollow_is_answered_from_past_the_victim_and_still_frees_it():
    # The rescuer explores on through the blackout and hears the SOS once it is past the victim,
    # which faces the hollow's back bank: it must go round to the rear hook, the way out.
    _, clear, _ = _sand_hollow(7000)
    assert clear["success"], clear["failure_reason"]
    start = clear["alarm_t_s"] - 0.5
    record, summary, sides = _sand_hollow(7000, channel=ChannelConfig(blackouts_s=((start, start + 10.0),)))
    assert summary["success"], (summary["failure_reason"], summary["events"])
    heard = next(e["t"] for e in summary["events"] if e["event"] == "sos_received")
    assert heard >= start + 10.0
    rescuer, victim = np.asarray(record.true_pose)[record.t_s.index(heard)]
    heading = np.array([math.cos(victim[2]), math.sin(victim[2])])
    assert float(heading @ (rescuer[:2] - victim[:2])) > 1.0  # past the victim when it heard
    assert sides == ["rear"]
    assert summary["time_to_free_s"] > clear["time_to_free_s"]
