"""The high-centring ridge: it strands the rover on its belly with every wheel in the air, the victim cannot
free itself, a moderate tow does; its numpy description matches the built ledge."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rescue_env.sim.bullet import Sim
from rescue_env.sim.hazards import HighCenteringRidge
from rescue_env.sim.rover import Rover
from rescue_env.sim.terrain import TerrainConfig, build_terrain
from tests.rescue_env.sim.hazards.harness import (
    FAST_SEEDS,
    SLOW_SEEDS,
    TOW_N,
    _top,
    assert_entrapped,
    assert_height_matches_the_built_surface,
    build_world,
    many_seeds_failures,
    own_attempt,
    tow,
)


@pytest.mark.parametrize("seed", FAST_SEEDS)
def test_ridge_high_centres_the_rover_with_every_wheel_in_the_air(approaches, seed):
    run = approaches[("ridge", seed)]
    assert_entrapped(run)
    assert float(np.mean(run.window.belly)) > 0.95  # a round ridge carried only 87-99% of the weight
    assert run.rover.wheel_load_fraction() < 0.05
    assert float(np.mean(run.window.planar_speed)) < 0.005


@pytest.mark.parametrize("attempt", ["reverse", "rocking"])
def test_the_victim_cannot_free_itself(approaches, attempt):
    stuck = [seed for seed in FAST_SEEDS if not own_attempt(approaches[("ridge", seed)], attempt)]
    assert stuck == list(FAST_SEEDS)


@pytest.mark.parametrize("wheels", ["braked", "reverse"])
def test_a_tow_of_45_newtons_frees_the_victim(approaches, wheels):
    free = [seed for seed in FAST_SEEDS if tow(approaches[("ridge", seed)], TOW_N, wheels)]
    assert free == list(FAST_SEEDS)
    assert not approaches[("ridge", FAST_SEEDS[-1])].rover.is_flipped()


def test_a_weak_pull_does_not_free_the_victim(approaches):
    # The hazard holds against small disturbances: the rescue needs a real tow.
    assert not tow(approaches[("ridge", 0)], 5.0, "reverse")


def test_a_sideways_tow_frees_the_ridges_victim(approaches):
    assert tow(approaches[("ridge", 1)], TOW_N, "braked", direction_deg=90.0)


@pytest.mark.slow
def test_over_20_seeds_entrapped_unescapable_and_towable():
    failures = many_seeds_failures("ridge", "braked")
    assert all(len(seeds) <= 0.05 * len(SLOW_SEEDS) for seeds in failures.values()), failures


def test_same_seed_is_bit_identical_also_with_interleaved_sims():
    def states(worlds: list, seconds: float = 5.0) -> list[list[tuple]]:
        out: list[list[tuple]] = [[] for _ in worlds]
        for _ in range(round(seconds * 10)):
            for k, (sim, rover) in enumerate(worlds):
                sim.step(20)
                out[k].append(
                    tuple(np.concatenate(rover.read_base())) + tuple(np.concatenate(rover.read_joints()))
                )
        return out

    def world() -> tuple[Sim, Rover]:
        sim, _, rover, _ = build_world("ridge", 3)  # rocky terrain, rover reaches the ledge
        rover.command(rover.config.nominal_throttle, 0.3)
        return sim, rover

    lone = world()
    (reference,) = states([lone])
    lone[0].close()
    pair = [world(), world()]
    first, second = states(pair)
    for sim, _ in pair:
        sim.close()
    assert first == reference
    assert second == reference


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"height_m": 0.0}, "height_m"),
        ({"position_m": (math.nan, 0.0)}, "position_m"),
        ({"position_m": (0.0, 0.0, 0.0)}, "position_m"),
        ({"yaw_rad": math.inf}, "yaw_rad"),
        ({"friction": -1.0}, "friction"),
        ({"top_length_m": 0.4}, "half_base_m"),
        ({"far_face_deg": 95.0}, "far_face_deg"),
        ({"length_m": True}, "length_m"),
    ],
)
def test_bad_ridge_config_is_rejected_naming_the_field(kwargs, field):
    with pytest.raises(ValueError, match=f"HighCenteringRidge.{field}"):
        HighCenteringRidge(**kwargs)


def test_ridge_geometry_matches_its_description():
    with Sim() as sim:
        terrain = build_terrain(sim, TerrainConfig(kind="flat"))
        ridge = HighCenteringRidge(position_m=(1.0, 2.0), yaw_rad=math.pi / 2)  # crossed along +y
        ob = ridge.build(sim, terrain, name="ridge")
        assert terrain.obstacles == (ob,) and sim.body("ridge") == ob.body_id
        near_top = 2.0 - ridge.half_base_m + ridge.near_run_m
        margin = 1e-3  # PyBullet's hull margin
        for y in (near_top + 0.01, near_top + ridge.top_length_m - 0.01):
            assert _top(sim, 1.0, y)[0] == pytest.approx(ridge.height_m + margin, abs=1e-3)
        assert _top(sim, 1.5, near_top + 0.1)[0] == pytest.approx(ridge.height_m + margin, abs=1e-3)
        # Half-way up the near face, and just beyond the foot of the steep far face.
        assert _top(sim, 1.0, 2.0 - ridge.half_base_m + ridge.near_run_m / 2)[0] == pytest.approx(
            ridge.height_m / 2 + margin, abs=2e-3
        )
        assert _top(sim, 1.0, 2.0 + ridge.half_base_m + 0.01)[1] == terrain.body_id
        xs = [p[0] for p in ob.footprint_m]
        assert max(xs) - min(xs) == pytest.approx(ridge.length_m)
        assert 35 < ridge.near_face_deg < 50
        assert sim.client.getDynamicsInfo(ob.body_id, -1)[1] == pytest.approx(ridge.friction)


def test_height_above_ground_matches_the_built_surface():
    assert_height_matches_the_built_surface(HighCenteringRidge(position_m=(0.5, -1.0), yaw_rad=0.4))


def test_the_ridge_is_a_flat_topped_footprint_without_a_profile():
    # The height patch shows the ledge as its obstacle's footprint at its top height.
    ridge = HighCenteringRidge()
    assert not ridge.has_profile and not hasattr(ridge, "profile_at")
    assert ridge.kind == "ridge"
