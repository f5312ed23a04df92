"""Callbacks: held-out seeds replay, which callbacks a config asks for, the clone as first evaluation,
the goal task's evaluation and its best model."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import gymnasium
import numpy as np
from stable_baselines3.common.callbacks import CheckpointCallback

from agents.training.callbacks import (
    GoalEvalCallback,
    HeldOutEvalCallback,
    HeldOutSeeds,
    SaveBest,
    clone_as_first_evaluation,
    training_callbacks,
)
from agents.training.config import TRAIN_EVAL_SEED_BASE, TrainConfig
from agents.training.evaluation import EpisodeResult
from agents.training.goal_evaluation import GoalEpisode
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
        task="approach",
        eval_freq=64,
        eval_episodes=2,
        checkpoint_freq=0,
        n_envs=2,
        env_overrides=QUICK_OVERRIDES,
        max_steps=5,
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


def test_the_best_model_and_its_statistics_are_saved_whole(tmp_path):
    def writer(content: bytes):
        return lambda path: Path(path).write_bytes(content)

    statistics = SimpleNamespace(save=writer(b"statistics"))
    callback = SaveBest(tmp_path)
    callback.model = SimpleNamespace(save=writer(b"model"), get_vec_normalize_env=lambda: statistics)
    assert callback._on_step() is True
    assert (tmp_path / "best_model.zip").read_bytes() == b"model"
    assert (tmp_path / "best_model_vecnormalize.pkl").read_bytes() == b"statistics"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["best_model.zip", "best_model_vecnormalize.pkl"]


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


def test_the_goal_task_evaluates_on_one_goal_env(tmp_path):
    from rescue_env.envs.approach_goal import ApproachGoalEnv

    config = TrainConfig(algo="sac", her=True, eval_freq=64, eval_episodes=3, checkpoint_freq=0, n_envs=2)
    (evaluation,), eval_env = training_callbacks(config, tmp_path)
    try:
        assert isinstance(evaluation, GoalEvalCallback) and evaluation.eval_freq == 32
        assert isinstance(eval_env, ApproachGoalEnv) and eval_env.config.near_start_probability == 0.0
        assert evaluation.seeds == (TRAIN_EVAL_SEED_BASE, TRAIN_EVAL_SEED_BASE + 1, TRAIN_EVAL_SEED_BASE + 2)
    finally:
        eval_env.close()


class _ScriptedEvaluations(GoalEvalCallback):
    """Returns prepared (success, return) episodes instead of running any."""

    def __init__(self, outcomes, out) -> None:
        super().__init__(env=None, seeds=[1, 2], eval_freq=1, out=out)
        self.outcomes = list(outcomes)

    def evaluate(self):
        successes, episode_return = self.outcomes.pop(0)
        return [
            GoalEpisode(
                s, ok, False, False, 30.0 if ok else None, 30.0, 5, episode_return, "x", "rover_0", 5.0, 0.2
            )
            for s, ok in zip((1, 2), successes, strict=True)
        ]


def test_the_goal_evaluation_keeps_the_model_with_the_best_success_then_return(tmp_path):
    saved = []

    def save(path: str) -> None:  # written through a temporary name, then moved into place
        saved.append(path)
        Path(path).write_bytes(b"model %d" % len(saved))

    model = SimpleNamespace(
        num_timesteps=0,
        get_env=lambda: None,
        logger=SimpleNamespace(record=lambda *args, **kwargs: None, dump=lambda *args: None),
        save=save,
    )
    outcomes = [((True, False), -10.0), ((False, True), -5.0), ((True, True), -20.0), ((True, False), -1.0)]
    callback = _ScriptedEvaluations(outcomes, tmp_path)
    callback.init_callback(model)
    for step in range(1, 5):
        model.num_timesteps = 10 * step
        callback.on_step()
    assert len(saved) == 3  # the last has a lower success rate than the third
    assert (tmp_path / "best_model.zip").read_bytes() == b"model 3"
    data = np.load(tmp_path / "eval" / "evaluations.npz")
    assert data["timesteps"].tolist() == [10, 20, 30, 40]
    assert data["successes"].mean(axis=1).tolist() == [0.5, 0.5, 1.0, 0.5]
    assert np.isnan(data["times_to_dock_s"][0, 1]) and data["times_to_dock_s"][0, 0] == 30.0
    assert data["collisions"].shape == (4, 2) and data["wall_time_s"].shape == (4,)


def test_the_wall_time_budget_stops_learning_once_spent():
    from agents.training.callbacks import StopAtWallTime

    now = [100.0]
    stop = StopAtWallTime(60.0, clock=lambda: now[0])
    stop._on_training_start()
    now[0] = 159.9
    assert stop._on_step()
    now[0] = 160.0
    assert not stop._on_step()
