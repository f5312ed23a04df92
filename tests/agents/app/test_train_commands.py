"""``rover-rescue train`` and ``evaluate``: flags reach the config, the recorded command rebuilds it, a tiny
goal-task run from the command line, what is printed, JSON only with --json."""

from __future__ import annotations

import functools
import json
import shlex

import pytest

from agents.app.cli import build_parser, main
from agents.app.train_commands import format_report, train_config_from_args
from agents.training import evaluation, goal_evaluation
from agents.training import train as training
from agents.training.config import ALGORITHM_DEFAULTS, Algorithm, Task, TrainConfig, format_noise
from agents.training.run_record import command_line
from rescue_env.envs.approach import ApproachConfig
from rescue_env.envs.approach_goal import ApproachGoalConfig

QUICK = ApproachConfig.quick()
QUICK_OVERRIDES = {"mission": QUICK.mission, "terrains": QUICK.terrains, "hazard_kinds": QUICK.hazard_kinds}
GOAL_QUICK = ApproachGoalConfig.quick()
GOAL_QUICK_OVERRIDES = {
    **{name: getattr(GOAL_QUICK, name) for name in ("mission", "terrains", "hazard_kinds", "victims")},
    "max_steps": 10,
}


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
    argv = [
        "evaluate",
        "--task",
        "approach",
        "--policy",
        "learned",
        "--episodes",
        "1",
        "--seed",
        "7",
        "--json",
    ]
    assert main(argv) == 0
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
    argv = ["evaluate", "--task", "approach", "--policy", "scripted", "--episodes", "2", "--seed", "4"]
    assert main([*argv, "--workers", "2"]) == 0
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


def test_train_command_defaults_to_the_goal_task_and_takes_the_off_policy_settings(monkeypatch):
    seen = {}
    monkeypatch.setattr(
        training, "train", lambda config: seen.setdefault("config", config) and _fake_summary()
    )
    argv = [
        "train",
        "--algo",
        "tqc",
        "--her",
        "--learning-rate",
        "0.002",
        "--batch-size",
        "64",
        "--gamma",
        "0.95",
    ]
    argv += ["--net-arch", "128,64", "--ent-coef", "auto_0.1", "--tau", "0.01", "--buffer-size", "5000"]
    argv += ["--learning-starts", "100", "--train-freq", "2", "--gradient-steps", "-1", "--max-steps", "80"]
    argv += [
        "--n-sampled-goal",
        "6",
        "--goal-selection-strategy",
        "episode",
        "--near-start-probability",
        "0.3",
        "--torch-threads",
        "2",
    ]
    assert main(argv) == 0
    config = seen.pop("config")
    assert config.task is Task.GOAL and config.algo is Algorithm.TQC and config.her
    assert (config.learning_rate, config.batch_size, config.gamma, config.net_arch) == (
        0.002,
        64,
        0.95,
        (128, 64),
    )
    assert (config.ent_coef, config.tau, config.buffer_size, config.learning_starts) == (
        "auto_0.1",
        0.01,
        5000,
        100,
    )
    assert (config.train_freq, config.gradient_steps, config.max_steps) == (2, -1, 80)
    assert (config.n_sampled_goal, config.goal_selection_strategy) == (6, "episode")
    assert config.near_start_probability == 0.3 and config.torch_threads == 2
    assert (
        main(["train", "--algo", "sac"]) == 0
        and seen.pop("config").batch_size == ALGORITHM_DEFAULTS["sac"]["batch_size"]
    )
    assert main(["train", "--task", "approach"]) == 0 and seen.pop("config").task is Task.APPROACH
    assert main(["train", "--her"]) == 2  # PPO cannot relabel: one line, status 2
    with pytest.raises(ValueError, match="her needs"):
        main(["--debug", "train", "--her"])
    for bad in (["--net-arch", "64,x"], ["--ent-coef", "lots"], ["--task", "maze"], ["--algo", "td3"]):
        with pytest.raises(SystemExit):
            main(["train", *bad])


@pytest.mark.parametrize(
    "config",
    [
        TrainConfig(
            algo="tqc", her=True, learning_rate=0.0007, net_arch=(64, 32), ent_coef="auto_0.5", out="x"
        ),
        TrainConfig(
            algo="sac",
            task="goal",
            gradient_steps=-1,
            gamma=0.975,
            timesteps=5000,
            seed=3,
            near_start_probability=0.25,
            torch_threads=2,
            max_wall_minutes=30.0,
        ),
        TrainConfig(task="approach", bc_episodes=4, bc_noise=(0.2, 0.3), learning_rate=1e-4, max_steps=300),
        TrainConfig(),
    ],
)
def test_the_recorded_command_builds_the_same_config(config):
    command = command_line(config)
    args = build_parser().parse_args(shlex.split(command)[1:])
    assert train_config_from_args(args) == config, command


def test_tiny_goal_training_from_the_command_line(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["train", "--algo", "tqc", "--her", "--task", "goal", "--timesteps", "48", "--n-envs", "1"]
    argv += ["--max-steps", "8", "--learning-starts", "16", "--batch-size", "16", "--net-arch", "16,16"]
    argv += ["--eval-freq", "24", "--eval-episodes", "1", "--out", str(out)]
    assert main(argv) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[-2].startswith("trained tqc for 48 steps") and lines[-1].startswith(
        "final model on 1 held-out"
    )
    meta = json.loads((out / "training.json").read_text())
    for key in ("algo", "her", "task", "demonstrations", "command", "wall_time_s", "seed", "timesteps"):
        assert key in meta, key
    assert (meta["algo"], meta["her"], meta["task"], meta["demonstrations"]) == ("tqc", True, "goal", 0)
    assert meta["timesteps"] == 48 and meta["seed"] == 0
    assert train_config_from_args(build_parser().parse_args(shlex.split(meta["command"])[1:])) == (
        train_config_from_args(build_parser().parse_args(argv))
    )
    assert meta["final_evaluation"]["episodes"] == 1 and "p95_time_to_dock_s" in meta["final_evaluation"]
    assert (out / "best_model.zip").is_file() and (out / "learning_curve.png").is_file()


_GOAL_REPORT = {
    "task": "goal",
    "env_id": "RoverRescue/ApproachGoal-v0",
    "episodes": 2,
    "seed": 4,
    "fidelity": "default",
    "policies": {
        "learned": {
            "success_rate": 0.5,
            "collision_rate": 0.0,
            "mean_time_to_dock_s": 31.25,
            "p95_time_to_dock_s": 40.0,
        },
        "scripted": {
            "success_rate": 1.0,
            "collision_rate": 0.0,
            "mean_time_to_dock_s": None,
            "p95_time_to_dock_s": None,
        },
    },
    "per_episode": {},
}


def test_goal_evaluate_command_compares_policies_side_by_side(capsys, monkeypatch):
    seen = {}

    def fake_evaluate_goal(**kwargs):
        seen.update(kwargs)
        return _GOAL_REPORT

    monkeypatch.setattr(goal_evaluation, "evaluate_goal", fake_evaluate_goal)
    argv = [
        "evaluate",
        "--policy",
        "learned,clone",
        "--episodes",
        "2",
        "--seed",
        "4",
        "--fidelity",
        "default",
    ]
    assert main(argv) == 0
    assert seen == {
        "policies": ["learned", "clone"],
        "episodes": 2,
        "seed": 4,
        "workers": 1,
        "fidelity": "default",
    }
    assert capsys.readouterr().out.splitlines() == [
        "RoverRescue/ApproachGoal-v0 on 2 seeds from 4 (fidelity default, fresh starts):",
        "  policy                    success  collisions  mean dock  p95 dock",
        "  learned                      0.50        0.00     31.2 s    40.0 s",
        "  scripted                     1.00        0.00        n/a       n/a",
    ]
    assert main(["evaluate", "--episodes", "2", "--json"]) == 0
    assert seen["fidelity"] == "fast" and seen["policies"] == ["learned"]
    assert json.loads(capsys.readouterr().out) == {
        k: v for k, v in _GOAL_REPORT.items() if k != "per_episode"
    }
    assert main(["evaluate", "--task", "approach", "--fidelity", "fast"]) == 2  # the approach task has none


def test_goal_evaluate_command_runs_scripted_episodes(capsys, monkeypatch):
    quick = functools.partial(goal_evaluation.evaluate_goal, env_overrides=GOAL_QUICK_OVERRIDES)
    monkeypatch.setattr(goal_evaluation, "evaluate_goal", quick)
    assert (
        main(
            ["evaluate", "--task", "goal", "--policy", "scripted", "--episodes", "1", "--seed", "7", "--json"]
        )
        == 0
    )
    report = json.loads(capsys.readouterr().out)
    assert list(report["policies"]) == ["scripted"] and report["policies"]["scripted"]["episodes"] == 1


def test_a_wall_time_budget_ends_training_early_with_its_outputs(tmp_path):
    out = tmp_path / "run"
    argv = ["train", "--algo", "sac", "--her", "--timesteps", "100000", "--n-envs", "1", "--max-steps", "8"]
    argv += ["--learning-starts", "16", "--batch-size", "16", "--net-arch", "16,16", "--eval-freq", "0"]
    argv += ["--max-wall-minutes", "0.05", "--eval-episodes", "1", "--out", str(out)]
    assert main(argv) == 0
    meta = json.loads((out / "training.json").read_text())
    assert 0 < meta["timesteps"] < 100_000 and "--max-wall-minutes 0.05" in meta["command"]
    assert meta["wall_time_s"] < 60 and (out / "final_model.zip").is_file()
