"""The local height patch: ground, obstacle tops and hazard profiles around a rover, in its own frame."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rescue_env.sim.hazards import SandTrap
from rescue_env.sim.height_patch import HeightPatch
from rescue_env.sim.terrain import Obstacle, Terrain, TerrainConfig, rectangle_footprint


def slope_terrain(obstacles=()) -> Terrain:
    """A plane rising 0.1 m per metre along x, on a 0.1 m grid over [-3, 3]^2."""
    xs = -3.0 + 0.1 * np.arange(61)
    heights = np.repeat(0.1 * xs[:, None], 61, axis=1)
    return Terrain(TerrainConfig(kind="flat"), -1, heights, (-3.0, -3.0), 0.1, list(obstacles))


def test_heights_are_relative_to_the_ground_under_the_rover_and_turn_with_it():
    patch = HeightPatch(slope_terrain(), 5, 0.5)
    grid = patch.sample(1.0, 0.0, 0.0).reshape(5, 5)  # [i along x (behind -> ahead), j along y]
    np.testing.assert_allclose(grid[:, 2], [-0.1, -0.05, 0.0, 0.05, 0.1], atol=1e-12)
    np.testing.assert_allclose(grid[2], 0.0, atol=1e-12)  # level across the slope
    # Facing +y the slope rises to the rover's right (its -y, the grid's first columns).
    turned = patch.sample(1.0, 0.0, math.pi / 2).reshape(5, 5)
    np.testing.assert_allclose(turned[2], [0.1, 0.05, 0.0, -0.05, -0.1], atol=1e-12)


def test_a_sample_inside_a_footprint_reads_the_obstacle_top():
    rock = Obstacle("boulder", (1.0, 0.0), 0.3, 0.25, rectangle_footprint((1.0, 0.0), 0.4, 0.4, 0.0))
    terrain = slope_terrain([rock])
    patch = HeightPatch(terrain, 5, 0.5)
    grid = patch.sample(0.0, 0.0, 0.0).reshape(5, 5)
    top = float(terrain.height_at(1.0, 0.0)) + 0.25  # the top above the ground at its centre
    assert grid[4, 2] == pytest.approx(top)
    assert grid[3, 2] == pytest.approx(0.05) and grid[4, 1] == pytest.approx(0.1)  # beside it: ground
    poses = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, math.pi], [1.0, -1.0, math.pi / 2]])
    many = patch.sample_many(poses)
    for row, pose in zip(many, poses, strict=True):
        np.testing.assert_array_equal(row, patch.sample(*pose))
    assert many[1].reshape(5, 5)[2, 2] == 0.0 and many[1].max() == pytest.approx(top - 0.2)


def test_a_profile_replaces_its_obstacles_footprint():
    trap = SandTrap(position_m=(0.0, 0.0))
    footprint = Obstacle(
        "sand_trap", trap.position_m, trap.clear_radius_m, trap.back_wall_height_m, trap.footprint_m(), 7
    )
    terrain = slope_terrain([footprint])
    flat_topped = HeightPatch(terrain, 9, 0.2)
    profiled = HeightPatch(terrain, 9, 0.2, profiles=(trap.profile_at,), skip_body_ids=(7,))
    pose = np.array([[-0.4, 0.0, 0.0]])  # on the sand floor
    assert np.ptp(flat_topped.sample_many(pose)) < 0.1  # inside the footprint everything reads its top
    got = profiled.sample_many(pose)[0].reshape(9, 9)
    x = -0.4 + 0.2 * (np.arange(9) - 4)
    ground = terrain.height_at(x, 0.0)
    # Ground plus the trap's surface above it, relative to the ground under the rover.
    np.testing.assert_allclose(got[:, 4], ground + trap.profile_at(x, np.zeros(9)) - ground[4])
    assert got[4, 4] == pytest.approx(trap.floor_height_m)  # the rover's own centre, on the floor
    assert got[7, 4] == pytest.approx(trap.back_wall_height_m + 0.1 * 0.6)  # up on the bank's flat top
