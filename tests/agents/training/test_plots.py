"""The learning curve draws from Monitor logs and evaluations.npz, and from either alone."""

from __future__ import annotations

import numpy as np

from agents.training.plots import plot_learning_curve


def _monitor_log(folder, name: str, episodes: int) -> None:
    lines = ['#{"t_start": 0, "env_id": "x"}', "r,l,t,is_success"]
    lines += [f"{k * 0.1:.2f},{100 + k},{k + 1.0},{k % 2 == 0}" for k in range(episodes)]
    (folder / name).write_text("\n".join(lines) + "\n")


def test_learning_curve_from_monitor_logs(tmp_path):
    monitor = tmp_path / "monitor"
    monitor.mkdir()
    _monitor_log(monitor, "0.monitor.csv", 30)
    png = plot_learning_curve(tmp_path, tmp_path / "curve.png")
    assert png.stat().st_size > 10_000


def test_learning_curve_with_evaluations_and_without_training_episodes(tmp_path):
    monitor = tmp_path / "monitor"
    monitor.mkdir()
    _monitor_log(monitor, "eval.monitor.csv", 5)  # the evaluation's log is not a training episode
    (tmp_path / "eval").mkdir()
    np.savez(
        tmp_path / "eval" / "evaluations.npz",
        timesteps=[0, 32],
        results=[[1.0, 2.0], [3.0, 4.0]],
        ep_lengths=[[5, 5], [5, 5]],
        successes=[[False, True], [True, True]],
    )
    png = plot_learning_curve(tmp_path, tmp_path / "plots" / "curve.png")
    assert png == tmp_path / "plots" / "curve.png" and png.stat().st_size > 10_000
