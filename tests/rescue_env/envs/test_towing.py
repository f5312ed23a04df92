"""The tow rigs' readings: the docking sensor, the claw's capture test and the docking controller agree.

Hand-made poses in a PyBullet world (no stepping: the bodies stay where they were put): the
rescuer backed up to the victim's rear hook, flat and pitched like a rover climbing the outer face
of a sand hollow's bank. Plan-view tow points (the old docking geometry) call the pitched pose
captured; the claw, whose points are the bodies' 3-D tow points, cannot close there. The sensor,
the claw and the controller now read the same points with the same rule.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.scripted.control.docking import DockingConfig, DockingController
from rescue_env.mission.docking import tow_point_xy
from rescue_env.mission.geometry import RoverSpec, chassis_to_reference
from rescue_env.mission.observation_builder import DOCKING_SENSOR_NOISE_M, read_docking_sensor
from rescue_env.sim.tow_line import TowConfig


class _Rescue:
    victim, rescuer, side = 0, 1, "rear"


class _OneRescue:
    """The part of a mission the docking sensor reads: rover 1 rescues rover 0 at its rear hook."""

    def rescue_for_rescuer(self, i):
        return _Rescue() if i == 1 else None

    def rescue_for_victim(self, i):
        return _Rescue() if i == 0 else None


@pytest.fixture()
def rigs():
    from rescue_env.envs.towing import TowRigs
    from rescue_env.sim.bullet import Sim
    from rescue_env.sim.rover import Rover
    from rescue_env.sim.rover_config import RoverConfig
    from rescue_env.sim.terrain import TerrainConfig, build_terrain

    sim = Sim()
    build_terrain(sim, TerrainConfig(kind="flat"))
    cfg = RoverConfig()
    victim = Rover(sim, "victim", cfg, (0.0, 0.0), 0.0)
    rescuer = Rover(sim, "rescuer", cfg, (-3.0, 0.0), math.pi)
    tow = TowRigs([victim, rescuer], TowConfig())
    tow.assign(1, 0, "rear")
    tow.start_step(sim.timestep_s)
    yield sim, cfg, victim, rescuer, tow
    sim.close()


def _place(sim, rover, x: float, z: float, yaw: float, pitch: float) -> None:
    quat = sim.client.getQuaternionFromEuler((0.0, pitch, yaw))
    sim.reset_base_pose(rover.body_id, (x, 0.0, z), quat)


def _claw_gap_x(cfg, pitch: float, plan_gap_m: float) -> float:
    """Rescuer centre x (facing -x) whose claw sits ``plan_gap_m`` behind the victim's rear hook in
    plan view, for a victim level at the origin and the rescuer pitched by ``pitch``."""
    hook_x = cfg.tow_point_rear_m[0]
    rx, _, rz = cfg.tow_point_rear_m
    # Facing -x (yaw pi) and pitched: the body's x axis is (-cos p, 0, sin p), z axis (-sin p, 0, cos p).
    claw_dx = -(rx * math.cos(pitch) + rz * math.sin(pitch))
    return hook_x - plan_gap_m - claw_dx


@pytest.mark.parametrize("pitch_deg", [0.0, 23.0])
def test_the_docking_sensor_the_claw_and_the_controller_read_the_same_3d_tow_points(rigs, pitch_deg):
    sim, cfg, victim, rescuer, tow = rigs
    pitch = math.radians(pitch_deg)
    z0 = 0.2
    _place(sim, victim, 0.0, z0, 0.0, 0.0)
    # At the controller's standoff in plan view; pitched nose down on the bank's outer face, its
    # rear (the claw) rides 0.3 m above the hook.
    rise = 0.3 if pitch_deg else 0.0
    x = _claw_gap_x(cfg, pitch, DockingConfig().standoff_m)
    _place(sim, rescuer, x, z0, math.pi, pitch)
    dz = rescuer.tow_point_world("rear")[2] - victim.tow_point_world("rear")[2]
    _place(sim, rescuer, x, z0 + rise - dz, math.pi, pitch)
    reading = tow.readings()[1]
    offset = np.array(reading.claw_to_hook_m)
    claw, hook = rescuer.tow_point_world("rear"), victim.tow_point_world("rear")
    np.testing.assert_allclose(offset, hook - claw, atol=1e-9)
    distance_3d = float(np.linalg.norm(offset))
    # The claw's own test is the 3-D rule.
    line = tow.lines[1]
    assert reading.in_capture == line.in_capture(*tow.claw_geometry(1))
    assert reading.in_capture == (distance_3d <= TowConfig().capture_distance_m)
    # The docking sensor: the same vector, seen from above in each rover's heading frame.
    poses = np.array([[0.0, 0.0, 0.0], [float(rescuer.read_base()[0][0]), 0.0, math.pi]])
    target = read_docking_sensor(_OneRescue(), poses, tow.readings(), "rear", 3.0, np.random.default_rng(0))
    tol = 5 * DOCKING_SENSOR_NOISE_M
    np.testing.assert_allclose(target[1], (-offset[0], -offset[1]), atol=tol)  # the rescuer faces -x
    np.testing.assert_allclose(target[0], (-offset[0], -offset[1]), atol=tol)  # the victim, hook -> claw
    # The old plan-view points: 0.1 m apart whatever the pitch, "captured".
    plan = tow_point_xy(poses[1], cfg.tow_point_rear_m[0]) - tow_point_xy(poses[0], cfg.tow_point_rear_m[0])
    assert float(np.hypot(*plan)) < TowConfig().capture_distance_m
    # The controller at the end of its approach: captured exactly when the claw can close.
    spec = RoverSpec()
    dock = DockingConfig.from_configs(cfg, TowConfig(), "rear")
    victim_ref = chassis_to_reference(poses[0], spec)
    rescuer_ref = chassis_to_reference(poses[1], spec)
    ctrl = DockingController(victim_ref, spec, dock)
    for _ in range(50):
        cmd = ctrl.command(rescuer_ref, reading.in_capture)
        if cmd.phase != "approach":
            break
    if pitch_deg == 0.0:
        assert distance_3d < 0.15 and reading.in_capture and cmd.phase == "captured"
    else:
        assert distance_3d > TowConfig().capture_distance_m and not reading.in_capture
        assert cmd.phase != "captured" and not cmd.captured
