"""HER's reward call answered in the trainer's process: the same rewards, other calls passed on."""

from __future__ import annotations

import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv

from agents.training.goal_reward import LocalGoalReward
from rescue_env.envs.approach_goal import ApproachGoalConfig, ApproachGoalEnv

QUICK = ApproachGoalConfig.quick()


def test_compute_reward_here_equals_the_workers_and_other_methods_pass_through():
    venv = DummyVecEnv([lambda: ApproachGoalEnv(config=QUICK)])
    local = LocalGoalReward(venv, ApproachGoalEnv(config=QUICK))
    try:
        rng = np.random.default_rng(0)
        achieved = rng.uniform(-3, 3, (16, 4)).astype(np.float32)
        desired = np.tile(np.array([0.1, 0.0, -1.0, 0.0], np.float32), (16, 1))
        infos = [{"collision": k % 5 == 0, "flipped": False} for k in range(16)]
        mine = local.env_method("compute_reward", achieved, desired, infos, indices=[0])
        theirs = venv.env_method("compute_reward", achieved, desired, infos, indices=[0])
        assert len(mine) == 1 and np.array_equal(mine[0], theirs[0])
        assert np.any(mine[0] <= -QUICK.collision_penalty)
        assert local.env_method("get_wrapper_attr", "config") == [QUICK]
    finally:
        local.close()


def test_a_reward_env_without_compute_reward_is_refused():
    venv = DummyVecEnv([lambda: ApproachGoalEnv(config=QUICK)])
    with pytest.raises(ValueError, match="compute_reward"):
        LocalGoalReward(venv, object())
    venv.close()
