"""Crash-safe training: a real signal to a real ``rover-rescue train``, then ``--resume`` to the total."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from agents.app.cli import main
from agents.training.resume import RESUME_DIR, load_resume_state, resumed_config

ROOT = Path(__file__).resolve().parents[3]
TINY = ["--algo", "sac", "--her", "--n-envs", "1", "--max-steps", "8", "--learning-starts", "16"]
TINY += ["--batch-size", "16", "--net-arch", "16,16", "--eval-freq", "40", "--eval-episodes", "1"]


def _train(*argv: str) -> subprocess.Popen:
    command = [sys.executable, "-m", "agents.app.cli", "train", *argv]
    return subprocess.Popen(command, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for_evaluations(run: Path, count: int, proc: subprocess.Popen, timeout_s: float = 240.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        try:
            with np.load(run / "eval" / "evaluations.npz") as data:
                if len(data["timesteps"]) >= count:
                    return
        except (OSError, ValueError, KeyError):
            pass  # not written yet (written whole, so never half-read)
        time.sleep(0.5)
    raise AssertionError("the training made no progress")


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_saves_the_state_and_resume_trains_on_to_the_total(tmp_path, signum):
    run = tmp_path / "run"
    proc = _train(*TINY, "--timesteps", "100000", "--out", str(run))
    try:
        _wait_for_evaluations(run, 2, proc)
        proc.send_signal(signum)
        out, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 128 + signum, err
    assert "Traceback" not in err and f"--resume {run}" in out
    state = load_resume_state(run)
    done = state["num_timesteps"]
    assert done >= 80 and state["signal"] == signal.Signals(signum).name
    assert (run / RESUME_DIR / "replay_buffer.pkl").is_file() and not (run / "final_model.zip").exists()
    episodes_before = len((run / "monitor" / "0.monitor.csv").read_text().splitlines())

    resumed = _train("--resume", str(run), "--timesteps", str(done + 100))
    out, err = resumed.communicate(timeout=300)
    assert resumed.returncode == 0, err
    summary = json.loads((run / "training.json").read_text())
    assert summary["timesteps"] == done + 100 and summary["resumed_from_timesteps"] == done
    assert (run / "final_model.zip").is_file() and not (run / RESUME_DIR).exists()
    with np.load(run / "eval" / "evaluations.npz") as data:
        steps, wall = data["timesteps"].tolist(), data["wall_time_s"]
    assert steps == list(range(40, 40 * len(steps) + 1, 40))  # the uninterrupted run's schedule
    assert steps[-1] > done and np.all(np.diff(wall) > 0)  # the wall-time axis carries on
    assert len((run / "monitor" / "0.monitor.csv").read_text().splitlines()) > episodes_before


def _write_state(run: Path, **fields) -> None:
    state = {"schema_version": 1, "num_timesteps": 50, "signal": "SIGINT", "best_score": None}
    state.update(wall_time_s=1.0, config={"algo": "sac", "her": True, "timesteps": 100, "n_envs": 1})
    state.update(fields)
    (run / RESUME_DIR).mkdir(parents=True, exist_ok=True)
    (run / RESUME_DIR / "state.json").write_text(json.dumps(state))


def test_resume_states_are_validated_and_named(tmp_path):
    with pytest.raises(ValueError, match="not an interrupted run folder"):
        load_resume_state(tmp_path)
    (tmp_path / RESUME_DIR).mkdir()
    (tmp_path / RESUME_DIR / "state.json").write_text("{not json")
    with pytest.raises(ValueError, match="state.json: not readable JSON"):
        load_resume_state(tmp_path)
    _write_state(tmp_path, schema_version=7)
    with pytest.raises(ValueError, match="schema_version 7"):
        load_resume_state(tmp_path)
    _write_state(tmp_path, num_timesteps=-3)
    with pytest.raises(ValueError, match="num_timesteps"):
        load_resume_state(tmp_path)
    _write_state(tmp_path)
    state = load_resume_state(tmp_path)
    with pytest.raises(ValueError, match="already has 50 steps"):
        resumed_config(tmp_path, state, 40, None)
    config = resumed_config(tmp_path, state, 400, 2.0)
    assert (config.timesteps, config.max_wall_minutes, config.out) == (400, 2.0, str(tmp_path))


def test_resume_refuses_other_settings_in_one_line(tmp_path, capsys):
    _write_state(tmp_path)
    assert main(["train", "--resume", str(tmp_path), "--algo", "tqc", "--gamma", "0.9"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("rover-rescue: error: --algo, --gamma: --resume continues the run")
