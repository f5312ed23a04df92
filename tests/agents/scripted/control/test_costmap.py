"""Cost grids from height maps and circular obstacles, and the distance to the nearest blocked cell."""

from __future__ import annotations

import numpy as np
import pytest

from agents.scripted.control.costmap import (
    CostGrid,
    TerrainThresholds,
    build_cost_grid,
    distance_to_blocked_m,
    obstacle_mask,
)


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


def test_grid_layout_rows_are_y_and_columns_are_x():
    grid = CostGrid(np.zeros((3, 4)), (1.0, -2.0), 0.5)
    xs, ys = grid.cell_centres_m()
    assert xs.tolist() == [1.25, 1.75, 2.25, 2.75] and ys.tolist() == [-1.75, -1.25, -0.75]
    assert grid.shape == (3, 4) and not grid.blocked.any()
    with pytest.raises(ValueError):
        grid.cost[0, 0] = 1.0  # read-only once built


def test_obstacles_block_the_cells_whose_centre_they_cover():
    grid = CostGrid(np.zeros((20, 20)), (0.0, 0.0), 0.1)
    mask = obstacle_mask(grid, [(1.0, 1.0, 0.25), (50.0, 50.0, 1.0)])  # the second is off the grid
    xs, ys = grid.cell_centres_m()
    inside = (xs[None, :] - 1.0) ** 2 + (ys[:, None] - 1.0) ** 2 <= 0.25**2
    assert np.array_equal(mask, inside) and mask.sum() > 0
    blocked = grid.with_obstacles([(1.0, 1.0, 0.25)])
    assert np.array_equal(blocked.blocked, inside)
    assert not grid.blocked.any(), "with_obstacles returns a copy"
    assert not obstacle_mask(grid, []).any()
    with pytest.raises(ValueError, match="TerrainThresholds.step_window_m"):
        TerrainThresholds(step_window_m=0.0)
