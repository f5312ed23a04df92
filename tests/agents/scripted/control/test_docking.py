"""Docking geometry and the final approach, end to end on the kinematic rover."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.scripted.control.costmap import build_cost_grid
from agents.scripted.control.docking import (
    DockingConfig,
    DockingController,
    docking_error,
    docking_pose,
    is_captured,
    pre_dock_pose,
    tow_point_world,
)
from agents.scripted.control.kinematic_model import KinematicModelConfig, KinematicRover
from agents.scripted.control.planner import HybridAStarPlanner, NoPathError
from agents.scripted.control.pure_pursuit import PurePursuitFollower
from rescue_env.mission.geometry import RoverSpec, reference_to_chassis, world_to_body

SPEC = RoverSpec()
FRONT = DockingConfig()  # rescuer's rear tow point onto the victim's front one
REAR = DockingConfig(victim_tow_offset_m=-0.42)  # ... onto the victim's rear one
DRIVE_IN = DockingConfig(rescuer_tow_offset_m=0.42)  # a rescuer with its claw at the front
# Lagging actuators and slip noise, so the approach has real errors to correct.
NOISY = KinematicModelConfig(
    dt_s=0.1,
    steer_time_constant_s=0.2,
    speed_time_constant_s=0.3,
    curvature_noise_std_1pm=0.05,
    speed_noise_frac=0.05,
)


def bodies_overlap(a_pose: np.ndarray, b_pose: np.ndarray, spec: RoverSpec = SPEC) -> bool:
    """Whether two rover rectangles (reference poses) intersect: sampled outline of each in the other."""
    rear, front = spec.body_extent_x_m()
    half_w = spec.width_m / 2
    reach = math.hypot(max(-rear, front), half_w)
    if math.hypot(a_pose[0] - b_pose[0], a_pose[1] - b_pose[1]) > 2 * reach:
        return False  # too far apart to touch
    xs = np.linspace(rear, front, 17)
    ys = np.linspace(-half_w, half_w, 11)
    outline = np.concatenate(
        [np.stack([xs, np.full_like(xs, y)], 1) for y in (-half_w, half_w)]
        + [np.stack([np.full_like(ys, x), ys], 1) for x in (rear, front)]
    )
    for p, q in ((a_pose, b_pose), (b_pose, a_pose)):
        c, s = math.cos(p[2]), math.sin(p[2])
        world = p[:2] + outline @ np.array([[c, s], [-s, c]])
        local = world_to_body(q, world)
        inside = (local[:, 0] > rear) & (local[:, 0] < front) & (np.abs(local[:, 1]) < half_w)
        if inside.any():
            return True
    return False


@pytest.mark.parametrize("config", [FRONT, REAR, DRIVE_IN], ids=["victim-front", "victim-rear", "drive-in"])
@pytest.mark.parametrize("victim_yaw", [0.0, 2.0, -2.7])
def test_docking_pose_puts_the_tow_points_face_to_face(config, victim_yaw):
    victim = np.array([1.0, -2.0, victim_yaw])
    dock = docking_pose(victim, SPEC, config)
    err = docking_error(dock, victim, SPEC, config)
    assert err.distance_m == pytest.approx(config.standoff_m)
    assert err.angle_rad == pytest.approx(0.0, abs=1e-7)
    assert err.lateral_m == pytest.approx(0.0, abs=1e-9)
    assert err.along_m == pytest.approx(config.standoff_m)
    assert is_captured(dock, victim, SPEC, config)
    assert not bodies_overlap(dock, victim)
    # Rear tow point onto the victim's front: same heading, rescuer ahead (it tows forward).
    # Onto the victim's rear: facing the other way, behind it. A front claw faces the victim.
    same_heading = (config.victim_tow_offset_m > 0) == (config.rescuer_tow_offset_m < 0)
    expected_yaw = victim_yaw if same_heading else victim_yaw + math.pi
    assert math.remainder(dock[2] - expected_yaw, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
    assert config.approach_gear == (1 if config.rescuer_tow_offset_m > 0 else -1)
    rel = world_to_body(victim, reference_to_chassis(dock, SPEC)[:2])
    assert np.sign(rel[0]) == np.sign(config.victim_tow_offset_m)
    # The pre-dock pose is straight out along the axis, same heading.
    pre = pre_dock_pose(victim, SPEC, config)
    assert pre[2] == pytest.approx(dock[2])
    assert np.hypot(*(pre[:2] - dock[:2])) == pytest.approx(config.pre_dock_distance_m)
    assert docking_error(pre, victim, SPEC, config).along_m == pytest.approx(
        config.standoff_m + config.pre_dock_distance_m
    )


def test_docking_error_measures_offsets_and_misalignment():
    victim = np.array([0.0, 0.0, 0.0])
    dock = docking_pose(victim, SPEC, FRONT)
    shifted = dock + np.array([0.0, 0.2, 0.0])
    err = docking_error(shifted, victim, SPEC, FRONT)
    assert err.lateral_m == pytest.approx(0.2)
    assert err.distance_m == pytest.approx(math.hypot(0.2, FRONT.standoff_m))
    turned = dock + np.array([0.0, 0.0, math.radians(30)])
    err = docking_error(turned, victim, SPEC, FRONT)
    assert err.angle_rad == pytest.approx(math.radians(30))
    assert not is_captured(turned, victim, SPEC, FRONT)  # 30 > 25 degrees
    assert not is_captured(dock + np.array([0.4, 0.0, 0.0]), victim, SPEC, FRONT)
    # Tow offsets are chassis-frame: measured from the chassis centre, ahead of the rear axle.
    t = tow_point_world(victim, 0.42, SPEC)
    assert t == pytest.approx([SPEC.rear_axle_offset_m + 0.42, 0.0])


def test_docking_config_validation_and_from_configs():
    with pytest.raises(ValueError, match="standoff_m"):
        DockingConfig(standoff_m=0.4)
    with pytest.raises(ValueError, match="rescuer_tow_offset_m"):
        DockingConfig(rescuer_tow_offset_m=0.0)
    with pytest.raises(ValueError, match="capture_angle_rad"):
        DockingConfig(capture_angle_rad=2.0)
    with pytest.raises(ValueError, match=r"DockingConfig\.max_attempts.*0"):
        DockingConfig(max_attempts=0)
    with pytest.raises(ValueError, match=r"DockingConfig\.victim_tow_offset_m.*nan"):
        DockingConfig(victim_tow_offset_m=float("nan"))
    with pytest.raises(ValueError, match="victim_side"):
        DockingConfig.from_configs(object(), object(), "left")
    with pytest.raises(ValueError, match="victim_pose"):
        docking_pose([0.0, np.nan, 0.0], SPEC, FRONT)
    rover_config = pytest.importorskip("rescue_env.sim.rover").RoverConfig()
    tow_config = pytest.importorskip("rescue_env.sim.tow_line").TowConfig()
    cfg = DockingConfig.from_configs(rover_config, tow_config, "rear")
    assert cfg.rescuer_tow_offset_m == rover_config.tow_point_m(tow_config.rescuer_side)[0]
    assert cfg.victim_tow_offset_m == rover_config.tow_point_m("rear")[0]
    assert cfg.capture_distance_m == tow_config.capture_distance_m
    assert RoverSpec.from_rover_config(rover_config) == SPEC, "defaults must match the simulated rover"
    assert (
        DockingConfig.from_configs(rover_config, tow_config, "front").victim_tow_offset_m
        == FRONT.victim_tow_offset_m
    )


def run_dock(controller: DockingController, rover: KinematicRover, victim: np.ndarray, max_steps: int = 1500):
    phases, overlap = [], False
    for _ in range(max_steps):
        cmd = controller.command(rover.pose)
        phases.append(cmd.phase)
        if cmd.phase in ("captured", "failed"):
            break
        rover.step_command(cmd.throttle, cmd.steer)
        overlap |= bodies_overlap(rover.pose, victim)
    return cmd, phases, overlap


def test_final_approach_from_the_pre_dock_pose_backs_straight_in():
    victim = np.array([2.0, 1.0, 0.7])
    pre = pre_dock_pose(victim, SPEC, FRONT)
    rover = KinematicRover(SPEC, pre + np.array([0.1, -0.15, 0.1]), NOISY, rng=np.random.default_rng(0))
    controller = DockingController(victim, SPEC, FRONT)
    assert controller.command(rover.pose).throttle < 0, "a rear claw backs in"
    cmd, phases, overlap = run_dock(controller, rover, victim)
    assert cmd.phase == "captured" and cmd.captured and cmd.attempts == 1
    assert is_captured(rover.pose, victim, SPEC, FRONT)
    assert not overlap
    assert set(phases) == {"approach", "captured"}


def test_a_front_claw_drives_in_forward():
    victim = np.array([-1.0, 0.5, -2.0])
    pre = pre_dock_pose(victim, SPEC, DRIVE_IN)
    rover = KinematicRover(SPEC, pre + np.array([0.05, 0.1, -0.08]), NOISY, rng=np.random.default_rng(2))
    controller = DockingController(victim, SPEC, DRIVE_IN)
    first = controller.command(rover.pose)
    assert first.throttle > 0
    cmd, phases, overlap = run_dock(controller, rover, victim)
    assert cmd.phase == "captured" and is_captured(rover.pose, victim, SPEC, DRIVE_IN)
    assert not overlap


def test_misaligned_approach_pulls_out_and_retries():
    victim = np.array([0.0, 0.0, 0.0])
    dock = docking_pose(victim, SPEC, FRONT)
    # Close in, 0.35 m off the axis and turned 20 degrees: too late to correct in reverse.
    start = dock + np.array([0.7, 0.35, math.radians(20)])
    rover = KinematicRover(SPEC, start, NOISY, rng=np.random.default_rng(1))
    cmd, phases, overlap = run_dock(DockingController(victim, SPEC, FRONT), rover, victim, max_steps=3000)
    assert "pull_out" in phases
    assert cmd.phase == "captured" and cmd.attempts >= 2
    assert not overlap


def test_gives_up_after_max_attempts():
    victim = np.array([0.0, 0.0, 0.0])
    cfg = DockingConfig(max_attempts=1)
    start = docking_pose(victim, SPEC, cfg) + np.array([0.7, 0.35, math.radians(20)])
    rover = KinematicRover(SPEC, start, NOISY, rng=np.random.default_rng(1))
    controller = DockingController(victim, SPEC, cfg)
    cmd, phases, _ = run_dock(controller, rover, victim)
    assert cmd.phase == "failed" and not cmd.captured
    assert "pull_out" not in phases
    # Once failed it holds still.
    again = controller.command(rover.pose)
    assert again.phase == "failed" and again.throttle == 0.0 and again.steer == 0.0


def rescue_trial(seed: int) -> tuple[bool, str]:
    """Plan to the pre-dock pose around the victim and rocks, follow, dock. Returns (captured, note)."""
    rng = np.random.default_rng(seed)
    victim = np.array([0.0, 0.0, rng.uniform(-math.pi, math.pi)])
    config = FRONT if rng.random() < 0.5 else REAR
    centre = reference_to_chassis(victim, SPEC)[:2]
    # The victim itself (a disk around its body) and a few rocks nearby.
    obstacles = [(centre[0], centre[1], math.hypot(SPEC.length_m, SPEC.width_m) / 2)]
    for _ in range(4):
        while True:
            p = rng.uniform(-9, 9, 2)
            if np.hypot(*(p - centre)) > 3.5:
                break
        obstacles.append((p[0], p[1], rng.uniform(0.2, 0.5)))
    grid = build_cost_grid(np.zeros((240, 240)), 0.1, (-12.0, -12.0), obstacles)
    planner = HybridAStarPlanner(grid, SPEC)
    while True:
        d, bearing = rng.uniform(3.0, 10.0), rng.uniform(-math.pi, math.pi)
        start = np.array([centre[0] + d * math.cos(bearing), centre[1] + d * math.sin(bearing), 0.0])
        start[2] = rng.uniform(-math.pi, math.pi)
        if planner.is_pose_free(start):
            break
    try:
        path = planner.plan(start, pre_dock_pose(victim, SPEC, config))
    except NoPathError as exc:
        return False, f"no plan: {exc}"
    rover = KinematicRover(SPEC, start, NOISY, rng=rng)
    follower = PurePursuitFollower(path, SPEC)
    for _ in range(4000):
        if follower.done:
            break
        cmd = follower.command(rover.pose)
        rover.step_command(cmd.throttle, cmd.steer)
        if bodies_overlap(rover.pose, victim):
            return False, "hit the victim while approaching"
    cmd, _, overlap = run_dock(DockingController(victim, SPEC, config), rover, victim, max_steps=3000)
    if overlap:
        return False, "hit the victim while docking"
    return cmd.captured and is_captured(rover.pose, victim, SPEC, config), cmd.phase


def test_docking_from_random_starts_captures_in_at_least_95_percent():
    results = [rescue_trial(seed) for seed in range(20)]
    captured = sum(ok for ok, _ in results)
    assert captured >= 19, [note for ok, note in results if not ok]
