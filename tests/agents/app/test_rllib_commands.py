"""``rover-rescue train --engine rllib``'s options: what applies, what is refused, Ray missing."""

from __future__ import annotations

import sys

import pytest

from agents.app.cli import build_parser, main
from agents.app.rllib_commands import rllib_config_from_args


def _args(*extra: str):
    return build_parser().parse_args(["train", "--engine", "rllib", *extra])


def test_shared_options_reach_the_rllib_config():
    cfg = rllib_config_from_args(
        _args("--timesteps", "900", "--env-runners", "2", "--seed", "4", "--out", "o", "--gamma", "0.9")
    )
    assert (cfg.timesteps, cfg.env_runners, cfg.seed, cfg.out, cfg.gamma) == (900, 2, 4, "o", 0.9)
    assert rllib_config_from_args(_args("--resume", "runs/a")).out == "runs/a"


@pytest.mark.parametrize(
    "extra, named",
    [
        (("--her",), "--her"),
        (("--algo", "sac"), "--algo"),
        (("--n-envs", "4"), "--n-envs"),
        (("--tau", "0.1"), "--tau"),
    ],
)
def test_sb3_only_options_are_refused_by_name(extra, named):
    with pytest.raises(ValueError, match=named):
        rllib_config_from_args(_args(*extra))


def test_bad_values_are_refused():
    with pytest.raises(SystemExit):
        _args("--env-runners", "-1")
    with pytest.raises(ValueError, match="minibatch_size"):
        rllib_config_from_args(_args("--batch-size", "100"))


def test_without_ray_one_line_and_status_2(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray now raises ImportError
    assert main(["train", "--engine", "rllib", "--timesteps", "10"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("rover-rescue: error: --engine rllib needs Ray RLlib") and err.count("\n") == 1


def test_rllib_only_options_are_refused_by_the_sb3_engine(capsys):
    assert main(["train", "--address", "ray://head:10001", "--timesteps", "10"]) == 2
    assert "--engine rllib" in capsys.readouterr().err
