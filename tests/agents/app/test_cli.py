"""The command line parses every declared subcommand and imports nothing heavy up front."""

import subprocess
import sys

import pytest

from agents.app.cli import build_parser


@pytest.mark.parametrize(
    "argv",
    [
        ["detect", "replay", "--source", "synthetic"],
        ["detect", "fit", "--seeds", "1"],
        ["record", "--scenario", "flat", "--out", "x.npz"],
        ["demo", "--no-video", "--json"],
        ["train", "--algo", "sac", "--timesteps", "10"],
        ["train", "--algo", "tqc", "--her", "--task", "goal", "--net-arch", "64,64", "--ent-coef", "auto"],
        ["train", "--task", "approach", "--bc-episodes", "2", "--bc-noise", "0.2,0.3"],
        ["evaluate", "--policy", "scripted", "--episodes", "1"],
        [
            "evaluate",
            "--policy",
            "learned,clone",
            "--task",
            "goal",
            "--fidelity",
            "default",
            "--workers",
            "2",
        ],
        ["evaluate", "--policy", "learned", "--task", "approach", "--json"],
    ],
)
def test_every_subcommand_parses(argv):
    args = build_parser().parse_args(argv)
    assert callable(args.func)


def test_unknown_scenario_is_rejected_by_name():
    with pytest.raises(SystemExit):
        build_parser().parse_args(["record", "--scenario", "quicksand", "--out", "x.npz"])


def test_detector_commands_do_not_load_pybullet_or_torch():
    code = (
        "import sys; from agents.app.cli import build_parser; build_parser();"
        "import detector; print('pybullet' in sys.modules, 'torch' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]
