"""Saving a running episode and coming back to it: the same outputs, and the same run afterwards."""

from __future__ import annotations

import numpy as np
import pytest

import rescue_env
from rescue_env.envs.snapshots import EnvSnapshot
from rescue_env.mission.layout import LayoutConfig

FAST = dict(fidelity="fast", terrain="flat")


def _actions(rng: np.random.Generator, agents) -> dict:
    return {a: rng.uniform(-1, 1, 3).astype(np.float32) for a in agents}


def _run(env, steps: int, seed: int) -> list[bytes]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(steps):
        obs, rewards, _, _, infos = env.step(_actions(rng, env.agents))
        out.append(b"".join(obs[a].tobytes() for a in sorted(obs)) + repr((rewards, infos)).encode())
    return out


def test_restore_returns_the_saved_outputs_and_replays_the_same_run():
    env = rescue_env.parallel_env(scenario="high_centered", **FAST)
    env.reset(seed=3)
    _run(env, 30, seed=0)
    saved_outputs = env._last_outputs
    snapshot = env.save_state()
    after = _run(env, 40, seed=1)
    obs, infos = env.restore_state(snapshot)
    for agent in saved_outputs[0]:
        assert obs[agent].tobytes() == saved_outputs[0][agent].tobytes()
    assert infos == saved_outputs[1]
    # PyBullet's restoreState brings the contact caches back too: the replay is the same bit for bit.
    assert _run(env, 40, seed=1) == after
    # The snapshot was deep-copied on the way in and out: it can be restored again.
    env.restore_state(snapshot)
    assert _run(env, 40, seed=1) == after
    env.close()


def test_a_snapshot_survives_an_intervening_episode_on_the_same_world():
    # A fixed hazard and victim: every seed builds the same world, so it is restored, not rebuilt.
    fixed = LayoutConfig(hazard_distance_jitter_m=0.0, hazard_yaw_jitter_rad=0.0)
    env = rescue_env.parallel_env(scenario="high_centered", victim="rover_1", layout=fixed, **FAST)
    env.reset(seed=4)
    _run(env, 20, seed=2)
    snapshot = env.save_state()
    after = _run(env, 30, seed=5)
    env.reset(seed=9)
    _run(env, 25, seed=6)
    env.restore_state(snapshot)
    assert _run(env, 30, seed=5) == after
    env.close()


def test_snapshots_are_checked():
    env = rescue_env.parallel_env(scenario="high_centered", **FAST)
    with pytest.raises(RuntimeError, match="reset"):
        env.save_state()
    env.reset(seed=1)
    snapshot = env.save_state()
    with pytest.raises(ValueError, match="EnvSnapshot"):
        env.restore_state("not a snapshot")
    other = rescue_env.parallel_env(scenario="jiggling", **FAST)
    other.reset(seed=1)
    with pytest.raises(ValueError, match="another world"):
        other.restore_state(snapshot)
    env.drop_state(snapshot)
    with pytest.raises(ValueError, match="snapshot"):
        env.restore_state(snapshot)
    assert isinstance(snapshot, EnvSnapshot)
    env.close()
    other.close()
