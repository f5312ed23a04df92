"""RL Zoo trains TQC + HER on the goal task with the shipped hyperparameter file; evaluate reads it."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("rl_zoo3")

ROOT = Path(__file__).resolve().parents[2]
HYPERPARAMS = ROOT / "agents" / "training" / "rl_zoo" / "tqc.yml"


def test_rl_zoo_train_and_evaluate(tmp_path):
    command = [sys.executable, "-m", "rl_zoo3.train", "--algo", "tqc", "--env", "RoverRescue/ApproachGoal-v0"]
    command += ["--gym-packages", "rescue_env", "--conf-file", str(HYPERPARAMS), "-n", "400"]
    command += ["--log-folder", str(tmp_path), "--eval-freq", "-1", "--hyperparams", "learning_starts:200"]
    subprocess.run(command, check=True, cwd=ROOT, timeout=600)
    (model,) = tmp_path.glob("tqc/RoverRescue-ApproachGoal-v0_1/RoverRescue-ApproachGoal-v0.zip")
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "agents.app.cli",
            "evaluate",
            "--policy",
            str(model),
            "--episodes",
            "1",
            "--json",
        ],
        check=True,
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert '"policies"' in out.stdout
