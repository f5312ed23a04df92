"""TrainConfig: every bad field is rejected by name, values are normalised, defaults follow the algorithm
and the task, combinations that cannot train are rejected, the config is JSON-ready."""

from __future__ import annotations

from dataclasses import asdict, replace
from pathlib import Path

import pytest

from agents.training.config import (
    ALGORITHM_DEFAULTS,
    ENV_ENTRY,
    EVALUATE_SEED,
    GOAL_ENV_ENTRY,
    TRAIN_EVAL_SEED_BASE,
    TRAIN_MAX_STEPS,
    TRAIN_NEAR_START_PROBABILITY,
    Algorithm,
    Task,
    TrainConfig,
    discount,
    format_noise,
    noise_levels,
)
from rescue_env import APPROACH_ENV_ID, APPROACH_GOAL_ENV_ID
from rescue_env.envs.approach_goal import ApproachGoalConfig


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
    with pytest.raises(ValueError, match="ApproachConfig got an unexpected keyword argument"):
        TrainConfig(task="approach", env_overrides={"colour": "red"})
    with pytest.raises(
        ValueError,
        match=r"TrainConfig.env_overrides: ApproachGoalConfig got an unexpected keyword argument 'colour'",
    ):
        TrainConfig(task="goal", env_overrides={"colour": "red"})


def test_train_config_rejects_bad_bc_values():
    for field, value in (
        ("bc_episodes", -1),
        ("bc_episodes", 2.5),
        ("bc_max_steps", 0),
        ("bc_noise", -0.1),
        ("bc_noise", float("nan")),
        ("bc_noise", (0.2, -0.1)),
        ("bc_noise", ()),
        ("bc_failure_weight", 1.5),
        ("bc_epochs", 0),
        ("bc_batch_size", 0),
        ("bc_learning_rate", 0.0),
        ("bc_action_std", -0.1),
        ("finetune_learning_rate", float("inf")),
        ("finetune_clip_range", 0.0),
    ):
        with pytest.raises(ValueError, match=field):
            TrainConfig(**{field: value})
    with pytest.raises(ValueError, match="bc_episodes needs algo 'ppo'"):
        TrainConfig(algo="sac", bc_episodes=2)


def test_errors_name_the_owner_field_and_the_value():
    for field, value, named, shown in (
        ("seed", -1, "seed", "-1"),
        ("sde_sample_freq", -2, "sde_sample_freq", "-2"),
        ("ent_coef", -0.5, "ent_coef", "-0.5"),
        ("use_sde", 1, "use_sde", "1"),
        ("net_arch", (64, 0), "net_arch[1]", "0"),
        ("env_overrides", [("max_steps", 5)], "env_overrides", "[('max_steps', 5)]"),
        ("gae_lambda", 0.0, "gae_lambda", "0.0"),
    ):
        with pytest.raises(ValueError) as error:
            TrainConfig(**{field: value})
        assert f"TrainConfig.{named}" in str(error.value) and str(error.value).endswith(shown), error.value


def test_train_config_is_json_ready():
    config = replace(TrainConfig(), env_overrides={"max_steps": 5})
    assert asdict(config)["env_overrides"] == {"max_steps": 5}
    assert Path(TrainConfig().out) == Path("out/train")


def test_values_are_normalised_to_their_declared_types():
    config = TrainConfig(algo="sac", net_arch=[32, 32], bc_noise=[0.2, 0.3], learning_rate=1)
    assert config.algo is Algorithm.SAC and config.algo == "sac" and f"{config.algo}" == "sac"
    assert config.net_arch == (32, 32) and config.bc_noise == (0.2, 0.3)
    assert isinstance(config.learning_rate, float)
    assert TrainConfig(bc_noise=0).bc_noise == 0.0


def test_overrides_of_each_phase():
    config = TrainConfig(max_steps=50, bc_max_steps=70, env_overrides={"near_start_probability": 0.9})
    assert config.approach_config(0.5).near_start_probability == 0.5
    assert config.approach_config(0.5).max_steps == 50
    assert config.demo_overrides() == {"max_steps": 70, "near_start_probability": 0.0}
    assert config.eval_overrides() == {"max_steps": 50, "near_start_probability": 0.0}
    assert TrainConfig(eval_episodes=3).eval_seeds() == [TRAIN_EVAL_SEED_BASE + k for k in range(3)]


def test_seed_ranges_and_the_env_entry():
    assert TRAIN_EVAL_SEED_BASE > EVALUATE_SEED + 10_000
    assert ENV_ENTRY == f"rescue_env:{APPROACH_ENV_ID}"


def test_noise_levels_and_their_command_line_form():
    assert noise_levels("noise", 0.2) == 0.2 and noise_levels("noise", (0.2, 0.3)) == (0.2, 0.3)
    for bad in (-0.1, (), (0.1, float("nan")), True):
        with pytest.raises(ValueError, match="noise"):
            noise_levels("noise", bad)
    assert format_noise(0.0) == "0" and format_noise(0.25) == "0.25" and format_noise((0.2, 0.3)) == "0.2,0.3"


def test_discount_is_in_the_half_open_unit_interval():
    assert discount("gamma", 1.0) == 1.0 and discount("gamma", 0.5) == 0.5
    for bad in (0.0, 1.01, float("nan")):
        with pytest.raises(ValueError, match="gamma"):
            discount("gamma", bad)


def test_fields_left_none_take_the_algorithms_and_the_tasks_defaults():
    default = TrainConfig()
    assert default.task is Task.GOAL and default.algo is Algorithm.PPO and not default.her
    assert default.max_steps == ApproachGoalConfig().max_steps and default.near_start_probability == 0.0
    for algo in Algorithm:
        config = TrainConfig(algo=algo)
        for name, value in ALGORITHM_DEFAULTS[algo].items():
            assert getattr(config, name) == value, (algo, name)
    approach = TrainConfig(task="approach")
    assert (
        approach.max_steps == TRAIN_MAX_STEPS
        and approach.near_start_probability == TRAIN_NEAR_START_PROBABILITY
    )
    assert TrainConfig(bc_episodes=2).task is Task.APPROACH  # only the approach task has demonstrations
    given = TrainConfig(
        algo="tqc", her=True, batch_size=64, ent_coef=0.01, max_steps=50, near_start_probability=0.2
    )
    assert (given.batch_size, given.ent_coef, given.max_steps, given.near_start_probability) == (
        64,
        0.01,
        50,
        0.2,
    )
    assert given.goal_config(0.0).max_steps == 50 and given.goal_config(0.3).near_start_probability == 0.3
    assert TrainConfig(algo="sac", ent_coef="auto_0.1").ent_coef == "auto_0.1"
    assert Task.GOAL.entry == GOAL_ENV_ENTRY and Task.APPROACH.entry == ENV_ENTRY
    assert (
        Task.GOAL.env_id == APPROACH_GOAL_ENV_ID and Algorithm.TQC.off_policy and not Algorithm.PPO.off_policy
    )


def test_combinations_that_cannot_train_are_rejected():
    for fields, match in (
        ({"her": True}, "her needs task 'goal' and algo 'sac' or 'tqc'"),
        ({"her": True, "algo": "sac", "task": "approach"}, "her needs task 'goal'"),
        ({"task": "goal", "bc_episodes": 2}, "bc_episodes needs task 'approach'"),
        ({"ent_coef": "auto"}, "ent_coef must be a number for algo 'ppo'"),
        ({"algo": "sac", "ent_coef": "automatic"}, "ent_coef must be 'auto'"),
        ({"algo": "sac", "ent_coef": "auto_-1"}, "ent_coef must be 'auto'"),
        ({"gradient_steps": 0}, "gradient_steps must be a positive integer or -1"),
        ({"goal_selection_strategy": "random"}, "goal_selection_strategy"),
        ({"n_sampled_goal": 0}, "n_sampled_goal"),
        ({"tau": 0.0}, "tau"),
        ({"train_freq": 0}, "train_freq"),
        ({"task": "maze"}, "TrainConfig.task"),
        ({"algo": "td3"}, "TrainConfig.algo"),
        ({"her_copy_info": 1}, "her_copy_info"),
    ):
        with pytest.raises(ValueError, match=match):
            TrainConfig(**fields)
    assert TrainConfig(algo="sac", gradient_steps=-1).gradient_steps == -1
