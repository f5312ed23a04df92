"""The learning curve of a training run, drawn from its Monitor logs and periodic evaluations.

Three panels against environment steps (bottom axis) and wall time (top axis,
from the Monitor logs' episode times, else the evaluations'): episode return;
docking success rate; collision rate and time to dock (SOS reception to
latch, right axis). Training episodes are drawn as running means over their
last episodes, the periodic held-out evaluations as points.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rescue_env.data.atomic import atomic_path

#: Columns of :func:`_monitor_episodes`'s rows.
STEPS, RETURN, SUCCESS, COLLISION, TIME_TO_DOCK, WALL = range(6)
#: Monitor columns that hold an episode's time to dock (goal task, approach task).
TIME_KEYS = ("time_since_sos_s", "time_to_dock_s")


def plot_learning_curve(run_dir: str | Path, png: str | Path, title: str = "learning curve") -> Path:
    """Draw the run's learning curve (see the module docstring) into ``png``; returns its path.

    ``run_dir``: a ``rover-rescue train`` output folder (``monitor/*.monitor.csv``,
    optionally ``eval/evaluations.npz``).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run_dir, png = Path(run_dir), Path(png)
    episodes = _monitor_episodes(run_dir / "monitor")
    fig, (ax_r, ax_s, ax_c) = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    ax_t = ax_c.twinx()
    if len(episodes):
        _plot_training_episodes(ax_r, ax_s, ax_c, ax_t, episodes)
    evaluations = run_dir / "eval" / "evaluations.npz"
    data = np.load(evaluations) if evaluations.is_file() else None
    if data is not None:
        _plot_evaluations(ax_r, ax_s, ax_c, ax_t, data)
    ax_r.set_ylabel("episode return")
    ax_s.set_ylabel("docking success rate")
    ax_c.set_ylabel("collision rate")
    ax_t.set_ylabel("time to dock (s)", color="tab:green")
    ax_c.set_xlabel("environment steps")
    for ax in (ax_s, ax_c):
        ax.set_ylim(-0.05, 1.05)
    for ax in (ax_r, ax_s, ax_c):
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="upper left", fontsize="small")
    _wall_time_axis(ax_r, episodes, data)
    ax_r.set_title(title)
    fig.tight_layout()
    with atomic_path(png) as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)
    return png


def plot_compared_runs(runs: dict[str, str | Path], png: str | Path, title: str = "docking success") -> Path:
    """Docking success of several runs in one figure (``runs``: label -> ``rover-rescue train`` folder).

    Two panels, against environment steps and against wall minutes: the periodic held-out
    evaluations as points joined by lines, the training episodes' running mean as a faint line.
    Returns the path of ``png``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not runs:
        raise ValueError("plot_compared_runs needs at least one run")
    fig, (ax_steps, ax_wall) = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    for k, (label, folder) in enumerate(runs.items()):
        folder = Path(folder)
        if not folder.is_dir():
            raise FileNotFoundError(f"run folder {str(folder)!r} of {label!r} does not exist")
        color = f"C{k}"
        episodes = _monitor_episodes(folder / "monitor")
        window = max(1, min(50, len(episodes) // 10))
        evaluations = folder / "eval" / "evaluations.npz"
        # A run without evaluations is labelled by its training line.
        faint = {
            "color": color,
            "alpha": 0.35,
            "label": None if evaluations.is_file() else f"{label} (training)",
        }
        if len(episodes) >= window and len(episodes):
            mean = _running_mean(episodes[:, SUCCESS], window)
            ax_steps.plot(episodes[window - 1 :, STEPS], mean, **faint)
            ax_wall.plot(episodes[window - 1 :, WALL] / 60.0, mean, color=color, alpha=0.35)
        if evaluations.is_file():
            data = np.load(evaluations)
            success = data["successes"].mean(axis=1)
            ax_steps.plot(data["timesteps"], success, "o-", color=color, label=label)
            if "wall_time_s" in data:
                ax_wall.plot(np.asarray(data["wall_time_s"]) / 60.0, success, "o-", color=color, label=label)
    ax_steps.set_xlabel("environment steps")
    ax_wall.set_xlabel("wall time (min)")
    ax_steps.set_ylabel("docking success rate")
    for ax in (ax_steps, ax_wall):
        ax.set_ylim(-0.05, 1.05)
        ax.grid(alpha=0.3)
    ax_steps.legend(loc="lower right", fontsize="small")
    fig.suptitle(f"{title} (points: held-out evaluations; faint: training episodes)")
    fig.tight_layout()
    png = Path(png)
    with atomic_path(png) as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)
    return png


def _running_mean(values: np.ndarray, window: int) -> np.ndarray:
    """Means over ``window`` consecutive values, ignoring NaN (NaN where all of them are)."""
    finite = np.isfinite(values)
    kernel = np.ones(window)
    sums = np.convolve(np.where(finite, values, 0.0), kernel, "valid")
    counts = np.convolve(finite.astype(float), kernel, "valid")
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)


def _plot_training_episodes(ax_r, ax_s, ax_c, ax_t, episodes: np.ndarray) -> None:
    """Every training episode's return as a dot, and running means of every figure."""
    steps = episodes[:, STEPS]
    window = max(1, min(50, len(episodes) // 10))
    ax_r.plot(steps, episodes[:, RETURN], ".", alpha=0.2, color="tab:blue", markersize=3)
    if len(episodes) < window:
        return
    at = steps[window - 1 :]
    label = f"training (mean of {window})"
    ax_r.plot(at, _running_mean(episodes[:, RETURN], window), color="tab:blue", label=label)
    ax_s.plot(at, _running_mean(episodes[:, SUCCESS], window), color="tab:blue", label="training episodes")
    ax_c.plot(at, _running_mean(episodes[:, COLLISION], window), color="tab:blue", label="training episodes")
    docked = np.where(episodes[:, SUCCESS] > 0, episodes[:, TIME_TO_DOCK], np.nan)
    ax_t.plot(at, _running_mean(docked, window), color="tab:green", alpha=0.5)


def _plot_evaluations(ax_r, ax_s, ax_c, ax_t, data) -> None:
    """The periodic evaluations' mean return, success and collision rates, mean time to dock."""
    steps = data["timesteps"]
    style = {"color": "tab:orange", "label": "held-out evaluation"}
    ax_r.plot(steps, data["results"].mean(axis=1), "o-", **style)
    if "successes" in data and data["successes"].size:
        ax_s.plot(steps, data["successes"].mean(axis=1), "o-", **style)
    if "collisions" in data and data["collisions"].size:
        ax_c.plot(steps, data["collisions"].mean(axis=1), "o-", **style)
        times = data["times_to_dock_s"]
        with np.errstate(invalid="ignore"):
            counts = np.isfinite(times).sum(axis=1)
            means = np.where(counts > 0, np.nansum(times, axis=1) / np.maximum(counts, 1), np.nan)
        ax_t.plot(steps, means, "s--", color="tab:green", label="held-out time to dock")


def _wall_time_axis(ax, episodes: np.ndarray, data) -> None:
    """A top axis of wall minutes, from (steps, wall time) pairs of the Monitor logs or the evaluations."""
    if len(episodes) >= 2:
        steps, wall_s = episodes[:, STEPS], episodes[:, WALL]
    elif data is not None and "wall_time_s" in data and len(data["timesteps"]) >= 2:
        steps, wall_s = np.asarray(data["timesteps"], float), np.asarray(data["wall_time_s"], float)
    else:
        return
    order = np.argsort(steps)
    steps, minutes = steps[order], np.maximum.accumulate(wall_s[order]) / 60.0
    if minutes[-1] <= minutes[0]:
        return

    def to_minutes(x):
        return np.interp(x, steps, minutes)

    def to_steps(m):
        return np.interp(m, minutes, steps)

    top = ax.secondary_xaxis("top", functions=(to_minutes, to_steps))
    top.set_xlabel("wall time (min)")


def _monitor_episodes(folder: Path) -> np.ndarray:
    """Rows (steps at episode end, return, success, collision, time to dock or NaN, wall s) of every
    training episode, in wall-clock order."""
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
            success = _flag(values.get("is_success"))
            time_to_dock = next((_number(values[k]) for k in TIME_KEYS if k in values), np.nan)
            rows.append(
                (
                    float(values["t"]),
                    float(values["l"]),
                    float(values["r"]),
                    float(success),
                    float(_flag(values.get("collision"))),
                    time_to_dock if success else np.nan,
                )
            )
    if not rows:
        return np.zeros((0, 6))
    rows.sort()
    arr = np.array(rows)
    return np.stack([np.cumsum(arr[:, 1]), arr[:, 2], arr[:, 3], arr[:, 4], arr[:, 5], arr[:, 0]], axis=1)


def _flag(text: str | None) -> bool:
    return text in ("True", "1", "1.0")


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:  # "None": no time to dock
        return float("nan")


__all__ = ["plot_compared_runs", "plot_learning_curve"]
