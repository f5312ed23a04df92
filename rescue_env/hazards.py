"""Hazards a scenario places on a rover's route; each entraps through contacts and friction alone.

* ``HighCenteringRidge``: a rounded rock ridge across the route, a little
  taller than the rover's ground clearance. The front wheels climb it, then the
  belly lands on the crest and takes most of the weight, so the wheels keep
  turning with little load and the body stays put (REFERENCE.md §4: with
  0.05 m clearance a ridge of half-base 0.12 m and height 0.06-0.10 m
  high-centred 18 of 18 runs, the belly carrying 87-99% of the weight; with
  this rover's geometry the belly carries 70-80% and the rear wheels the rest,
  and the body creeps at 0.003-0.007 m/s).
* ``SandTrap``: a cove of loose sand, modelled as a low-friction surface: a
  funnel-shaped channel that narrows to a little more than the rover's width
  and ends in a back wall. Tyre-on-sand traction (0.35) is below the tangent
  of the walls' slope, so the rover drives in but cannot climb out. It stays
  on its wheels, which spin under full load: their faceted treads kick the
  body, which rocks and shuffles against the walls (mean planar speed about
  0.01-0.02 m/s, twice the high-centred creep, and more rocking) with no net
  progress: stuck and jiggling. A straight back wall keeps the shuffle small
  (a round end let the rover slide round it at up to 0.09 m/s, which reads
  as moving), and a traction of 0.4 let one rover in eight climb out.

Each hazard is a frozen dataclass: ``build(sim, terrain)`` creates its static
body, registers it and records an ``Obstacle`` (footprint for maps) on the
terrain. ``yaw_rad`` is the heading of a rover meeting the hazard head-on;
``position_m`` is the hazard's reference point on the ground (the ridge's
crest centre, the foot of the trap's back wall on its centre line).

Both must let a rescuer pull the victim free with a few tens of newtons,
backwards or sideways; tests check that with an external force.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rescue_env.sim import Sim
from rescue_env.terrain import Obstacle, Terrain, rectangle_footprint, smooth_field

# Points along the ridge's crest line at which the ground height is sampled.
_GROUND_SAMPLES = 9


def _check_positive(obj: object, names: tuple[str, ...]) -> None:
    for name in names:
        value = getattr(obj, name)
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not math.isfinite(value)
            or value <= 0
        ):
            raise ValueError(f"{type(obj).__name__}.{name} must be positive and finite, got {value!r}")


def _check_pose(obj: object) -> None:
    pos = obj.position_m  # type: ignore[attr-defined]
    if len(pos) != 2 or not all(math.isfinite(float(v)) for v in pos):
        raise ValueError(f"{type(obj).__name__}.position_m must be 2 finite numbers (m), got {pos!r}")
    yaw = obj.yaw_rad  # type: ignore[attr-defined]
    if not math.isfinite(yaw):
        raise ValueError(f"{type(obj).__name__}.yaw_rad must be finite, got {yaw!r}")


def _quat_yaw(yaw: float, roll: float = 0.0) -> tuple[float, float, float, float]:
    """Quaternion (xyzw) of a roll about x followed by a yaw about z."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (sr * cy, sr * sy, cr * sy, cr * cy)


def _to_local(hazard: HighCenteringRidge | SandTrap, x_m, y_m) -> tuple[np.ndarray, np.ndarray]:
    """World points into the hazard frame: u along ``yaw_rad``, v to its left."""
    x = np.asarray(x_m, dtype=float) - hazard.position_m[0]
    y = np.asarray(y_m, dtype=float) - hazard.position_m[1]
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError("height_above_ground_m: x_m and y_m must be finite")
    c, s = math.cos(hazard.yaw_rad), math.sin(hazard.yaw_rad)
    return c * x + s * y, -s * x + c * y


@dataclass(frozen=True)
class HighCenteringRidge:
    """A rounded ridge across the route that a rover of 0.05 m clearance high-centres on.

    The ridge is a static cylinder lying across the route and sunk into the
    ground so that it rises ``height_m`` above the ground with a base
    ``2 * half_base_m`` wide (the radius follows from those two).

    Attributes:
        position_m: (x, y) of the crest's centre.
        yaw_rad: heading of a rover crossing it (the ridge runs perpendicular).
        height_m: crest height above the ground.
        half_base_m: half the ridge's width at ground level.
        length_m: ridge length across the route (wider than the rover).
        friction: Coulomb coefficient of the rock.
    """

    position_m: tuple[float, float] = (0.0, 0.0)
    yaw_rad: float = 0.0
    height_m: float = 0.08
    half_base_m: float = 0.12
    length_m: float = 1.4
    friction: float = 0.8

    kind = "ridge"

    def __post_init__(self) -> None:
        _check_pose(self)
        _check_positive(self, ("height_m", "half_base_m", "length_m"))
        if not math.isfinite(self.friction) or self.friction < 0:
            raise ValueError(f"HighCenteringRidge.friction must be finite and >= 0, got {self.friction!r}")

    @property
    def radius_m(self) -> float:
        """Radius of the circle through the crest and the two base edges."""
        c, h = self.half_base_m, self.height_m
        return (c * c + h * h) / (2 * h)

    @property
    def clear_radius_m(self) -> float:
        """Radius around ``position_m`` to keep free of terrain rocks."""
        return math.hypot(self.length_m / 2, self.half_base_m) + 0.1

    def footprint_m(self) -> tuple[tuple[float, float], ...]:
        return rectangle_footprint(self.position_m, 2 * self.half_base_m, self.length_m, self.yaw_rad)

    def height_above_ground_m(self, x_m: np.ndarray | float, y_m: np.ndarray | float) -> np.ndarray:
        """Height of the ridge's surface above the ground at world points (0 off the ridge).

        For maps and height patches, which must not call PyBullet.
        """
        u, v = _to_local(self, x_m, y_m)
        r = self.radius_m
        arc = np.sqrt(np.maximum(r * r - u * u, 0.0)) - (r - self.height_m)
        return np.where(np.abs(v) <= self.length_m / 2, np.maximum(arc, 0.0), 0.0)

    def ground_z(self, terrain: Terrain) -> float:
        """Ground height the ridge stands on: the highest point under its crest line.

        Taking the maximum keeps the crest at least ``height_m`` above the
        ground all along, so the rover high-centres wherever it meets it.
        """
        s = np.linspace(-self.length_m / 2, self.length_m / 2, _GROUND_SAMPLES)
        x = self.position_m[0] - math.sin(self.yaw_rad) * s
        y = self.position_m[1] + math.cos(self.yaw_rad) * s
        return float(np.max(terrain.height_at(x, y)))

    def build(self, sim: Sim, terrain: Terrain, name: str = "hazard") -> Obstacle:
        """Create the ridge in ``sim``, register it as ``name`` and record it on ``terrain``."""
        c = sim.client
        radius = self.radius_m
        shape = c.createCollisionShape(c.GEOM_CYLINDER, radius=radius, height=self.length_m)
        visual = c.createVisualShape(
            c.GEOM_CYLINDER, radius=radius, length=self.length_m, rgbaColor=(0.5, 0.42, 0.36, 1.0)
        )
        z = self.ground_z(terrain) + self.height_m - radius
        body = c.createMultiBody(
            baseMass=0,
            baseCollisionShapeIndex=shape,
            baseVisualShapeIndex=visual,
            basePosition=(self.position_m[0], self.position_m[1], z),
            # A cylinder's axis is its local z: roll it flat, then turn it across the route.
            baseOrientation=_quat_yaw(self.yaw_rad, roll=math.pi / 2),
        )
        c.changeDynamics(body, -1, lateralFriction=self.friction)
        sim.register(name, body)
        obstacle = Obstacle(
            kind=self.kind,
            center_m=(float(self.position_m[0]), float(self.position_m[1])),
            radius_m=math.hypot(self.length_m / 2, self.half_base_m),
            height_m=self.height_m,
            footprint_m=self.footprint_m(),
            body_id=body,
            blocking=True,
        )
        terrain.add_obstacle(obstacle)
        return obstacle


@dataclass(frozen=True)
class SandTrap:
    """A cove of loose, low-friction sand that a rover drives into and cannot climb out of.

    In the hazard's frame (u along ``yaw_rad``, v to the left, origin at
    ``position_m``) the floor is a channel whose half-width narrows from
    ``mouth_half_width_m`` at the entrance to ``half_width_m`` and ends at a
    back wall whose foot runs through the origin. Walls rise at ``wall_slope_deg``
    to ``wall_height_m``. The surface is a heightfield laid over the terrain
    (it follows the ground's relief), ``floor_height_m`` above it so the rover
    touches sand only.

    Attributes:
        position_m, yaw_rad: pose of the trap (see the module docstring).
        half_width_m: channel half-width at the back wall; a little more than
            half the rover's width, so it cannot turn round.
        mouth_half_width_m: half-width at the entrance, wide enough to enter
            with a lateral offset.
        channel_length_m: length of the channel from its mouth to the back wall.
        wall_slope_deg, wall_height_m: walls the rover cannot climb on sand.
        floor_height_m: sand depth above the terrain at the floor.
        friction: Coulomb coefficient of the sand.
        cell_m: heightfield cell size.
    """

    position_m: tuple[float, float] = (0.0, 0.0)
    yaw_rad: float = 0.0
    half_width_m: float = 0.4
    mouth_half_width_m: float = 0.75
    channel_length_m: float = 1.8
    wall_slope_deg: float = 27.0
    wall_height_m: float = 0.35
    floor_height_m: float = 0.015
    friction: float = 0.35
    cell_m: float = 0.05

    kind = "sand_trap"

    def __post_init__(self) -> None:
        _check_pose(self)
        _check_positive(
            self,
            (
                "half_width_m",
                "mouth_half_width_m",
                "channel_length_m",
                "wall_slope_deg",
                "wall_height_m",
                "floor_height_m",
                "cell_m",
            ),
        )
        if not math.isfinite(self.friction) or self.friction < 0:
            raise ValueError(f"SandTrap.friction must be finite and >= 0, got {self.friction!r}")
        if self.mouth_half_width_m < self.half_width_m:
            raise ValueError(
                f"SandTrap.mouth_half_width_m={self.mouth_half_width_m!r} must be >= "
                f"half_width_m={self.half_width_m!r} (the channel narrows inwards)"
            )
        if self.wall_slope_deg >= 80:
            raise ValueError(f"SandTrap.wall_slope_deg must be below 80, got {self.wall_slope_deg!r}")
        if self.floor_height_m >= self.wall_height_m:
            raise ValueError(
                f"SandTrap.floor_height_m={self.floor_height_m!r} must be below "
                f"wall_height_m={self.wall_height_m!r}"
            )
        # The rover must not be able to climb the walls on this sand.
        if self.friction >= math.tan(math.radians(self.wall_slope_deg)):
            raise ValueError(
                f"SandTrap.friction={self.friction!r} must be below tan(wall_slope_deg) = "
                f"{math.tan(math.radians(self.wall_slope_deg))!r}, or the walls can be climbed"
            )

    @property
    def wall_run_m(self) -> float:
        """Horizontal run of a wall from the floor to the rim."""
        return (self.wall_height_m - self.floor_height_m) / math.tan(math.radians(self.wall_slope_deg))

    @property
    def _extent_local(self) -> tuple[float, float, float]:
        """(u_min, u_max, v_half) of the heightfield in the hazard frame."""
        rim = 0.25  # flat rim beyond the walls, so the wall tops do not end in a cliff
        outer = self.wall_run_m + rim
        return -self.channel_length_m, outer, self.mouth_half_width_m + outer

    @property
    def clear_radius_m(self) -> float:
        """Radius around ``position_m`` to keep free of terrain rocks."""
        u0, u1, vh = self._extent_local
        return math.hypot(max(-u0, u1), vh) + 0.1

    def footprint_m(self) -> tuple[tuple[float, float], ...]:
        u0, u1, vh = self._extent_local
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        center = (
            self.position_m[0] + c * (u0 + u1) / 2,
            self.position_m[1] + s * (u0 + u1) / 2,
        )
        return rectangle_footprint(center, u1 - u0, 2 * vh, self.yaw_rad)

    def local_profile_m(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Sand height above the terrain at hazard-frame points (before rounding)."""
        u = np.asarray(u, dtype=float)
        v = np.asarray(v, dtype=float)
        taper = np.clip(-u / self.channel_length_m, 0.0, 1.0)
        half = self.half_width_m + (self.mouth_half_width_m - self.half_width_m) * taper
        # Distance into a wall: past the channel's side, or past the back wall at u = 0.
        d = np.maximum(np.abs(v) - half, u)
        rise = np.clip(d / self.wall_run_m, 0.0, 1.0)
        return self.floor_height_m + (self.wall_height_m - self.floor_height_m) * rise

    def height_above_ground_m(self, x_m: np.ndarray | float, y_m: np.ndarray | float) -> np.ndarray:
        """Height of the sand's surface above the ground at world points (0 off the trap).

        The unrounded profile of ``local_profile_m``; for maps and height
        patches, which must not call PyBullet.
        """
        u, v = _to_local(self, x_m, y_m)
        u0, u1, vh = self._extent_local
        inside = (u >= u0) & (u <= u1) & (np.abs(v) <= vh)
        return np.where(inside, self.local_profile_m(u, v), 0.0)

    def build(self, sim: Sim, terrain: Terrain, name: str = "hazard") -> Obstacle:
        """Create the trap in ``sim``, register it as ``name`` and record it on ``terrain``."""
        c = sim.client
        u0, u1, vh = self._extent_local
        cell = self.cell_m
        nu = int(math.ceil((u1 - u0) / cell)) + 1
        nv = int(math.ceil(2 * vh / cell)) + 1
        u = u0 + cell * np.arange(nu)
        v = -vh + cell * np.arange(nv)
        uu, vv = np.meshgrid(u, v, indexing="ij")
        profile = self.local_profile_m(uu, vv)
        # Round the wall feet and crests so nothing catches the belly; the
        # smoothing length stays well below the wall run.
        profile = smooth_field(profile, cell, 0.06)
        # The entrance edge meets the ground at floor height, whatever the smoothing did.
        profile[0, :] = np.minimum(profile[0, :], self.local_profile_m(u[0], v))
        profile = np.maximum(profile, self.floor_height_m)
        cy, sy = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        wx = self.position_m[0] + cy * uu - sy * vv
        wy = self.position_m[1] + sy * uu + cy * vv
        heights = profile + terrain.height_at(wx, wy)
        lo, hi = float(heights.min()), float(heights.max())
        shape = c.createCollisionShape(
            c.GEOM_HEIGHTFIELD,
            meshScale=[cell, cell, 1.0],
            heightfieldData=heights.T.ravel().tolist(),
            numHeightfieldRows=nu,
            numHeightfieldColumns=nv,
        )
        uc, vc = (u[0] + u[-1]) / 2, (v[0] + v[-1]) / 2
        body = c.createMultiBody(
            baseMass=0,
            baseCollisionShapeIndex=shape,
            basePosition=(
                self.position_m[0] + cy * uc - sy * vc,
                self.position_m[1] + sy * uc + cy * vc,
                (lo + hi) / 2,
            ),
            baseOrientation=_quat_yaw(self.yaw_rad),
        )
        c.changeDynamics(body, -1, lateralFriction=self.friction)
        c.changeVisualShape(body, -1, rgbaColor=(0.86, 0.74, 0.5, 1.0))
        sim.register(name, body)
        obstacle = Obstacle(
            kind=self.kind,
            center_m=(float(self.position_m[0]), float(self.position_m[1])),
            radius_m=math.hypot(max(-u0, u1), vh),
            height_m=self.wall_height_m,
            footprint_m=self.footprint_m(),
            body_id=body,
            blocking=True,
        )
        terrain.add_obstacle(obstacle)
        return obstacle


Hazard = HighCenteringRidge | SandTrap
