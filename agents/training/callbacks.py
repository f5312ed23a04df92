"""What runs beside SB3's learning loop: checkpoints and the periodic held-out evaluation.

The periodic evaluation replays the same held-out seeds
(:meth:`agents.training.config.TrainConfig.eval_seeds`) every time, with the task's
start and the training time limit, keeps the best model (``best_model.zip``)
and logs every evaluation to ``eval/evaluations.npz``:

=====================  =========================================================
``timesteps``          env steps at each evaluation
``wall_time_s``        wall seconds since training started
``results``            episode returns (evaluations x episodes)
``ep_lengths``         episode lengths (steps)
``successes``          the claw latched (``info["is_success"]``)
``collisions``         the episode ended in a collision
``times_to_dock_s``    SOS reception to latch (s), NaN without a latch
=====================  =========================================================

On the approach task (:class:`HeldOutEvalCallback`, SB3's ``EvalCallback``) the
best model is the one with the highest mean return and its VecNormalize
statistics are kept beside it (``best_model_vecnormalize.pkl``). On the goal
task (:class:`GoalEvalCallback`, episodes of
:func:`agents.training.goal_evaluation.run_goal_episode` on one in-process env)
it is the one with the highest success rate, ties broken by the mean return.
"""

from __future__ import annotations

import math
import shutil
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback, EvalCallback
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from agents.learned import LearnedRescuer
from agents.training.config import ENV_ENTRY, Task, TrainConfig
from agents.training.evaluation import EpisodeResult, summarize
from agents.training.goal_evaluation import GoalEpisode, run_goal_episode
from rescue_env.data.atomic import atomic_path

#: ``evaluations.npz`` array -> the evaluation callback's list: SB3's three, then the docking ones.
EVALUATION_ARRAYS = {
    "timesteps": "evaluations_timesteps",
    "results": "evaluations_results",
    "ep_lengths": "evaluations_length",
    "successes": "evaluations_successes",
    "collisions": "evaluations_collisions",
    "times_to_dock_s": "evaluations_times_to_dock",
    "wall_time_s": "evaluations_wall_time_s",
}


def save_evaluations(callback: Any, path: Path) -> None:
    """Write ``callback``'s evaluations (SB3's lists, and the docking lists it has) to ``path``."""
    arrays = {key: getattr(callback, attribute, None) for key, attribute in EVALUATION_ARRAYS.items()}
    arrays = {key: values for key, values in arrays.items() if values}  # SB3's callback has fewer
    for key in ("timesteps", "results", "ep_lengths"):
        arrays.setdefault(key, [])
    with atomic_path(path) as tmp:
        np.savez(tmp, **arrays)


def load_evaluations(callback: Any, path: Path) -> None:
    """Fill ``callback``'s evaluation lists from ``path`` (written by :func:`save_evaluations`)."""
    with np.load(path) as data:
        for key, attribute in EVALUATION_ARRAYS.items():
            if key in data and hasattr(callback, attribute):
                setattr(callback, attribute, data[key].tolist())


def _time_or_nan(seconds: float | None) -> float:
    """NaN for an episode without a latch (Approach-v0 reports an infinite time to dock)."""
    return math.nan if seconds is None or not math.isfinite(seconds) else float(seconds)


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


def save_atomic(saveable: Any, path: Path) -> Path:
    """``saveable.save(path)`` (an SB3 model or a VecNormalize) through a temporary name."""
    with atomic_path(path) as tmp:
        saveable.save(str(tmp))
    return Path(path)


class SaveBest(BaseCallback):
    """Saves each new best model as ``out/best_model.zip`` and its VecNormalize statistics beside it,
    both atomically (EvalCallback's own save writes in place and skips the statistics)."""

    def __init__(self, out: Path) -> None:
        super().__init__()
        self.out = Path(out)

    def _on_step(self) -> bool:
        save_atomic(self.model, self.out / "best_model.zip")
        vec_normalize = self.model.get_vec_normalize_env()
        if vec_normalize is not None:
            save_atomic(vec_normalize, self.out / "best_model_vecnormalize.pkl")
        return True


class AtomicCheckpointCallback(CheckpointCallback):
    """SB3's ``CheckpointCallback`` whose files appear whole (written under a temporary name first)."""

    def _on_step(self) -> bool:
        if self.n_calls % self.save_freq == 0:
            save_atomic(self.model, Path(self._checkpoint_path(extension="zip")))
            vec_normalize = self.model.get_vec_normalize_env()
            if self.save_vecnormalize and vec_normalize is not None:
                save_atomic(vec_normalize, Path(self._checkpoint_path("vecnormalize_", extension="pkl")))
        return True


class HeldOutEvalCallback(EvalCallback):
    """``EvalCallback`` whose env (over :class:`HeldOutSeeds`) goes back to its first seed before
    each evaluation, and which also logs each episode's collision and time to dock
    (``info["time_to_dock_s"]``) and the wall time of each evaluation."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.evaluations_collisions: list[list[bool]] = []
        self.evaluations_times_to_dock: list[list[float]] = []
        self.evaluations_wall_time_s: list[float] = []
        self._docking_buffer: list[tuple[bool, float]] = []
        self._start = time.perf_counter()

    def _on_training_start(self) -> None:
        # A resumed run (agents.training.resume) carries on the wall-time axis of its evaluations.
        self._start = time.perf_counter() - getattr(self, "wall_offset_s", 0.0)

    def _log_success_callback(self, locals_: dict[str, Any], globals_: dict[str, Any]) -> None:
        super()._log_success_callback(locals_, globals_)
        if locals_["done"]:
            info = locals_["info"]
            self._docking_buffer.append(
                (bool(info.get("collision")), _time_or_nan(info.get("time_to_dock_s")))
            )

    def _on_step(self) -> bool:
        due = self.eval_freq > 0 and self.n_calls % self.eval_freq == 0
        if due:
            self.eval_env.env_method("restart")
            self._docking_buffer = []
        wall = time.perf_counter() - self._start
        keep_going = super()._on_step()
        if due and self.log_path is not None:
            self.evaluations_collisions.append([c for c, _ in self._docking_buffer])
            self.evaluations_times_to_dock.append([t for _, t in self._docking_buffer])
            self.evaluations_wall_time_s.append(wall)
            save_evaluations(self, Path(self.log_path + ".npz"))
        return keep_going


def goal_model_episodes(env: Any, model: Any, seeds: Sequence[int]) -> list[GoalEpisode]:
    """A goal-task model's deterministic episodes on ``env`` (an ``ApproachGoalEnv``) for each
    seed, on pooled starts (a pooled start is exactly the simulated one it was saved from)."""
    policy = LearnedRescuer(model, deterministic=True)
    return [run_goal_episode(env, policy, s, fresh=False) for s in seeds]


class GoalEvalCallback(BaseCallback):
    """The goal task's periodic evaluation (see the module docstring).

    Args:
        env: the ``ApproachGoalEnv`` the held-out episodes run on (its pool keeps their starts).
        seeds: the held-out reset seeds, replayed by every evaluation.
        eval_freq: calls (vectorised steps) between evaluations.
        out: the run folder (``best_model.zip``, ``eval/evaluations.npz``).
    """

    def __init__(self, env: Any, seeds: Sequence[int], eval_freq: int, out: Path) -> None:
        super().__init__()
        self.env = env
        self.seeds = tuple(int(s) for s in seeds)
        self.eval_freq = int(eval_freq)
        self.out = Path(out)
        self.evaluations_timesteps: list[int] = []
        self.evaluations_results: list[list[float]] = []
        self.evaluations_length: list[list[int]] = []
        self.evaluations_successes: list[list[bool]] = []
        self.evaluations_collisions: list[list[bool]] = []
        self.evaluations_times_to_dock: list[list[float]] = []
        self.evaluations_wall_time_s: list[float] = []
        self.best_score: tuple[float, float] = (-math.inf, -math.inf)
        self._start = time.perf_counter()

    def _on_training_start(self) -> None:
        # A resumed run (agents.training.resume) carries on the wall-time axis of its evaluations.
        self._start = time.perf_counter() - getattr(self, "wall_offset_s", 0.0)

    def evaluate(self) -> list[GoalEpisode]:
        """The current model's episodes on the held-out seeds (:func:`goal_model_episodes`)."""
        return goal_model_episodes(self.env, self.model, self.seeds)

    def _on_step(self) -> bool:
        if self.eval_freq <= 0 or self.n_calls % self.eval_freq:
            return True
        wall = time.perf_counter() - self._start
        episodes = self.evaluate()
        figures = summarize(episodes)
        self.evaluations_timesteps.append(self.num_timesteps)
        self.evaluations_results.append([float(e.episode_return or 0.0) for e in episodes])
        self.evaluations_length.append([e.steps for e in episodes])
        self.evaluations_successes.append([e.success for e in episodes])
        self.evaluations_collisions.append([e.collision for e in episodes])
        self.evaluations_times_to_dock.append([_time_or_nan(e.time_to_dock_s) for e in episodes])
        self.evaluations_wall_time_s.append(wall)
        save_evaluations(self, self.out / "eval" / "evaluations.npz")
        for key in ("success_rate", "collision_rate", "mean_return"):
            self.logger.record(f"eval/{key}", figures[key])
        if figures["mean_time_to_dock_s"] is not None:
            self.logger.record("eval/mean_time_to_dock_s", figures["mean_time_to_dock_s"])
        self.logger.dump(self.num_timesteps)
        score = (figures["success_rate"], figures["mean_return"])
        if score > self.best_score:
            self.best_score = score
            save_atomic(self.model, self.out / "best_model.zip")
        return True


def make_eval_env(config: TrainConfig, seeds: Sequence[int], log_dir: Path) -> Monitor:
    """One Approach-v0 env of the periodic evaluation: the task's start, the training time limit,
    ``seeds`` in turn, its episodes logged to ``log_dir/eval.monitor.csv``."""
    env = gymnasium.make(ENV_ENTRY, config=config.approach_config(0.0))
    return Monitor(
        HeldOutSeeds(env, seeds),
        str(log_dir / "eval"),
        info_keywords=("is_success", "collision", "time_to_dock_s"),
    )


def make_goal_eval_env(config: TrainConfig):
    """The ApproachGoal-v0 env of the goal task's periodic and final evaluations: the task's
    start, the training time limit."""
    from rescue_env.envs.approach_goal import ApproachGoalEnv

    return ApproachGoalEnv(config=config.goal_config(0.0))


class StopAtWallTime(BaseCallback):
    """Ends the learning loop once ``limit_s`` wall seconds have passed since it began.

    Training then finishes as after its last step (final model, final evaluation, training.json),
    so a run can be given a time budget instead of a step count.
    """

    def __init__(self, limit_s: float, clock: Any = time.perf_counter) -> None:
        super().__init__(verbose=0)
        self.limit_s = float(limit_s)
        self._clock = clock
        self._start: float | None = None

    def _on_training_start(self) -> None:
        self._start = self._clock()

    def _on_step(self) -> bool:
        if self._start is None:
            self._start = self._clock()
        return self._clock() - self._start < self.limit_s


def training_callbacks(config: TrainConfig, out: Path) -> tuple[list[BaseCallback], Any]:
    """The checkpoint, periodic evaluation and wall-time callbacks ``config`` asks for (writing under
    ``out``), and the evaluation's env (None without evaluations), which the caller closes: a
    VecNormalize over one Approach-v0 env, or one ApproachGoal-v0 env."""
    callbacks: list[BaseCallback] = []
    if config.max_wall_minutes is not None:
        callbacks.append(StopAtWallTime(60.0 * config.max_wall_minutes))
    if config.checkpoint_freq > 0:
        callbacks.append(
            AtomicCheckpointCallback(
                save_freq=max(config.checkpoint_freq // config.n_envs, 1),
                save_path=str(out / "checkpoints"),
                name_prefix="model",
                save_vecnormalize=True,
            )
        )
    eval_env = None
    if config.eval_freq > 0 and config.task == Task.GOAL:
        eval_env = make_goal_eval_env(config)
        callbacks.append(
            GoalEvalCallback(eval_env, config.eval_seeds(), max(config.eval_freq // config.n_envs, 1), out)
        )
    elif config.eval_freq > 0:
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
                callback_on_new_best=SaveBest(out),
                n_eval_episodes=config.eval_episodes,
                eval_freq=max(config.eval_freq // config.n_envs, 1),
                log_path=str(out / "eval"),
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
    if hasattr(callback, "evaluations_wall_time_s"):
        callback.evaluations_collisions.append([r.collision for r in results])
        callback.evaluations_times_to_dock.append([_time_or_nan(r.time_to_dock_s) for r in results])
        callback.evaluations_wall_time_s.append(0.0)  # before learning started
    callback.best_mean_reward = float(np.mean(returns))
    save_evaluations(callback, out / "eval" / "evaluations.npz")
    for name in ("model.zip", "model_vecnormalize.pkl"):
        with atomic_path(out / f"best_{name}") as tmp:
            shutil.copyfile(out / f"bc_{name}", tmp)


__all__ = [
    "GoalEvalCallback",
    "HeldOutEvalCallback",
    "HeldOutSeeds",
    "AtomicCheckpointCallback",
    "SaveBest",
    "clone_as_first_evaluation",
    "goal_model_episodes",
    "make_eval_env",
    "make_goal_eval_env",
    "load_evaluations",
    "save_atomic",
    "save_evaluations",
    "training_callbacks",
]
