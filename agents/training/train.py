"""Train approach policies with Stable-Baselines3: one ``rover-rescue train`` run.

:func:`train` runs PPO or SAC on ``RoverRescue/Approach-v0`` in ``n_envs``
``SubprocVecEnv`` workers with a progress bar, observation and reward
normalisation (``VecNormalize``), a periodic evaluation on held-out seeds that
keeps the best model (:mod:`agents.training.callbacks`), checkpoints,
TensorBoard logs when tensorboard is importable, and a learning-curve PNG
(:mod:`agents.training.plots`). Curriculum and seeds:
:mod:`agents.training.config`. Everything lands in ``out``:

=====================================  ==============================================
``best_model.zip``                     the best model of the periodic evaluations
``best_model_vecnormalize.pkl``        its VecNormalize statistics
``final_model.zip`` / ``..._vecnormalize.pkl``  the model at the end of training
``checkpoints/``                       ``model_<steps>_steps.zip`` + statistics
``monitor/``                           per-worker episode logs (SB3 Monitor CSV)
``eval/evaluations.npz``               the periodic evaluations (returns, successes)
``learning_curve.png``                 training return and success, evaluation success
``training.json``                      settings, wall time, best evaluation, versions
``tb/``                                TensorBoard logs (only with tensorboard)
=====================================  ==============================================

Behaviour-cloning warm start (``bc_episodes`` N > 0, PPO only; :mod:`agents.training.imitation`):
before PPO, the scripted rescuer drives ``N`` episodes on seeds
:data:`agents.training.imitation.BC_SEED_BASE` + k (disjoint from all other seeds)
in ``n_envs`` processes, with the task's start (probability 0 of a near start)
and a ``bc_max_steps`` limit; the VecNormalize statistics start from those
observations and returns, the actor is fitted to the scripted actions and the
value net to the demonstrations' normalised returns, the exploration noise is
set to ``bc_action_std``, and the cloned model (``bc_model.zip`` with its
statistics) is evaluated on the periodic evaluation's ``eval_episodes``
held-out seeds with its limit. That evaluation is the periodic evaluation's
entry at step 0 (in ``evaluations.npz`` and the learning curve) and the clone
the first best model, which a fine-tuned model replaces only by a higher mean
return. PPO then fine-tunes it for ``timesteps`` with
``finetune_learning_rate`` and ``finetune_clip_range`` in place of
``learning_rate`` and ``clip_range``.
``training.json`` records the phase under ``"bc"`` and ``total_wall_time_s``
(demonstrations, cloning, its evaluation and PPO).
"""

from __future__ import annotations

import importlib.util
import json
import multiprocessing
import time
from dataclasses import asdict
from enum import Enum
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import stable_baselines3
import torch
from stable_baselines3 import PPO, SAC
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

from agents.training.callbacks import HeldOutEvalCallback, clone_as_first_evaluation, training_callbacks
from agents.training.config import ENV_ENTRY, TRAIN_EVAL_SEED_BASE, Algorithm, TrainConfig, format_noise
from agents.training.evaluation import EpisodeResult, run_episodes, summarize
from agents.training.imitation import (
    BC_SEED_BASE,
    Demonstration,
    behaviour_clone,
    collect_demonstrations,
    init_normalization,
    noise_schedule,
)
from agents.training.plots import plot_learning_curve
from rescue_env import APPROACH_ENV_ID


def train(config: TrainConfig) -> dict:
    """Run one training (see the module docstring); returns the summary also written to training.json."""
    out = Path(config.out)
    (out / "monitor").mkdir(parents=True, exist_ok=True)
    # One thread per process: the workers already use the cores, and tiny MLPs gain nothing from more.
    torch.set_num_threads(1)
    total_start = time.perf_counter()
    demos, demo_wall = _demonstrations(config)
    train_env = _make_train_env(config, out)
    tensorboard = str(out / "tb") if importlib.util.find_spec("tensorboard") is not None else None
    model = _make_model(config, train_env, tensorboard)
    bc_summary = None
    if demos is not None:
        try:
            bc_summary, bc_results = _warm_start(config, model, train_env, demos, out)
        except BaseException:
            train_env.close()
            raise
        bc_summary["demonstrations_wall_time_s"] = round(demo_wall, 1)
    callbacks, eval_env = training_callbacks(config, out)
    if demos is not None:
        for callback in callbacks:
            if isinstance(callback, HeldOutEvalCallback):
                clone_as_first_evaluation(callback, bc_results, out)
    wall, cpu = _learn(config, model, train_env, eval_env, callbacks, out)
    summary = _summary(config, model, wall, cpu, bc_summary, tensorboard is not None, out, total_start)
    plot_learning_curve(out, out / "learning_curve.png")
    summary["total_wall_time_s"] = round(time.perf_counter() - total_start, 1)
    (out / "training.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def _demonstrations(config: TrainConfig) -> tuple[list[Demonstration] | None, float]:
    """The warm start's scripted demonstrations (None without one) and the wall seconds they took."""
    if config.bc_episodes == 0:
        return None, 0.0
    start = time.perf_counter()
    demos = collect_demonstrations(
        [BC_SEED_BASE + k for k in range(config.bc_episodes)],
        workers=config.n_envs,
        env_overrides=config.demo_overrides(),
        noise=noise_schedule(config.bc_noise, config.bc_episodes),
    )
    return demos, time.perf_counter() - start


def _make_train_env(config: TrainConfig, out: Path) -> VecNormalize:
    """The training workers (seeded ``seed + rank``, logged under ``out/monitor``), normalised."""
    vec_cls = SubprocVecEnv if config.n_envs > 1 else DummyVecEnv
    vec_kwargs = {"start_method": "forkserver"} if config.n_envs > 1 else None
    train_env = make_vec_env(
        ENV_ENTRY,
        n_envs=config.n_envs,
        seed=config.seed,
        monitor_dir=str(out / "monitor"),
        env_kwargs={"config": config.approach_config(config.near_start_probability)},
        vec_env_cls=vec_cls,
        vec_env_kwargs=vec_kwargs,
        monitor_kwargs={"info_keywords": ("is_success",)},
    )
    return VecNormalize(train_env, norm_obs=True, norm_reward=True, clip_obs=10.0, gamma=config.gamma)


def _make_model(config: TrainConfig, train_env: VecNormalize, tensorboard: str | None) -> BaseAlgorithm:
    """The untrained PPO or SAC model; after a warm start PPO takes the fine-tuning rate and clip range."""
    policy_kwargs: dict[str, Any] = {"net_arch": list(config.net_arch)}
    if config.algo == Algorithm.PPO:
        policy_kwargs["net_arch"] = {"pi": list(config.net_arch), "vf": list(config.net_arch)}
        policy_kwargs["log_std_init"] = config.log_std_init
        warm = config.bc_episodes > 0
        return PPO(
            "MlpPolicy",
            train_env,
            learning_rate=config.finetune_learning_rate if warm else config.learning_rate,
            n_steps=config.n_steps,
            batch_size=config.batch_size,
            n_epochs=config.n_epochs,
            gamma=config.gamma,
            gae_lambda=config.gae_lambda,
            ent_coef=config.ent_coef,
            clip_range=config.finetune_clip_range if warm else config.clip_range,
            use_sde=config.use_sde,
            sde_sample_freq=config.sde_sample_freq,
            policy_kwargs=policy_kwargs,
            tensorboard_log=tensorboard,
            seed=config.seed,
            device="cpu",
            verbose=0,
        )
    return SAC(
        "MlpPolicy",
        train_env,
        learning_rate=config.learning_rate,
        buffer_size=config.buffer_size,
        learning_starts=config.learning_starts,
        batch_size=config.batch_size,
        gamma=config.gamma,
        policy_kwargs=policy_kwargs,
        tensorboard_log=tensorboard,
        seed=config.seed,
        device="cpu",
        verbose=0,
    )


def _learn(
    config: TrainConfig,
    model: BaseAlgorithm,
    train_env: VecNormalize,
    eval_env: VecNormalize | None,
    callbacks: list,
    out: Path,
) -> tuple[float, float]:
    """SB3's learning loop, then the final model and statistics saved; closes both envs.

    Returns the loop's wall seconds and the CPU seconds of this process and its workers.
    """
    start = time.perf_counter()
    try:
        model.learn(total_timesteps=config.timesteps, callback=callbacks, progress_bar=config.progress_bar)
        wall = time.perf_counter() - start
        # Wall time depends on what else the machine runs; CPU time of this process and its workers
        # (forkserver children, not reaped by us, so psutil rather than RUSAGE_CHILDREN) does not.
        cpu = _cpu_time_s()
        model.save(str(out / "final_model.zip"))
        train_env.save(str(out / "final_model_vecnormalize.pkl"))
    finally:
        train_env.close()
        if eval_env is not None:
            eval_env.close()
    return wall, cpu


def _warm_start(
    config: TrainConfig, model: BaseAlgorithm, train_env: VecNormalize, demos: list[Demonstration], out: Path
) -> tuple[dict, list[EpisodeResult]]:
    """Statistics from the demonstrations, behaviour cloning, the cloned model saved and evaluated
    on the periodic evaluation's seeds; returns the ``"bc"`` summary and the evaluation episodes."""
    init_normalization(train_env, demos, config.bc_failure_weight)
    result = behaviour_clone(
        model,
        train_env,
        demos,
        epochs=config.bc_epochs,
        batch_size=config.bc_batch_size,
        learning_rate=config.bc_learning_rate,
        failure_weight=config.bc_failure_weight,
        action_std=config.bc_action_std,
        seed=config.seed,
    )
    model.save(str(out / "bc_model.zip"))
    train_env.save(str(out / "bc_model_vecnormalize.pkl"))
    summary = {
        "episodes": config.bc_episodes,
        "seeds": [BC_SEED_BASE, BC_SEED_BASE + config.bc_episodes - 1],
        "max_steps": config.bc_max_steps,
        "noise": config.bc_noise,
        "scripted_success_rate": sum(d.success for d in demos) / len(demos),
        "kept_episodes": result.kept_episodes,
        "failure_weight": config.bc_failure_weight,
        "samples": result.samples,
        "demo_steps": sum(d.steps for d in demos),
        "demo_cpu_time_s": round(sum(d.cpu_time_s for d in demos), 1),
        "epochs": result.epochs,
        "action_mse_before": round(result.action_mse_before, 5),
        "action_mse_after": round(result.action_mse_after, 5),
        "value_mse_after": round(result.value_mse_after, 5),
        "log_std": round(result.log_std, 4),
        "fit_wall_time_s": round(result.wall_time_s, 1),
    }
    summary["held_out"], results = _evaluate_clone(config, out / "bc_model.zip")
    return summary, results


def _evaluate_clone(config: TrainConfig, model_path: Path) -> tuple[dict, list[EpisodeResult]]:
    """The cloned model on the periodic evaluation's seeds and limit: its ``"held_out"`` figures
    and episodes."""
    start = time.perf_counter()
    seeds = config.eval_seeds()
    results = run_episodes(str(model_path), seeds, config.n_envs, config.eval_overrides())
    figures = summarize(results)
    held_out = {
        "seeds": [seeds[0], seeds[-1]],
        "max_steps": config.max_steps,
        "success_rate": figures["success_rate"],
        "collision_rate": figures["collision_rate"],
        "mean_time_to_dock_s": figures["mean_time_to_dock_s"],
        "mean_return": round(figures["mean_return"], 3),
        "wall_time_s": round(time.perf_counter() - start, 1),
    }
    return held_out, results


def _summary(
    config: TrainConfig,
    model: BaseAlgorithm,
    wall: float,
    cpu: float,
    bc_summary: dict | None,
    tensorboard: bool,
    out: Path,
    total_start: float,
) -> dict:
    """The run's ``training.json`` content; ``total_start``: ``time.perf_counter()`` at the run's start."""
    return {
        "algo": config.algo.value,
        "env_id": APPROACH_ENV_ID,
        "timesteps": int(model.num_timesteps),
        "n_envs": config.n_envs,
        "seed": config.seed,
        "wall_time_s": round(wall, 1),
        "total_wall_time_s": round(time.perf_counter() - total_start, 1),
        "env_steps_per_s": round(model.num_timesteps / wall, 1),
        "cpu_time_s": round(cpu, 1),
        "cpu_count": multiprocessing.cpu_count(),
        "best_evaluation": _best_evaluation(out / "eval" / "evaluations.npz"),
        "eval_seeds": [TRAIN_EVAL_SEED_BASE, TRAIN_EVAL_SEED_BASE + config.eval_episodes - 1],
        "config": _jsonable(asdict(config)),
        "bc": bc_summary,
        "tensorboard": tensorboard,
        "versions": {
            "stable_baselines3": stable_baselines3.__version__,
            "torch": torch.__version__,
            "gymnasium": gymnasium.__version__,
            "numpy": np.__version__,
        },
        "command": _command(config),
    }


def _cpu_time_s() -> float:
    """User + system CPU seconds of this process and every live descendant (the env workers)."""
    import psutil

    me = psutil.Process()
    total = sum(me.cpu_times()[:2])
    for child in me.children(recursive=True):
        try:
            total += sum(child.cpu_times()[:2])
        except psutil.Error:
            pass
    return float(total)


def _command(config: TrainConfig) -> str:
    """The ``rover-rescue train`` command line that reproduces the run (its command-line settings)."""
    command = (
        f"rover-rescue train --algo {config.algo} --timesteps {config.timesteps} --n-envs {config.n_envs} "
        f"--seed {config.seed} --out {config.out} --eval-freq {config.eval_freq} "
        f"--eval-episodes {config.eval_episodes}"
    )
    if config.bc_episodes > 0:
        command += f" --bc-episodes {config.bc_episodes} --bc-noise {format_noise(config.bc_noise)}"
    return command


def _jsonable(value: Any) -> Any:
    if isinstance(value, Enum):
        return value.value
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    return repr(value)


def _best_evaluation(path: Path) -> dict | None:
    """The periodic evaluation with the highest mean return: its step, mean return and success rate."""
    if not path.is_file():
        return None
    data = np.load(path)
    means = data["results"].mean(axis=1)
    k = int(np.argmax(means))
    best = {"timesteps": int(data["timesteps"][k]), "mean_return": float(means[k])}
    if "successes" in data and data["successes"].size:
        best["success_rate"] = float(data["successes"][k].mean())
    return best


__all__ = ["train"]
