"""The names of scenarios, hazards and grounds, shared by the mission and the recorded data sets.

Pure Python (no PyBullet, no numpy), so the pure mission logic and the
data-set definitions can both import it.

* :class:`Scenario`: ``flat`` (flat ground, no hazard: a false-alarm check),
  ``rocky`` (rocky ground, no hazard), ``high_centered`` (a ridge that
  high-centres the victim, belly on the crest) and ``jiggling`` (a sand trap
  where the victim's wheels dig and the body rocks without progress), in the
  paper's order of data sets.
* :class:`HazardKind`: the hazard a scenario places on the victim's route.
* :class:`TerrainKind`: the ground, ``flat`` (a plane at z = 0) or ``rocky``.

Every kind is a :class:`StrEnum`: members compare and hash equal to their
values, and ``str()`` / f-strings give the bare value, so code and files that
hold plain strings keep working.
"""

from __future__ import annotations

from enum import Enum

__all__ = [
    "HAZARD_KINDS",
    "SCENARIO_KINDS",
    "TERRAIN_KINDS",
    "HazardKind",
    "Scenario",
    "StrEnum",
    "TerrainKind",
    "mission_terrain_kind",
    "parse_scenario",
]


class StrEnum(str, Enum):
    """A string enum whose ``str()`` and ``format()`` are its value, on every supported Python.

    ``enum.StrEnum`` does the same from Python 3.11 on; this one also runs on 3.10.
    """

    # The member is a str holding its value: str's own methods give the value (what
    # enum.StrEnum does), without a Python-level call for every str() of a phase in the env's infos.
    __str__ = str.__str__
    __format__ = str.__format__


class TerrainKind(StrEnum):
    FLAT = "flat"
    ROCKY = "rocky"


class HazardKind(StrEnum):
    HIGH_CENTERED = "high_centered"
    JIGGLING = "jiggling"


class Scenario(StrEnum):
    FLAT = "flat"
    ROCKY = "rocky"
    HIGH_CENTERED = "high_centered"
    JIGGLING = "jiggling"

    @property
    def hazard_kind(self) -> HazardKind | None:
        """The hazard placed on the victim's route, or ``None`` for a scenario without one."""
        return _HAZARD_OF.get(self)

    @property
    def default_terrain(self) -> TerrainKind:
        """The ground a mission builds for this scenario when no terrain is configured."""
        return TerrainKind.FLAT if self is Scenario.FLAT else TerrainKind.ROCKY


_HAZARD_OF = {
    Scenario.HIGH_CENTERED: HazardKind.HIGH_CENTERED,
    Scenario.JIGGLING: HazardKind.JIGGLING,
}

#: Scenario names, in the paper's order of data sets.
SCENARIO_KINDS: tuple[str, ...] = tuple(s.value for s in Scenario)
#: Scenario names that place a hazard on the victim's route (the hazard kind has the same name).
HAZARD_KINDS: tuple[str, ...] = tuple(h.value for h in HazardKind)
TERRAIN_KINDS: tuple[str, ...] = tuple(k.value for k in TerrainKind)


def parse_scenario(value: object, what: str = "scenario") -> Scenario:
    """``value`` as a :class:`Scenario`, or ``ValueError`` naming ``what`` and the value."""
    if isinstance(value, str) and value in SCENARIO_KINDS:
        return Scenario(value)
    raise ValueError(f"{what} must be one of {SCENARIO_KINDS}, got {value!r}")


def mission_terrain_kind(scenario: object, terrain: object = None) -> TerrainKind:
    """The ground a mission builds for ``scenario`` when configured with ``terrain``.

    A scenario without a hazard *is* its ground (``flat`` or ``rocky``,
    whatever ``terrain`` says); under a hazard the ground is ``terrain``, or
    rocky when ``terrain`` is ``None``.
    """
    kind = parse_scenario(scenario)
    if kind.hazard_kind is None or terrain is None:
        return kind.default_terrain
    if not isinstance(terrain, str) or terrain not in TERRAIN_KINDS:
        raise ValueError(f"terrain must be None or one of {TERRAIN_KINDS}, got {terrain!r}")
    return TerrainKind(terrain)
