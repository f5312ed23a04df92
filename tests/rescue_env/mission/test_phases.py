"""The mission's vocabulary: str enums that behave as their values, and the derived name tuples."""

from __future__ import annotations

import json
import pickle

import pytest

from rescue_env.mission.observation import obs_component_names
from rescue_env.mission.phases import (
    EVENTS,
    PHASE_INDEX,
    PHASES,
    RESCUE_PHASES,
    ROLE_INDEX,
    ROLES,
    Event,
    MessageKind,
    Phase,
    Role,
)


@pytest.mark.parametrize("enum", [Phase, Role, Event, MessageKind])
def test_members_are_their_values_for_str_format_equality_and_hashing(enum):
    for member in enum:
        assert isinstance(member, str)
        assert str(member) == member.value and f"{member}" == member.value
        assert f"{member:>12}" == f"{member.value:>12}"
        assert member == member.value and hash(member) == hash(member.value)
        assert {member.value: 1}[member] == 1
        assert enum(member.value) is member
        assert json.dumps(member) == json.dumps(member.value)
        assert pickle.loads(pickle.dumps(member)) is member


def test_the_derived_tuples_are_the_plain_names_in_observation_order():
    assert PHASES == (
        "explore",
        "entrapped",
        "sos_sent",
        "approaching",
        "docked",
        "towing",
        "freed",
        "resumed",
        "done",
        "failed",
    )
    assert ROLES == ("explorer", "victim", "rescuer")
    assert EVENTS == (
        "entrapped",
        "sos_sent",
        "sos_received",
        "latched",
        "latch_missed",
        "towing",
        "freed",
        "released",
        "resumed",
        "line_broken",
        "collision",
        "flipped",
        "done",
        "failed",
        "claw_slipped",
        "docking_missed",
        "tow_stalled",
        "hook_switched",
    )
    for names in (PHASES, ROLES, EVENTS, RESCUE_PHASES):
        assert all(type(name) is str for name in names)
    assert PHASE_INDEX == {name: i for i, name in enumerate(PHASES)}
    assert ROLE_INDEX == {name: i for i, name in enumerate(ROLES)}
    # Enum members index the same entries as their names.
    assert PHASE_INDEX[Phase.TOWING] == 5 and ROLE_INDEX[Role.RESCUER] == 2


def test_rescue_phases_run_from_the_sos_to_the_freed_test():
    assert RESCUE_PHASES == ("sos_sent", "approaching", "docked", "towing", "freed")


def test_observation_component_names_keep_their_plain_names():
    names = obs_component_names()
    assert [n for n in names if n.startswith("phase_")] == [f"phase_{p}" for p in PHASES]
    assert [n for n in names if n.startswith("role_")] == ["role_explorer", "role_victim", "role_rescuer"]
