"""The team's prior map: height grids and blocking obstacles rasterised for planning, and its planners."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from agents.scripted.control.costmap import CostGrid
from agents.scripted.control.planner import NoPathError, PlannerConfig
from agents.scripted.control.team_map import MapConfig, TeamMap, polygon_mask
from rescue_env.mission.geometry import RoverSpec
from tests.agents.scripted.scene import flat_map

SPEC = RoverSpec()


@dataclass
class Obstacle:
    """What the map reads of an obstacle of ``RoverRescueEnv.known_map()``."""

    center_m: tuple[float, float]
    radius_m: float
    blocking: bool = True
    footprint_m: tuple = ()


def test_team_map_blocks_polygon_footprints_not_their_circles():
    class Trap:
        kind, blocking, center_m, radius_m = "sand_trap", True, (0.0, 0.0), 2.0
        footprint_m = ((-1.0, -0.5), (1.0, -0.5), (1.0, 0.5), (-1.0, 0.5))

    team_map = flat_map(around=((0.0, 0.0),), obstacles=(Trap(),))
    assert team_map.blocked_at(np.array([0.9, 0.4])) and not team_map.blocked_at(np.array([0.0, 1.2]))
    assert team_map.blocked_at(np.array([100.0, 0.0]))  # off the map
    mask = polygon_mask(team_map.grid, Trap.footprint_m)
    assert mask.sum() * team_map.grid.cell_m**2 == pytest.approx(2.0, rel=0.15)
    with pytest.raises(ValueError, match="polygon"):
        polygon_mask(team_map.grid, [(0, 0), (1, 1)])


def test_a_known_boulder_is_blocked_and_a_rock_to_drive_over_is_not():
    boulder = Obstacle((2.0, 0.0), 0.5)
    pebble = Obstacle((-2.0, 0.0), 0.5, blocking=False)
    team_map = flat_map(around=((0.0, 0.0),), obstacles=(boulder, pebble))
    assert team_map.blocked_at(np.array([2.0, 0.4])) and not team_map.blocked_at(np.array([2.0, 0.6]))
    assert not team_map.blocked_at(np.array([-2.0, 0.0]))
    # The planner drives round the boulder, its body never over it.
    path = team_map.plan(np.array([0.0, 0.0, 0.0]), np.array([4.5, 0.0, 0.0]))
    rear, front = SPEC.body_extent_x_m()
    for pose in path.poses:
        for x in np.linspace(rear, front, 9):
            point = pose[:2] + x * np.array([math.cos(pose[2]), math.sin(pose[2])])
            assert math.hypot(*(point - boulder.center_m)) > boulder.radius_m
    assert path.poses[:, 1].max() > 0.5 or path.poses[:, 1].min() < -0.5


def test_a_height_grid_is_read_vertex_by_vertex_with_x_first():
    heights = np.zeros((60, 40))  # heights[i, j] at origin + (i, j) * cell: i runs along x
    heights[30, :] = 0.3  # a wall across x = 3 m
    known = {"heights_m": heights, "origin_m": (0.0, 0.0), "cell_m": 0.1, "obstacles": ()}
    team_map = TeamMap.from_known_map(known, np.zeros((0, 2)), SPEC)
    assert team_map.grid.shape == (40, 60)
    assert team_map.blocked_at(np.array([3.0, 2.0])) and team_map.blocked_at(np.array([3.0, 0.5]))
    assert not team_map.blocked_at(np.array([1.0, 2.0])) and not team_map.blocked_at(
        np.array([3.0 + 0.5, 2.0])
    )


def test_a_flat_map_covers_the_rovers_and_their_waypoints_with_a_margin():
    around = np.array([[0.0, 0.0], [10.0, -4.0]])
    team_map = TeamMap.from_known_map(
        {"heights_m": np.zeros((1, 1)), "origin_m": (0.0, 0.0), "cell_m": 1.0, "obstacles": ()},
        around,
        SPEC,
        config=MapConfig(flat_margin_m=3.0, flat_cell_m=0.2),
    )
    grid = team_map.grid
    assert grid.cell_m == 0.2 and grid.origin_m == pytest.approx((-3.0, -7.0))
    assert grid.shape == (int(round(10.0 / 0.2)), int(round(16.0 / 0.2)))
    with pytest.raises(ValueError, match="missing"):
        TeamMap.from_known_map({"heights_m": np.zeros((1, 1))}, around, SPEC)
    with pytest.raises(ValueError, match="around_xy"):
        TeamMap.from_known_map(
            {"heights_m": np.zeros((1, 1)), "origin_m": (0.0, 0.0), "cell_m": 1.0, "obstacles": ()},
            np.zeros((0, 2)),
            SPEC,
        )
    with pytest.raises(ValueError, match=r"MapConfig\.flat_cell_m.*0"):
        MapConfig(flat_cell_m=0.0)
    with pytest.raises(ValueError, match=r"MapConfig\.thresholds"):
        MapConfig(thresholds=1.0)
    with pytest.raises(ValueError, match="CostGrid"):
        TeamMap(np.zeros((3, 3)), SPEC)


def test_planners_are_cached_and_keep_out_discs_block_their_area():
    team_map = flat_map(around=((0.0, 0.0), (6.0, 0.0)))
    assert team_map.planner() is team_map.planner()
    assert team_map.planner(allow_reverse=False) is not team_map.planner()
    assert not team_map.planner(allow_reverse=False).config.allow_reverse
    peer = (3.0, 0.0, 0.6)
    guarded = team_map.planner([peer])
    assert not guarded.is_pose_free([3.0, 0.0, 0.0]) and team_map.planner().is_pose_free([3.0, 0.0, 0.0])


def test_plan_each_reports_each_goal_and_prefers_the_cheaper_path():
    team_map = flat_map(around=((0.0, 0.0), (6.0, 3.0)))
    start = np.array([0.0, 0.0, 0.0])
    behind = np.array([-1.5, 0.0, 0.0])
    paths = team_map.plan_each(start, [np.array([5.0, 2.0, 0.0]), behind], discs=[(3.0, -3.0, 0.5)])
    assert all(not isinstance(p, NoPathError) for p in paths)
    # Without a cost the forward-only path is kept; with the drive length the short reverse wins.
    assert (paths[1].directions > 0).all()
    cheapest = team_map.plan(start, behind, cost=lambda p: p.length_m)
    assert (cheapest.directions < 0).any() and cheapest.length_m < paths[1].length_m
    boxed = team_map.plan_each(start, [np.array([3.0, -3.0, 0.0])], discs=[(3.0, -3.0, 0.5)])
    assert isinstance(boxed[0], NoPathError)
    with pytest.raises(NoPathError):
        team_map.plan(start, np.array([3.0, -3.0, 0.0]), discs=[(3.0, -3.0, 0.5)])


def test_a_forward_only_planner_config_is_honoured():
    team_map = TeamMap(
        CostGrid(np.zeros((80, 80)), (-4.0, -4.0), 0.1), SPEC, PlannerConfig(allow_reverse=False)
    )
    path = team_map.plan(np.array([0.0, 0.0, 0.0]), np.array([-1.5, 0.0, 0.0]))
    assert (path.directions > 0).all()
