"""``RoverRescue/ApproachGoal-v0``: the checkers, the goal reward, pooled starts, seeds and bad input."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gymnasium_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import rescue_env
from rescue_env.envs.approach_goal import ApproachGoalConfig, ApproachGoalEnv, goal_observation
from rescue_env.mission.docking_goal import claw_capture

QUICK = ApproachGoalConfig.quick()


@pytest.fixture(scope="module")
def env():
    e = ApproachGoalEnv(config=QUICK)
    yield e
    e.close()


def test_the_ecosystems_checkers_pass():
    env = ApproachGoalEnv(config=QUICK)
    gymnasium_check_env(env, skip_render_check=True)
    sb3_check_env(env)
    env.close()


def test_registered_and_made_by_id():
    env = gymnasium.make(rescue_env.APPROACH_GOAL_ENV_ID, config=QUICK)
    obs, info = env.reset(seed=3)
    assert set(obs) == {"observation", "achieved_goal", "desired_goal"}
    assert env.observation_space.contains(obs)
    env.close()


def test_compute_reward_batched_equals_one_by_one(env):
    rng = np.random.default_rng(0)
    achieved = rng.uniform(-3, 3, (64, 4)).astype(np.float32)
    desired = rng.uniform(-3, 3, (64, 4)).astype(np.float32)
    infos = [{"collision": bool(k % 7 == 0), "flipped": bool(k % 11 == 0)} for k in range(64)]
    batched = env.compute_reward(achieved, desired, infos)
    single = [float(env.compute_reward(a, d, i)) for a, d, i in zip(achieved, desired, infos, strict=True)]
    assert batched.shape == (64,)
    np.testing.assert_array_equal(batched, np.array(single))
    assert env.compute_reward(desired[0], desired[0], {}) == 0.0  # at the goal, no penalty
    hit = env.compute_reward(desired[0], desired[0], {"collision": True})
    assert hit == -QUICK.collision_penalty


def test_the_step_reward_is_compute_reward_of_the_next_observation(env):
    obs, _ = env.reset(seed=5)
    for action in ([-0.5, 0.2], [-0.5, -0.2], [0.3, 0.0]):
        obs, reward, terminated, truncated, info = env.step(np.array(action, np.float32))
        assert reward == float(env.compute_reward(obs["achieved_goal"], obs["desired_goal"], info))
        if terminated or truncated:
            break


def test_a_pooled_start_gives_the_observation_of_the_fresh_start_it_was_saved_from():
    env = ApproachGoalEnv(config=QUICK)
    fresh, info = env.reset(seed=11, options={"fresh": True})
    assert not info["pooled"]
    for _ in range(5):
        env.step(np.array([0.4, 0.3], np.float32))
    pooled, info = env.reset(seed=11)
    assert info["pooled"]
    for key in fresh:
        assert pooled[key].tobytes() == fresh[key].tobytes(), key
    env.close()


def test_the_same_seed_gives_the_same_episode_also_after_another_one():
    def run(env, seed):
        obs, _ = env.reset(seed=seed)
        out = [obs["observation"].tobytes()]
        rng = np.random.default_rng(seed)
        for _ in range(15):
            obs, reward, terminated, truncated, _ = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
            out.append(obs["observation"].tobytes() + repr(reward).encode())
            if terminated or truncated:
                break
        return out

    a, b = ApproachGoalEnv(config=QUICK), ApproachGoalEnv(config=QUICK)
    first = run(a, 21)
    run(b, 4)
    assert run(b, 21) == first
    assert run(a, 21) == first  # a pooled start now
    a.close()
    b.close()


def test_goal_observation_of_the_mission_observation_is_the_tasks(env):
    obs, _ = env.reset(seed=2)
    mission = env.mission_env
    mission_obs = mission._last_outputs[0]
    rescuer = env._episode["rescuer"]
    again = goal_observation(mission_obs[rescuer], mission.config, env._index)
    for key in obs:
        np.testing.assert_array_equal(again[key], obs[key])
    distance, misalignment = claw_capture(obs["achieved_goal"])
    assert 2.0 < float(distance) < 10.0  # the SOS arrives metres away
    assert 0.0 <= float(misalignment) <= np.pi


def test_bad_input_is_rejected_by_name(env):
    with pytest.raises(RuntimeError, match="reset"):
        ApproachGoalEnv(config=QUICK).step(np.zeros(2))
    env.reset(seed=1)
    for bad, match in (
        (np.array([np.nan, 0.0]), "finite"),
        (np.zeros(3), "shape"),
        ("fast", "2 numbers"),
    ):
        with pytest.raises(ValueError, match=match):
            env.step(bad)
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(options={"hazard": "jiggling"})
    with pytest.raises(TypeError, match="unexpected keyword argument 'frameskip'"):
        ApproachGoalEnv(frameskip=4)
    with pytest.raises(ValueError, match="ApproachGoalConfig.pool_size"):
        ApproachGoalConfig(pool_size=0)
    with pytest.raises(ValueError, match="render_mode"):
        ApproachGoalEnv(render_mode="human")


def test_a_config_mapping_as_first_argument_is_how_rllib_builds_it():
    env = ApproachGoalEnv({"max_steps": 7}, config=QUICK)
    assert env.config.max_steps == 7
    env.close()


def test_the_path_reward_is_the_drive_left_backing_in():
    from rescue_env.mission.docking_goal import desired_goal, docking_path_m

    goal = desired_goal(0.12)
    poses = np.array(
        [
            [0.12, 0.0, -1.0, 0.0],  # docked
            [1.0, 0.0, -1.0, 0.0],  # on the axis, facing the hook: back straight in
            [1.0, 0.0, 1.0, 0.0],  # on the axis, facing away: a turn first
            [0.3, 1.5, -1.0, 0.0],  # beside the hook: close, but far from docked
        ]
    )
    path = docking_path_m(poses, np.broadcast_to(goal, poses.shape), -0.42, 1.0)
    assert path[0] == 0.0
    assert path[1] == pytest.approx(0.88)
    assert path[2] > 2 * np.pi * 0.8 and path[3] > 2 * np.hypot(0.3 - 0.12, 1.5)
