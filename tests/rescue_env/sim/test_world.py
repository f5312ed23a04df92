"""The world's read path and contact test give what the general PyBullet scans give."""

from __future__ import annotations

import math

import numpy as np
import pytest

import rescue_env
from rescue_env.sim import world as world_module
from rescue_env.sim.terrain import TerrainConfig
from rescue_env.sim.world import RESTING_NORMAL_Z, STATE_WIDTH, Scene, World


def _collisions_by_full_scan(world: World) -> np.ndarray:
    """Every contact of every rover, one by one: the rule of ``World.collisions`` as first written."""
    resting_normal_z = world_module.RESTING_NORMAL_Z
    rover_ids = {r.body_id for r in world.rovers}
    obstacle_ids = {ob.body_id for ob in world.terrain.obstacles if ob.body_id >= 0}
    out = np.zeros(world.n, dtype=bool)
    for i, rover in enumerate(world.rovers):
        for cp in world.sim.get_contact_points(bodyA=rover.body_id):
            other = cp[2]
            if other == rover.body_id:
                continue
            if other in rover_ids or (
                other in obstacle_ids and cp[3] == -1 and abs(cp[7][2]) < resting_normal_z
            ):
                out[i] = True
                break
    return out


def _drive(env, steps: int, actions) -> list[tuple[np.ndarray, np.ndarray]]:
    pairs = []
    for _ in range(steps):
        env.step(actions())
        pairs.append((env.world.collisions(), _collisions_by_full_scan(env.world)))
    return pairs


@pytest.mark.parametrize("resting_normal_z", [RESTING_NORMAL_Z, 0.9])
def test_a_chassis_against_a_boulder_collides_unless_it_rests_on_it(monkeypatch, resting_normal_z):
    # The boulder's flank meets the chassis at about 45 degrees: resting at the shipped threshold,
    # a hit at a stricter one.
    monkeypatch.setattr(world_module, "RESTING_NORMAL_Z", resting_normal_z)
    with World(["rover_0", "rover_1"]) as world:
        world.reset(Scene(TerrainConfig(kind="rocky", boulder_count=6), 4), [((0, 0), 0), ((0, 3), 0)], 0)
        boulders = [ob for ob in world.terrain.obstacles if ob.body_id >= 0 and ob.kind == "boulder"]
        target = max(boulders, key=lambda ob: ob.height_m)
        (x, y), r = target.center_m, target.radius_m
        world.reset(world._scene, [((x - r - 0.7, y), 0.0), ((x - r - 0.7, y + 3.0), 0.0)], 20)
        hits = []
        for _ in range(40):
            for rover in world.rovers:
                rover.command(1.0, 0.0)
            world.sim.step(20)
            fast, scan = world.collisions(), _collisions_by_full_scan(world)
            assert fast.tolist() == scan.tolist()
            hits.append(scan[0])
        touching = world.sim.get_contact_points(bodyA=world.rovers[0].body_id, bodyB=target.body_id)
    assert [cp[3] for cp in touching].count(-1) > 0
    assert any(hits) == (resting_normal_z > RESTING_NORMAL_Z)


@pytest.mark.parametrize("scenario", ["rocky", "high_centered"])
def test_collisions_equal_the_full_contact_scan(scenario):
    env = rescue_env.parallel_env(scenario=scenario, fidelity="fast", num_rovers=3)
    env.reset(seed=3)
    rng = np.random.default_rng(3)

    def random_actions():
        return {a: np.array([rng.uniform(0.3, 1), rng.uniform(-1, 1), 0.0], np.float32) for a in env.agents}

    pairs = _drive(env, 300, random_actions)
    # Two rovers backed into each other: a rover-rover contact.
    env.reset(seed=3, options={"start": "behind_victim", "scenario": "high_centered"})
    pairs += _drive(env, 60, lambda: {a: np.array([-1.0, 0.0, 0.0], np.float32) for a in env.agents})
    env.close()
    for fast, scan in pairs:
        assert fast.dtype == bool and fast.tolist() == scan.tolist()
    hits = np.array([scan for _, scan in pairs])
    assert hits.any() and not hits.all()


def test_advance_reads_velocities_at_the_last_tick_only_without_truth_at_every_tick():
    env = rescue_env.parallel_env(scenario="rocky", fidelity="fast")
    env.reset(seed=1)
    world = env.world
    env.step({a: np.array([1.0, 0.3, 0.0], np.float32) for a in env.agents})
    times = [env.sim_time_s + 0.02 * k for k in range(1, 6)]
    window = world.advance(times, 1)
    assert window.states.shape == (5, 2, STATE_WIDTH) and window.truth is None
    assert np.isnan(window.states[:-1, :, 13:]).all()
    assert np.isfinite(window.states[:, :, :13]).all() and np.isfinite(window.states[-1]).all()
    now = np.empty((2, STATE_WIDTH))
    world.read_into(now)
    assert now.tobytes() == window.states[-1].tobytes()
    assert world.read_state().position_m.tobytes() == now[:, 6:9].tobytes()
    env.close()


def test_read_values_without_velocities_leaves_them_nan():
    env = rescue_env.parallel_env(scenario="flat", fidelity="fast")
    env.reset(seed=0)
    full, partial = env.world.read_values(), env.world.read_values(velocities=False)
    rows, part = np.reshape(full, (2, STATE_WIDTH)), np.reshape(partial, (2, STATE_WIDTH))
    assert rows[:, :13].tobytes() == part[:, :13].tobytes()
    assert all(math.isnan(x) for x in part[:, 13:].ravel())
    env.close()
