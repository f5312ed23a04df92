"""Hybrid A* planner, cost grids and Dubins shots: feasible, collision-free, honest about failure."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.scripted.control.costmap import (
    CostGrid,
    TerrainThresholds,
    build_cost_grid,
    distance_to_blocked_m,
)
from agents.scripted.control.path import Path
from agents.scripted.control.planner import HybridAStarPlanner, NoPathError, PlannerConfig, plan_path
from rescue_env.mission.dubins import dubins_length_m, dubins_paths
from rescue_env.mission.geometry import RoverSpec, integrate_arc, world_to_body

SPEC = RoverSpec()


def flat_grid(size_m: float = 20.0, cell_m: float = 0.1, obstacles=(), origin=None) -> CostGrid:
    n = int(round(size_m / cell_m))
    origin = origin if origin is not None else (-size_m / 2, -size_m / 2)
    return build_cost_grid(np.zeros((n, n)), cell_m, origin, obstacles)


def menger_curvature(xy: np.ndarray) -> np.ndarray:
    """Curvature of the circle through each three consecutive points."""
    a, b, c = xy[:-2], xy[1:-1], xy[2:]
    cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    ab = np.hypot(*(b - a).T)
    bc = np.hypot(*(c - b).T)
    ca = np.hypot(*(a - c).T)
    return 2.0 * np.abs(cross) / (ab * bc * ca)


def max_run_curvature(path: Path) -> float:
    """Largest three-point curvature inside single-gear runs (cusps are not curvature)."""
    worst = 0.0
    for first, last, _ in path.runs():
        if last - first >= 2:
            worst = max(worst, float(menger_curvature(path.poses[first : last + 1, :2]).max()))
    return worst


def body_clearance_m(poses: np.ndarray, circles: np.ndarray, spec: RoverSpec = SPEC) -> float:
    """Smallest gap between the rover's rectangle at each pose and any circular obstacle (exact)."""
    rear, front = spec.body_extent_x_m()
    half_w = spec.width_m / 2
    worst = math.inf
    for x, y, r in circles:
        local = world_to_body_many(poses, np.array([x, y]))
        dx = np.maximum(np.maximum(rear - local[:, 0], local[:, 0] - front), 0.0)
        dy = np.maximum(np.abs(local[:, 1]) - half_w, 0.0)
        worst = min(worst, float((np.hypot(dx, dy) - r).min()))
    return worst


def world_to_body_many(poses: np.ndarray, point: np.ndarray) -> np.ndarray:
    return np.array([world_to_body(p, point) for p in poses])


def check_path_geometry(path: Path, start, goal, spec: RoverSpec = SPEC) -> None:
    assert np.allclose(path.poses[0], start)
    assert np.hypot(*(path.poses[-1, :2] - goal[:2])) < 0.2
    assert abs(math.remainder(path.poses[-1, 2] - goal[2], 2 * math.pi)) < math.radians(10)
    # Spacing ~0.1 m and headings tangent to the motion in each gear.
    steps = np.diff(path.poses[:, :2], axis=0)
    lengths = np.hypot(*steps.T)
    assert lengths.max() <= 0.1 + 1e-9
    assert lengths.min() > 0.0
    gear = path.directions[1:]
    motion_yaw = np.arctan2(gear * steps[:, 1], gear * steps[:, 0])
    mid_yaw = (
        path.poses[:-1, 2] + 0.5 * np.remainder(np.diff(path.poses[:, 2]) + np.pi, 2 * np.pi) - 0.5 * np.pi
    )
    assert np.abs(np.remainder(motion_yaw - mid_yaw + np.pi, 2 * np.pi) - np.pi).max() < 1e-6
    # Curvature feasibility, checked on the poses themselves (not on what the planner claims).
    assert max_run_curvature(path) <= spec.max_curvature_1pm * 1.02


# -- cost grid ------------------------------------------------------------------------


def test_cost_grid_blocks_steep_slopes_steps_and_obstacles():
    cell = 0.1
    h = np.zeros((100, 100))
    xs = np.arange(100) * cell
    h[:, 60:80] = (xs[60:80] - xs[60]) * 0.6  # a 0.6 rise-over-run ramp: too steep
    h[:, 80:] = h[:, 79:80]
    h[20:22, 10:40] = 0.08  # a 0.08 m ridge: taller than the clearance
    h[40:60, 10:40] = (xs[10:40] - xs[10]) * 0.2  # a gentle 0.2 ramp: passable, but costs
    grid = build_cost_grid(h, cell, (0.0, 0.0), obstacles=[(2.0, 8.0, 0.5)])
    assert np.isinf(grid.cost[50, 65])
    assert np.isinf(grid.cost[21, 20])
    assert np.isinf(grid.cost[80, 20])  # centre of the obstacle disk at x=2, y=8
    assert np.isfinite(grid.cost[80, 30])  # 1 m from the disk centre, radius 0.5
    gentle = grid.cost[50, 25]
    assert np.isfinite(gentle) and 0.0 < gentle < 1.0
    assert grid.cost[5, 5] == 0.0


def test_cost_grid_thresholds_are_configurable():
    h = np.zeros((40, 40))
    h[10:12, :] = 0.03
    assert not np.isinf(build_cost_grid(h, 0.1).cost).any()
    strict = build_cost_grid(h, 0.1, thresholds=TerrainThresholds(max_step_m=0.02))
    assert np.isinf(strict.cost[10, 5])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"height_m": np.full((5, 5), np.nan), "cell_m": 0.1}, "height_m"),
        ({"height_m": np.zeros(5), "cell_m": 0.1}, "height_m"),
        ({"height_m": np.zeros((5, 5)), "cell_m": 0.0}, "cell_m"),
        ({"height_m": np.zeros((5, 5)), "cell_m": 0.1, "obstacles": [(0, 0, -1.0)]}, "radius_m"),
        ({"height_m": np.zeros((5, 5)), "cell_m": 0.1, "obstacles": [(0, 0)]}, "obstacles"),
        ({"height_m": np.zeros((5, 5)), "cell_m": 0.1, "origin_m": (0.0, np.inf)}, "origin_m"),
    ],
)
def test_cost_grid_rejects_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        build_cost_grid(**kwargs)


def test_cost_grid_rejects_nan_and_negative_costs():
    with pytest.raises(ValueError, match="NaN"):
        CostGrid(np.array([[0.0, np.nan]]), (0.0, 0.0), 0.1)
    with pytest.raises(ValueError, match=">= 0"):
        CostGrid(np.array([[0.0, -1.0]]), (0.0, 0.0), 0.1)
    with pytest.raises(ValueError, match="TerrainThresholds.max_slope"):
        TerrainThresholds(max_slope=-1.0)


def test_distance_to_blocked_matches_brute_force():
    rng = np.random.default_rng(3)
    blocked = rng.random((40, 50)) < 0.02
    got = distance_to_blocked_m(blocked, 0.1, max_distance_m=0.8)
    iy, ix = np.nonzero(blocked)
    yy, xx = np.mgrid[0:40, 0:50]
    brute = np.min(np.hypot(yy[..., None] - iy, xx[..., None] - ix), axis=-1) * 0.1
    assert np.allclose(got, np.minimum(brute, 0.8))


# -- Dubins ---------------------------------------------------------------------------

poses = st.tuples(
    st.floats(-6, 6, allow_nan=False), st.floats(-6, 6, allow_nan=False), st.floats(-math.pi, math.pi)
)


@settings(max_examples=150, deadline=None)
@given(start=poses, goal=poses, radius=st.floats(0.5, 2.0))
def test_dubins_paths_end_on_the_goal_and_lengths_agree(start, goal, radius):
    start, goal = np.array(start), np.array(goal)
    paths = dubins_paths(start, goal, radius)
    assert paths, "a Dubins path always exists"
    lengths = [length for length, _ in paths]
    assert lengths == sorted(lengths)
    length, segments = paths[0]
    pose = start
    for k, seg in segments:
        assert abs(k) <= 1 / radius + 1e-12 and seg > 0
        pose = integrate_arc(pose, k, seg)
    assert np.hypot(*(pose[:2] - goal[:2])) < 1e-6
    assert abs(math.remainder(pose[2] - goal[2], 2 * math.pi)) < 1e-6
    # A Dubins path is never shorter than the straight line between the poses.
    assert length >= np.hypot(*(goal[:2] - start[:2])) - 1e-9
    rel = np.array([*world_to_body(goal, start[:2]), start[2] - goal[2]])
    assert dubins_length_m(rel, radius) == pytest.approx(length, abs=1e-9)


# -- planner --------------------------------------------------------------------------


def test_planner_goes_around_obstacles_with_a_feasible_collision_free_path():
    # A wall of rocks across the straight line, with the gap off to one side.
    rocks = np.array(
        [(0.0, y, 0.5) for y in np.arange(-6.0, 3.5, 0.8)] + [(3.0, 2.0, 0.6), (-3.0, -2.0, 0.6)]
    )
    grid = flat_grid(20.0, 0.1, rocks)
    start, goal = np.array([-6.0, 0.0, 0.0]), np.array([6.0, 0.5, 0.0])
    result = HybridAStarPlanner(grid, SPEC).search(start, goal)
    path = result.path
    check_path_geometry(path, start, goal)
    assert path.poses[:, 1].max() > 3.5, "the path must detour around the end of the wall"
    assert body_clearance_m(path.poses, rocks) > 0.05
    assert path.length_m > np.hypot(*(goal[:2] - start[:2]))


def test_planner_meets_goal_heading_when_it_points_back_at_the_start():
    grid = flat_grid(20.0, 0.1, [(0.0, 0.0, 0.6)])
    start, goal = np.array([-5.0, 0.5, 0.0]), np.array([4.0, -1.0, math.pi])
    path = plan_path(grid, start, goal, SPEC)
    check_path_geometry(path, start, goal)
    assert body_clearance_m(path.poses, np.array([(0.0, 0.0, 0.6)])) > 0.05


def test_planner_reverses_out_of_a_dead_end():
    # A U-shaped pocket of rocks around the start, open only behind the rover.
    rocks = [(x, y, 0.3) for x in np.arange(-1.0, 2.01, 0.4) for y in (-1.0, 1.0)]
    rocks += [(2.0, y, 0.3) for y in np.arange(-1.0, 1.01, 0.4)]
    rocks = np.array(rocks)
    grid = flat_grid(16.0, 0.1, rocks)
    start, goal = np.array([0.0, 0.0, 0.0]), np.array([6.0, 4.0, math.pi / 2])
    path = plan_path(grid, start, goal, SPEC)
    check_path_geometry(path, start, goal)
    assert (path.directions < 0).any(), "leaving the pocket needs reverse"
    assert body_clearance_m(path.poses, rocks) > 0.05


def test_forward_only_planner_never_reverses():
    grid = flat_grid(20.0, 0.1, [(0.0, 0.0, 0.6)])
    start, goal = np.array([-5.0, 0.5, 0.0]), np.array([4.0, -1.0, math.pi])
    path = plan_path(grid, start, goal, SPEC, PlannerConfig(allow_reverse=False))
    check_path_geometry(path, start, goal)
    assert (path.directions > 0).all()


def test_planner_reports_an_enclosed_goal():
    ring = np.array([(3.0 * math.cos(a), 3.0 * math.sin(a), 0.5) for a in np.linspace(0, 2 * math.pi, 24)])
    grid = flat_grid(20.0, 0.1, ring)
    with pytest.raises(NoPathError, match="enclose"):
        plan_path(grid, [-7.0, 0.0, 0.0], [0.0, 0.0, 0.0], SPEC)


def test_planner_reports_a_goal_too_tight_to_turn_into():
    # A closed tube the rover fits in lengthwise, with a goal facing back down it: the
    # rover cannot turn round inside, so the search must run out of states.
    rocks = [(x, y, 0.3) for x in np.arange(-4.0, 4.01, 0.3) for y in (-0.8, 0.8)]
    rocks += [(x, y, 0.3) for x in (-4.0, 4.0) for y in np.arange(-0.8, 0.81, 0.3)]
    planner = HybridAStarPlanner(flat_grid(12.0, 0.1, rocks), SPEC)
    with pytest.raises(NoPathError, match="ran out of states"):
        planner.plan([-2.0, 0.0, 0.0], [2.0, 0.0, math.pi])
    # The same tube with the goal facing along it is easy.
    path = planner.plan([-2.0, 0.0, 0.0], [2.0, 0.05, 0.0])
    check_path_geometry(path, [-2.0, 0.0, 0.0], np.array([2.0, 0.05, 0.0]))


def test_planner_rejects_colliding_start_or_goal_and_bad_poses():
    grid = flat_grid(10.0, 0.1, [(0.0, 0.0, 0.5)])
    planner = HybridAStarPlanner(grid, SPEC)
    with pytest.raises(NoPathError, match="goal pose"):
        planner.plan([-3.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    with pytest.raises(NoPathError, match="start pose"):
        planner.plan([0.2, 0.0, 0.0], [3.0, 0.0, 0.0])
    with pytest.raises(NoPathError, match="start pose"):
        planner.plan([40.0, 0.0, 0.0], [3.0, 0.0, 0.0])  # off the map
    with pytest.raises(ValueError, match="start"):
        planner.plan([np.nan, 0.0, 0.0], [3.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="goal"):
        planner.plan([-3.0, 0.0, 0.0], [3.0, 0.0])
    with pytest.raises(ValueError, match="tolerance"):
        planner.plan([-3.0, 0.0, 0.0], [3.0, 0.0, 0.0], tolerance_m=-0.1)


def test_planner_config_validation():
    with pytest.raises(ValueError, match="turn_radius_m"):
        HybridAStarPlanner(flat_grid(4.0), SPEC, PlannerConfig(turn_radius_m=0.8))
    with pytest.raises(ValueError, match="PlannerConfig.step_m"):
        PlannerConfig(step_m=0.0)
    with pytest.raises(ValueError, match="PlannerConfig.yaw_bins"):
        PlannerConfig(yaw_bins=4)
    with pytest.raises(ValueError, match="heuristic_weight"):
        PlannerConfig(heuristic_weight=0.5)


def test_planning_is_deterministic_and_planners_are_independent():
    rocks = np.array([(0.0, y, 0.5) for y in np.arange(-4.0, 2.5, 0.8)])
    start, goal = np.array([-5.0, 0.0, 0.3]), np.array([5.0, -1.0, -2.0])
    a = HybridAStarPlanner(flat_grid(16.0, 0.1, rocks), SPEC)
    b = HybridAStarPlanner(flat_grid(16.0, 0.1, rocks), SPEC)
    p1 = a.plan(start, goal)
    other = b.plan([3.0, 3.0, 0.0], [-5.0, -5.0, 1.0])  # interleaved use of a second planner
    p2 = a.plan(start, goal)
    assert np.array_equal(p1.poses, p2.poses)
    assert np.array_equal(p1.poses, b.plan(start, goal).poses)
    assert other.length_m > 0


def test_random_cluttered_queries_are_feasible_and_collision_free():
    rng = np.random.default_rng(7)
    rocks = np.array([(*rng.uniform(-9, 9, 2), rng.uniform(0.3, 0.8)) for _ in range(25)])
    planner = HybridAStarPlanner(flat_grid(20.0, 0.1, rocks), SPEC)
    solved = 0
    for _ in range(8):
        while True:
            start = np.array([*rng.uniform(-9, 9, 2), rng.uniform(-math.pi, math.pi)])
            goal = np.array([*rng.uniform(-9, 9, 2), rng.uniform(-math.pi, math.pi)])
            if (
                planner.is_pose_free(start)
                and planner.is_pose_free(goal)
                and np.hypot(*(goal - start)[:2]) > 6
            ):
                break
        try:
            path = planner.plan(start, goal)
        except NoPathError:
            continue
        solved += 1
        check_path_geometry(path, start, goal)
        assert body_clearance_m(path.poses, rocks) > 0.0
    assert solved >= 7
