"""Scenario, hazard and terrain kinds: one source of the names, and the ground each scenario gets."""

from __future__ import annotations

import itertools
import subprocess
import sys

import pytest

from rescue_env.sim.scenario_kinds import (
    HAZARD_KINDS,
    SCENARIO_KINDS,
    TERRAIN_KINDS,
    HazardKind,
    Scenario,
    StrEnum,
    TerrainKind,
    mission_terrain_kind,
    parse_scenario,
)


def test_the_names_in_the_papers_order():
    assert SCENARIO_KINDS == ("flat", "rocky", "high_centered", "jiggling")
    assert HAZARD_KINDS == ("high_centered", "jiggling")
    assert TERRAIN_KINDS == ("flat", "rocky")
    assert all(type(name) is str for name in SCENARIO_KINDS + HAZARD_KINDS + TERRAIN_KINDS)


def test_the_data_sets_use_the_same_names():
    from rescue_env.data.scenarios import SCENARIO_NAMES

    assert SCENARIO_NAMES is SCENARIO_KINDS


def test_each_scenario_names_its_hazard_and_default_ground():
    assert [s.hazard_kind for s in Scenario] == [None, None, HazardKind.HIGH_CENTERED, HazardKind.JIGGLING]
    assert [s.default_terrain for s in Scenario] == ["flat", "rocky", "rocky", "rocky"]
    assert all(isinstance(s.default_terrain, TerrainKind) for s in Scenario)


def test_str_enum_members_print_and_compare_as_their_values():
    assert issubclass(Scenario, StrEnum)
    assert str(Scenario.HIGH_CENTERED) == "high_centered" == f"{Scenario.HIGH_CENTERED}"
    assert {"jiggling": 1}[Scenario.JIGGLING] == 1 and HazardKind("jiggling") is HazardKind.JIGGLING


def test_parse_scenario_names_what_was_wrong():
    assert parse_scenario("rocky") is Scenario.ROCKY
    with pytest.raises(ValueError, match=r"reset option 'scenario' must be one of .*'lava'"):
        parse_scenario("lava", "reset option 'scenario'")
    with pytest.raises(ValueError, match="scenario"):
        parse_scenario(3)


def _env_rule(scenario: str, terrain: str | None) -> str:
    """The mission env's reset, as it was written before this function existed."""
    terrain_kind = "flat" if scenario == "flat" else (terrain or "rocky")
    if scenario == "rocky":
        terrain_kind = "rocky"
    return terrain_kind


@pytest.mark.parametrize(
    ("scenario", "terrain"), list(itertools.product(SCENARIO_KINDS, (None, *TERRAIN_KINDS)))
)
def test_mission_terrain_kind_is_the_envs_rule(scenario, terrain):
    assert mission_terrain_kind(scenario, terrain) == _env_rule(scenario, terrain)


def test_mission_terrain_kind_rejects_unknown_grounds_under_a_hazard():
    with pytest.raises(ValueError, match="terrain"):
        mission_terrain_kind("jiggling", "ice")


def test_importing_the_kinds_loads_no_physics():
    code = "import sys, rescue_env.sim.scenario_kinds; print('pybullet' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
