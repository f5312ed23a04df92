"""Train approach policies with Stable-Baselines3 and evaluate them against the scripted rescuer.

``rover-rescue train`` (:func:`cli_train`, :func:`train`) runs PPO or SAC on
``RoverRescue/Approach-v0`` in ``--n-envs`` ``SubprocVecEnv`` workers with a
progress bar, observation and reward normalisation (``VecNormalize``), a
periodic evaluation on held-out seeds that keeps the best model, checkpoints,
TensorBoard logs when tensorboard is importable, and a learning-curve PNG.
Everything lands in ``--out``:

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

Training curriculum (documented, not hidden): training episodes start the
rescuer 1 m behind the victim with probability
:data:`TRAIN_NEAR_START_PROBABILITY` (the ``near_start_probability`` of
:class:`rescue_env.envs.approach.ApproachConfig`), so early training sees latches,
and they are cut at :data:`TRAIN_MAX_STEPS` (60 s) instead of the task's 120 s,
so early aimless episodes cost less; every evaluation (during training and
``rover-rescue evaluate``) starts as the task does (probability 0). The
periodic evaluation keeps the 60 s cut (it only ranks models);
``rover-rescue evaluate`` uses the task's limit.

Seeds: training workers are seeded ``seed + rank``; the periodic evaluation
replays the same :data:`TRAIN_EVAL_SEED_BASE` + k seeds every time, and
``rover-rescue evaluate`` defaults to seeds 1000..1049, used by neither.

Behaviour-cloning warm start (``--bc-episodes N``, PPO only; :mod:`agents.training.imitation`):
before PPO, the scripted rescuer drives ``N`` episodes on seeds
:data:`agents.training.imitation.BC_SEED_BASE` + k (disjoint from all of the above) in
``--n-envs`` processes, with the task's start (probability 0 of a near start)
and a ``bc_max_steps`` limit; the VecNormalize statistics start from those
observations and returns, the actor is fitted to the scripted actions and the
value net to the demonstrations' normalised returns, the exploration noise is
set to ``bc_action_std``, and the cloned model (``bc_model.zip`` with its
statistics) is evaluated on the periodic evaluation's ``--eval-episodes``
held-out seeds with its limit. That evaluation is the periodic evaluation's
entry at step 0 (in ``evaluations.npz`` and the learning curve) and the clone
the first best model, which a fine-tuned model replaces only by a higher mean
return. PPO then fine-tunes it for ``--timesteps`` with
``finetune_learning_rate`` and ``finetune_clip_range`` in place of
``learning_rate`` and ``clip_range``.
``training.json`` records the phase under ``"bc"`` and ``total_wall_time_s``
(demonstrations, cloning, its evaluation and PPO).

``rover-rescue evaluate`` (:func:`cli_evaluate`, :func:`evaluate`) runs a policy
(``learned``, ``scripted`` or a path) on ``--episodes`` seeds from ``--seed``
and reports ``success_rate`` (latched), ``mean_time_to_dock_s`` (SOS reception
to latch, successes only), ``collision_rate``, and the scripted rescuer's
``scripted_success_rate`` (and time and collisions) on the same seeds.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import multiprocessing
import sys
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rescue_env import APPROACH_ENV_ID

#: Chance that a training episode starts the rescuer 1 m behind the victim (curriculum).
TRAIN_NEAR_START_PROBABILITY = 0.5
#: Time limit (control steps) of training episodes and of the periodic evaluation.
TRAIN_MAX_STEPS = 600
#: First seed of the held-out episodes the periodic evaluation replays.
TRAIN_EVAL_SEED_BASE = 500_000
#: Default first seed of ``rover-rescue evaluate`` (matches agents.app.cli's default).
EVALUATE_SEED = 1000
#: Gymnasium id with its module, so spawned workers import (and register) rescue_env themselves.
ENV_ENTRY = f"rescue_env:{APPROACH_ENV_ID}"


@dataclass(frozen=True)
class TrainConfig:
    """One training run (``rover-rescue train`` arguments plus the algorithm's settings).

    Attributes:
        algo: ``ppo`` or ``sac``.
        timesteps: environment steps in total (over all workers).
        n_envs: parallel workers (``SubprocVecEnv`` when > 1).
        seed: seeds the workers (``seed + rank``) and the network initialisation.
        out: output folder.
        eval_freq: environment steps between periodic evaluations (0 = none).
        eval_episodes: held-out episodes per evaluation.
        checkpoint_freq: environment steps between checkpoints (0 = none).
        near_start_probability: training curriculum (see the module docstring).
        net_arch: hidden layer sizes of the policy and value (or critic) networks.
        learning_rate, gamma: shared by both algorithms.
        n_steps, batch_size, n_epochs, gae_lambda, ent_coef, clip_range: PPO.
        use_sde, sde_sample_freq, log_std_init: PPO's exploration. Generalised
            state-dependent exploration (gSDE) holds one noise draw for
            ``sde_sample_freq`` steps (0.4 s), so the rover explores by driving
            somewhere: white noise on throttle at 10 Hz averages out and barely moves it.
        buffer_size, learning_starts: SAC.
        max_steps: time limit of training episodes (see the module docstring).
        env_overrides: further :class:`rescue_env.envs.approach.ApproachConfig` fields.
        progress_bar: show SB3's progress bar (needs tqdm and rich).
        bc_episodes: scripted demonstration episodes of the behaviour-cloning warm start
            (0 = none, plain PPO; see the module docstring).
        bc_max_steps: time limit (control steps) of the demonstration episodes; the task's
            120 s by default, since the scripted rescuer needs up to ~80 s for a sand trap.
        bc_noise: standard deviation of the noise added to the executed scripted throttle and
            steering during demonstrations (labels stay clean; 0 = none), or a tuple of levels
            for consecutive equal blocks of the episodes (:func:`agents.training.imitation.noise_schedule`).
        bc_failure_weight: sample weight of demonstrations that did not latch (0 = keep only
            successful episodes).
        bc_epochs, bc_batch_size, bc_learning_rate: the cloning's Adam passes over the data.
        bc_action_std: exploration noise (per action component, on average) PPO starts from
            after cloning. Measured (``out/train_bc_try1``): with 0.1 and a fine-tuning rate of
            1e-4 a 60-episode clone that docked in 6 of 10 held-out episodes docked in 1 of 10
            after 20k PPO steps; its noisy training episodes mostly failed.
        finetune_learning_rate, finetune_clip_range: PPO's learning rate and clip range after
            cloning (they replace ``learning_rate`` and ``clip_range`` when ``bc_episodes`` > 0),
            smaller than from scratch so the first updates, on noisy advantages, move the cloned
            actor little.
    """

    algo: str = "ppo"
    timesteps: int = 200_000
    n_envs: int = 2
    seed: int = 0
    out: str = "out/train"
    eval_freq: int = 10_000
    eval_episodes: int = 10
    checkpoint_freq: int = 50_000
    near_start_probability: float = TRAIN_NEAR_START_PROBABILITY
    max_steps: int = TRAIN_MAX_STEPS
    net_arch: tuple[int, ...] = (64, 64)
    learning_rate: float = 3e-4
    gamma: float = 0.99
    n_steps: int = 512
    batch_size: int = 128
    n_epochs: int = 10
    gae_lambda: float = 0.95
    ent_coef: float = 0.0
    clip_range: float = 0.2
    use_sde: bool = True
    sde_sample_freq: int = 4
    log_std_init: float = -1.0
    buffer_size: int = 200_000
    learning_starts: int = 1_000
    env_overrides: dict = field(default_factory=dict)
    progress_bar: bool = True
    bc_episodes: int = 0
    bc_max_steps: int = 1200
    bc_noise: float | tuple[float, ...] = 0.0
    bc_failure_weight: float = 0.0
    bc_epochs: int = 30
    bc_batch_size: int = 256
    bc_learning_rate: float = 1e-3
    bc_action_std: float = 0.05
    finetune_learning_rate: float = 3e-5
    finetune_clip_range: float = 0.1

    def __post_init__(self) -> None:
        owner = "TrainConfig"
        if self.algo not in ("ppo", "sac"):
            raise ValueError(f"{owner}.algo must be 'ppo' or 'sac', got {self.algo!r}")
        for name in (
            "timesteps",
            "n_envs",
            "eval_episodes",
            "n_steps",
            "batch_size",
            "n_epochs",
            "max_steps",
            "bc_max_steps",
            "bc_epochs",
            "bc_batch_size",
        ):
            _int_at_least(owner, name, getattr(self, name), 1)
        for name in (
            "seed",
            "eval_freq",
            "checkpoint_freq",
            "buffer_size",
            "learning_starts",
            "bc_episodes",
        ):
            _int_at_least(owner, name, getattr(self, name), 0)
        _int_at_least(owner, "sde_sample_freq", self.sde_sample_freq, -1)
        if not math.isfinite(self.log_std_init):
            raise ValueError(f"{owner}.log_std_init must be finite, got {self.log_std_init!r}")
        for name in (
            "learning_rate",
            "clip_range",
            "bc_learning_rate",
            "bc_action_std",
            "finetune_learning_rate",
            "finetune_clip_range",
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"{owner}.{name} must be a number, got {value!r}")
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{owner}.{name} must be positive and finite, got {value!r}")
        for name in ("gamma", "gae_lambda"):
            value = getattr(self, name)
            if not 0.0 < value <= 1.0:
                raise ValueError(f"{owner}.{name} must be in (0, 1], got {value!r}")
        from agents.training.imitation import noise_schedule

        try:
            noise_schedule(self.bc_noise, 1)
        except (TypeError, ValueError) as error:
            raise ValueError(
                f"{owner}.bc_noise must be a level >= 0 or a non-empty tuple of them, got "
                f"{self.bc_noise!r} ({error})"
            ) from None
        if isinstance(self.bc_failure_weight, bool) or not (
            isinstance(self.bc_failure_weight, (int, float)) and 0.0 <= self.bc_failure_weight <= 1.0
        ):
            raise ValueError(f"{owner}.bc_failure_weight must be in [0, 1], got {self.bc_failure_weight!r}")
        if self.bc_episodes > 0 and self.algo != "ppo":
            raise ValueError(
                f"{owner}.bc_episodes needs algo 'ppo' (the warm start clones a PPO actor), "
                f"got bc_episodes={self.bc_episodes!r} with algo {self.algo!r}"
            )
        if not (math.isfinite(self.ent_coef) and self.ent_coef >= 0):
            raise ValueError(f"{owner}.ent_coef must be >= 0 and finite, got {self.ent_coef!r}")
        if not 0.0 <= self.near_start_probability <= 1.0:
            raise ValueError(
                f"{owner}.near_start_probability must be in [0, 1], got {self.near_start_probability!r}"
            )
        if not self.net_arch or any(
            isinstance(n, bool) or not isinstance(n, int) or n < 1 for n in self.net_arch
        ):
            raise ValueError(f"{owner}.net_arch must be positive layer sizes, got {self.net_arch!r}")
        if self.algo == "ppo" and (self.n_steps * self.n_envs) % self.batch_size:
            raise ValueError(
                f"{owner}: n_steps * n_envs ({self.n_steps * self.n_envs}) must be a multiple of "
                f"batch_size ({self.batch_size})"
            )
        # Fail here, not in a worker process, on a bad environment field.
        self.approach_config(0.0)
        if self.bc_episodes > 0:
            from rescue_env.envs.approach import ApproachConfig

            ApproachConfig().with_overrides(**self.demo_overrides())

    def approach_config(self, near_start_probability: float):
        from rescue_env.envs.approach import ApproachConfig

        fields = {"max_steps": self.max_steps, **self.env_overrides}
        return ApproachConfig().with_overrides(**{**fields, "near_start_probability": near_start_probability})

    def demo_overrides(self) -> dict:
        """ApproachConfig fields of the demonstration episodes: the task's start, ``bc_max_steps``."""
        return {**self.env_overrides, "max_steps": self.bc_max_steps, "near_start_probability": 0.0}

    def eval_overrides(self) -> dict:
        """ApproachConfig fields of the periodic evaluation (and of the cloned model's evaluation)."""
        return {"max_steps": self.max_steps, **self.env_overrides, "near_start_probability": 0.0}


def _int_at_least(owner: str, name: str, value: object, low: int) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise ValueError(f"{owner}.{name} must be an int >= {low}, got {value!r}")


# -- held-out evaluation during training ----------------------------------------------------------


def _held_out_wrapper():
    import gymnasium

    class HeldOutSeeds(gymnasium.Wrapper):
        """Every reset takes the next seed of a fixed list; :meth:`restart` goes back to the first,
        so each periodic evaluation replays exactly the same episodes."""

        def __init__(self, env, seeds: Sequence[int]) -> None:
            super().__init__(env)
            self.seeds = tuple(int(s) for s in seeds)
            self._next = 0

        def restart(self) -> None:
            self._next = 0

        def reset(self, *, seed=None, options=None):
            chosen = self.seeds[self._next % len(self.seeds)]
            self._next += 1
            return self.env.reset(seed=chosen, options=options)

    return HeldOutSeeds


def _make_eval_env(config: TrainConfig, seeds: Sequence[int], log_dir: Path):
    import gymnasium
    from stable_baselines3.common.monitor import Monitor

    wrapper = _held_out_wrapper()
    env = gymnasium.make(ENV_ENTRY, config=config.approach_config(0.0))
    return Monitor(wrapper(env, seeds), str(log_dir / "eval"), info_keywords=("is_success",))


def _callbacks(config: TrainConfig, train_env, out: Path):
    from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback, EvalCallback
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    callbacks = []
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

        class SaveBestStatistics(BaseCallback):
            """Saves the VecNormalize statistics beside each new best model (EvalCallback does not)."""

            def _on_step(self) -> bool:
                vec_normalize = self.model.get_vec_normalize_env()
                if vec_normalize is not None:
                    vec_normalize.save(str(out / "best_model_vecnormalize.pkl"))
                return True

        class HeldOutEvalCallback(EvalCallback):
            def _on_step(self) -> bool:
                if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
                    self.eval_env.env_method("restart")
                return super()._on_step()

        seeds = [TRAIN_EVAL_SEED_BASE + k for k in range(config.eval_episodes)]
        eval_env = VecNormalize(
            DummyVecEnv([lambda: _make_eval_env(config, seeds, out / "monitor")]),
            training=False,
            norm_reward=False,
            gamma=config.gamma,
        )
        callbacks.append(
            HeldOutEvalCallback(
                eval_env,
                callback_on_new_best=SaveBestStatistics(),
                n_eval_episodes=config.eval_episodes,
                eval_freq=max(config.eval_freq // config.n_envs, 1),
                log_path=str(out / "eval"),
                best_model_save_path=str(out),
                deterministic=True,
                verbose=0,
            )
        )
    return callbacks, eval_env


# -- training ---------------------------------------------------------------------------------------


def train(config: TrainConfig) -> dict:
    """Run one training (see the module docstring); returns the summary also written to training.json."""
    import gymnasium
    import stable_baselines3
    import torch
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

    out = Path(config.out)
    (out / "monitor").mkdir(parents=True, exist_ok=True)
    # One thread per process: the workers already use the cores, and tiny MLPs gain nothing from more.
    torch.set_num_threads(1)
    total_start = time.perf_counter()
    demos, demo_wall = None, 0.0
    if config.bc_episodes > 0:
        from agents.training.imitation import BC_SEED_BASE, collect_demonstrations, noise_schedule

        demo_start = time.perf_counter()
        demos = collect_demonstrations(
            [BC_SEED_BASE + k for k in range(config.bc_episodes)],
            workers=config.n_envs,
            env_overrides=config.demo_overrides(),
            noise=noise_schedule(config.bc_noise, config.bc_episodes),
        )
        demo_wall = time.perf_counter() - demo_start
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
    train_env = VecNormalize(train_env, norm_obs=True, norm_reward=True, clip_obs=10.0, gamma=config.gamma)
    tensorboard = str(out / "tb") if importlib.util.find_spec("tensorboard") is not None else None
    policy_kwargs = {"net_arch": list(config.net_arch)}
    if config.algo == "ppo":
        policy_kwargs["net_arch"] = {"pi": list(config.net_arch), "vf": list(config.net_arch)}
        policy_kwargs["log_std_init"] = config.log_std_init
        warm = config.bc_episodes > 0
        model = PPO(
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
    else:
        model = SAC(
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
    bc_summary = None
    if demos is not None:
        try:
            bc_summary, bc_results = _warm_start(config, model, train_env, demos, out)
        except BaseException:
            train_env.close()
            raise
        bc_summary["demonstrations_wall_time_s"] = round(demo_wall, 1)
    callbacks, eval_env = _callbacks(config, train_env, out)
    if demos is not None:
        for callback in callbacks:
            if hasattr(callback, "evaluations_results"):
                _clone_as_first_evaluation(callback, bc_results, out)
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
    best = _best_evaluation(out / "eval" / "evaluations.npz")
    summary = {
        "algo": config.algo,
        "env_id": APPROACH_ENV_ID,
        "timesteps": int(model.num_timesteps),
        "n_envs": config.n_envs,
        "seed": config.seed,
        "wall_time_s": round(wall, 1),
        "total_wall_time_s": round(time.perf_counter() - total_start, 1),
        "env_steps_per_s": round(model.num_timesteps / wall, 1),
        "cpu_time_s": round(cpu, 1),
        "cpu_count": multiprocessing.cpu_count(),
        "best_evaluation": best,
        "eval_seeds": [TRAIN_EVAL_SEED_BASE, TRAIN_EVAL_SEED_BASE + config.eval_episodes - 1],
        "config": _jsonable(asdict(config)),
        "bc": bc_summary,
        "tensorboard": tensorboard is not None,
        "versions": {
            "stable_baselines3": stable_baselines3.__version__,
            "torch": torch.__version__,
            "gymnasium": gymnasium.__version__,
            "numpy": np.__version__,
        },
        "command": _command(config),
    }
    plot_learning_curve(out, out / "learning_curve.png")
    summary["total_wall_time_s"] = round(time.perf_counter() - total_start, 1)
    (out / "training.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def _warm_start(config: TrainConfig, model, train_env, demos, out: Path) -> tuple[dict, list]:
    """Statistics from the demonstrations, behaviour cloning, the cloned model saved and evaluated
    on the periodic evaluation's seeds; returns the ``"bc"`` summary and the evaluation episodes."""
    from agents.training.imitation import BC_SEED_BASE, behaviour_clone, init_normalization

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
    eval_start = time.perf_counter()
    seeds = [TRAIN_EVAL_SEED_BASE + k for k in range(config.eval_episodes)]
    results = run_episodes(str(out / "bc_model.zip"), seeds, config.n_envs, config.eval_overrides())
    figures = summarize(results)
    summary["held_out"] = {
        "seeds": [seeds[0], seeds[-1]],
        "max_steps": config.max_steps,
        "success_rate": figures["success_rate"],
        "collision_rate": figures["collision_rate"],
        "mean_time_to_dock_s": figures["mean_time_to_dock_s"],
        "mean_return": round(figures["mean_return"], 3),
        "wall_time_s": round(time.perf_counter() - eval_start, 1),
    }
    return summary, results


def _clone_as_first_evaluation(callback, results: Sequence[EpisodeResult], out: Path) -> None:
    """The cloned model's held-out episodes as the periodic evaluation's entry at step 0 (same seeds,
    limit, deterministic policy and statistics as ``EvalCallback``'s), and the clone as the best
    model until a fine-tuned one returns more."""
    import shutil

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
    command = (
        f"rover-rescue train --algo {config.algo} --timesteps {config.timesteps} --n-envs {config.n_envs} "
        f"--seed {config.seed} --out {config.out} --eval-freq {config.eval_freq} "
        f"--eval-episodes {config.eval_episodes}"
    )
    if config.bc_episodes > 0:
        command += f" --bc-episodes {config.bc_episodes} --bc-noise {format_noise(config.bc_noise)}"
    return command


def format_noise(noise: float | tuple[float, ...]) -> str:
    """``bc_noise`` as ``--bc-noise`` takes it: ``0.2`` or ``0.2,0.3``."""
    levels = noise if isinstance(noise, tuple) else (noise,)
    return ",".join(f"{v:g}" for v in levels)


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    return repr(value)


def _best_evaluation(path: Path) -> dict | None:
    if not path.is_file():
        return None
    data = np.load(path)
    means = data["results"].mean(axis=1)
    k = int(np.argmax(means))
    best = {"timesteps": int(data["timesteps"][k]), "mean_return": float(means[k])}
    if "successes" in data and data["successes"].size:
        best["success_rate"] = float(data["successes"][k].mean())
    return best


def plot_learning_curve(run_dir: str | Path, png: str | Path) -> Path:
    """Training return and success rate (Monitor logs) and evaluation success (evaluations.npz) vs steps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run_dir, png = Path(run_dir), Path(png)
    episodes = _monitor_episodes(run_dir / "monitor")
    fig, (ax_r, ax_s) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    if len(episodes):
        steps, returns, success = episodes[:, 0], episodes[:, 1], episodes[:, 2]
        window = max(1, min(50, len(returns) // 10))
        kernel = np.ones(window) / window
        ax_r.plot(steps, returns, ".", alpha=0.2, color="tab:blue", markersize=3)
        if len(returns) >= window:
            ax_r.plot(
                steps[window - 1 :],
                np.convolve(returns, kernel, "valid"),
                color="tab:blue",
                label=f"training (mean of {window})",
            )
            ax_s.plot(
                steps[window - 1 :],
                np.convolve(success, kernel, "valid"),
                color="tab:blue",
                label="training episodes (curriculum)",
            )
    evaluations = run_dir / "eval" / "evaluations.npz"
    if evaluations.is_file():
        data = np.load(evaluations)
        ax_r.plot(
            data["timesteps"],
            data["results"].mean(axis=1),
            "o-",
            color="tab:orange",
            label="held-out evaluation",
        )
        if "successes" in data and data["successes"].size:
            ax_s.plot(
                data["timesteps"],
                data["successes"].mean(axis=1),
                "o-",
                color="tab:orange",
                label="held-out evaluation",
            )
    ax_r.set_ylabel("episode return")
    ax_s.set_ylabel("docking success rate")
    ax_s.set_xlabel("environment steps")
    ax_s.set_ylim(-0.05, 1.05)
    for ax in (ax_r, ax_s):
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="lower right")
    ax_r.set_title(f"{APPROACH_ENV_ID} learning curve")
    fig.tight_layout()
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=100)
    plt.close(fig)
    return png


def _monitor_episodes(folder: Path) -> np.ndarray:
    """(steps at episode end, return, success) of every training episode, in wall-clock order."""
    rows = []
    for path in sorted(folder.glob("*.monitor.csv")):
        if path.name.startswith("eval"):
            continue
        lines = path.read_text().splitlines()[1:]  # the first line is a JSON header
        if not lines:
            continue
        header = lines[0].split(",")
        for line in lines[1:]:
            values = dict(zip(header, line.split(","), strict=False))
            success = values.get("is_success", "False") in ("True", "1", "1.0")
            rows.append((float(values["t"]), float(values["l"]), float(values["r"]), float(success)))
    if not rows:
        return np.zeros((0, 3))
    rows.sort()
    arr = np.array(rows)
    return np.stack([np.cumsum(arr[:, 1]), arr[:, 2], arr[:, 3]], axis=1)


def cli_train(args: argparse.Namespace) -> int:
    config = TrainConfig(
        algo=args.algo,
        timesteps=args.timesteps,
        n_envs=args.n_envs,
        seed=args.seed,
        out=args.out,
        eval_freq=args.eval_freq,
        eval_episodes=args.eval_episodes,
        bc_episodes=getattr(args, "bc_episodes", 0),
        bc_noise=getattr(args, "bc_noise", TrainConfig.bc_noise),
    )
    summary = train(config)
    best = summary["best_evaluation"] or {}
    print(
        f"trained {summary['algo']} for {summary['timesteps']} steps in {summary['wall_time_s']:.0f} s "
        f"({summary['env_steps_per_s']:.0f} steps/s); best held-out success "
        f"{best.get('success_rate', float('nan')):.2f}; outputs in {config.out}"
    )
    held_out = (summary["bc"] or {}).get("held_out")
    if held_out is not None:
        print(
            f"behaviour cloning from {summary['bc']['kept_episodes']} scripted episodes "
            f"({summary['bc']['samples']} samples): held-out success {held_out['success_rate']:.2f} "
            f"before fine-tuning; {summary['total_wall_time_s']:.0f} s in total"
        )
    return 0


# -- evaluation -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class EpisodeResult:
    """One approach episode."""

    seed: int
    success: bool
    collision: bool
    flipped: bool
    time_to_dock_s: float | None
    steps: int
    episode_return: float
    hazard: str
    terrain: str
    start_distance_m: float
    final_claw_distance_m: float


class ScriptedRescuer:
    """The scripted team's rescuer as an approach policy: the baseline every learned one is judged by.

    At each episode start it builds :class:`agents.scripted.behaviours.team.ScriptedTeam` for the episode's
    mission env with the env's prior map (what the team gets in Mission-v0) and then maps the
    rescuer's observation to its action: Hybrid A* to a pre-dock pose, pure pursuit, a slow
    straight reverse into the capture region, latch (:mod:`agents.scripted.behaviours.rescuer`).
    """

    def __init__(self) -> None:
        self._team = None
        self._agent: str | None = None

    def reset(self, env) -> None:
        """``env``: the :class:`rescue_env.envs.approach.ApproachEnv` just reset."""
        from agents.scripted.behaviours.team import ScriptedTeam

        mission = env.mission_env
        self._agent = env.rescuer
        self._team = ScriptedTeam.for_env(mission)
        self._team.reset(mission.known_map())

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        if self._team is None:
            raise RuntimeError("ScriptedRescuer needs reset(env) at the start of each episode")
        return self._team.act({self._agent: observation})[self._agent]


def make_policy(spec: str) -> Any:
    """``learned``, ``scripted`` or a model path -> an object with ``reset(env)`` and ``__call__(obs)``."""
    if spec == "scripted":
        return ScriptedRescuer()
    from agents.learned import LearnedRescuer

    return LearnedRescuer.load(spec)


def run_episode(env, policy, seed: int) -> EpisodeResult:
    """Run one seeded approach episode with ``policy`` (``reset(env)`` then obs -> action)."""
    obs, info = env.reset(seed=int(seed))
    policy.reset(env.unwrapped)
    total, steps = 0.0, 0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        total += reward
        steps += 1
        if terminated or truncated:
            break
    return EpisodeResult(
        seed=int(seed),
        success=bool(info["is_success"]),
        collision=bool(info["collision"]),
        flipped=bool(info["flipped"]),
        time_to_dock_s=info["time_to_dock_s"],
        steps=steps,
        episode_return=float(total),
        hazard=info["hazard"],
        terrain=info["terrain"],
        start_distance_m=float(info["start_distance_m"]),
        final_claw_distance_m=float(info["claw_distance_m"]),
    )


def _run_chunk(seeds: Sequence[int], spec: str, env_overrides: dict) -> list[EpisodeResult]:
    import torch

    from rescue_env.envs.approach import ApproachConfig, ApproachEnv

    torch.set_num_threads(1)
    env = ApproachEnv(config=ApproachConfig(**env_overrides))
    policy = make_policy(spec)
    try:
        return [run_episode(env, policy, s) for s in seeds]
    finally:
        env.close()


def run_episodes(
    spec: str, seeds: Sequence[int], workers: int = 1, env_overrides: dict | None = None
) -> list[EpisodeResult]:
    """Run ``spec``'s policy on every seed, split over ``workers`` processes; results in seed order."""
    _int_at_least("run_episodes", "workers", workers, 1)
    return map_seeds(_run_chunk, [int(s) for s in seeds], workers, spec, dict(env_overrides or {}))


def map_seeds(chunk_fn, seeds: list[int], workers: int, *args: Any) -> list:
    """``chunk_fn(seeds_part, *args)`` over ``workers`` forkserver processes; results in seed order.

    Each result must carry its ``seed``. Seeded episodes give the same results in any split, so the
    number of workers changes only the wall time.
    """
    if workers == 1 or len(seeds) < 2:
        return chunk_fn(seeds, *args)
    chunks = [seeds[k::workers] for k in range(workers) if seeds[k::workers]]
    context = multiprocessing.get_context("forkserver")
    with ProcessPoolExecutor(max_workers=len(chunks), mp_context=context) as pool:
        parts = list(pool.map(chunk_fn, chunks, *[[a] * len(chunks) for a in args]))
    by_seed = {r.seed: r for part in parts for r in part}
    return [by_seed[s] for s in seeds]


def summarize(results: Sequence[EpisodeResult]) -> dict:
    """success_rate, mean_time_to_dock_s (successes; None without any), collision_rate, flip_rate."""
    n = len(results)
    if n == 0:
        raise ValueError("summarize needs at least one episode result")
    times = [r.time_to_dock_s for r in results if r.success]
    return {
        "episodes": n,
        "success_rate": sum(r.success for r in results) / n,
        "mean_time_to_dock_s": float(np.mean(times)) if times else None,
        "median_time_to_dock_s": float(np.median(times)) if times else None,
        "collision_rate": sum(r.collision for r in results) / n,
        "flip_rate": sum(r.flipped for r in results) / n,
        "mean_return": float(np.mean([r.episode_return for r in results])),
    }


def evaluate(
    policy: str = "learned",
    episodes: int = 50,
    seed: int = EVALUATE_SEED,
    workers: int = 1,
    env_overrides: dict | None = None,
    with_scripted: bool = True,
) -> dict:
    """Evaluate ``policy`` on seeds ``seed .. seed + episodes - 1`` and the scripted rescuer on the same.

    Returns the policy's :func:`summarize` figures plus ``scripted_success_rate``,
    ``scripted_mean_time_to_dock_s`` and ``scripted_collision_rate`` (when ``with_scripted``),
    and per-episode rows under ``"per_episode"``.
    """
    _int_at_least("evaluate", "episodes", episodes, 1)
    _int_at_least("evaluate", "seed", seed, 0)
    if not isinstance(policy, (str, Path)):
        raise ValueError(f"policy must be 'learned', 'scripted' or a path, got {policy!r}")
    policy = str(policy)
    if policy not in ("learned", "scripted"):
        from agents.learned import resolve_policy_path

        policy = str(resolve_policy_path(policy))  # fail before starting workers
    seeds = list(range(seed, seed + episodes))
    start = time.perf_counter()
    results = run_episodes(policy, seeds, workers, env_overrides)
    report = {"policy": policy, "seed": seed, **summarize(results)}
    rows = {"policy": [asdict(r) for r in results]}
    if with_scripted:
        scripted = (
            results if policy == "scripted" else run_episodes("scripted", seeds, workers, env_overrides)
        )
        s = summarize(scripted)
        report.update(
            scripted_success_rate=s["success_rate"],
            scripted_mean_time_to_dock_s=s["mean_time_to_dock_s"],
            scripted_collision_rate=s["collision_rate"],
        )
        rows["scripted"] = [asdict(r) for r in scripted]
    report["wall_time_s"] = round(time.perf_counter() - start, 1)
    report["per_episode"] = rows
    return report


def _format(report: dict) -> str:
    def fmt(value: float | None, unit: str = "") -> str:
        return "n/a" if value is None else f"{value:.2f}{unit}"

    lines = [
        f"policy {report['policy']} on {report['episodes']} seeds from {report['seed']}:",
        f"  success_rate          {report['success_rate']:.2f}",
        f"  mean_time_to_dock_s   {fmt(report['mean_time_to_dock_s'], ' s')}",
        f"  collision_rate        {report['collision_rate']:.2f}",
    ]
    if "scripted_success_rate" in report:
        lines += [
            "scripted rescuer on the same seeds:",
            f"  scripted_success_rate {report['scripted_success_rate']:.2f}",
            f"  mean_time_to_dock_s   {fmt(report['scripted_mean_time_to_dock_s'], ' s')}",
            f"  collision_rate        {report['scripted_collision_rate']:.2f}",
        ]
    return "\n".join(lines)


def cli_evaluate(args: argparse.Namespace) -> int:
    report = evaluate(
        policy=args.policy, episodes=args.episodes, seed=args.seed, workers=getattr(args, "workers", 1)
    )
    if args.json:
        sys.stdout.write(json.dumps({k: v for k, v in report.items() if k != "per_episode"}) + "\n")
    else:
        print(_format(report))
    return 0


__all__: list[str] = [
    "EpisodeResult",
    "ScriptedRescuer",
    "TrainConfig",
    "cli_evaluate",
    "cli_train",
    "evaluate",
    "make_policy",
    "plot_learning_curve",
    "run_episode",
    "run_episodes",
    "summarize",
    "train",
]
