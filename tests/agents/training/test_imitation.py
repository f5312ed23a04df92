"""Behaviour cloning: demonstrations, noise levels, statistics, cloning, errors."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

from agents.training.imitation import (
    ARMED_TOW,
    Demonstration,
    behaviour_clone,
    collect_demonstrations,
    discounted_returns,
    init_normalization,
    noise_schedule,
    record_demonstration,
    running_returns,
    set_action_std,
)
from rescue_env.envs.approach import ApproachConfig, ApproachEnv
from rescue_env.mission.observation import OBS_SIZE
from rescue_env.sim.tow_line import TowCommand, tow_band


class _SpacesOnly(gymnasium.Env):
    """Approach-v0's spaces without its simulator, to build PPO models for cloning tests."""

    observation_space = gymnasium.spaces.Box(-100.0, 100.0, (OBS_SIZE,), np.float32)
    action_space = gymnasium.spaces.Box(-1.0, 1.0, (3,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(OBS_SIZE, np.float32), {}

    def step(self, action):
        return np.zeros(OBS_SIZE, np.float32), 0.0, True, False, {}


def _model(use_sde: bool = True, seed: int = 0):
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    venv = VecNormalize(DummyVecEnv([_SpacesOnly]), gamma=0.99)
    model = PPO(
        "MlpPolicy",
        venv,
        n_steps=64,
        batch_size=64,
        use_sde=use_sde,
        policy_kwargs={"net_arch": {"pi": [64, 64], "vf": [64, 64]}, "log_std_init": -1.0},
        seed=seed,
        device="cpu",
    )
    return model, venv


def _synthetic_demos(n_episodes: int = 6, steps: int = 150, success=True) -> list[Demonstration]:
    """Episodes whose expert action is a smooth function of a few (offset, scaled) observation
    components, so a 64x64 MLP can fit it and the normalisation matters."""
    rng = np.random.default_rng(3)
    weights = rng.normal(0, 1, (OBS_SIZE, 3)) * (rng.random((OBS_SIZE, 1)) < 0.1)
    demos = []
    for k in range(n_episodes):
        obs = (rng.normal(0, 1, (steps, OBS_SIZE)) * 4.0 + 20.0).astype(np.float32)
        actions = np.tanh(((obs - 20.0) / 4.0) @ weights * 0.5).astype(np.float32)
        rewards = rng.normal(-0.05, 0.1, steps)
        rewards[-1] += 15.0
        dones = np.zeros(steps, bool)
        dones[-1] = True
        ok = success if isinstance(success, bool) else success[k]
        demos.append(Demonstration(k, obs, actions, rewards, dones, ok, True, 0.0))
    return demos


def _predict_error(model, venv, demos) -> float:
    """Squared error per component of model.predict (deterministic) against the labels."""
    obs = np.concatenate([venv.normalize_obs(d.observations) for d in demos])
    actions = np.concatenate([d.actions for d in demos])
    predicted, _ = model.predict(obs, deterministic=True)
    return float(np.mean((predicted - actions) ** 2))


def test_cloning_reduces_the_action_error_of_the_deterministic_policy():
    model, venv = _model()
    demos = _synthetic_demos()
    init_normalization(venv, demos)
    before = _predict_error(model, venv, demos)
    result = behaviour_clone(model, venv, demos, epochs=40, batch_size=128, learning_rate=2e-3)
    after = _predict_error(model, venv, demos)
    assert after < 0.2 * before, (before, after)
    assert result.action_mse_after == pytest.approx(after, rel=1e-4, abs=1e-6)
    assert result.action_mse_before == pytest.approx(before, rel=1e-4, abs=1e-6)
    assert result.samples == sum(d.steps for d in demos) and result.kept_episodes == len(demos)


def test_cloning_fits_the_value_net_to_the_normalised_discounted_returns():
    model, venv = _model()
    demos = _synthetic_demos()
    init_normalization(venv, demos)
    scale = np.sqrt(venv.ret_rms.var + venv.epsilon)
    targets = np.concatenate([discounted_returns(d.rewards / scale, 0.99) for d in demos])
    obs = np.concatenate([venv.normalize_obs(d.observations) for d in demos])

    def value_mse() -> float:
        import torch

        with torch.no_grad():
            values = model.policy.predict_values(torch.as_tensor(obs)).numpy().ravel()
        return float(np.mean((values - targets) ** 2))

    before = value_mse()
    result = behaviour_clone(model, venv, demos, epochs=40, batch_size=128, learning_rate=2e-3)
    assert value_mse() < 0.5 * min(before, float(np.var(targets)))
    assert result.value_mse_after == pytest.approx(value_mse(), rel=1e-4)


@pytest.mark.parametrize("use_sde", [True, False])
def test_exploration_noise_is_set_to_the_requested_std(use_sde):
    model, venv = _model(use_sde=use_sde)
    demos = _synthetic_demos(n_episodes=2)
    init_normalization(venv, demos)
    behaviour_clone(model, venv, demos, epochs=2, action_std=0.05)
    import torch

    obs = torch.as_tensor(np.concatenate([venv.normalize_obs(d.observations) for d in demos]))
    with torch.no_grad():
        std = model.policy.get_distribution(obs).distribution.stddev.numpy()
    assert np.sqrt(np.mean(std**2)) == pytest.approx(0.05, rel=0.02)
    set_action_std(model, obs.numpy(), 0.3)
    with torch.no_grad():
        std = model.policy.get_distribution(obs).distribution.stddev.numpy()
    assert np.sqrt(np.mean(std**2)) == pytest.approx(0.3, rel=0.02)


def test_statistics_match_what_vec_normalize_accumulates_stepping_the_demos():
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    demos = _synthetic_demos(n_episodes=3, steps=40)
    _, seeded = _model()
    init_normalization(seeded, demos)

    class Replay(_SpacesOnly):
        """Replays the demonstrations' rewards, episode after episode."""

        def __init__(self):
            self.episode, self.t = 0, 0

        def reset(self, *, seed=None, options=None):
            self.t = 0
            return np.zeros(OBS_SIZE, np.float32), {}

        def step(self, action):
            demo = demos[self.episode]
            reward, self.t = float(demo.rewards[self.t]), self.t + 1
            done = self.t == demo.steps
            if done:
                self.episode += 1
            return np.zeros(OBS_SIZE, np.float32), reward, done, False, {}

    stepped = VecNormalize(DummyVecEnv([Replay]), gamma=0.99)
    stepped.reset()
    for _ in range(sum(d.steps for d in demos)):
        stepped.step(np.zeros((1, 3), np.float32))
    np.testing.assert_allclose(seeded.ret_rms.var, stepped.ret_rms.var, rtol=1e-7)
    np.testing.assert_allclose(seeded.ret_rms.mean, stepped.ret_rms.mean, rtol=1e-7)
    every = np.concatenate([d.observations for d in demos]).astype(np.float64)
    np.testing.assert_allclose(seeded.obs_rms.mean, every.mean(axis=0), rtol=1e-6)
    np.testing.assert_allclose(seeded.obs_rms.var, every.var(axis=0), rtol=1e-4)


def test_returns_helpers():
    r = np.array([1.0, 2.0, 3.0])
    np.testing.assert_allclose(running_returns(r, 0.5), [1.0, 2.5, 4.25])
    np.testing.assert_allclose(discounted_returns(r, 0.5), [1 + 0.5 * 2 + 0.25 * 3, 2 + 0.5 * 3, 3.0])


def test_failed_demonstrations_count_only_with_a_failure_weight():
    model, venv = _model()
    demos = _synthetic_demos(n_episodes=4, success=[True, False, True, False])
    init_normalization(venv, demos)
    only_successes = behaviour_clone(model, venv, demos, epochs=1)
    assert only_successes.kept_episodes == 2 and only_successes.samples == demos[0].steps + demos[2].steps
    every = behaviour_clone(model, venv, demos, epochs=1, failure_weight=0.5)
    assert every.kept_episodes == 4 and every.samples == sum(d.steps for d in demos)
    failures = _synthetic_demos(n_episodes=2, success=False)
    with pytest.raises(ValueError, match="bc_failure_weight"):
        init_normalization(venv, failures)
    with pytest.raises(ValueError, match="bc_failure_weight"):
        behaviour_clone(model, venv, failures)
    with pytest.raises(ValueError, match="failure_weight"):
        behaviour_clone(model, venv, demos, failure_weight=1.5)
    with pytest.raises(ValueError, match="epochs"):
        behaviour_clone(model, venv, demos, epochs=0)
    with pytest.raises(ValueError, match="learning_rate"):
        behaviour_clone(model, venv, demos, learning_rate=-1.0)
    with pytest.raises(ValueError, match="std"):
        set_action_std(model, demos[0].observations, 0.0)


def test_a_demonstration_records_the_scripted_labels_and_noise_only_moves_the_rover():
    env = ApproachEnv(config=ApproachConfig.quick(max_steps=25))
    try:
        clean = record_demonstration(env, 11)
        again = record_demonstration(env, 11)
        noisy = record_demonstration(env, 11, noise=0.5)
    finally:
        env.close()
    assert clean.observations.shape == (clean.steps, OBS_SIZE) and clean.actions.shape == (clean.steps, 3)
    assert clean.steps == 25 and not clean.success and not clean.terminated  # truncated by max_steps
    assert clean.dones.tolist() == [False] * 24 + [True]
    assert np.all(np.abs(clean.actions) <= 1) and clean.cpu_time_s > 0
    np.testing.assert_array_equal(clean.observations, again.observations)  # seeded: reproducible
    np.testing.assert_array_equal(clean.actions, again.actions)
    np.testing.assert_array_equal(clean.observations[0], noisy.observations[0])  # same start
    np.testing.assert_array_equal(clean.actions[0], noisy.actions[0])  # the label has no noise
    assert not np.array_equal(clean.observations, noisy.observations)  # the executed action had
    # The claw is armed at every step: the label's tow command is in the latch band.
    assert tow_band(ARMED_TOW) is TowCommand.LATCH_OR_RETRACT
    assert np.all(clean.actions[:, 2] == ARMED_TOW) and np.all(noisy.actions[:, 2] == ARMED_TOW)
    with pytest.raises(ValueError, match="noise"):
        collect_demonstrations([1], noise=-0.1)
    with pytest.raises(ValueError, match="workers"):
        collect_demonstrations([1], workers=0)
    with pytest.raises(ValueError, match="at least one seed"):
        collect_demonstrations([])


def test_noise_levels_cover_consecutive_equal_blocks_of_the_episodes():
    assert noise_schedule(0.1, 3) == [0.1, 0.1, 0.1]
    assert noise_schedule((0.2, 0.3), 4) == [0.2, 0.2, 0.3, 0.3]
    assert noise_schedule((0.0, 0.2, 0.3), 4) == [0.0, 0.0, 0.2, 0.3]
    assert noise_schedule((0.2, 0.3), 0) == []
    for bad in ((), (0.2, -0.1), (float("nan"),)):
        with pytest.raises(ValueError, match="noise"):
            noise_schedule(bad, 2)
    with pytest.raises(ValueError, match="one level per seed"):
        collect_demonstrations([1, 2], noise=[0.1])
