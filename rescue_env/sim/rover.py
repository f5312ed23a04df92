"""An AutoKrawler-like rover: configuration, generated URDF and the handle that drives it.

Proportions follow REFERENCE.md §2 (body about 0.80 x 0.50 x 0.30 m, four
wheels of radius 0.13 m, Ackermann steering with a minimum turning radius of
about 1 m, nominal speed 0.25 m/s).

Body frame (REP-103, as in ``rescue_env.sim.kinematics``): x forward, y left, z up.
The base link's origin is its centre of mass, placed at the chassis centre in x
and y and at wheel-axle height in z; PyBullet reports base poses at the centre
of mass, so the pose ``read_base`` returns is this origin.

The chassis has two collision boxes: the *belly*, a rigid box between the axles
whose bottom sits ``ground_clearance_m`` above flat ground (it is what lands on
a rock and carries the rover's weight when it high-centres), and the *deck*
on top of it, which spans the whole length; with the default sizes its bottom
is at axle height, so the nose and tail do not catch on small rocks.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import pybullet

from detector.criteria import DEFAULT_THRESHOLDS, CriterionThresholds
from rescue_env.sim.bullet import Sim
from rescue_env.sim.kinematics import (
    AckermannGeometry,
    ackermann_steer_angles,
)

WheelShape = Literal["cylinder", "sphere"]
TowPoint = Literal["front", "rear"]

# Tilt of the body z axis from vertical beyond which a rover counts as flipped:
# past 60 degrees a car-like rover of these proportions cannot right itself.
FLIP_TILT_RAD = math.radians(60.0)
# Height above the ground at which a rover is dropped in, so its wheels do not
# start inside the terrain.
SPAWN_DROP_M = 0.005
# PyBullet's collision margin around convex hulls loaded from a URDF.
URDF_COLLISION_MARGIN_M = 0.001
# How far ``reset_pose`` lifts a rover clear of everything for the collision pass that
# drops its cached contact points: far beyond Bullet's 0.02 m contact breaking threshold.
CONTACT_FLUSH_LIFT_M = 1.0
# PyBullet's default ``contactSlop``: contacts are not pushed apart below this depth,
# so a body at rest sinks this far into what carries it.
CONTACT_SLOP_M = 1e-5
# The knuckles only carry the steering joints; their mass is kept small but
# not negligible so the joint chain stays well conditioned.
KNUCKLE_MASS_KG = 0.05


def _vec3(value: tuple[float, float, float], name: str) -> None:
    if len(value) != 3 or not all(math.isfinite(float(v)) for v in value):
        raise ValueError(f"RoverConfig.{name} must be 3 finite numbers (m), got {value!r}")


@dataclass(frozen=True)
class RoverConfig:
    """Everything that defines one rover's body, drive and steering.

    Lengths are in metres, masses in kilograms. Defaults give an AutoKrawler-
    like 5 kg rover with 0.05 m ground clearance, the clearance at which
    REFERENCE.md §4 measured reliable high-centering.

    Attributes:
        wheel_radius_m, wheel_width_m: wheel size.
        wheelbase_m: front-to-rear axle distance.
        track_m: left-to-right wheel centre distance.
        ground_clearance_m: belly bottom height above flat ground.
        belly_length_m, belly_width_m, belly_height_m: the rigid bottom box.
        body_length_m, body_width_m, body_height_m: overall chassis length,
            width of the deck between the wheels, and top height above ground.
        chassis_mass_kg, wheel_mass_kg: masses (the knuckles add 0.1 kg).
        max_speed_mps: rear-axle speed at throttle 1.
        nominal_speed_mps: the speed the paper's rovers drove (REFERENCE.md §2).
        min_turn_radius_m: rear-axle turning radius at steer +-1.
        wheel_torque_limit_nm: per-wheel motor torque limit.
        steer_torque_limit_nm, steer_rate_limit_radps: steering servo limits.
        wheel_friction, body_friction: Coulomb coefficients of the tyres and the
            chassis; PyBullet multiplies them with the other surface's.
        wheel_shape: "cylinder" (default) or "sphere". A cylinder is a
            convex hull with ``wheel_facets`` lugs on each shoulder, loaded
            from a generated ``.obj`` (never from ``vertices=``, which leaks:
            REFERENCE.md §4). The lugs kick the body when a wheel spins under
            load: the jiggle of a rover stuck on its wheels. Spheres are
            smooth and cheapest per contact (the fast preset), but spin
            without kicking.
        wheel_facets: lugs per shoulder of a cylinder wheel. The right
            shoulder's lugs sit half a pitch behind the left's, as staggered
            tyre treads do, so the wheel rolls like a ``2 * wheel_facets``-gon
            (lugs 1.6 mm deep at 10) while its hull has only ``2 *
            wheel_facets`` vertices. The lug count sets the jiggle of a rover
            stuck on its wheels: at nominal speed 10 lugs kick at 6 Hz, slow
            enough for the shuffle to show through the tracker's filter (on
            sand about 0.015 m/s and 0.025 rad/s rms, true) and small enough
            for the formal criterion (``criterion_for``) to hold on 90-98% of
            the samples; 12 or more lugs shook it at or under the tracker's
            noise, 8 too hard for the criterion, and unstaggered prisms shook
            it at 0.07 rad/s in pitch. It also sets the cost: each
            wheel-triangle contact on rocky ground is a GJK query whose cost
            grows with the hull's vertices, and those queries are most of a
            physics step (benchmarks/bench_physics.py ``--all`` prints the step
            with 16, 24 and 32 lugs beside). The vertices sit slightly outside
            ``wheel_radius_m`` so that one turn still rolls ``2 pi
            wheel_radius_m``.
        tow_point_front_m, tow_point_rear_m: claw/winch attachment points in the
            body frame.
        color_rgba: chassis colour for rendering.
    """

    wheel_radius_m: float = 0.13
    wheel_width_m: float = 0.08
    wheelbase_m: float = 0.54
    track_m: float = 0.42
    ground_clearance_m: float = 0.05
    belly_length_m: float = 0.60
    belly_width_m: float = 0.30
    belly_height_m: float = 0.08
    body_length_m: float = 0.80
    body_width_m: float = 0.30
    body_height_m: float = 0.30
    chassis_mass_kg: float = 4.0
    wheel_mass_kg: float = 0.25
    max_speed_mps: float = 0.30
    nominal_speed_mps: float = 0.25
    min_turn_radius_m: float = 1.0
    wheel_torque_limit_nm: float = 2.0
    steer_torque_limit_nm: float = 5.0
    steer_rate_limit_radps: float = 2.0
    wheel_friction: float = 1.0
    body_friction: float = 0.5
    wheel_shape: WheelShape = "cylinder"
    wheel_facets: int = 10
    tow_point_front_m: tuple[float, float, float] = (0.42, 0.0, 0.05)
    tow_point_rear_m: tuple[float, float, float] = (-0.42, 0.0, 0.05)
    color_rgba: tuple[float, float, float, float] = field(default=(0.85, 0.55, 0.15, 1.0))

    def __post_init__(self) -> None:
        positive = (
            "wheel_radius_m",
            "wheel_width_m",
            "wheelbase_m",
            "track_m",
            "ground_clearance_m",
            "belly_length_m",
            "belly_width_m",
            "belly_height_m",
            "body_length_m",
            "body_width_m",
            "body_height_m",
            "chassis_mass_kg",
            "wheel_mass_kg",
            "max_speed_mps",
            "nominal_speed_mps",
            "min_turn_radius_m",
            "wheel_torque_limit_nm",
            "steer_torque_limit_nm",
            "steer_rate_limit_radps",
        )
        for name in positive:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"RoverConfig.{name} must be a number, got {value!r}")
            if not math.isfinite(value) or value <= 0:
                raise ValueError(f"RoverConfig.{name} must be positive and finite, got {value!r}")
        for name in ("wheel_friction", "body_friction"):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0:
                raise ValueError(f"RoverConfig.{name} must be finite and >= 0, got {value!r}")
        if (
            isinstance(self.wheel_facets, bool)
            or not isinstance(self.wheel_facets, int)
            or self.wheel_facets < 8
        ):
            raise ValueError(f"RoverConfig.wheel_facets must be an integer >= 8, got {self.wheel_facets!r}")
        if self.wheel_shape not in ("cylinder", "sphere"):
            raise ValueError(
                f"RoverConfig.wheel_shape must be 'cylinder' or 'sphere', got {self.wheel_shape!r}"
            )
        if self.nominal_speed_mps > self.max_speed_mps:
            raise ValueError(
                f"RoverConfig.nominal_speed_mps={self.nominal_speed_mps!r} exceeds "
                f"max_speed_mps={self.max_speed_mps!r}"
            )
        # Below half the track the inner wheel's centre of rotation falls
        # between the wheels and the Ackermann angles pass 90 degrees.
        if self.min_turn_radius_m <= self.track_m / 2:
            raise ValueError(
                f"RoverConfig.min_turn_radius_m={self.min_turn_radius_m!r} must exceed half the "
                f"track ({self.track_m / 2!r} m)"
            )
        if self.ground_clearance_m >= self.wheel_radius_m:
            raise ValueError(
                f"RoverConfig.ground_clearance_m={self.ground_clearance_m!r} must be below the wheel "
                f"radius {self.wheel_radius_m!r} (the belly hangs between the axles)"
            )
        if self.belly_width_m >= self.track_m - self.wheel_width_m:
            raise ValueError(
                f"RoverConfig.belly_width_m={self.belly_width_m!r} must fit between the wheels "
                f"(track - wheel width = {self.track_m - self.wheel_width_m!r} m)"
            )
        if self.body_width_m >= self.track_m - self.wheel_width_m:
            raise ValueError(
                f"RoverConfig.body_width_m={self.body_width_m!r} must fit between the wheels "
                f"(track - wheel width = {self.track_m - self.wheel_width_m!r} m)"
            )
        if self.body_height_m <= self.ground_clearance_m + self.belly_height_m:
            raise ValueError(
                f"RoverConfig.body_height_m={self.body_height_m!r} must exceed the belly top "
                f"({self.ground_clearance_m + self.belly_height_m!r} m = ground_clearance_m + "
                "belly_height_m): the deck sits on the belly"
            )
        if self.belly_length_m > self.body_length_m:
            raise ValueError(
                f"RoverConfig.belly_length_m={self.belly_length_m!r} exceeds "
                f"body_length_m={self.body_length_m!r}"
            )
        _vec3(self.tow_point_front_m, "tow_point_front_m")
        _vec3(self.tow_point_rear_m, "tow_point_rear_m")
        if self.tow_point_front_m[0] <= 0 or self.tow_point_rear_m[0] >= 0:
            raise ValueError(
                "RoverConfig: tow_point_front_m must lie ahead of the centre (x > 0) and tow_point_rear_m "
                f"behind it (x < 0), got {self.tow_point_front_m!r} and {self.tow_point_rear_m!r}"
            )
        if len(self.color_rgba) != 4 or not all(0.0 <= c <= 1.0 for c in self.color_rgba):
            raise ValueError(f"RoverConfig.color_rgba must be 4 values in [0, 1], got {self.color_rgba!r}")

    @property
    def geometry(self) -> AckermannGeometry:
        """The geometry the Ackermann kinematics needs."""
        return AckermannGeometry(
            wheelbase_m=self.wheelbase_m, track_m=self.track_m, wheel_radius_m=self.wheel_radius_m
        )

    @property
    def max_curvature_1pm(self) -> float:
        return 1.0 / self.min_turn_radius_m

    @property
    def max_steer_angle_rad(self) -> float:
        """Inner-wheel angle at the minimum turning radius."""
        return float(ackermann_steer_angles(self.max_curvature_1pm, self.geometry)[0])

    @property
    def nominal_throttle(self) -> float:
        """Throttle that drives at ``nominal_speed_mps``."""
        return self.nominal_speed_mps / self.max_speed_mps

    @property
    def total_mass_kg(self) -> float:
        return self.chassis_mass_kg + 4 * self.wheel_mass_kg + 2 * KNUCKLE_MASS_KG

    def tow_point_m(self, which: TowPoint) -> np.ndarray:
        """A tow point in the body frame."""
        if which == "front":
            return np.array(self.tow_point_front_m, dtype=float)
        if which == "rear":
            return np.array(self.tow_point_rear_m, dtype=float)
        raise ValueError(f"tow point must be 'front' or 'rear', got {which!r}")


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


def tilt_from_quaternion(qx: float, qy: float) -> float:
    """Angle (rad) between a body's z axis and world up, from the x and y of its unit quaternion."""
    return math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (qx * qx + qy * qy))))


def rest_height_m(config: RoverConfig) -> float:
    """Height of the axles (the base origin) above level ground when the rover rests on its wheels.

    With a wheel joint at angle 0, a cylinder wheel's lowest point is a lug
    vertex of its left shoulder, straight below the axle at
    :func:`wheel_vertex_radius_m`, and PyBullet rounds the hull by its
    collision margin (``URDF_COLLISION_MARGIN_M``); a sphere touches at its
    radius. At rest the contacts sink ``CONTACT_SLOP_M`` into the ground,
    the depth below which Bullet leaves a penetration uncorrected: the
    rover settles there on the plane and on the heightfield alike (within
    0.1 um; a sphere on the heightfield's triangles sinks 4 um more).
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
    c = config
    r = c.wheel_radius_m
    half_l, half_t = c.wheelbase_m / 2, c.track_m / 2
    # The base origin sits at axle height, so the ground is at z = -r.
    belly_z = -r + c.ground_clearance_m + c.belly_height_m / 2
    deck_bottom = -r + c.ground_clearance_m + c.belly_height_m
    deck_h = c.body_height_m - c.ground_clearance_m - c.belly_height_m
    deck_z = deck_bottom + deck_h / 2
    envelope_h = c.body_height_m - c.ground_clearance_m
    ixx, iyy, izz = _inertia_box(c.chassis_mass_kg, c.body_length_m, c.body_width_m, envelope_h)
    if c.wheel_shape == "cylinder":
        w = c.wheel_width_m
        wi_axle = c.wheel_mass_kg * r * r / 2
        wi_side = c.wheel_mass_kg * (3 * r * r + w * w) / 12
        rv = wheel_vertex_radius_m(c)
        wheel_geom = f'<mesh filename="{wheel_mesh_name(c)}" scale="{_fmt(rv, w, rv)}"/>'
        wheel_rpy = _fmt(0, 0, 0)
    else:
        wi_axle = wi_side = 0.4 * c.wheel_mass_kg * r * r
        wheel_geom = f'<sphere radius="{r!r}"/>'
        wheel_rpy = _fmt(0, 0, 0)
    steer_limit = min(math.pi / 2 - 0.05, c.max_steer_angle_rad + 0.1)
    rgba = _fmt(*c.color_rgba)
    belly_size = _fmt(c.belly_length_m, c.belly_width_m, c.belly_height_m)

    def wheel_link(name: str) -> str:
        return f"""
  <link name="{name}">
    <inertial><origin xyz="0 0 0"/><mass value="{c.wheel_mass_kg!r}"/>
      <inertia ixx="{wi_side!r}" ixy="0" ixz="0" iyy="{wi_axle!r}" iyz="0" izz="{wi_side!r}"/></inertial>
    <visual><origin rpy="{wheel_rpy}"/><geometry>{wheel_geom}</geometry>
      <material name="tyre"><color rgba="0.12 0.12 0.12 1"/></material></visual>
    <collision><origin rpy="{wheel_rpy}"/><geometry>{wheel_geom}</geometry></collision>
  </link>"""

    def knuckle_link(name: str) -> str:
        ki = KNUCKLE_MASS_KG * 0.02**2
        return f"""
  <link name="{name}">
    <inertial><origin xyz="0 0 0"/><mass value="{KNUCKLE_MASS_KG!r}"/>
      <inertia ixx="{ki!r}" ixy="0" ixz="0" iyy="{ki!r}" iyz="0" izz="{ki!r}"/></inertial>
  </link>"""

    def steer_joint(side: str, y: float) -> str:
        return f"""
  <joint name="steer_{side}" type="revolute">
    <parent link="base"/><child link="knuckle_{side}"/>
    <origin xyz="{_fmt(half_l, y, 0)}"/><axis xyz="0 0 1"/>
    <limit lower="{-steer_limit!r}" upper="{steer_limit!r}" effort="{c.steer_torque_limit_nm!r}"
      velocity="{c.steer_rate_limit_radps!r}"/>
    <dynamics damping="0" friction="0"/>
  </joint>"""

    def wheel_joint(side: str, parent: str, x: float, y: float) -> str:
        return f"""
  <joint name="wheel_{side}" type="continuous">
    <parent link="{parent}"/><child link="wheel_{side}"/>
    <origin xyz="{_fmt(x, y, 0)}"/><axis xyz="0 1 0"/>
    <dynamics damping="0" friction="0"/>
  </joint>"""

    parts = [
        '<?xml version="1.0"?>',
        '<robot name="rover">',
        f"""  <link name="base">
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
  </link>""",
        knuckle_link("knuckle_fl"),
        knuckle_link("knuckle_fr"),
        wheel_link("wheel_fl"),
        wheel_link("wheel_fr"),
        wheel_link("wheel_rl"),
        wheel_link("wheel_rr"),
        steer_joint("fl", half_t),
        steer_joint("fr", -half_t),
        wheel_joint("fl", "knuckle_fl", 0.0, 0.0),
        wheel_joint("fr", "knuckle_fr", 0.0, 0.0),
        wheel_joint("rl", "base", -half_l, half_t),
        wheel_joint("rr", "base", -half_l, -half_t),
        "</robot>",
        "",
    ]
    return "\n".join(parts)


def _yaw_quat(yaw_rad: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(yaw_rad / 2), math.cos(yaw_rad / 2))


def quat_to_matrix(quat_xyzw: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of a unit quaternion in PyBullet's (x, y, z, w) order."""
    x, y, z, w = (float(v) for v in quat_xyzw)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _finite(value: object, name: str) -> float:
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


def _position(position_m: object) -> tuple[float, float, float]:
    arr = np.asarray(position_m, dtype=float)
    if arr.shape not in ((2,), (3,)):
        raise ValueError(f"position_m must be (x, y) or (x, y, ground_z) in metres, got {position_m!r}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"position_m must be finite, got {position_m!r}")
    return float(arr[0]), float(arr[1]), float(arr[2]) if arr.shape == (3,) else 0.0


_VELOCITY_CONTROL = pybullet.VELOCITY_CONTROL
_POSITION_CONTROL = pybullet.POSITION_CONTROL


class _Drive:
    """A rover configuration's constants for :meth:`Rover.command`, computed once."""

    def __init__(self, config: RoverConfig, geometry: AckermannGeometry) -> None:
        self.max_curvature = config.max_curvature_1pm
        self.max_speed = config.max_speed_mps
        positions = geometry.wheel_positions_m()
        self.wheel_x = np.ascontiguousarray(positions[:, 0])
        self.wheel_y = np.ascontiguousarray(positions[:, 1])
        self.wheel_radius = geometry.wheel_radius_m
        self.wheelbase = geometry.wheelbase_m
        self.half_track = geometry.track_m / 2
        self.wheel_forces = [config.wheel_torque_limit_nm] * 4
        self.steer_force = config.steer_torque_limit_nm
        self.steer_rate = config.steer_rate_limit_radps


class Rover:
    """A rover body in a ``Sim``, with its motors and cheap state reads.

    Args:
        sim: the world to build in; the body is registered under ``name``.
        name: unique body name, e.g. ``"rover_0"``.
        config: the rover's geometry and drive.
        position_m: ``(x, y)`` or ``(x, y, ground_z)``: the ground point under the
            chassis centre; the rover is dropped in with its wheels just above it.
        yaw_rad: heading, counter-clockwise from +x.
    """

    def __init__(
        self,
        sim: Sim,
        name: str,
        config: RoverConfig | None = None,
        position_m: object = (0.0, 0.0),
        yaw_rad: float = 0.0,
    ) -> None:
        self.sim = sim
        self.name = name
        self.config = config if config is not None else RoverConfig()
        self.geometry = self.config.geometry
        self._drive = _Drive(self.config, self.geometry)
        c = sim.client
        if self.config.wheel_shape == "cylinder":
            sim.file_path("wheel.obj", wheel_obj(self.config))  # the URDF refers to it by name
        path = sim.file_path("rover.urdf", rover_urdf(self.config))
        x, y, z = _position(position_m)
        yaw = _finite(yaw_rad, "yaw_rad")
        flags = c.URDF_USE_INERTIA_FROM_FILE
        self.body_id = c.loadURDF(
            path, basePosition=self._spawn_xyz(x, y, z), baseOrientation=_yaw_quat(yaw), flags=flags
        )
        sim.register(name, self.body_id)
        joints = {}
        for j in range(c.getNumJoints(self.body_id)):
            info = c.getJointInfo(self.body_id, j)
            joints[info[1].decode()] = j
        # The package-wide order (rescue_env.sim.kinematics.WHEEL_NAMES, STEER_NAMES).
        self.wheel_joints = tuple(joints[f"wheel_{s}"] for s in ("fl", "fr", "rl", "rr"))
        self.steer_joints = tuple(joints[f"steer_{s}"] for s in ("fl", "fr"))
        self._all_joints = list(self.wheel_joints + self.steer_joints)
        self.wheel_links = self.wheel_joints  # a joint's child link has the joint's index
        for link in self.wheel_links:
            c.changeDynamics(
                self.body_id,
                link,
                lateralFriction=self.config.wheel_friction,
                rollingFriction=0.0,
                spinningFriction=0.0,
            )
        c.changeDynamics(self.body_id, -1, lateralFriction=self.config.body_friction)
        self._gravity_n = self.config.total_mass_kg * sim.physics.gravity_mps2
        self._throttle = 0.0
        self._steer = 0.0
        self._wheel_targets = np.zeros(4)
        self._steer_targets = np.zeros(2)
        self.command(0.0, 0.0)

    def _spawn_xyz(self, x: float, y: float, ground_z: float) -> tuple[float, float, float]:
        return (x, y, ground_z + self.config.wheel_radius_m + SPAWN_DROP_M)

    # -- commands ---------------------------------------------------------------------------------

    def command(self, throttle: float, steer: float) -> None:
        """Set normalised drive commands; they hold until the next call.

        ``throttle`` in [-1, 1] scales ``max_speed_mps`` (rear-axle speed);
        ``steer`` in [-1, 1] scales the maximum curvature ``1 / min_turn_radius_m``
        (positive turns left). Values outside [-1, 1] are clipped; NaN or inf
        raise ``ValueError``. The wheel speeds follow the Ackermann rolling
        speeds of the commanded path, and the front knuckles turn to the true
        Ackermann angles at most ``steer_rate_limit_radps`` fast.
        """
        t = min(1.0, max(-1.0, _finite(throttle, "throttle")))
        s = min(1.0, max(-1.0, _finite(steer, "steer")))
        drive = self._drive
        k = s * drive.max_curvature
        v = t * drive.max_speed
        self._throttle, self._steer = t, s
        # ackermann_wheel_speeds and ackermann_steer_angles for one command, the same operations
        # on the same values (so the same bits) without their array set-up: this runs for every
        # rover at every control step.
        vx = v * (1.0 - k * drive.wheel_y)
        vy = v * k * drive.wheel_x
        self._wheel_targets = np.hypot(vx, vy) * np.sign(v) / drive.wheel_radius
        lk = drive.wheelbase * k
        self._steer_targets = np.array(
            [np.arctan2(lk, 1.0 - k * drive.half_track), np.arctan2(lk, 1.0 + k * drive.half_track)]
        )
        body = self.body_id
        self.sim.set_joint_motors(
            body,
            self.wheel_joints,
            _VELOCITY_CONTROL,
            targetVelocities=self._wheel_targets.tolist(),
            forces=drive.wheel_forces,
        )
        # Per-joint calls: only setJointMotorControl2 takes maxVelocity, which
        # is how the servo's rate limit is enforced inside the physics.
        set_joint_motor = self.sim.set_joint_motor
        for joint, target in zip(self.steer_joints, self._steer_targets.tolist(), strict=True):
            set_joint_motor(
                body,
                joint,
                _POSITION_CONTROL,
                targetPosition=target,
                force=drive.steer_force,
                maxVelocity=drive.steer_rate,
            )

    def idle(self) -> None:
        """Switch the drive motors off: the wheels roll freely until the next ``command``.

        What a powered-down drive does (a victim's wheels idle while it is
        towed); ``command(0, 0)`` instead holds them at zero speed, a brake.
        The steering keeps its target.
        """
        sim = self.sim
        self._throttle = 0.0
        self._wheel_targets = np.zeros(4)
        sim.set_joint_motors(
            self.body_id,
            self.wheel_joints,
            sim.client.VELOCITY_CONTROL,
            targetVelocities=[0.0] * 4,
            forces=[0.0] * 4,
        )

    @property
    def last_command(self) -> tuple[float, float]:
        """(throttle, steer) after clipping."""
        return self._throttle, self._steer

    @property
    def wheel_speed_targets_radps(self) -> np.ndarray:
        return self._wheel_targets.copy()

    @property
    def steer_angle_targets_rad(self) -> np.ndarray:
        return self._steer_targets.copy()

    # -- reads ------------------------------------------------------------------------------------

    def read_joints(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Joint state in one physics call.

        Returns:
            ``(wheel_angle_rad (4,), wheel_speed_radps (4,), steer_angle_rad (2,))``,
            wheels FL FR RL RR, angles cumulative and positive when rolling
            forward; steering FL FR, positive to the left.
        """
        states = self.sim.get_joint_states(self.body_id, self._all_joints)
        pos = np.array([s[0] for s in states])
        vel = np.array([s[1] for s in states])
        return pos[:4], vel[:4], pos[4:]

    def read_base(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Base state: position (3, m), quaternion (4, xyzw), linear and angular velocity (3, world)."""
        pos, quat = self.sim.get_base_pose(self.body_id)
        lin, ang = self.sim.get_base_velocity(self.body_id)
        return np.array(pos), np.array(quat), np.array(lin), np.array(ang)

    def read_twist_body(self) -> tuple[np.ndarray, np.ndarray]:
        """True linear (m/s) and angular (rad/s) velocity of the base, in the body frame."""
        _, quat, lin, ang = self.read_base()
        rot_t = quat_to_matrix(quat).T
        return rot_t @ lin, rot_t @ ang

    def tow_point_world(self, which: TowPoint) -> np.ndarray:
        """World position (3, m) of the front or rear tow point."""
        local = self.config.tow_point_m(which)
        pos, quat = self.sim.get_base_pose(self.body_id)
        return np.array(pos) + quat_to_matrix(quat) @ local

    def tilt_rad(self) -> float:
        """Angle between the body z axis and world up."""
        _, quat = self.sim.get_base_pose(self.body_id)
        return tilt_from_quaternion(quat[0], quat[1])

    def is_flipped(self, max_tilt_rad: float = FLIP_TILT_RAD) -> bool:
        """True when the body is tilted more than ``max_tilt_rad`` from upright."""
        return self.tilt_rad() > max_tilt_rad

    # -- contacts ---------------------------------------------------------------------------------

    def belly_load_fraction(self) -> float:
        """Share of the rover's weight carried by chassis contacts (last physics step).

        Sums the vertical component of the normal forces on the base link (belly
        and deck) from every other body, divided by the rover's weight. Near 1
        means the rover rests on its belly: high-centered.
        """
        contacts = self.sim.get_contact_points(bodyA=self.body_id, linkIndexA=-1)
        load = 0.0
        for cp in contacts:
            if cp[2] == self.body_id:
                continue
            # contactNormalOnB points from B to A: up when A rests on B.
            load += cp[9] * cp[7][2]
        return max(0.0, load) / self._gravity_n if self._gravity_n > 0 else 0.0

    def wheel_load_fraction(self) -> float:
        """Share of the rover's weight carried by the four wheels (last physics step)."""
        load = 0.0
        for link in self.wheel_links:
            for cp in self.sim.get_contact_points(bodyA=self.body_id, linkIndexA=link):
                if cp[2] != self.body_id:
                    load += cp[9] * cp[7][2]
        return max(0.0, load) / self._gravity_n if self._gravity_n > 0 else 0.0

    def chassis_contacts(self) -> dict[int, float]:
        """Bodies touching the chassis (not the wheels), with the total normal force (N) each."""
        out: dict[int, float] = {}
        for cp in self.sim.get_contact_points(bodyA=self.body_id, linkIndexA=-1):
            other = cp[2]
            if other != self.body_id:
                out[other] = out.get(other, 0.0) + cp[9]
        return out

    def contact_force_n(self, other_body_id: int) -> float:
        """Total normal force (N) between any part of this rover and another body."""
        return float(sum(cp[9] for cp in self.sim.get_contact_points(self.body_id, other_body_id)))

    def is_touching(self, other_body_id: int) -> bool:
        """Whether any part of this rover touches another body (last physics step)."""
        return len(self.sim.get_contact_points(self.body_id, other_body_id)) > 0

    # -- resets -----------------------------------------------------------------------------------

    def reset_pose(self, position_m: object, yaw_rad: float = 0.0) -> None:
        """Soft reset: place the rover at rest on its wheels, zero every velocity and joint, stop the motors.

        Args:
            position_m: ``(x, y)`` or ``(x, y, ground_z)``: the ground point
                under the chassis centre (ground height 0 if omitted).
            yaw_rad: heading, counter-clockwise from +x.

        The body is placed level at heading ``yaw_rad`` with its axles
        :func:`rest_height_m` above ``ground_z``, every wheel and steering
        joint at angle 0 and every velocity zero. On level ground that is the
        pose the rover rests in, its wheels in contact with the ground: it is
        at rest from the first physics step (below 1 mm/s) instead of
        dropping in and bouncing. On uneven ground pass the highest ground
        under the wheels (``Terrain.max_height_near``): the rover then falls
        onto the lower wheels and settles there.

        The rover's cached contact points are dropped first. Bullet keeps the
        points of a teleported body and only refreshes them at the next step,
        so points from where the rover was (the end of the last episode, or a
        restored snapshot) would carry into the new start and make it depend
        on what ran before; a drop-in washed them out in the landing. Lifting
        the rover clear and running one collision pass removes them all, so
        the contacts at the start depend on the start pose alone.
        """
        x, y, z = _position(position_m)
        yaw = _finite(yaw_rad, "yaw_rad")
        c = self.sim.client
        base_z = z + rest_height_m(self.config)
        quat = _yaw_quat(yaw)
        c.resetBasePositionAndOrientation(self.body_id, (x, y, base_z + CONTACT_FLUSH_LIFT_M), quat)
        c.performCollisionDetection()
        c.resetBasePositionAndOrientation(self.body_id, (x, y, base_z), quat)
        c.resetBaseVelocity(self.body_id, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        # One call for all six joints: bit-identical to one resetJointState each, a fifth of the cost.
        zeros = [[0.0]] * len(self._all_joints)
        c.resetJointStatesMultiDof(self.body_id, self._all_joints, targetValues=zeros, targetVelocities=zeros)
        self.command(0.0, 0.0)


def criterion_for(rover: RoverConfig) -> CriterionThresholds:
    """The formal criterion's tolerances for a rover: the defaults, with rotation scaled by its half-length.

    The criterion's twist norm ``|[v; L w]|`` needs a length ``L`` to weigh
    rotation against translation. Half the body length makes ``L |w|`` the
    fastest any point of the chassis moves because of the rotation. With the
    default 1 m, a high-centered rover whose body pitches back and forth at
    0.04 rad/s (its spinning wheels shake it; the belly stays put) would read as
    moving about half of the time; with 0.4 m it reads as still 99% of it.
    """
    return dataclasses.replace(DEFAULT_THRESHOLDS, angular_scale_m=rover.body_length_m / 2)
