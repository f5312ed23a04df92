"""The mission environment against PettingZoo's own checkers, its spaces, infos and input errors."""

from __future__ import annotations

import numpy as np
import pettingzoo
import pytest
from pettingzoo.test import api_test, max_cycles_test, parallel_api_test, parallel_seed_test

import rescue_env
from rescue_env.mission.observation import OBS_INDEX, OBS_LAYOUT, OBS_SIZE
from rescue_env.mission.phases import PHASES, ROLES

FAST = dict(scenario="flat", fidelity="fast", settle_s=0.1)
INFO_KEYS = {
    "phase",
    "role",
    "p_entrapped",
    "alarm",
    "entrapped_truth",
    "stuck_truth",
    "sos_received",
    "tow_force_n",
    "events",
    "failure_reason",
    "t_s",
}


def zero_actions(env):
    return {a: np.zeros(3, dtype=np.float32) for a in env.agents}


@pytest.fixture(scope="module")
def flat_env():
    env = rescue_env.parallel_env(max_cycles=50, **FAST)
    yield env
    env.close()


def test_parallel_api():
    env = rescue_env.parallel_env(max_cycles=40, **FAST)
    parallel_api_test(env, num_cycles=40)
    env.close()


def test_parallel_seed():
    parallel_seed_test(lambda: rescue_env.parallel_env(max_cycles=20, **FAST), num_cycles=20)


def test_max_cycles_with_the_default_mission():
    # The checker builds rescue_env.parallel_env(max_cycles=4) and rescue_env.env(max_cycles=4) itself.
    max_cycles_test(rescue_env)


def test_aec_api():
    env = rescue_env.env(max_cycles=30, **FAST)
    api_test(env, num_cycles=30)
    env.close()


def test_registered_at_import():
    env = pettingzoo.make("parallel", "RoverRescue/Mission-v0", max_cycles=3, **FAST)
    obs, infos = env.reset(seed=0)
    assert set(obs) == {"rover_0", "rover_1"}
    env.close()
    aec = pettingzoo.make("aec", "RoverRescue/Mission-v0", max_cycles=3, **FAST)
    aec.reset(seed=0)
    assert aec.agent_selection == "rover_0"
    aec.close()


def test_spaces_are_shared_float32_and_hold_every_observation(flat_env):
    spaces = {id(flat_env.observation_space(a)) for a in flat_env.possible_agents}
    assert len(spaces) == 1
    space = flat_env.observation_space("rover_1")
    assert space is flat_env.observation_space("rover_0")
    assert space.dtype == np.float32 and space.shape == (OBS_SIZE,)
    assert (
        flat_env.action_space("rover_1").shape == (3,)
        and flat_env.action_space("rover_1").dtype == np.float32
    )
    assert OBS_LAYOUT["height_patch"].stop == OBS_SIZE
    assert OBS_LAYOUT["phase"].stop - OBS_LAYOUT["phase"].start == len(PHASES)
    obs, infos = flat_env.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(30):
        for agent, o in obs.items():
            assert o.dtype == np.float32 and space.contains(o), agent
            assert o[OBS_LAYOUT["phase"]].sum() == 1.0 and o[OBS_LAYOUT["role"]].sum() == 1.0
        actions = {a: rng.uniform(-1, 1, 3).astype(np.float32) for a in flat_env.agents}
        obs, rewards, terms, truncs, infos = flat_env.step(actions)
        for agent in rewards:
            assert type(rewards[agent]) is float
            assert type(terms[agent]) is bool and type(truncs[agent]) is bool
            assert set(infos[agent]) == INFO_KEYS
            assert infos[agent]["phase"] in PHASES and infos[agent]["role"] in ROLES


def test_observation_tracks_the_rover(flat_env):
    obs, _ = flat_env.reset(seed=1)
    x0 = obs["rover_0"][OBS_INDEX["x_m"]]
    for _ in range(20):
        obs, *_ = flat_env.step({a: np.array([1.0, 0.0, 0.0], dtype=np.float32) for a in flat_env.agents})
    o = obs["rover_0"]
    # 2 s at up to 0.3 m/s, heading +x: odometry, measurement and pose agree.
    assert 0.3 < o[OBS_INDEX["x_m"]] - x0 < 0.7
    assert o[OBS_INDEX["odom_vx_mps"]] == pytest.approx(0.3, abs=0.05)
    assert o[OBS_INDEX["meas_vx_mps"]] == pytest.approx(0.3, abs=0.05)
    assert o[OBS_INDEX["peer_valid"]] == 1.0 and abs(o[OBS_INDEX["peer_dy_m"]]) > 3.0
    assert o[OBS_INDEX["waypoint_distance_m"]] > 0
    assert o[OBS_INDEX["p_entrapped"]] < 0.1


def test_out_of_range_actions_are_clipped(flat_env):
    def rollout(value):
        obs, _ = flat_env.reset(seed=2)
        for _ in range(5):
            obs, *_ = flat_env.step(
                {a: np.array([value, -value, 0.0], dtype=np.float32) for a in flat_env.agents}
            )
        return obs["rover_0"]

    np.testing.assert_array_equal(rollout(7.5), rollout(1.0))


@pytest.mark.parametrize(
    "bad,match",
    [
        (np.array([np.nan, 0, 0]), "rover_1.*finite"),
        (np.array([0, np.inf, 0]), "rover_1.*finite"),
        (np.zeros(2), "rover_1.*shape"),
        (np.zeros((3, 1)), "rover_1.*shape"),
        ("fast", "rover_1"),
    ],
)
def test_bad_actions_raise_naming_the_agent(flat_env, bad, match):
    flat_env.reset(seed=0)
    actions = zero_actions(flat_env)
    actions["rover_1"] = bad
    with pytest.raises(ValueError, match=match):
        flat_env.step(actions)


def test_unknown_and_missing_agents_raise(flat_env):
    flat_env.reset(seed=0)
    actions = zero_actions(flat_env)
    actions["rover_9"] = np.zeros(3)
    with pytest.raises(ValueError, match="rover_9"):
        flat_env.step(actions)
    actions = zero_actions(flat_env)
    del actions["rover_0"]
    with pytest.raises(ValueError, match="rover_0"):
        flat_env.step(actions)
    with pytest.raises(ValueError, match="rover_9"):
        flat_env.observation_space("rover_9")


def test_stepping_without_live_agents_raises_and_close_twice_is_fine():
    env = rescue_env.parallel_env(max_cycles=2, **FAST)
    with pytest.raises(RuntimeError, match="reset"):
        env.step({})
    env.reset(seed=0)
    for _ in range(2):
        _, _, terms, truncs, infos = env.step(zero_actions(env))
    assert all(truncs.values()) and env.agents == []
    with pytest.raises(RuntimeError, match="no live agents"):
        env.step({})
    env.close()
    env.close()


def test_bad_configuration_is_rejected():
    with pytest.raises(ValueError, match="num_rovers"):
        rescue_env.parallel_env(num_rovers=1)
    with pytest.raises(ValueError, match="no_such_field"):
        rescue_env.parallel_env(no_such_field=3)
    with pytest.raises(ValueError, match="render_mode"):
        rescue_env.parallel_env(render_mode="ascii")
    env = rescue_env.parallel_env(**FAST)
    with pytest.raises(ValueError, match="start"):
        env.reset(seed=0, options={"start": "anywhere"})
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=-1)
    env.close()


def test_unknown_reset_options_raise_except_the_checkers_probe(flat_env):
    with pytest.raises(ValueError, match=r"\['vicitm'\]") as caught:
        flat_env.reset(seed=0, options={"vicitm": "rover_1"})
    assert "\x1b" not in str(caught.value)  # no terminal colour codes in messages
    flat_env.reset(seed=0, options={"options": 1})  # what PettingZoo's api tests pass


def test_three_rovers_and_mixed_reference_sensors():
    env = rescue_env.parallel_env(
        num_rovers=3, reference_sensors=("tracker", "vo", "tracker"), max_cycles=5, **FAST
    )
    obs, infos = env.reset(seed=0)
    assert sorted(obs) == ["rover_0", "rover_1", "rover_2"]
    for _ in range(5):
        obs, *_ = env.step(zero_actions(env))
    assert all(env.observation_space(a).contains(o) for a, o in obs.items())
    env.close()


def test_height_patch_sees_obstacles_in_the_own_frame():
    from rescue_env.sim.height_patch import HeightPatch
    from rescue_env.sim.terrain import Obstacle, Terrain, TerrainConfig, rectangle_footprint

    ground = np.zeros((41, 41))
    ground[25:, :] = 0.05  # a step up beyond x = 0.5 m
    rock = Obstacle("rock", (0.0, 0.9), 0.2, 0.3, rectangle_footprint((0.0, 0.9), 0.3, 0.3, 0.0))
    terrain = Terrain(TerrainConfig(kind="flat"), -1, ground, (-2.0, -2.0), 0.1, [rock])
    patch = HeightPatch(terrain, 7, 0.3)
    grid = patch.sample(0.0, 0.0, 0.0).reshape(
        7, 7
    )  # [i along x (behind -> ahead), j along y (right -> left)]
    assert grid[6, 3] == pytest.approx(0.05) and grid[0, 3] == pytest.approx(0.0)
    assert grid[3, 6] == pytest.approx(0.3)  # the rock 0.9 m to the left
    # Turned to face +y, the rock is straight ahead and the step is on the right.
    turned = patch.sample(0.0, 0.0, np.pi / 2).reshape(7, 7)
    assert turned[6, 3] == pytest.approx(0.3) and turned[3, 0] == pytest.approx(0.05)
    both = patch.sample_many(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, np.pi / 2]]))
    np.testing.assert_allclose(both, [grid.ravel(), turned.ravel()])


@pytest.mark.parametrize("detector", ["hmm", "paper", "authors"])
def test_every_detector_choice_runs(detector):
    env = rescue_env.parallel_env(detector=detector, max_cycles=3, **FAST)
    obs, infos = env.reset(seed=0)
    for _ in range(3):
        obs, _, _, _, infos = env.step(zero_actions(env))
    assert all(0.0 <= infos[a]["p_entrapped"] <= 1.0 for a in infos)
    env.close()


def test_the_config_mapping_rllib_passes_first_is_taken_as_fields():
    from rescue_env.envs.mission_env import RoverRescueEnv

    env = RoverRescueEnv({"terrain": "flat", "fidelity": "fast"})
    assert env.config.terrain == "flat" and env.config.fidelity == "fast" and env.render_mode is None
    env.close()
    with pytest.raises(TypeError):
        RoverRescueEnv(None, "rgb_array")  # render_mode is keyword-only
