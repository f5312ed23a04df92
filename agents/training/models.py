"""The untrained Stable-Baselines3 model of a run: PPO, SAC or TQC, with or without HER.

The goal task's Dict observation takes ``MultiInputPolicy`` (one MLP over the
concatenated ``observation``, ``achieved_goal`` and ``desired_goal``), the
approach task's flat one ``MlpPolicy``. With ``her`` the off-policy algorithms
store their transitions in SB3's ``HerReplayBuffer``, which relabels sampled
transitions with goals the rover did reach later (``goal_selection_strategy``,
``n_sampled_goal`` per real one) and recomputes their rewards with the env's
``compute_reward``.
"""

from __future__ import annotations

from typing import Any

from sb3_contrib import TQC
from stable_baselines3 import PPO, SAC, HerReplayBuffer
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.vec_env import VecEnv

from agents.training.config import Algorithm, Task, TrainConfig

#: The class of each algorithm.
ALGORITHM_CLASSES: dict[Algorithm, type[BaseAlgorithm]] = {
    Algorithm.PPO: PPO,
    Algorithm.SAC: SAC,
    Algorithm.TQC: TQC,
}


def policy_name(config: TrainConfig) -> str:
    """SB3's policy for the task's observation space."""
    return "MultiInputPolicy" if config.task == Task.GOAL else "MlpPolicy"


def make_model(config: TrainConfig, train_env: VecEnv, tensorboard: str | None) -> BaseAlgorithm:
    """The untrained model of ``config`` on ``train_env``; after a warm start PPO takes the
    fine-tuning rate and clip range."""
    if config.algo == Algorithm.PPO:
        return _make_ppo(config, train_env, tensorboard)
    kwargs: dict[str, Any] = {}
    if config.her:
        kwargs["replay_buffer_class"] = HerReplayBuffer
        kwargs["replay_buffer_kwargs"] = {
            "n_sampled_goal": config.n_sampled_goal,
            "goal_selection_strategy": config.goal_selection_strategy,
            "copy_info_dict": config.her_copy_info,
        }
    return ALGORITHM_CLASSES[config.algo](
        policy_name(config),
        train_env,
        learning_rate=config.learning_rate,
        buffer_size=config.buffer_size,
        learning_starts=config.learning_starts,
        batch_size=config.batch_size,
        tau=config.tau,
        gamma=config.gamma,
        train_freq=config.train_freq,
        gradient_steps=config.gradient_steps,
        ent_coef=config.ent_coef,
        policy_kwargs={"net_arch": list(config.net_arch)},
        tensorboard_log=tensorboard,
        seed=config.seed,
        device="cpu",
        verbose=0,
        **kwargs,
    )


def _make_ppo(config: TrainConfig, train_env: VecEnv, tensorboard: str | None) -> PPO:
    warm = config.bc_episodes > 0
    net_arch = list(config.net_arch)
    return PPO(
        policy_name(config),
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
        policy_kwargs={"net_arch": {"pi": net_arch, "vf": net_arch}, "log_std_init": config.log_std_init},
        tensorboard_log=tensorboard,
        seed=config.seed,
        device="cpu",
        verbose=0,
    )


__all__ = ["ALGORITHM_CLASSES", "make_model", "policy_name"]
