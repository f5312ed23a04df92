"""Training runs: tiny PPO, SAC and behaviour-cloning runs train, save every output, load and act."""

from __future__ import annotations

import json

import numpy as np
import pytest

from agents.learned import LearnedRescuer, stats_path_for
from agents.training.config import EVALUATE_SEED, TRAIN_EVAL_SEED_BASE, TrainConfig
from agents.training.evaluation import evaluate
from agents.training.imitation import BC_SEED_BASE
from agents.training.train import train
from rescue_env.envs.approach import ApproachConfig
from rescue_env.mission.observation import OBS_SIZE

QUICK = ApproachConfig.quick()
QUICK_OVERRIDES = {"mission": QUICK.mission, "terrains": QUICK.terrains, "hazard_kinds": QUICK.hazard_kinds}


def _tiny_ppo(out, **overrides) -> TrainConfig:
    """64 PPO steps in two SubprocVecEnv workers on quick 12-step episodes, evaluated every 32 steps."""
    settings = {
        "task": "approach",
        "timesteps": 64,
        "n_envs": 2,
        "n_steps": 16,
        "batch_size": 32,
        "n_epochs": 2,
        "eval_freq": 32,
        "eval_episodes": 1,
        "checkpoint_freq": 32,
        "max_steps": 12,
        "env_overrides": QUICK_OVERRIDES,
        "out": str(out),
        "progress_bar": False,
    }
    return TrainConfig(**{**settings, **overrides})


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """A few hundred PPO steps in two SubprocVecEnv workers, with evaluation and checkpoints."""
    out = tmp_path_factory.mktemp("train")
    config = _tiny_ppo(out)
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


def test_tiny_ppo_run_logs_docking_figures_and_a_final_evaluation(tiny_run):
    config, summary, out = tiny_run
    evaluations = np.load(out / "eval" / "evaluations.npz")
    assert evaluations["collisions"].shape == evaluations["times_to_dock_s"].shape == (2, 1)
    assert evaluations["wall_time_s"].shape == (2,)
    meta = json.loads((out / "training.json").read_text())
    assert meta["task"] == "approach" and meta["her"] is False and meta["demonstrations"] == 0
    assert " --task approach " in meta["command"]
    final = meta["final_evaluation"]
    assert final["episodes"] == 1 and final["max_steps"] == 12 and 0.0 <= final["success_rate"] <= 1.0
    assert "goal_task" not in meta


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


def test_the_run_folder_is_an_evaluable_policy(tiny_run):
    config, summary, out = tiny_run
    report = evaluate(
        str(out), episodes=1, seed=7, env_overrides={**QUICK_OVERRIDES, "max_steps": 15}, with_scripted=False
    )
    assert report["policy"] == str(out / "best_model.zip") and report["episodes"] == 1
    assert "scripted_success_rate" not in report and 0.0 <= report["success_rate"] <= 1.0


def test_tiny_sac_run_trains_and_loads(tmp_path):
    config = TrainConfig(
        task="approach",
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


@pytest.fixture(scope="module")
def bc_run(tmp_path_factory):
    """Two short demonstrations in two workers, cloning, its held-out check, then a few PPO steps."""
    out = tmp_path_factory.mktemp("train_bc")
    config = _tiny_ppo(
        out,
        checkpoint_freq=0,
        bc_episodes=2,
        bc_max_steps=20,  # too short to latch: the failures count through bc_failure_weight
        bc_failure_weight=1.0,
        bc_epochs=5,
    )
    return config, train(config), out


def test_tiny_bc_then_ppo_run_trains_saves_and_records_the_phase(bc_run):
    config, summary, out = bc_run
    for name in ("bc_model.zip", "bc_model_vecnormalize.pkl", "best_model.zip", "final_model.zip"):
        assert (out / name).is_file(), name
    meta = json.loads((out / "training.json").read_text())
    bc = meta["bc"]
    assert (
        bc["episodes"] == 2 and bc["kept_episodes"] == 2 and bc["seeds"] == [BC_SEED_BASE, BC_SEED_BASE + 1]
    )
    assert bc["samples"] == bc["demo_steps"] == 40 and bc["max_steps"] == 20
    assert bc["action_mse_after"] < bc["action_mse_before"]
    assert bc["held_out"]["seeds"] == [TRAIN_EVAL_SEED_BASE, TRAIN_EVAL_SEED_BASE]
    assert 0.0 <= bc["held_out"]["success_rate"] <= 1.0
    assert bc["demonstrations_wall_time_s"] > 0 and bc["demo_cpu_time_s"] > 0
    assert meta["total_wall_time_s"] >= meta["wall_time_s"] + bc["demonstrations_wall_time_s"]
    assert meta["timesteps"] == 64
    # The clone's held-out check is the periodic evaluation's entry at step 0.
    evaluations = np.load(out / "eval" / "evaluations.npz")
    assert evaluations["timesteps"].tolist() == [0, 32, 64]
    assert evaluations["results"][0].mean() == pytest.approx(bc["held_out"]["mean_return"], abs=1e-3)
    assert evaluations["successes"][0].mean() == bc["held_out"]["success_rate"]
    assert meta["command"].endswith("--bc-episodes 2 --bc-noise 0") and meta["demonstrations"] == 2
    assert evaluations["wall_time_s"][0] == 0.0 and evaluations["collisions"].shape == (3, 1)
    assert BC_SEED_BASE > TRAIN_EVAL_SEED_BASE + 10_000 and BC_SEED_BASE > EVALUATE_SEED + 10_000


def test_tiny_bc_run_fine_tunes_from_the_clone_with_its_statistics(bc_run):
    config, summary, out = bc_run
    clone = LearnedRescuer.load(out / "bc_model.zip")
    final = LearnedRescuer.load(out / "final_model.zip")
    # The statistics start from the 40 demonstration observations, then PPO's steps add to them.
    assert 40 < clone.normalizer.obs_rms.count < 41
    assert final.normalizer.obs_rms.count > clone.normalizer.obs_rms.count + 60
    assert type(final.model).__name__ == "PPO"
    assert final.model.learning_rate == config.finetune_learning_rate
    assert final.model.clip_range(1.0) == pytest.approx(config.finetune_clip_range)
    obs = np.random.default_rng(0).uniform(-1, 1, OBS_SIZE).astype(np.float32)
    assert final(obs).shape == (3,) and np.isfinite(final(obs)).all()
