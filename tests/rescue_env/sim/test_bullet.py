"""The physics wrapper: settings, registry, snapshots, isolation, lifecycle."""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest

from rescue_env.sim.bullet import Sim
from rescue_env.sim.physics_config import PhysicsConfig


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"rate_hz": 0.0}, "rate_hz"),
        ({"rate_hz": math.nan}, "rate_hz"),
        ({"rate_hz": math.inf}, "rate_hz"),
        ({"solver_iterations": 0}, "solver_iterations"),
        ({"solver_iterations": 2.5}, "solver_iterations"),
        ({"gravity_mps2": -1.0}, "gravity_mps2"),
        ({"gravity_mps2": math.nan}, "gravity_mps2"),
        ({"max_snapshots": 0}, "max_snapshots"),
    ],
)
def test_physics_config_rejects_bad_values(kwargs, field):
    with pytest.raises(ValueError, match=field):
        PhysicsConfig(**kwargs)


def test_fast_preset_uses_fewer_iterations_and_keeps_overrides():
    fast = PhysicsConfig.fast(rate_hz=100.0)
    assert fast.solver_iterations < PhysicsConfig().solver_iterations
    assert fast.rate_hz == 100.0


def test_substeps_must_divide_evenly():
    physics = PhysicsConfig(rate_hz=200.0)
    assert physics.substeps_per(100.0) == 2
    assert physics.substeps_per(10.0) == 20
    with pytest.raises(ValueError, match="sensor_rate_hz=30"):
        physics.substeps_per(30.0, "sensor_rate_hz")
    with pytest.raises(ValueError, match="control"):
        physics.substeps_per(0.0, "control")


def test_settings_are_applied_and_survive_reset():
    physics = PhysicsConfig(rate_hz=100.0, solver_iterations=17, gravity_mps2=3.71)
    with Sim(physics) as sim:
        for _ in range(2):
            params = sim.client.getPhysicsEngineParameters()
            assert params["fixedTimeStep"] == pytest.approx(0.01)
            assert params["numSolverIterations"] == 17
            assert params["gravityAccelerationZ"] == pytest.approx(-3.71)
            sim.reset()


def test_step_advances_time_without_drift():
    with Sim() as sim:
        sim.step(200)
        sim.step(0)
        assert sim.step_count == 200
        assert sim.time_s == 1.0
        with pytest.raises(ValueError, match="n_substeps"):
            sim.step(-1)
        sim.reset()
        assert sim.time_s == 0.0


def _ball(sim: Sim, z: float = 1.0) -> int:
    c = sim.client
    return c.createMultiBody(1.0, c.createCollisionShape(c.GEOM_SPHERE, radius=0.1), basePosition=(0, 0, z))


def test_registry_names_bodies_and_rejects_duplicates():
    with Sim() as sim:
        body = sim.register("ball", _ball(sim))
        assert sim.body("ball") == body
        assert dict(sim.bodies) == {"ball": body}
        with pytest.raises(ValueError, match="ball"):
            sim.register("ball", body)
        with pytest.raises(KeyError, match="nothing"):
            sim.body("nothing")
        with pytest.raises(TypeError):
            sim.bodies["x"] = 1  # read-only view
        sim.reset()
        assert dict(sim.bodies) == {}


def test_two_sims_do_not_share_a_world():
    with Sim() as a, Sim() as b:
        ball = _ball(a)
        assert a.client.getNumBodies() == 1
        assert b.client.getNumBodies() == 0
        a.step(100)
        assert a.client.getBasePositionAndOrientation(ball)[0][2] < 1.0


def test_close_is_idempotent_and_blocks_use():
    sim = Sim()
    sim.close()
    sim.close()
    assert sim.closed
    with pytest.raises(RuntimeError, match="closed"):
        sim.step(1)
    with Sim() as ctx:
        pass
    assert ctx.closed


def test_snapshot_restores_state_and_clock_bit_identically():
    with Sim() as sim:
        ball = _ball(sim, z=2.0)
        sim.step(10)
        snap = sim.save_snapshot()
        sim.step(50)
        first = sim.client.getBasePositionAndOrientation(ball)[0]
        sim.restore_snapshot(snap)
        assert sim.step_count == 10
        sim.step(50)
        assert sim.client.getBasePositionAndOrientation(ball)[0] == first


def test_snapshots_are_bounded():
    with Sim(PhysicsConfig(max_snapshots=3)) as sim:
        _ball(sim)
        for _ in range(5):
            sim.step(1)
            last = sim.save_snapshot()
        assert len(sim.snapshots) == 3
        sim.step(7)
        sim.restore_snapshot(last)
        assert sim.step_count == 5
        sim.remove_snapshot(last)
        assert last not in sim.snapshots
        with pytest.raises(ValueError, match="unknown snapshot"):
            sim.restore_snapshot(last)


def test_file_path_is_content_addressed_and_private():
    with Sim() as a, Sim() as b:
        p1 = a.file_path("x.urdf", "<robot/>")
        assert a.file_path("x.urdf", "<robot/>") == p1
        assert a.file_path("x.urdf", "<robot name='2'/>") != p1
        assert b.file_path("x.urdf", "<robot/>") != p1
        assert open(p1).read() == "<robot/>"
    import os

    assert not os.path.exists(p1)


def test_gravity_drops_a_ball_as_expected():
    with Sim() as sim:
        ball = _ball(sim, z=10.0)
        sim.step(100)  # 0.5 s of free fall
        z = sim.client.getBasePositionAndOrientation(ball)[0][2]
        # Semi-implicit Euler lands within a step of the closed form.
        assert z == pytest.approx(10.0 - 0.5 * 9.81 * 0.25, abs=0.03)
        assert np.isfinite(z)


@pytest.mark.parametrize("cone, slides", [(True, True), (False, False)])
def test_cone_friction_switches_between_cone_and_pyramid(cone, slides):
    # A diagonal push of 1.2 mu m g: beyond the friction cone, inside the pyramid's sqrt(2) mu m g.
    with Sim(PhysicsConfig(cone_friction=cone)) as sim:
        c = sim.client
        plane = c.createMultiBody(0, c.createCollisionShape(c.GEOM_PLANE))
        c.changeDynamics(plane, -1, lateralFriction=1.0)
        box = c.createMultiBody(
            1.0, c.createCollisionShape(c.GEOM_BOX, halfExtents=(0.1, 0.1, 0.1)), basePosition=(0, 0, 0.1)
        )
        c.changeDynamics(box, -1, lateralFriction=0.5)
        sim.step(50)
        push = 1.2 * 0.5 * 9.81 / math.sqrt(2)
        for _ in range(200):
            sim.apply_external_force(box, -1, (push, push, 0.0), (0.0, 0.0, 0.0), c.LINK_FRAME)
            sim.step(1)
        moved = float(np.hypot(*c.getBasePositionAndOrientation(box)[0][:2]))
        assert (moved > 0.1) is slides, moved


def test_physics_config_flags_must_be_bools():
    with pytest.raises(ValueError, match="cone_friction"):
        PhysicsConfig(cone_friction=1)


def test_file_name_is_what_file_path_writes():
    with Sim() as sim:
        path = sim.file_path("wheel.obj", "v 0 0 0\n")
        assert os.path.basename(path) == Sim.file_name("wheel.obj", "v 0 0 0\n")
        assert Sim.file_name("wheel.obj", "v 0 0 1\n") != Sim.file_name("wheel.obj", "v 0 0 0\n")


def test_connecting_prints_nothing_on_stdout():
    # PyBullet's C code prints "argv[0]=" on fd 1 when it connects; a --json report must stay JSON.
    code = "from rescue_env.sim.bullet import Sim\nwith Sim():\n    pass\nprint('done')"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout == "done\n"
