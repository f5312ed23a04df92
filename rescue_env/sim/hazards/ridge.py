"""The high-centring ridge: a flat-topped rock ledge across the route, shorter than the wheelbase."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from detector.validation import checked, non_negative_float, positive_float, validate_fields
from rescue_env.sim.hazards.shapes import ROCK_RGBA, Chain, chain_height, prism_across, static_hull
from rescue_env.sim.hazards.site import HazardSite
from rescue_env.sim.terrain_config import Obstacle, rectangle_footprint

if TYPE_CHECKING:  # for annotations only: the shapes load without PyBullet
    from rescue_env.sim.bullet import Sim
    from rescue_env.sim.terrain import Terrain


@dataclass(frozen=True)
class HighCenteringRidge(HazardSite):
    """A flat-topped rock ledge across the route, shorter than the wheelbase: a high-centring trap.

    Profile along the route (u, the heading of a rover meeting it): a near face
    climbs to a flat top ``height_m`` above the ground and ``top_length_m``
    long, and a steep far face (``far_face_deg``) drops back to the ground. The
    front wheels climb the top and roll off its far edge; the nose drops until
    the belly lands flat on the top. The top being shorter than the wheelbase
    and higher than the ground clearance, every wheel then hangs (by
    ``height_m - ground_clearance_m``): the belly carries the whole weight,
    the wheels spin freely at the commanded speed and the body is still.
    Reversing or rocking cannot help, as no wheel touches anything; a tow that
    drags the belly back off the top frees it (the belly's 0.5 times the
    rock's ``friction`` times the weight, about 13 N for the default rover,
    and with braked wheels the rear ones then drag too).

    The window for ``top_length_m`` is narrow and the defaults sit in its
    middle: short enough that the front wheels drop off before the belly
    catches the near edge (then the rover hangs on that edge with one axle
    loaded and backs off: at ``height_m`` 0.075 that needs less than about
    0.26 m), long enough that the centre of mass then lies over the top
    (the front wheel rolls about 0.1 m over the far edge before the belly
    lands: more than about 0.17 m).

    Attributes:
        position_m: (x, y) of the centre of its footprint on the ground.
        yaw_rad: heading of a rover crossing it (the ledge runs perpendicular).
        height_m: top height above the ground.
        half_base_m: half its width along the route at ground level; with
            ``top_length_m`` and ``far_face_deg`` it sets the near face's
            slope (41 degrees at the defaults).
        length_m: ledge length across the route (wider than the rover).
        friction: Coulomb coefficient of the rock.
        top_length_m: length of the flat top along the route.
        far_face_deg: slope of the far face, at most 90: steep, so that the
            front wheels hang clear of it.
    """

    height_m: float = checked(0.075, positive_float)
    half_base_m: float = checked(0.155, positive_float)
    length_m: float = checked(1.4, positive_float)
    friction: float = checked(0.5, non_negative_float)
    top_length_m: float = checked(0.21, positive_float)
    far_face_deg: float = checked(80.0, positive_float)

    kind: ClassVar[str] = "ridge"

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.far_face_deg > 90:
            raise ValueError(f"HighCenteringRidge.far_face_deg must be at most 90, got {self.far_face_deg!r}")
        if self.near_run_m <= 0:
            raise ValueError(
                f"HighCenteringRidge.half_base_m={self.half_base_m!r} leaves no room for the near face: "
                f"2 * half_base_m must exceed top_length_m={self.top_length_m!r} plus the far face's run "
                f"({self.far_run_m!r} m)"
            )

    @property
    def far_run_m(self) -> float:
        """Horizontal run of the far face at ground level."""
        return self.height_m / math.tan(math.radians(self.far_face_deg))

    @property
    def near_run_m(self) -> float:
        """Horizontal run of the near face at ground level."""
        return 2 * self.half_base_m - self.top_length_m - self.far_run_m

    @property
    def near_face_deg(self) -> float:
        return math.degrees(math.atan2(self.height_m, self.near_run_m))

    @property
    def clear_radius_m(self) -> float:
        """Radius around ``position_m`` to keep free of terrain rocks (and level)."""
        return math.hypot(self.length_m / 2, self.half_base_m) + 0.1

    def footprint_m(self) -> tuple[tuple[float, float], ...]:
        return rectangle_footprint(self.position_m, 2 * self.half_base_m, self.length_m, self.yaw_rad)

    def _chain(self) -> Chain:
        """Top of the cross-section along u, near foot first."""
        hb, h = self.half_base_m, self.height_m
        near_top = -hb + self.near_run_m
        return [(-hb, 0.0), (near_top, h), (near_top + self.top_length_m, h), (hb, 0.0)]

    def height_above_ground_m(self, x_m: np.ndarray | float, y_m: np.ndarray | float) -> np.ndarray:
        """Height (m) of the ledge's surface above the ground at world points (0 off the ledge).

        For maps and height patches, which must not call PyBullet.
        """
        u, v = self.to_local(x_m, y_m)
        z = np.maximum(chain_height(self._chain(), u), 0.0)
        return np.where(np.abs(v) <= self.length_m / 2, z, 0.0)

    def build(self, sim: Sim, terrain: Terrain, name: str = "hazard") -> Obstacle:
        """Create the ledge in ``sim``, register it as ``name`` and record it on ``terrain``."""
        half_len = self.length_m / 2
        obj = prism_across(self._chain(), half_len)
        body = static_hull(
            sim, "ledge", obj, self.ground_position_m(terrain), self.yaw_rad, self.friction, ROCK_RGBA
        )
        sim.register(name, body)
        obstacle = Obstacle(
            kind=self.kind,
            center_m=(float(self.position_m[0]), float(self.position_m[1])),
            radius_m=math.hypot(half_len, self.half_base_m),
            height_m=self.height_m,
            footprint_m=self.footprint_m(),
            body_id=body,
            blocking=True,
        )
        terrain.add_obstacle(obstacle)
        return obstacle
