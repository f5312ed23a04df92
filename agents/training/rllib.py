"""The whole mission, multi-agent, with Ray RLlib: on one machine or on a Ray cluster.

Optional, in its own venv: RLlib pins its gymnasium (``ray[rllib]`` 2.61 pins
``gymnasium==1.2.2``), so ``pip install -e ".[rllib]"`` goes into a venv of its
own (``scripts/integration.sh`` builds one as ``.venv-rllib``). Then::

    rover-rescue train --engine rllib --timesteps 20000 --env-runners 2 --out out/rllib
    rover-rescue train --engine rllib --timesteps 40000 --resume out/rllib
    rover-rescue evaluate --task mission --policy out/rllib

PPO trains one policy, ``rover``, shared by every rover (parameter sharing: a
rover's role and phase are part of its own observation, so one network acts
as explorer, victim and rescuer). The env runners (``--env-runners``) are Ray
actors, each stepping its own ``RoverRescue/Mission-v0``
(:func:`mission_env_creator`); ``ray.init`` connects to ``--address`` or, when it
is not given, to the cluster ``RAY_ADDRESS`` names, and otherwise starts Ray on
this machine. On a cluster every node needs this package installed in the same
venv: the workers import :func:`mission_env_creator` by name.

After every training iteration the run folder gets a complete checkpoint
(``checkpoint/``: RLlib's own format, written under a temporary name and then
swapped in) and one line of ``progress.jsonl``; ``training.json`` sums the run
up. ``--resume DIR`` restores the checkpoint and trains on to ``--timesteps``
sampled env steps in all (the count is part of the checkpoint).
"""

from __future__ import annotations

import json
import shutil
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from detector.validation import (
    at_least,
    checked,
    instance_of,
    optional,
    positive_float,
    positive_int,
    unit_float,
    validate_fields,
)
from rescue_env.data.atomic import write_json_atomic
from rescue_env.envs.approach import ApproachEnv
from rescue_env.envs.approach_goal import ApproachGoalEnv
from rescue_env.envs.mission_env import RoverRescueEnv

#: Names under which :func:`register_envs` registers the envs with ``ray.tune.register_env``.
MISSION_ENV = "rover_rescue_mission"
APPROACH_ENV = "rover_rescue_approach"
APPROACH_GOAL_ENV = "rover_rescue_approach_goal"
#: The RLModule every rover's actions come from.
POLICY_ID = "rover"
CHECKPOINT = "checkpoint"
#: The env runners' missions unless told otherwise: the fast preset, 60 s episodes.
DEFAULT_ENV_CONFIG = {"fidelity": "fast", "max_cycles": 600}


def mission_env_creator(env_config: Any = None):
    """``RoverRescue/Mission-v0`` as an RLlib ``MultiAgentEnv``; ``env_config``: MissionConfig fields."""
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv

    return ParallelPettingZooEnv(RoverRescueEnv(env_config))


def register_envs() -> None:
    """Register the mission and both approach tasks with ``ray.tune.register_env``."""
    from ray.tune.registry import register_env

    register_env(MISSION_ENV, mission_env_creator)
    register_env(APPROACH_ENV, ApproachEnv)
    register_env(APPROACH_GOAL_ENV, ApproachGoalEnv)


def _mapping(name: str, value: object) -> dict:
    if not isinstance(value, dict):
        raise ValueError(f"{name} must be a dict of MissionConfig fields, got {value!r}")
    return value


@dataclass(frozen=True)
class RllibTrainConfig:
    """A multi-agent PPO run on the mission (see the module docstring).

    Attributes:
        timesteps: sampled env steps (control steps of the mission) to train to, in all.
        env_runners: Ray actors sampling episodes (0: the driver samples itself).
        seed: RLlib's seed (env runners seed their envs from it).
        out: run folder (checkpoint, progress.jsonl, training.json).
        address: Ray cluster to connect to (None: ``RAY_ADDRESS`` or a local Ray).
        env_config: MissionConfig fields of the env runners' missions.
        train_batch_size, minibatch_size, num_epochs, learning_rate, gamma: PPO's.
    """

    timesteps: int = checked(20_000, positive_int)
    env_runners: int = checked(1, at_least(0))
    seed: int = checked(0, at_least(0))
    out: str = checked("out/rllib", instance_of(str))
    address: str | None = checked(None, optional(instance_of(str)))
    env_config: dict = checked(None, _mapping, default_factory=lambda: dict(DEFAULT_ENV_CONFIG))
    train_batch_size: int = checked(2000, positive_int)
    minibatch_size: int = checked(250, positive_int)
    num_epochs: int = checked(5, positive_int)
    learning_rate: float = checked(3e-4, positive_float)
    gamma: float = checked(0.99, unit_float)

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.minibatch_size > self.train_batch_size:
            raise ValueError(
                f"minibatch_size ({self.minibatch_size}) must not exceed train_batch_size "
                f"({self.train_batch_size})"
            )
        RoverRescueEnv(self.env_config).close()  # an unknown or bad mission field fails here, not in a worker


def algorithm_config(cfg: RllibTrainConfig):
    """The ``PPOConfig`` of a run: the mission env, one shared policy, PPO's settings."""
    from ray.rllib.algorithms.ppo import PPOConfig

    return (
        PPOConfig()
        .environment(MISSION_ENV, env_config=dict(cfg.env_config))
        .env_runners(num_env_runners=cfg.env_runners)
        .multi_agent(policies={POLICY_ID}, policy_mapping_fn=_shared_policy)
        .training(
            train_batch_size_per_learner=cfg.train_batch_size,
            minibatch_size=cfg.minibatch_size,
            num_epochs=cfg.num_epochs,
            lr=cfg.learning_rate,
            gamma=cfg.gamma,
        )
        .debugging(seed=cfg.seed)
    )


def _shared_policy(agent_id: str, *args: Any, **kwargs: Any) -> str:
    return POLICY_ID


def train(cfg: RllibTrainConfig, resume: bool = False, on_iteration=None) -> dict:
    """Train (or, with ``resume``, continue) the run of ``cfg``; returns the ``training.json`` content.

    ``on_iteration(line)`` is called with each progress line.
    """
    import ray

    out = Path(cfg.out)
    checkpoint = _existing_checkpoint(out) if resume else None
    if resume and checkpoint is None:
        raise FileNotFoundError(f"--resume {out}: no {CHECKPOINT}/ in that folder")
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    ray.init(
        address=cfg.address,
        ignore_reinit_error=True,
        include_dashboard=False,
        log_to_driver=False,
        runtime_env={"worker_process_setup_hook": "rescue_env.register_envs"},
    )
    register_envs()
    algo = algorithm_config(cfg).build_algo()
    try:
        if checkpoint is not None:
            algo.restore_from_path(str(checkpoint.resolve()))
        sampled = _sampled_env_steps(algo)
        lines: list[dict] = []
        while sampled < cfg.timesteps:
            tick = time.perf_counter()
            result = algo.train()
            wall = time.perf_counter() - tick
            sampled = _sampled_env_steps(algo, result)
            line = _progress_line(algo.iteration, sampled, wall, result)
            _save_checkpoint(algo, out)
            with open(out / "progress.jsonl", "a") as fh:
                fh.write(json.dumps(line) + "\n")
            lines.append(line)
            if on_iteration is not None:
                on_iteration(line)
    finally:
        algo.stop()
    summary = _summary(cfg, lines, time.perf_counter() - started, resumed=checkpoint is not None)
    write_json_atomic(out / "training.json", summary)
    return summary


def _sampled_env_steps(algo, result: dict | None = None) -> int:
    """Env steps sampled over the whole run (restored with a checkpoint)."""
    if result is not None:
        return int(result["env_runners"]["num_env_steps_sampled_lifetime"])
    peek = algo.metrics.peek(("env_runners", "num_env_steps_sampled_lifetime"), default=0)
    return int(peek)


def _progress_line(iteration: int, sampled: int, wall_s: float, result: dict) -> dict:
    runners = result["env_runners"]
    timers = result.get("timers", {})
    steps = int(runners.get("num_env_steps_sampled", 0))
    return {
        "iteration": int(iteration),
        "env_steps": sampled,
        "iteration_env_steps": steps,
        "iteration_wall_s": round(wall_s, 3),
        "env_steps_per_s": round(steps / wall_s, 1) if wall_s > 0 else None,
        "sample_s": _number(timers.get("env_runner_sampling_timer")),
        "learn_s": _number(timers.get("learner_update_timer")),
        "episode_return_mean": _number(runners.get("episode_return_mean")),
        "episodes": int(_number(runners.get("num_episodes")) or 0),
    }


def _number(value: Any) -> float | None:
    try:
        value = float(value)
    except (TypeError, ValueError):
        return None
    return round(value, 4) if np.isfinite(value) else None


def _summary(cfg: RllibTrainConfig, lines: list[dict], wall_s: float, resumed: bool) -> dict:
    steps = sum(line["iteration_env_steps"] for line in lines)
    training_s = sum(line["iteration_wall_s"] for line in lines)  # Ray's start-up left out
    return {
        "engine": "rllib",
        "algo": "ppo",
        "env": MISSION_ENV,
        "policies": [POLICY_ID],
        "demonstrations": 0,
        "command": " ".join(["rover-rescue", *sys.argv[1:]]) if sys.argv[1:] else None,
        "config": asdict(cfg),
        "resumed": resumed,
        "iterations_this_run": len(lines),
        "env_steps": lines[-1]["env_steps"] if lines else None,
        "env_steps_per_s": round(steps / training_s, 1) if training_s > 0 else None,
        "wall_time_s": round(wall_s, 1),
        "checkpoint": CHECKPOINT,
    }


def _existing_checkpoint(out: Path) -> Path | None:
    for name in (CHECKPOINT, CHECKPOINT + ".old"):  # .old: a swap was cut short
        if (out / name / "algorithm_state.pkl").exists():
            return out / name
    return None


def _save_checkpoint(algo, out: Path) -> None:
    """Write the checkpoint beside the current one, then swap: a complete one is always on disk."""
    final, tmp, old = out / CHECKPOINT, out / (CHECKPOINT + ".tmp"), out / (CHECKPOINT + ".old")
    shutil.rmtree(tmp, ignore_errors=True)
    algo.save_to_path(str(tmp.resolve()))
    if final.exists():
        shutil.rmtree(old, ignore_errors=True)
        final.rename(old)
    tmp.rename(final)
    shutil.rmtree(old, ignore_errors=True)


class RllibTeam:
    """Every rover's actions from a run's shared RLModule: the ``team`` of a mission episode.

    ``RllibTeam(run_dir)`` loads ``run_dir/checkpoint``'s ``rover`` module; :meth:`act` maps the
    observations of the live agents to deterministic actions (the mean of the action distribution).
    """

    def __init__(self, run_dir: str | Path) -> None:
        from ray.rllib.core.rl_module.rl_module import RLModule

        checkpoint = _existing_checkpoint(Path(run_dir))
        if checkpoint is None:
            raise FileNotFoundError(
                f"{run_dir}: not an RLlib run folder (no {CHECKPOINT}/algorithm_state.pkl)"
            )
        path = checkpoint / "learner_group" / "learner" / "rl_module" / POLICY_ID
        self.module = RLModule.from_checkpoint(str(path.resolve()))
        self.events: list[tuple[str, str]] = []

    def reset(self, known_map: dict | None = None) -> None:
        self.events = []

    def act(self, observations: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        import torch

        agents = list(observations)
        if not agents:
            return {}
        batch = torch.from_numpy(np.stack([observations[a] for a in agents]).astype(np.float32))
        with torch.no_grad():
            inputs = self.module.forward_inference({"obs": batch})["action_dist_inputs"].numpy()
        mean = inputs[:, : inputs.shape[1] // 2]  # a diagonal Gaussian's inputs: means, then log stds
        actions = np.clip(mean, -1.0, 1.0).astype(np.float32)
        return {a: actions[i] for i, a in enumerate(agents)}
