"""The demo's figures: the victim's detector trace and the rovers' trajectories, each self-explaining.

* :func:`write_detector_figure`: the paper-style trace of
  :func:`rescue_env.data.plots.plot_detector_trace` with the onboard alarm (latched),
  the SOS sent and received, the latch and the freed times, two truths told apart
  (``entrapped_truth``, the formal criterion, shaded red; ``stuck_truth``, the physical
  label read from the contacts, hatched) and one legend for all of it. The speed panel
  shows the wheel odometry beside the measured speed: once the victim stops its wheels
  after its SOS the two agree, so P(entrapped) falls while the victim is still stuck
  and the alarm stays latched;
* :func:`write_trajectory_figure`: top-down true paths, planned routes, obstacle
  footprints and the tow line, with the mission's events as numbered markers listed
  in a table beside the map (labels written on the map overlapped where several
  events happen in one place).

Every axis has its unit; both are written atomically (:mod:`rescue_env.data.atomic`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rescue_env.data.atomic import atomic_path

#: Events marked on the detector figure, as (legend name, event, whose: victim or rescuer).
DETECTOR_MARKERS = (
    ("SOS sent", "sos_sent", "victim"),
    ("SOS received", "sos_received", "rescuer"),
    ("latched", "latched", "victim"),
    ("freed", "freed", "victim"),
)
#: Events numbered on the trajectory figure, per role in the rescue.
VICTIM_EVENTS = ("entrapped", "sos_sent", "latched", "freed", "released", "done", "failed", "flipped")
RESCUER_EVENTS = ("sos_received", "docked", "latched", "released", "done", "failed", "flipped")
#: Events of one rover closer than this (m) share one numbered marker.
SAME_PLACE_M = 0.35
#: Markers closer than this (m, about a marker's size at the default scale) are pulled apart.
MARKER_CLEARANCE_M = 0.3
COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:red")


def _event_time(summary: dict, agent: str | None, event: str) -> float | None:
    for e in summary["events"]:
        if e["event"] == event and (agent is None or e["agent"] == agent):
            return e["t"]
    return None


def _label_spans(t_s: np.ndarray, label: np.ndarray) -> list[tuple[float, float]]:
    """(start, end) of the runs where a per-step label holds, each ending a step after its last."""
    flags = np.concatenate([[False], np.asarray(label, dtype=bool), [False]])
    edges = np.flatnonzero(np.diff(flags.astype(np.int8)))
    dt = float(np.median(np.diff(t_s))) if t_s.size > 1 else 0.0
    return [(float(t_s[a]), float(t_s[b - 1]) + dt) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def write_detector_figure(
    record, path: Path, cfg, summary: dict, window_s: tuple[float, float] | None = None
) -> Path:
    """:func:`detector_figure` written to ``path`` (PNG, atomically)."""
    from rescue_env.data.plots import save_figure

    return save_figure(detector_figure(record, cfg, summary, window_s), path)


def detector_figure(record, cfg, summary: dict, window_s: tuple[float, float] | None = None):
    """The victim's detector trace (the first rover if there is no victim) in the paper's style.

    A ``matplotlib.figure.Figure``: the formal criterion shaded, the physical label
    (``record.stuck``) hatched, the latched alarm, the SOS, latch and freed marks.
    ``window_s`` limits it to a time span (e.g. around the alarm)."""
    from detector.features import divergence_features
    from detector.model import get_model
    from rescue_env.data.plots import detector_trace_figure

    agent = summary["victim"] or record.agents[0]
    i = record.agents.index(agent)
    t = np.asarray(record.t_s)
    odom = record.series("odom_twist")[:, i]
    meas = record.series("meas_twist")[:, i]
    p = record.series("p")[:, i]
    live = np.isfinite(odom).all(axis=1)  # a finished agent has no observation on the last step
    if window_s is not None:
        live &= (t >= window_s[0] - 1e-9) & (t <= window_s[1] + 1e-9)
    t, odom, meas, p = t[live], odom[live], meas[live], p[live]
    truth = record.series("truth")[live, i]
    stuck = record.series("stuck")[live, i] if len(record.stuck) == len(record.t_s) else np.zeros(len(t))
    alarm = record.series("alarm")[live, i]
    zeros = np.zeros(len(t))
    v_a = np.stack([odom[:, 0], odom[:, 1], zeros], axis=1)
    v_m = np.stack([meas[:, 0], meas[:, 1], zeros], axis=1)
    w_a = np.stack([zeros, zeros, odom[:, 2]], axis=1)
    w_m = np.stack([zeros, zeros, meas[:, 2]], axis=1)
    model = cfg.detector_model if cfg.detector != "authors" else "authors"
    q, speed = divergence_features(v_a, w_a, v_m, w_m, get_model(model).weight)
    whose = {"victim": agent, "rescuer": summary.get("rescuer")}
    markers = {}
    for label, event, role in DETECTOR_MARKERS:
        when = _event_time(summary, whose[role], event) if whose[role] else None
        if when is not None and (window_s is None or window_s[0] <= when <= window_s[1]):
            markers[f"{label} ({whose[role]})"] = when
    delay = summary["detection_delay_s"]
    rule = f"alarm at P > {cfg.alarm_threshold:g} for {cfg.alarm_hold_s:g} s"
    notes = [f"detector {cfg.detector}, {rule}" + (f", delay {delay:.1f} s" if delay is not None else "")]
    held = summary.get("truth_s") or {}
    if held.get("stuck_truth"):
        notes.append(
            f"stuck_truth {held['stuck_truth']:.1f} s, entrapped_truth {held['entrapped_truth']:.1f} s"
        )
    if stuck.any():
        notes.append("wheels stopped after the SOS: |v_a| = |v_m| = 0,")
        notes.append("so P(entrapped) falls though still stuck;")
        notes.append("the alarm stays latched")
    return detector_trace_figure(
        t,
        q=q,
        speed_mps=speed,
        series={f"{agent} onboard": {"p_diverged": p[:, 0], "p_stationary": p[:, 1], "p_entrapped": p[:, 2]}},
        entrapped_truth=truth,
        title=f"{agent}'s onboard detector ({record.scenario}{', around the alarm' if window_s else ''}), "
        f"at the {1.0 / (t[1] - t[0]) if len(t) > 1 else 0:g} Hz control rate",
        threshold=cfg.alarm_threshold,
        markers=markers,
        notes=notes,
        alarm=alarm,
        stuck_spans_s=_label_spans(t, stuck),
        truth_label="entrapped_truth: formal criterion (wheels spin, body still)",
        stuck_label="stuck_truth: physically stuck (held, no progress)",
        assumed_speed_mps=np.hypot(odom[:, 0], odom[:, 1]),
        # Over a quiet stretch: the drive before the alarm when zoomed, else the end of the mission.
        notes_side="left" if window_s is not None else "right",
    )


def _numbered_events(record, summary: dict, poses: np.ndarray) -> list[tuple[int, np.ndarray, str]]:
    """(rover index, position, text) per numbered marker; one rover's events in one place share one."""
    t = np.asarray(record.t_s)
    groups: list[tuple[int, np.ndarray, list[str]]] = []
    for e in summary["events"]:
        agent = e["agent"]
        wanted = VICTIM_EVENTS if agent == summary["victim"] else RESCUER_EVENTS
        if agent not in record.agents or e["event"] not in wanted:
            continue
        i = record.agents.index(agent)
        k = min(int(np.searchsorted(t, e["t"])), len(t) - 1)
        xy = poses[k, i, :2]
        text = f"{e['event'].replace('_', ' ')} {e['t']:.1f}\u00a0s"  # no line break before the unit
        last = next((g for g in reversed(groups) if g[0] == i), None)
        if last is not None and np.linalg.norm(last[1] - xy) < SAME_PLACE_M:
            last[2].append(text)
        else:
            groups.append((i, xy, [text]))
    return [(i, xy, f"{record.agents[i]}: " + ", ".join(texts)) for i, xy, texts in groups]


def write_trajectory_figure(record, path: Path, known_map: dict, layout, summary: dict) -> Path:
    """Top-down true trajectories, routes, obstacle footprints, the tow line and numbered events."""
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Polygon

    fig = Figure(figsize=(11, 7), layout="constrained")
    ax, table = fig.subplots(1, 2, width_ratios=(2.3, 1))
    kinds = set()
    for obstacle in known_map["obstacles"]:
        if obstacle.blocking and len(obstacle.footprint_m) >= 3:
            label = None if obstacle.kind in kinds else f"{obstacle.kind} footprint (from the map)"
            kinds.add(obstacle.kind)
            ax.add_patch(
                Polygon(obstacle.footprint_m, closed=True, color="tab:brown", alpha=0.45, lw=0, label=label)
            )
    poses = record.series("true_pose")
    for i, agent in enumerate(record.agents):
        colour = COLOURS[i % len(COLOURS)]
        route = np.asarray(layout.routes[i])
        loop = np.vstack([route, route[:1]])
        ax.plot(
            loop[:, 0], loop[:, 1], ls=":", lw=0.8, color=colour, alpha=0.7, label=f"{agent} planned route"
        )
        ax.plot(poses[:, i, 0], poses[:, i, 1], lw=1.6, color=colour, label=f"{agent} true path")
        ax.plot(*poses[0, i, :2], "o", color=colour, ms=6)
        ax.plot(*poses[-1, i, :2], "s", color=colour, ms=6)
    if record.tow_segments:
        # The line at the latch and at its last tensioned moment.
        for _, a, b in (record.tow_segments[0], record.tow_segments[-1]):
            ax.plot([a[0], b[0]], [a[1], b[1]], color="gold", lw=3, solid_capstyle="round")
        ax.plot([], [], color="gold", lw=3, label="tow line (at the latch and the release)")
    events = _numbered_events(record, summary, poses)
    placed: list[np.ndarray] = []
    for n, (i, xy, _) in enumerate(events, start=1):
        # A marker on top of another one (two rovers side by side) is moved down and points back.
        crowd = sum(np.linalg.norm(xy - other) < MARKER_CLEARANCE_M for other in placed)
        placed.append(xy)
        ax.annotate(
            str(n),
            xy,
            xytext=(0, -16 * crowd),
            textcoords="offset points",
            arrowprops={"arrowstyle": "-", "color": "black", "lw": 0.6} if crowd else None,
            fontsize=7,
            ha="center",
            va="center",
            color="white",
            weight="bold",
            bbox={
                "boxstyle": "circle,pad=0.25",
                "facecolor": COLOURS[i % len(COLOURS)],
                "edgecolor": "black",
            },
        )
    handles, _ = ax.get_legend_handles_labels()
    handles += [
        Line2D([], [], ls="", marker="o", color="grey", label="start"),
        Line2D([], [], ls="", marker="s", color="grey", label="end of the run"),
        Line2D([], [], ls="", marker="$1$", color="black", ms=8, label="numbered event (table)"),
    ]
    # In the table's column: below the map the legend was clipped, on the map it covered the paths.
    table.legend(handles=handles, loc="lower left", fontsize=8, title="legend", title_fontsize=9)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(alpha=0.3)
    outcome = "success" if summary["success"] else f"failure: {summary['failure_reason']}"
    ax.set_title(f"{record.scenario}, seed {record.seed}: {outcome} (true poses, world frame)", fontsize=10)
    _event_table(table, events)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    return path


def _event_table(ax, events: list[tuple[int, np.ndarray, str]]) -> None:
    """The numbered events, one line each, in the rover's colour (times are simulated seconds)."""
    import textwrap

    ax.axis("off")
    ax.set_title("events (simulated time)", fontsize=10, loc="left")
    y = 1.0
    for n, (i, _, text) in enumerate(events, start=1):
        wrapped = textwrap.fill(text, 42, subsequent_indent="     ")
        ax.text(
            0.0,
            y,
            f"{n:>2}  {wrapped}",
            transform=ax.transAxes,
            va="top",
            fontsize=8,
            family="monospace",
            color=COLOURS[i % len(COLOURS)],
        )
        y -= 0.045 * (wrapped.count("\n") + 1) + 0.01
    if not events:
        ax.text(0.0, 1.0, "none", transform=ax.transAxes, va="top", fontsize=8)
