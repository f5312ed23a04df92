"""Docking geometry: tow points on the centre line and the rescuer's docking goal."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rescue_env.mission.docking import docking_goal_pose, hook_side, tow_point_xy

TOW_X = {"front": 0.42, "rear": -0.42}


def test_tow_points_sit_on_the_centre_line():
    pose = np.array([1.0, 2.0, math.pi / 2])
    np.testing.assert_allclose(tow_point_xy(pose, 0.42), [1.0, 2.42], atol=1e-12)
    np.testing.assert_allclose(tow_point_xy(pose, -0.42), [1.0, 1.58], atol=1e-12)


def test_docking_goal_puts_the_claw_at_the_hook_facing_it():
    for victim_yaw in (0.0, 1.0, -2.5):
        victim = np.array([1.0, 2.0, victim_yaw])
        for side in ("front", "rear"):
            goal = docking_goal_pose(victim, side, "rear", TOW_X, 0.1)
            claw = tow_point_xy(goal, TOW_X["rear"])
            hook = tow_point_xy(victim, TOW_X[side])
            assert np.linalg.norm(claw - hook) == pytest.approx(0.1)
            # Rear claw faces the hook: the rescuer's rear axis points at the victim's tow point.
            rear_axis = -np.array([math.cos(goal[2]), math.sin(goal[2])])
            assert rear_axis @ (hook - claw) / 0.1 == pytest.approx(1.0)


def test_a_front_claw_faces_the_hook_too_and_the_yaw_is_wrapped():
    victim = np.array([0.0, 0.0, 3.0])
    goal = docking_goal_pose(victim, "rear", "front", TOW_X, 0.2)
    claw = tow_point_xy(goal, TOW_X["front"])
    hook = tow_point_xy(victim, TOW_X["rear"])
    assert np.linalg.norm(claw - hook) == pytest.approx(0.2)
    front_axis = np.array([math.cos(goal[2]), math.sin(goal[2])])
    assert front_axis @ (hook - claw) / 0.2 == pytest.approx(1.0)
    assert -math.pi <= goal[2] <= math.pi


@pytest.mark.parametrize(
    ("victim", "rescuer", "side"),
    [
        ((0.0, 0.0, 0.0), (-4.0, 0.0, 0.0), "rear"),  # behind it: the way it came
        ((0.0, 0.0, 0.0), (4.0, 0.5, math.pi), "front"),  # well ahead
        ((0.0, 0.0, 0.0), (0.8, 3.0, 0.0), "rear"),  # abreast, less than 1 m ahead
        # A trap yawed by 0.6 rad: 2 m ahead in world x is only 0.24 m ahead along the victim's heading...
        ((0.0, 0.0, 0.6), (2.0, -2.5, 0.0), "rear"),
        # ...and 1.5 m ahead in x, to its left, is 2.6 m ahead along it.
        ((0.0, 0.0, 0.6), (1.5, 2.5, 0.0), "front"),
    ],
)
def test_the_auto_hook_is_the_rear_unless_the_rescuer_is_clearly_ahead_along_the_victim(
    victim, rescuer, side
):
    v, r = np.array(victim), np.array(rescuer)
    assert hook_side("auto", v, r, 1.0) == side
    # A fixed choice is kept wherever the rescuer is.
    assert hook_side("rear", v, r, 1.0) == "rear" and hook_side("front", v, r, 1.0) == "front"
