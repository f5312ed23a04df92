"""A 10 s radio blackout over the SOS: the victim re-sends it until it is answered, and is still rescued."""

from __future__ import annotations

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
