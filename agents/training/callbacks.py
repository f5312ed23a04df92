"""What runs beside SB3's learning loop: checkpoints and the periodic held-out evaluation.

The periodic evaluation replays the same held-out seeds
(:meth:`agents.training.config.TrainConfig.eval_seeds`) every time, with the task's
start and the training time limit, keeps the best model (``best_model.zip``)
with its VecNormalize statistics (``best_model_vecnormalize.pkl``) and logs
every evaluation to ``eval/evaluations.npz``.
"""

from __future__ import annotations

import shutil
from collections.abc import Sequence
from pathlib import Path

import gymnasium
import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback, EvalCallback
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from agents.training.config import ENV_ENTRY, TrainConfig
from agents.training.evaluation import EpisodeResult


class HeldOutSeeds(gymnasium.Wrapper):
    """Every reset takes the next seed of a fixed list; :meth:`restart` goes back to the first,
    so each periodic evaluation replays exactly the same episodes."""

    def __init__(self, env: gymnasium.Env, seeds: Sequence[int]) -> None:
        super().__init__(env)
        self.seeds = tuple(int(s) for s in seeds)
        self._next = 0

    def restart(self) -> None:
        self._next = 0

    def reset(self, *, seed=None, options=None):
        chosen = self.seeds[self._next % len(self.seeds)]
        self._next += 1
        return self.env.reset(seed=chosen, options=options)


class SaveBestStatistics(BaseCallback):
    """Saves the VecNormalize statistics at ``path`` beside each new best model (EvalCallback does not)."""

    def __init__(self, path: Path) -> None:
        super().__init__()
        self.path = Path(path)

    def _on_step(self) -> bool:
        vec_normalize = self.model.get_vec_normalize_env()
        if vec_normalize is not None:
            vec_normalize.save(str(self.path))
        return True


class HeldOutEvalCallback(EvalCallback):
    """``EvalCallback`` whose env (over :class:`HeldOutSeeds`) goes back to its first seed before
    each evaluation."""

    def _on_step(self) -> bool:
        if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
            self.eval_env.env_method("restart")
        return super()._on_step()


def make_eval_env(config: TrainConfig, seeds: Sequence[int], log_dir: Path) -> Monitor:
    """One Approach-v0 env of the periodic evaluation: the task's start, the training time limit,
    ``seeds`` in turn, its episodes logged to ``log_dir/eval.monitor.csv``."""
    env = gymnasium.make(ENV_ENTRY, config=config.approach_config(0.0))
    return Monitor(HeldOutSeeds(env, seeds), str(log_dir / "eval"), info_keywords=("is_success",))


def training_callbacks(config: TrainConfig, out: Path) -> tuple[list[BaseCallback], VecNormalize | None]:
    """The checkpoint and periodic evaluation callbacks ``config`` asks for (writing under ``out``),
    and the evaluation's env (None without evaluations), which the caller closes."""
    callbacks: list[BaseCallback] = []
    if config.checkpoint_freq > 0:
        callbacks.append(
            CheckpointCallback(
                save_freq=max(config.checkpoint_freq // config.n_envs, 1),
                save_path=str(out / "checkpoints"),
                name_prefix="model",
                save_vecnormalize=True,
            )
        )
    eval_env = None
    if config.eval_freq > 0:
        seeds = config.eval_seeds()
        eval_env = VecNormalize(
            DummyVecEnv([lambda: make_eval_env(config, seeds, out / "monitor")]),
            training=False,
            norm_reward=False,
            gamma=config.gamma,
        )
        callbacks.append(
            HeldOutEvalCallback(
                eval_env,
                callback_on_new_best=SaveBestStatistics(out / "best_model_vecnormalize.pkl"),
                n_eval_episodes=config.eval_episodes,
                eval_freq=max(config.eval_freq // config.n_envs, 1),
                log_path=str(out / "eval"),
                best_model_save_path=str(out),
                deterministic=True,
                verbose=0,
            )
        )
    return callbacks, eval_env


def clone_as_first_evaluation(callback: EvalCallback, results: Sequence[EpisodeResult], out: Path) -> None:
    """The cloned model's held-out episodes as the periodic evaluation's entry at step 0 (same seeds,
    limit, deterministic policy and statistics as ``EvalCallback``'s), and the clone
    (``out/bc_model.zip`` and its statistics) as the best model until a fine-tuned one returns more."""
    returns = [r.episode_return for r in results]
    callback.evaluations_timesteps.append(0)
    callback.evaluations_results.append(returns)
    callback.evaluations_length.append([r.steps for r in results])
    callback.evaluations_successes.append([r.success for r in results])
    callback.best_mean_reward = float(np.mean(returns))
    (out / "eval").mkdir(parents=True, exist_ok=True)
    np.savez(
        out / "eval" / "evaluations.npz",
        timesteps=callback.evaluations_timesteps,
        results=callback.evaluations_results,
        ep_lengths=callback.evaluations_length,
        successes=callback.evaluations_successes,
    )
    shutil.copyfile(out / "bc_model.zip", out / "best_model.zip")
    shutil.copyfile(out / "bc_model_vecnormalize.pkl", out / "best_model_vecnormalize.pkl")


__all__ = [
    "HeldOutEvalCallback",
    "HeldOutSeeds",
    "SaveBestStatistics",
    "clone_as_first_evaluation",
    "make_eval_env",
    "training_callbacks",
]
