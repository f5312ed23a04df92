"""One training run's settings (:class:`TrainConfig`) and the seeds and limits every phase shares.

Training curriculum: training episodes start the rescuer 1 m behind the victim
with probability :data:`TRAIN_NEAR_START_PROBABILITY` (the
``near_start_probability`` of :class:`rescue_env.envs.approach.ApproachConfig`),
so early training sees latches, and they are cut at :data:`TRAIN_MAX_STEPS`
(60 s) instead of the task's 120 s, so early aimless episodes cost less. Every
evaluation (during training and ``rover-rescue evaluate``) starts as the task
does (probability 0). The periodic evaluation keeps the 60 s cut (it only ranks
models); ``rover-rescue evaluate`` uses the task's limit.

Seeds: training workers are seeded ``seed + rank``; the periodic evaluation
replays the same :data:`TRAIN_EVAL_SEED_BASE` + k seeds every time, and
``rover-rescue evaluate`` defaults to seeds :data:`EVALUATE_SEED` ..
:data:`EVALUATE_SEED` + 49, used by neither. The behaviour-cloning
demonstrations use seeds of their own (:data:`agents.training.imitation.BC_SEED_BASE`).

This module is the bottom of :mod:`agents.training`: it imports no other module of the package.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import TYPE_CHECKING

import numpy as np

from detector.validation import (
    at_least,
    boolean,
    checked,
    finite_float,
    instance_of,
    non_negative_float,
    non_negative_int,
    one_of,
    positive_float,
    positive_int,
    tuple_of,
    unit_float,
    validate_fields,
)
from rescue_env import APPROACH_ENV_ID

if TYPE_CHECKING:
    from rescue_env.envs.approach import ApproachConfig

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


class Algorithm(StrEnum):
    """The Stable-Baselines3 algorithm of a training run (its value is the ``--algo`` name)."""

    PPO = "ppo"
    SAC = "sac"


def algorithm(name: str, value: object) -> Algorithm:
    """``value`` (``"ppo"``, ``"sac"`` or an :class:`Algorithm`) as an :class:`Algorithm`."""
    return Algorithm(one_of(*(a.value for a in Algorithm))(name, value))


def noise_levels(name: str, value: object) -> float | tuple[float, ...]:
    """A noise standard deviation >= 0 (returned as a float), or a non-empty sequence of them
    (returned as a tuple): the forms ``--bc-noise`` and :func:`agents.training.imitation.noise_schedule`
    take."""
    if isinstance(value, (Sequence, np.ndarray)) and not isinstance(value, (str, bytes)):
        return tuple_of(non_negative_float, min_length=1)(name, value)
    return non_negative_float(name, value)


def discount(name: str, value: object) -> float:
    """A discount or averaging factor in (0, 1]."""
    number = finite_float(name, value)
    if not 0.0 < number <= 1.0:
        raise ValueError(f"{name} must be in (0, 1], got {value!r}")
    return number


def format_noise(noise: float | tuple[float, ...]) -> str:
    """``bc_noise`` as ``--bc-noise`` takes it: ``0.2`` or ``0.2,0.3``."""
    levels = noise if isinstance(noise, tuple) else (noise,)
    return ",".join(f"{v:g}" for v in levels)


@dataclass(frozen=True)
class TrainConfig:
    """One training run (``rover-rescue train`` arguments plus the algorithm's settings).

    Attributes:
        algo: :class:`Algorithm` (``"ppo"`` or ``"sac"`` are accepted and stored as one).
        timesteps: environment steps in total (over all workers).
        n_envs: parallel workers (``SubprocVecEnv`` when > 1).
        seed: seeds the workers (``seed + rank``) and the network initialisation.
        out: output folder.
        eval_freq: environment steps between periodic evaluations (0 = none).
        eval_episodes: held-out episodes per evaluation.
        checkpoint_freq: environment steps between checkpoints (0 = none).
        near_start_probability: training curriculum (see the module docstring).
        max_steps: time limit (control steps) of training episodes (see the module docstring).
        net_arch: hidden layer sizes of the policy and value (or critic) networks.
        learning_rate, gamma: shared by both algorithms.
        n_steps, batch_size, n_epochs, gae_lambda, ent_coef, clip_range: PPO.
        use_sde, sde_sample_freq, log_std_init: PPO's exploration. Generalised
            state-dependent exploration (gSDE) holds one noise draw for
            ``sde_sample_freq`` steps (0.4 s), so the rover explores by driving
            somewhere: white noise on throttle at 10 Hz averages out and barely moves it.
        buffer_size, learning_starts: SAC.
        env_overrides: further :class:`rescue_env.envs.approach.ApproachConfig` fields.
        progress_bar: show SB3's progress bar (needs tqdm and rich).
        bc_episodes: scripted demonstration episodes of the behaviour-cloning warm start
            (0 = none, plain PPO; see :mod:`agents.training.train`).
        bc_max_steps: time limit (control steps) of the demonstration episodes; the task's
            120 s by default.
        bc_noise: standard deviation of the noise added to the executed scripted throttle and
            steering during demonstrations (labels stay clean; 0 = none), or a tuple of levels
            for consecutive equal blocks of the episodes (:func:`agents.training.imitation.noise_schedule`).
        bc_failure_weight: sample weight in [0, 1] of demonstrations that did not latch (0 = keep
            only successful episodes).
        bc_epochs, bc_batch_size, bc_learning_rate: the cloning's Adam passes over the data.
        bc_action_std: exploration noise (per action component, on average) PPO starts from
            after cloning.
        finetune_learning_rate, finetune_clip_range: PPO's learning rate and clip range after
            cloning (they replace ``learning_rate`` and ``clip_range`` when ``bc_episodes`` > 0),
            smaller than from scratch so the first updates, on noisy advantages, move the cloned
            actor little.
    """

    algo: Algorithm = checked(Algorithm.PPO, algorithm)
    timesteps: int = checked(200_000, positive_int)
    n_envs: int = checked(2, positive_int)
    seed: int = checked(0, non_negative_int)
    out: str = checked("out/train", instance_of(str, os.PathLike))
    eval_freq: int = checked(10_000, non_negative_int)
    eval_episodes: int = checked(10, positive_int)
    checkpoint_freq: int = checked(50_000, non_negative_int)
    near_start_probability: float = checked(TRAIN_NEAR_START_PROBABILITY, unit_float)
    max_steps: int = checked(TRAIN_MAX_STEPS, positive_int)
    net_arch: tuple[int, ...] = checked((64, 64), tuple_of(positive_int, min_length=1))
    learning_rate: float = checked(3e-4, positive_float)
    gamma: float = checked(0.99, discount)
    n_steps: int = checked(512, positive_int)
    batch_size: int = checked(128, positive_int)
    n_epochs: int = checked(10, positive_int)
    gae_lambda: float = checked(0.95, discount)
    ent_coef: float = checked(0.0, non_negative_float)
    clip_range: float = checked(0.2, positive_float)
    use_sde: bool = checked(True, boolean)
    # SB3 takes -1 for one noise draw per rollout.
    sde_sample_freq: int = checked(4, at_least(-1))
    log_std_init: float = checked(-1.0, finite_float)
    buffer_size: int = checked(200_000, non_negative_int)
    learning_starts: int = checked(1_000, non_negative_int)
    env_overrides: dict = checked(dataclasses.MISSING, instance_of(dict), default_factory=dict)
    progress_bar: bool = checked(True, boolean)
    bc_episodes: int = checked(0, non_negative_int)
    # The scripted rescuer needs up to ~80 s for a sand trap, so the demonstrations get the task's 120 s.
    bc_max_steps: int = checked(1200, positive_int)
    bc_noise: float | tuple[float, ...] = checked(0.0, noise_levels)
    bc_failure_weight: float = checked(0.0, unit_float)
    bc_epochs: int = checked(30, positive_int)
    bc_batch_size: int = checked(256, positive_int)
    bc_learning_rate: float = checked(1e-3, positive_float)
    # Not lower: with 0.1 and a fine-tuning rate of 1e-4, a 60-episode clone that docked in 6 of 10
    # held-out episodes docked in 1 of 10 after 20k PPO steps (out/train_bc_try1); its noisy
    # training episodes mostly failed.
    bc_action_std: float = checked(0.05, positive_float)
    finetune_learning_rate: float = checked(3e-5, positive_float)
    finetune_clip_range: float = checked(0.1, positive_float)

    def __post_init__(self) -> None:
        validate_fields(self)
        owner = type(self).__name__
        if self.bc_episodes > 0 and self.algo != Algorithm.PPO:
            raise ValueError(
                f"{owner}.bc_episodes needs algo 'ppo' (the warm start clones a PPO actor), "
                f"got bc_episodes={self.bc_episodes!r} with algo {self.algo.value!r}"
            )
        if self.algo == Algorithm.PPO and (self.n_steps * self.n_envs) % self.batch_size:
            raise ValueError(
                f"{owner}: n_steps * n_envs ({self.n_steps * self.n_envs}) must be a multiple of "
                f"batch_size ({self.batch_size})"
            )
        # Fail here, not in a worker process, on a bad environment field.
        self.approach_config(0.0)
        if self.bc_episodes > 0:
            from rescue_env.envs.approach import ApproachConfig

            ApproachConfig().with_overrides(**self.demo_overrides())

    def approach_config(self, near_start_probability: float) -> ApproachConfig:
        """The Approach-v0 configuration of training episodes with this start curriculum."""
        from rescue_env.envs.approach import ApproachConfig

        fields = {"max_steps": self.max_steps, **self.env_overrides}
        return ApproachConfig().with_overrides(**{**fields, "near_start_probability": near_start_probability})

    def demo_overrides(self) -> dict:
        """ApproachConfig fields of the demonstration episodes: the task's start, ``bc_max_steps``."""
        return {**self.env_overrides, "max_steps": self.bc_max_steps, "near_start_probability": 0.0}

    def eval_overrides(self) -> dict:
        """ApproachConfig fields of the periodic evaluation (and of the cloned model's evaluation)."""
        return {"max_steps": self.max_steps, **self.env_overrides, "near_start_probability": 0.0}

    def eval_seeds(self) -> list[int]:
        """The held-out seeds every periodic evaluation (and the clone's evaluation) replays."""
        return [TRAIN_EVAL_SEED_BASE + k for k in range(self.eval_episodes)]


__all__ = [
    "ENV_ENTRY",
    "EVALUATE_SEED",
    "TRAIN_EVAL_SEED_BASE",
    "TRAIN_MAX_STEPS",
    "TRAIN_NEAR_START_PROBABILITY",
    "Algorithm",
    "TrainConfig",
    "algorithm",
    "discount",
    "format_noise",
    "noise_levels",
]
