"""What a training run records in its ``training.json``: :func:`run_summary` and its parts.

The ``command`` entry is the ``rover-rescue train`` command line of the run's
settings (:func:`command_line`): every setting the command line takes, so
running it again builds the same :class:`~agents.training.config.TrainConfig`
(settings the command line does not take, such as ``env_overrides``, are
recorded under ``config`` only).
"""

from __future__ import annotations

import multiprocessing
import time
from dataclasses import asdict
from enum import Enum
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import sb3_contrib
import stable_baselines3
import torch
from stable_baselines3.common.base_class import BaseAlgorithm

from agents.learned import GOAL_TASK_KEY, GoalTaskSpec
from agents.training.config import TRAIN_EVAL_SEED_BASE, Task, TrainConfig, format_noise


def run_summary(
    config: TrainConfig,
    model: BaseAlgorithm,
    wall: float,
    cpu: float,
    bc_summary: dict | None,
    tensorboard: bool,
    out: Path,
    total_start: float,
) -> dict:
    """The run's ``training.json`` content but its final evaluation; ``wall`` and ``cpu``: the
    learning loop's wall and CPU seconds; ``total_start``: ``time.perf_counter()`` at the run's start."""
    steps = int(model.num_timesteps)
    updates = int(getattr(model, "_n_updates", 0))
    summary = {
        "algo": config.algo.value,
        "her": config.her,
        "task": config.task.value,
        "env_id": config.task.env_id,
        "demonstrations": config.bc_episodes,
        "timesteps": steps,
        "n_envs": config.n_envs,
        "seed": config.seed,
        "wall_time_s": round(wall, 1),
        "total_wall_time_s": round(time.perf_counter() - total_start, 1),
        "env_steps_per_s": round(steps / wall, 1),
        "cpu_time_s": round(cpu, 1),
        # Throughput per core: steps per CPU second of the trainer and its workers together.
        "env_steps_per_cpu_s": round(steps / cpu, 1) if cpu > 0 else None,
        "gradient_steps": updates,
        "gradient_steps_per_s": round(updates / wall, 1),
        "cpu_count": multiprocessing.cpu_count(),
        "best_evaluation": best_evaluation(out / "eval" / "evaluations.npz", config.task),
        "eval_seeds": [TRAIN_EVAL_SEED_BASE, TRAIN_EVAL_SEED_BASE + config.eval_episodes - 1],
        "config": jsonable(asdict(config)),
        "bc": bc_summary,
        "tensorboard": tensorboard,
        "versions": {
            "stable_baselines3": stable_baselines3.__version__,
            "sb3_contrib": sb3_contrib.__version__,
            "torch": torch.__version__,
            "gymnasium": gymnasium.__version__,
            "numpy": np.__version__,
        },
        "command": command_line(config),
    }
    if config.task == Task.GOAL:
        summary[GOAL_TASK_KEY] = GoalTaskSpec.from_config(config.goal_config(0.0)).to_dict()
    return summary


def command_line(config: TrainConfig) -> str:
    """The ``rover-rescue train`` command line of ``config``'s command-line settings."""
    command = (
        f"rover-rescue train --algo {config.algo} --timesteps {config.timesteps} --n-envs {config.n_envs} "
        f"--seed {config.seed} --out {config.out} --eval-freq {config.eval_freq} "
        f"--eval-episodes {config.eval_episodes} --task {config.task} --max-steps {config.max_steps} "
        f"--near-start-probability {_option(config.near_start_probability)} "
        f"--torch-threads {config.torch_threads}"
    )
    if config.her:
        command += " --her"
    if config.max_wall_minutes is not None:
        command += f" --max-wall-minutes {_option(config.max_wall_minutes)}"
    options: dict[str, Any] = {
        "learning-rate": config.learning_rate,
        "batch-size": config.batch_size,
        "gamma": config.gamma,
        "net-arch": ",".join(str(n) for n in config.net_arch),
        "ent-coef": config.ent_coef,
    }
    if config.algo.off_policy:
        options.update(
            {
                "tau": config.tau,
                "buffer-size": config.buffer_size,
                "learning-starts": config.learning_starts,
                "train-freq": config.train_freq,
                "gradient-steps": config.gradient_steps,
            }
        )
    if config.her:
        options.update(
            {
                "n-sampled-goal": config.n_sampled_goal,
                "goal-selection-strategy": config.goal_selection_strategy,
            }
        )
    command += "".join(f" --{name} {_option(value)}" for name, value in options.items())
    if config.bc_episodes > 0:
        command += f" --bc-episodes {config.bc_episodes} --bc-noise {format_noise(config.bc_noise)}"
    return command


def _option(value: Any) -> str:
    # repr keeps every digit of a float, and float() reads it back exactly.
    return repr(value) if isinstance(value, float) else str(value)


def jsonable(value: Any) -> Any:
    """``value`` with enums as their values, tuples as lists, and anything else unknown as its repr."""
    if isinstance(value, Enum):
        return value.value
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    return repr(value)


def best_evaluation(path: Path, task: Task = Task.APPROACH) -> dict | None:
    """The best periodic evaluation, as the run's callback chose it: the highest mean return
    (approach task) or success rate, then mean return (goal task). Its step, mean return and
    success rate, and where logged its wall time, collision rate and mean time to dock."""
    if not path.is_file():
        return None
    data = np.load(path)
    means = data["results"].mean(axis=1)
    has_successes = "successes" in data and data["successes"].size
    if task == Task.GOAL and has_successes:
        k = int(np.lexsort((means, data["successes"].mean(axis=1)))[-1])
    else:
        k = int(np.argmax(means))
    best: dict[str, Any] = {"timesteps": int(data["timesteps"][k]), "mean_return": float(means[k])}
    if has_successes:
        best["success_rate"] = float(data["successes"][k].mean())
    if "wall_time_s" in data:
        times = data["times_to_dock_s"][k]
        docked = times[np.isfinite(times)]
        best["wall_time_s"] = round(float(data["wall_time_s"][k]), 1)
        best["collision_rate"] = float(data["collisions"][k].mean())
        best["mean_time_to_dock_s"] = float(docked.mean()) if docked.size else None
    return best


__all__ = ["best_evaluation", "command_line", "jsonable", "run_summary"]
