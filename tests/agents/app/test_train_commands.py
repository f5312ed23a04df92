"""``rover-rescue train`` and ``evaluate``: flags reach the config, what is printed, JSON only with --json."""

from __future__ import annotations

import functools
import json

import pytest

from agents.app.cli import main
from agents.app.train_commands import format_report
from agents.training import evaluation
from agents.training import train as training
from agents.training.config import format_noise
from rescue_env.envs.approach import ApproachConfig

QUICK = ApproachConfig.quick()
QUICK_OVERRIDES = {"mission": QUICK.mission, "terrains": QUICK.terrains, "hazard_kinds": QUICK.hazard_kinds}


def _fake_summary(bc: dict | None = None) -> dict:
    return {
        "algo": "ppo",
        "timesteps": 1,
        "wall_time_s": 1.0,
        "env_steps_per_s": 1.0,
        "best_evaluation": None,
        "bc": bc,
        "total_wall_time_s": 1.0,
    }


def test_evaluate_command_runs_with_tiny_episodes(capsys, monkeypatch):
    # The command runs the task itself; here its episodes are the quick ones, 15 steps long.
    quick = functools.partial(evaluation.evaluate, env_overrides={**QUICK_OVERRIDES, "max_steps": 15})
    monkeypatch.setattr(evaluation, "evaluate", quick)
    assert main(["evaluate", "--policy", "learned", "--episodes", "1", "--seed", "7", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)  # --json prints JSON only
    for key in ("success_rate", "mean_time_to_dock_s", "collision_rate", "scripted_success_rate"):
        assert key in report
    assert 0.0 <= report["success_rate"] <= 1.0 and report["episodes"] == 1
    assert "per_episode" not in report


def test_evaluate_command_prints_the_report(capsys, monkeypatch):
    seen = {}

    def fake_evaluate(**kwargs):
        seen.update(kwargs)
        return {"policy": "scripted", "episodes": 2, "seed": 4, "per_episode": {}, **_FIGURES}

    monkeypatch.setattr(evaluation, "evaluate", fake_evaluate)
    assert main(["evaluate", "--policy", "scripted", "--episodes", "2", "--seed", "4", "--workers", "2"]) == 0
    assert seen == {"policy": "scripted", "episodes": 2, "seed": 4, "workers": 2}
    assert (
        capsys.readouterr().out
        == format_report({"policy": "scripted", "episodes": 2, "seed": 4, **_FIGURES}) + "\n"
    )


_FIGURES = {
    "success_rate": 0.5,
    "mean_time_to_dock_s": None,
    "collision_rate": 0.0,
    "scripted_success_rate": 1.0,
    "scripted_mean_time_to_dock_s": 40.25,
    "scripted_collision_rate": 0.0,
}


def test_report_text():
    assert format_report({"policy": "learned", "episodes": 2, "seed": 4, **_FIGURES}).splitlines() == [
        "policy learned on 2 seeds from 4:",
        "  success_rate          0.50",
        "  mean_time_to_dock_s   n/a",
        "  collision_rate        0.00",
        "scripted rescuer on the same seeds:",
        "  scripted_success_rate 1.00",
        "  mean_time_to_dock_s   40.25 s",
        "  collision_rate        0.00",
    ]


def test_train_command_flags_flow_into_the_config(monkeypatch):
    seen = {}

    def fake_train(config):
        seen["config"] = config
        return _fake_summary()

    monkeypatch.setattr(training, "train", fake_train)
    assert main(["train", "--bc-episodes", "60", "--bc-noise", "0.1", "--timesteps", "1000"]) == 0
    config = seen["config"]
    assert config.bc_episodes == 60 and config.bc_noise == 0.1 and config.timesteps == 1000
    assert main(["train", "--timesteps", "1000"]) == 0
    assert seen["config"].bc_episodes == 0
    assert main(["train", "--bc-episodes", "4", "--bc-noise", "0.2,0.3", "--timesteps", "1000"]) == 0
    assert seen["config"].bc_noise == (0.2, 0.3)
    assert format_noise(seen["config"].bc_noise) == "0.2,0.3"
    with pytest.raises(SystemExit):
        main(["train", "--bc-noise", "0.2,x"])


def test_train_command_prints_the_run_and_the_warm_start(capsys, monkeypatch):
    bc = {"kept_episodes": 3, "samples": 120, "held_out": {"success_rate": 0.25}}
    monkeypatch.setattr(training, "train", lambda config: _fake_summary(bc))
    assert main(["train", "--bc-episodes", "4", "--timesteps", "1000", "--out", "out/x"]) == 0
    assert capsys.readouterr().out.splitlines() == [
        "trained ppo for 1 steps in 1 s (1 steps/s); best held-out success nan; outputs in out/x",
        "behaviour cloning from 3 scripted episodes (120 samples): held-out success 0.25 before "
        "fine-tuning; 1 s in total",
    ]
