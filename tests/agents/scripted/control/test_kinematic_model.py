"""The kinematic test rover: exact arcs, clipped commands, traction, actuator lags and seeded slip."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.scripted.control.kinematic_model import KinematicModelConfig, KinematicRover
from rescue_env.mission.geometry import RoverSpec

SPEC = RoverSpec()


def test_full_lock_drives_the_minimum_turning_circle():
    rover = KinematicRover(SPEC, [0.0, 0.0, 0.0], KinematicModelConfig(dt_s=0.01))
    poses = np.array([rover.step_command(1.0, 1.0) for _ in range(3000)])
    # Left turn: the centre is at (0, R); every pose is R from it.
    radius = np.hypot(poses[:, 0], poses[:, 1] - SPEC.min_turn_radius_m)
    assert np.allclose(radius, SPEC.min_turn_radius_m, atol=1e-9)
    travelled = 3000 * 0.01 * SPEC.max_speed_mps
    assert math.remainder(poses[-1, 2] - travelled / SPEC.min_turn_radius_m, 2 * math.pi) == pytest.approx(
        0.0
    )


def test_commands_are_clipped_to_the_rover_limits():
    rover = KinematicRover(SPEC, [0.0, 0.0, 0.0], KinematicModelConfig(dt_s=0.1))
    rover.step(5.0, 10.0)
    assert rover.ground_speed_mps == pytest.approx(SPEC.max_speed_mps)
    pose = rover.pose
    assert pose[2] == pytest.approx(SPEC.max_speed_mps * 0.1 * SPEC.max_curvature_1pm)
    rover.step_command(-3.0, 0.0)
    assert rover.ground_speed_mps == pytest.approx(-SPEC.max_speed_mps)


def test_zero_traction_spins_the_wheels_in_place():
    rover = KinematicRover(SPEC, [1.0, 2.0, 0.5], KinematicModelConfig(dt_s=0.1))
    for _ in range(20):
        rover.step_command(0.8, 0.3, traction=0.0)
    assert rover.pose == pytest.approx([1.0, 2.0, 0.5])
    assert rover.ground_speed_mps == 0.0
    assert rover.wheel_speed_mps == pytest.approx(0.8 * SPEC.max_speed_mps)


def test_actuator_lag_is_first_order():
    cfg = KinematicModelConfig(dt_s=0.1, speed_time_constant_s=0.5, steer_time_constant_s=0.2)
    rover = KinematicRover(SPEC, [0.0, 0.0, 0.0], cfg)
    rover.step(0.3, 0.0)
    assert rover.wheel_speed_mps == pytest.approx(0.3 * (1 - math.exp(-0.2)))
    for _ in range(100):
        rover.step(0.3, 0.0)
    assert rover.wheel_speed_mps == pytest.approx(0.3)


def test_noise_is_seeded_and_per_instance():
    cfg = KinematicModelConfig(dt_s=0.1, curvature_noise_std_1pm=0.1, speed_noise_frac=0.1)

    def run(seed):
        rover = KinematicRover(SPEC, [0.0, 0.0, 0.0], cfg, rng=np.random.default_rng(seed))
        return np.array([rover.step_command(0.8, 0.2) for _ in range(50)])

    a = run(1)
    assert np.array_equal(a, run(1))
    assert not np.array_equal(a, run(2))
    with pytest.raises(ValueError, match="rng"):
        KinematicRover(SPEC, [0.0, 0.0, 0.0], cfg)


def test_bad_input_is_rejected():
    rover = KinematicRover(SPEC, [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="speed_mps"):
        rover.step(np.nan, 0.0)
    with pytest.raises(ValueError, match="traction"):
        rover.step(0.1, 0.0, traction=1.5)
    with pytest.raises(ValueError, match="throttle"):
        rover.step_command(np.inf, 0.0)
    with pytest.raises(ValueError, match="pose"):
        KinematicRover(SPEC, [0.0, 0.0])
    with pytest.raises(ValueError, match="dt_s"):
        KinematicModelConfig(dt_s=0.0)
    with pytest.raises(ValueError, match=r"KinematicModelConfig\.steer_time_constant_s.*-1\.0"):
        KinematicModelConfig(steer_time_constant_s=-1.0)
    with pytest.raises(ValueError, match=r"KinematicModelConfig\.speed_noise_frac.*nan"):
        KinematicModelConfig(speed_noise_frac=math.nan)


def test_the_pose_heading_stays_wrapped_and_time_advances():
    rover = KinematicRover(SPEC, [0.0, 0.0, 3.0], KinematicModelConfig(dt_s=0.1))
    for _ in range(40):
        pose = rover.step_command(1.0, 1.0)
        assert -math.pi <= pose[2] < math.pi
    assert rover.time_s == pytest.approx(4.0)
    # The returned pose is a copy: changing it does not move the rover.
    pose[0] += 10.0
    assert rover.pose[0] != pose[0]
