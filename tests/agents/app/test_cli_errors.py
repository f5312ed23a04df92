"""User mistakes on the command line: one line ``rover-rescue: error: ...``, exit status 2, no traceback."""

from __future__ import annotations

import zipfile

import pytest

from agents.app.cli import DEBUG_VARIABLE, main
from agents.learned import POLICY_DIR, SHIPPED_POLICY
from tests.agents.app.cli_errors import one_line_error


@pytest.mark.parametrize(
    "argv, fragments",
    [
        (["evaluate", "--seed", "-1"], ["--seed", "'-1'"]),
        (["evaluate", "--episodes", "0"], ["--episodes", "'0'"]),
        (["demo", "--seed", "x"], ["--seed", "'x'"]),
        (["train", "--gamma", "2"], ["--gamma", "'2'"]),
        (["train", "--max-wall-minutes", "nan"], ["--max-wall-minutes", "'nan'"]),
        (["evaluate", "--task", "chess"], ["--task", "chess"]),
    ],
)
def test_bad_option_values_name_the_option(argv, fragments, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 2
    one_line_error(capsys, *fragments)


def test_missing_corrupt_and_foreign_policy_files_are_named(tmp_path, capsys):
    missing = tmp_path / "does_not_exist.zip"
    assert main(["evaluate", "--policy", str(missing), "--episodes", "1"]) == 2
    one_line_error(capsys, str(missing), "does not exist")
    corrupt = tmp_path / "bad.zip"
    corrupt.write_bytes(b"not a zip")
    assert main(["evaluate", "--policy", str(corrupt), "--episodes", "1"]) == 2
    one_line_error(capsys, str(corrupt), "not a Stable-Baselines3 model")
    half = tmp_path / "half.zip"  # SB3's metadata without the weights
    with zipfile.ZipFile(POLICY_DIR / f"{SHIPPED_POLICY}.zip") as src, zipfile.ZipFile(half, "w") as dst:
        dst.writestr("data", src.read("data"))
    assert main(["evaluate", "--policy", str(half), "--episodes", "1"]) == 2
    one_line_error(capsys, str(half), "cannot load")


def test_an_output_path_through_a_file_is_named(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("keep me")
    out = blocker / "run.npz"
    assert main(["record", "--scenario", "flat", "--duration", "0.5", "--out", str(out)]) == 2
    one_line_error(capsys, str(blocker))
    assert blocker.read_text() == "keep me"


@pytest.mark.parametrize(
    "options, named",
    [
        (["--speed", "0.5"], "Drive.speed_mps"),
        (["--scenario", "jiggling", "--manoeuvres"], "Drive.manoeuvres"),
    ],
)
def test_an_impossible_drive_is_one_line(tmp_path, capsys, options, named):
    argv = ["record", "--scenario", "flat", "--duration", "0.5", "--out", str(tmp_path / "r.npz"), *options]
    assert main(argv) == 2
    one_line_error(capsys, named)
    assert not (tmp_path / "r.npz").exists()


def test_debug_shows_the_exception(tmp_path, monkeypatch):
    missing = str(tmp_path / "nothing.zip")
    with pytest.raises(ValueError, match="does not exist"):
        main(["--debug", "evaluate", "--policy", missing, "--episodes", "1"])
    monkeypatch.setenv(DEBUG_VARIABLE, "1")
    with pytest.raises(ValueError, match="does not exist"):
        main(["evaluate", "--policy", missing, "--episodes", "1"])


def test_a_policy_for_other_spaces_and_bad_statistics_are_named(tmp_path, capsys):
    from stable_baselines3 import PPO

    foreign = tmp_path / "pendulum.zip"
    PPO("MlpPolicy", "Pendulum-v1", n_steps=16, batch_size=16, device="cpu").save(foreign)
    assert main(["evaluate", "--policy", str(foreign), "--episodes", "1"]) == 2
    one_line_error(capsys, str(foreign), "observation shape")
    clone = tmp_path / "clone.zip"
    clone.write_bytes((POLICY_DIR / "approach_ppo.zip").read_bytes())
    stats = tmp_path / "clone_vecnormalize.pkl"
    stats.write_bytes(b"\x80\x04junk")
    assert main(["evaluate", "--task", "approach", "--policy", str(clone), "--episodes", "1"]) == 2
    one_line_error(capsys, str(stats), "VecNormalize")
