"""The rover's URDF and wheel mesh: deterministic text that follows the config, and the rest height."""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from rescue_env.mission.config import fidelity_preset
from rescue_env.sim.bullet import Sim
from rescue_env.sim.physics_config import PhysicsConfig
from rescue_env.sim.rover import Rover
from rescue_env.sim.rover_config import RoverConfig
from rescue_env.sim.terrain import TerrainConfig, build_terrain
from rescue_env.sim.urdf import (
    rest_height_m,
    rover_urdf,
    wheel_mesh_name,
    wheel_obj,
    wheel_vertex_radius_m,
)


def test_urdf_is_deterministic_and_follows_the_config():
    assert rover_urdf(RoverConfig()) == rover_urdf(RoverConfig())
    assert rover_urdf(RoverConfig()) != rover_urdf(RoverConfig(wheel_radius_m=0.12))
    assert "<sphere" in rover_urdf(RoverConfig(wheel_shape="sphere"))
    assert wheel_mesh_name(RoverConfig()) in rover_urdf(RoverConfig())
    assert wheel_mesh_name(RoverConfig(wheel_facets=24)) != wheel_mesh_name(RoverConfig())


def test_urdf_links_and_joints_follow_the_geometry():
    cfg = RoverConfig()
    robot = ET.fromstring(rover_urdf(cfg))
    links = {link.get("name"): link for link in robot.iter("link")}
    joints = {joint.get("name"): joint for joint in robot.iter("joint")}
    assert set(links) == {"base", "knuckle_fl", "knuckle_fr", "wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr"}
    assert set(joints) == {"steer_fl", "steer_fr", "wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr"}
    origin = {name: [float(v) for v in j.find("origin").get("xyz").split()] for name, j in joints.items()}
    assert origin["steer_fl"] == [cfg.wheelbase_m / 2, cfg.track_m / 2, 0.0]
    assert origin["wheel_rr"] == [-cfg.wheelbase_m / 2, -cfg.track_m / 2, 0.0]
    assert joints["steer_fr"].find("parent").get("link") == "base"
    assert joints["wheel_fr"].find("parent").get("link") == "knuckle_fr"
    limit = float(joints["steer_fl"].find("limit").get("upper"))
    assert limit == pytest.approx(min(math.pi / 2 - 0.05, cfg.max_steer_angle_rad + 0.1))
    masses = [float(link.find("inertial/mass").get("value")) for link in links.values()]
    assert sum(masses) == pytest.approx(cfg.total_mass_kg)
    # The belly's bottom sits ground_clearance_m above flat ground (the ground is at z = -r).
    belly = links["base"].findall("collision")[0]
    z = float(belly.find("origin").get("xyz").split()[2])
    height = float(belly.find("geometry/box").get("size").split()[2])
    assert z - height / 2 == pytest.approx(cfg.ground_clearance_m - cfg.wheel_radius_m)


def test_the_faceted_wheel_rolls_one_circumference_per_turn_by_construction():
    cfg = RoverConfig()
    n = 2 * cfg.wheel_facets
    polygon_perimeter = 2 * n * wheel_vertex_radius_m(cfg) * math.sin(math.pi / n)
    assert polygon_perimeter == pytest.approx(2 * math.pi * (cfg.wheel_radius_m - 0.001))


def test_cylinder_wheels_are_staggered_lugged_hulls_next_to_the_urdf(flat_rover):
    cfg = flat_rover.config
    verts = np.array(
        [[float(v) for v in line.split()[1:]] for line in wheel_obj(cfg).splitlines() if line[0] == "v"]
    )
    assert len(verts) == 2 * cfg.wheel_facets
    left, right = verts[verts[:, 1] < 0], verts[verts[:, 1] > 0]
    angles = [np.sort(np.arctan2(side[:, 2], side[:, 0])) for side in (left, right)]
    pitch = 2 * math.pi / cfg.wheel_facets
    # Each shoulder evenly lugged, the right one half a pitch behind the left.
    np.testing.assert_allclose(np.diff(angles[0]), pitch)
    assert (angles[1][0] - angles[0][0]) % pitch == pytest.approx(pitch / 2)
    shape = flat_rover.sim.client.getCollisionShapeData(flat_rover.body_id, flat_rover.wheel_links[0])[0]
    assert shape[2] == flat_rover.sim.client.GEOM_MESH
    assert os.path.basename(shape[4].decode()) == wheel_mesh_name(cfg)


@pytest.mark.parametrize("shape", ["cylinder", "sphere"])
@pytest.mark.parametrize("physics", [PhysicsConfig(), fidelity_preset("fast")[0]], ids=["default", "fast"])
def test_rest_height_is_where_the_rover_settles(shape, physics):
    with Sim(physics) as world:
        build_terrain(world, TerrainConfig(kind="flat"))
        rover = Rover(world, "rover_0", RoverConfig(wheel_shape=shape))  # dropped in from 5 mm
        world.step(round(physics.rate_hz))
        z = rover.read_base()[0][2]
        assert z == pytest.approx(rest_height_m(rover.config), abs=1e-6)
        assert rover.tilt_rad() < 1e-5
