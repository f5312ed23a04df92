"""The rover in a running world: drive and steering on flat ground, reads, resets and contacts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rescue_env.mission.config import fidelity_preset
from rescue_env.sim.bullet import LINK_FRAME, Sim
from rescue_env.sim.kinematics import ackermann_steer_angles
from rescue_env.sim.physics_config import PhysicsConfig
from rescue_env.sim.rover import Rover
from rescue_env.sim.rover_config import RoverConfig
from rescue_env.sim.terrain import TerrainConfig, build_terrain


def test_rests_on_its_wheels_at_the_configured_clearance(flat_rover):
    pos, quat, lin, _ = flat_rover.read_base()
    assert pos[2] == pytest.approx(flat_rover.config.wheel_radius_m, abs=2e-3)
    assert flat_rover.wheel_load_fraction() == pytest.approx(1.0, abs=0.02)
    assert flat_rover.belly_load_fraction() == 0.0
    assert not flat_rover.is_flipped()


@pytest.mark.parametrize("shape", ["cylinder", "sphere"])
@pytest.mark.parametrize("throttle", [1.0, 0.5, -0.8])
def test_straight_driving_reaches_the_commanded_speed(shape, throttle, drive):

    physics = PhysicsConfig.fast() if shape == "sphere" else PhysicsConfig()
    with Sim(physics) as sim:
        build_terrain(sim, TerrainConfig(kind="flat"))
        rover = Rover(sim, "rover_0", RoverConfig(wheel_shape=shape))
        drive(sim, rover, throttle, 0.0, 1.0)
        p0 = rover.read_base()[0]
        drive(sim, rover, throttle, 0.0, 2.0)
        p1 = rover.read_base()[0]
        commanded = throttle * rover.config.max_speed_mps
        travelled = (p1 - p0)[:2] / 2.0
        assert travelled[0] == pytest.approx(commanded, rel=0.10)
        assert abs(travelled[1]) < 0.01 * abs(commanded)


@pytest.mark.parametrize("steer", [1.0, 0.5, -1.0, -0.4])
def test_turning_radius_matches_the_commanded_curvature(flat_rover, steer, drive, rear_axle_velocity):

    sim, rover = flat_rover.sim, flat_rover
    drive(sim, rover, 1.0, steer, 2.0)
    # Measure the geometric radius of the rear-axle path over a stretch of arc.
    xs = []
    for _ in range(8):
        drive(sim, rover, 1.0, steer, 0.25)
        pos, quat, _, _ = rover.read_base()
        yaw = 2 * math.atan2(quat[2], quat[3])
        x_rear = -rover.config.wheelbase_m / 2
        xs.append((pos[0] + x_rear * math.cos(yaw), pos[1] + x_rear * math.sin(yaw)))
    pts = np.array(xs)
    # Least-squares circle fit (Kasa): x^2 + y^2 = 2 a x + 2 b y + c.
    A = np.column_stack([2 * pts[:, 0], 2 * pts[:, 1], np.ones(len(pts))])
    a, b, c = np.linalg.lstsq(A, (pts**2).sum(axis=1), rcond=None)[0]
    radius = math.sqrt(c + a * a + b * b)
    expected = rover.config.min_turn_radius_m / abs(steer)
    assert radius == pytest.approx(expected, rel=0.10)
    v_rear, yaw_rate = rear_axle_velocity(rover)
    assert math.copysign(1.0, yaw_rate) == math.copysign(1.0, steer)
    assert np.hypot(*v_rear) / abs(yaw_rate) == pytest.approx(expected, rel=0.10)


@pytest.mark.parametrize(("throttle", "steer"), [(1.0, 0.0), (-0.8, 0.0), (1.0, 1.0), (0.6, -0.5)])
def test_fast_preset_drives_at_the_commanded_speed_and_radius(throttle, steer, drive, rear_axle_velocity):
    # The fast fidelity as the env builds it (50 Hz physics, sphere wheels): softer, but the
    # commands must still mean what they say.
    physics, config, _ = fidelity_preset("fast")
    with Sim(physics) as sim:
        build_terrain(sim, TerrainConfig(kind="flat"))
        rover = Rover(sim, "rover_0", config)
        drive(sim, rover, throttle, steer, 3.0)
        v_rear, yaw_rate = rear_axle_velocity(rover)
        speed = float(np.hypot(*v_rear))
        assert speed == pytest.approx(abs(throttle) * config.max_speed_mps, rel=0.10)
        if steer == 0.0:
            assert abs(yaw_rate) < 0.01
        else:
            assert math.copysign(1.0, yaw_rate * throttle) == math.copysign(1.0, steer)
            assert speed / abs(yaw_rate) == pytest.approx(config.min_turn_radius_m / abs(steer), rel=0.10)


@pytest.mark.parametrize("steer", [1.0, -0.6])
def test_inner_wheel_steers_more_with_true_ackermann_angles(flat_rover, steer, drive):

    sim, rover = flat_rover.sim, flat_rover
    drive(sim, rover, 0.5, steer, 1.0)
    angles = rover.read_joints()[2]
    expected = ackermann_steer_angles(steer / rover.config.min_turn_radius_m, rover.config.geometry)
    np.testing.assert_allclose(angles, expected, atol=0.01)
    inner, outer = (0, 1) if steer > 0 else (1, 0)
    assert abs(angles[inner]) > abs(angles[outer]) + 0.05
    assert np.all(np.sign(angles) == np.sign(steer))


def test_steering_is_rate_limited(flat_rover):
    sim, rover = flat_rover.sim, flat_rover
    rate = rover.config.steer_rate_limit_radps
    rover.command(0.0, 1.0)
    sim.step(round(0.1 * sim.physics.rate_hz))
    angles = rover.read_joints()[2]
    assert np.all(np.abs(angles) <= rate * 0.1 * 1.05)
    assert abs(angles[0]) > rate * 0.1 * 0.5  # it is moving towards the target


def test_wheel_angles_are_cumulative_and_positive_forward(flat_rover, drive):
    sim, rover = flat_rover.sim, flat_rover
    drive(sim, rover, 1.0, 0.0, 6.0)  # ~1.8 m: more than two turns of a 0.13 m wheel
    angles, speeds, _ = rover.read_joints()
    x = rover.read_base()[0][0]
    assert np.all(angles > 2 * math.pi)
    np.testing.assert_allclose(angles * rover.config.wheel_radius_m, x, rtol=0.05)
    np.testing.assert_allclose(speeds, rover.wheel_speed_targets_radps, rtol=0.02)


def test_one_wheel_turn_rolls_one_circumference(flat_rover, drive):
    # The lugged hull's vertices sit just outside the radius so that its perimeter is the circle's.
    sim, rover = flat_rover.sim, flat_rover
    start_angle, start_x = rover.read_joints()[0], rover.read_base()[0][0]
    drive(sim, rover, 0.5, 0.0, 6.0)
    turned = rover.read_joints()[0] - start_angle
    travelled = rover.read_base()[0][0] - start_x
    np.testing.assert_allclose(travelled / turned, rover.config.wheel_radius_m, rtol=0.01)


def test_idle_wheels_roll_freely_while_braked_ones_hold(flat_rover):
    sim, rover = flat_rover.sim, flat_rover

    def pushed(seconds: float = 1.0) -> float:
        start = rover.read_base()[0][0]
        for _ in range(round(seconds * sim.physics.rate_hz)):
            sim.apply_external_force(rover.body_id, -1, (10.0, 0.0, 0.0), (0.0, 0.0, 0.0), LINK_FRAME)
            sim.step(1)
        return float(rover.read_base()[0][0] - start)

    rover.command(0.0, 0.0)  # wheels held at zero speed: a brake
    assert abs(pushed()) < 0.01
    rover.idle()
    assert rover.last_command[0] == 0.0 and not np.any(rover.wheel_speed_targets_radps)
    assert pushed() > 0.5  # about 10 N / 5 kg for a second
    rover.command(0.0, 0.0)
    sim.step(100)
    assert abs(pushed()) < 0.01


def test_non_finite_commands_are_rejected_naming_the_field(flat_rover):
    for throttle, steer, field in [
        (math.nan, 0.0, "throttle"),
        (0.0, math.inf, "steer"),
        ("x", 0.0, "throttle"),
    ]:
        with pytest.raises(ValueError, match=field):
            flat_rover.command(throttle, steer)


def test_out_of_range_commands_are_clipped(flat_rover):
    flat_rover.command(3.0, -7.0)
    assert flat_rover.last_command == (1.0, -1.0)
    clipped = flat_rover.wheel_speed_targets_radps
    flat_rover.command(1.0, -1.0)
    np.testing.assert_array_equal(flat_rover.wheel_speed_targets_radps, clipped)


def test_tow_points_follow_the_body(flat_rover):
    cfg = flat_rover.config
    flat_rover.reset_pose((1.0, 2.0), yaw_rad=math.pi / 2)
    front = flat_rover.tow_point_world("front")
    rear = flat_rover.tow_point_world("rear")
    z0 = flat_rover.read_base()[0][2]
    np.testing.assert_allclose(front[:2], [1.0, 2.0 + cfg.tow_point_front_m[0]], atol=1e-6)
    np.testing.assert_allclose(rear[:2], [1.0, 2.0 + cfg.tow_point_rear_m[0]], atol=1e-6)
    assert front[2] == pytest.approx(z0 + cfg.tow_point_front_m[2])
    with pytest.raises(ValueError, match="side"):
        flat_rover.tow_point_world("side")


def test_reset_pose_zeroes_motion_and_joints(flat_rover, drive):
    sim, rover = flat_rover.sim, flat_rover
    drive(sim, rover, 1.0, 1.0, 2.0)
    rover.reset_pose((3.0, -1.0, 0.0), yaw_rad=0.3)
    pos, quat, lin, ang = rover.read_base()
    angles, speeds, steer = rover.read_joints()
    np.testing.assert_allclose(pos[:2], [3.0, -1.0])
    assert 2 * math.atan2(quat[2], quat[3]) == pytest.approx(0.3)
    assert not np.any(lin) and not np.any(ang)
    assert not np.any(angles) and not np.any(speeds) and not np.any(steer)
    assert rover.last_command == (0.0, 0.0)
    sim.step(100)
    assert np.linalg.norm(rover.read_base()[2]) < 1e-3


def _idle_motion(sim: Sim, rover: Rover, seconds: float) -> tuple[float, float]:
    """Largest base displacement (m) and speed (m/s), step by step, over ``seconds`` without commands."""
    start = rover.read_base()[0]
    moved = speed = 0.0
    for _ in range(round(seconds * sim.physics.rate_hz)):
        sim.step(1)
        pos, _, lin, _ = rover.read_base()
        moved = max(moved, float(np.linalg.norm(pos - start)))
        speed = max(speed, float(np.linalg.norm(lin)))
    return moved, speed


@pytest.mark.parametrize("shape", ["cylinder", "sphere"])
@pytest.mark.parametrize("ground", ["flat", "rocky"])
def test_reset_pose_leaves_the_rover_at_rest_without_settling(sim, shape, ground, drive):
    # A reset straight after driving, with no settling steps at all: 0.5 s of physics with
    # the motors holding still, as the reset leaves them, must find the rover at rest (a
    # drop-in would fall 5 mm and land at 0.3 m/s).
    x, y, yaw = 1.3, -0.7, 0.4
    if ground == "flat":
        terrain = build_terrain(sim, TerrainConfig(kind="flat"))
    else:
        terrain = build_terrain(sim, TerrainConfig(kind="rocky", keep_clear=((x, y, 0.8),)), seed=5)
    ground_z = terrain.max_height_near(x, y, 0.5)
    rover = Rover(sim, "rover_0", RoverConfig(wheel_shape=shape), (x, y, ground_z), yaw)
    drive(sim, rover, 1.0, 0.6, 1.0)
    rover.reset_pose((x, y, ground_z), yaw)
    sim.step(1)
    assert np.linalg.norm(rover.read_base()[2]) < 1e-3  # at rest from the first step
    moved, speed = _idle_motion(sim, rover, 0.5)
    assert moved < 2e-4
    assert speed < 1e-3
    assert rover.wheel_load_fraction() == pytest.approx(1.0, abs=0.02)


@pytest.mark.parametrize("shape", ["cylinder", "sphere"])
def test_a_reset_start_does_not_depend_on_what_ran_before(shape, drive):
    # The recorder's and the env's reset: restore the snapshot of the freshly built world,
    # then place the rover. Contact points cached from before the reset must not leak
    # into the new start, whatever the rover did in between.
    start, other = ((0.1, -0.05, 0.02), (0.6, 0.3, -0.3))

    def episode(sim: Sim, rover: Rover, built: int, pose: tuple, terrain) -> list:
        sim.restore_snapshot(built)
        x, y, yaw = pose
        rover.reset_pose((x, y, terrain.max_height_near(x, y, 0.5)), yaw)
        sim.step(10)
        trajectory = []
        for throttle, steer in ((0.8, 0.0), (0.8, 0.6), (-0.5, -0.4)):
            drive(sim, rover, throttle, steer, 0.5)
            trajectory.append(_state(rover))
        return trajectory

    def world() -> tuple[Sim, Rover, int, object]:
        sim = Sim(PhysicsConfig.fast(rate_hz=100.0))
        keep = ((start[0], start[1], 0.8), (other[0], other[1], 0.8))
        terrain = build_terrain(sim, TerrainConfig(kind="rocky", size_m=(6.0, 6.0), keep_clear=keep), seed=3)
        rover = Rover(sim, "rover_0", RoverConfig(wheel_shape=shape), (start[0], start[1], 0.0), start[2])
        return sim, rover, sim.save_snapshot(), terrain

    sim, rover, built, terrain = world()
    fresh = episode(sim, rover, built, start, terrain)
    sim.close()
    sim, rover, built, terrain = world()
    episode(sim, rover, built, other, terrain)
    again = [episode(sim, rover, built, start, terrain) for _ in range(2)]
    sim.close()
    assert again == [fresh, fresh]


def test_flipped_rover_is_detected(flat_rover):
    sim, rover = flat_rover.sim, flat_rover
    upside_down = (1.0, 0.0, 0.0, 0.0)
    sim.reset_base_pose(rover.body_id, (0, 0, 0.5), upside_down)
    sim.step(200)
    assert rover.is_flipped()
    assert rover.tilt_rad() > math.radians(150)


def test_contacts_between_two_rovers_are_reported(sim, drive):
    build_terrain(sim, TerrainConfig(kind="flat"))
    a = Rover(sim, "rover_0", position_m=(0.0, 0.0))
    b = Rover(sim, "rover_1", position_m=(1.2, 0.0))
    sim.step(20)
    assert not a.is_touching(b.body_id)
    assert a.contact_force_n(b.body_id) == 0.0
    drive(sim, a, 1.0, 0.0, 3.0)
    assert a.is_touching(b.body_id)
    assert a.contact_force_n(b.body_id) > 0.0


def test_chassis_contacts_report_what_rests_on_the_body(flat_rover):
    sim, rover = flat_rover.sim, flat_rover
    assert rover.chassis_contacts() == {}  # only the wheels touch the ground
    box = sim.create_box((0.05, 0.05, 0.05), 2.0, (0, 0, 0.5))
    sim.step(200)
    contacts = rover.chassis_contacts()
    assert set(contacts) == {box}
    assert contacts[box] == pytest.approx(2.0 * 9.81, rel=0.05)
    assert rover.belly_load_fraction() == 0.0  # on the deck, pressing down, not carrying the rover


PROFILE = [(1.0, 0.0), (0.8, 1.0), (-0.5, -0.7), (1.0, 0.3)]


def _state(rover: Rover) -> tuple:
    return tuple(np.concatenate(rover.read_base())) + tuple(np.concatenate(rover.read_joints()))


def test_same_commands_give_bit_identical_trajectories_across_interleaved_sims(drive):
    def world() -> tuple[Sim, Rover]:
        sim = Sim()
        build_terrain(sim, TerrainConfig(kind="flat"))
        return sim, Rover(sim, "rover_0", position_m=(0.1, -0.2), yaw_rad=0.2)

    lone_sim, lone = world()
    lone_traj = []
    for throttle, steer in PROFILE:
        drive(lone_sim, lone, throttle, steer, 0.5)
        lone_traj.append(_state(lone))
    lone_sim.close()
    (sa, ra), (sb, rb) = world(), world()
    traj_a, traj_b = [], []
    for throttle, steer in PROFILE:
        for s, r, t in ((sa, ra, traj_a), (sb, rb, traj_b)):
            drive(s, r, throttle, steer, 0.5)
            t.append(_state(r))
    sa.close()
    sb.close()
    assert traj_a == lone_traj
    assert traj_b == lone_traj


def test_snapshot_restore_and_recommand_replays_bit_identically(flat_rover, drive):
    sim, rover = flat_rover.sim, flat_rover
    drive(sim, rover, 0.7, 0.5, 1.0)
    snap = sim.save_snapshot()
    drive(sim, rover, -0.4, -1.0, 1.0)
    first = _state(rover)
    sim.restore_snapshot(snap)
    rover.command(0.7, 0.5)  # motor targets are not part of a snapshot
    drive(sim, rover, -0.4, -1.0, 1.0)
    assert _state(rover) == first
