"""Figures in the paper's style.

matplotlib is imported only when a figure is drawn, and figures are drawn on
an Agg canvas through ``matplotlib.figure.Figure`` (not pyplot), so plotting
never changes a global backend or leaves figures open.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from rescue_env.data.atomic import atomic_path

#: Probability rows of each detector series, plotted one panel each.
SERIES_KEYS = ("p_diverged", "p_stationary", "p_entrapped")


def _truth_spans(t_s: np.ndarray, truth: np.ndarray) -> list[tuple[float, float]]:
    """(start, end) times of the runs where ``truth`` holds."""
    flags = np.concatenate([[False], np.asarray(truth, dtype=bool), [False]])
    edges = np.flatnonzero(np.diff(flags.astype(np.int8)))
    dt = float(np.median(np.diff(t_s))) if t_s.size > 1 else 0.0
    return [(float(t_s[a]), float(t_s[b - 1]) + dt) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def plot_detector_trace(t_s: np.ndarray, *, path: str | Path, **figure_args) -> Path:
    """The figure of :func:`detector_trace_figure` (same keyword arguments) written to ``path`` (PNG).

    Parent folders are created; the file is replaced atomically. Returns the path written.
    """
    return save_figure(detector_trace_figure(t_s, **figure_args), path)


def save_figure(fig, path: str | Path, dpi: int = 110) -> Path:
    """Write a matplotlib ``Figure`` to ``path`` atomically; returns the path."""
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi)
    return path


def detector_trace_figure(
    t_s: np.ndarray,
    *,
    q: np.ndarray,
    speed_mps: np.ndarray,
    series: Mapping[str, Mapping[str, np.ndarray]],
    entrapped_truth: np.ndarray,
    title: str | None = None,
    threshold: float | None = 0.5,
    markers: Mapping[str, float] | None = None,
    notes: Sequence[str] = (),
    alarm: np.ndarray | None = None,
    stuck_spans_s: Sequence[tuple[float, float]] = (),
    truth_label: str = "entrapped (ground truth)",
    stuck_label: str = "stuck (ground truth)",
    assumed_speed_mps: np.ndarray | None = None,
    notes_side: str = "right",
):
    """Q, |v_m|, P(diverged), P(stopped) and P(entrapped) over time, truth shaded: a ``Figure``.

    One legend below the panels names every line, band and marker.

    Args:
        t_s: (N,) sample times.
        q, speed_mps: (N,) the detector's raw features.
        series: per detector label, a mapping with (N,) ``p_diverged``,
            ``p_stationary`` and ``p_entrapped`` arrays.
        entrapped_truth: (N,) ground-truth label; entrapped spans are shaded.
        threshold: drawn as a dashed line on the P(entrapped) panel.
        markers: vertical lines, each in its own style and named in the legend with its time,
            e.g. ``{"SOS (HMM)": 6.8}`` (s).
        notes: lines of text printed in the last panel (e.g. the literal rule's saturation).
        alarm: (N,) the alarm's raised state (latched: it holds until its release rule), drawn
            as a 0/1 step on the P(entrapped) panel.
        stuck_spans_s: (start, end) times of a second, longer truth (e.g. the physical label,
            which holds while the rover waits with its wheels stopped), hatched on every panel.
        truth_label, stuck_label: the legend's names of the two shadings (say which truth they are).
        assumed_speed_mps: (N,) the wheel odometry's speed, drawn beside |v_m| (it shows when the
            wheels stop).
        notes_side: ``"right"`` or ``"left"``: where in the last panel the notes go (over a quiet
            stretch of the trace).

    Returns:
        A ``matplotlib.figure.Figure`` on its own Agg canvas (five axes, then the legend).
    """
    from matplotlib.figure import Figure

    if notes_side not in ("right", "left"):
        raise ValueError(f"notes_side must be 'right' or 'left', got {notes_side!r}")
    t_s = np.asarray(t_s, dtype=float)
    _check_trace(t_s, q, speed_mps, series, entrapped_truth)
    fig = Figure(figsize=(10, 10), layout="constrained")
    axes = fig.subplots(5, 1, sharex=True)
    _plot_features(axes[:2], t_s, q, speed_mps, assumed_speed_mps)
    _plot_series(axes[2:], t_s, series)
    _plot_alarm(axes[4], t_s, threshold, alarm)
    labels = (truth_label, stuck_label)
    _mark_truth_and_events(axes, _truth_spans(t_s, entrapped_truth), markers or {}, stuck_spans_s, labels)
    _figure_legend(fig, axes)
    if notes:
        axes[4].text(
            0.99 if notes_side == "right" else 0.01,
            0.5,
            "\n".join(notes),
            transform=axes[4].transAxes,
            ha=notes_side,
            va="center",
            fontsize=8,
            bbox={"boxstyle": "round", "facecolor": "white", "alpha": 0.85},
        )
    _time_axes(axes, t_s)
    if title:
        fig.suptitle(title)
    return fig


def _plot_features(
    axes, t_s: np.ndarray, q: np.ndarray, speed_mps: np.ndarray, assumed_speed_mps: np.ndarray | None
) -> None:
    axes[0].plot(t_s, q, color="tab:blue", lw=0.8, label="Q, velocity divergence")
    axes[0].set_ylabel("Q (dimensionless)")
    if assumed_speed_mps is not None:
        if np.shape(assumed_speed_mps) != t_s.shape:
            raise ValueError(
                f"assumed_speed_mps must have shape {t_s.shape} like t_s, got {np.shape(assumed_speed_mps)}"
            )
        axes[1].plot(
            t_s, assumed_speed_mps, color="tab:orange", lw=1.0, ls="--", label="|v_a|, wheel odometry speed"
        )
        axes[1].set_ylabel("speed (m/s)")
    else:
        axes[1].set_ylabel("|v_m| (m/s)")
    axes[1].plot(t_s, speed_mps, color="tab:cyan", lw=0.8, label="|v_m|, measured speed")


def _plot_alarm(ax, t_s: np.ndarray, threshold: float | None, alarm: np.ndarray | None) -> None:
    """The threshold (dashed) and the alarm's raised state (a 0/1 step) on the P(entrapped) panel."""
    if threshold is not None:
        ax.axhline(threshold, color="grey", ls="--", lw=0.8, label=f"alarm threshold {threshold:g}")
    if alarm is not None:
        if np.shape(alarm) != t_s.shape:
            raise ValueError(f"alarm must have shape {t_s.shape} like t_s, got {np.shape(alarm)}")
        ax.plot(
            t_s,
            np.asarray(alarm, dtype=float),
            color="tab:red",
            lw=1.4,
            drawstyle="steps-post",
            label="alarm (latched; 1 = raised)",
        )


def _check_trace(t_s, q, speed_mps, series, entrapped_truth) -> None:
    n = t_s.size
    for name, values in (("q", q), ("speed_mps", speed_mps), ("entrapped_truth", entrapped_truth)):
        if np.shape(values) != (n,):
            raise ValueError(f"{name} must have shape ({n},) like t_s, got {np.shape(values)}")
    for label, rows in series.items():
        for key in SERIES_KEYS:
            if key not in rows or np.shape(rows[key]) != (n,):
                raise ValueError(f"series[{label!r}][{key!r}] must be an array of shape ({n},)")


def _plot_series(axes, t_s: np.ndarray, series: Mapping[str, Mapping[str, np.ndarray]]) -> None:
    """One probability panel per key of :data:`SERIES_KEYS`, one line per detector."""
    panels = zip(axes, SERIES_KEYS, ("P(diverged)", "P(stopped)", "P(entrapped)"), strict=True)
    styles = ("-", "--", "-.", ":")
    for ax, key, ylabel in panels:
        for i, (label, rows) in enumerate(series.items()):
            # Thinner, differently dashed lines on top so that coinciding curves stay visible.
            width = max(2.6 - 0.5 * i, 0.8)
            ax.plot(t_s, rows[key], lw=width, ls=styles[i % len(styles)], label=label, drawstyle="steps-post")
        ax.set_ylabel(f"{ylabel}\n(probability)")
        ax.set_ylim(-0.05, 1.05)


#: The stuck band: a light fill under grey hatching, distinct from the formal truth's red shade.
_STUCK_FACE = (1.0, 0.85, 0.4, 0.25)
_STUCK_EDGE = "0.6"

#: Marker line styles, in order: distinct colours and dashes so that close events stay apart.
_MARKER_STYLES = (
    ("black", ":"),
    ("tab:purple", "--"),
    ("tab:green", "-."),
    ("tab:olive", (0, (5, 1, 1, 1))),
    ("tab:brown", (0, (1, 1))),
)


def _mark_truth_and_events(
    axes,
    spans: list[tuple[float, float]],
    markers: Mapping[str, float],
    stuck_spans_s: Sequence[tuple[float, float]] = (),
    labels: tuple[str, str] = ("entrapped (ground truth)", "stuck (ground truth)"),
) -> None:
    """Truth spans shaded (and the longer stuck spans hatched) on every panel, events as vertical lines.

    The events are named in the legend, not by text on the plot: events a second apart
    (latched, freed) would print over each other.
    """
    for ax in axes:
        for start, end in stuck_spans_s:
            ax.axvspan(start, end, facecolor=_STUCK_FACE, edgecolor=_STUCK_EDGE, hatch="//", lw=0)
        for start, end in spans:
            ax.axvspan(start, end, color="tab:red", alpha=0.18, lw=0)
        ax.grid(alpha=0.3)
    for k, (name, time) in enumerate(markers.items()):
        colour, style = _MARKER_STYLES[k % len(_MARKER_STYLES)]
        for ax in axes:
            ax.axvline(time, color=colour, lw=1.0, ls=style)
        axes[0].plot([], [], color=colour, lw=1.0, ls=style, label=f"{name} (t = {time:.1f} s)")
    if spans:
        axes[0].fill_between([], [], color="tab:red", alpha=0.3, lw=0, label=labels[0])
    if stuck_spans_s:
        axes[0].fill_between(
            [], [], facecolor=_STUCK_FACE, edgecolor=_STUCK_EDGE, hatch="//", lw=0, label=labels[1]
        )


def _figure_legend(fig, axes) -> None:
    """One legend below the panels with every labelled line and band of every panel."""
    handles, names = [], []
    for ax in axes:
        for handle, name in zip(*ax.get_legend_handles_labels(), strict=True):
            if name not in names:
                handles.append(handle)
                names.append(name)
    if handles:
        fig.legend(handles, names, loc="outside lower center", ncol=3, fontsize=8, frameon=False)


def _time_axes(axes, t_s: np.ndarray) -> None:
    """Seconds below, sample steps on top."""
    axes[-1].set_xlabel("time (s)")
    if t_s.size > 1:
        dt = float(np.median(np.diff(t_s)))
        top = axes[0].secondary_xaxis(
            "top", functions=(lambda t: (t - t_s[0]) / dt, lambda k: t_s[0] + k * dt)
        )
        top.set_xlabel(f"step ({dt * 1e3:g} ms)")
