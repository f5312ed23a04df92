"""Callbacks: held-out seeds replay, which callbacks a config asks for, the clone as first evaluation."""

from __future__ import annotations

from types import SimpleNamespace

import gymnasium
import numpy as np
from stable_baselines3.common.callbacks import CheckpointCallback

from agents.training.callbacks import (
    HeldOutEvalCallback,
    HeldOutSeeds,
    SaveBestStatistics,
    clone_as_first_evaluation,
    training_callbacks,
)
from agents.training.config import TRAIN_EVAL_SEED_BASE, TrainConfig
from agents.training.evaluation import EpisodeResult
from rescue_env.envs.approach import ApproachConfig

QUICK = ApproachConfig.quick()
QUICK_OVERRIDES = {"mission": QUICK.mission, "terrains": QUICK.terrains, "hazard_kinds": QUICK.hazard_kinds}


class _SeedLog(gymnasium.Env):
    """Records the seed of every reset."""

    observation_space = gymnasium.spaces.Box(-1.0, 1.0, (1,), np.float32)
    action_space = gymnasium.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def __init__(self) -> None:
        self.seeds: list[int | None] = []

    def reset(self, *, seed=None, options=None):
        self.seeds.append(seed)
        return np.zeros(1, np.float32), {}

    def step(self, action):
        return np.zeros(1, np.float32), 0.0, True, False, {}


def test_held_out_seeds_cycle_and_restart_from_the_first():
    inner = _SeedLog()
    env = HeldOutSeeds(inner, [5, 6])
    for seed in (None, 99, None):
        env.reset(seed=seed)  # a caller's seed never replaces the list's
    env.restart()
    env.reset()
    assert inner.seeds == [5, 6, 5, 5]


def test_callbacks_follow_the_config(tmp_path):
    assert training_callbacks(TrainConfig(eval_freq=0, checkpoint_freq=0), tmp_path) == ([], None)
    only_checkpoints, eval_env = training_callbacks(
        TrainConfig(eval_freq=0, checkpoint_freq=1000, n_envs=2), tmp_path
    )
    assert eval_env is None and len(only_checkpoints) == 1
    assert isinstance(only_checkpoints[0], CheckpointCallback) and only_checkpoints[0].save_freq == 500
    config = TrainConfig(
        eval_freq=64, eval_episodes=2, checkpoint_freq=0, n_envs=2, env_overrides=QUICK_OVERRIDES, max_steps=5
    )
    callbacks, eval_env = training_callbacks(config, tmp_path)
    try:
        (evaluation,) = callbacks
        assert isinstance(evaluation, HeldOutEvalCallback) and evaluation.eval_freq == 32
        assert evaluation.n_eval_episodes == 2
        assert eval_env.get_attr("seeds") == [(TRAIN_EVAL_SEED_BASE, TRAIN_EVAL_SEED_BASE + 1)]
        assert not eval_env.training and not eval_env.norm_reward
    finally:
        eval_env.close()


def test_best_statistics_are_saved_beside_the_best_model(tmp_path):
    saved = []
    callback = SaveBestStatistics(tmp_path / "best_model_vecnormalize.pkl")
    statistics = SimpleNamespace(save=saved.append)
    callback.model = SimpleNamespace(get_vec_normalize_env=lambda: statistics)
    assert callback._on_step() is True
    assert saved == [str(tmp_path / "best_model_vecnormalize.pkl")]


def test_the_clone_is_the_first_evaluation_and_the_first_best_model(tmp_path):
    (tmp_path / "bc_model.zip").write_bytes(b"model")
    (tmp_path / "bc_model_vecnormalize.pkl").write_bytes(b"statistics")
    callback = SimpleNamespace(
        evaluations_timesteps=[],
        evaluations_results=[],
        evaluations_length=[],
        evaluations_successes=[],
        best_mean_reward=-np.inf,
    )
    results = [
        EpisodeResult(s, s == 1, False, False, None, 10 + s, float(s), "high_centered", "flat", 5.0, 0.2)
        for s in (1, 2)
    ]
    clone_as_first_evaluation(callback, results, tmp_path)
    assert callback.best_mean_reward == 1.5
    data = np.load(tmp_path / "eval" / "evaluations.npz")
    assert data["timesteps"].tolist() == [0] and data["results"].tolist() == [[1.0, 2.0]]
    assert data["ep_lengths"].tolist() == [[11, 12]] and data["successes"].tolist() == [[True, False]]
    assert (tmp_path / "best_model.zip").read_bytes() == b"model"
    assert (tmp_path / "best_model_vecnormalize.pkl").read_bytes() == b"statistics"
