"""The Hybrid A* planner and its Dubins shots: feasible, collision-free, honest about failure."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.scripted.control.costmap import CostGrid, build_cost_grid
from agents.scripted.control.path import Path
from agents.scripted.control.planner import HybridAStarPlanner, NoPathError, PlannerConfig, plan_path
from rescue_env.mission.geometry import RoverSpec, world_to_body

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
    with pytest.raises(ValueError, match=r"PlannerConfig\.allow_reverse.*1"):
        PlannerConfig(allow_reverse=1)
    with pytest.raises(ValueError, match=r"PlannerConfig\.max_expansions.*2\.5"):
        PlannerConfig(max_expansions=2.5)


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


def test_dubins_shots_are_collision_free_and_single_gear():
    planner = HybridAStarPlanner(flat_grid(20.0, 0.1, [(0.0, 0.0, 0.5)]), SPEC)
    start = np.array([-5.0, 3.0, 0.0])
    straight = planner.dubins_shot(start, np.array([4.0, 3.0, 0.0]))
    assert straight == [(0.0, pytest.approx(9.0))]
    # Straight through the rock: the straight shot is refused, and any other clears the rock in one gear.
    around = planner.dubins_shot(np.array([-5.0, 0.0, 0.0]), np.array([4.0, 0.0, 0.0]))
    assert around is None or len(around) > 1
    if around is not None:
        path = Path.from_segments([-5.0, 0.0, 0.0], around, 0.05)
        assert planner.poses_free(path.poses).all() and len({int(d) for d in path.directions}) == 1
    # A goal just behind is cheapest in reverse: one straight reverse segment.
    behind = planner.dubins_shot(start, np.array([-6.5, 3.0, 0.0]))
    assert behind == [(0.0, pytest.approx(-1.5))]
    forward_only = HybridAStarPlanner(planner.grid, SPEC, PlannerConfig(allow_reverse=False))
    loop = forward_only.dubins_shot(start, np.array([-6.5, 3.0, 0.0]))
    assert loop is not None and all(length > 0 for _, length in loop)


def test_the_second_tree_finds_the_same_kind_of_path_with_less_effort_into_a_pocket():
    # The goal sits deep in a pocket open to one side: the backward tree leaves it in a few steps.
    rocks = [(x, y, 0.3) for x in np.arange(2.0, 5.01, 0.4) for y in (-1.0, 1.0)]
    rocks += [(5.0, y, 0.3) for y in np.arange(-1.0, 1.01, 0.4)]
    grid = flat_grid(20.0, 0.1, rocks)
    start, goal = np.array([-6.0, 4.0, -1.0]), np.array([3.3, 0.0, math.pi])
    both = HybridAStarPlanner(grid, SPEC).search(start, goal)
    one = HybridAStarPlanner(grid, SPEC, PlannerConfig(bidirectional=False)).search(start, goal)
    for result in (both, one):
        check_path_geometry(result.path, start, goal)
        assert result.expansions >= 1
    assert both.expansions <= one.expansions


def test_a_budget_too_small_is_reported_as_such():
    rocks = np.array([(0.0, y, 0.5) for y in np.arange(-6.0, 3.5, 0.8)])
    planner = HybridAStarPlanner(flat_grid(20.0, 0.1, rocks), SPEC, PlannerConfig(max_expansions=3))
    with pytest.raises(NoPathError, match="max_expansions=3") as info:
        planner.plan([-6.0, 0.0, 0.0], [6.0, 0.5, 0.0])
    assert "max_expansions" in info.value.reason


def test_pose_checks_cover_the_footprint_and_the_map_edge():
    planner = HybridAStarPlanner(flat_grid(10.0, 0.1, [(2.0, 0.0, 0.3)]), SPEC)
    assert planner.is_pose_free([0.0, 0.0, 0.0])
    # The rock is 1.2 m ahead of the rear axle: inside the front of the inflated body when close.
    assert not planner.is_pose_free([1.2, 0.0, 0.0])
    assert planner.is_pose_free([1.2, 0.0, math.pi]), "facing away, the body is behind the axle"
    assert not planner.is_pose_free([4.9, 0.0, 0.0]), "the map edge counts as blocked"
    free = planner.poses_free(np.zeros((2, 4, 3)))
    assert free.shape == (2, 4) and free.all()
    with pytest.raises(ValueError, match="last dimension 3"):
        planner.poses_free(np.zeros((4, 2)))
