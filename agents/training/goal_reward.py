"""HER's reward recomputation in the trainer's process instead of a worker's.

SB3's ``HerReplayBuffer`` recomputes the rewards of relabelled transitions with
``env.env_method("compute_reward", ...)``, which on a ``SubprocVecEnv`` pickles
the batch of goals and stored infos through a pipe to worker 0 and back on every
gradient step, and keeps the worker busy while it computes. The goal task's
``compute_reward`` is a pure function of its configuration, so
:class:`LocalGoalReward` answers that one call with an unreset copy of the task
built in the trainer (which builds no physics world until it is reset) and passes
every other call through.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper


class LocalGoalReward(VecEnvWrapper):
    """``venv`` with ``env_method("compute_reward", ...)`` computed here by ``reward_env``.

    Args:
        venv: the training workers.
        reward_env: an object with the task's ``compute_reward(achieved_goal, desired_goal, info)``
            (an unreset ``ApproachGoalEnv`` of the workers' configuration).
    """

    def __init__(self, venv: VecEnv, reward_env: Any) -> None:
        super().__init__(venv)
        if not callable(getattr(reward_env, "compute_reward", None)):
            raise ValueError(f"reward_env must have a compute_reward method, got {reward_env!r}")
        self.reward_env = reward_env

    def reset(self):
        return self.venv.reset()

    def step_wait(self):
        return self.venv.step_wait()

    def env_method(self, method_name: str, *args: Any, indices: Any = None, **kwargs: Any) -> list:
        if method_name != "compute_reward":
            return self.venv.env_method(method_name, *args, indices=indices, **kwargs)
        count = len(self._get_indices(indices))
        return [self.reward_env.compute_reward(*args, **kwargs) for _ in range(count)]

    def _get_indices(self, indices: Any) -> Sequence[int]:
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return indices

    def close(self) -> None:
        self.venv.close()
        close = getattr(self.reward_env, "close", None)
        if close is not None:
            close()


__all__ = ["LocalGoalReward"]
