"""The sand trap: a hollow of loose sand behind a firm rock rim, easy to drop into and impossible
to climb out of alone."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from detector.validation import checked, float_in, non_negative_float, positive_float, validate_fields
from rescue_env.sim.hazards.shapes import (
    ROCK_RGBA,
    SAND_RGBA,
    SINK_M,
    Chain,
    chain_height,
    prism_across,
    prism_obj,
    section,
    static_hull,
)
from rescue_env.sim.hazards.site import HazardSite
from rescue_env.sim.terrain_config import Obstacle, TerrainConfig, rectangle_footprint

if TYPE_CHECKING:  # for annotations only: the shapes load without PyBullet
    from rescue_env.sim.bullet import Sim
    from rescue_env.sim.terrain import Terrain

#: Slope of the sand walls' outer faces: loose sand's angle of repose.
SAND_REPOSE_DEG = 30.0
#: Steepest slope a sand face may be given (deg): steeper faces are not sand.
MAX_SAND_SLOPE_DEG = 85.0

_slope = float_in(0.0, MAX_SAND_SLOPE_DEG, closed=False)


def _repose_run(height_m: float) -> float:
    """Horizontal run of a sand face of this height at the angle of repose."""
    return height_m / math.tan(math.radians(SAND_REPOSE_DEG))


@dataclass(frozen=True)
class SandTrap(HazardSite):
    """A hollow of loose sand behind a firm rock rim: easy to drop into, impossible to climb out of alone.

    In the hazard's frame (u along ``yaw_rad``, v to the left, origin at
    ``position_m``, the foot of the back wall on the centre line), heights above
    the ground:

    * from the mouth at ``u = -channel_length_m`` a firm rock ramp (the rim,
      ``rim_friction``) climbs to ``wall_height_m`` and runs flat for
      ``rim_width_m``, followed by ``lip_top_m`` of sand at the same height;
    * there a lip of loose sand drops at ``lip_slope_deg`` to the sand floor,
      ``floor_height_m`` high and ``floor_length_m`` long, whose half-width
      narrows from ``mouth_half_width_m`` at the lip to ``half_width_m`` at
      the back (straight at the defaults);
    * sand side walls (``wall_slope_deg``, ``wall_height_m``, ``wall_top_m``
      flat on top) and a steep sand bank at the back (``back_wall_slope_deg``,
      ``back_wall_height_m``, taller than a wheel so no wheel reaches its
      edge) close the floor; their outer faces fall at sand's angle of repose.

    The rover climbs the firm ramp and drops over the lip; if its belly
    touches the edge it slides over on the sand strip (on bare rock it could
    hang there). On the floor its wheels carry it, at sand's traction:
    ``friction`` times the tyre's. The floor is as long as the rover, so
    pressed against the bank it has its rear wheels at the lip and no free
    play: the first motion a tow gives it is up the lip. Pushing into the
    bank, its wheels spin and their staggered lugs make the body jiggle, which
    the sand's soft, damped contact (``sand_stiffness_n_per_m``,
    ``sand_damping_n_s_per_m``: a few millimetres of sinkage under a wheel)
    keeps moderate, as loose sand does. It cannot climb any way out: a wheel
    pressed against a lip of slope ``a`` rises only if the other axle pushes
    it with about ``tan(a - atan(mu))`` times its load, and on sand that axle
    pushes with ``mu`` times its own (0.84 against 0.25 at the defaults). A
    tow needs no traction: pulled back at its rear hook with its wheels free
    or helping in reverse, the rover rides up the lip with a few tens of
    newtons (braked, its wheels slide and need more). The rescuer stands on
    the firm rim behind, close enough to hook the rear, with a rock grip for
    its pull.

    Attributes:
        position_m, yaw_rad: pose of the trap (see above).
        half_width_m: floor half-width at the back; a little more than half
            the rover's width, so it cannot turn round.
        mouth_half_width_m: floor half-width at the entry lip (>= half_width_m;
            the side walls are lofted between the two, exact when equal).
        channel_length_m: from the mouth (foot of the rim ramp) to the back
            bank; the ramp takes what the rim, sand strip, lip and floor leave.
        wall_slope_deg, wall_height_m: the side walls' slope and the height of
            the rim and side walls above the ground.
        floor_height_m: height of the sand floor above the ground: a few
            centimetres, so the ground under it stays out of contact reach.
        friction: Coulomb coefficient of the sand; below the tangent of every
            sand slope, or the rover could climb it.
        floor_length_m: floor length from the lip's foot to the back bank:
            the rover's length between its nose on the bank and its rear wheels
            on the lip.
        rim_width_m: flat length of the rock rim.
        lip_top_m: strip of sand at rim height between the rock and the lip.
        wall_top_m: flat top of the sand walls.
        lip_slope_deg: slope of the entry lip.
        back_wall_height_m, back_wall_slope_deg: the bank at the back.
        rim_friction: Coulomb coefficient of the rock rim (the terrain's).
        sand_stiffness_n_per_m, sand_damping_n_s_per_m: the sand's contact
            (PyBullet's ``contactStiffness``/``contactDamping``).

    Slopes are in degrees, strictly between 0 and ``MAX_SAND_SLOPE_DEG``.
    """

    half_width_m: float = checked(0.4, positive_float)
    mouth_half_width_m: float = checked(0.4, positive_float)
    channel_length_m: float = checked(1.9, positive_float)
    wall_slope_deg: float = checked(50.0, _slope)
    wall_height_m: float = checked(0.10, positive_float)
    floor_height_m: float = checked(0.03, positive_float)
    friction: float = checked(0.25, non_negative_float)
    floor_length_m: float = checked(0.72, positive_float)
    rim_width_m: float = checked(0.5, positive_float)
    lip_top_m: float = checked(0.05, positive_float)
    wall_top_m: float = checked(0.2, positive_float)
    lip_slope_deg: float = checked(50.0, _slope)
    back_wall_height_m: float = checked(0.25, positive_float)
    back_wall_slope_deg: float = checked(80.0, _slope)
    rim_friction: float = checked(TerrainConfig.friction, non_negative_float)
    sand_stiffness_n_per_m: float = checked(2000.0, positive_float)
    sand_damping_n_s_per_m: float = checked(300.0, positive_float)

    kind: ClassVar[str] = "sand_trap"
    has_profile: ClassVar[bool] = True

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.mouth_half_width_m < self.half_width_m:
            raise ValueError(
                f"SandTrap.mouth_half_width_m={self.mouth_half_width_m!r} must be >= "
                f"half_width_m={self.half_width_m!r} (the channel narrows inwards)"
            )
        for name in ("wall_height_m", "back_wall_height_m"):
            if self.floor_height_m >= getattr(self, name):
                raise ValueError(
                    f"SandTrap.floor_height_m={self.floor_height_m!r} must be below "
                    f"{name}={getattr(self, name)!r}"
                )
        # The rover must not be able to climb the lips and walls on this sand.
        steepest = min(self.wall_slope_deg, self.lip_slope_deg, self.back_wall_slope_deg)
        if self.friction >= math.tan(math.radians(steepest)):
            raise ValueError(
                f"SandTrap.friction={self.friction!r} must be below the tangent of the wall and lip slopes "
                f"({math.tan(math.radians(steepest))!r}), or they can be climbed"
            )
        if self.ramp_run_m <= 0:
            raise ValueError(
                f"SandTrap.channel_length_m={self.channel_length_m!r} leaves no room for the rim ramp: it "
                f"must exceed floor_length_m + lip run + lip_top_m + rim_width_m = "
                f"{self.channel_length_m - self.ramp_run_m!r}"
            )

    # -- geometry ---------------------------------------------------------------------------------

    @property
    def wall_run_m(self) -> float:
        """Horizontal run of a side wall from the floor to its top."""
        return (self.wall_height_m - self.floor_height_m) / math.tan(math.radians(self.wall_slope_deg))

    @property
    def lip_run_m(self) -> float:
        """Horizontal run of the entry lip from the floor to the rim."""
        return (self.wall_height_m - self.floor_height_m) / math.tan(math.radians(self.lip_slope_deg))

    @property
    def ramp_run_m(self) -> float:
        """Horizontal run of the firm ramp from the mouth to the rim top."""
        used = self.floor_length_m + self.lip_run_m + self.lip_top_m + self.rim_width_m
        return self.channel_length_m - used

    def _u_chains(self) -> dict[str, Chain]:
        """Top chains (u, height) of the parts that span the trap's width: rim, lip, back bank."""
        f, h, hb = self.floor_height_m, self.wall_height_m, self.back_wall_height_m
        lip_foot = -self.floor_length_m
        lip_top = lip_foot - self.lip_run_m
        rock_edge = lip_top - self.lip_top_m
        rim_top = rock_edge - self.rim_width_m
        bank_top = (hb - f) / math.tan(math.radians(self.back_wall_slope_deg))
        bank_end = bank_top + self.wall_top_m
        return {
            "rim": [(-self.channel_length_m, 0.0), (rim_top, h), (rock_edge, h)],
            "lip": [(rock_edge, h), (lip_top, h), (lip_foot, f)],
            "back": [(0.0, f), (bank_top, hb), (bank_end, hb), (bank_end + _repose_run(hb), 0.0)],
        }

    def _side_chain(self, half_m: float) -> Chain:
        """Top chain (|v|, height) of a side wall whose foot is at ``half_m``."""
        f, h = self.floor_height_m, self.wall_height_m
        top = half_m + self.wall_run_m
        return [(half_m, f), (top, h), (top + self.wall_top_m, h), (self._v_half, 0.0)]

    @property
    def _v_half(self) -> float:
        return self.mouth_half_width_m + self.wall_run_m + self.wall_top_m + _repose_run(self.wall_height_m)

    @property
    def _extent_local(self) -> tuple[float, float, float]:
        """(u_min, u_max, v_half) of the trap in the hazard frame."""
        return -self.channel_length_m, self._u_chains()["back"][-1][0], self._v_half

    @property
    def clear_radius_m(self) -> float:
        """Radius around ``position_m`` to keep free of terrain rocks (and level)."""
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

    def _half_width(self, u: np.ndarray) -> np.ndarray:
        taper = np.clip(-u / self.floor_length_m, 0.0, 1.0)
        return self.half_width_m + (self.mouth_half_width_m - self.half_width_m) * taper

    def local_profile_m(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Surface height above the ground at hazard-frame points: the top of whichever solid is highest.

        0 outside the trap. Exact for a straight channel; with a taper the
        side walls' hull bends slightly between their end sections.
        """
        u = np.asarray(u, dtype=float)
        v = np.abs(np.asarray(v, dtype=float))
        u0, u1, vh = self._extent_local
        z = np.full(np.broadcast_shapes(u.shape, v.shape), -np.inf)
        for chain in self._u_chains().values():
            z = np.maximum(z, chain_height(chain, u))
        half = self._half_width(u)
        on_floor = (u >= -self.floor_length_m) & (u <= 0.0) & (v <= half)
        z = np.maximum(z, np.where(on_floor, self.floor_height_m, -np.inf))
        # The side walls' chain moves with the floor's half-width; its outer foot stays at vh.
        f, h, run, top = self.floor_height_m, self.wall_height_m, self.wall_run_m, self.wall_top_m
        w = v - half
        outer = h * (vh - v) / np.maximum(vh - half - run - top, 1e-9)
        wall = np.where(w < run, f + (h - f) * w / run, np.where(w < run + top, h, outer))
        wall = np.where((v >= half) & (v <= vh), wall, -np.inf)
        along = (u >= self._u_chains()["lip"][0][0]) & (u <= 0.0)
        z = np.maximum(z, np.where(along, wall, -np.inf))
        inside = (u >= u0) & (u <= u1) & (v <= vh)
        return np.where(inside, np.maximum(z, 0.0), 0.0)

    def height_above_ground_m(self, x_m: np.ndarray | float, y_m: np.ndarray | float) -> np.ndarray:
        """Height (m) of the trap's surface above the ground at world points (0 off the trap).

        The profile of ``local_profile_m``; for maps, which must not call
        PyBullet. Raises ``ValueError`` on non-finite points.
        """
        u, v = self.to_local(x_m, y_m)
        return self.local_profile_m(u, v)

    @functools.cached_property
    def _profile_frame(self) -> tuple[float, float, float, float, float, float, float]:
        """(cos yaw, sin yaw, x0, y0, u_min, u_max, v_half): the constants of :meth:`profile_at`."""
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        x0, y0 = self.position_m
        u0, u1, vh = self._extent_local
        return c, s, x0, y0, u0, u1, vh

    def profile_at(self, x_m: np.ndarray | float, y_m: np.ndarray | float) -> np.ndarray:
        """Height (m) of the trap's surface above the local ground at world points; 0 off its footprint.

        :meth:`height_above_ground_m` for the height patch's hot loop: the
        points (finite, one shape, checked by the caller) are put in the
        hazard frame with constants computed once, and the profile is
        evaluated only inside the trap's rectangle, where it is not 0.
        """
        c, s, x0, y0, u0, u1, vh = self._profile_frame
        x = np.asarray(x_m, dtype=float)
        y = np.asarray(y_m, dtype=float)
        u = c * (x - x0) + s * (y - y0)
        v = -s * (x - x0) + c * (y - y0)
        inside = (u >= u0) & (u <= u1) & (np.abs(v) <= vh)
        out = np.zeros(inside.shape)
        if inside.any():
            out[inside] = self.local_profile_m(u[inside], v[inside])
        return out

    def _solids(self) -> list[tuple[str, str, bool]]:
        """(part name, .obj text, is sand) of each convex solid, in the hazard frame."""
        u0, u1, vh = self._extent_local
        chains = self._u_chains()

        solids = [
            ("rim", prism_across(chains["rim"], vh), False),
            ("lip", prism_across(chains["lip"], vh), True),
        ]
        solids.append(("back", prism_across(chains["back"], vh), True))
        lip_foot, z0 = -self.floor_length_m, -SINK_M
        hm, hb = self.mouth_half_width_m, self.half_width_m
        f = self.floor_height_m
        floor = prism_obj(
            (
                [(lip_foot, -hm, z0), (lip_foot, hm, z0), (lip_foot, hm, f), (lip_foot, -hm, f)],
                [(0.0, -hb, z0), (0.0, hb, z0), (0.0, hb, f), (0.0, -hb, f)],
            )
        )
        solids.append(("floor", floor, True))
        u_start = chains["lip"][0][0]
        for side in (-1.0, 1.0):
            ends = []
            for u, half in ((u_start, hm), (0.0, hb)):
                ends.append([(u, side * w, z) for w, z in section(self._side_chain(half))])
            solids.append((f"side{int(side):+d}", prism_obj((ends[0], ends[1])), True))
        return solids

    def build(self, sim: Sim, terrain: Terrain, name: str = "hazard") -> Obstacle:
        """Create the trap in ``sim`` and record it on ``terrain``.

        The floor is registered as ``name`` (the obstacle's body); the other
        parts as ``name/rim``, ``name/lip``, ``name/back``, ``name/side-1``,
        ``name/side+1``.
        """
        pos = self.ground_position_m(terrain)
        body = -1
        for part, obj, sand in self._solids():
            friction = self.friction if sand else self.rim_friction
            rgba = SAND_RGBA if sand else ROCK_RGBA
            part_body = static_hull(sim, f"trap_{part}", obj, pos, self.yaw_rad, friction, rgba)
            if sand:
                # Loose sand gives: a soft, damped contact absorbs the lugs' kicks.
                sim.change_dynamics(
                    part_body,
                    -1,
                    contactStiffness=self.sand_stiffness_n_per_m,
                    contactDamping=self.sand_damping_n_s_per_m,
                )
            if part == "floor":
                body = sim.register(name, part_body)
            else:
                sim.register(f"{name}/{part}", part_body)
        u0, u1, vh = self._extent_local
        obstacle = Obstacle(
            kind=self.kind,
            center_m=(float(self.position_m[0]), float(self.position_m[1])),
            radius_m=math.hypot(max(-u0, u1), vh),
            height_m=max(self.wall_height_m, self.back_wall_height_m),
            footprint_m=self.footprint_m(),
            body_id=body,
            blocking=True,
        )
        terrain.add_obstacle(obstacle)
        return obstacle
