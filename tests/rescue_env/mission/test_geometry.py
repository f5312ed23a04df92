"""Poses, frames, normalized commands and the rover spec shared by the drivers and the scripted team."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rescue_env.mission.geometry import (
    RoverSpec,
    as_points,
    as_pose,
    body_point_world,
    chassis_to_reference,
    command_from_motion,
    integrate_arc,
    motion_from_command,
    peer_pose_world,
    pose_within,
    reference_to_chassis,
    world_to_body,
    wrap_angle,
)
from rescue_env.sim.kinematics import AckermannGeometry

SPEC = RoverSpec()


def test_rover_spec_validation_and_geometry():
    with pytest.raises(ValueError, match="min_turn_radius_m"):
        RoverSpec(min_turn_radius_m=0.0)
    with pytest.raises(ValueError, match="rear_axle_offset_m"):
        RoverSpec(rear_axle_offset_m=0.5)
    spec = RoverSpec.from_geometry(AckermannGeometry(wheelbase_m=0.6, track_m=0.4, wheel_radius_m=0.13))
    assert spec.rear_axle_offset_m == pytest.approx(0.3)
    assert spec.body_extent_x_m() == pytest.approx((-0.1, 0.7))


@pytest.mark.parametrize(
    ("field", "value"),
    [("max_speed_mps", -0.3), ("length_m", math.nan), ("width_m", True), ("rear_axle_offset_m", -0.1)],
)
def test_rover_spec_errors_name_the_field_and_the_value(field, value):
    with pytest.raises(ValueError, match=rf"RoverSpec\.{field}.*{value!r}"):
        RoverSpec(**{field: value})


def test_rover_spec_from_the_simulated_rover():
    rover_config = pytest.importorskip("rescue_env.sim.rover").RoverConfig()
    spec = RoverSpec.from_rover_config(rover_config)
    assert spec == SPEC, "the defaults must match the simulated rover"
    assert spec.max_curvature_1pm == pytest.approx(1.0 / rover_config.min_turn_radius_m)
    assert spec.chassis_x_to_reference_x(0.0) == pytest.approx(rover_config.geometry.rear_axle_offset_m)


def test_pose_and_command_conventions():
    chassis = np.array([1.0, 2.0, math.pi / 2])
    ref = chassis_to_reference(chassis, SPEC)
    assert ref == pytest.approx([1.0, 2.0 - SPEC.rear_axle_offset_m, math.pi / 2])
    assert reference_to_chassis(ref, SPEC) == pytest.approx(chassis)
    # A peer 2 m ahead of a rover facing +y, facing back at it.
    peer = peer_pose_world([0.0, 0.0, math.pi / 2], [2.0, 0.0], math.pi)
    assert peer == pytest.approx([0.0, 2.0, -math.pi / 2])
    assert motion_from_command(0.5, -1.0, SPEC) == pytest.approx((0.15, -1.0))
    assert command_from_motion(1.0, 3.0, SPEC) == (1.0, 1.0)
    assert command_from_motion(-0.15, 0.5, SPEC) == pytest.approx((-0.5, 0.5))
    assert wrap_angle(3 * math.pi) == pytest.approx(-math.pi)
    assert np.allclose(wrap_angle(np.array([0.0, 2 * math.pi + 0.1])), [0.0, 0.1])
    with pytest.raises(ValueError, match="peer_rel_yaw_rad"):
        peer_pose_world([0.0, 0.0, 0.0], [1.0, 0.0], float("nan"))


def test_wrap_angle_is_the_same_for_floats_numpy_scalars_and_arrays():
    angles = np.random.default_rng(0).uniform(-20.0, 20.0, 200)
    wrapped = wrap_angle(angles)
    assert np.all((-math.pi <= wrapped) & (wrapped < math.pi))
    for a, w in zip(angles, wrapped, strict=True):
        # Bit for bit: the float path must not change a single trajectory.
        assert wrap_angle(float(a)) == w == wrap_angle(a)
        assert type(wrap_angle(a)) is float


def test_body_and_world_frames_are_inverse():
    pose = np.array([1.0, -2.0, 0.7])
    points = np.array([[0.5, 0.2], [-1.0, 3.0], [0.0, 0.0]])
    world = np.array([body_point_world(pose, *p) for p in points])
    np.testing.assert_allclose(world_to_body(pose, world), points, atol=1e-12)
    for p, w in zip(points, world, strict=True):
        np.testing.assert_allclose(world_to_body(pose, w), p, atol=1e-12)
    assert body_point_world(pose, 1.0) == pytest.approx([1.0 + math.cos(0.7), -2.0 + math.sin(0.7)])
    assert world_to_body(np.array([0.0, 0.0, 0.0]), np.array([1.0, 0.0])).tolist() == [1.0, 0.0]


def test_integrate_arc_is_exact_along_straights_and_circles():
    start = np.array([1.0, 1.0, 0.3])
    ahead = integrate_arc(start, 0.0, 2.0)
    assert ahead == pytest.approx([1.0 + 2 * math.cos(0.3), 1.0 + 2 * math.sin(0.3), 0.3])
    # A full circle of radius 0.8 returns to the start, and half of it sits 1.6 m to the left.
    radius = 0.8
    full = integrate_arc(start, 1 / radius, 2 * math.pi * radius)
    assert full[:2] == pytest.approx(start[:2], abs=1e-12)
    half = integrate_arc(start, 1 / radius, math.pi * radius)
    assert world_to_body(start, half[:2]) == pytest.approx([0.0, 2 * radius], abs=1e-12)
    # Reversing retraces the arc, and samples come back with the arc's shape.
    back = integrate_arc(half, 1 / radius, -math.pi * radius)
    assert back == pytest.approx(start, abs=1e-12)
    samples = integrate_arc(start, -0.5, np.linspace(0.0, 1.0, 5))
    assert samples.shape == (5, 3) and samples[0] == pytest.approx(start)


def test_pose_within_checks_position_and_wrapped_heading():
    goal = np.array([0.0, 0.0, math.pi - 0.01])
    assert pose_within(np.array([0.1, 0.0, -math.pi + 0.01]), goal, 0.15, 0.05)
    assert not pose_within(np.array([0.2, 0.0, goal[2]]), goal, 0.15, 0.05)
    assert not pose_within(np.array([0.0, 0.0, 0.0]), goal, 0.15, 0.05)


def test_pose_and_point_inputs_are_validated():
    assert as_pose((1, 2, 3)).dtype == float
    with pytest.raises(ValueError, match=r"start.*shape"):
        as_pose([1.0, 2.0], "start")
    with pytest.raises(ValueError, match="goal must be finite"):
        as_pose([0.0, np.inf, 0.0], "goal")
    with pytest.raises(ValueError, match="waypoints"):
        as_points(np.zeros((3, 3)), "waypoints")
    with pytest.raises(ValueError, match="at least 2"):
        as_points([[0.0, 0.0]], "waypoints", min_count=2)
    with pytest.raises(ValueError, match="throttle"):
        motion_from_command(math.nan, 0.0, SPEC)
    with pytest.raises(ValueError, match="curvature_1pm"):
        command_from_motion(0.1, math.inf, SPEC)
