"""``--set FIELD=VALUE``: parsing, dotted nesting, validation and the CLI's one error line."""

from __future__ import annotations

import subprocess
import sys

import pytest

from agents.app.settings import mission_settings, parse_value
from rescue_env.mission.config import MissionConfig


@pytest.mark.parametrize(
    "text, value",
    [("0.6", 0.6), ("3", 3), ("None", None), ("TRUE", True), ("((0, 10),)", ((0, 10),)), ("rear", "rear")],
)
def test_values_are_literals_or_strings(text, value):
    assert parse_value(text) == value


def test_dotted_settings_rebuild_the_nested_configurations():
    kwargs = mission_settings(
        [
            "channel.drop_probability=0.6",
            "layout.hazard_yaw_jitter_rad=0.6",
            "world.ridge_height_m=0.1",
            "tow.winch_force_limit_n=70",
            "max_cycles=50",
            "max_cycles=60",  # the later one wins
        ],
        scenario="jiggling",
    )
    cfg = MissionConfig(**kwargs)
    assert cfg.scenario == "jiggling"
    assert cfg.channel.drop_probability == 0.6 and cfg.channel.latency_s == MissionConfig().channel.latency_s
    assert cfg.layout.hazard_yaw_jitter_rad == 0.6
    assert cfg.world.ridge_height_m == 0.1
    assert cfg.tow.winch_force_limit_n == 70.0
    assert cfg.max_cycles == 60
    assert set(kwargs) == {"scenario", "channel", "layout", "world", "tow", "max_cycles"}


def test_a_preset_field_starts_from_the_preset_in_force():
    cfg = MissionConfig(**mission_settings(["physics.solver_iterations=7"], fidelity="fast"))
    fast = MissionConfig(fidelity="fast").physics_config
    assert cfg.physics_config.solver_iterations == 7
    assert cfg.physics_config.rate_hz == fast.rate_hz


@pytest.mark.parametrize(
    "item, message",
    [
        ("chanel.latency_s=1", "MissionConfig has no field 'chanel'"),
        ("channel.foo=1", "ChannelConfig has no field 'foo'"),
        ("channel.drop_probability=2", r"ChannelConfig.drop_probability must lie in \[0, 1\]"),
        ("max_cycles", "expected FIELD=VALUE"),
        ("num_rovers.x=3", "MissionConfig.num_rovers is not a configuration"),
        ("world.sand_friction=5", "sand_friction=5.0"),
    ],
)
def test_bad_settings_are_refused_naming_the_setting(item, message):
    with pytest.raises(ValueError, match=message):
        mission_settings([item])


def test_the_cli_turns_a_bad_setting_into_one_line_and_status_2(tmp_path):
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "agents.app.cli",
            "demo",
            "--no-video",
            "--out",
            str(tmp_path),
            "--set",
            "channel.drop_probability=2",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 2, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert lines == [
        "rover-rescue: error: --set channel.drop_probability=2: ChannelConfig.drop_probability "
        "must lie in [0, 1], got 2.0"
    ], lines
    assert list(tmp_path.iterdir()) == []


def test_evaluate_applies_settings_to_the_mission_task_only(capsys):
    import json

    from agents.app.cli import main

    code = main(
        ["evaluate", "--task", "mission", "--policy", "scripted", "--episodes", "1", "--fidelity", "fast"]
        + ["--set", "max_cycles=20", "--set", "world.ridge_height_m=0.05", "--json"]
    )
    report = json.loads(capsys.readouterr().out)
    assert code == 0
    assert report["mission_overrides"]["max_cycles"] == "20"
    assert "ridge_height_m=0.05" in report["mission_overrides"]["world"]
    # 2 s of mission: nobody is freed, and the cap is the one set.
    assert all(s["success_rate"] == 0.0 for s in report["scenarios"].values())
    assert main(["evaluate", "--task", "goal", "--set", "max_cycles=20"]) == 2
    assert "--set applies to --task mission" in capsys.readouterr().err


def test_settings_apply_together_in_any_order():
    kwargs = mission_settings(["rules.designated_rescuer=rover_2", "num_rovers=3"])
    assert MissionConfig(**kwargs).rules.designated_rescuer == "rover_2"
    # Each alone would break LayoutConfig's loop_width_m < lane_spacing_m on the way.
    kwargs = mission_settings(["layout.loop_width_m=6.0", "layout.lane_spacing_m=8.0"])
    assert MissionConfig(**kwargs).layout.loop_width_m == 6.0
    with pytest.raises(ValueError, match="set whole and field by field"):
        mission_settings(["channel=None", "channel.latency_s=1"])
    with pytest.raises(ValueError, match="designated_rescuer must be one of"):
        mission_settings(["rules.designated_rescuer=rover_2"])
