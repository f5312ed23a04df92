"""RoverRescue/Approach-v0: checkers, the SOS start, latch success, collision failure, determinism, errors."""

from __future__ import annotations

import math

import gymnasium
import numpy as np
import pytest

import rescue_env
from rescue_env.envs.approach import ApproachConfig, ApproachEnv
from rescue_env.mission.config import MissionConfig
from rescue_env.mission.observation import OBS_INDEX, OBS_SIZE, obs_bounds

# Flat ground and the ridge only, 1.5 m ahead of the victim: the quickest pre-SOS phase (about 5 s).
QUICK = ApproachConfig.quick()


@pytest.fixture(scope="module")
def quick_env():
    env = ApproachEnv(config=QUICK)
    yield env
    env.close()


def reverse_in(obs: np.ndarray, latch: bool) -> np.ndarray:
    """Back the claw onto the hook from behind: docking sensor when it sees the hook, else the waypoint."""
    key = "target" if obs[OBS_INDEX["target_valid"]] > 0 else "waypoint"
    dx, dy = obs[OBS_INDEX[f"{key}_dx_m"]], obs[OBS_INDEX[f"{key}_dy_m"]]
    action = np.array([-np.clip(0.3 + abs(dx), 0.2, 0.7), np.clip(3.0 * dy, -1.0, 1.0), -1.0], np.float32)
    if latch and obs[OBS_INDEX["tow_in_capture"]] > 0:
        action[:] = (0.0, 0.0, 1.0)
    return action


def run(env, seed: int, controller, **options):
    obs, info = env.reset(seed=seed, options=options or None)
    total, steps = 0.0, 0
    while True:
        obs, reward, terminated, truncated, info = env.step(controller(obs))
        total += reward
        steps += 1
        if terminated or truncated:
            return total, steps, terminated, truncated, info


def test_registered_at_import_with_the_mission_spaces():
    assert rescue_env.APPROACH_ENV_ID in gymnasium.registry
    env = gymnasium.make("RoverRescue/Approach-v0")
    try:
        assert isinstance(env.unwrapped, ApproachEnv)
        low, high = obs_bounds()
        assert env.observation_space.shape == (OBS_SIZE,) and env.observation_space.dtype == np.float32
        assert np.array_equal(env.observation_space.low, low) and np.array_equal(
            env.observation_space.high, high
        )
        assert env.action_space == gymnasium.spaces.Box(-1.0, 1.0, (3,), np.float32)
    finally:
        env.close()


def test_gymnasium_and_sb3_checkers_pass():
    from gymnasium.utils.env_checker import check_env as gym_check
    from stable_baselines3.common.env_checker import check_env as sb3_check

    env = ApproachEnv(config=QUICK.with_overrides(max_steps=5))
    try:
        gym_check(env, skip_render_check=True)
        sb3_check(env, warn=False)
    finally:
        env.close()


def test_episode_starts_at_sos_reception_with_the_victim_stuck_on_the_hazard(quick_env):
    obs, info = quick_env.reset(seed=3)
    mission = quick_env.mission_env
    victim, rescuer = info["victim"], info["rescuer"]
    assert victim != rescuer and info["time_since_sos_s"] == 0.0
    assert mission.mission.role[mission.possible_agents.index(rescuer)] == "rescuer"
    assert obs[OBS_INDEX["role_rescuer"]] == 1.0 and obs[OBS_INDEX["phase_approaching"]] == 1.0
    assert obs[OBS_INDEX["peer_valid"]] == 1.0  # the SOS carried the victim's position
    # The victim drove onto the ridge itself and its own alarm raised the SOS (role victim).
    v = mission.possible_agents.index(victim)
    x_victim = mission.rovers[v].read_base()[0][0]
    assert abs(x_victim - mission.layout.hazard.position_m[0]) < 0.6
    assert mission.mission.role[v] == "victim" and mission.mission.phase[v] == "approaching"
    assert quick_env.observation_space.contains(obs)


def test_latching_is_success_and_ends_the_episode(quick_env):
    total, steps, terminated, truncated, info = run(
        quick_env, 0, lambda o: reverse_in(o, latch=True), near_start=True
    )
    assert terminated and not truncated
    assert info["is_success"] and "latched" in info["events"] and not info["collision"]
    assert info["time_to_dock_s"] == pytest.approx(steps * 0.1)
    assert info["claw_distance_m"] <= quick_env.config.mission_config.tow.capture_distance_m + 1e-6
    assert total > quick_env.config.success_bonus  # bonus plus approach progress


def test_reward_is_the_mission_reward_plus_a_rising_docking_potential(quick_env):
    obs, info = quick_env.reset(seed=0, options={"near_start": True})
    inner = quick_env.mission_env
    mission_rewards = []
    step = inner.step

    def recording_step(actions):
        out = step(actions)
        mission_rewards.append(out[1][quick_env.rescuer])
        return out

    inner.step = recording_step  # the instance attribute shadows the method for this episode
    try:
        potentials, total = [quick_env.docking_potential()], 0.0
        while True:
            obs, reward, terminated, truncated, info = quick_env.step(reverse_in(obs, latch=True))
            potentials.append(quick_env.docking_potential())
            total += reward
            if terminated or truncated:
                break
    finally:
        del inner.step
    assert info["is_success"]
    # Backing in along the docking axis follows a shortest path: the potential rises by the distance
    # covered, less the controller's small corrections at the end.
    assert np.all(np.diff(potentials) > -0.2) and potentials[-1] - potentials[0] > 1.5
    assert np.mean(np.diff(potentials) > 0) > 0.9
    shaping = potentials[-1] - potentials[0]
    expected = sum(mission_rewards) + shaping + quick_env.config.success_bonus
    assert total == pytest.approx(expected, abs=1e-9)


def test_backing_into_the_victim_without_latching_is_a_collision_failure(quick_env):
    total, steps, terminated, truncated, info = run(
        quick_env, 0, lambda o: reverse_in(o, latch=False), near_start=True
    )
    assert terminated and not truncated
    assert info["collision"] and not info["is_success"] and math.isinf(info["time_to_dock_s"])
    assert total < -quick_env.config.failure_penalty + 5.0


def test_time_limit_truncates(quick_env):
    env = ApproachEnv(config=QUICK.with_overrides(max_steps=3))
    try:
        total, steps, terminated, truncated, info = run(env, 1, lambda o: np.zeros(3, np.float32))
        assert steps == 3 and truncated and not terminated and not info["is_success"]
    finally:
        env.close()


def test_info_keys_and_types_are_the_same_at_reset_and_step(quick_env):
    _, first = quick_env.reset(seed=2)
    _, _, _, _, later = quick_env.step(np.zeros(3, np.float32))
    assert list(first) == list(later)
    assert {k: type(v) for k, v in first.items()} == {k: type(v) for k, v in later.items()}
    assert math.isinf(first["time_to_dock_s"]) and first["victim_self_freed"] is False


def test_same_seed_same_episode_and_seeds_differ():
    a, b = ApproachEnv(config=QUICK), ApproachEnv(config=QUICK)
    try:
        actions = np.random.default_rng(0).uniform(-1, 1, (8, 3)).astype(np.float32)
        traces = []
        for env in (a, b):
            obs, info = env.reset(seed=5)
            trace = [obs]
            for act in actions:
                obs, reward, *_ = env.step(act)
                trace += [obs, np.array([reward])]
            traces.append(np.concatenate(trace))
        assert np.array_equal(traces[0], traces[1])
        other, _ = a.reset(seed=6)
        assert not np.array_equal(other, traces[0][:OBS_SIZE])
    finally:
        a.close()
        b.close()


@pytest.mark.slow
def test_start_conditions_are_drawn_from_the_seed():
    env = ApproachEnv()
    try:
        starts = [env.reset(seed=s)[1] for s in range(12)]
    finally:
        env.close()
    assert {s["hazard"] for s in starts} == {"high_centered", "jiggling"}
    assert {s["terrain"] for s in starts} == {"flat", "rocky"}
    distances = [s["start_distance_m"] for s in starts]
    assert max(distances) - min(distances) > 0.5 and min(distances) > 2.0


def test_bad_actions_raise_value_error(quick_env):
    with pytest.raises(RuntimeError, match="reset"):
        ApproachEnv(config=QUICK).step(np.zeros(3))
    quick_env.reset(seed=2)
    for bad, match in (
        (np.array([np.nan, 0, 0]), "finite"),
        (np.array([0.0, np.inf, 0.0]), "finite"),
        (np.zeros(2), "shape"),
        ("fast", "3 numbers"),
    ):
        with pytest.raises(ValueError, match=match):
            quick_env.step(bad)


def test_reset_options_and_config_are_validated(quick_env):
    with pytest.raises(ValueError, match="unknown reset option"):
        quick_env.reset(seed=0, options={"scenario": "flat"})
    with pytest.raises(ValueError, match="hazard"):
        quick_env.reset(seed=0, options={"hazard": "quicksand"})
    with pytest.raises(ValueError, match="near_start"):
        quick_env.reset(seed=0, options={"near_start": "yes"})
    for field, value in (
        ("hazard_kinds", ("lava",)),
        ("terrains", ()),
        ("max_steps", 0),
        ("sos_timeout_s", float("nan")),
        ("near_start_probability", 1.5),
        ("start_drive_segment_s", (2.0, 1.0)),
        ("failure_penalty", -1.0),
        ("mission", "fast"),
    ):
        with pytest.raises(ValueError, match=field):
            ApproachConfig(**{field: value})
    with pytest.raises(TypeError, match="ApproachConfig got an unexpected keyword argument"):
        ApproachEnv(colour="red")
    with pytest.raises(ValueError, match="render_mode"):
        ApproachEnv(render_mode="ascii")


def test_mission_cycles_cover_the_pre_sos_phase_and_the_approach():
    cfg = ApproachConfig(
        mission=MissionConfig(fidelity="fast", max_cycles=10), max_steps=100, sos_timeout_s=5.0
    )
    assert cfg.mission_config.max_cycles >= 50 + 100
    assert cfg.mission_config.fidelity == "fast"


def test_render_and_close_twice():
    env = ApproachEnv(render_mode="rgb_array", config=QUICK)
    env.reset(seed=1)
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8
    env.close()
    env.close()


def test_the_config_mapping_rllib_passes_first_is_taken_as_fields():
    env = ApproachEnv({"max_steps": 7, "terrains": ("flat",)})
    assert env.config.max_steps == 7 and env.config.terrains == ("flat",) and env.render_mode is None
    env.close()
    with pytest.raises(TypeError):
        ApproachEnv(None, "rgb_array")  # render_mode is keyword-only
