"""The mission configuration: checks, presets resolved once, overrides and the ground a scenario gets."""

from __future__ import annotations

import math
import re

import pytest

from rescue_env.mission.comms import ChannelConfig
from rescue_env.mission.config import (
    DETECTORS,
    FIDELITIES,
    REFERENCE_SENSORS,
    DetectorKind,
    Fidelity,
    MissionConfig,
    ReferenceSensor,
    fidelity_preset,
)
from rescue_env.mission.rules import MissionRules
from rescue_env.sim.physics_config import PhysicsConfig
from rescue_env.sim.rover_config import RoverConfig
from rescue_env.sim.scenario_kinds import TerrainKind
from rescue_env.sim.sensors import EncoderConfig, TrackerConfig


def test_bad_configuration_is_rejected():
    with pytest.raises(ValueError, match="control_rate_hz"):
        MissionConfig(control_rate_hz=30.0)
    with pytest.raises(ValueError, match="reference_sensors"):
        MissionConfig(reference_sensors=("tracker",))
    with pytest.raises(ValueError, match="detector"):
        MissionConfig(detector="oracle")


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("num_rovers", 1),
        ("num_rovers", True),
        ("scenario", "lava"),
        ("terrain", "ice"),
        ("terrain_seed", -1),
        ("victim", "rover_2"),
        ("control_rate_hz", 0.0),
        ("sensor_rate_hz", math.nan),
        ("max_cycles", 0),
        ("fidelity", "ultra"),
        ("reference_sensors", "gps"),
        ("alarm_threshold", 1.0),
        ("alarm_hold_s", -0.1),
        ("height_patch_size", 6),
        ("height_patch_spacing_m", 0.0),
        ("docking_sensor_range_m", -3.0),
        ("settle_s", math.inf),
        ("rules", {"freed_hold_s": 1.0}),
        ("channel", None),
    ],
)
def test_every_error_names_the_field_and_the_value(field, value):
    with pytest.raises(ValueError, match=rf"MissionConfig\.{field}.*{re.escape(repr(value))}"):
        MissionConfig(**{field: value})


def test_the_sensor_rate_must_divide_the_physics_rate():
    with pytest.raises(ValueError, match="sensor_rate_hz"):
        MissionConfig(sensor_rate_hz=30.0)


def test_the_vocabularies_are_str_enums_with_their_tuples():
    assert FIDELITIES == ("default", "fast") and Fidelity.FAST == "fast"
    assert DETECTORS == ("hmm", "paper", "authors") and DetectorKind.HMM == "hmm"
    assert REFERENCE_SENSORS == ("tracker", "vo") and ReferenceSensor.VO == "vo"
    assert MissionConfig(fidelity=Fidelity.FAST, detector=DetectorKind.PAPER).sensor_rate == 50.0


def test_mission_config_resolves_its_presets_once():
    for fidelity in ("default", "fast"):
        cfg = MissionConfig(fidelity=fidelity)
        physics, rover, rate = fidelity_preset(fidelity)
        assert cfg.physics_config == physics and cfg.rover_config == rover and cfg.sensor_rate == rate
        assert cfg.encoder_config == EncoderConfig(rate_hz=rate)
        assert cfg.tracker_config == TrackerConfig(rate_hz=rate)
        assert cfg.physics_config is cfg.physics_config and cfg.rover_config is cfg.rover_config
    cfg = MissionConfig(fidelity="fast").with_overrides(sensor_rate_hz=10.0, rover=RoverConfig())
    assert cfg.sensor_rate == 10.0 and cfg.encoder_config.rate_hz == 10.0
    assert cfg.rover_config == RoverConfig()
    assert MissionConfig(fidelity="fast") == MissionConfig(fidelity="fast")


def test_explicit_sub_configurations_win_over_the_preset():
    physics = PhysicsConfig(rate_hz=400.0)
    encoder = EncoderConfig(rate_hz=100.0)
    cfg = MissionConfig(physics=physics, encoder=encoder, rules=MissionRules(sos_repeat_s=1.0))
    assert cfg.physics_config is physics and cfg.encoder_config is encoder
    assert cfg.tracker_config == TrackerConfig(rate_hz=100.0)
    with pytest.raises(ValueError, match="fidelity"):
        fidelity_preset("ultra")


def test_with_overrides_validates_again_and_rejects_unknown_fields():
    base = MissionConfig()
    cfg = base.with_overrides(num_rovers=3, channel=ChannelConfig(latency_s=0.0))
    assert cfg.agents == ("rover_0", "rover_1", "rover_2") and cfg.channel.latency_s == 0.0
    assert base.num_rovers == 2
    with pytest.raises(ValueError, match="no_such_field"):
        base.with_overrides(no_such_field=3)
    with pytest.raises(ValueError, match="num_rovers"):
        base.with_overrides(num_rovers=1)
    assert base.with_overrides() == base


def test_numbers_are_stored_as_floats_and_lists_of_sensors_are_allowed():
    cfg = MissionConfig(control_rate_hz=10, alarm_hold_s=0, reference_sensors=["tracker", "vo"])
    assert type(cfg.control_rate_hz) is float and type(cfg.alarm_hold_s) is float
    assert cfg.reference_sensors_per_rover == ("tracker", "vo")


@pytest.mark.parametrize(
    ("scenario", "terrain", "expected"),
    [
        ("flat", None, "flat"),
        ("flat", "rocky", "flat"),
        ("rocky", None, "rocky"),
        ("rocky", "flat", "rocky"),
        ("high_centered", None, "rocky"),
        ("high_centered", "flat", "flat"),
        ("jiggling", "rocky", "rocky"),
    ],
)
def test_terrain_kind_is_the_ground_the_env_builds(scenario, terrain, expected):
    kind = MissionConfig(scenario=scenario, terrain=terrain).terrain_kind
    assert kind == expected and isinstance(kind, TerrainKind)
