"""The learning curve of a training run, drawn from its Monitor logs and periodic evaluations."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rescue_env import APPROACH_ENV_ID


def plot_learning_curve(run_dir: str | Path, png: str | Path) -> Path:
    """Training return and success rate (Monitor logs) and evaluation success (evaluations.npz) vs steps.

    ``run_dir``: a ``rover-rescue train`` output folder (``monitor/*.monitor.csv``,
    optionally ``eval/evaluations.npz``). Writes the PNG at ``png`` and returns its path.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run_dir, png = Path(run_dir), Path(png)
    episodes = _monitor_episodes(run_dir / "monitor")
    fig, (ax_r, ax_s) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    if len(episodes):
        _plot_training_episodes(ax_r, ax_s, episodes)
    evaluations = run_dir / "eval" / "evaluations.npz"
    if evaluations.is_file():
        _plot_evaluations(ax_r, ax_s, np.load(evaluations))
    ax_r.set_ylabel("episode return")
    ax_s.set_ylabel("docking success rate")
    ax_s.set_xlabel("environment steps")
    ax_s.set_ylim(-0.05, 1.05)
    for ax in (ax_r, ax_s):
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="lower right")
    ax_r.set_title(f"{APPROACH_ENV_ID} learning curve")
    fig.tight_layout()
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=100)
    plt.close(fig)
    return png


def _plot_training_episodes(ax_r, ax_s, episodes: np.ndarray) -> None:
    """Every training episode's return as a dot, and running means of return and success."""
    steps, returns, success = episodes[:, 0], episodes[:, 1], episodes[:, 2]
    window = max(1, min(50, len(returns) // 10))
    kernel = np.ones(window) / window
    ax_r.plot(steps, returns, ".", alpha=0.2, color="tab:blue", markersize=3)
    if len(returns) >= window:
        ax_r.plot(
            steps[window - 1 :],
            np.convolve(returns, kernel, "valid"),
            color="tab:blue",
            label=f"training (mean of {window})",
        )
        ax_s.plot(
            steps[window - 1 :],
            np.convolve(success, kernel, "valid"),
            color="tab:blue",
            label="training episodes (curriculum)",
        )


def _plot_evaluations(ax_r, ax_s, data) -> None:
    """The periodic evaluations' mean return and success rate (``evaluations.npz``)."""
    ax_r.plot(
        data["timesteps"],
        data["results"].mean(axis=1),
        "o-",
        color="tab:orange",
        label="held-out evaluation",
    )
    if "successes" in data and data["successes"].size:
        ax_s.plot(
            data["timesteps"],
            data["successes"].mean(axis=1),
            "o-",
            color="tab:orange",
            label="held-out evaluation",
        )


def _monitor_episodes(folder: Path) -> np.ndarray:
    """(steps at episode end, return, success) of every training episode, in wall-clock order."""
    rows = []
    for path in sorted(folder.glob("*.monitor.csv")):
        if path.name.startswith("eval"):
            continue
        lines = path.read_text().splitlines()[1:]  # the first line is a JSON header
        if not lines:
            continue
        header = lines[0].split(",")
        for line in lines[1:]:
            values = dict(zip(header, line.split(","), strict=False))
            success = values.get("is_success", "False") in ("True", "1", "1.0")
            rows.append((float(values["t"]), float(values["l"]), float(values["r"]), float(success)))
    if not rows:
        return np.zeros((0, 3))
    rows.sort()
    arr = np.array(rows)
    return np.stack([np.cumsum(arr[:, 1]), arr[:, 2], arr[:, 3]], axis=1)


__all__ = ["plot_learning_curve"]
