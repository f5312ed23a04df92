"""The fault schedule: validation naming the field and the value, what is faulty when, and the mission's
answer to a claw that keeps slipping."""

from __future__ import annotations

import re

import pytest

from rescue_env.mission.config import MissionConfig
from rescue_env.mission.faults import FaultConfig
from rescue_env.mission.rules import MissionRules
from rescue_env.mission.step_io import TowStatus
from tests.rescue_env.mission.test_mission import Scripted


def test_a_motor_fault_weakens_one_wheel_of_one_rover_from_its_start():
    faults = FaultConfig(motor_rover="rover_1", motor_wheel="fr", motor_start_s=3.0, motor_strength=0.25)
    assert faults.wheel_strengths("rover_1", 2.9) is None
    assert faults.wheel_strengths("rover_0", 5.0) is None
    assert faults.wheel_strengths("rover_1", 3.0) == (1.0, 0.25, 1.0, 1.0)
    assert FaultConfig().wheel_strengths("rover_0", 1e9) is None  # the default injects nothing


def test_reference_faults_and_the_grip_follow_their_schedules():
    faults = FaultConfig(
        reference_outage_rover="rover_1",
        reference_outage_s=((1.0, 2.0), (5.0, 6.5)),
        reference_noise_burst_rover="rover_0",
        reference_noise_burst_s=((3.0, 4.0),),
        reference_noise_burst_std_mps=0.1,
        tow_slip_start_s=10.0,
        tow_slip_force_limit_n=15.0,
    )
    assert faults.reference_outages(("rover_0", "rover_1")) == ((), ((1.0, 2.0), (5.0, 6.5)))
    assert faults.noise_bursts(("rover_0", "rover_1")) == (((3.0, 4.0),), ())
    assert faults.tow_grip_limit_n(9.9) is None and faults.tow_grip_limit_n(10.0) == 15.0
    assert FaultConfig().tow_grip_limit_n(1e9) is None
    assert FaultConfig().reference_outages(("rover_0",)) == ((),)


@pytest.mark.parametrize(
    "field, value, shown",
    [
        ("motor_rover", "truck_1", "'truck_1'"),
        ("motor_wheel", "middle", "'middle'"),
        ("motor_start_s", -1.0, "-1.0"),
        ("motor_strength", 1.5, "1.5"),
        ("motor_strength", float("nan"), "nan"),
        ("reference_outage_rover", 3, "3"),
        ("reference_outage_s", ((5.0, 2.0),), "(5.0, 2.0)"),
        ("reference_outage_s", ((-1.0, 2.0),), "-1.0"),
        ("reference_outage_s", ((1.0, float("inf")),), "inf"),
        ("reference_outage_s", ((1.0,),), "(1.0,)"),
        ("reference_outage_s", "1-2", "'1-2'"),
        ("reference_noise_burst_rover", "truck", "'truck'"),
        ("reference_noise_burst_s", ((3.0, 3.0),), "(3.0, 3.0)"),
        ("reference_noise_burst_std_mps", -0.1, "-0.1"),
        ("tow_slip_start_s", -2.0, "-2.0"),
        ("tow_slip_force_limit_n", 0.0, "0.0"),
        ("tow_slip_force_limit_n", float("nan"), "nan"),
    ],
)
def test_bad_faults_name_the_field_and_the_value(field, value, shown):
    with pytest.raises(ValueError, match=rf"FaultConfig\.{field}.*got {re.escape(shown)}"):
        FaultConfig(**{field: value})


def test_a_schedule_without_its_rover_or_its_noise_is_rejected():
    with pytest.raises(ValueError, match=r"reference_outage_rover must name the rover.*\(\(1\.0, 2\.0\),\)"):
        FaultConfig(reference_outage_s=((1.0, 2.0),))
    with pytest.raises(ValueError, match="reference_noise_burst_rover must name the rover"):
        FaultConfig(reference_noise_burst_s=((1.0, 2.0),), reference_noise_burst_std_mps=0.1)
    with pytest.raises(ValueError, match=r"reference_noise_burst_std_mps must be > 0.*got 0\.0"):
        FaultConfig(reference_noise_burst_rover="rover_0", reference_noise_burst_s=((1.0, 2.0),))


@pytest.mark.parametrize("field", ["motor_rover", "reference_outage_rover", "reference_noise_burst_rover"])
def test_the_faulty_rover_must_exist(field):
    windows = {
        "reference_outage_rover": {"reference_outage_s": ((1.0, 2.0),)},
        "reference_noise_burst_rover": {
            "reference_noise_burst_s": ((1.0, 2.0),),
            "reference_noise_burst_std_mps": 0.1,
        },
    }.get(field, {})
    with pytest.raises(ValueError, match=rf"faults\.{field} must be one of .*'rover_5'"):
        MissionConfig(faults=FaultConfig(**{field: "rover_5"}, **windows))


def _rescue_in_progress(rules: MissionRules | None = None) -> Scripted:
    s = Scripted(rules=rules)
    s.step(rose=(False, True))
    while s.mission.role[0] != "rescuer":
        s.step()
    return s


def test_a_slipped_claw_sends_the_pair_back_to_approaching_and_a_new_latch_docks_it():
    s = _rescue_in_progress()
    s.step(tow={"rover_0": TowStatus(True, 0.0, ("latched",), False)})
    s.step(tow={"rover_0": TowStatus(True, 20.0, (), False)})
    assert s.mission.phase == ["towing", "towing"]
    r = s.step(tow={"rover_0": TowStatus(False, 0.0, ("claw_slipped",), False)})
    assert s.mission.phase == ["approaching", "approaching"] and not r.terminated
    assert "claw_slipped" in r.events["rover_0"] and "claw_slipped" in r.events["rover_1"]
    s.step(tow={"rover_0": TowStatus(True, 0.0, ("latched",), False)})
    assert s.mission.phase == ["docked", "docked"]


def test_a_claw_that_keeps_slipping_fails_the_rescue_with_a_clear_reason():
    s = _rescue_in_progress(MissionRules(max_claw_slips=2))
    slipped = {"rover_0": TowStatus(False, 0.0, ("claw_slipped",), False)}
    s.step(tow={"rover_0": TowStatus(True, 0.0, ("latched",), False)})
    assert not s.step(tow=slipped).terminated
    s.step(tow={"rover_0": TowStatus(True, 0.0, ("latched",), False)})
    r = s.step(tow=slipped)
    assert r.terminated and r.failure_reason == (
        "claw_slipped: the claw of rover_0 slipped off rover_1 2 times while rover_1 was still entrapped"
    )
    assert s.mission.phase == ["failed", "failed"]
    with pytest.raises(ValueError, match=r"MissionRules\.max_claw_slips.*0"):
        MissionRules(max_claw_slips=0)
