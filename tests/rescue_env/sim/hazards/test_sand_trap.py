"""The sand trap: it holds the rover on its spinning, jiggling wheels, the victim cannot free itself, a
moderate tow does; its numpy description and height profile match the built hollow."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rescue_env.sim.bullet import Sim
from rescue_env.sim.hazards import MAX_SAND_SLOPE_DEG, SandTrap
from rescue_env.sim.terrain import TerrainConfig, build_terrain
from tests.rescue_env.sim.hazards.harness import (
    FAST_SEEDS,
    SLOW_SEEDS,
    TOW_N,
    Approach,
    _top,
    assert_entrapped,
    assert_height_matches_the_built_surface,
    many_seeds_failures,
    own_attempt,
    tow,
)


@pytest.mark.parametrize("seed", FAST_SEEDS)
def test_sand_trap_entraps_the_rover_on_its_wheels(approaches, seed):
    run = approaches[("sand_trap", seed)]
    assert_entrapped(run)
    assert float(np.mean(run.window.belly)) < 0.1  # not high-centred: the wheels carry it
    # In the hollow: past the lip's foot, short of the bank.
    trap = run.hazard
    x = run.rover.read_base()[0][0] - trap.position_m[0]
    assert -trap.floor_length_m < x < 0.0


def test_sand_trap_jiggles_more_than_the_ridge(approaches):
    # Measured over the same window: the trapped rover's lugs keep kicking a body that rests on its
    # wheels; the high-centred one's wheels spin in the air.
    def rms(run: Approach, part: str) -> float:
        return float(np.sqrt(np.mean(np.square(getattr(run.window, part)))))

    for part in ("v", "w"):
        ridge = max(rms(approaches[("ridge", s)], part) for s in FAST_SEEDS)
        trap = min(rms(approaches[("sand_trap", s)], part) for s in FAST_SEEDS)
        assert trap > 3 * ridge + 1e-3, (part, trap, ridge)


@pytest.mark.parametrize("attempt", ["reverse", "rocking"])
def test_the_victim_cannot_free_itself(approaches, attempt):
    stuck = [seed for seed in FAST_SEEDS if not own_attempt(approaches[("sand_trap", seed)], attempt)]
    assert stuck == list(FAST_SEEDS)


@pytest.mark.parametrize("wheels", ["idle", "reverse"])
def test_a_tow_of_45_newtons_frees_the_victim(approaches, wheels):
    free = [seed for seed in FAST_SEEDS if tow(approaches[("sand_trap", seed)], TOW_N, wheels)]
    assert free == list(FAST_SEEDS)
    assert not approaches[("sand_trap", FAST_SEEDS[-1])].rover.is_flipped()


def test_a_weak_pull_does_not_free_the_victim(approaches):
    # The hazard holds against small disturbances: the rescue needs a real tow.
    assert not tow(approaches[("sand_trap", 0)], 5.0, "reverse")


@pytest.mark.slow
def test_over_20_seeds_entrapped_unescapable_and_towable():
    failures = many_seeds_failures("sand_trap", "reverse")
    assert all(len(seeds) <= 0.05 * len(SLOW_SEEDS) for seeds in failures.values()), failures


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"half_width_m": -0.4}, "half_width_m"),
        ({"mouth_half_width_m": 0.2}, "mouth_half_width_m"),
        ({"friction": 1.5}, "friction"),
        ({"rim_friction": math.nan}, "rim_friction"),
        ({"floor_height_m": 0.5}, "floor_height_m"),
        ({"wall_slope_deg": 85.0}, "wall_slope_deg"),
        ({"back_wall_slope_deg": 0.0}, "back_wall_slope_deg"),
        ({"floor_length_m": 2.0}, "channel_length_m"),
        ({"sand_damping_n_s_per_m": 0.0}, "sand_damping_n_s_per_m"),
        ({"position_m": (0.0, math.inf)}, "position_m"),
        ({"yaw_rad": "north"}, "yaw_rad"),
    ],
)
def test_bad_sand_trap_config_is_rejected_naming_the_field(kwargs, field):
    with pytest.raises(ValueError, match=f"SandTrap.{field}"):
        SandTrap(**kwargs)


def test_sand_slopes_stop_short_of_vertical():
    assert SandTrap(wall_slope_deg=MAX_SAND_SLOPE_DEG - 1, friction=0.2).wall_slope_deg == 84.0
    with pytest.raises(ValueError, match="lip_slope_deg"):
        SandTrap(lip_slope_deg=MAX_SAND_SLOPE_DEG)


def test_sand_trap_geometry_matches_its_description():
    with Sim() as sim:
        terrain = build_terrain(sim, TerrainConfig(kind="flat"))
        trap = SandTrap(position_m=(-3.0, 0.0))
        ob = trap.build(sim, terrain, name="trap")
        parts = {name.split("/")[-1]: body for name, body in sim.bodies.items() if name.startswith("trap")}
        assert set(parts) == {"trap", "rim", "lip", "back", "side-1", "side+1"}
        assert ob.body_id == parts["trap"] == sim.body("trap")
        friction = {name: sim.client.getDynamicsInfo(body, -1)[1] for name, body in parts.items()}
        assert friction.pop("rim") == pytest.approx(trap.rim_friction)
        assert all(f == pytest.approx(trap.friction) for f in friction.values())
        margin = 1e-3
        lip_foot = -3.0 - trap.floor_length_m
        rock_edge = lip_foot - trap.lip_run_m - trap.lip_top_m
        # Sand floor, the sand strip and the rock rim at rim height, the ramp half-way up, the bank.
        assert _top(sim, -3.3, 0.0) == (pytest.approx(trap.floor_height_m + margin, abs=1e-3), parts["trap"])
        assert _top(sim, rock_edge + 0.03, 0.2) == (
            pytest.approx(trap.wall_height_m + margin, abs=1e-3),
            parts["lip"],
        )
        assert _top(sim, rock_edge - 0.1, -0.2) == (
            pytest.approx(trap.wall_height_m + margin, abs=1e-3),
            parts["rim"],
        )
        ramp_mid = -3.0 - trap.channel_length_m + trap.ramp_run_m / 2
        assert _top(sim, ramp_mid, 0.0)[0] == pytest.approx(trap.wall_height_m / 2 + margin, abs=2e-3)
        assert _top(sim, -3.0 + 0.1, 0.0) == (
            pytest.approx(trap.back_wall_height_m + margin, abs=1e-3),
            parts["back"],
        )
        side_top = trap.half_width_m + trap.wall_run_m + trap.wall_top_m / 2
        assert _top(sim, -3.4, side_top) == (
            pytest.approx(trap.wall_height_m + margin, abs=1e-3),
            parts["side+1"],
        )
        # The lip is steeper than sand's traction allows climbing, and higher than the ground clearance.
        assert math.tan(math.radians(trap.lip_slope_deg)) > 3 * trap.friction
        assert trap.wall_height_m - trap.floor_height_m > 0.05


def test_height_above_ground_matches_the_built_surface():
    assert_height_matches_the_built_surface(SandTrap(position_m=(-2.0, 1.0), yaw_rad=-0.3))


def closure_profile(hazard: SandTrap):
    """The height profile the env built for the height patch before ``profile_at`` (the closure of
    ``rescue_env.envs.scene.hazard_profile``), operation for operation."""
    c, s = math.cos(hazard.yaw_rad), math.sin(hazard.yaw_rad)
    x0, y0 = hazard.position_m
    u0, u1, vh = hazard._extent_local

    def profile(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        u = c * (x - x0) + s * (y - y0)
        v = -s * (x - x0) + c * (y - y0)
        inside = (u >= u0) & (u <= u1) & (np.abs(v) <= vh)
        out = np.zeros(inside.shape)
        if inside.any():
            out[inside] = hazard.local_profile_m(u[inside], v[inside])
        return out

    return profile


@pytest.mark.parametrize(
    "trap",
    [
        SandTrap(position_m=(2.6, 0.0)),
        SandTrap(position_m=(-2.0, 1.0), yaw_rad=-0.3),
        SandTrap(position_m=(4.1, -0.7), yaw_rad=2.9, mouth_half_width_m=0.55),
    ],
    ids=["straight", "yawed", "tapered"],
)
def test_profile_at_is_the_envs_closure_bit_for_bit(trap):
    references = [closure_profile(trap)]
    rng = np.random.default_rng(11)
    x0, y0 = trap.position_m
    touched = 0
    for shape in ((2, 50), (7, 65), (1,)):
        for _ in range(40):
            x = x0 + rng.normal(0.0, 1.5, shape)
            y = y0 + rng.normal(0.0, 1.0, shape)
            got = trap.profile_at(x, y)
            assert got.dtype == np.float64 and got.shape == shape
            for reference in references:
                assert got.tobytes() == reference(x, y).tobytes()
            touched += int(np.count_nonzero(got))
    assert touched > 100  # the points do reach the trap's surface


def test_profile_at_is_the_surface_height_and_zero_off_the_footprint():
    trap = SandTrap(position_m=(-2.0, 1.0), yaw_rad=-0.3)
    assert trap.has_profile
    rng = np.random.default_rng(2)
    pts = np.array(trap.footprint_m())
    lo, hi = pts.min(axis=0) - 0.5, pts.max(axis=0) + 0.5
    x, y = rng.uniform(lo[0], hi[0], 400), rng.uniform(lo[1], hi[1], 400)
    np.testing.assert_array_equal(trap.profile_at(x, y), trap.height_above_ground_m(x, y))
    assert trap.profile_at(1e3, -1e3) == 0.0 and trap.profile_at(1e3, -1e3).shape == ()
    floor = trap.profile_at(-2.0 - 0.3 * math.cos(-0.3), 1.0 - 0.3 * math.sin(-0.3))
    assert floor == pytest.approx(trap.floor_height_m)


def test_profile_at_is_evaluated_only_inside_but_equals_the_full_evaluation():
    hazard = SandTrap(position_m=(3.4, 0.1), yaw_rad=0.04)
    profile = hazard.profile_at
    c, s = math.cos(hazard.yaw_rad), math.sin(hazard.yaw_rad)
    x0, y0 = hazard.position_m
    u0, u1, vh = hazard._extent_local
    rng = np.random.default_rng(3)
    for _ in range(50):
        x = x0 + rng.normal(0, 1.5, (2, 50))
        y = y0 + rng.normal(0, 1.0, (2, 50))
        u = c * (x - x0) + s * (y - y0)
        v = -s * (x - x0) + c * (y - y0)
        inside = (u >= u0) & (u <= u1) & (np.abs(v) <= vh)
        full = np.where(inside, hazard.local_profile_m(u, v), 0.0)
        assert profile(x, y).tobytes() == full.tobytes()
