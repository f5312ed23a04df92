"""The path follower and the waypoint follower, driven on the kinematic rover."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.scripted.control.kinematic_model import KinematicModelConfig, KinematicRover
from agents.scripted.control.path import Path
from agents.scripted.control.pure_pursuit import PurePursuitFollower, PursuitConfig, WaypointFollower
from rescue_env.mission.geometry import RoverSpec
from rescue_env.mission.lane_driving import StallRecoveryConfig

SPEC = RoverSpec()
# Actuator lags of the order of the simulated rover's steering servo and drive ramp.
LAGGY = KinematicModelConfig(dt_s=0.05, steer_time_constant_s=0.2, speed_time_constant_s=0.3)


def drive(follower: PurePursuitFollower, rover: KinematicRover, max_time_s: float = 300.0):
    commands, poses = [], []
    while not follower.done and rover.time_s < max_time_s:
        cmd = follower.command(rover.pose)
        commands.append(cmd)
        rover.step_command(cmd.throttle, cmd.steer)
        poses.append(rover.pose)
    return commands, np.array(poses)


def test_tracks_a_straight_line_from_an_offset_start():
    path = Path.from_segments([0.0, 0.0, 0.0], [(0.0, 8.0)])
    rover = KinematicRover(SPEC, [0.0, 0.4, 0.3], LAGGY)
    commands, poses = drive(PurePursuitFollower(path, SPEC), rover)
    assert commands[-1].done
    cte = np.abs([c.cross_track_m for c in commands])
    settled = poses[:, 0] > 3.0
    assert cte[settled].max() < 0.02
    assert np.hypot(*(poses[-1, :2] - [8.0, 0.0])) < 0.15
    # Straight line: full cruise speed once settled, well before the goal.
    mid = (poses[:, 0] > 3.0) & (poses[:, 0] < 6.0)
    assert np.allclose([c.throttle for c, m in zip(commands, mid, strict=True) if m], 0.25 / 0.3, atol=1e-6)


@pytest.mark.parametrize("radius_m", [1.2, 2.0, 4.0])
def test_tracks_circles_within_the_turning_limit(radius_m):
    path = Path.from_segments([0.0, 0.0, 0.0], [(1.0 / radius_m, 1.5 * 2 * math.pi * radius_m)])
    rover = KinematicRover(SPEC, [0.0, 0.0, 0.0], LAGGY)
    commands, poses = drive(PurePursuitFollower(path, SPEC), rover)
    assert commands[-1].done
    radial = np.abs(np.hypot(poses[:, 0], poses[:, 1] - radius_m) - radius_m)
    # Before the final straight-on run-out to the goal, the rover stays on the circle.
    on_circle = np.array([c.remaining_m > 1.0 for c in commands])
    assert radial[on_circle].max() < 0.03
    assert np.abs(np.array([c.steer for c in commands])).max() <= 1.0


def test_slows_in_sharp_turns_and_near_the_goal():
    tight = Path.from_segments([0.0, 0.0, 0.0], [(1.0 / 1.2, 6.0)])
    straight = Path.from_segments([0.0, 0.0, 0.0], [(0.0, 6.0)])
    t_tight = PurePursuitFollower(tight, SPEC).command([0.0, 0.0, 0.0]).throttle
    t_straight = PurePursuitFollower(straight, SPEC).command([0.0, 0.0, 0.0]).throttle
    assert 0.0 < t_tight < 0.7 * t_straight
    follower = PurePursuitFollower(straight, SPEC)
    near = follower.command([5.7, 0.0, 0.0]).throttle
    assert 0.0 < near < 0.5 * t_straight


def test_follows_reverse_segments_through_a_cusp():
    # Forward, then back up on an arc (a three-point-turn leg).
    path = Path.from_segments([0.0, 0.0, 0.0], [(0.0, 3.0), (-1.0 / 1.5, -2.5), (0.0, -1.0)])
    assert [gear for _, _, gear in path.runs()] == [1, -1]
    rover = KinematicRover(SPEC, [0.0, 0.0, 0.0], LAGGY)
    follower = PurePursuitFollower(path, SPEC)
    commands, poses = drive(follower, rover)
    assert commands[-1].done
    gears = [c.gear for c in commands]
    assert gears[0] == 1 and gears[-1] == -1
    reversing = np.array([c.throttle < 0 for c in commands])
    assert reversing.any() and np.all(np.array(gears)[reversing] == -1)
    assert np.abs([c.cross_track_m for c in commands]).max() < 0.1
    assert np.hypot(*(poses[-1, :2] - path.goal[:2])) < 0.15
    assert abs(math.remainder(poses[-1, 2] - path.goal[2], 2 * math.pi)) < math.radians(5)


def test_progress_is_monotone_and_reaches_the_end():
    path = Path.from_segments([0.0, 0.0, 0.0], [(0.0, 2.0), (0.5, 3.0), (0.0, 2.0)])
    rover = KinematicRover(SPEC, [0.0, 0.1, 0.0], LAGGY)
    commands, _ = drive(PurePursuitFollower(path, SPEC), rover)
    progress = np.array([c.progress_m for c in commands])
    assert np.all(np.diff(progress) >= -1e-9)
    assert commands[-1].remaining_m < 0.1
    assert commands[-1].progress_fraction > 0.98
    assert commands[0].progress_fraction < 0.05


def test_self_crossing_path_does_not_skip_ahead():
    # A full loop passes back over its own start: progress must not jump to the end.
    r = 1.5
    path = Path.from_segments([0.0, 0.0, 0.0], [(1.0 / r, 2 * math.pi * r), (0.0, 3.0)])
    rover = KinematicRover(SPEC, [0.0, 0.0, 0.0], LAGGY)
    commands, poses = drive(PurePursuitFollower(path, SPEC), rover)
    assert commands[-1].done
    assert poses[:, 1].max() > 2 * r - 0.1, "the rover must drive the loop"
    assert poses[-1, 0] > 2.5


def test_reports_off_path_and_rejects_bad_input():
    path = Path.from_segments([0.0, 0.0, 0.0], [(0.0, 5.0)])
    follower = PurePursuitFollower(path, SPEC)
    assert follower.command([1.0, 2.0, 0.0]).off_path
    assert not follower.command([1.0, 0.1, 0.0]).off_path
    with pytest.raises(ValueError, match="pose"):
        follower.command([np.nan, 0.0, 0.0])
    with pytest.raises(ValueError, match="pose"):
        follower.command([0.0, 0.0])
    with pytest.raises(ValueError, match="path"):
        PurePursuitFollower(np.zeros((5, 3)), SPEC)
    with pytest.raises(ValueError, match="PursuitConfig.lookahead_max_m"):
        PursuitConfig(lookahead_min_m=1.0, lookahead_max_m=0.5)
    with pytest.raises(ValueError, match="PursuitConfig.cruise_speed_mps"):
        PursuitConfig(cruise_speed_mps=-0.1)
    with pytest.raises(ValueError, match=r"PursuitConfig\.turn_slowdown.*1\.0"):
        PursuitConfig(turn_slowdown=1.0)
    with pytest.raises(ValueError, match=r"PursuitConfig\.min_speed_mps"):
        PursuitConfig(min_speed_mps=0.2)


# -- waypoint follower ----------------------------------------------------------------


def run_waypoints(
    follower: WaypointFollower, rover: KinematicRover, max_time_s: float, traction=lambda t, p: 1.0
):
    log = []
    while not follower.done and rover.time_s < max_time_s:
        cmd = follower.command(rover.pose, rover.ground_speed_mps, rover.config.dt_s)
        rover.step_command(cmd.throttle, cmd.steer, traction(rover.time_s, rover.pose))
        log.append((cmd, rover.pose))
    return log


def test_waypoint_follower_reaches_each_waypoint_in_order():
    waypoints = np.array([[4.0, 0.0], [6.0, 4.0], [2.0, 7.0], [-2.0, 4.0]])
    rover = KinematicRover(SPEC, [0.0, 0.0, 0.0], LAGGY)
    follower = WaypointFollower(waypoints, SPEC)
    log = run_waypoints(follower, rover, 300.0)
    assert follower.done
    reached = [cmd.waypoint_index for cmd, _ in log if "waypoint_reached" in cmd.events]
    assert reached == [1, 2, 3, 3]  # index after each advance; the last one ends the list
    poses = np.array([p for _, p in log])
    for wp in waypoints:
        assert np.hypot(*(poses[:, :2] - wp).T).min() < 0.5
    assert all(cmd.throttle >= 0 for cmd, _ in log)


def test_looped_waypoints_keep_lapping():
    square = np.array([[5.0, 0.0], [5.0, 5.0], [0.0, 5.0], [0.0, 0.0]])
    rover = KinematicRover(SPEC, [0.0, 0.0, 0.0], LAGGY)
    follower = WaypointFollower(square, SPEC, loop=True)
    log = run_waypoints(follower, rover, 200.0)
    assert not follower.done
    assert log[-1][0].laps >= 2


def test_waypoint_follower_backs_off_from_a_stall_and_then_gets_there():
    # Loose soil: the wheels spin without progress for the first 4 s of driving.
    waypoints = np.array([[5.0, 0.0], [8.0, 3.0]])
    rover = KinematicRover(SPEC, [0.0, 0.0, 0.0], LAGGY)
    follower = WaypointFollower(waypoints, SPEC, recovery=StallRecoveryConfig(stall_time_s=2.0))
    log = run_waypoints(follower, rover, 200.0, traction=lambda t, p: 0.0 if t < 4.0 else 1.0)
    events = [e for cmd, _ in log for e in cmd.events]
    assert events.index("stall") < events.index("retry") < events.index("waypoint_reached")
    assert follower.done
    stall_step = next(i for i, (cmd, _) in enumerate(log) if "stall" in cmd.events)
    assert log[stall_step][0].throttle < 0
    assert stall_step * LAGGY.dt_s == pytest.approx(2.0, abs=0.3)


def test_waypoint_follower_skips_a_waypoint_it_cannot_reach():
    # A wall at x = 3 stops the rover dead whatever it does; it gives up on that waypoint.
    waypoints = np.array([[6.0, 0.0], [0.0, 4.0]])
    rover = KinematicRover(SPEC, [0.0, 0.0, 0.0], LAGGY)
    recovery = StallRecoveryConfig(stall_time_s=1.0, backoff_time_s=4.0, max_retries=2)
    follower = WaypointFollower(waypoints, SPEC, recovery=recovery)

    def wall(t, pose):
        # Pushing into the wall gets nowhere; turning away along it or backing off does.
        front = pose[:2] + 0.8 * np.array([math.cos(pose[2]), math.sin(pose[2])])
        pushing = rover.wheel_speed_mps > 0 and math.cos(pose[2]) > 0.5
        return 0.0 if front[0] > 3.0 and pushing else 1.0

    log = run_waypoints(follower, rover, 200.0, traction=wall)
    events = [e for cmd, _ in log for e in cmd.events]
    skipped = events.index("waypoint_skipped")
    assert events[:skipped] == ["stall", "retry", "stall", "retry", "gave_up"]
    assert follower.done, "after skipping it drives on to the last waypoint"
    poses = np.array([p for _, p in log])
    assert np.hypot(*(poses[-1, :2] - waypoints[1])) < 0.6


def test_waypoint_follower_rejects_bad_input():
    with pytest.raises(ValueError, match="waypoints"):
        WaypointFollower(np.zeros((3, 3)), SPEC)
    with pytest.raises(ValueError, match="waypoints"):
        WaypointFollower([[0.0, np.inf]], SPEC)
    with pytest.raises(ValueError, match="2 waypoints"):
        WaypointFollower([[1.0, 1.0]], SPEC, loop=True)
    follower = WaypointFollower([[1.0, 1.0]], SPEC)
    with pytest.raises(ValueError, match="measured_speed_mps"):
        follower.command([0.0, 0.0, 0.0], float("nan"), 0.1)


def test_followers_are_independent_instances():
    path = Path.from_segments([0.0, 0.0, 0.0], [(0.3, 4.0)])
    a, b = PurePursuitFollower(path, SPEC), PurePursuitFollower(path, SPEC)
    for _ in range(5):
        a.command([2.0, 0.5, 0.5])
    first_b = b.command([0.0, 0.0, 0.0])
    fresh = PurePursuitFollower(path, SPEC).command([0.0, 0.0, 0.0])
    assert first_b == fresh
