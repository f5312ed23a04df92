"""Learned rescuers: the shipped goal policy (trained from reward), the shipped flat PPO clone with its
VecNormalize statistics, goal policies with their task numbers and held actions (in the goal task and in
a real mission), loader errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from agents.learned import (
    ARMED_TOW,
    CLONE_POLICY,
    GOAL_TASK_KEY,
    POLICY_DIR,
    SHIPPED_POLICY,
    GoalTaskSpec,
    LearnedRescuer,
    goal_task_spec_for,
    learned_rescuer_factory,
    load_normalizer,
    resolve_policy_path,
    shipped_metadata,
)
from rescue_env.envs import approach_goal
from rescue_env.envs.approach import ApproachConfig, ApproachEnv
from rescue_env.envs.approach_goal import ApproachGoalConfig, ApproachGoalEnv
from rescue_env.mission.observation import LEGACY_OBS_SIZE, OBS_INDEX, OBS_SIZE, obs_bounds, without_dock


@pytest.fixture(scope="module")
def shipped():
    """The shipped behaviour clone (a flat policy with statistics)."""
    return LearnedRescuer.load("clone")


def test_the_shipped_policy_was_trained_from_reward_alone_and_says_how():
    assert SHIPPED_POLICY != CLONE_POLICY
    for suffix in (".zip", ".json"):
        assert (POLICY_DIR / f"{SHIPPED_POLICY}{suffix}").is_file()
    assert (POLICY_DIR / f"{SHIPPED_POLICY}.zip").stat().st_size < 2_000_000  # a small MLP
    meta = shipped_metadata()
    assert meta["demonstrations"] == 0 and meta["her"] and meta["task"] == "goal"
    assert meta["command"].startswith(f"rover-rescue train --algo {meta['algo']} ")
    assert meta["timesteps"] > 0 and meta["wall_time_s"] > 0
    assert meta["evaluation"]["episodes"] >= 50 and 0.0 <= meta["evaluation"]["success_rate"] <= 1.0
    rescuer = LearnedRescuer.load("learned")
    assert rescuer.goal and rescuer.task == GoalTaskSpec(**meta[GOAL_TASK_KEY])


def learned_rescuer_actions(policy, count: int, **mission) -> np.ndarray:
    """The first ``count`` actions the learned rescuer of the scripted team takes in Mission-v0."""
    import rescue_env
    from agents.scripted.behaviours.team import ScriptedTeam

    env = rescue_env.parallel_env(**mission)
    team = ScriptedTeam.for_env(env, rescuer_factory=learned_rescuer_factory(policy))
    try:
        observations, _ = env.reset(seed=0)
        team.reset(env.known_map())
        driven = []
        while env.agents and len(driven) < count:
            actions = team.act(observations)
            driven += [actions[a] for a in env.agents if team.behaviour(a) == "rescuer/learned"]
            observations, *_ = env.step(actions)
    finally:
        env.close()
    assert len(driven) == count, "no rover answered the SOS"
    return np.stack(driven)


def test_the_shipped_policy_drives_a_rescuer_in_mission_v0():
    driven = learned_rescuer_actions("learned", 12, scenario="high_centered", max_cycles=400)
    assert np.isfinite(driven).all() and np.all(np.abs(driven) <= 1) and np.all(driven[:, 2] == ARMED_TOW)
    assert np.ptp(driven[:, :2], axis=0).max() > 0  # it decides, not one constant command


def test_the_shipped_clone_loads_with_its_statistics(shipped):
    assert type(shipped.model).__name__ == "PPO"
    # Trained before the observation gained its dock block: it reads the older layout.
    assert shipped.model.observation_space.shape == (LEGACY_OBS_SIZE,) and shipped.legacy
    rms = shipped.normalizer.obs_rms
    assert rms.mean.shape == (LEGACY_OBS_SIZE,) and rms.count > 1000 and not shipped.normalizer.training
    obs = np.random.default_rng(1).uniform(-1, 1, OBS_SIZE).astype(np.float32)
    old = without_dock(obs)
    expected = np.clip((old - rms.mean) / np.sqrt(rms.var + shipped.normalizer.epsilon), -10, 10)
    np.testing.assert_allclose(shipped.normalize(obs), expected, rtol=1e-5, atol=1e-5)


def test_the_shipped_clone_acts_deterministically_in_the_action_box(shipped):
    low, high = obs_bounds()
    rng = np.random.default_rng(2)
    batch = rng.uniform(np.maximum(low, -3), np.minimum(high, 3), (5, OBS_SIZE)).astype(np.float32)
    actions = shipped.act_batch(batch)
    assert actions.shape == (5, 3) and actions.dtype == np.float32
    assert np.all(actions >= -1) and np.all(actions <= 1)
    for k in range(5):
        # One row and a batch go through different matrix kernels: equal to float32 rounding.
        np.testing.assert_allclose(shipped(batch[k]), actions[k], rtol=0, atol=1e-5)
        np.testing.assert_array_equal(shipped.act(batch[k]), shipped(batch[k]))  # the RolePolicy name


def test_the_shipped_clone_drives_an_approach_episode(shipped):
    env = ApproachEnv(config=ApproachConfig.quick(max_steps=60))
    try:
        obs, info = env.reset(seed=11)
        shipped.reset(env)
        start = info["claw_distance_m"]
        for _ in range(60):
            obs, reward, terminated, truncated, info = env.step(shipped(obs))
            assert env.observation_space.contains(obs)
            if terminated or truncated:
                break
        # It moves: six seconds of a trained rescuer (which turns first) change the claw's distance.
        assert abs(info["claw_distance_m"] - start) > 0.2
    finally:
        env.close()


def test_factory_shares_one_model_across_rovers():
    factory = learned_rescuer_factory("clone")
    a, b = factory("rover_0"), factory("rover_1")
    # One loaded model and its statistics; each rover its own rescuer (a goal policy's hold is per rover).
    assert a.model is b.model and a.normalizer is b.normalizer and a is not b
    obs = np.zeros(OBS_SIZE, np.float32)
    obs[OBS_INDEX["role_rescuer"]] = 1.0
    assert a.act(obs).shape == (3,)


def test_bad_observations_raise_value_error(shipped):
    with pytest.raises(ValueError, match="shape"):
        shipped(np.zeros(OBS_SIZE - 1, np.float32))
    with pytest.raises(ValueError, match="shape"):
        shipped(np.zeros((2, OBS_SIZE), np.float32))  # one observation per call; act_batch for many
    with pytest.raises(ValueError, match="finite"):
        shipped(np.full(OBS_SIZE, np.nan, np.float32))
    with pytest.raises(ValueError, match="numbers"):
        shipped("obs")


def test_policy_paths_are_resolved_or_rejected(tmp_path):
    assert resolve_policy_path("learned") == POLICY_DIR / f"{SHIPPED_POLICY}.zip"
    assert resolve_policy_path(POLICY_DIR / SHIPPED_POLICY) == POLICY_DIR / f"{SHIPPED_POLICY}.zip"
    with pytest.raises(ValueError, match="neither best_model.zip nor final_model.zip"):
        resolve_policy_path(tmp_path)
    with pytest.raises(ValueError, match="nothing.zip' does not exist"):
        resolve_policy_path(tmp_path / "nothing.zip")
    with pytest.raises(ValueError, match="is not 'learned'"):
        resolve_policy_path("nothing")
    assert resolve_policy_path("clone") == POLICY_DIR / f"{CLONE_POLICY}.zip"
    with pytest.raises(ValueError, match="algo"):
        LearnedRescuer.load("learned", algo="dqn")
    assert load_normalizer(tmp_path / "none.pkl") is None
    (tmp_path / "bad.pkl").write_bytes(__import__("pickle").dumps({"not": "stats"}))
    with pytest.raises(ValueError, match="VecNormalize"):
        load_normalizer(tmp_path / "bad.pkl")


def test_a_model_with_another_observation_space_is_rejected():
    class Fake:
        observation_space = type("Space", (), {"shape": (10,)})()

    with pytest.raises(ValueError, match="observation shape"):
        LearnedRescuer(Fake())


# -- goal policies ---------------------------------------------------------------------------------

GOAL_QUICK = ApproachGoalConfig.quick(max_steps=40)


def _goal_model(cls_name: str = "SAC", action_dim: int = 2):
    """An untrained goal-task model (the task's spaces; its weights do not matter here)."""
    import gymnasium
    from sb3_contrib import TQC
    from stable_baselines3 import SAC

    env = ApproachGoalEnv(config=GOAL_QUICK)
    if action_dim != 2:
        env.action_space = gymnasium.spaces.Box(-1.0, 1.0, (action_dim,), np.float32)
    cls = {"SAC": SAC, "TQC": TQC}[cls_name]
    model = cls(
        "MultiInputPolicy", env, buffer_size=10, policy_kwargs={"net_arch": [8]}, seed=0, device="cpu"
    )
    env.close()
    return model


@pytest.fixture(scope="module")
def goal_policy(tmp_path_factory):
    """A goal policy saved as a train folder's final model, its run's training.json beside it."""
    folder = tmp_path_factory.mktemp("goal_run")
    _goal_model("TQC").save(str(folder / "final_model.zip"))
    spec = GoalTaskSpec.from_config(GOAL_QUICK)
    (folder / "training.json").write_text(json.dumps({"algo": "tqc", GOAL_TASK_KEY: spec.to_dict()}))
    return folder / "final_model.zip"


def test_a_goal_policy_loads_with_its_task_numbers(goal_policy, tmp_path):
    rescuer = LearnedRescuer.load(goal_policy.parent)
    assert rescuer.goal and not rescuer.legacy and rescuer.normalizer is None
    assert type(rescuer.model).__name__ == "TQC"
    assert rescuer.task == GoalTaskSpec.from_config(GOAL_QUICK)
    # NAME.json beside the model comes first; a checkpoint reads the run folder's training.json.
    beside = GoalTaskSpec(claw_x_m=-0.4, dock_gap_m=0.1, height_patch_size=7, action_repeat=3)
    (tmp_path / "policy.json").write_text(json.dumps({GOAL_TASK_KEY: beside.to_dict()}))
    assert goal_task_spec_for(tmp_path / "policy.zip") == beside
    (tmp_path / "checkpoints").mkdir()
    assert goal_task_spec_for(tmp_path / "checkpoints" / "model_8_steps.zip") == GoalTaskSpec.from_config()
    (tmp_path / "training.json").write_text(json.dumps({GOAL_TASK_KEY: beside.to_dict()}))
    assert goal_task_spec_for(tmp_path / "checkpoints" / "model_8_steps.zip") == beside
    # Without any JSON, and with the algorithm read from the zip: TQC (sb3-contrib), not SAC.
    (tmp_path / "bare").mkdir()
    _goal_model("TQC").save(str(tmp_path / "bare" / "policy.zip"))
    bare = LearnedRescuer.load(tmp_path / "bare" / "policy.zip")
    assert type(bare.model).__name__ == "TQC" and bare.task == GoalTaskSpec.from_config()


def test_a_goal_policy_holds_each_armed_action_for_the_tasks_action_repeat(goal_policy):
    rescuer = LearnedRescuer.load(goal_policy)
    assert ARMED_TOW == approach_goal.ARMED_TOW and rescuer.task.action_repeat == 4
    rng = np.random.default_rng(3)
    low, high = obs_bounds()
    observations = rng.uniform(np.maximum(low, -3), np.minimum(high, 3), (5, OBS_SIZE)).astype(np.float32)
    observations[:, OBS_INDEX["dock_valid"]] = 1.0
    actions = [rescuer(o) for o in observations]
    assert all(a.shape == (3,) and a.dtype == np.float32 and np.isfinite(a).all() for a in actions)
    assert all(a[2] == ARMED_TOW for a in actions)
    # Decided on the 1st and 5th observation, held on the 2nd to 4th.
    assert all(np.array_equal(actions[0], actions[k]) for k in (1, 2, 3))
    fresh = rescuer.act_batch(observations)
    np.testing.assert_allclose(fresh[[0, 4]], np.stack(actions)[[0, 4]], atol=1e-5)
    rescuer.reset()
    np.testing.assert_allclose(rescuer(observations[1]), fresh[1], atol=1e-5)  # decides afresh


def test_a_goal_policy_on_mission_steps_drives_as_the_task_steps_it(goal_policy):
    """step_rescuer() with the rescuer's held actions replays step() with its decisions, bit for bit."""
    rescuer = LearnedRescuer.load(goal_policy)
    by_task, by_mission = ApproachGoalEnv(config=GOAL_QUICK), ApproachGoalEnv(config=GOAL_QUICK)
    try:
        goal_obs, _ = by_task.reset(seed=7)
        by_mission.reset(seed=7)
        assert by_task.rescuer == by_mission.rescuer
        rescuer.reset()
        mission_obs = by_mission.rescuer_observation()
        again = rescuer.goal_observation(mission_obs)
        for key in goal_obs:
            assert again[key].tobytes() == goal_obs[key].tobytes(), key
        for _ in range(6):
            goal_obs, _, terminated, truncated, info = by_task.step(rescuer.drive(goal_obs))
            for _ in range(rescuer.task.action_repeat):
                mission_obs, *_ = by_mission.step_rescuer(rescuer(mission_obs))
            assert mission_obs.tobytes() == by_task.rescuer_observation().tobytes()
            if terminated or truncated:
                break
    finally:
        by_task.close()
        by_mission.close()


def test_a_goal_policy_drives_the_rescuer_of_a_real_mission(goal_policy):
    mission = GOAL_QUICK.mission_config.with_overrides(
        scenario="high_centered", terrain="flat", max_cycles=300
    )
    driven = learned_rescuer_actions(goal_policy, 6, config=mission)
    assert np.isfinite(driven).all() and np.all(driven[:, 2] == ARMED_TOW)
    assert np.array_equal(driven[0], driven[1]) and np.array_equal(driven[2], driven[3])  # held


def test_goal_policies_and_their_task_numbers_are_checked():
    with pytest.raises(ValueError, match=r"action must have shape \(2,\)"):
        LearnedRescuer(_goal_model(action_dim=3))
    model = _goal_model()
    with pytest.raises(ValueError, match="no normalizer"):
        LearnedRescuer(model, normalizer=object())
    with pytest.raises(ValueError, match="does not match"):
        LearnedRescuer(
            model, task=GoalTaskSpec(claw_x_m=-0.4, dock_gap_m=0.1, height_patch_size=5, action_repeat=2)
        )
    rescuer = LearnedRescuer(model)
    with pytest.raises(ValueError, match="goal_observation"):
        rescuer.normalize(np.zeros(OBS_SIZE, np.float32))
    with pytest.raises(ValueError, match="GoalTaskSpec.action_repeat"):
        GoalTaskSpec(claw_x_m=-0.4, dock_gap_m=0.1, height_patch_size=7, action_repeat=0)
    with pytest.raises(ValueError, match="GoalTaskSpec.claw_x_m"):
        GoalTaskSpec(claw_x_m=float("nan"), dock_gap_m=0.1, height_patch_size=7, action_repeat=2)
    assert resolve_policy_path("clone") == POLICY_DIR / f"{CLONE_POLICY}.zip"
