"""The learning curve draws from Monitor logs and evaluations.npz (with docking figures or without),
and from either alone."""

from __future__ import annotations

import numpy as np
import pytest

from agents.training.plots import plot_compared_runs, plot_learning_curve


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


def test_learning_curve_with_docking_figures_and_wall_time(tmp_path):
    monitor = tmp_path / "monitor"
    monitor.mkdir()
    lines = ['#{"t_start": 0, "env_id": "x"}', "r,l,t,is_success,collision,time_since_sos_s"]
    lines += [f"{-k:.1f},{20 + k},{k + 1.0},{k % 3 == 0},{k % 5 == 0},{30.0 + k}" for k in range(40)]
    (monitor / "0.monitor.csv").write_text("\n".join(lines) + "\n")
    (tmp_path / "eval").mkdir()
    np.savez(
        tmp_path / "eval" / "evaluations.npz",
        timesteps=[100, 200],
        results=[[1.0, 2.0], [3.0, 4.0]],
        ep_lengths=[[5, 5], [5, 5]],
        successes=[[False, True], [True, True]],
        collisions=[[True, False], [False, False]],
        times_to_dock_s=[[np.nan, 31.0], [29.0, 33.0]],
        wall_time_s=[10.0, 20.0],
    )
    png = plot_learning_curve(tmp_path, tmp_path / "curve.png", title="goal task")
    assert png.stat().st_size > 10_000
    (monitor / "0.monitor.csv").unlink()  # the wall-time axis then comes from the evaluations
    assert plot_learning_curve(tmp_path, tmp_path / "curve2.png").stat().st_size > 10_000


def test_runs_compared_in_one_figure_and_a_missing_run_named(tmp_path):
    for name, episodes in (("sac", 30), ("tqc", 12)):
        (tmp_path / name / "monitor").mkdir(parents=True)
        _monitor_log(tmp_path / name / "monitor", "0.monitor.csv", episodes)
    (tmp_path / "sac" / "eval").mkdir()
    np.savez(
        tmp_path / "sac" / "eval" / "evaluations.npz",
        timesteps=[100, 200],
        results=[[1.0, 2.0], [3.0, 4.0]],
        successes=[[False, True], [True, True]],
        wall_time_s=[10.0, 20.0],
    )
    runs = {"SAC + HER": tmp_path / "sac", "TQC + HER": tmp_path / "tqc"}
    png = plot_compared_runs(runs, tmp_path / "figs" / "compared.png")
    assert png.stat().st_size > 10_000
    with pytest.raises(FileNotFoundError, match="'PPO'"):
        plot_compared_runs({"PPO": tmp_path / "ppo"}, tmp_path / "x.png")
    with pytest.raises(ValueError, match="at least one run"):
        plot_compared_runs({}, tmp_path / "x.png")
