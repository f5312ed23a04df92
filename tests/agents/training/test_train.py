"""Training and evaluation commands: a tiny PPO run trains, saves and loads; evaluate reports; errors."""

from __future__ import annotations

import functools
import json
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np
import pytest

from agents.learned import LearnedRescuer, stats_path_for
from agents.training.train import (
    EpisodeResult,
    TrainConfig,
    evaluate,
    plot_learning_curve,
    summarize,
    train,
)
from rescue_env.envs.approach import ApproachConfig
from rescue_env.mission.observation import OBS_SIZE

QUICK = ApproachConfig.quick()
QUICK_OVERRIDES = {"mission": QUICK.mission, "terrains": QUICK.terrains, "hazard_kinds": QUICK.hazard_kinds}


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """A few hundred PPO steps in two SubprocVecEnv workers, with evaluation and checkpoints."""
    out = tmp_path_factory.mktemp("train")
    config = TrainConfig(
        timesteps=64,
        n_envs=2,
        n_steps=16,
        batch_size=32,
        n_epochs=2,
        eval_freq=32,
        eval_episodes=1,
        checkpoint_freq=32,
        max_steps=12,
        env_overrides=QUICK_OVERRIDES,
        out=str(out),
        progress_bar=False,
    )
    return config, train(config), out


def test_tiny_ppo_run_writes_every_output(tiny_run):
    config, summary, out = tiny_run
    for name in (
        "best_model.zip",
        "best_model_vecnormalize.pkl",
        "final_model.zip",
        "final_model_vecnormalize.pkl",
        "learning_curve.png",
        "training.json",
        "eval/evaluations.npz",
    ):
        assert (out / name).is_file(), name
    assert sorted(p.name for p in (out / "checkpoints").iterdir()) == [
        "model_32_steps.zip",
        "model_64_steps.zip",
        "model_vecnormalize_32_steps.pkl",
        "model_vecnormalize_64_steps.pkl",
    ]
    assert len(list((out / "monitor").glob("*.monitor.csv"))) == 3  # two workers and the evaluation
    meta = json.loads((out / "training.json").read_text())
    assert meta["timesteps"] == summary["timesteps"] == 64 and meta["algo"] == "ppo"
    assert meta["wall_time_s"] > 0 and meta["cpu_time_s"] > 0
    assert meta["command"].startswith("rover-rescue train --algo ppo --timesteps 64 --n-envs 2")
    assert (out / "learning_curve.png").stat().st_size > 10_000


def test_tiny_ppo_run_loads_with_its_statistics_and_acts(tiny_run):
    config, summary, out = tiny_run
    rescuer = LearnedRescuer.load(out)  # the folder means its best model
    assert rescuer.normalizer is not None and rescuer.normalizer.obs_rms.count > 1
    obs = np.random.default_rng(0).uniform(-1, 1, OBS_SIZE).astype(np.float32)
    action = rescuer(obs)
    assert action.shape == (3,) and action.dtype == np.float32 and np.all(np.abs(action) <= 1)
    assert np.array_equal(action, rescuer(obs))  # deterministic
    final = LearnedRescuer.load(out / "final_model.zip")
    assert np.isfinite(final(obs)).all()
    assert stats_path_for(out / "final_model.zip").name == "final_model_vecnormalize.pkl"
    checkpoint = LearnedRescuer.load(out / "checkpoints" / "model_32_steps.zip")
    assert checkpoint.normalizer is not None  # found under SB3's checkpoint naming


def test_evaluate_command_runs_with_tiny_episodes(tiny_run, capsys, monkeypatch):
    config, summary, out = tiny_run
    from agents.app.cli import main
    from agents.training import train as training

    # The command runs the task itself; here its episodes are the quick ones, 15 steps long.
    quick = functools.partial(training.evaluate, env_overrides={**QUICK_OVERRIDES, "max_steps": 15})
    monkeypatch.setattr(training, "evaluate", quick)
    assert main(["evaluate", "--policy", str(out), "--episodes", "1", "--seed", "7", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)  # --json prints JSON only
    for key in ("success_rate", "mean_time_to_dock_s", "collision_rate", "scripted_success_rate"):
        assert key in report
    assert 0.0 <= report["success_rate"] <= 1.0 and report["episodes"] == 1


def test_evaluate_compares_on_the_same_seeds(tiny_run):
    config, summary, out = tiny_run
    report = evaluate(str(out), episodes=2, seed=3, env_overrides={**QUICK_OVERRIDES, "max_steps": 15})
    seeds = [row["seed"] for row in report["per_episode"]["policy"]]
    assert seeds == [row["seed"] for row in report["per_episode"]["scripted"]] == [3, 4]
    starts = [row["start_distance_m"] for row in report["per_episode"]["policy"]]
    assert starts == [row["start_distance_m"] for row in report["per_episode"]["scripted"]]


def test_tiny_sac_run_trains_and_loads(tmp_path):
    config = TrainConfig(
        algo="sac",
        timesteps=48,
        n_envs=1,
        batch_size=16,
        learning_starts=16,
        eval_freq=0,
        checkpoint_freq=0,
        max_steps=16,
        env_overrides=QUICK_OVERRIDES,
        out=str(tmp_path),
        progress_bar=False,
    )
    summary = train(config)
    assert summary["algo"] == "sac" and summary["best_evaluation"] is None
    rescuer = LearnedRescuer.load(tmp_path / "final_model.zip")
    assert type(rescuer.model).__name__ == "SAC"
    assert rescuer(np.zeros(OBS_SIZE, np.float32)).shape == (3,)


def test_summarize_counts_success_time_and_collisions():
    def row(seed, success, collision, t):
        return EpisodeResult(seed, success, collision, False, t, 10, 0.0, "high_centered", "flat", 5.0, 0.2)

    s = summarize(
        [
            row(0, True, False, 20.0),
            row(1, True, False, 30.0),
            row(2, False, True, None),
            row(3, False, False, None),
        ]
    )
    assert s["success_rate"] == 0.5 and s["collision_rate"] == 0.25 and s["mean_time_to_dock_s"] == 25.0
    assert summarize([row(0, False, False, None)])["mean_time_to_dock_s"] is None
    with pytest.raises(ValueError, match="at least one"):
        summarize([])


def test_train_config_rejects_bad_values():
    for field, value in (
        ("algo", "dqn"),
        ("timesteps", 0),
        ("n_envs", 1.5),
        ("gamma", 1.5),
        ("learning_rate", float("nan")),
        ("near_start_probability", -0.1),
        ("net_arch", ()),
        ("batch_size", 100),  # 512 * 2 is not a multiple of 100
    ):
        with pytest.raises(ValueError, match=field if field != "batch_size" else "batch_size"):
            TrainConfig(**{field: value})
    with pytest.raises(ValueError, match="unknown ApproachConfig"):
        TrainConfig(env_overrides={"colour": "red"})


def test_evaluate_rejects_bad_arguments(tmp_path):
    with pytest.raises(ValueError, match="episodes"):
        evaluate("scripted", episodes=0)
    with pytest.raises(ValueError, match="seed"):
        evaluate("scripted", episodes=1, seed=-1)
    with pytest.raises(ValueError, match="neither best_model.zip nor final_model.zip"):
        evaluate(str(tmp_path), episodes=1)
    with pytest.raises(ValueError, match="is not 'learned'"):
        evaluate(str(tmp_path / "missing.zip"), episodes=1)


def test_learning_curve_from_monitor_logs(tmp_path):
    monitor = tmp_path / "monitor"
    monitor.mkdir()
    lines = ['#{"t_start": 0, "env_id": "x"}', "r,l,t,is_success"]
    lines += [f"{k * 0.1:.2f},{100 + k},{k + 1.0},{k % 2 == 0}" for k in range(30)]
    (monitor / "0.monitor.csv").write_text("\n".join(lines) + "\n")
    png = plot_learning_curve(tmp_path, tmp_path / "curve.png")
    assert png.stat().st_size > 10_000


def test_train_config_is_json_ready():
    config = replace(TrainConfig(), env_overrides={"max_steps": 5})
    assert asdict(config)["env_overrides"] == {"max_steps": 5}
    assert Path(TrainConfig().out) == Path("out/train")
