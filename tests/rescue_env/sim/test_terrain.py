"""Ground: configuration checks, the numpy description matches the physics, rocky is drivable but bumpy."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from rescue_env.sim.bullet import Sim
from rescue_env.sim.rover import Rover
from rescue_env.sim.terrain import Obstacle, TerrainConfig, build_terrain, rectangle_footprint


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"kind": "lava"}, "kind"),
        ({"friction": -0.5}, "friction"),
        ({"friction": math.nan}, "friction"),
        ({"cell_m": 0.0}, "cell_m"),
        ({"size_m": (0.1, 10.0)}, "size_m"),
        ({"center_m": (math.inf, 0.0)}, "center_m"),
        ({"rock_radius_m": (0.2, 0.1)}, "rock_radius_m"),
        ({"rock_protrusion_m": (0.0, 0.02)}, "rock_protrusion_m"),
        ({"boulder_count": -1}, "boulder_count"),
        ({"keep_clear": ((0.0, 0.0, -1.0),)}, "keep_clear"),
        ({"clear_segments": ((0.0, 0.0, 1.0, 1.0),)}, "clear_segments"),
        ({"undulation_length_m": math.nan}, "undulation_length_m"),
        ({"level_blend_m": 0.0}, "level_blend_m"),
    ],
)
def test_bad_config_is_rejected_naming_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        TerrainConfig(**kwargs)


def test_flat_ground_is_zero_everywhere(sim):
    terrain = build_terrain(sim, TerrainConfig(kind="flat"))
    assert sim.body("terrain") == terrain.body_id
    h = terrain.height_at(np.array([[0.0, 5.0], [-300.0, 1e4]]), 2.0)
    assert h.shape == (2, 2) and not np.any(h)
    with pytest.raises(ValueError, match="finite"):
        terrain.height_at(math.nan, 0.0)


@pytest.fixture(scope="module")
def rocky():
    sim = Sim()
    config = TerrainConfig(
        kind="rocky", keep_clear=((0.0, 0.0, 1.0),), boulder_count=6, clear_segments=((-5, 2, 5, 2, 0.6),)
    )
    terrain = build_terrain(sim, config, seed=7)
    yield sim, terrain
    sim.close()


def test_height_at_matches_the_physics_heightfield(rocky):
    sim, terrain = rocky
    rng = np.random.default_rng(0)
    xs, ys = rng.uniform(-5.5, 5.5, 200), rng.uniform(-5.5, 5.5, 200)
    hits = sim.client.rayTestBatch(
        [(x, y, 2.0) for x, y in zip(xs, ys, strict=True)],
        [(x, y, -2.0) for x, y in zip(xs, ys, strict=True)],
    )
    on_ground = [(h[3][2], x, y) for h, x, y in zip(hits, xs, ys, strict=True) if h[0] == terrain.body_id]
    assert len(on_ground) > 150  # the rest hit rocks
    z, x, y = (np.array(v) for v in zip(*on_ground, strict=True))
    # Bilinear against Bullet's two triangles per cell: within a millimetre or two.
    np.testing.assert_allclose(terrain.height_at(x, y), z, atol=2.5e-3)
    # Grid vertices are exact.
    i, j = 19, 41
    gx, gy = terrain.origin_m[0] + i * terrain.cell_m, terrain.origin_m[1] + j * terrain.cell_m
    assert terrain.height_at(gx, gy) == pytest.approx(terrain.heights_m[i, j], abs=1e-12)


def test_rocky_relief_has_the_configured_scale(rocky):
    _, terrain = rocky
    cfg = terrain.config
    assert terrain.heights_m.shape == cfg.grid_shape
    assert terrain.cell_m == cfg.cell_m
    expected = math.hypot(cfg.undulation_std_m, cfg.roughness_std_m)
    assert float(terrain.heights_m.std()) == pytest.approx(expected, rel=0.05)
    x0, x1, y0, y1 = terrain.extent_m
    assert (x1 - x0, y1 - y0) == pytest.approx(cfg.size_m)
    with pytest.raises(ValueError):
        terrain.heights_m[0, 0] = 1.0  # read-only


def test_rocks_sit_where_the_obstacle_list_says(rocky):
    sim, terrain = rocky
    rocks = [o for o in terrain.obstacles if o.kind == "rock"]
    boulders = [o for o in terrain.obstacles if o.kind == "boulder"]
    assert len(rocks) > 30 and 0 < len(boulders) <= 6
    lo, hi = terrain.config.rock_protrusion_m
    for rock in rocks[:20]:
        x, y = rock.center_m
        hit = sim.client.rayTest((x, y, 2.0), (x, y, -2.0))[0]
        assert hit[0] == rock.body_id
        top = hit[3][2] - terrain.height_at(x, y)
        assert lo * 0.5 <= top <= hi + 0.01
        assert not rock.blocking
    assert all(o.blocking for o in boulders)
    for o in terrain.obstacles:
        assert math.hypot(*o.center_m) >= 1.0  # keep_clear honoured
    for b in boulders:
        assert abs(b.center_m[1] - 2.0) >= 0.6  # off the clear segment
    assert all(sim.bodies[name] for name in sim.bodies if name.startswith(("rock_", "boulder_")))


def test_same_seed_same_ground_other_seed_other_ground():
    def describe(seed: int):
        with Sim() as sim:
            t = build_terrain(sim, TerrainConfig(kind="rocky", size_m=(4.0, 4.0)), seed=seed)
            return t.heights_m.copy(), [(o.center_m, o.radius_m, o.height_m) for o in t.obstacles]

    h0, o0 = describe(3)
    h1, o1 = describe(3)
    h2, o2 = describe(4)
    np.testing.assert_array_equal(h0, h1)
    assert o0 == o1
    assert not np.array_equal(h0, h2)


def _drive_straight(sim: Sim, terrain, seconds: float) -> tuple[float, float, float]:
    rover = Rover(sim, "rover_0", position_m=(-4.0, 0.0, terrain.max_height_near(-4.0, 0.0, 0.5)))
    rover.command(rover.config.nominal_throttle, 0.0)
    rates, belly = [], []
    for _ in range(round(seconds * 100)):
        sim.step(2)
        rates.append(rover.read_base()[3])
        belly.append(rover.belly_load_fraction())
    travelled = rover.read_base()[0][0] + 4.0
    return travelled, float(np.std(np.array(rates)[:, :2])), max(belly)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rocky_ground_is_drivable_but_shakes_the_body(seed):
    seconds = 8.0
    with Sim() as sim:
        terrain = build_terrain(sim, TerrainConfig(kind="rocky", keep_clear=((-4.0, 0.0, 0.6),)), seed=seed)
        travelled, roll_pitch_std, belly = _drive_straight(sim, terrain, seconds)
    with Sim() as sim:
        flat_travelled, flat_std, _ = _drive_straight(
            sim, build_terrain(sim, TerrainConfig(kind="flat")), seconds
        )
    nominal = 0.25 * seconds
    assert travelled > 0.85 * nominal  # not stuck, not even slowed much
    assert flat_travelled > 0.9 * nominal
    assert belly < 0.3  # never rests on its belly
    assert roll_pitch_std > 3 * flat_std  # the rocks and bumps do reach the sensors


def test_keep_clear_circles_are_levelled_and_blend_back_into_the_relief():
    zones = ((-2.0, 0.0, 0.8), (3.0, 1.0, 1.0))
    levelled = TerrainConfig(kind="rocky", size_m=(10.0, 6.0), keep_clear=zones)
    with Sim() as a, Sim() as b:
        flat = build_terrain(a, levelled, seed=4)
        rough = build_terrain(b, replace(levelled, level_keep_clear=False), seed=4)
    blend = levelled.level_blend_m
    for x, y, r in zones:
        a_ = np.linspace(0, 2 * math.pi, 16, endpoint=False)
        inside = flat.height_at(x + 0.6 * r * np.cos(a_), y + 0.6 * r * np.sin(a_))
        assert np.ptp(inside) < 1e-9  # level
        assert np.ptp(rough.height_at(x + 0.6 * r * np.cos(a_), y + 0.6 * r * np.sin(a_))) > 0.005
        ring = (x + (r + blend + 0.3) * np.cos(a_), y + (r + blend + 0.3) * np.sin(a_))
        np.testing.assert_array_equal(flat.height_at(*ring), rough.height_at(*ring))  # untouched beyond


def test_height_lookups_equal_the_plain_bilinear_formula_bit_for_bit(rocky):
    """height_at and heights_at_points (one gather) against clip + four indexed corners."""
    _, rocky = rocky
    h = rocky.heights_m
    nx, ny = h.shape
    x0, x1, y0, y1 = rocky.extent_m
    rng = np.random.default_rng(3)
    # Points inside and beyond every edge (clamped there), in a (2, 7, 11) stack.
    w = np.stack([rng.uniform(x0 - 1, x1 + 1, (7, 11)), rng.uniform(y0 - 1, y1 + 1, (7, 11))])
    fx = np.clip((w[0] - rocky.origin_m[0]) / rocky.cell_m, 0.0, nx - 1.0)
    fy = np.clip((w[1] - rocky.origin_m[1]) / rocky.cell_m, 0.0, ny - 1.0)
    i, j = np.minimum(np.floor(fx).astype(int), nx - 2), np.minimum(np.floor(fy).astype(int), ny - 2)
    tx, ty = fx - i, fy - j
    expected = (h[i, j] * (1 - tx) + h[i + 1, j] * tx) * (1 - ty) + (
        h[i, j + 1] * (1 - tx) + h[i + 1, j + 1] * tx
    ) * ty
    np.testing.assert_array_equal(rocky.heights_at_points(w), expected)
    np.testing.assert_array_equal(rocky.height_at(w[0], w[1]), expected)
    assert rocky.height_at(w[0, 0, 0], w[1, 0, 0]).shape == ()
    with pytest.raises(ValueError, match="finite"):
        rocky.heights_at_points(np.array([[np.nan], [0.0]]))
    with pytest.raises(ValueError, match="shape"):
        rocky.heights_at_points(np.zeros((3, 4)))


def test_terrain_config_normalises_its_fields_and_obstacles_check_theirs():
    cfg = TerrainConfig(
        kind="rocky", size_m=[4, 6], keep_clear=[[1, 2, 0.5]], clear_segments=[(0, 0, 1, 1, 0.3)]
    )
    assert cfg.size_m == (4.0, 6.0) and cfg.keep_clear == ((1.0, 2.0, 0.5),)
    assert cfg.clear_segments == ((0.0, 0.0, 1.0, 1.0, 0.3),)
    assert cfg.grid_shape == (21, 31)
    with pytest.raises(ValueError, match=r"TerrainConfig\.level_keep_clear"):
        TerrainConfig(level_keep_clear=1)
    with pytest.raises(ValueError, match=r"TerrainConfig\.boulder_count"):
        TerrainConfig(boulder_count=2.0)
    square = rectangle_footprint((0.0, 0.0), 1.0, 1.0, 0.0)
    assert Obstacle("rock", [1, 2], 0.5, 0.1, square).center_m == (1.0, 2.0)
    for kwargs, field in (({"radius_m": 0.0}, "radius_m"), ({"center_m": (0.0,)}, "center_m")):
        args = {
            "kind": "rock",
            "center_m": (0.0, 0.0),
            "radius_m": 0.5,
            "height_m": 0.1,
            "footprint_m": square,
        }
        with pytest.raises(ValueError, match=f"Obstacle.{field}"):
            Obstacle(**{**args, **kwargs})
