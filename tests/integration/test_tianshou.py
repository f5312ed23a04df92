"""Tianshou: the AEC form of the mission in a ``SubprocVectorEnv`` through a ``Collector``."""

from __future__ import annotations

import pytest

pytest.importorskip("tianshou")

from tianshou.algorithm.algorithm_base import RandomActionPolicy  # noqa: E402
from tianshou.algorithm.multiagent.marl import MultiAgentPolicy  # noqa: E402
from tianshou.data import Collector, VectorReplayBuffer  # noqa: E402
from tianshou.env import PettingZooEnv, SubprocVectorEnv  # noqa: E402

import rescue_env  # noqa: E402


def _make():
    return PettingZooEnv(rescue_env.env(fidelity="fast", max_cycles=60))


def test_collect_random_team():
    env = _make()
    policy = MultiAgentPolicy({a: RandomActionPolicy(env.action_space) for a in env.agents})
    venv = SubprocVectorEnv([_make, _make])
    try:
        collector = Collector(policy, venv, VectorReplayBuffer(2000, 2))
        collector.reset()
        stats = collector.collect(n_step=300)
        assert stats.n_collected_steps >= 300 and stats.n_collected_episodes >= 1
    finally:
        venv.close()
