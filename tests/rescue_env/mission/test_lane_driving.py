"""Lane driving: pure-pursuit curvature, stall back-off, and a rover driving its route's legs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rescue_env.mission.geometry import (
    RoverSpec,
    integrate_arc,
    motion_from_command,
    reference_to_chassis,
    wrap_angle,
)
from rescue_env.mission.lane_driving import (
    LaneDriver,
    LaneDriverConfig,
    StallRecovery,
    StallRecoveryConfig,
    WaypointConfig,
    pursuit_curvature,
    slowdown_fraction,
)
from tests.rescue_env.mission.test_rover_view import view

SPEC = RoverSpec()
DT = 0.1


def drive_lane(driver: LaneDriver, start_ref, waypoint_at, steps: int):
    """Closed loop on an exact-arc rover: ``waypoint_at(chassis_pose)`` is the mission's current waypoint."""
    ref = np.array(start_ref, dtype=float)
    speed, track = 0.0, []
    for _ in range(steps):
        chassis = reference_to_chassis(ref, SPEC)
        out = driver.act(view(pose=tuple(chassis), waypoint=waypoint_at(chassis), meas_vx=speed), DT)
        speed, curvature = motion_from_command(float(out[0]), float(out[1]), SPEC)
        ref = integrate_arc(ref, curvature, speed * DT)
        ref[2] = wrap_angle(ref[2])
        track.append(reference_to_chassis(ref, SPEC))
    return np.array(track)


def test_pursuit_curvature_is_the_arc_through_the_target():
    # A point on the unit circle to the left: the arc is that circle.
    pose = np.array([0.0, 0.0, 0.0])
    assert pursuit_curvature(pose, np.array([1.0, 1.0])) == pytest.approx(1.0)
    assert pursuit_curvature(pose, np.array([1.0, -1.0])) == pytest.approx(-1.0)
    assert pursuit_curvature(pose, np.array([3.0, 0.0])) == pytest.approx(0.0)
    # Behind and to the left: the same circle, driven backward.
    assert pursuit_curvature(pose, np.array([-1.0, 1.0])) == pytest.approx(1.0)


# -- stall recovery -------------------------------------------------------------------


def test_stall_recovery_backs_off_when_measured_speed_stays_zero():
    dt = 0.1
    cfg = StallRecoveryConfig(stall_time_s=2.0, backoff_time_s=1.5, max_retries=2)
    recovery = StallRecovery(SPEC, cfg)
    actions = [recovery.update(0.8, 0.0, 0.0, dt) for _ in range(120)]
    events = [(i, a.event) for i, a in enumerate(actions) if a.event]
    # Stalled for 2 s (20 steps) -> back off 1.5 s -> retry -> stalled again -> ... -> give up.
    assert [e for _, e in events] == ["stall", "retry", "stall", "retry", "gave_up"]
    first_stall = events[0][0]
    assert first_stall == pytest.approx(19, abs=1)
    backoff = [a for a in actions[first_stall : first_stall + 15]]
    assert all(a.backing_off and a.throttle < 0 and a.steer != 0 for a in backoff)
    # The steer alternates so the second attempt approaches from another angle.
    second = actions[events[2][0]]
    assert np.sign(second.steer) == -np.sign(actions[first_stall].steer)
    assert actions[-1].gave_up and not actions[-1].backing_off


def test_stall_recovery_stays_quiet_while_progressing_or_slow():
    recovery = StallRecovery(SPEC)
    # Moving at the commanded speed, or commanded too slowly to judge: no back-off ever.
    for _ in range(200):
        assert recovery.update(0.8, 0.2, 0.24, 0.1).event is None
    for _ in range(200):
        assert recovery.update(0.1, 0.0, 0.0, 0.1).event is None
    # A brief stop shorter than stall_time_s does not trigger either.
    for i in range(200):
        measured = 0.0 if i % 30 < 15 else 0.24
        assert recovery.update(0.8, 0.0, measured, 0.1).event is None


def test_stall_recovery_rejects_bad_input():
    recovery = StallRecovery(SPEC)
    with pytest.raises(ValueError, match="measured_speed_mps"):
        recovery.update(0.5, 0.0, np.nan, 0.1)
    with pytest.raises(ValueError, match="dt_s"):
        recovery.update(0.5, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="StallRecoveryConfig.stall_speed_ratio"):
        StallRecoveryConfig(stall_speed_ratio=1.5)


# -- configuration --------------------------------------------------------------------


def test_configs_name_the_field_and_the_bad_value():
    with pytest.raises(ValueError, match="StallRecoveryConfig.stall_speed_ratio"):
        StallRecoveryConfig(stall_speed_ratio=1.5)
    with pytest.raises(ValueError, match=r"StallRecoveryConfig\.backoff_steer.*-2"):
        StallRecoveryConfig(backoff_steer=-2.0)
    with pytest.raises(ValueError, match=r"StallRecoveryConfig\.max_retries.*1\.5"):
        StallRecoveryConfig(max_retries=1.5)
    with pytest.raises(ValueError, match="WaypointConfig.acceptance_radius_m"):
        WaypointConfig(acceptance_radius_m=0.0)
    with pytest.raises(ValueError, match=r"WaypointConfig\.turn_slowdown.*1\.0"):
        WaypointConfig(turn_slowdown=1.0)
    with pytest.raises(ValueError, match="WaypointConfig.min_speed_mps"):
        WaypointConfig(min_speed_mps=0.3)
    with pytest.raises(ValueError, match=r"LaneDriverConfig\.legs"):
        LaneDriverConfig(legs=StallRecoveryConfig())
    with pytest.raises(ValueError, match=r"LaneDriverConfig\.yield_max_s.*-1"):
        LaneDriverConfig(yield_max_s=-1.0)
    assert slowdown_fraction("turn", 0) == 0.0 and isinstance(slowdown_fraction("turn", 0), float)


# -- lane driving ---------------------------------------------------------------------


def test_the_driver_follows_its_leg_onto_the_waypoint():
    waypoint = (6.0, 0.0)
    track = drive_lane(LaneDriver(SPEC), [0.0, 0.6, 0.5], lambda _pose: waypoint, 300)
    distance = np.hypot(track[:, 0] - waypoint[0], track[:, 1] - waypoint[1])
    arrived = int(np.argmax(distance < 0.5))
    assert distance[arrived] < 0.5, "the rover never reached its waypoint"
    # It steers back onto the leg from its start to the waypoint and stays near it.
    settled = track[: arrived + 1][track[: arrived + 1, 0] > 3.0]
    assert np.abs(settled[:, 1] - 0.6 * (6.0 - settled[:, 0]) / 6.0).max() < 0.15


def test_a_new_waypoint_starts_its_leg_at_the_one_reached():
    first, second = (4.0, 0.0), (4.0, 8.0)
    passed = []

    def mission(pose):
        # The mission advances the route 1.5 m short of the waypoint, well before the rover is on it.
        if not passed and math.hypot(pose[0] - first[0], pose[1] - first[1]) < 1.5:
            passed.append(pose[:2].copy())
        return second if passed else first

    track = drive_lane(LaneDriver(SPEC), [0.0, 0.0, 0.0], mission, 400)
    assert passed and passed[0][0] < 3.0
    # Driving up the new leg, the rover is on the line through the first waypoint (x = 4),
    # not on the diagonal from where it was when the route advanced.
    on_leg = track[(track[:, 1] > 2.5) & (track[:, 1] < 6.5)]
    assert len(on_leg) > 5 and np.abs(on_leg[:, 0] - 4.0).max() < 0.2


def test_the_driver_yields_to_a_peer_ahead_then_drives_on_after_yield_max_s():
    driver = LaneDriver(SPEC, LaneDriverConfig(yield_max_s=2.0))
    ahead = dict(pose=(0.0, 0.0, 0.0), waypoint=(8.0, 0.0), peer=(1.0, 0.2, math.pi), meas_vx=0.25)
    throttles, events = [], []
    for _ in range(40):
        out = driver.act(view(**ahead), DT)
        throttles.append(float(out[0]))
        events += driver.events
    held = int(np.argmax(np.array(throttles) > 0))
    assert 19 <= held <= 21, throttles
    assert all(t == 0.0 for t in throttles[:held]) and all(t > 0 for t in throttles[held:])
    assert events == ["yield"]
    # Once the peer has gone, the next encounter is waited out again.
    driver.act(view(pose=(0.0, 0.0, 0.0), waypoint=(8.0, 0.0), peer=(-3.0, 0.0, 0.0), meas_vx=0.25), DT)
    assert driver.act(view(**ahead), DT)[0] == 0.0 and driver.events == ["yield"]


def test_a_peer_behind_or_beside_does_not_stop_the_driver():
    for peer in ((-1.0, 0.0, 0.0), (0.1, 1.0, 0.0), (3.0, 0.0, 0.0)):
        driver = LaneDriver(SPEC)
        out = driver.act(view(waypoint=(8.0, 0.0), peer=peer, meas_vx=0.25), DT)
        assert out[0] > 0 and "yield" not in driver.events, peer


def test_a_waypoint_inside_the_turning_circle_is_driven_past_straight():
    # Rear axle at the origin: a point 0.9 m to the left and 0.3 m ahead lies inside the left circle.
    chassis = tuple(reference_to_chassis(np.zeros(3), SPEC))
    out = LaneDriver(SPEC).act(view(pose=chassis, waypoint=(0.3, 0.9), meas_vx=0.25), DT)
    assert out[0] > 0 and out[1] == 0.0
    wide = LaneDriver(SPEC).act(view(pose=chassis, waypoint=(2.0, 2.0), meas_vx=0.25), DT)
    assert wide[1] > 0


def test_a_stalled_driver_backs_off_then_tries_again():
    driver = LaneDriver(
        SPEC, LaneDriverConfig(recovery=StallRecoveryConfig(stall_time_s=1.0, backoff_time_s=0.5))
    )
    log = []
    for _ in range(20):
        out = driver.act(view(waypoint=(5.0, 0.0), meas_vx=0.0), DT)
        log.append((float(out[0]), list(driver.events)))
    events = [e for _, es in log for e in es]
    assert events[:2] == ["stall", "retry"]
    stall = next(i for i, (_, es) in enumerate(log) if "stall" in es)
    assert log[stall][0] < 0 and log[stall - 1][0] > 0
    assert driver.stage == "legs"
