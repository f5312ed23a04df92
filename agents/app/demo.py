"""``rover-rescue demo``: the scripted rescue end to end, with a video, two figures, a timeline and a summary.

One mission of :mod:`rescue_env.envs.mission_env` with its default configuration
(the embedded scenario: two rovers on rocky ground, one drives onto the
hazard) is run by :class:`agents.scripted.behaviours.team.ScriptedTeam` under a progress
bar. Written to ``--out`` (default ``out/demo/SCENARIO-seedSEED``):

* ``rescue.mp4`` (``rescue.gif`` if no ffmpeg): the env's ``rgb_array``
  overview camera with the phase and P(entrapped) of each rover overlaid,
  every ``FRAME_EVERY``-th control step at 320 x 240, played at three times real time;
* ``detector.png``: the victim's detector trace in the paper's style
  (:func:`rescue_env.data.plots.plot_detector_trace`: Q, |v_m|, P(D), P(M) and
  P(entrapped) against time, the ground-truth entrapment shaded, the alarm,
  latch and freed times marked), at the control rate from the observations;
  ``detector_alarm.png`` is the same around the alarm (a detection takes a
  second or two of a mission of minutes);
* ``trajectories.png``: top-down true trajectories of the rovers, their
  routes, the hazard footprint and the tow events;
* ``summary.json``: :func:`agents.scripted.episode.summarize` (success,
  ``detection_delay_s``, ``time_to_free_s``, ``events``...) plus the scenario,
  detector, rescuer and output files. It holds no wall-clock value, so it is
  the same for the same seed.

``--json`` prints the summary to stdout and nothing else (PyBullet's own
prints are sent to stderr and the progress bar is off). ``--rescuer learned``
or a path runs a learned approach policy as the rescuer (:func:`rescuer_factory`).
"""

from __future__ import annotations

import contextlib
import importlib
import json
import math
import os
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from rescue_env.data.atomic import atomic_path, partial_path, write_json_atomic

#: Render every this many control steps (10 Hz control: 3.3 frames per simulated second). A frame
#: of the rocky scene costs about 3 control steps of physics (TinyRenderer's cost follows the terrain's
#: triangles), so this keeps the video to about half the demo's run time.
FRAME_EVERY = 3
#: Video frame rate: three times real time.
VIDEO_FPS = 10
VIDEO_SIZE_PX = (320, 240)
#: The zoomed detector figure spans the entrapment onset minus this to the alarm plus ZOOM_AFTER_S.
ZOOM_BEFORE_S = 8.0
ZOOM_AFTER_S = 4.0
#: Timeline wording of each event.
_TIMELINE_TEXT = {
    "entrapped": "entrapped (ground truth: the formal criterion holds)",
    "sos_sent": "alarm raised, SOS sent",
    "sos_received": "SOS received: becomes the rescuer",
    "docked": "docked: claw in the capture region of the hook",
    "latched": "latched",
    "towing": "towing: the line takes the load",
    "freed": "freed: moving under its own wheels",
    "released": "line released",
    "resumed": "resumed exploring",
    "done": "mission done",
    "line_broken": "line broke",
    "latch_missed": "latch missed",
    "flipped": "flipped",
    "failed": "mission failed",
}


def rescuer_factory(value: str) -> Callable[[str], object] | None:
    """The rescuer behaviour for a ``--rescuer`` value: None for the scripted one.

    ``learned`` (the shipped policy) or a path to an SB3 model is loaded through
    ``agents.learned.learned_rescuer_factory``; a ``ValueError`` explains what is
    missing when that module is not available.
    """
    if not isinstance(value, str) or not value:
        raise ValueError(f"--rescuer must be 'scripted', 'learned' or a path, got {value!r}")
    if value == "scripted":
        return None
    try:
        learned = importlib.import_module("agents.learned")
    except ModuleNotFoundError as error:
        raise ValueError(
            f"--rescuer {value!r} needs agents/learned.py (learned policies), which cannot be imported "
            f"({error}); use --rescuer scripted"
        ) from error
    make = getattr(learned, "learned_rescuer_factory", None)
    if make is None:
        raise ValueError(f"--rescuer {value!r}: agents.learned has no learned_rescuer_factory(policy)")
    try:
        return make(value)
    except FileNotFoundError as error:
        raise ValueError(f"--rescuer {value!r}: no such policy ({error})") from error


@contextlib.contextmanager
def stdout_to_stderr() -> Iterator[None]:
    """Send everything written to file descriptor 1 (PyBullet's C prints too) to stderr meanwhile."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(2, 1)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


class _VideoWriter:
    """Streams frames to an MP4 (H.264 via imageio-ffmpeg), or to a GIF without ffmpeg."""

    def __init__(self, out_dir: Path) -> None:
        import imageio.v2 as imageio

        try:
            import imageio_ffmpeg  # noqa: F401

            self.path = out_dir / "rescue.mp4"
            self._partial = partial_path(self.path)
            self._writer = imageio.get_writer(
                self._partial, fps=VIDEO_FPS, codec="libx264", quality=6, macro_block_size=16
            )
        except ImportError:
            self.path = out_dir / "rescue.gif"
            self._partial = partial_path(self.path)
            self._writer = imageio.get_writer(self._partial, mode="I", duration=1.0 / VIDEO_FPS, loop=0)
        self.frames = 0

    def add(self, frame: np.ndarray) -> None:
        self._writer.append_data(frame)
        self.frames += 1

    def close(self, keep: bool = True) -> None:
        """Finish the file and move it into place (``keep=False``: drop it, e.g. after an error)."""
        self._writer.close()
        if keep:
            os.replace(self._partial, self.path)
        else:
            self._partial.unlink(missing_ok=True)


def run_demo(
    seed: int = 0,
    scenario: str = "high_centered",
    rescuer: str = "scripted",
    out: str | Path = "out/demo",
    video: bool = True,
    max_cycles: int | None = None,
    progress: bool = True,
    **config,
) -> dict:
    """Run the demo mission and write its outputs; returns the summary (also in ``summary.json``).

    ``config`` overrides :class:`rescue_env.mission.config.MissionConfig` fields (e.g.
    ``fidelity="fast"`` in tests).
    """
    import rescue_env
    from agents.scripted.behaviours.team import ScriptedTeam
    from agents.scripted.episode import summarize
    from rescue_env.sim.render import RenderConfig

    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed must be a non-negative int, got {seed!r}")
    if max_cycles is not None:
        if isinstance(max_cycles, bool) or not isinstance(max_cycles, int) or max_cycles < 1:
            raise ValueError(f"max_cycles must be a positive int, got {max_cycles!r}")
        config["max_cycles"] = max_cycles
    factory = rescuer_factory(rescuer)
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    render = RenderConfig(width_px=VIDEO_SIZE_PX[0], height_px=VIDEO_SIZE_PX[1])
    env = rescue_env.parallel_env(
        render_mode="rgb_array" if video else None, render_config=render, scenario=scenario, **config
    )
    team = ScriptedTeam.for_env(env, rescuer_factory=factory)
    writer = _VideoWriter(out_dir) if video else None
    start = time.perf_counter()
    finished = False
    try:
        record = _run_mission(env, team, seed, writer, progress)
        known_map, layout, cfg = env.known_map(), env.layout, env.config
        finished = True
    finally:
        if writer is not None:
            writer.close(keep=finished)  # an interrupted run leaves no truncated video behind
        env.close()
    wall_s = time.perf_counter() - start
    summary = summarize(record)
    summary["scenario"] = _scenario_description(layout, cfg, seed)
    summary["detector"] = detector_description(cfg)
    summary["rescuer_policy"] = rescuer
    summary["outputs"] = {
        "video": writer.path.name if writer is not None else None,
        "video_frames": writer.frames if writer is not None else 0,
        **_write_figures(record, out_dir, cfg, summary, known_map, layout),
    }
    write_json_atomic(out_dir / "summary.json", summary)
    summary["_wall_s"] = wall_s  # for the printed summary only, never in the file
    return summary


def _run_mission(env, team, seed: int, writer: _VideoWriter | None, progress: bool):
    """The episode, with a video frame every ``FRAME_EVERY`` steps and a progress bar of the phases."""
    from agents.scripted.episode import run_episode

    bar = _progress_bar(env.config.max_cycles, progress)

    def on_step(env_, step: int) -> None:
        if writer is not None and step % FRAME_EVERY == 0:
            writer.add(env_.render())
        if step:
            bar.update(1)
            phases = env_.mission.phase
            bar.set_postfix_str(
                " ".join(f"{a}:{p}" for a, p in zip(env_.possible_agents, phases, strict=True))
            )

    try:
        return run_episode(env, team, seed, on_step=on_step)
    finally:
        bar.close()


def _scenario_description(layout, cfg, seed: int) -> dict:
    hazard = layout.hazard
    return {
        "kind": layout.scenario,
        "seed": seed,
        "victim": layout.victim,
        "terrain": cfg.terrain_kind,
        "fidelity": cfg.fidelity,
        "max_cycles": cfg.max_cycles,
        "hazard": None
        if hazard is None
        else {"kind": hazard.kind, "position_m": list(hazard.position_m), "yaw_rad": hazard.yaw_rad},
    }


def _write_figures(record, out_dir: Path, cfg, summary: dict, known_map: dict, layout) -> dict:
    """The detector figure (and its zoom around the alarm) and the trajectories; returns their names."""
    detector_png = write_detector_figure(record, out_dir / "detector.png", cfg, summary)
    zoom_png = None
    if summary["alarm_t_s"] is not None:
        # The whole mission squeezes the detection into a sliver: the same trace around the alarm.
        start = (summary["entrapped_t_s"] or summary["alarm_t_s"]) - ZOOM_BEFORE_S
        window = (max(start, 0.0), summary["alarm_t_s"] + ZOOM_AFTER_S)
        zoom_png = write_detector_figure(record, out_dir / "detector_alarm.png", cfg, summary, window)
    trajectory_png = write_trajectory_figure(record, out_dir / "trajectories.png", known_map, layout, summary)
    return {
        "detector_figure": detector_png.name,
        "detector_alarm_figure": zoom_png.name if zoom_png is not None else None,
        "trajectory_figure": trajectory_png.name,
    }


def _progress_bar(total: int, enabled: bool):
    from tqdm import tqdm

    return tqdm(
        total=total,
        unit="step",
        desc="rescue",
        file=sys.stderr,
        disable=None if enabled else True,  # None: off when stderr is not a terminal
        leave=False,
        mininterval=0.5,
    )


def detector_description(cfg) -> dict:
    """The onboard detector and alarm of a mission configuration, JSON-ready."""
    model = cfg.detector_model
    name = model if isinstance(model, str) else getattr(model, "name", None) or "custom"
    return {
        "name": cfg.detector,
        "model": name if cfg.detector != "authors" else "authors",
        "alarm_threshold": cfg.alarm_threshold,
        "alarm_hold_s": cfg.alarm_hold_s,
        "alarm_release_hold_s": cfg.alarm_release_hold_s,
        "rate_hz": cfg.sensor_rate,
        "reference_sensors": list(cfg.reference_sensors_per_rover),
    }


def _event_time(summary: dict, agent: str | None, event: str) -> float | None:
    for e in summary["events"]:
        if e["event"] == event and (agent is None or e["agent"] == agent):
            return e["t"]
    return None


def write_detector_figure(
    record, path: Path, cfg, summary: dict, window_s: tuple[float, float] | None = None
) -> Path:
    """The victim's detector trace (the first rover if there is no victim) in the paper's style.

    ``window_s`` limits it to a time span (e.g. around the alarm)."""
    from detector.features import divergence_features
    from detector.model import get_model
    from rescue_env.data.plots import plot_detector_trace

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
    zeros = np.zeros(len(t))
    v_a = np.stack([odom[:, 0], odom[:, 1], zeros], axis=1)
    v_m = np.stack([meas[:, 0], meas[:, 1], zeros], axis=1)
    w_a = np.stack([zeros, zeros, odom[:, 2]], axis=1)
    w_m = np.stack([zeros, zeros, meas[:, 2]], axis=1)
    model = cfg.detector_model if cfg.detector != "authors" else "authors"
    q, speed = divergence_features(v_a, w_a, v_m, w_m, get_model(model).weight)
    markers = {}
    for label, event in (("SOS", "sos_sent"), ("latched", "latched"), ("freed", "freed")):
        when = _event_time(summary, agent, event)
        if when is not None and (window_s is None or window_s[0] <= when <= window_s[1]):
            markers[label] = when
    delay = summary["detection_delay_s"]
    notes = [f"detector {cfg.detector}, alarm at P > {cfg.alarm_threshold:g} for {cfg.alarm_hold_s:g} s"]
    if delay is not None:
        notes.append(f"detection delay {delay:.1f} s")
    return plot_detector_trace(
        t,
        q=q,
        speed_mps=speed,
        series={f"{agent} onboard": {"p_diverged": p[:, 0], "p_stationary": p[:, 1], "p_entrapped": p[:, 2]}},
        entrapped_truth=truth,
        path=path,
        title=f"{agent}'s onboard detector ({record.scenario}{', around the alarm' if window_s else ''}), "
        f"at the {1.0 / (t[1] - t[0]) if len(t) > 1 else 0:g} Hz control rate",
        threshold=cfg.alarm_threshold,
        markers=markers,
        notes=notes,
    )


def write_trajectory_figure(record, path: Path, known_map: dict, layout, summary: dict) -> Path:
    """Top-down true trajectories, routes, the hazard footprint and the tow events."""
    from matplotlib.figure import Figure
    from matplotlib.patches import Polygon

    fig = Figure(figsize=(8, 7), layout="constrained")
    ax = fig.subplots()
    kinds = set()
    for obstacle in known_map["obstacles"]:
        if obstacle.blocking and len(obstacle.footprint_m) >= 3:
            label = None if obstacle.kind in kinds else f"{obstacle.kind} (footprint)"
            kinds.add(obstacle.kind)
            ax.add_patch(
                Polygon(obstacle.footprint_m, closed=True, color="tab:brown", alpha=0.45, lw=0, label=label)
            )
    poses = record.series("true_pose")
    t = np.asarray(record.t_s)
    colours = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:red")
    for i, agent in enumerate(record.agents):
        colour = colours[i % len(colours)]
        route = np.asarray(layout.routes[i])
        loop = np.vstack([route, route[:1]])
        ax.plot(loop[:, 0], loop[:, 1], ls=":", lw=0.8, color=colour, alpha=0.6)
        ax.plot(poses[:, i, 0], poses[:, i, 1], lw=1.6, color=colour, label=agent)
        ax.plot(*poses[0, i, :2], "o", color=colour, ms=5)
        marked = (
            ("entrapped", "sos_sent", "freed", "done")
            if agent == summary["victim"]
            else ("sos_received", "done")
        )
        labelled = 0
        for e in summary["events"]:
            if e["agent"] != agent or e["event"] not in marked:
                continue
            k = min(int(np.searchsorted(t, e["t"])), len(t) - 1)
            ax.plot(*poses[k, i, :2], "x" if e["event"] != "done" else "s", color=colour, ms=7)
            # Events of one rover often happen in one place: stack their labels.
            offset = (4, 4 + 9 * labelled)
            ax.annotate(e["event"], poses[k, i, :2], fontsize=7, xytext=offset, textcoords="offset points")
            labelled += 1
    if record.tow_segments:
        # The line at the latch and at its last tensioned moment.
        for _, a, b in (record.tow_segments[0], record.tow_segments[-1]):
            ax.plot([a[0], b[0]], [a[1], b[1]], color="gold", lw=3, solid_capstyle="round")
        ax.plot([], [], color="gold", lw=3, label="tow line (latch, release)")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    outcome = "success" if summary["success"] else f"failure: {summary['failure_reason']}"
    ax.set_title(f"{record.scenario}, seed {record.seed}: {outcome}", fontsize=10)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    return path


def format_timeline(summary: dict) -> str:
    """The mission's events, one line each, with the detection delay on the alarm line."""
    lines = ["timeline (simulated time):"]
    onset = summary["entrapped_t_s"]
    for e in summary["events"]:
        text = _TIMELINE_TEXT.get(e["event"], e["event"])
        if e["event"] == "sos_sent" and e["agent"] == summary["victim"] and onset is not None:
            if math.isclose(e["t"], summary["alarm_t_s"] or -1):
                text += f" (t + {e['t'] - onset:.1f} s after the entrapment)"
            else:
                text = "SOS re-sent"
        lines.append(f"  t = {e['t']:6.1f} s  {e['agent']:<8} {text}")
    return "\n".join(lines)


def format_summary(summary: dict, out_dir: Path) -> str:
    def num(value, unit="s"):
        return "-" if value is None else f"{value:.1f} {unit}"

    outputs = summary["outputs"]
    files = [
        outputs["video"],
        outputs["detector_figure"],
        outputs["detector_alarm_figure"],
        outputs["trajectory_figure"],
        "summary.json",
    ]
    lines = [
        "summary:",
        f"  scenario          {summary['scenario']['kind']} on {summary['scenario']['terrain']} ground, "
        f"seed {summary['scenario']['seed']}, victim {summary['victim']}, "
        f"rescuer {summary['rescuer']} ({summary['rescuer_policy']})",
        f"  detector          {summary['detector']['name']} ({summary['detector']['model']}), "
        f"alarm at P > {summary['detector']['alarm_threshold']:g}",
        f"  outcome           {'SUCCESS' if summary['success'] else 'FAILURE'}"
        + ("" if summary["failure_reason"] is None else f" ({summary['failure_reason']})"),
        f"  detection delay   {num(summary['detection_delay_s'])}"
        + (" (the alarm rose before the criterion was sampled)" if summary["alarm_before_criterion"] else ""),
        f"  SOS to freed      {num(summary['sos_to_free_s'])}",
        f"  time to free      {num(summary['time_to_free_s'])}",
        f"  simulated         {num(summary['sim_time_s'])} in {summary['_wall_s']:.1f} s wall",
        f"  written to        {out_dir}/: " + ", ".join(f for f in files if f),
    ]
    return "\n".join(lines)


def cli_demo(args) -> int:
    """``rover-rescue demo``: see the module docstring. Exit code 0 on success, 1 on a failed mission."""
    out_dir = (
        Path(args.out) if args.out is not None else Path("out/demo") / f"{args.scenario}-seed{args.seed}"
    )
    kwargs = {
        "seed": args.seed,
        "scenario": args.scenario,
        "rescuer": args.rescuer,
        "out": out_dir,
        "video": not args.no_video,
        "max_cycles": args.max_cycles,
    }
    if args.settings:
        from agents.app.settings import mission_settings

        # Checked before anything is written; the scenario has its own option.
        settings = mission_settings(args.settings, scenario=args.scenario)
        settings.pop("scenario")
        kwargs.update(settings)
    if args.json:
        with stdout_to_stderr():
            summary = run_demo(progress=False, **kwargs)
        summary.pop("_wall_s")
        print(json.dumps(summary, indent=2))
    else:
        summary = run_demo(progress=True, **kwargs)
        print(format_timeline(summary))
        print(format_summary(summary, out_dir))
    return 0 if summary["success"] else 1
