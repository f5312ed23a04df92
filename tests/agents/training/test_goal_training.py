"""Training on the goal task: tiny HER + SAC and TQC runs train, save every output, record the run and load
as mission rescuers; PPO trains on the Dict observation too."""

from __future__ import annotations

import json

import numpy as np
import pytest

from agents.learned import GOAL_TASK_KEY, GoalTaskSpec, LearnedRescuer
from agents.training.config import TRAIN_EVAL_SEED_BASE, TrainConfig
from agents.training.train import train
from rescue_env.envs.approach_goal import ApproachGoalConfig
from rescue_env.mission.observation import OBS_INDEX, OBS_SIZE

QUICK = ApproachGoalConfig.quick()
QUICK_OVERRIDES = {
    name: getattr(QUICK, name) for name in ("mission", "terrains", "hazard_kinds", "victims", "pool_size")
}


def _tiny_goal_run(out, **overrides) -> TrainConfig:
    """A hundred-odd steps on quick 10-action episodes, learning after 30, evaluated every 48."""
    settings = {
        "task": "goal",
        "algo": "sac",
        "her": True,
        "timesteps": 96,
        "n_envs": 2,
        "max_steps": 10,
        "learning_starts": 30,
        "batch_size": 16,
        "net_arch": (16, 16),
        "eval_freq": 48,
        "eval_episodes": 2,
        "checkpoint_freq": 48,
        "env_overrides": QUICK_OVERRIDES,
        "out": str(out),
        "progress_bar": False,
    }
    return TrainConfig(**{**settings, **overrides})


@pytest.fixture(scope="module")
def her_sac_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("her_sac")
    config = _tiny_goal_run(out)
    return config, train(config), out


def test_her_sac_run_writes_every_output_without_normalisation(her_sac_run):
    config, summary, out = her_sac_run
    for name in ("best_model.zip", "final_model.zip", "learning_curve.png", "training.json"):
        assert (out / name).is_file(), name
    assert sorted(p.name for p in (out / "checkpoints").iterdir()) == [
        "model_48_steps.zip",
        "model_96_steps.zip",
    ]
    assert not list(out.rglob("*vecnormalize*"))  # HER needs the raw goals
    assert len(list((out / "monitor").glob("*.monitor.csv"))) == 2
    evaluations = np.load(out / "eval" / "evaluations.npz")
    assert evaluations["timesteps"].tolist() == [48, 96]
    for key in ("results", "ep_lengths", "successes", "collisions", "times_to_dock_s"):
        assert evaluations[key].shape == (2, 2), key
    assert evaluations["wall_time_s"].shape == (2,) and np.all(np.diff(evaluations["wall_time_s"]) > 0)


def test_her_sac_run_records_the_run(her_sac_run):
    config, summary, out = her_sac_run
    meta = json.loads((out / "training.json").read_text())
    assert meta == json.loads(json.dumps(summary))
    assert meta["algo"] == "sac" and meta["her"] is True and meta["task"] == "goal"
    assert meta["env_id"] == "RoverRescue/ApproachGoal-v0" and meta["demonstrations"] == 0
    assert meta["seed"] == 0 and meta["timesteps"] == 96 and meta["wall_time_s"] > 0
    assert meta["command"].startswith("rover-rescue train --algo sac --timesteps 96 --n-envs 2 --seed 0")
    assert " --task goal " in meta["command"] and " --her " in meta["command"]
    assert "--n-sampled-goal 4 --goal-selection-strategy future" in meta["command"]
    assert meta["gradient_steps"] > 0 and meta["env_steps_per_cpu_s"] > 0
    final = meta["final_evaluation"]
    assert final["episodes"] == 2 and final["seeds"] == [TRAIN_EVAL_SEED_BASE, TRAIN_EVAL_SEED_BASE + 1]
    for key in ("success_rate", "collision_rate", "mean_time_to_dock_s", "p95_time_to_dock_s", "mean_return"):
        assert key in final, key
    assert meta["best_evaluation"]["timesteps"] in (48, 96) and "collision_rate" in meta["best_evaluation"]
    assert GoalTaskSpec.from_dict(meta[GOAL_TASK_KEY]) == GoalTaskSpec.from_config(config.goal_config(0.0))
    assert meta["config"]["ent_coef"] == "auto" and meta["config"]["net_arch"] == [16, 16]


def test_her_sac_run_loads_as_a_mission_rescuer(her_sac_run):
    config, summary, out = her_sac_run
    for path in (out, out / "final_model.zip", out / "checkpoints" / "model_48_steps.zip"):
        rescuer = LearnedRescuer.load(path)
        assert rescuer.goal and type(rescuer.model).__name__ == "SAC"
        assert rescuer.task == GoalTaskSpec.from_config(config.goal_config(0.0))
    obs = np.random.default_rng(0).uniform(-1, 1, OBS_SIZE).astype(np.float32)
    obs[OBS_INDEX["dock_valid"]] = 1.0
    action = rescuer(obs)
    assert action.shape == (3,) and np.isfinite(action).all() and action[2] == 1.0


def test_her_tqc_run_trains_saves_and_loads(tmp_path):
    config = _tiny_goal_run(
        tmp_path, algo="tqc", n_envs=1, timesteps=40, learning_starts=20, eval_freq=0, checkpoint_freq=0
    )
    summary = train(config)
    assert summary["algo"] == "tqc" and summary["her"] and summary["best_evaluation"] is None
    assert summary["final_evaluation"]["episodes"] == 2  # after training, also without periodic ones
    rescuer = LearnedRescuer.load(tmp_path / "final_model.zip")
    assert type(rescuer.model).__name__ == "TQC" and rescuer.goal
    assert rescuer(np.zeros(OBS_SIZE, np.float32)).shape == (3,)


def test_ppo_trains_on_the_goal_task_without_her(tmp_path):
    config = _tiny_goal_run(
        tmp_path,
        algo="ppo",
        her=False,
        n_envs=1,
        timesteps=16,
        n_steps=16,
        eval_freq=0,
        checkpoint_freq=0,
        final_eval=False,
    )
    summary = train(config)
    assert summary["algo"] == "ppo" and not summary["her"] and summary["final_evaluation"] is None
    assert type(LearnedRescuer.load(tmp_path).model).__name__ == "PPO"
