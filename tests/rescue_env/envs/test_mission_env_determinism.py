"""Same seed, same episode: after other episodes, beside another env, and without leaking memory."""

from __future__ import annotations

import gc

import numpy as np
import psutil
import pytest

import rescue_env

FAST = dict(fidelity="fast", settle_s=0.1)


def rollout(env, seed: int, steps: int = 25, options=None) -> np.ndarray:
    obs, infos = env.reset(seed=seed, options=options)
    rng = np.random.default_rng(seed)
    trace = [np.concatenate([obs[a] for a in env.possible_agents])]
    for _ in range(steps):
        actions = {a: rng.uniform(-1, 1, 3).astype(np.float32) for a in env.agents}
        obs, rewards, terms, truncs, infos = env.step(actions)
        trace.append(np.concatenate([obs[a] for a in env.possible_agents]))
        trace.append(np.array([rewards[a] for a in env.possible_agents]))
        trace.append(np.array([infos[a]["p_entrapped"] for a in env.possible_agents]))
        if not env.agents:
            break
    return np.concatenate(trace)


@pytest.mark.parametrize("scenario", ["flat", "high_centered"])
def test_same_seed_after_an_intervening_episode(scenario):
    env = rescue_env.parallel_env(scenario=scenario, terrain_seed=4, **FAST)
    first = rollout(env, 11)
    rollout(env, 12)  # same terrain, another layout: a soft reset back
    again = rollout(env, 11)
    np.testing.assert_array_equal(first, again)
    env.close()


def test_seed_draws_the_terrain_and_layout():
    env = rescue_env.parallel_env(scenario="high_centered", **FAST)
    a = rollout(env, 1, steps=3)
    b = rollout(env, 2, steps=3)
    c = rollout(env, 1, steps=3)  # rebuilt world, bit-identical to the first
    assert not np.array_equal(a, b)
    np.testing.assert_array_equal(a, c)
    env.close()


def test_two_envs_interleaved_equal_a_lone_one():
    kw = dict(scenario="high_centered", terrain_seed=0, **FAST)
    lone = rescue_env.parallel_env(**kw)
    expected = rollout(lone, 5)
    lone.close()
    a = rescue_env.parallel_env(**kw)
    b = rescue_env.parallel_env(**kw)
    obs_a, _ = a.reset(seed=5)
    obs_b, _ = b.reset(seed=6)
    rng_a, rng_b = np.random.default_rng(5), np.random.default_rng(6)
    trace = [np.concatenate([obs_a[x] for x in a.possible_agents])]
    for _ in range(25):
        acts_a = {x: rng_a.uniform(-1, 1, 3).astype(np.float32) for x in a.agents}
        acts_b = {x: rng_b.uniform(-1, 1, 3).astype(np.float32) for x in b.agents}
        obs_a, rew_a, _, _, inf_a = a.step(acts_a)
        b.step(acts_b)
        trace.append(np.concatenate([obs_a[x] for x in a.possible_agents]))
        trace.append(np.array([rew_a[x] for x in a.possible_agents]))
        trace.append(np.array([inf_a[x]["p_entrapped"] for x in a.possible_agents]))
    np.testing.assert_array_equal(np.concatenate(trace), expected)
    a.close()
    b.close()


def _rss_growth_mb(env, resets: int, seeds) -> float:
    process = psutil.Process()
    for k in range(20):  # warm up allocator pools and caches
        env.reset(seed=seeds(k))
    gc.collect()
    before = process.memory_info().rss
    for k in range(resets):
        env.reset(seed=seeds(k))
        env.step({a: np.zeros(3, dtype=np.float32) for a in env.agents})
    gc.collect()
    return (process.memory_info().rss - before) / 2**20


def test_300_resets_do_not_grow_memory():
    env = rescue_env.parallel_env(scenario="flat", fidelity="fast", settle_s=0.0)
    growth = _rss_growth_mb(env, 300, lambda k: k)
    env.close()
    assert growth < 20.0, f"RSS grew by {growth:.1f} MB over 300 resets"


@pytest.mark.slow
def test_300_rebuilding_resets_do_not_grow_memory():
    # Every seed draws a new rocky terrain and hazard placement: a full rebuild per reset.
    env = rescue_env.parallel_env(scenario="high_centered", fidelity="fast", settle_s=0.0)
    growth = _rss_growth_mb(env, 300, lambda k: 1000 + k)
    env.close()
    assert growth < 20.0, f"RSS grew by {growth:.1f} MB over 300 rebuilding resets"
