"""Several victims in the mission environment: reset options, the hazards in the world, whole rescues."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

import rescue_env
from agents.scripted import ScriptedTeam
from agents.scripted.episode import run_episode, summarize

FAST = dict(fidelity="fast", settle_s=0.1)


@pytest.fixture(scope="module")
def env():
    env = rescue_env.parallel_env(scenario="high_centered", num_rovers=3, num_victims=2, **FAST)
    yield env
    env.close()


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"victims": ("rover_1", "rover_1")}, "reset(options).victims names 'rover_1' twice"),
        ({"victims": ("rover_1", "rover_9")}, "reset(options).victims must name rovers of"),
        ({"victims": "rover_1"}, "reset(options).victims must be a sequence, got 'rover_1'"),
        ({"victims": ("rover_0", "rover_1", "rover_2")}, "at most num_rovers - 1 = 2 victims"),
        ({"victim": "rover_1", "victims": ("rover_2",)}, "reset options 'victim' ('rover_1') and 'victims'"),
        ({"victim": "rover_7"}, "reset(options).victim must be None or one of"),
    ],
)
def test_bad_victim_options_name_the_option_and_value(env, options, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        env.reset(seed=0, options=options)


def test_every_hazard_is_built_in_its_victims_lane_where_the_layout_says(env):
    cases = (
        (0, None, None),
        (1, {"victim": "rover_1"}, "rover_1"),
        (2, {"victims": ("rover_2", "rover_0")}, "rover_2"),
    )
    for seed, options, first in cases:
        env.reset(seed=seed, options=options)
        layout = env.unwrapped.layout
        assert len(layout.victims) == 2 and len(set(layout.victims)) == 2
        assert first is None or layout.victims[0] == first
        world = env.unwrapped.world
        assert len(world.hazards) == 2 and len(set(world.hazard_body_ids)) == 2
        for name, placement, hazard in zip(layout.victims, layout.hazards, world.hazards, strict=True):
            assert hazard.position_m == placement.position_m and hazard.yaw_rad == placement.yaw_rad
            lane_y = layout.routes[layout.agents.index(name)][0, 1]
            assert placement.position_m[1] == pytest.approx(lane_y)
            # The body stands where the layout put it, and the prior map holds its obstacle.
            body_xy = env.unwrapped.sim.client.getBasePositionAndOrientation(
                world.hazard_body_ids[layout.hazards.index(placement)]
            )[0][:2]
            assert math.dist(body_xy, placement.position_m) < 1.5
            centres = [ob.center_m for ob in env.unwrapped.known_map()["obstacles"]]
            assert any(math.dist(c, placement.position_m) < 1e-6 for c in centres)


def test_one_victim_builds_one_hazard_as_before():
    env = rescue_env.parallel_env(scenario="jiggling", num_rovers=3, **FAST)
    env.reset(seed=3, options={"victim": "rover_2"})
    world, layout = env.unwrapped.world, env.unwrapped.layout
    assert layout.victims == ("rover_2",) and world.hazards == (world.hazard,)
    assert world.hazard.position_m == layout.hazard.position_m
    assert env.unwrapped.mission.rescued == set()
    env.close()


def _trace(env, seed: int, steps: int) -> np.ndarray:
    obs, _ = env.reset(seed=seed)
    team = ScriptedTeam.for_env(env)
    team.reset(env.known_map())
    rows = []
    for _ in range(steps):
        obs, rewards, *_ = env.step(team.act(obs))
        rows.append(np.concatenate([obs[a] for a in env.possible_agents]))
    return np.array(rows)


def test_the_same_seed_gives_the_same_two_victim_episode(env):
    first = _trace(env, 5, 200)  # 20 s: both victims stuck, their SOS answered or pending
    np.testing.assert_array_equal(first, _trace(env, 5, 200))


# About 10 s (3 rovers) and 15 s (4 rovers) of wall time each on the 2-core machine.
@pytest.mark.parametrize(("scenario", "num_rovers"), [("high_centered", 3), ("jiggling", 4)])
def test_the_scripted_team_frees_two_victims(scenario, num_rovers):
    # The settings of bench_robustness.py's "two victims" rows, on their first seed.
    env = rescue_env.parallel_env(
        scenario=scenario, num_rovers=num_rovers, num_victims=2, max_cycles=3600, fidelity="fast"
    )
    team = ScriptedTeam.for_env(env)
    record = run_episode(env, team, 6100, {"victim": "rover_1"}, record_truth=False)
    env.close()
    summary = summarize(record)
    assert summary["success"], summary["failure_reason"]
    assert summary["victims_freed"] == 2 and [v["victim"] for v in summary["victims"]] == list(record.victims)
    for victim in summary["victims"]:
        assert victim["freed"] and victim["time_to_free_s"] > 0
        assert victim["rescuer"] not in (None, victim["victim"])
    assert summary["false_sos"] == 0
