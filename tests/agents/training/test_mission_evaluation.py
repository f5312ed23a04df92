"""``evaluate --task mission``: the scripted team frees the victim; bad policies are named."""

from __future__ import annotations

import sys

import pytest

from agents.app.cli import main
from agents.training.mission_evaluation import evaluate_mission, format_mission_report, team_factory


def test_the_scripted_team_frees_the_victim():
    report = evaluate_mission("scripted", episodes=1, seed=3, scenarios=("high_centered",), fidelity="fast")
    figures = report["scenarios"]["high_centered"]
    assert figures["success_rate"] == 1.0 and figures["freed_rate"] == 1.0 and figures["false_sos"] == 0
    assert figures["median_time_to_free_s"] > 0 and report["per_episode"][0]["seed"] == 3
    assert "high_centered" in format_mission_report(report)


def test_a_policy_that_is_neither_scripted_nor_a_run_folder_is_named(tmp_path):
    with pytest.raises(ValueError, match="nothing_here"):
        team_factory(str(tmp_path / "nothing_here"))


def test_an_rllib_folder_without_ray_is_one_line(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)
    monkeypatch.setitem(sys.modules, "ray.rllib", None)
    monkeypatch.setitem(sys.modules, "ray.rllib.core.rl_module.rl_module", None)
    (tmp_path / "checkpoint").mkdir()
    (tmp_path / "checkpoint" / "algorithm_state.pkl").write_bytes(b"")
    assert main(["evaluate", "--task", "mission", "--policy", str(tmp_path), "--episodes", "1"]) == 2
    assert "needs Ray RLlib" in capsys.readouterr().err
