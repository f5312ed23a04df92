"""The shipped PPO approach policy loads with its VecNormalize statistics and acts; loader errors."""

from __future__ import annotations

import numpy as np
import pytest

from agents.learned import (
    POLICY_DIR,
    SHIPPED_POLICY,
    LearnedRescuer,
    learned_rescuer_factory,
    load_normalizer,
    resolve_policy_path,
    shipped_metadata,
)
from rescue_env.envs.approach import ApproachConfig, ApproachEnv
from rescue_env.mission.observation import LEGACY_OBS_SIZE, OBS_INDEX, OBS_SIZE, obs_bounds, without_dock


@pytest.fixture(scope="module")
def shipped():
    return LearnedRescuer.load("learned")


def test_shipped_files_are_small_and_describe_their_training():
    for suffix in (".zip", "_vecnormalize.pkl", ".json"):
        path = POLICY_DIR / f"{SHIPPED_POLICY}{suffix}"
        assert path.is_file(), path
    assert (POLICY_DIR / f"{SHIPPED_POLICY}.zip").stat().st_size < 1_000_000  # a small MLP
    meta = shipped_metadata()
    assert meta["algo"] == "ppo" and meta["command"].startswith("rover-rescue train --algo ppo")
    assert meta["timesteps"] > 0 and meta["wall_time_s"] > 0


def test_shipped_policy_loads_with_its_statistics(shipped):
    assert type(shipped.model).__name__ == "PPO"
    # Trained before the observation gained its dock block: it reads the older layout.
    assert shipped.model.observation_space.shape == (LEGACY_OBS_SIZE,) and shipped.legacy
    rms = shipped.normalizer.obs_rms
    assert rms.mean.shape == (LEGACY_OBS_SIZE,) and rms.count > 1000 and not shipped.normalizer.training
    obs = np.random.default_rng(1).uniform(-1, 1, OBS_SIZE).astype(np.float32)
    old = without_dock(obs)
    expected = np.clip((old - rms.mean) / np.sqrt(rms.var + shipped.normalizer.epsilon), -10, 10)
    np.testing.assert_allclose(shipped.normalize(obs), expected, rtol=1e-5, atol=1e-5)


def test_shipped_policy_acts_deterministically_in_the_action_box(shipped):
    low, high = obs_bounds()
    rng = np.random.default_rng(2)
    batch = rng.uniform(np.maximum(low, -3), np.minimum(high, 3), (5, OBS_SIZE)).astype(np.float32)
    actions = shipped.act_batch(batch)
    assert actions.shape == (5, 3) and actions.dtype == np.float32
    assert np.all(actions >= -1) and np.all(actions <= 1)
    for k in range(5):
        # One row and a batch go through different matrix kernels: equal to float32 rounding.
        np.testing.assert_allclose(shipped(batch[k]), actions[k], rtol=0, atol=1e-5)
        np.testing.assert_array_equal(shipped.act(batch[k]), shipped(batch[k]))  # the RolePolicy name


def test_shipped_policy_drives_an_approach_episode(shipped):
    env = ApproachEnv(config=ApproachConfig.quick(max_steps=60))
    try:
        obs, info = env.reset(seed=11)
        shipped.reset(env)
        start = info["claw_distance_m"]
        for _ in range(60):
            obs, reward, terminated, truncated, info = env.step(shipped(obs))
            assert env.observation_space.contains(obs)
            if terminated or truncated:
                break
        # It moves: six seconds of a trained rescuer (which turns first) change the claw's distance.
        assert abs(info["claw_distance_m"] - start) > 0.2
    finally:
        env.close()


def test_factory_shares_one_model_across_rovers():
    factory = learned_rescuer_factory("learned")
    a, b = factory("rover_0"), factory("rover_1")
    assert a is b
    obs = np.zeros(OBS_SIZE, np.float32)
    obs[OBS_INDEX["role_rescuer"]] = 1.0
    assert a.act(obs).shape == (3,)


def test_bad_observations_raise_value_error(shipped):
    with pytest.raises(ValueError, match="shape"):
        shipped(np.zeros(OBS_SIZE - 1, np.float32))
    with pytest.raises(ValueError, match="shape"):
        shipped(np.zeros((2, OBS_SIZE), np.float32))  # one observation per call; act_batch for many
    with pytest.raises(ValueError, match="finite"):
        shipped(np.full(OBS_SIZE, np.nan, np.float32))
    with pytest.raises(ValueError, match="numbers"):
        shipped("obs")


def test_policy_paths_are_resolved_or_rejected(tmp_path):
    assert resolve_policy_path("learned") == POLICY_DIR / f"{SHIPPED_POLICY}.zip"
    assert resolve_policy_path(POLICY_DIR / SHIPPED_POLICY) == POLICY_DIR / f"{SHIPPED_POLICY}.zip"
    with pytest.raises(ValueError, match="neither best_model.zip nor final_model.zip"):
        resolve_policy_path(tmp_path)
    with pytest.raises(ValueError, match="is not 'learned'"):
        resolve_policy_path(tmp_path / "nothing.zip")
    with pytest.raises(ValueError, match="algo"):
        LearnedRescuer.load("learned", algo="dqn")
    assert load_normalizer(tmp_path / "none.pkl") is None
    (tmp_path / "bad.pkl").write_bytes(__import__("pickle").dumps({"not": "stats"}))
    with pytest.raises(ValueError, match="VecNormalize"):
        load_normalizer(tmp_path / "bad.pkl")


def test_a_model_with_another_observation_space_is_rejected():
    class Fake:
        observation_space = type("Space", (), {"shape": (10,)})()

    with pytest.raises(ValueError, match="observation shape"):
        LearnedRescuer(Fake())
