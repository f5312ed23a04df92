"""The hazard tests' harness: a rover driven onto a hazard, judged by the formal criterion, then its own
attempts and a tow.

A rover drives straight at nominal speed onto each hazard; the seed varies
its lateral offset, heading, the hazard's yaw and position, and the terrain
(even seeds flat, odd seeds rocky). The approach runs once per (hazard, seed)
and test session (the ``approaches`` fixture of this folder's conftest), which
keeps a snapshot of the entrapped state for the escape and tow tests.
"Entrapped" is the paper's formal criterion on ground truth (odometry through
the Ackermann kinematics against the true twist,
``detector.criteria.entrapment_truth`` with the rover's ``criterion_for``
tolerances, as recordings and the mission use it); "freed" means that
afterwards full reverse moves the rover at more than 60% of its top speed.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pytest

from detector.criteria import entrapment_truth
from rescue_env.sim.bullet import WORLD_FRAME, Sim
from rescue_env.sim.hazards import HighCenteringRidge, SandTrap
from rescue_env.sim.kinematics import forward_kinematics
from rescue_env.sim.rover import Rover
from rescue_env.sim.rover_config import RoverConfig, criterion_for
from rescue_env.sim.terrain import Terrain, TerrainConfig, build_terrain
from rescue_env.sim.tow_line import TowConfig

SENSOR_HZ = 100.0
APPROACH_S = {"ridge": 9.0, "sand_trap": 14.0}
WINDOW_S = 4.0  # the judged stretch at the end of the approach
FAST_SEEDS = (0, 1, 2, 3)
SLOW_SEEDS = tuple(range(20))
#: A seed counts as entrapped when the criterion holds on this share of the window's samples.
ENTRAPPED_SHARE = 0.75
ATTEMPT_S = 10.0  # the victim's own attempts and the tow, as long as each
TOW_N = 45.0  # below the 50 N the rescue is allowed, well below the winch's 60 N
FREED_SPEED_SHARE = 0.6
#: The project's formal criterion for these rovers (the one recordings and the mission label with).
CRITERION = criterion_for(RoverConfig())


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
class Trace:
    """Ground truth at the sensor rate over a stretch of driving."""

    v: np.ndarray  # (N, 3) true linear velocity, body frame
    w: np.ndarray  # (N, 3) true angular velocity, body frame
    v_odo: np.ndarray  # (N, 3) the velocity the wheel odometry assumes
    w_odo: np.ndarray
    wheel_ratio: np.ndarray  # (N,) mean measured / commanded wheel speed
    belly: np.ndarray  # (N,) share of the weight on the chassis
    xy: np.ndarray  # (N, 2) base position

    @property
    def entrapped_share(self) -> float:
        return float(np.mean(entrapment_truth(self.v_odo, self.w_odo, self.v, self.w, CRITERION)))

    @property
    def planar_speed(self) -> np.ndarray:
        return np.hypot(self.v[:, 0], self.v[:, 1])


def drive(
    sim: Sim,
    rover: Rover,
    throttle: Callable[[float], float | None],
    seconds: float,
    force: Callable[[Rover], tuple[float, float, float] | None] | None = None,
    record: bool = True,
) -> Trace | None:
    """Run a throttle profile (None: wheels idle), optionally with a force on the rear tow point;
    returns the trace at the sensor rate, or None with ``record=False`` (faster)."""
    per_sample = sim.physics.substeps_per(SENSOR_HZ, "SENSOR_HZ")
    rows: dict[str, list] = {k: [] for k in ("v", "w", "v_odo", "w_odo", "wheel_ratio", "belly", "xy")}
    last: object = object()
    for k in range(round(seconds * SENSOR_HZ)):
        command = throttle(k / SENSOR_HZ)
        if command != last:
            if command is None:
                rover.idle()
            else:
                rover.command(command, 0.0)
            last = command
        for _ in range(per_sample):
            if force is not None and (f := force(rover)) is not None:
                # External forces last one physics step.
                point = rover.tow_point_world("rear").tolist()
                sim.apply_external_force(rover.body_id, -1, f, point, WORLD_FRAME)
            sim.step(1)
        if not record:
            continue
        _, speeds, steer = rover.read_joints()
        v, w = rover.read_twist_body()
        v_odo, w_odo = forward_kinematics(speeds, steer, rover.geometry)
        targets = rover.wheel_speed_targets_radps
        ratio = float(np.mean(speeds / targets)) if np.all(targets != 0) else math.nan
        for key, value in zip(rows, (v, w, v_odo, w_odo, ratio, rover.belly_load_fraction()), strict=False):
            rows[key].append(value)
        rows["xy"].append(rover.read_base()[0][:2])
    return Trace(**{k: np.array(v) for k, v in rows.items()}) if record else None


@dataclass
class Approach:
    """A rover driven onto a hazard, with a snapshot of the entrapped state."""

    kind: str
    seed: int
    sim: Sim
    rover: Rover
    hazard: HighCenteringRidge | SandTrap
    snapshot: int
    window: Trace  # the last WINDOW_S of the approach

    def restore(self) -> None:
        self.sim.restore_snapshot(self.snapshot)


def approach(kind: str, seed: int, duration_s: float | None = None) -> Approach:
    sim, _, rover, hazard = build_world(kind, seed)
    nominal = rover.config.nominal_throttle
    duration_s = APPROACH_S[kind] if duration_s is None else duration_s
    drive(sim, rover, lambda t: nominal, duration_s - WINDOW_S, record=False)
    window = drive(sim, rover, lambda t: nominal, WINDOW_S)
    return Approach(kind, seed, sim, rover, hazard, sim.save_snapshot(), window)


def freed(run: Approach) -> bool:
    """Full reverse for 3 s: free if the last second moves at more than 60% of the top speed."""
    drive(run.sim, run.rover, lambda t: -1.0, 2.0, record=False)
    start = run.rover.read_base()[0][:2]
    drive(run.sim, run.rover, lambda t: -1.0, 1.0, record=False)
    moved = float(np.linalg.norm(run.rover.read_base()[0][:2] - start))
    return moved > FREED_SPEED_SHARE * run.rover.config.max_speed_mps * 1.0


def own_attempt(run: Approach, attempt: str) -> bool:
    """The victim alone for ATTEMPT_S: full reverse, or rocking (1 s back, 1 s forward, full throttle)."""
    run.restore()
    profiles = {"reverse": lambda t: -1.0, "rocking": lambda t: -1.0 if int(t) % 2 == 0 else 1.0}
    drive(run.sim, run.rover, profiles[attempt], ATTEMPT_S, record=False)
    return freed(run)


def tow(run: Approach, force_n: float, wheels: str, direction_deg: float = 180.0) -> bool:
    """Pull the rear tow point for ATTEMPT_S like a winch: ``force_n`` while the hook moves slower
    than the winch's retract rate. ``wheels``: "braked" (throttle 0), "idle" or "reverse"."""
    run.restore()
    a = run.hazard.yaw_rad + math.radians(direction_deg)
    pull = np.array([math.cos(a), math.sin(a), 0.0])
    rate = TowConfig().retract_rate_mps

    def winch(rover: Rover) -> tuple[float, float, float] | None:
        moving = float(rover.read_base()[2] @ pull) >= rate
        return None if moving else tuple(force_n * pull)

    throttle = {"braked": 0.0, "idle": None, "reverse": -1.0}[wheels]
    drive(run.sim, run.rover, lambda t: throttle, ATTEMPT_S, force=winch, record=False)
    run.rover.command(0.0, 0.0)
    return freed(run)


def assert_entrapped(run: Approach) -> None:
    """The formal criterion holds, the wheels turn at the command, the rover is upright."""
    where = f"{run.kind} seed {run.seed}"
    assert run.window.entrapped_share >= ENTRAPPED_SHARE, (where, run.window.entrapped_share)
    assert float(np.nanmean(run.window.wheel_ratio)) == pytest.approx(1.0, abs=0.1), where
    # No way forward: at most a shuffle along the route (the trap's rover may slide along the bank).
    heading = np.array([math.cos(run.hazard.yaw_rad), math.sin(run.hazard.yaw_rad)])
    moved = run.window.xy[-1] - run.window.xy[0]
    assert abs(float(moved @ heading)) < 0.02, where
    assert float(np.linalg.norm(moved)) < 0.1, where
    assert not run.rover.is_flipped(), where


def many_seeds_failures(kind: str, wheels: str) -> dict[str, list[int]]:
    """Over ``SLOW_SEEDS``: the seeds not entrapped, escaped by reversing or rocking, or not towed free."""
    failures: dict[str, list[int]] = {"entrapped": [], "reverse": [], "rocking": [], "tow": []}
    for seed in SLOW_SEEDS:
        run = approach(kind, seed)
        try:
            try:
                assert_entrapped(run)
            except AssertionError:
                failures["entrapped"].append(seed)
            for attempt in ("reverse", "rocking"):
                if own_attempt(run, attempt):
                    failures[attempt].append(seed)
            if not tow(run, TOW_N, wheels):
                failures["tow"].append(seed)
        finally:
            run.sim.close()
    return failures


def _top(sim: Sim, x: float, y: float) -> tuple[float, int]:
    hit = sim.client.rayTest((x, y, 1.0), (x, y, -1.0))[0]
    return hit[3][2], hit[0]


def assert_height_matches_the_built_surface(hazard: HighCenteringRidge | SandTrap) -> None:
    """The numpy description a height patch uses agrees with what the rover touches."""
    with Sim() as sim:
        terrain = build_terrain(sim, TerrainConfig(kind="flat"))
        ob = hazard.build(sim, terrain)
        ids = {body for name, body in sim.bodies.items() if name.startswith("hazard")}
        rng = np.random.default_rng(5)
        pts = np.array(ob.footprint_m)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        xs, ys = rng.uniform(lo[0], hi[0], 500), rng.uniform(lo[1], hi[1], 500)
        hits = sim.client.rayTestBatch(
            [(x, y, 1.0) for x, y in zip(xs, ys, strict=True)],
            [(x, y, -0.1) for x, y in zip(xs, ys, strict=True)],
        )
        physical = np.array([h[3][2] if h[0] in ids else 0.0 for h in hits])
        described = hazard.height_above_ground_m(xs, ys)
        err = np.abs(physical - described)
        assert np.median(err) < 0.002
        assert np.mean(err < 0.005) > 0.95  # the rest: rays grazing vertical faces
        assert hazard.height_above_ground_m(1e3, 1e3) == 0.0
