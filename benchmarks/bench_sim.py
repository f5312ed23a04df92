"""Simulator cost: a control step with all sensors beside raw physics, the real-time factor, resets, memory.

Scene: the ``rocky`` scenario with 2 rovers, physics 200 Hz, sensors 100 Hz,
control 10 Hz; every sensor tick reads both rovers' joints and base state and
converts them with the encoders, the tracker and ground truth of both (one
windowed call per sensor and control step), and keeps the samples for the
logs (:class:`rescue_env.data.recording.ScenarioSimulation`).

* step: one control step of the simulator, against the floor: the same
  world driven by the same commands with plain ``stepSimulation`` calls for
  the same 20 physics steps. The two alternate step by step in one process
  so machine load hits both alike; the ratio is the median of the per-pair
  ratios. Target: step <= 1.3x floor. A breakdown gives the median cost of
  each part of a control step (physics, state reads at every tick, each
  sensor's windowed conversion, the log), measured in place.
* real-time factor: simulated time per wall-clock time of the full step.
* resets that keep the ground (target <= 10 ms): to the same start poses (the
  settled snapshot is restored) and to new start poses on the same ground
  (the built snapshot is restored, the rovers are placed at rest on their
  wheels and the recorder steps until it sees them at rest: that part is
  physics, reported with its step count), and, for comparison, a rebuild for
  new ground.
* rest after a new-start reset: over 0.5 s of physics with the motors
  holding, as the reset leaves them, the largest base displacement and speed
  of any rover (at rest: under 2 mm and 10 mm/s).
* RSS growth over 500 resets to new start poses on the same ground, each
  followed by one control step (target < 10 MB).

    .venv/bin/python benchmarks/bench_sim.py [--pairs 200] [--profile-steps 100] [--repeats 30] [--resets 500]
        [--only resets]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import psutil

from rescue_env.data.recording import RecordingConfig, ScenarioSimulation
from rescue_env.data.scenarios import make_scenario

TERRAIN_SEED = 11  # one ground for every reset that keeps the terrain
N_ROVERS = 2


def step_vs_floor(pairs: int) -> dict[str, float]:
    """Full control steps and floor steps alternate one for one, so load hits both alike."""
    with ScenarioSimulation(N_ROVERS, RecordingConfig()) as world:
        instance = make_scenario("rocky", 0, duration_s=600.0, terrain_seed=TERRAIN_SEED)
        world.reset(instance)
        step_simulation = world.sim.step_simulation  # the raw step, bound once
        substeps = world.sim.physics.substeps_per(world.config.control_rate_hz)
        profile = instance.profile
        period = world.control_period_s
        for _ in range(5):  # warm up contacts and caches
            world.step()
        full, floor = [], []
        clock = time.perf_counter
        for k in range(pairs):
            t0 = clock()
            world.step()
            full.append(clock() - t0)
            # The floor continues the same drive: same scene, same commands, same physics steps.
            t0 = clock()
            throttle, steer = profile.command_at((2 * k + 6) * period)
            for rover in world.rovers:
                rover.command(throttle, steer)
            for _ in range(substeps):
                step_simulation()
            floor.append(clock() - t0)
    step_s, floor_s = statistics.median(full), statistics.median(floor)
    return {
        "step_ms": step_s * 1e3,
        "floor_ms": floor_s * 1e3,
        "ratio": statistics.median(f / g for f, g in zip(full, floor, strict=True)),
        "rtf": period / step_s,
        "floor_rtf": period / floor_s,
        "substeps": substeps,
    }


def step_breakdown(steps: int) -> dict[str, float]:
    """Where a control step's time goes: each part wrapped in a timer, the step run as in use."""
    with ScenarioSimulation(N_ROVERS, RecordingConfig()) as world:
        instance = make_scenario("rocky", 0, duration_s=600.0, terrain_seed=TERRAIN_SEED)
        world.reset(instance)
        world.step()
        encoders, reference, _ = world.sensors
        spent: dict[str, float] = {}
        clock = time.perf_counter

        def timed(owner: object, attribute: str, label: str) -> None:
            inner = getattr(owner, attribute)

            def wrapper(*args, **kwargs):
                t0 = clock()
                try:
                    return inner(*args, **kwargs)
                finally:
                    spent[label] = spent.get(label, 0.0) + clock() - t0

            setattr(owner, attribute, wrapper)  # an instance attribute shadows the method

        # The parts of ScenarioSimulation.step (private names: this is its profile).
        timed(world.sim, "step", "physics")
        timed(world, "_read_into", "state reads")
        timed(encoders, "measure_window", "encoders")
        timed(reference, "measure_window", "tracker")
        timed(world._window_truth, "measure", "ground truth")
        timed(world._samples, "append", "log")
        per_step = []
        for _ in range(steps):
            spent.clear()
            t0 = clock()
            world.step()
            total = clock() - t0
            per_step.append({**spent, "other": total - sum(spent.values())})
    return {key: statistics.median(p[key] for p in per_step) * 1e3 for key in per_step[0]}


def reset_costs(repeats: int) -> dict[str, float]:
    with ScenarioSimulation(N_ROVERS, RecordingConfig()) as world:
        same = make_scenario("rocky", 0, terrain_seed=TERRAIN_SEED)
        world.reset(same)
        restore, resettle, settle_steps, settle_physics, rebuild = [], [], [], [], []
        for _ in range(repeats):
            world.step()
            t0 = time.perf_counter()
            world.reset(same)
            restore.append(time.perf_counter() - t0)
        for k in range(repeats):
            world.step()
            other = make_scenario("rocky", 1 + k, terrain_seed=TERRAIN_SEED)
            t0 = time.perf_counter()
            world.reset(other)
            resettle.append(time.perf_counter() - t0)
            # The built snapshot is at step 0, so the clock now counts the settling steps; the
            # same number of steps right away costs what the settling did.
            settle_steps.append(world.sim.step_count)
            t0 = time.perf_counter()
            world.sim.step(world.sim.step_count)
            settle_physics.append(time.perf_counter() - t0)
        for k in range(max(3, repeats // 10)):
            ground = make_scenario("rocky", 0, terrain_seed=1000 + k)
            t0 = time.perf_counter()
            world.reset(ground)
            rebuild.append(time.perf_counter() - t0)
    return {
        "restore_ms": statistics.median(restore) * 1e3,
        "resettle_ms": statistics.median(resettle) * 1e3,
        "settle_steps": statistics.median(settle_steps),
        "settle_physics_ms": statistics.median(settle_physics) * 1e3,
        "rebuild_ms": statistics.median(rebuild) * 1e3,
    }


def rest_after_reset(repeats: int, seconds: float = 0.5) -> dict[str, float]:
    """After resets to new starts on the same ground: how far and fast the rovers move while idle."""
    with ScenarioSimulation(N_ROVERS, RecordingConfig()) as world:
        moved, speed = 0.0, 0.0
        steps = round(seconds * world.sim.physics.rate_hz)
        for k in range(repeats):
            world.reset(make_scenario("rocky", 200 + k, terrain_seed=TERRAIN_SEED))
            start = world.read_state().position_m
            for _ in range(steps):
                world.sim.step(1)
                x = world.read_state()
                moved = max(moved, float(np.linalg.norm(x.position_m - start, axis=1).max()))
                speed = max(speed, float(np.linalg.norm(x.linear_velocity_mps, axis=1).max()))
    return {"seconds": seconds, "moved_mm": moved * 1e3, "speed_mmps": speed * 1e3}


def rss_growth(resets: int) -> dict[str, float]:
    process = psutil.Process()
    with ScenarioSimulation(N_ROVERS, RecordingConfig()) as world:
        for k in range(20):  # let allocators and caches reach their working size
            world.reset(make_scenario("rocky", k, terrain_seed=TERRAIN_SEED))
            world.step()
        before = process.memory_info().rss
        for k in range(resets):
            world.reset(make_scenario("rocky", 100 + k, terrain_seed=TERRAIN_SEED))
            world.step()
        after = process.memory_info().rss
    return {"resets": resets, "rss_growth_mb": (after - before) / 2**20}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=200, help="full/floor control step pairs")
    parser.add_argument("--profile-steps", type=int, default=100, help="control steps for the breakdown")
    parser.add_argument("--repeats", type=int, default=30, help="resets timed per kind")
    parser.add_argument("--resets", type=int, default=500, help="resets for the RSS figure")
    parser.add_argument(
        "--only", choices=("resets",), default=None, help="only the reset figures (cost and rest)"
    )
    args = parser.parse_args()

    print(f"{N_ROVERS} rovers, rocky terrain, physics 200 Hz, sensors 100 Hz, control 10 Hz")
    if args.only is None:
        s = step_vs_floor(args.pairs)
        print(
            f"control step      {s['step_ms']:7.2f} ms   floor (raw stepSimulation x{s['substeps']}) "
            f"{s['floor_ms']:6.2f} ms   ratio {s['ratio']:.2f}  (target <= 1.3)"
        )
        print(f"real-time factor  {s['rtf']:7.1f} x    floor {s['floor_rtf']:.1f} x")
        b = step_breakdown(args.profile_steps)
        print("control step, median ms: " + ", ".join(f"{k} {v:.2f}" for k, v in b.items()))
    r = reset_costs(args.repeats)
    print(
        f"reset to the same starts (restore the settled snapshot)   {r['restore_ms']:7.2f} ms  (target <= 10)"
    )
    print(
        f"reset to new starts, same ground (restore, place, settle) {r['resettle_ms']:7.2f} ms  "
        f"({r['settle_steps']:.0f} physics steps of settling, "
        f"~{r['settle_physics_ms']:.1f} ms of it)  (target <= 10)"
    )
    print(f"rebuild for new ground                                    {r['rebuild_ms']:7.2f} ms")
    q = rest_after_reset(max(3, args.repeats // 3))
    print(
        f"after a reset to new starts, {q['seconds']:.1f} s idle: base moves <= {q['moved_mm']:.3f} mm, "
        f"speed <= {q['speed_mmps']:.2f} mm/s  (at rest: < 2 mm, < 10 mm/s)"
    )
    if args.only is None:
        m = rss_growth(args.resets)
        print(
            f"RSS growth over {m['resets']} resets to new starts  {m['rss_growth_mb']:7.2f} MB  (target < 10)"
        )


if __name__ == "__main__":
    main()
