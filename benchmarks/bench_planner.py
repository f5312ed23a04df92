"""Scripted navigation speed: cost-grid build, Hybrid A* planning, and the per-step followers.

Planning runs once per rescue (plus a few replans), on a 30 x 30 m rocky field
at 0.1 and 0.2 m cells. Two query sets, both seeded:

- ``random``: start and goal anywhere free, at least 10 m apart, random headings
  (goals next to rocks and map edges included: the stress case);
- ``docking``: the rescuer 3-10 m from a victim sitting among rocks, planning to
  the pre-dock pose (the case the mission runs).

Each set is planned with the default two-tree search and, side by side in the
same run, with the forward tree only (``PlannerConfig(bidirectional=False)``),
which is what the second tree buys. Target: median and p95 well under 1 s.
The per-control-step costs of pure pursuit and of the docking controller are
timed too (they run at the policy rate for every rover).

    python benchmarks/bench_planner.py
    python benchmarks/bench_planner.py --queries 20
"""

from __future__ import annotations

import argparse
import math
import platform
import time
import timeit

import numpy as np

from agents.scripted.control.costmap import build_cost_grid
from agents.scripted.control.docking import DockingConfig, DockingController, pre_dock_pose
from agents.scripted.control.planner import HybridAStarPlanner, NoPathError, PlannerConfig
from agents.scripted.control.pure_pursuit import PurePursuitFollower
from rescue_env.mission.geometry import RoverSpec, reference_to_chassis

SPEC = RoverSpec()
SIZE_M = 30.0


def rocky_field(rng: np.random.Generator, cell_m: float, n_rocks: int = 40):
    n = int(round(SIZE_M / cell_m))
    # Gentle rolling ground plus rocks: the grid build runs the slope and relief tests for real.
    xs = np.arange(n) * cell_m
    height = 0.15 * np.sin(xs[None, :] / 4.0) * np.cos(xs[:, None] / 5.0)
    rocks = [(*rng.uniform(1.0, SIZE_M - 1.0, 2), rng.uniform(0.3, 1.0)) for _ in range(n_rocks)]
    return height, rocks


def random_queries(planner: HybridAStarPlanner, rng: np.random.Generator, count: int):
    out = []
    while len(out) < count:
        s = np.array([*rng.uniform(1, SIZE_M - 1, 2), rng.uniform(-math.pi, math.pi)])
        g = np.array([*rng.uniform(1, SIZE_M - 1, 2), rng.uniform(-math.pi, math.pi)])
        if planner.is_pose_free(s) and planner.is_pose_free(g) and np.hypot(*(g - s)[:2]) > 10:
            out.append((s, g))
    return out


def docking_planners(rng: np.random.Generator, cell_m: float, count: int):
    """(planner, start, pre-dock goal) with a different victim and rock field each time."""
    out = []
    docking = DockingConfig()
    while len(out) < count:
        height, rocks = rocky_field(rng, cell_m, n_rocks=30)
        victim = np.array([*rng.uniform(8, SIZE_M - 8, 2), rng.uniform(-math.pi, math.pi)])
        centre = reference_to_chassis(victim, SPEC)[:2]
        rocks = [r for r in rocks if np.hypot(r[0] - centre[0], r[1] - centre[1]) > 2.0 + r[2]]
        rocks.append((centre[0], centre[1], math.hypot(SPEC.length_m, SPEC.width_m) / 2))
        planner = HybridAStarPlanner(build_cost_grid(height, cell_m, (0.0, 0.0), rocks), SPEC)
        goal = pre_dock_pose(victim, SPEC, docking)
        for _ in range(200):
            d, b = rng.uniform(3, 10), rng.uniform(-math.pi, math.pi)
            start = np.array([centre[0] + d * math.cos(b), centre[1] + d * math.sin(b), rng.uniform(-3, 3)])
            if planner.is_pose_free(start) and planner.is_pose_free(goal):
                out.append((planner, start, goal))
                break
    return out


def time_plans(jobs, config: PlannerConfig):
    times, expansions, failures = [], [], 0
    for planner, start, goal in jobs:
        planner = HybridAStarPlanner(planner.grid, SPEC, config) if planner.config != config else planner
        t0 = time.perf_counter()
        try:
            expansions.append(planner.search(start, goal).expansions)
        except NoPathError:
            failures += 1
        times.append(time.perf_counter() - t0)
    return np.array(times), expansions, failures


def summary(label: str, times: np.ndarray, expansions, failures: int, n: int) -> str:
    return (
        f"  {label:<24} median {1e3 * np.median(times):7.1f} ms  "
        f"p95 {1e3 * np.percentile(times, 95):7.1f} ms  max {1e3 * times.max():7.1f} ms  "
        f"solved {n - failures}/{n}  median expansions {int(np.median(expansions)) if expansions else 0}"
    )


def bench_resolution(cell: float, queries: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    height, rocks = rocky_field(rng, cell)
    t_grid = min(timeit.repeat(lambda: build_cost_grid(height, cell, (0.0, 0.0), rocks), number=1, repeat=5))
    grid = build_cost_grid(height, cell, (0.0, 0.0), rocks)
    t_init = min(timeit.repeat(lambda: HybridAStarPlanner(grid, SPEC), number=1, repeat=5))
    planner = HybridAStarPlanner(grid, SPEC)
    print(f"cell {cell} m ({grid.shape[1]} x {grid.shape[0]} cells)")
    print(f"  cost grid from height map + rocks  {1e3 * t_grid:6.1f} ms")
    print(f"  planner set-up (inflation, tables) {1e3 * t_init:6.1f} ms")
    jobs = [(planner, s, g) for s, g in random_queries(planner, rng, queries)]
    docking = docking_planners(rng, cell, queries)
    for name, qs in (("random", jobs), ("docking", docking)):
        t2, e2, f2 = time_plans(qs, PlannerConfig())
        t1, e1, f1 = time_plans(qs, PlannerConfig(bidirectional=False))
        print(summary(f"{name}, two trees", t2, e2, f2, len(qs)))
        print(summary(f"{name}, forward tree only", t1, e1, f1, len(qs)))
        print(f"  {name}: forward-only / two-tree median time = {np.median(t1) / np.median(t2):.2f}x")
    print()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--queries", type=int, default=40, help="queries per set and resolution")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    print(f"python {platform.python_version()}, numpy {np.__version__}, {platform.machine()}")
    print(f"{SIZE_M:.0f} x {SIZE_M:.0f} m field, {args.queries} queries per set, seed {args.seed}\n")
    for cell in (0.1, 0.2):
        bench_resolution(cell, args.queries, args.seed)

    # Per-control-step costs on a typical planned path.
    rng = np.random.default_rng(args.seed)
    planner, start, goal = docking_planners(rng, 0.1, 1)[0]
    path = planner.plan(start, goal)
    follower = PurePursuitFollower(path, SPEC)
    poses = path.poses[:: max(1, len(path.poses) // 50)]
    i = [0]

    def pursue():
        follower.command(poses[i[0] % len(poses)])
        i[0] += 1

    t_pp = min(timeit.repeat(pursue, number=len(poses), repeat=5)) / len(poses)
    victim = np.array([0.0, 0.0, 0.3])
    dock = DockingController(victim, SPEC)
    pre = pre_dock_pose(victim, SPEC, DockingConfig())
    t_dock = min(timeit.repeat(lambda: dock.command(pre), number=200, repeat=5)) / 200
    print("per control step")
    print(f"  PurePursuitFollower.command   {1e6 * t_pp:6.1f} us")
    print(f"  DockingController.command     {1e6 * t_dock:6.1f} us")


if __name__ == "__main__":
    main()
