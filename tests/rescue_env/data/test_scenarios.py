"""The four named scenarios as seeded definitions (no physics here; see test_recording.py)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from rescue_env.data.scenarios import (
    LANE_SPACING_M,
    SCENARIO_NAMES,
    SCENARIOS,
    CommandProfile,
    CommandSegment,
    make_scenario,
    seed_streams,
)
from rescue_env.sim.hazards import HighCenteringRidge, SandTrap
from rescue_env.sim.rover_config import RoverConfig

NOMINAL = RoverConfig().nominal_throttle


def test_the_four_paper_scenarios_are_defined():
    assert SCENARIO_NAMES == ("flat", "rocky", "high_centered", "jiggling")
    assert tuple(SCENARIOS) == SCENARIO_NAMES
    with pytest.raises(TypeError):
        SCENARIOS["mine"] = SCENARIOS["flat"]  # type: ignore[index]


@pytest.mark.parametrize("name", SCENARIO_NAMES)
def test_the_same_seed_gives_the_same_instance_and_other_seeds_differ(name):
    a, b = make_scenario(name, 7), make_scenario(name, 7)
    assert a == b
    assert a.to_dict() == b.to_dict()
    others = [make_scenario(name, s) for s in range(5)]
    assert len({(o.start_xy_m, o.start_yaw_rad, o.hazard, o.profile) for o in others}) == 5
    json.dumps(a.to_dict(), allow_nan=False)  # metadata-ready


@pytest.mark.parametrize("name", SCENARIO_NAMES)
def test_instances_hold_their_name_seed_and_default_duration(name):
    instance = make_scenario(name, 3)
    assert (instance.name, instance.seed) == (name, 3)
    assert instance.duration_s == SCENARIOS[name].default_duration_s
    assert instance.profile.duration_s >= instance.duration_s
    assert make_scenario(name, 3, duration_s=4.5).duration_s == 4.5


def test_hazards_and_ground_per_scenario():
    kinds = {name: make_scenario(name, 0) for name in SCENARIO_NAMES}
    assert kinds["flat"].hazard is None and kinds["flat"].terrain.kind == "flat"
    assert kinds["rocky"].hazard is None and kinds["rocky"].terrain.kind == "rocky"
    assert isinstance(kinds["high_centered"].hazard, HighCenteringRidge)
    assert isinstance(kinds["jiggling"].hazard, SandTrap)
    # The paper's hazard data are on flat ground: the hazard is the only thing that entraps.
    assert kinds["high_centered"].terrain.kind == kinds["jiggling"].terrain.kind == "flat"


@pytest.mark.parametrize("seed", range(6))
def test_the_ridge_lies_about_six_seconds_of_driving_ahead_across_the_route(seed):
    instance = make_scenario("high_centered", seed)
    ridge = instance.hazard
    rover = RoverConfig()
    (x0, y0), yaw = instance.start_pose(0)
    heading = np.array([math.cos(yaw), math.sin(yaw)])
    ahead = float(np.dot(np.subtract(ridge.position_m, (x0, y0)), heading))
    # From the front wheels' leading edge to the ridge's foot, at the nominal speed.
    gap = ahead - ridge.half_base_m - (rover.wheelbase_m / 2 + rover.wheel_radius_m)
    assert 5.0 < gap / rover.nominal_speed_mps < 7.0
    dx, dy = np.subtract(ridge.position_m, (x0, y0))
    lateral = abs(float(heading[0] * dy - heading[1] * dx))
    # Both wheel tracks meet the ridge, whatever the offset.
    assert lateral < 0.2 and ridge.length_m / 2 > lateral + rover.track_m / 2 + rover.wheel_width_m
    assert abs(ridge.yaw_rad - yaw) < 0.1  # met nearly head-on


@pytest.mark.parametrize("seed", range(6))
def test_the_sand_trap_mouth_lies_just_ahead_of_the_front_wheels(seed):
    instance = make_scenario("jiggling", seed)
    trap = instance.hazard
    rover = RoverConfig()
    (x0, _), _ = instance.start_pose(0)
    mouth = trap.position_m[0] - trap.channel_length_m - x0
    front_contact = rover.wheelbase_m / 2
    assert front_contact < mouth < front_contact + 0.5
    assert abs(trap.position_m[1]) + RoverConfig().body_width_m / 2 < trap.mouth_half_width_m


@pytest.mark.parametrize("name", ["high_centered", "jiggling"])
def test_hazard_scenarios_drive_straight_at_the_nominal_speed(name):
    profile = make_scenario(name, 1).profile
    for t in (0.0, 3.3, 14.9, 100.0):
        assert profile.command_at(t) == (pytest.approx(NOMINAL), 0.0)


@pytest.mark.parametrize("name", ["flat", "rocky"])
def test_driving_scenarios_meander_at_the_nominal_speed_with_some_stops(name):
    steers, stops = [], 0
    for seed in range(10):
        profile = make_scenario(name, seed).profile
        assert profile.segments[0].throttle == pytest.approx(NOMINAL) and profile.segments[0].steer == 0.0
        for segment in profile.segments:
            assert segment.throttle in (0.0, pytest.approx(NOMINAL))
            stops += segment.throttle == 0.0
            steers.append(segment.steer)
    assert stops >= 3
    assert min(steers) < -0.2 and max(steers) > 0.2  # turns both ways
    assert all(abs(s) <= 0.7 for s in steers)


def test_flat_and_rocky_share_a_seeds_drive():
    # The same seed drives the same commands on both grounds: a controlled comparison.
    assert make_scenario("flat", 4).profile == make_scenario("rocky", 4).profile


def test_rocky_ground_is_seeded_and_can_be_pinned():
    a, b = make_scenario("rocky", 1), make_scenario("rocky", 2)
    assert a.terrain_seed != b.terrain_seed and a.world_key != b.world_key
    pinned = [make_scenario("rocky", s, terrain_seed=9) for s in (1, 2)]
    assert pinned[0].world_key == pinned[1].world_key
    assert pinned[0].start_xy_m != pinned[1].start_xy_m
    assert make_scenario("flat", 1).world_key == make_scenario("flat", 2).world_key


def test_rocky_ground_keeps_every_lane_start_clear_and_reaches_far_ahead():
    instance = make_scenario("rocky", 0)
    terrain = instance.terrain
    for lane in range(4):
        (x, y), _ = instance.start_pose(lane)
        assert any(math.hypot(x - zx, y - zy) + 0.5 < zr for zx, zy, zr in terrain.keep_clear)
    x_max = terrain.center_m[0] + terrain.size_m[0] / 2
    # Even a drive that never turned would stay on the heightfield for the default duration.
    assert x_max - instance.start_xy_m[0] > RoverConfig().nominal_speed_mps * instance.duration_s


def test_start_poses_put_lanes_side_by_side_to_the_left():
    instance = make_scenario("rocky", 5)
    (x0, y0), yaw = instance.start_pose(0)
    (x1, y1), yaw1 = instance.start_pose(1)
    assert yaw1 == yaw
    assert math.hypot(x1 - x0, y1 - y0) == pytest.approx(LANE_SPACING_M)
    # Left of the heading: the cross product of heading and offset is positive.
    assert math.cos(yaw) * (y1 - y0) - math.sin(yaw) * (x1 - x0) == pytest.approx(LANE_SPACING_M)


def test_command_profile_segments_are_half_open_and_the_last_command_holds():
    profile = CommandProfile((CommandSegment(1.0, 0.5, 0.1), CommandSegment(2.0, 0.0, -0.3)))
    assert profile.duration_s == 3.0
    assert profile.command_at(0.0) == (0.5, 0.1)
    assert profile.command_at(0.999) == (0.5, 0.1)
    assert profile.command_at(1.0) == (0.0, -0.3)
    assert profile.command_at(0.1 * 10) == (0.0, -0.3)  # 1.0 computed as a control time
    assert profile.command_at(50.0) == (0.0, -0.3)


def test_seed_streams_are_independent_and_reproducible():
    a = [s.generate_state(2).tolist() for s in seed_streams(3)]
    b = [s.generate_state(2).tolist() for s in seed_streams(3)]
    assert a == b and len({tuple(x) for x in a}) == 3


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: make_scenario("sandy", 0), "scenario"),
        (lambda: make_scenario("flat", -1), "seed"),
        (lambda: make_scenario("flat", True), "seed"),
        (lambda: make_scenario("flat", 1.5), "seed"),
        (lambda: make_scenario("flat", 0, duration_s=float("nan")), "duration_s"),
        (lambda: make_scenario("flat", 0, duration_s=0.0), "duration_s"),
        (lambda: make_scenario("rocky", 0, terrain_seed=-3), "terrain_seed"),
        (lambda: make_scenario("flat", 0, rover="big"), "rover"),
        (lambda: CommandSegment(1.0, 1.5, 0.0), "throttle"),
        (lambda: CommandSegment(1.0, 0.5, float("inf")), "steer"),
        (lambda: CommandSegment(-1.0, 0.5, 0.0), "duration_s"),
        (lambda: CommandProfile(()), "segments"),
        (lambda: CommandProfile((CommandSegment(1.0, 0.0, 0.0),)).command_at(-0.5), "t_s"),
        (lambda: CommandProfile((CommandSegment(1.0, 0.0, 0.0),)).command_at(float("nan")), "t_s"),
        (lambda: make_scenario("flat", 0).start_pose(-1), "rover_index"),
    ],
)
def test_bad_input_is_rejected_with_a_clear_error(call, match):
    with pytest.raises(ValueError, match=match):
        call()


# -- drives: speed, direction, manoeuvres ------------------------------------------------------


def test_the_default_drive_is_the_drive_without_one():
    from rescue_env.data.scenarios import Drive

    for name in SCENARIO_NAMES:
        assert make_scenario(name, 7, drive=Drive()) == make_scenario(name, 7)


def test_a_speed_scales_the_throttle_and_a_slow_drive_onto_a_hazard_lasts_longer():
    from rescue_env.data.scenarios import Drive

    rover = RoverConfig()
    slow = make_scenario("high_centered", 2, drive=Drive(speed_mps=0.05))
    assert slow.profile.command_at(1.0) == (pytest.approx(0.05 / rover.max_speed_mps), 0.0)
    assert slow.duration_s == pytest.approx(SCENARIOS["high_centered"].default_duration_s * 0.25 / 0.05)
    flat = make_scenario("flat", 2, drive=Drive(speed_mps=0.1))
    throttles = sorted({abs(s.throttle) for s in flat.profile.segments} - {0.0})
    assert throttles == [pytest.approx(0.1 / rover.max_speed_mps)]
    assert flat.duration_s == SCENARIOS["flat"].default_duration_s


def test_reversing_puts_the_hazard_behind_the_start_facing_the_rover():
    from rescue_env.data.scenarios import Drive

    ahead = make_scenario("jiggling", 4)
    behind = make_scenario("jiggling", 4, drive=Drive(reverse=True))
    assert behind.hazard.position_m[0] == pytest.approx(-ahead.hazard.position_m[0])
    assert behind.hazard.yaw_rad == pytest.approx(ahead.hazard.yaw_rad + math.pi)
    assert behind.profile.command_at(0.0)[0] == pytest.approx(-NOMINAL)


def test_the_manoeuvres_cover_stops_full_lock_reversing_and_speed_steps():
    from rescue_env.data.scenarios import Drive

    instance = make_scenario("flat", 5, drive=Drive(manoeuvres=True))
    commands = {(s.throttle, s.steer) for s in instance.profile.segments}
    assert (0.0, 0.0) in commands  # stops
    assert {1.0, -1.0} <= {steer for _, steer in commands}  # both locks
    assert any(t < 0 for t, _ in commands)  # reversing
    throttles = [t for t, _ in commands]
    assert any(t == pytest.approx(0.25 * NOMINAL) for t in throttles)
    assert any(t == pytest.approx(0.5 * NOMINAL) for t in throttles)
    assert instance.profile.duration_s >= instance.duration_s
    assert make_scenario("flat", 6, drive=Drive(manoeuvres=True)) != instance  # seeded order


@pytest.mark.parametrize(
    "kwargs, name, match",
    [
        ({"speed_mps": 0.5}, "flat", "max_speed_mps"),
        ({"speed_mps": -0.1}, "flat", "Drive.speed_mps"),
        ({"manoeuvres": True}, "high_centered", "manoeuvres"),
    ],
)
def test_an_impossible_drive_is_refused(kwargs, name, match):
    from rescue_env.data.scenarios import Drive

    with pytest.raises(ValueError, match=match):
        make_scenario(name, 0, drive=Drive(**kwargs))
