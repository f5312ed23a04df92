"""The records that cross between the environment and the mission each control step."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rescue_env.mission.phases import Event
from rescue_env.mission.step_io import MissionInputs, MissionStep, TowStatus


def test_tow_status_is_frozen_and_inputs_get_their_own_tow_dict():
    status = TowStatus(True, 12.0, ("latched",), False)
    with pytest.raises(dataclasses.FrozenInstanceError):
        status.latched = False  # type: ignore[misc]
    zeros = np.zeros(2, dtype=bool)
    pose = np.zeros((2, 3))
    a, b = (MissionInputs(0.1, zeros, zeros, zeros, zeros, pose, pose, zeros, zeros) for _ in range(2))
    a.tow["rover_0"] = status
    assert b.tow == {}


def test_a_mission_step_holds_events_as_enum_members():
    step = MissionStep({"rover_0": 0.0}, {"rover_0": [Event.LATCHED]}, False, None, [], [])
    assert step.events["rover_0"] == ["latched"] and str(step.events["rover_0"][0]) == "latched"
