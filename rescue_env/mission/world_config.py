"""The world's knobs a researcher varies: ground, rocks and the hazards' shapes (``MissionConfig.world``).

Every default is the simulation's own (the ground of
:class:`~rescue_env.sim.terrain.TerrainConfig`, the shapes of
:class:`~rescue_env.sim.hazards.HighCenteringRidge` and
:class:`~rescue_env.sim.hazards.SandTrap`), so ``WorldConfig()`` changes
nothing. Where the hazard goes is the layout's (``LayoutConfig``:
``hazard_distance_m``, ``hazard_yaw_jitter_rad``, ``hazard_lateral_offset_m``).

What each knob does to the mission:

* ``ground_friction``: the Coulomb coefficient of the ground (and the sand
  trap's firm rim); rocks keep theirs. Low friction makes the tow's pull and
  the rovers' climbs slip.
* ``rock_density_per_m2``, ``rock_radius_m``, ``rock_protrusion_m``,
  ``boulder_count``, ``boulder_radius_m``, ``boulder_protrusion_m``: the rocky
  ground (the ``rocky`` scenario and hazard scenarios on rocky terrain). The
  lanes' starts, routes and the hazard stay clear of boulders.
* ``ridge_height_m``, ``ridge_half_base_m``, ``ridge_length_m``,
  ``ridge_friction``: the high-centring ledge. Above the rover's ground
  clearance it hangs the belly; lower, the rover drives over it.
* ``trap_depth_m`` (side walls and rim above the sand floor),
  ``trap_bank_height_m`` (the bank at its back, above the ground) and
  ``sand_friction``: the sand hollow. Sand friction must stay below the
  tangent of its slopes, or a rover could climb out alone.

Shapes are checked when the configuration is made: an impossible ridge or
trap raises ``ValueError`` naming the ``WorldConfig`` fields and the
hazard's own complaint.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from detector.validation import checked, non_negative_float, non_negative_int, positive_float, validate_fields
from rescue_env.sim.hazards import HighCenteringRidge, SandTrap
from rescue_env.sim.terrain_config import TerrainConfig, size_range

_TRAP_DEPTH_M = SandTrap.wall_height_m - SandTrap.floor_height_m


@dataclass(frozen=True)
class WorldConfig:
    """Ground, rocks and hazard shapes (see the module docstring); the defaults are the simulation's.

    Attributes:
        ground_friction: Coulomb coefficient of the ground.
        rock_density_per_m2: small rocks per square metre of rocky ground.
        rock_radius_m, rock_protrusion_m: (min, max) radius and height above the ground of a rock.
        boulder_count: boulders on rocky ground.
        boulder_radius_m, boulder_protrusion_m: (min, max) of a boulder.
        ridge_height_m: the ledge's top above the ground.
        ridge_half_base_m: half its width along the route at ground level.
        ridge_length_m: its length across the route.
        ridge_friction: Coulomb coefficient of its rock.
        trap_depth_m: height of the sand trap's rim and side walls above its sand floor.
        trap_bank_height_m: height of the bank at its back above the ground.
        sand_friction: Coulomb coefficient of the trap's sand.
    """

    ground_friction: float = checked(TerrainConfig.friction, non_negative_float)
    rock_density_per_m2: float = checked(TerrainConfig.rock_density_per_m2, non_negative_float)
    rock_radius_m: tuple[float, float] = checked(TerrainConfig.rock_radius_m, size_range)
    rock_protrusion_m: tuple[float, float] = checked(TerrainConfig.rock_protrusion_m, size_range)
    boulder_count: int = checked(TerrainConfig.boulder_count, non_negative_int)
    boulder_radius_m: tuple[float, float] = checked(TerrainConfig.boulder_radius_m, size_range)
    boulder_protrusion_m: tuple[float, float] = checked(TerrainConfig.boulder_protrusion_m, size_range)
    ridge_height_m: float = checked(HighCenteringRidge.height_m, positive_float)
    ridge_half_base_m: float = checked(HighCenteringRidge.half_base_m, positive_float)
    ridge_length_m: float = checked(HighCenteringRidge.length_m, positive_float)
    ridge_friction: float = checked(HighCenteringRidge.friction, non_negative_float)
    trap_depth_m: float = checked(_TRAP_DEPTH_M, positive_float)
    trap_bank_height_m: float = checked(SandTrap.back_wall_height_m, positive_float)
    sand_friction: float = checked(SandTrap.friction, non_negative_float)

    def __post_init__(self) -> None:
        validate_fields(self)
        # Build each hazard once so an impossible shape fails here, naming the knobs, rather than
        # at the first reset that places it.
        for kind, names in (("high_centered", _RIDGE_KNOBS), ("jiggling", _TRAP_KNOBS)):
            try:
                self.hazard(kind, (0.0, 0.0), 0.0)
            except ValueError as error:
                knobs = ", ".join(f"{n}={getattr(self, n)!r}" for n in names)
                raise ValueError(f"WorldConfig: {knobs} make an impossible hazard: {error}") from None

    def hazard(self, kind: str, position_m: tuple[float, float], yaw_rad: float) -> Any:
        """The hazard of ``kind`` (``"high_centered"``, ``"jiggling"``) with this world's shape at a pose."""
        if kind == "high_centered":
            return HighCenteringRidge(
                position_m=position_m,
                yaw_rad=yaw_rad,
                height_m=self.ridge_height_m,
                half_base_m=self.ridge_half_base_m,
                length_m=self.ridge_length_m,
                friction=self.ridge_friction,
            )
        if kind == "jiggling":
            return SandTrap(
                position_m=position_m,
                yaw_rad=yaw_rad,
                floor_height_m=SandTrap.floor_height_m,
                wall_height_m=SandTrap.floor_height_m + self.trap_depth_m,
                back_wall_height_m=self.trap_bank_height_m,
                friction=self.sand_friction,
                rim_friction=self.ground_friction,
            )
        raise ValueError(f"hazard kind must be 'high_centered' or 'jiggling', got {kind!r}")

    def ground(self) -> dict[str, Any]:
        """The :class:`~rescue_env.sim.terrain.TerrainConfig` fields this world sets."""
        return {
            "friction": self.ground_friction,
            "rock_density_per_m2": self.rock_density_per_m2,
            "rock_radius_m": self.rock_radius_m,
            "rock_protrusion_m": self.rock_protrusion_m,
            "boulder_count": self.boulder_count,
            "boulder_radius_m": self.boulder_radius_m,
            "boulder_protrusion_m": self.boulder_protrusion_m,
        }


_RIDGE_KNOBS = ("ridge_height_m", "ridge_half_base_m", "ridge_length_m", "ridge_friction")
_TRAP_KNOBS = ("trap_depth_m", "trap_bank_height_m", "sand_friction", "ground_friction")
