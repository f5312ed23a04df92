"""TrainConfig: every bad field is rejected by name, values are normalised, the config is JSON-ready."""

from __future__ import annotations

from dataclasses import asdict, replace
from pathlib import Path

import pytest

from agents.training.config import (
    ENV_ENTRY,
    EVALUATE_SEED,
    TRAIN_EVAL_SEED_BASE,
    Algorithm,
    TrainConfig,
    discount,
    format_noise,
    noise_levels,
)
from rescue_env import APPROACH_ENV_ID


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
