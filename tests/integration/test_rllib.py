"""Ray RLlib: multi-agent PPO on the mission, resume, the team acts; single-agent by id or by class."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("ray.rllib")

import ray  # noqa: E402

import rescue_env  # noqa: E402
from agents.training import rllib  # noqa: E402


@pytest.fixture(scope="module", autouse=True)
def local_ray():
    # The hook registers the envs in every worker, so plain ids work there too.
    hook = {"worker_process_setup_hook": "rescue_env.register_envs"}
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, runtime_env=hook)
    yield
    ray.shutdown()


def test_multi_agent_iteration_checkpoint_resume_and_team(tmp_path):
    cfg = rllib.RllibTrainConfig(
        timesteps=200,
        env_runners=1,
        out=str(tmp_path),
        train_batch_size=200,
        minibatch_size=100,
        num_epochs=1,
    )
    first = rllib.train(cfg)
    assert first["env_steps"] >= 200 and (tmp_path / "checkpoint" / "algorithm_state.pkl").exists()
    resumed = rllib.train(rllib.RllibTrainConfig(**{**cfg.__dict__, "timesteps": 400}), resume=True)
    lines = [json.loads(line) for line in (tmp_path / "progress.jsonl").read_text().splitlines()]
    assert [line["iteration"] for line in lines] == [1, 2] and resumed["resumed"]
    assert lines[-1]["env_steps"] >= 400 > lines[0]["env_steps"]
    team = rllib.RllibTeam(tmp_path)
    env = rescue_env.parallel_env(fidelity="fast")
    observations, _ = env.reset(seed=0)
    actions = team.act(observations)
    assert set(actions) == set(env.agents)
    assert all(a.shape == (3,) and np.all(np.abs(a) <= 1) for a in actions.values())
    env.close()


def _approach_class():
    from rescue_env.envs.approach import ApproachEnv

    return ApproachEnv  # RLlib calls it with its EnvContext as the first argument


@pytest.mark.parametrize(
    "env_id", ["rescue_env:RoverRescue/Approach-v0", "RoverRescue/Approach-v0", "class"], ids=str
)
def test_single_agent_approach_by_id(env_id):
    env_id = _approach_class() if env_id == "class" else env_id
    from ray.rllib.algorithms.ppo import PPOConfig

    config = (
        PPOConfig()
        .environment(env_id, env_config={"max_steps": 50})
        .env_runners(num_env_runners=1)
        .training(train_batch_size_per_learner=100, minibatch_size=50, num_epochs=1)
    )
    algo = config.build_algo()
    try:
        result = algo.train()
        assert result["env_runners"]["num_env_steps_sampled_lifetime"] >= 100
    finally:
        algo.stop()
