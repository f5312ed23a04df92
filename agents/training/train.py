"""Train rescuer policies with Stable-Baselines3: one ``rover-rescue train`` run.

:func:`train` runs PPO, SAC or TQC (sb3-contrib) in ``n_envs``
``SubprocVecEnv`` workers on the run's task (:class:`agents.training.config.Task`):

* ``goal``: ``RoverRescue/ApproachGoal-v0`` with ``MultiInputPolicy``, from the
  task's reward alone, optionally with hindsight relabelling (``her``,
  SB3's ``HerReplayBuffer``; :mod:`agents.training.models`). No observation or
  reward normalisation: HER recomputes the rewards of relabelled transitions
  with the env's ``compute_reward`` from the stored goals, which must stay the
  raw hook-frame metres, and the observation is already in bounded physical
  units.
* ``approach``: ``RoverRescue/Approach-v0`` with ``MlpPolicy``, observation and
  reward normalisation (``VecNormalize``) and the optional behaviour-cloning
  warm start (below).

Around the learning loop: a progress bar, a periodic evaluation on held-out
seeds that keeps the best model (:mod:`agents.training.callbacks`),
checkpoints, TensorBoard logs when tensorboard is importable, a final
evaluation of the final model on the same held-out seeds (docking success,
collision rate, time to dock), and a learning-curve PNG
(:mod:`agents.training.plots`). Curriculum and seeds:
:mod:`agents.training.config`. Everything lands in ``out``:

=====================================  ==============================================
``best_model.zip``                     the best model of the periodic evaluations
``best_model_vecnormalize.pkl``        its VecNormalize statistics (approach task)
``final_model.zip`` / ``..._vecnormalize.pkl``  the model at the end of training
``checkpoints/``                       ``model_<steps>_steps.zip`` (+ statistics)
``monitor/``                           per-worker episode logs (SB3 Monitor CSV)
``eval/evaluations.npz``               the periodic evaluations (returns, successes,
                                       collisions, times to dock, wall times)
``learning_curve.png``                 return, docking success, collisions and time
                                       to dock against env steps and wall time
``training.json``                      settings, the command, wall time, the best and
                                       the final evaluation, versions; for the goal
                                       task its numbers a policy needs
                                       (``"goal_task"``, :class:`agents.learned.GoalTaskSpec`)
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
import signal
import time
from pathlib import Path

import torch
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv, VecNormalize

from agents.training import resume
from agents.training.callbacks import (
    HeldOutEvalCallback,
    clone_as_first_evaluation,
    goal_model_episodes,
    make_goal_eval_env,
    save_atomic,
    training_callbacks,
)
from agents.training.config import Task, TrainConfig
from agents.training.evaluation import EpisodeResult, run_episodes, summarize
from agents.training.goal_reward import LocalGoalReward
from agents.training.imitation import (
    BC_SEED_BASE,
    Demonstration,
    behaviour_clone,
    collect_demonstrations,
    init_normalization,
    noise_schedule,
)
from agents.training.models import ALGORITHM_CLASSES, make_model
from agents.training.plots import plot_learning_curve
from agents.training.progress import ProgressLines, stderr_is_terminal
from agents.training.run_record import run_summary
from rescue_env.data.atomic import write_json_atomic


def train(config: TrainConfig, resume_state: dict | None = None) -> dict:
    """Run one training (see the module docstring); returns the summary also written to training.json.

    ``resume_state`` (:func:`agents.training.resume.load_resume_state` of ``config.out``) continues
    an interrupted run instead of starting one. A SIGINT or SIGTERM during learning saves the
    resume state and returns a summary with ``"interrupted"`` set to the signal's name.
    """
    out = Path(config.out)
    (out / "monitor").mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(config.torch_threads)
    total_start = time.perf_counter()
    demos, demo_wall = _demonstrations(config) if resume_state is None else (None, 0.0)
    done = resume_state["num_timesteps"] if resume_state is not None else 0
    train_env = _make_train_env(config, out, done)
    tensorboard = str(out / "tb") if importlib.util.find_spec("tensorboard") is not None else None
    if resume_state is None:
        model = make_model(config, train_env, tensorboard)
    else:
        train_env = resume.restore_statistics(out, train_env)
        model = resume.restore_model(out, ALGORITHM_CLASSES[config.algo], train_env)
    bc_summary = None
    if demos is not None:
        try:
            bc_summary, bc_results = _warm_start(config, model, train_env, demos, out)
        except BaseException:
            train_env.close()
            raise
        bc_summary["demonstrations_wall_time_s"] = round(demo_wall, 1)
    callbacks, eval_env = training_callbacks(config, out)
    evaluation = next((c for c in callbacks if hasattr(c, "evaluations_timesteps")), None)
    if demos is not None and isinstance(evaluation, HeldOutEvalCallback):
        clone_as_first_evaluation(evaluation, bc_results, out)
    if resume_state is not None and evaluation is not None:
        resume.restore_evaluations(evaluation, out, resume_state, config.n_envs)
    stop = resume.StopOnSignal()
    try:
        wall, cpu = _learn(config, model, train_env, [*callbacks, stop], out, resume_state is None, stop)
        interrupted = stop.signal_received is not None
        if interrupted:
            earlier = resume_state["wall_time_s"] if resume_state is not None else 0.0
            best = resume.best_score_of(evaluation)
            resume.save_resume_state(
                out, model, train_env, config, stop.signal_received, best, earlier + wall
            )
        elif resume_state is not None:
            resume.finish_resumed(out)
        run_final = config.final_eval and not interrupted
        final = _final_evaluation(config, model, eval_env, out) if run_final else None
    finally:
        train_env.close()
        if eval_env is not None:
            eval_env.close()
    summary = run_summary(config, model, wall, cpu, bc_summary, tensorboard is not None, out, total_start)
    summary["final_evaluation"] = final
    summary["interrupted"] = signal.Signals(stop.signal_received).name if interrupted else None
    summary["resumed_from_timesteps"] = done if resume_state is not None else None
    title = f"{config.task.env_id} {config.algo.value.upper()}{' + HER' if config.her else ''} learning curve"
    plot_learning_curve(out, out / "learning_curve.png", title)
    summary["total_wall_time_s"] = round(time.perf_counter() - total_start, 1)
    write_json_atomic(out / "training.json", summary)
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


def _make_train_env(config: TrainConfig, out: Path, done_steps: int = 0) -> VecEnv:
    """The training workers (seeded ``seed + done_steps + rank``, logged under ``out/monitor``,
    appended to when resuming); normalised on the approach task only (see the module docstring)."""
    vec_cls = SubprocVecEnv if config.n_envs > 1 else DummyVecEnv
    vec_kwargs = {"start_method": "forkserver"} if config.n_envs > 1 else None
    goal = config.task == Task.GOAL
    time_key = "time_since_sos_s" if goal else "time_to_dock_s"
    train_env = make_vec_env(
        config.task.entry,
        n_envs=config.n_envs,
        seed=config.seed + done_steps,
        monitor_dir=str(out / "monitor"),
        env_kwargs={"config": config.task_config(config.near_start_probability)},
        vec_env_cls=vec_cls,
        vec_env_kwargs=vec_kwargs,
        monitor_kwargs={
            "info_keywords": ("is_success", "collision", time_key),
            "override_existing": not done_steps,
        },
    )
    if goal:
        if config.her and config.n_envs > 1:
            from rescue_env.envs.approach_goal import ApproachGoalEnv

            reward_env = ApproachGoalEnv(config=config.task_config(config.near_start_probability))
            return LocalGoalReward(train_env, reward_env)
        return train_env
    return VecNormalize(train_env, norm_obs=True, norm_reward=True, clip_obs=10.0, gamma=config.gamma)


def _learn(
    config: TrainConfig,
    model: BaseAlgorithm,
    train_env: VecEnv,
    callbacks: list,
    out: Path,
    fresh: bool,
    stop: resume.StopOnSignal,
) -> tuple[float, float]:
    """SB3's learning loop to ``config.timesteps`` in all, then (unless a signal stopped it) the
    final model and its statistics saved.

    Returns the loop's wall seconds and the CPU seconds this process and its workers spent in it.
    """
    start, cpu_start = time.perf_counter(), _cpu_time_s()
    remaining = config.timesteps - (0 if fresh else model.num_timesteps)
    bar = config.progress_bar and stderr_is_terminal()
    if config.progress_bar and not bar:
        callbacks = [*callbacks, ProgressLines(config.timesteps, 0 if fresh else model.num_timesteps)]
    model.learn(total_timesteps=remaining, callback=callbacks, progress_bar=bar, reset_num_timesteps=fresh)
    wall = time.perf_counter() - start
    # Wall time depends on what else the machine runs; CPU time of this process and its workers
    # (forkserver children, not reaped by us, so psutil rather than RUSAGE_CHILDREN) does not.
    cpu = _cpu_time_s() - cpu_start
    if stop.signal_received is None:
        save_atomic(model, out / "final_model.zip")
        if isinstance(train_env, VecNormalize):
            save_atomic(train_env, out / "final_model_vecnormalize.pkl")
    return wall, cpu


def _final_evaluation(config: TrainConfig, model: BaseAlgorithm, eval_env, out: Path) -> dict:
    """The final model on the periodic evaluation's held-out seeds and limit: success, collision
    rate, time to dock (mean, p95), mean return, wall seconds."""
    start = time.perf_counter()
    seeds = config.eval_seeds()
    if config.task == Task.GOAL:
        env = eval_env if eval_env is not None else make_goal_eval_env(config)
        try:
            figures = summarize(goal_model_episodes(env, model, seeds))
        finally:
            if env is not eval_env:
                env.close()
    else:
        figures = summarize(
            run_episodes(str(out / "final_model.zip"), seeds, config.n_envs, config.eval_overrides())
        )
    figures.pop("median_time_to_dock_s")
    return {
        "model": "final_model.zip",
        "seeds": [seeds[0], seeds[-1]],
        "max_steps": config.max_steps,
        **figures,
        "wall_time_s": round(time.perf_counter() - start, 1),
    }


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
    save_atomic(model, out / "bc_model.zip")
    save_atomic(train_env, out / "bc_model_vecnormalize.pkl")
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


__all__ = ["train"]
