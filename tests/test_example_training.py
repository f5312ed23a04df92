"""The training examples run end to end with tiny budgets: the approach trainer and the SuperSuit route."""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def load_example(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "examples" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def supersuit_example():
    return load_example("multiagent_supersuit")


def test_supersuit_parameter_sharing_trains_across_episode_ends(supersuit_example, tmp_path):
    # max_cycles=8 makes every episode end in a truncation inside the budget: SuperSuit's own
    # black_death_v3 would then step a finished env; the example's BlackDeath resets it instead.
    summary = supersuit_example.train_shared(
        timesteps=48, n_steps=24, out=tmp_path, max_cycles=8, terrain="flat", scenario="high_centered"
    )
    assert summary["agents_per_copy"] == 2 and summary["timesteps"] == 48
    assert summary["action_shape"] == [2, 3]  # one shared network, one action per rover
    assert (tmp_path / "shared_ppo.zip").is_file()


def test_supersuit_vec_env_is_seeded_and_ends_on_truncation(supersuit_example):
    vec = supersuit_example.make_shared_vec_env(max_cycles=3, terrain="flat", fidelity="fast")
    try:
        first = vec.reset(seed=4)
        vec.seed(4)
        again = vec.reset()
        np.testing.assert_array_equal(first, again)
        assert first.shape == (2, vec.observation_space.shape[0])
        dones = [vec.step(np.zeros((2, 3), np.float32))[2] for _ in range(3)]
        assert not dones[0].any() and dones[2].all()  # both rovers end together at max_cycles
        assert vec.step(np.zeros((2, 3), np.float32))[0].shape == first.shape  # auto-reset, no error
    finally:
        vec.close()


def test_train_approach_example_runs(tmp_path):
    out = tmp_path / "run"
    result = subprocess.run(
        [
            sys.executable,
            str(ROOT / "examples" / "train_approach.py"),
            "--quick",
            "--timesteps",
            "32",
            "--n-envs",
            "1",
            "--mission-cycles",
            "20",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
        # This tree's packages, not whichever copy the interpreter has installed.
        env={
            **os.environ,
            "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])),
        },
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert (out / "best_model.zip").is_file() and (out / "learning_curve.png").is_file()
    line = next(ln for ln in result.stdout.splitlines() if ln.startswith("approach episode:"))
    episode = json.loads(line.split(":", 1)[1])
    assert episode["seed"] == 1000 and episode["steps"] >= 1


def test_goal_her_example_trains_saves_and_docks_a_held_out_episode(tmp_path):
    example = load_example("train_goal_her")
    path = example.train_her(timesteps=80, out=tmp_path, quick=True)
    assert path.is_file()
    assert example.main(["--quick", "--timesteps", "80", "--out", str(tmp_path / "again")]) == 0
