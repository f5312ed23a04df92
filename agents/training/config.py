"""One training run's settings (:class:`TrainConfig`) and the seeds and limits every phase shares.

Tasks (:class:`Task`): ``goal`` (the default) is ``RoverRescue/ApproachGoal-v0``,
docking as a goal-conditioned task with a Dict observation and a 2-D action,
learned from reward alone (optionally with hindsight relabelling, ``her``);
``approach`` is ``RoverRescue/Approach-v0``, the rescuer's flat-observation
view, with observation normalisation and the optional behaviour-cloning warm
start.

Hyperparameters left ``None`` take the algorithm's default
(:data:`ALGORITHM_DEFAULTS`) or the task's (:func:`task_defaults`) when the
config is built, so a built config holds every value a run used.

Approach-task curriculum: training episodes start the rescuer 1 m behind the victim
with probability :data:`TRAIN_NEAR_START_PROBABILITY` (the
``near_start_probability`` of :class:`rescue_env.envs.approach.ApproachConfig`),
so early training sees latches, and they are cut at :data:`TRAIN_MAX_STEPS`
(60 s) instead of the task's 120 s, so early aimless episodes cost less. Every
evaluation (during training and ``rover-rescue evaluate``) starts as the task
does (probability 0). The periodic evaluation keeps the 60 s cut (it only ranks
models); ``rover-rescue evaluate`` uses the task's limit.

The goal task trains
on its own starts (``near_start_probability`` 0) and limit (150 actions, 60 s)
unless told otherwise.

Seeds (both tasks): training workers are seeded ``seed + rank``; the periodic evaluation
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
    check_known_fields,
    checked,
    finite_float,
    instance_of,
    non_negative_float,
    non_negative_int,
    one_of,
    optional,
    positive_float,
    positive_int,
    tuple_of,
    unit_float,
    validate_fields,
)
from rescue_env import APPROACH_ENV_ID, APPROACH_GOAL_ENV_ID

if TYPE_CHECKING:
    from rescue_env.envs.approach import ApproachConfig
    from rescue_env.envs.approach_goal import ApproachGoalConfig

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
#: The same for the goal task.
GOAL_ENV_ENTRY = f"rescue_env:{APPROACH_GOAL_ENV_ID}"
#: How HER picks the goals it relabels a transition with (SB3's ``GoalSelectionStrategy`` names).
GOAL_SELECTION_STRATEGIES = ("future", "final", "episode")


class Algorithm(StrEnum):
    """The algorithm of a training run (its value is the ``--algo`` name); TQC is sb3-contrib's."""

    PPO = "ppo"
    SAC = "sac"
    TQC = "tqc"

    @property
    def off_policy(self) -> bool:
        """Learns from a replay buffer (and can relabel it with HER)."""
        return self != Algorithm.PPO


class Task(StrEnum):
    """What a run trains on (its value is the ``--task`` name)."""

    GOAL = "goal"
    APPROACH = "approach"

    @property
    def env_id(self) -> str:
        return APPROACH_GOAL_ENV_ID if self == Task.GOAL else APPROACH_ENV_ID

    @property
    def entry(self) -> str:
        """The Gymnasium id with its module (see :data:`ENV_ENTRY`)."""
        return GOAL_ENV_ENTRY if self == Task.GOAL else ENV_ENTRY


# Placeholders until tuned runs set them. Off-policy values follow RL Zoo's HER setting for
# highway-env's parking (learning rate 1e-3, tau 0.05, a discount below 0.99) with smaller
# networks and batches, as a gradient step on this machine's cores competes with the physics.
#: Per algorithm, the value of each hyperparameter field left ``None``.
ALGORITHM_DEFAULTS: dict[Algorithm, dict[str, object]] = {
    Algorithm.PPO: {
        "learning_rate": 3e-4,
        "batch_size": 128,
        "gamma": 0.99,
        "net_arch": (64, 64),
        "ent_coef": 0.0,
    },
    Algorithm.SAC: {
        "learning_rate": 1e-3,
        "batch_size": 256,
        "gamma": 0.98,
        "net_arch": (256, 256),
        "ent_coef": "auto",
    },
}
ALGORITHM_DEFAULTS[Algorithm.TQC] = dict(ALGORITHM_DEFAULTS[Algorithm.SAC])


def task_defaults(kind: Task) -> dict[str, object]:
    """Per task, the value of each episode field left ``None``: the approach task's training
    curriculum and limit, the goal task's own defaults (:class:`ApproachGoalConfig`)."""
    if kind == Task.APPROACH:
        return {"max_steps": TRAIN_MAX_STEPS, "near_start_probability": TRAIN_NEAR_START_PROBABILITY}
    from rescue_env.envs.approach_goal import ApproachGoalConfig

    return {
        "max_steps": ApproachGoalConfig.max_steps,
        "near_start_probability": ApproachGoalConfig.near_start_probability,
    }


def algorithm(name: str, value: object) -> Algorithm:
    """``value`` (``"ppo"``, ``"sac"``, ``"tqc"`` or an :class:`Algorithm`) as an :class:`Algorithm`."""
    return Algorithm(one_of(*(a.value for a in Algorithm))(name, value))


def training_task(name: str, value: object) -> Task:
    """``value`` (``"goal"``, ``"approach"`` or a :class:`Task`) as a :class:`Task`."""
    return Task(one_of(*(t.value for t in Task))(name, value))


def entropy_coefficient(name: str, value: object) -> float | str:
    """An entropy coefficient: a number >= 0, or SAC's ``"auto"`` / ``"auto_<initial value>"``
    (learned, starting from 1 or the given value)."""
    if isinstance(value, str):
        if value == "auto":
            return value
        if value.startswith("auto_"):
            try:
                positive_float(name, float(value[len("auto_") :]))
            except ValueError:
                raise ValueError(
                    f"{name} must be 'auto', 'auto_<positive number>' or >= 0, got {value!r}"
                ) from None
            return value
        raise ValueError(f"{name} must be 'auto', 'auto_<positive number>' or >= 0, got {value!r}")
    return non_negative_float(name, value)


def gradient_step_count(name: str, value: object) -> int:
    """Gradient steps per training round: a positive number, or -1 (as many as env steps collected)."""
    number = at_least(-1)(name, value)
    if number == 0:
        raise ValueError(f"{name} must be a positive integer or -1, got {value!r}")
    return number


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

    Fields typed ``X | None`` and defaulting to ``None`` take their value from
    :data:`ALGORITHM_DEFAULTS` (by ``algo``) or :func:`task_defaults` (by ``task``) when the
    config is built; ``dataclasses.replace`` on a built config keeps those values, so build a
    new config to change the algorithm or the task.

    Attributes:
        task: :class:`Task`; ``None`` = ``approach`` with a behaviour-cloning warm start
            (``bc_episodes`` > 0, which only that task has), else ``goal``.
        algo: :class:`Algorithm` (``"ppo"``, ``"sac"`` or ``"tqc"`` are accepted and stored as one).
        her: relabel the replay buffer with hindsight goals (SB3's ``HerReplayBuffer``; goal
            task, off-policy algorithms only).
        timesteps: environment steps in total (over all workers).
        n_envs: parallel workers (``SubprocVecEnv`` when > 1).
        seed: seeds the workers (``seed + rank``) and the network initialisation.
        out: output folder.
        eval_freq: environment steps between periodic evaluations (0 = none).
        eval_episodes: held-out episodes per evaluation (and of the final evaluation).
        final_eval: evaluate the final model on the held-out seeds after training.
        checkpoint_freq: environment steps between checkpoints (0 = none).
        near_start_probability: chance that a training episode starts the rescuer behind the
            victim (the approach task's curriculum, see the module docstring).
        max_steps: time limit of training and periodic-evaluation episodes (approach: control
            steps; goal: actions).
        net_arch: hidden layer sizes of the policy and value (or critic) networks.
        learning_rate, gamma, batch_size, ent_coef: every algorithm's (``ent_coef``: a number, or
            for SAC and TQC ``"auto"`` / ``"auto_<initial>"``, a learned coefficient).
        n_steps, n_epochs, gae_lambda, clip_range: PPO.
        use_sde, sde_sample_freq, log_std_init: PPO's exploration. Generalised
            state-dependent exploration (gSDE) holds one noise draw for
            ``sde_sample_freq`` steps (0.4 s), so the rover explores by driving
            somewhere: white noise on throttle at 10 Hz averages out and barely moves it.
        buffer_size, learning_starts, tau, train_freq, gradient_steps: SAC and TQC (replay
            buffer transitions, random steps before learning, target-network averaging,
            env steps per worker between training rounds, gradient steps per round or -1 for
            as many as steps collected).
        n_sampled_goal, goal_selection_strategy: HER: relabelled goals per real transition
            and where they come from (``future``, ``final``, ``episode`` of the same episode).
        her_copy_info: HER hands the stored step infos to ``compute_reward``, so relabelled
            transitions that ended in a collision keep the collision penalty (without it
            they are relabelled as if nothing had been hit).
        env_overrides: further fields of the task's configuration
            (:class:`rescue_env.envs.approach_goal.ApproachGoalConfig` or
            :class:`rescue_env.envs.approach.ApproachConfig`).
        progress_bar: show SB3's progress bar (needs tqdm and rich).
        max_wall_minutes: stop the learning loop after this many wall minutes even if fewer than
            ``timesteps`` steps were taken (``None``: no limit); the final evaluation follows.
        torch_threads: threads of the trainer's gradient steps. With ``SubprocVecEnv`` workers
            the trainer and the workers take turns (the workers wait during gradient steps), so
            a second thread uses a core that would otherwise idle.
        bc_episodes: scripted demonstration episodes of the behaviour-cloning warm start
            (approach task and PPO only; 0 = none, see :mod:`agents.training.train`).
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

    task: Task | None = checked(None, optional(training_task))
    algo: Algorithm = checked(Algorithm.PPO, algorithm)
    her: bool = checked(False, boolean)
    timesteps: int = checked(200_000, positive_int)
    n_envs: int = checked(2, positive_int)
    seed: int = checked(0, non_negative_int)
    out: str = checked("out/train", instance_of(str, os.PathLike))
    eval_freq: int = checked(10_000, non_negative_int)
    eval_episodes: int = checked(10, positive_int)
    final_eval: bool = checked(True, boolean)
    checkpoint_freq: int = checked(50_000, non_negative_int)
    near_start_probability: float | None = checked(None, optional(unit_float))
    max_steps: int | None = checked(None, optional(positive_int))
    net_arch: tuple[int, ...] | None = checked(None, optional(tuple_of(positive_int, min_length=1)))
    learning_rate: float | None = checked(None, optional(positive_float))
    gamma: float | None = checked(None, optional(discount))
    batch_size: int | None = checked(None, optional(positive_int))
    ent_coef: float | str | None = checked(None, optional(entropy_coefficient))
    n_steps: int = checked(512, positive_int)
    n_epochs: int = checked(10, positive_int)
    gae_lambda: float = checked(0.95, discount)
    clip_range: float = checked(0.2, positive_float)
    use_sde: bool = checked(True, boolean)
    # SB3 takes -1 for one noise draw per rollout.
    sde_sample_freq: int = checked(4, at_least(-1))
    log_std_init: float = checked(-1.0, finite_float)
    buffer_size: int = checked(200_000, non_negative_int)
    learning_starts: int = checked(1_000, non_negative_int)
    tau: float = checked(0.05, discount)
    train_freq: int = checked(1, positive_int)
    gradient_steps: int = checked(1, gradient_step_count)
    n_sampled_goal: int = checked(4, positive_int)
    goal_selection_strategy: str = checked("future", one_of(*GOAL_SELECTION_STRATEGIES))
    her_copy_info: bool = checked(True, boolean)
    env_overrides: dict = checked(dataclasses.MISSING, instance_of(dict), default_factory=dict)
    progress_bar: bool = checked(True, boolean)
    torch_threads: int = checked(1, positive_int)
    max_wall_minutes: float | None = checked(None, optional(positive_float))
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
        self._fill_defaults()
        self._check_combination()
        # Fail here, not in a worker process, on a bad environment field.
        self.task_config(0.0)
        if self.bc_episodes > 0:
            from rescue_env.envs.approach import ApproachConfig

            ApproachConfig().with_overrides(**self.demo_overrides())

    def _fill_defaults(self) -> None:
        """``None`` fields take the task's and the algorithm's defaults (see the class docstring)."""
        if self.task is None:
            object.__setattr__(self, "task", Task.APPROACH if self.bc_episodes > 0 else Task.GOAL)
        defaults = {**task_defaults(self.task), **ALGORITHM_DEFAULTS[self.algo]}
        for name, value in defaults.items():
            if getattr(self, name) is None:
                object.__setattr__(self, name, value)

    def _check_combination(self) -> None:
        owner = type(self).__name__
        if self.her and (self.task != Task.GOAL or not self.algo.off_policy):
            raise ValueError(
                f"{owner}.her needs task 'goal' and algo 'sac' or 'tqc' (HER relabels a replay buffer "
                f"of goal observations), got task {self.task.value!r} with algo {self.algo.value!r}"
            )
        if self.bc_episodes > 0 and self.algo != Algorithm.PPO:
            raise ValueError(
                f"{owner}.bc_episodes needs algo 'ppo' (the warm start clones a PPO actor), "
                f"got bc_episodes={self.bc_episodes!r} with algo {self.algo.value!r}"
            )
        if self.bc_episodes > 0 and self.task != Task.APPROACH:
            raise ValueError(
                f"{owner}.bc_episodes needs task 'approach' (the demonstrations are Approach-v0 "
                f"episodes), got bc_episodes={self.bc_episodes!r} with task {self.task.value!r}"
            )
        if isinstance(self.ent_coef, str) and not self.algo.off_policy:
            raise ValueError(f"{owner}.ent_coef must be a number for algo 'ppo', got {self.ent_coef!r}")
        if self.algo == Algorithm.PPO and (self.n_steps * self.n_envs) % self.batch_size:
            raise ValueError(
                f"{owner}: n_steps * n_envs ({self.n_steps * self.n_envs}) must be a multiple of "
                f"batch_size ({self.batch_size})"
            )

    def task_config(self, near_start_probability: float) -> ApproachGoalConfig | ApproachConfig:
        """The task's configuration of training episodes with this start curriculum."""
        if self.task == Task.GOAL:
            return self.goal_config(near_start_probability)
        return self.approach_config(near_start_probability)

    def approach_config(self, near_start_probability: float) -> ApproachConfig:
        """The Approach-v0 configuration of training episodes with this start curriculum."""
        from rescue_env.envs.approach import ApproachConfig

        fields = {"max_steps": self.max_steps, **self.env_overrides}
        return ApproachConfig().with_overrides(**{**fields, "near_start_probability": near_start_probability})

    def goal_config(self, near_start_probability: float) -> ApproachGoalConfig:
        """The ApproachGoal-v0 configuration of training episodes with this start curriculum."""
        from rescue_env.envs.approach_goal import ApproachGoalConfig

        known = (f.name for f in dataclasses.fields(ApproachGoalConfig) if f.init)
        check_known_fields(
            f"{type(self).__name__}.env_overrides: ApproachGoalConfig", self.env_overrides, known
        )
        fields = {"max_steps": self.max_steps, **self.env_overrides}
        return ApproachGoalConfig(**{**fields, "near_start_probability": near_start_probability})

    def demo_overrides(self) -> dict:
        """ApproachConfig fields of the demonstration episodes: the task's start, ``bc_max_steps``."""
        return {**self.env_overrides, "max_steps": self.bc_max_steps, "near_start_probability": 0.0}

    def eval_overrides(self) -> dict:
        """Task fields of the periodic evaluation (and of the cloned model's evaluation)."""
        return {"max_steps": self.max_steps, **self.env_overrides, "near_start_probability": 0.0}

    def eval_seeds(self) -> list[int]:
        """The held-out seeds every periodic evaluation (and the clone's evaluation) replays."""
        return [TRAIN_EVAL_SEED_BASE + k for k in range(self.eval_episodes)]


__all__ = [
    "ALGORITHM_DEFAULTS",
    "ENV_ENTRY",
    "EVALUATE_SEED",
    "GOAL_ENV_ENTRY",
    "GOAL_SELECTION_STRATEGIES",
    "TRAIN_EVAL_SEED_BASE",
    "TRAIN_MAX_STEPS",
    "TRAIN_NEAR_START_PROBABILITY",
    "Algorithm",
    "Task",
    "TrainConfig",
    "algorithm",
    "discount",
    "entropy_coefficient",
    "format_noise",
    "gradient_step_count",
    "noise_levels",
    "task_defaults",
    "training_task",
]
