"""The rover's URDF and wheel mesh, generated from its configuration.

The base link's origin is its centre of mass, placed at the chassis centre in x
and y and at wheel-axle height in z; PyBullet reports base poses at the centre
of mass, so the pose ``Rover.read_base`` returns is this origin.

The chassis has two collision boxes: the *belly*, a rigid box between the axles
whose bottom sits ``ground_clearance_m`` above flat ground (it is what lands on
a rock and carries the rover's weight when it high-centres), and the *deck*
on top of it, which spans the whole length; with the default sizes its bottom
is at axle height, so the nose and tail do not catch on small rocks.
"""

from __future__ import annotations

import math

from rescue_env.sim.bullet import Sim
from rescue_env.sim.rover_config import KNUCKLE_MASS_KG, RoverConfig

# PyBullet's collision margin around convex hulls loaded from a URDF.
URDF_COLLISION_MARGIN_M = 0.001
# PyBullet's default ``contactSlop``: contacts are not pushed apart below this depth,
# so a body at rest sinks this far into what carries it.
CONTACT_SLOP_M = 1e-5


def _inertia_box(mass: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    return (mass * (y * y + z * z) / 12, mass * (x * x + z * z) / 12, mass * (x * x + y * y) / 12)


def _fmt(*values: float) -> str:
    return " ".join(repr(float(v)) for v in values)


def wheel_obj(config: RoverConfig) -> str:
    """Wavefront .obj text of a lugged cylinder wheel, axle along y, unit size.

    ``meshScale = (R, wheel_width_m, R)`` with ``R = wheel_vertex_radius_m``
    gives the real wheel.
    """
    n = config.wheel_facets
    lines = []
    for k in range(n):
        a = -math.pi / 2 + 2 * math.pi * k / n
        # The right shoulder's lugs sit half a pitch behind the left's (staggered treads).
        for y, a_k in ((-0.5, a), (0.5, a + math.pi / n)):
            lines.append(f"v {math.cos(a_k):.9f} {y:.1f} {math.sin(a_k):.9f}")
    # The hull is all PyBullet uses for collisions; faces are for the visual.
    for k in range(n):
        a, b = 2 * k + 1, 2 * ((k + 1) % n) + 1
        lines.append(f"f {a} {b} {b + 1} {a + 1}")
    lines.append("f " + " ".join(str(2 * k + 1) for k in reversed(range(n))))
    lines.append("f " + " ".join(str(2 * k + 2) for k in range(n)))
    return "\n".join(lines) + "\n"


def wheel_vertex_radius_m(config: RoverConfig) -> float:
    """Vertex radius of the faceted wheel that rolls ``2 pi wheel_radius_m`` per turn.

    Seen along the axle the staggered shoulders make a ``2 n``-gon. PyBullet
    rounds a hull by its collision margin; the rounded polygon's perimeter is
    the polygon's plus ``2 pi margin``, so the polygon's own perimeter must be
    ``2 pi (wheel_radius_m - margin)``.
    """
    n = 2 * config.wheel_facets
    return (config.wheel_radius_m - URDF_COLLISION_MARGIN_M) * math.pi / (n * math.sin(math.pi / n))


def rest_height_m(config: RoverConfig) -> float:
    """Height of the axles (the base origin) above level ground when the rover rests on its wheels.

    With a wheel joint at angle 0, a cylinder wheel's lowest point is a lug
    vertex of its left shoulder, straight below the axle at
    :func:`wheel_vertex_radius_m`, and PyBullet rounds the hull by its
    collision margin (``URDF_COLLISION_MARGIN_M``); a sphere touches at its
    radius. At rest the contacts sink ``CONTACT_SLOP_M`` into the ground,
    the depth below which Bullet leaves a penetration uncorrected: the
    rover settles there on the plane and on the heightfield alike (a sphere
    on the heightfield's triangles sinks a few micrometres more).
    """
    if config.wheel_shape == "cylinder":
        contact = wheel_vertex_radius_m(config) + URDF_COLLISION_MARGIN_M
    else:
        contact = config.wheel_radius_m
    return contact - CONTACT_SLOP_M


def wheel_mesh_name(config: RoverConfig) -> str:
    """File name of the wheel mesh, next to the URDF (content-addressed like ``Sim.file_path``)."""
    return Sim.file_name("wheel.obj", wheel_obj(config))


def rover_urdf(config: RoverConfig) -> str:
    """The URDF text of a rover; the same config always gives the same text.

    Links: ``base`` (belly + deck), ``knuckle_fl``/``knuckle_fr`` on revolute
    steering joints about z, and four wheels on continuous joints about y (so a
    positive joint velocity rolls the rover forward). Cylinder wheels refer to
    the mesh :func:`wheel_mesh_name` in the URDF's folder, which ``Rover``
    writes there.
    """
    half_l, half_t = config.wheelbase_m / 2, config.track_m / 2
    parts = [
        '<?xml version="1.0"?>',
        '<robot name="rover">',
        _base_link(config),
        _knuckle_link("knuckle_fl"),
        _knuckle_link("knuckle_fr"),
        *(_wheel_link(config, f"wheel_{side}") for side in ("fl", "fr", "rl", "rr")),
        _steer_joint(config, "fl", half_t),
        _steer_joint(config, "fr", -half_t),
        _wheel_joint("fl", "knuckle_fl", 0.0, 0.0),
        _wheel_joint("fr", "knuckle_fr", 0.0, 0.0),
        _wheel_joint("rl", "base", -half_l, half_t),
        _wheel_joint("rr", "base", -half_l, -half_t),
        "</robot>",
        "",
    ]
    return "\n".join(parts)


def _base_link(c: RoverConfig) -> str:
    """The chassis: belly and deck boxes, the chassis mass with the inertia of their envelope."""
    r = c.wheel_radius_m
    # The base origin sits at axle height, so the ground is at z = -r.
    belly_z = -r + c.ground_clearance_m + c.belly_height_m / 2
    deck_bottom = -r + c.ground_clearance_m + c.belly_height_m
    deck_h = c.body_height_m - c.ground_clearance_m - c.belly_height_m
    deck_z = deck_bottom + deck_h / 2
    envelope_h = c.body_height_m - c.ground_clearance_m
    ixx, iyy, izz = _inertia_box(c.chassis_mass_kg, c.body_length_m, c.body_width_m, envelope_h)
    rgba = _fmt(*c.color_rgba)
    belly_size = _fmt(c.belly_length_m, c.belly_width_m, c.belly_height_m)
    return f"""  <link name="base">
    <inertial><origin xyz="0 0 0"/><mass value="{c.chassis_mass_kg!r}"/>
      <inertia ixx="{ixx!r}" ixy="0" ixz="0" iyy="{iyy!r}" iyz="0" izz="{izz!r}"/></inertial>
    <visual><origin xyz="{_fmt(0, 0, belly_z)}"/>
      <geometry><box size="{belly_size}"/></geometry>
      <material name="belly"><color rgba="0.3 0.3 0.32 1"/></material></visual>
    <visual><origin xyz="{_fmt(0, 0, deck_z)}"/>
      <geometry><box size="{_fmt(c.body_length_m, c.body_width_m, deck_h)}"/></geometry>
      <material name="deck"><color rgba="{rgba}"/></material></visual>
    <collision><origin xyz="{_fmt(0, 0, belly_z)}"/>
      <geometry><box size="{belly_size}"/></geometry></collision>
    <collision><origin xyz="{_fmt(0, 0, deck_z)}"/>
      <geometry><box size="{_fmt(c.body_length_m, c.body_width_m, deck_h)}"/></geometry></collision>
  </link>"""


def _wheel_link(c: RoverConfig, name: str) -> str:
    """A wheel link: the lugged mesh (axle along y) or a sphere, with its inertia."""
    r = c.wheel_radius_m
    if c.wheel_shape == "cylinder":
        w = c.wheel_width_m
        wi_axle = c.wheel_mass_kg * r * r / 2
        wi_side = c.wheel_mass_kg * (3 * r * r + w * w) / 12
        rv = wheel_vertex_radius_m(c)
        wheel_geom = f'<mesh filename="{wheel_mesh_name(c)}" scale="{_fmt(rv, w, rv)}"/>'
    else:
        wi_axle = wi_side = 0.4 * c.wheel_mass_kg * r * r
        wheel_geom = f'<sphere radius="{r!r}"/>'
    wheel_rpy = _fmt(0, 0, 0)
    return f"""
  <link name="{name}">
    <inertial><origin xyz="0 0 0"/><mass value="{c.wheel_mass_kg!r}"/>
      <inertia ixx="{wi_side!r}" ixy="0" ixz="0" iyy="{wi_axle!r}" iyz="0" izz="{wi_side!r}"/></inertial>
    <visual><origin rpy="{wheel_rpy}"/><geometry>{wheel_geom}</geometry>
      <material name="tyre"><color rgba="0.12 0.12 0.12 1"/></material></visual>
    <collision><origin rpy="{wheel_rpy}"/><geometry>{wheel_geom}</geometry></collision>
  </link>"""


def _knuckle_link(name: str) -> str:
    ki = KNUCKLE_MASS_KG * 0.02**2
    return f"""
  <link name="{name}">
    <inertial><origin xyz="0 0 0"/><mass value="{KNUCKLE_MASS_KG!r}"/>
      <inertia ixx="{ki!r}" ixy="0" ixz="0" iyy="{ki!r}" iyz="0" izz="{ki!r}"/></inertial>
  </link>"""


def _steer_joint(c: RoverConfig, side: str, y: float) -> str:
    """A front knuckle's steering joint about z, limited a little beyond the largest Ackermann angle."""
    steer_limit = min(math.pi / 2 - 0.05, c.max_steer_angle_rad + 0.1)
    return f"""
  <joint name="steer_{side}" type="revolute">
    <parent link="base"/><child link="knuckle_{side}"/>
    <origin xyz="{_fmt(c.wheelbase_m / 2, y, 0)}"/><axis xyz="0 0 1"/>
    <limit lower="{-steer_limit!r}" upper="{steer_limit!r}" effort="{c.steer_torque_limit_nm!r}"
      velocity="{c.steer_rate_limit_radps!r}"/>
    <dynamics damping="0" friction="0"/>
  </joint>"""


def _wheel_joint(side: str, parent: str, x: float, y: float) -> str:
    return f"""
  <joint name="wheel_{side}" type="continuous">
    <parent link="{parent}"/><child link="wheel_{side}"/>
    <origin xyz="{_fmt(x, y, 0)}"/><axis xyz="0 1 0"/>
    <dynamics damping="0" friction="0"/>
  </joint>"""
