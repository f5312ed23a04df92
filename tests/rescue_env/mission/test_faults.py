"""The fault schedule: validation naming the field, and which wheel is weak when."""

from __future__ import annotations

import pytest

from rescue_env.mission.config import MissionConfig
from rescue_env.mission.faults import FaultConfig


def test_a_motor_fault_weakens_one_wheel_of_one_rover_from_its_start():
    faults = FaultConfig(motor_rover="rover_1", motor_wheel="fr", motor_start_s=3.0, motor_strength=0.25)
    assert faults.wheel_strengths("rover_1", 2.9) is None
    assert faults.wheel_strengths("rover_0", 5.0) is None
    assert faults.wheel_strengths("rover_1", 3.0) == (1.0, 0.25, 1.0, 1.0)
    assert FaultConfig().wheel_strengths("rover_0", 1e9) is None  # the default injects nothing


@pytest.mark.parametrize(
    "field, value",
    [
        ("motor_rover", "truck_1"),
        ("motor_wheel", "middle"),
        ("motor_start_s", -1.0),
        ("motor_strength", 1.5),
        ("motor_strength", float("nan")),
    ],
)
def test_bad_faults_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        FaultConfig(**{field: value})


def test_the_faulty_rover_must_exist():
    with pytest.raises(ValueError, match="faults.motor_rover"):
        MissionConfig(faults=FaultConfig(motor_rover="rover_5"))
