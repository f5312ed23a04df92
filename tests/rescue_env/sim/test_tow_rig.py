"""The tow rig in a running world: the line pulls a real rover through contacts and bounded forces."""

from __future__ import annotations

import pytest

from rescue_env.sim.tow_line import TowCommand, TowConfig, TowLine
from tests.rescue_env.sim.test_tow_line import DT_CONTROL


@pytest.fixture()
def two_rovers():
    from rescue_env.sim.bullet import Sim
    from rescue_env.sim.rover import Rover
    from rescue_env.sim.rover_config import RoverConfig
    from rescue_env.sim.terrain import TerrainConfig, build_terrain

    sim = Sim()
    build_terrain(sim, TerrainConfig(kind="flat"))
    cfg = RoverConfig()
    # Rescuer ahead of the victim, both facing +x: the rescuer's rear claw meets the victim's front hook.
    gap = cfg.tow_point_front_m[0] - cfg.tow_point_rear_m[0] + 0.15
    victim = Rover(sim, "victim", cfg, (0.0, 0.0), 0.0)
    rescuer = Rover(sim, "rescuer", cfg, (gap, 0.0), 0.0)
    sim.step(100)
    yield sim, rescuer, victim
    sim.close()


def test_rig_latches_and_driving_away_pulls_the_victim(two_rovers):
    from rescue_env.sim.tow_rig import TowRig

    sim, rescuer, victim = two_rovers
    line = TowLine(TowConfig())
    rig = TowRig(line, rescuer, victim, "front")
    distance, misalignment = rig.geometry()
    assert distance < 0.2 and misalignment < 0.1
    for _ in range(10):
        rig.command(TowCommand.LATCH_OR_RETRACT, DT_CONTROL)
    assert line.latched
    x0 = victim.read_base()[0][0]
    rescuer.command(1.0, 0.0)
    victim.command(0.3, 0.0)  # the victim helps under its own wheels, slower than the rescuer
    peak = 0.0
    for _ in range(600):  # 3 s
        peak = max(peak, rig.apply(sim.timestep_s))
        sim.step(1)
    dx = victim.read_base()[0][0] - x0
    # Without the line the victim would cover 0.3 * 0.3 m/s * 3 s = 0.27 m. Its own speed-controlled
    # motors brake against the pull with about the winch's 60 N, so how far past that it gets swings
    # (0.40-0.82 m) with small changes of contact; any clear excess shows the line pulling.
    assert dx > 0.35
    assert 0 < peak <= line.config.winch_force_limit_n + 1e-6


def test_rig_weak_line_breaks_under_load(two_rovers):
    from rescue_env.sim.tow_rig import TowRig

    sim, rescuer, victim = two_rovers
    line = TowLine(TowConfig(breaking_force_n=5.0, spare_lines=0))
    rig = TowRig(line, rescuer, victim, "front")
    for _ in range(10):
        rig.command(TowCommand.LATCH_OR_RETRACT, DT_CONTROL)
    assert line.latched
    rescuer.command(1.0, 0.0)  # the victim's wheels are held at zero speed: it resists
    for _ in range(400):
        rig.apply(sim.timestep_s)
        sim.step(1)
    assert "line_broken" in line.drain_events()
    assert line.exhausted and not line.latched
