"""The claw's capture rule: 3-D distance between the tow points, facing angle on the ground plane."""

from __future__ import annotations

import math

import numpy as np

from rescue_env.sim.capture import CAPTURE_ANGLE_RAD, CAPTURE_DISTANCE_M, capture_geometry, within_capture
from rescue_env.sim.tow_line import TowConfig, TowLine


def test_a_claw_above_the_hook_is_out_of_reach_though_level_with_it_in_plan_view():
    facing = np.array([1.0, 0.0, 0.0]), np.array([-1.0, 0.0, 0.0])
    level = capture_geometry(np.zeros(3), facing[0], np.array([0.1, 0.0, 0.0]), facing[1])
    above = capture_geometry(np.zeros(3), facing[0], np.array([0.1, 0.0, -0.3]), facing[1])
    assert level == (0.1, 0.0) and math.isclose(above[0], math.hypot(0.1, 0.3)) and above[1] == 0.0
    assert within_capture(*level, CAPTURE_DISTANCE_M, CAPTURE_ANGLE_RAD)
    assert not within_capture(*above, CAPTURE_DISTANCE_M, CAPTURE_ANGLE_RAD)


def test_a_pitched_tow_axis_is_not_misaligned_and_the_limits_are_inclusive():
    # The rescuer's axis tilted 23 deg up still faces the hook: the jaws open sideways.
    up = np.array([math.cos(math.radians(23)), 0.0, math.sin(math.radians(23))])
    _, angle = capture_geometry(np.zeros(3), up, np.array([0.2, 0.0, 0.0]), np.array([-1.0, 0.0, 0.0]))
    assert angle < 1e-12
    assert within_capture(CAPTURE_DISTANCE_M, CAPTURE_ANGLE_RAD, CAPTURE_DISTANCE_M, CAPTURE_ANGLE_RAD)
    assert not within_capture(CAPTURE_DISTANCE_M + 1e-9, 0.0, CAPTURE_DISTANCE_M, CAPTURE_ANGLE_RAD)


def test_the_claw_uses_the_rule_with_its_own_limits():
    line = TowLine(TowConfig(capture_distance_m=0.2, capture_angle_rad=0.5))
    assert line.in_capture(0.2, 0.5) and not line.in_capture(0.21, 0.1) and not line.in_capture(0.1, 0.6)
    assert TowConfig().capture_distance_m == CAPTURE_DISTANCE_M
    assert TowConfig().capture_angle_rad == CAPTURE_ANGLE_RAD
