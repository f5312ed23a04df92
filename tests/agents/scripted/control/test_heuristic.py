"""The planner's cost-to-go estimates: the Dubins table and the 2-D wavefront, on small hand-made grids."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.scripted.control.heuristic import DubinsTable, wavefront_distance_m
from rescue_env.mission.dubins import dubins_length_m

RADIUS = 1.2


def table(reverse_cost_factor: float | None = None) -> DubinsTable:
    return DubinsTable(RADIUS, 0.2, 72, 3.0, reverse_cost_factor)


def test_the_table_holds_dubins_lengths_on_its_grid_points():
    forward = table()
    goal = np.array([[1.0, -2.0, 0.6]])
    c, s = math.cos(0.6), math.sin(0.6)
    rng = np.random.default_rng(4)
    for _ in range(20):
        # A pose on the table's grid, in the goal's frame: (i, j) cells out, k heading bins round.
        i, j, k = rng.integers(-15, 16), rng.integers(-15, 16), rng.integers(0, 36)
        local = np.array([0.2 * i, 0.2 * j, k * 2 * math.pi / 36])
        world = np.array(
            [[1.0 + c * local[0] - s * local[1], -2.0 + s * local[0] + c * local[1], 0.6 + local[2]]]
        )
        expected = dubins_length_m(local, RADIUS)
        assert forward.lengths_m(world, goal)[0] == pytest.approx(expected, abs=1e-9)


def test_reversing_is_offered_at_its_cost_and_the_table_ends_at_its_extent():
    goal = np.zeros((1, 3))
    behind = np.array([[1.0, 0.0, 0.0]])  # 1 m past the goal, same heading: 1 m of reverse
    assert table().lengths_m(behind, goal)[0] > 2 * RADIUS
    assert table(2.5).lengths_m(behind, goal)[0] == pytest.approx(2.5)
    assert table(2.5).lengths_m(np.array([[-1.0, 0.0, 0.0]]), goal)[0] == pytest.approx(1.0)
    assert table().lengths_m(np.array([[10.0, 0.0, 0.0]]), goal)[0] == 0.0, "off the table"
    # Many poses against one goal, or pose by pose: the same lookup.
    many = np.array([[0.4, 0.2, 1.0], [-2.0, 1.0, -0.3], [0.0, 0.0, 0.0]])
    assert table().lengths_m(many, goal).shape == (3,)
    assert table().lengths_m(many, goal)[2] == 0.0


def test_the_wavefront_measures_8_connected_distance_around_walls():
    free = np.ones((10, 10), dtype=bool)
    dist, coarse = wavefront_distance_m(free, 0.1, (0.0, 0.0), 0.1, np.array([0.05, 0.05]))
    assert coarse == pytest.approx(0.1)
    assert dist[0, 0] == 0.0
    assert dist[0, 9] == pytest.approx(0.9)
    assert dist[9, 9] == pytest.approx(9 * math.sqrt(2) * 0.1)
    assert dist[3, 9] == pytest.approx(6 * 0.1 + 3 * math.sqrt(2) * 0.1)
    # A wall across the grid with a gap at the top end: the way round is longer.
    free[:8, 5] = False
    walled, _ = wavefront_distance_m(free, 0.1, (0.0, 0.0), 0.1, np.array([0.05, 0.05]))
    assert np.isinf(walled[:8, 5]).all()
    assert walled[0, 9] > dist[0, 9] + 1.0


def test_the_wavefront_proves_an_enclosed_or_blocked_goal_unreachable():
    free = np.ones((12, 12), dtype=bool)
    free[3:9, 3] = free[3:9, 8] = free[3, 3:9] = free[8, 3:9] = False  # a closed ring
    dist, _ = wavefront_distance_m(free, 0.1, (0.0, 0.0), 0.1, np.array([0.55, 0.55]))
    assert np.isfinite(dist[5, 5]) and np.isinf(dist[0, 0])
    blocked_goal, _ = wavefront_distance_m(free, 0.1, (0.0, 0.0), 0.1, np.array([0.35, 0.35]))
    assert np.isinf(blocked_goal).all()
    off_grid, _ = wavefront_distance_m(free, 0.1, (0.0, 0.0), 0.1, np.array([5.0, 0.0]))
    assert np.isinf(off_grid).all()


def test_coarsening_keeps_every_passage_open():
    # A one-cell gap in a fine wall stays open on a grid three times coarser.
    free = np.ones((30, 30), dtype=bool)
    free[:, 15] = False
    free[20, 15] = True
    dist, coarse = wavefront_distance_m(free, 0.1, (-1.5, -1.5), 0.3, np.array([-1.4, -1.4]))
    assert coarse == pytest.approx(0.3) and dist.shape == (10, 10)
    assert np.isfinite(dist[0, 9])
