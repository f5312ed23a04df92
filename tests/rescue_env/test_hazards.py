"""Hazards entrap a rover physically, and a moderate pull frees it again.

A rover drives straight at nominal speed onto each hazard; the seed varies
its lateral offset, heading, the hazard's yaw and position, and the terrain
(even seeds flat, odd seeds rocky). The approach runs once per (hazard,
seed) in a module fixture, which keeps a snapshot of the entrapped state
for the tow tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from rescue_env.hazards import HighCenteringRidge, SandTrap
from rescue_env.rover import Rover
from rescue_env.sim import Sim
from rescue_env.terrain import Terrain, TerrainConfig, build_terrain

SENSOR_HZ = 100.0
APPROACH_S = {"ridge": 9.0, "sand_trap": 22.0}
WINDOW_S = 4.0  # the judged stretch at the end of the approach
FAST_SEEDS = (0, 1, 2, 3)


def make_hazard(kind: str, rng: np.random.Generator) -> HighCenteringRidge | SandTrap:
    yaw = float(rng.uniform(-0.05, 0.05))
    if kind == "ridge":
        return HighCenteringRidge(position_m=(1.0 + float(rng.uniform(-0.1, 0.1)), 0.0), yaw_rad=yaw)
    return SandTrap(position_m=(2.6 + float(rng.uniform(-0.2, 0.2)), 0.0), yaw_rad=yaw)


def build_world(kind: str, seed: int) -> tuple[Sim, Terrain, Rover, HighCenteringRidge | SandTrap]:
    rng = np.random.default_rng(seed)
    hazard = make_hazard(kind, rng)
    sim = Sim()
    terrain_kind = "rocky" if seed % 2 else "flat"
    keep_clear = ((*hazard.position_m, hazard.clear_radius_m), (0.0, 0.0, 0.8))
    terrain = build_terrain(sim, TerrainConfig(kind=terrain_kind, keep_clear=keep_clear), seed=seed)
    hazard.build(sim, terrain)
    y0 = float(rng.uniform(-0.08, 0.08))
    rover = Rover(
        sim,
        "rover_0",
        position_m=(0.0, y0, terrain.max_height_near(0.0, y0, 0.5)),
        yaw_rad=float(rng.uniform(-0.04, 0.04)),
    )
    return sim, terrain, rover, hazard


@dataclass
class Approach:
    """What the rover did over the judged window at the end of its approach."""

    kind: str
    seed: int
    sim: Sim
    rover: Rover
    hazard: HighCenteringRidge | SandTrap
    snapshot: int
    progress_m: float  # net displacement along the hazard's heading over the window
    speed_mps: np.ndarray  # |v| in the plane at the sensor rate
    rms_lin_mps: float  # RMS of the 3D linear velocity
    rms_ang_radps: float  # RMS of the 3D angular velocity
    wheel_speed_ratio: float  # mean measured / commanded wheel speed
    belly_load: float  # mean share of the weight on the chassis


def approach(kind: str, seed: int, duration_s: float | None = None) -> Approach:
    sim, _, rover, hazard = build_world(kind, seed)
    rover.command(rover.config.nominal_throttle, 0.0)
    per_sample = sim.physics.substeps_per(SENSOR_HZ, "SENSOR_HZ")
    duration_s = APPROACH_S[kind] if duration_s is None else duration_s
    sim.step(round((duration_s - WINDOW_S) * sim.physics.rate_hz))
    heading = np.array([math.cos(hazard.yaw_rad), math.sin(hazard.yaw_rad)])
    start = rover.read_base()[0][:2]
    speed, lin, ang, wheels, belly = [], [], [], [], []
    for _ in range(round(WINDOW_S * SENSOR_HZ)):
        sim.step(per_sample)
        _, _, v, w = rover.read_base()
        speed.append(np.hypot(v[0], v[1]))
        lin.append(v)
        ang.append(w)
        wheels.append(rover.read_joints()[1])
        belly.append(rover.belly_load_fraction())
    end = rover.read_base()[0][:2]
    ratio = np.mean(np.array(wheels) / rover.wheel_speed_targets_radps)
    return Approach(
        kind=kind,
        seed=seed,
        sim=sim,
        rover=rover,
        hazard=hazard,
        snapshot=sim.save_snapshot(),
        progress_m=float(np.dot(end - start, heading)),
        speed_mps=np.array(speed),
        rms_lin_mps=float(np.sqrt(np.mean(np.square(lin)))),
        rms_ang_radps=float(np.sqrt(np.mean(np.square(ang)))),
        wheel_speed_ratio=float(ratio),
        belly_load=float(np.mean(belly)),
    )


@pytest.fixture(scope="module")
def approaches():
    runs = {(kind, seed): approach(kind, seed) for kind in APPROACH_S for seed in FAST_SEEDS}
    yield runs
    for run in runs.values():
        run.sim.close()


def assert_entrapped(run: Approach) -> None:
    """Wheels turning at the command, body going nowhere (the ground-truth picture)."""
    where = f"{run.kind} seed {run.seed}"
    assert run.wheel_speed_ratio == pytest.approx(1.0, abs=0.1), where
    assert abs(run.progress_m) < 0.04, where
    assert float(np.mean(run.speed_mps)) < 0.035, where
    assert not run.rover.is_flipped(), where


@pytest.mark.parametrize("seed", FAST_SEEDS)
def test_ridge_high_centres_the_rover(approaches, seed):
    run = approaches[("ridge", seed)]
    assert_entrapped(run)
    # The belly carries most of the weight and the body barely creeps.
    assert run.belly_load > 0.6
    assert float(np.mean(run.speed_mps)) < 0.01  # creeps below 0.01 m/s, as in REFERENCE.md §4


@pytest.mark.parametrize("seed", FAST_SEEDS)
def test_sand_trap_entraps_on_the_wheels(approaches, seed):
    run = approaches[("sand_trap", seed)]
    assert_entrapped(run)
    assert run.belly_load < 0.1  # not high-centred: the wheels carry the rover
    assert run.rover.read_base()[0][0] > run.hazard.position_m[0] - 0.6  # against the back wall


def test_sand_trap_jiggles_more_than_the_ridge(approaches):
    # Measured over the same window: the trapped rover's treads keep kicking a
    # body that rests on its wheels, the high-centred one's barely touch ground.
    ridge = [approaches[("ridge", s)] for s in FAST_SEEDS]
    trap = [approaches[("sand_trap", s)] for s in FAST_SEEDS]

    def median(runs: list[Approach], metric) -> float:
        return float(np.median([metric(r) for r in runs]))

    def mean_speed(r: Approach) -> float:
        return float(np.mean(r.speed_mps))

    assert median(trap, mean_speed) > 1.6 * median(ridge, mean_speed)
    assert median(trap, lambda r: r.rms_lin_mps) > 1.5 * median(ridge, lambda r: r.rms_lin_mps)
    assert median(trap, lambda r: r.rms_ang_radps) > 1.2 * median(ridge, lambda r: r.rms_ang_radps)
    # Every trapped run moves more than the stillest high-centred one.
    assert min(mean_speed(r) for r in trap) > min(mean_speed(r) for r in ridge)


def pull(run: Approach, force_n: float, direction_deg: float, seconds: float = 3.0) -> np.ndarray:
    """Restore the entrapped state, stop the wheels, pull the base; returns the displacement."""
    sim, rover = run.sim, run.rover
    sim.restore_snapshot(run.snapshot)
    rover.command(0.0, 0.0)  # the victim holds its wheels; the tow does the work
    a = run.hazard.yaw_rad + math.radians(direction_deg)
    force = (force_n * math.cos(a), force_n * math.sin(a), 0.0)
    start = rover.read_base()[0]
    for _ in range(round(seconds * sim.physics.rate_hz)):
        # External forces last one physics step.
        sim.apply_external_force(
            rover.body_id, -1, force, rover.read_base()[0].tolist(), sim.client.WORLD_FRAME
        )
        sim.step(1)
    sim.step(round(1.0 * sim.physics.rate_hz))
    return rover.read_base()[0] - start


@pytest.mark.parametrize("kind", ["ridge", "sand_trap"])
@pytest.mark.parametrize("direction_deg", [180.0, 90.0])
def test_a_moderate_pull_frees_the_victim(approaches, kind, direction_deg):
    run = approaches[(kind, 1)]
    moved = pull(run, 45.0, direction_deg)
    a = run.hazard.yaw_rad + math.radians(direction_deg)
    assert float(np.dot(moved[:2], [math.cos(a), math.sin(a)])) > 0.3
    assert run.rover.belly_load_fraction() < 0.05
    assert not run.rover.is_flipped()


@pytest.mark.parametrize("kind", ["ridge", "sand_trap"])
def test_a_weak_pull_does_not_free_the_victim(approaches, kind):
    # The hazard holds against small disturbances: the rescue needs a real tow.
    run = approaches[(kind, 0)]
    moved = pull(run, 5.0, 180.0)
    assert np.linalg.norm(moved[:2]) < 0.1


SLOW_SEEDS = tuple(range(20))


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["ridge", "sand_trap"])
def test_hazards_entrap_in_at_least_95_percent_of_seeds(kind):
    # Longer than the fast tests, so a late escape would show.
    duration = {"ridge": 15.0, "sand_trap": 40.0}[kind]
    failures = []
    for seed in SLOW_SEEDS:
        run = approach(kind, seed, duration)
        try:
            assert_entrapped(run)
        except AssertionError as exc:
            failures.append((seed, str(exc).splitlines()[0]))
        finally:
            run.sim.close()
    assert len(failures) <= 0.05 * len(SLOW_SEEDS), failures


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
        sim, _, rover, _ = build_world("ridge", 3)  # rocky terrain, rover reaches the ridge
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
    "factory, field",
    [
        (lambda: HighCenteringRidge(height_m=0.0), "height_m"),
        (lambda: HighCenteringRidge(position_m=(math.nan, 0.0)), "position_m"),
        (lambda: HighCenteringRidge(yaw_rad=math.inf), "yaw_rad"),
        (lambda: HighCenteringRidge(friction=-1.0), "friction"),
        (lambda: SandTrap(half_width_m=-0.4), "half_width_m"),
        (lambda: SandTrap(mouth_half_width_m=0.2), "mouth_half_width_m"),
        (lambda: SandTrap(friction=0.6), "friction"),
        (lambda: SandTrap(floor_height_m=0.5), "floor_height_m"),
        (lambda: SandTrap(wall_slope_deg=85.0), "wall_slope_deg"),
    ],
)
def test_bad_hazard_config_is_rejected_naming_the_field(factory, field):
    with pytest.raises(ValueError, match=field):
        factory()


def test_hazard_geometry_matches_its_description():
    with Sim() as sim:
        terrain = build_terrain(sim, TerrainConfig(kind="flat"))
        ridge = HighCenteringRidge(position_m=(1.0, 2.0), yaw_rad=math.pi / 2)
        trap = SandTrap(position_m=(-3.0, 0.0))
        ob_ridge = ridge.build(sim, terrain, name="ridge")
        ob_trap = trap.build(sim, terrain, name="trap")
        assert terrain.obstacles == (ob_ridge, ob_trap)
        assert sim.body("ridge") == ob_ridge.body_id and sim.body("trap") == ob_trap.body_id
        ray = sim.client.rayTest

        def top(x: float, y: float) -> float:
            return ray((x, y, 1.0), (x, y, -1.0))[0][3][2]

        # Ridge: crest height at its centre, ground level at its base edges.
        assert top(1.0, 2.0) == pytest.approx(ridge.height_m, abs=1e-3)
        # yaw pi/2: crossed along y, so it runs along x.
        assert top(1.5, 2.0) == pytest.approx(ridge.height_m, abs=1e-3)
        assert top(1.0, 2.0 + ridge.half_base_m - 0.01) < 0.02
        xs = [p[0] for p in ob_ridge.footprint_m]
        assert max(xs) - min(xs) == pytest.approx(ridge.length_m)
        # Trap: sand floor in the channel, rim height past the back wall and beside the channel.
        assert top(-3.3, 0.0) == pytest.approx(trap.floor_height_m, abs=2e-3)
        assert top(-3.0 + trap.wall_run_m + 0.15, 0.0) == pytest.approx(trap.wall_height_m, abs=5e-3)
        assert top(-3.5, trap.half_width_m + trap.wall_run_m + 0.15) == pytest.approx(
            trap.wall_height_m, abs=5e-3
        )
        hit = ray((-3.3, 0.0, 1.0), (-3.3, 0.0, -1.0))[0]
        assert hit[0] == ob_trap.body_id
        assert sim.client.getDynamicsInfo(ob_trap.body_id, -1)[1] == pytest.approx(trap.friction)


@pytest.mark.parametrize(
    "hazard",
    [HighCenteringRidge(position_m=(0.5, -1.0), yaw_rad=0.4), SandTrap(position_m=(-2.0, 1.0), yaw_rad=-0.3)],
    ids=["ridge", "sand_trap"],
)
def test_height_above_ground_matches_the_built_surface(hazard):
    # The numpy description a height patch uses agrees with what the rover touches.
    with Sim() as sim:
        terrain = build_terrain(sim, TerrainConfig(kind="flat"))
        ob = hazard.build(sim, terrain)
        rng = np.random.default_rng(5)
        pts = np.array(ob.footprint_m)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        xs, ys = rng.uniform(lo[0], hi[0], 300), rng.uniform(lo[1], hi[1], 300)
        hits = sim.client.rayTestBatch(
            [(x, y, 1.0) for x, y in zip(xs, ys, strict=True)],
            [(x, y, -0.1) for x, y in zip(xs, ys, strict=True)],
        )
        physical = np.array([h[3][2] if h[0] == ob.body_id else 0.0 for h in hits])
        described = hazard.height_above_ground_m(xs, ys)
        # The trap's built surface is the profile rounded by a 0.06 m blur: compare away from wall edges.
        err = np.abs(physical - described)
        assert np.median(err) < 0.005
        assert np.mean(err < 0.03) > 0.9
        assert hazard.height_above_ground_m(1e3, 1e3) == 0.0
