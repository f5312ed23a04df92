"""The physics wrapper: settings, registry, snapshots, isolation, lifecycle, body helpers; it alone
talks to PyBullet."""

from __future__ import annotations

import ast
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rescue_env.sim.bullet import LINK_FRAME, POSITION_CONTROL, VELOCITY_CONTROL, WORLD_FRAME, Sim
from rescue_env.sim.physics_config import PhysicsConfig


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
    return sim.create_sphere(0.1, 1.0, (0, 0, z))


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
        assert a.get_base_pose(ball)[0][2] < 1.0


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
        first = sim.get_base_pose(ball)[0]
        sim.restore_snapshot(snap)
        assert sim.step_count == 10
        sim.step(50)
        assert sim.get_base_pose(ball)[0] == first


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
        z = sim.get_base_pose(ball)[0][2]
        # Semi-implicit Euler lands within a step of the closed form.
        assert z == pytest.approx(10.0 - 0.5 * 9.81 * 0.25, abs=0.03)
        assert np.isfinite(z)


@pytest.mark.parametrize("cone, slides", [(True, True), (False, False)])
def test_cone_friction_switches_between_cone_and_pyramid(cone, slides):
    # A diagonal push of 1.2 mu m g: beyond the friction cone, inside the pyramid's sqrt(2) mu m g.
    with Sim(PhysicsConfig(cone_friction=cone)) as sim:
        plane = sim.create_plane()
        sim.change_dynamics(plane, -1, lateralFriction=1.0)
        box = sim.create_box((0.1, 0.1, 0.1), 1.0, (0, 0, 0.1))
        sim.change_dynamics(box, -1, lateralFriction=0.5)
        sim.step(50)
        push = 1.2 * 0.5 * 9.81 / math.sqrt(2)
        for _ in range(200):
            sim.apply_external_force(box, -1, (push, push, 0.0), (0.0, 0.0, 0.0), LINK_FRAME)
            sim.step(1)
        moved = float(np.hypot(*sim.get_base_pose(box)[0][:2]))
        assert (moved > 0.1) is slides, moved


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


PACKAGE = Path(__file__).resolve().parents[3] / "rescue_env"
PYBULLET_MODULES = ("pybullet", "pybullet_utils", "pybullet_data")


def _raw_pybullet_uses(path: Path) -> list[str]:
    """Every ``.client`` attribute, ``pybullet`` name and PyBullet import in a module's code."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Attribute) and node.attr == "client":
            found.append(f"{node.lineno}: .client")
        elif isinstance(node, ast.Name) and node.id in PYBULLET_MODULES:
            found.append(f"{node.lineno}: {node.id}")
        elif isinstance(node, ast.Import):
            found += [
                f"{node.lineno}: import {a.name}"
                for a in node.names
                if a.name.split(".")[0] in PYBULLET_MODULES
            ]
        elif isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] in PYBULLET_MODULES:
            found.append(f"{node.lineno}: from {node.module}")
    return found


def test_only_the_wrapper_talks_to_pybullet():
    wrapper = PACKAGE / "sim" / "bullet.py"
    assert _raw_pybullet_uses(wrapper)  # the check does see the uses where they are
    offenders = {
        str(path.relative_to(PACKAGE)): uses
        for path in sorted(PACKAGE.rglob("*.py"))
        if path != wrapper and (uses := _raw_pybullet_uses(path))
    }
    assert offenders == {}


def test_body_helpers_create_place_and_tune_bodies():
    with Sim() as sim:
        plane = sim.create_plane()
        raised = sim.create_plane((0.0, 0.0, -5.0))
        box = sim.create_box((0.1, 0.2, 0.3), 2.0, (1.0, 0.0, 0.3))
        ball = sim.create_sphere(0.1, 0.0, (0.0, 1.0, 0.5))  # mass 0: static
        assert sim.client.getNumBodies() == 4
        assert sim.get_base_pose(raised)[0] == (0.0, 0.0, -5.0)
        sim.change_dynamics(box, -1, lateralFriction=0.3, contactStiffness=5000.0, contactDamping=50.0)
        assert sim.client.getDynamicsInfo(box, -1)[1] == pytest.approx(0.3)
        assert sim.client.getDynamicsInfo(box, -1)[0] == pytest.approx(2.0)
        sim.set_colour(box, -1, (0.1, 0.2, 0.3, 1.0))
        assert sim.client.getVisualShapeData(box)[0][7] == pytest.approx((0.1, 0.2, 0.3, 1.0))
        sim.step(100)
        assert sim.get_base_pose(ball)[0] == (0.0, 1.0, 0.5)
        assert sim.get_base_pose(box)[0][2] == pytest.approx(0.3, abs=2e-3)  # resting on the plane
        assert sim.get_contact_points(box, plane)
        sim.reset_base_pose(box, (3.0, 0.0, 2.0), (0.0, 0.0, 0.0, 1.0))
        sim.reset_base_velocity(box, (1.0, 0.0, 0.0), (0.0, 0.0, 0.5))
        assert sim.get_base_pose(box)[0] == (3.0, 0.0, 2.0)
        assert sim.get_base_velocity(box) == ((1.0, 0.0, 0.0), (0.0, 0.0, 0.5))
        # Bullet keeps a moved body's old contact points until a collision pass refreshes them.
        assert sim.get_contact_points(box, plane)
        sim.update_contacts()
        assert not sim.get_contact_points(box, plane)
        sim.apply_external_force(box, -1, (0.0, 0.0, 100.0), (3.0, 0.0, 2.0), WORLD_FRAME)
        sim.step(1)
        assert sim.get_base_velocity(box)[0][2] > 0.0  # 100 N up on 2 kg beats gravity


def test_mesh_bodies_and_heightfields_stand_where_they_are_put():
    corners = [(x, y, z) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
    faces = ((1, 3, 4, 2), (5, 6, 8, 7), (1, 2, 6, 5), (3, 7, 8, 4), (1, 5, 7, 3), (2, 4, 8, 6))
    cube = "".join(f"v {x} {y} {z}\n" for x, y, z in corners) + "".join(
        "f " + " ".join(map(str, face)) + "\n" for face in faces
    )
    heights = np.arange(30.0).reshape(6, 5) * 0.01
    with Sim() as sim:
        path = sim.file_path("cube.obj", cube)
        rock = sim.create_mesh_body(path, (0.0, 0.0, 1.0), (0.0, 0.0, 0.0, 1.0), (1.0, 0.0, 0.0, 1.0))
        scaled = sim.create_mesh_body(
            path, (5.0, 0.0, 1.0), (0.0, 0.0, 0.0, 1.0), (1.0, 0.0, 0.0, 1.0), mesh_scale=(0.5, 0.5, 0.25)
        )
        ground = sim.create_heightfield(heights, 0.5, (10.0, 0.0))
        top = sim.client.rayTestBatch(
            [(0.0, 0.0, 5.0), (5.0, 0.0, 5.0)], [(0.0, 0.0, -5.0), (5.0, 0.0, -5.0)]
        )
        assert [hit[0] for hit in top] == [rock, scaled]
        assert top[0][3][2] == pytest.approx(2.0, abs=2e-3) and top[1][3][2] == pytest.approx(1.25, abs=2e-3)
        # Grid vertex (i, j) at centre + ((i, j) - (n - 1) / 2) * cell, at its own height.
        for i, j in ((1, 1), (4, 3), (2, 2)):
            x, y = 10.0 + (i - 2.5) * 0.5, (j - 2.0) * 0.5
            hit = sim.client.rayTest((x, y, 1.0), (x, y, -1.0))[0]
            assert hit[0] == ground and hit[3][2] == pytest.approx(heights[i, j], abs=1e-6)
        sim.step(10)
        assert sim.get_base_pose(rock)[0] == (0.0, 0.0, 1.0)  # static


def test_urdf_loading_names_its_joints_and_motors_drive_them():
    urdf = """<?xml version="1.0"?>
<robot name="arm">
  <link name="base"><inertial><mass value="1"/>
    <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
  <link name="tip"><inertial><mass value="0.5"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="spin" type="continuous"><parent link="base"/><child link="tip"/><axis xyz="0 0 1"/></joint>
</robot>
"""
    with Sim(PhysicsConfig(gravity_mps2=0.0)) as sim:
        body = sim.load_urdf(sim.file_path("arm.urdf", urdf), (0.0, 0.0, 1.0), (0.0, 0.0, 0.0, 1.0))
        assert sim.joint_indices(body) == {"spin": 0}
        assert sim.client.getDynamicsInfo(body, -1)[2] == pytest.approx((0.1, 0.1, 0.1))  # the file's inertia
        sim.set_joint_motors(body, [0], VELOCITY_CONTROL, targetVelocities=[2.0], forces=[10.0])
        sim.step(50)
        assert sim.get_joint_states(body, [0])[0][1] == pytest.approx(2.0, abs=1e-3)
        sim.set_joint_motor(body, 0, POSITION_CONTROL, targetPosition=0.5, force=10.0, maxVelocity=5.0)
        sim.reset_joint_states(body, [0], [[0.0]], [[0.0]])
        assert sim.get_joint_states(body, [0])[0][:2] == (0.0, 0.0)
        sim.step(200)
        assert sim.get_joint_states(body, [0])[0][0] == pytest.approx(0.5, abs=1e-2)


def test_camera_helpers_render_what_the_matrices_describe():
    with Sim() as sim:
        sim.create_box((0.5, 0.5, 0.5), 0.0, (0.0, 0.0, 0.5))
        view = sim.view_matrix([0.0, 0.0, 0.5], 4.0, 0.0, -30.0)
        assert view == sim.view_matrix([0.0, 0.0, 0.5], 4.0, 0.0, -30.0, 0.0)
        projection = sim.projection_matrix(50.0, 4 / 3, 0.05, 100.0)
        assert len(view) == len(projection) == 16
        image = sim.camera_image(64, 48, view, projection)
        assert image.shape == (48, 64, 3) and image.dtype == np.uint8
        centre, corner = image[24, 32].astype(int), image[0, 0].astype(int)
        assert np.abs(centre - corner).sum() > 30  # the box in the middle, the background around it
        roll, pitch, yaw = sim.euler_from_quaternion((0.0, 0.0, math.sin(0.3), math.cos(0.3)))
        assert (roll, pitch) == pytest.approx((0.0, 0.0)) and yaw == pytest.approx(0.6)


def test_the_raw_step_does_not_advance_the_clock():
    with Sim() as sim:
        ball = _ball(sim, z=2.0)
        sim.step_simulation()
        assert sim.step_count == 0
        assert sim.get_base_pose(ball)[0][2] < 2.0
