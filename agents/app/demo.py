"""``rover-rescue demo``: the scripted rescue end to end, with a video, two figures, a timeline and a summary.

One mission of :mod:`rescue_env.envs.mission_env` with its default configuration
(the embedded scenario: two rovers on rocky ground, one drives onto the
hazard) is run by :class:`agents.scripted.behaviours.team.ScriptedTeam` under a progress
bar. Written to ``--out`` (default ``out/demo/SCENARIO-seedSEED``):

* ``rescue.mp4`` (1280 x 720 at 20 fps by default: ``--resolution``, ``--fps``) and
  ``rescue_preview.gif`` (480 px wide, 4 fps; the video itself if imageio-ffmpeg is
  missing): a frame per control step, composed by :mod:`agents.app.video` of a 3-D
  view that frames the rescue (rovers painted by role, named), a top-down map, a strip
  chart of P(entrapped) and tow tension, and the status of each rover;
* ``detector.png``: the victim's detector trace in the paper's style
  (:func:`agents.app.demo_figures.detector_figure`: Q, the measured and the
  odometry speed, P(D), P(M) and P(entrapped) against time, the formal
  criterion shaded and the physical stuck label hatched, the latched alarm,
  the SOS, latch and freed times marked), at the control rate from the observations;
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

from agents.app.demo_figures import write_detector_figure, write_trajectory_figure
from agents.app.video import VideoRecorder
from agents.app.video_config import VideoConfig
from rescue_env.data.atomic import write_json_atomic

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
    "claw_slipped": "the claw slipped off the hook (re-latches)",
    "docking_missed": "docking missed (tries again)",
    "tow_stalled": "the tow stalled (releases, re-docks)",
    "hook_switched": "the rescue moves to the other hook",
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


def run_demo(
    seed: int = 0,
    scenario: str = "high_centered",
    rescuer: str = "scripted",
    out: str | Path = "out/demo",
    video: bool = True,
    max_cycles: int | None = None,
    progress: bool = True,
    video_config: VideoConfig | None = None,
    bag: str | Path | None = None,
    **config,
) -> dict:
    """Run the demo mission and write its outputs; returns the summary (also in ``summary.json``).

    ``video_config`` sets the video's size and rate (default :class:`VideoConfig`: 1280 x 720, 20 fps).
    ``bag`` also writes the mission as a ROS bag there (:mod:`agents.app.demo_bag`).
    ``config`` overrides :class:`rescue_env.mission.config.MissionConfig` fields (e.g.
    ``fidelity="fast"`` in tests).
    """
    import rescue_env
    from agents.scripted.behaviours.team import ScriptedTeam
    from agents.scripted.episode import summarize

    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed must be a non-negative int, got {seed!r}")
    if max_cycles is not None:
        if isinstance(max_cycles, bool) or not isinstance(max_cycles, int) or max_cycles < 1:
            raise ValueError(f"max_cycles must be a positive int, got {max_cycles!r}")
        config["max_cycles"] = max_cycles
    factory = rescuer_factory(rescuer)
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    # The video composes its own frames (agents.app.video): the env's render() is not used.
    env = rescue_env.parallel_env(render_mode=None, scenario=scenario, **config)
    team = ScriptedTeam.for_env(env, rescuer_factory=factory)
    writer = VideoRecorder(out_dir, video_config) if video else None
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
        "video_preview": writer.preview_path.name if writer is not None and writer.preview_path else None,
        "video_size_px": [writer.config.width_px, writer.config.height_px] if writer is not None else None,
        "video_fps": writer.config.fps if writer is not None else None,
        **_write_figures(record, out_dir, cfg, summary, known_map, layout),
    }
    if bag is not None:
        from agents.app.demo_bag import write_demo_bag

        summary["outputs"]["bag"] = str(write_demo_bag(record, bag, cfg.control_rate_hz, summary["scenario"]))
    write_json_atomic(out_dir / "summary.json", summary)
    summary["_wall_s"] = wall_s  # for the printed summary only, never in the file
    return summary


def _run_mission(env, team, seed: int, writer: VideoRecorder | None, progress: bool):
    """The episode, with a video frame every control step and a progress bar of the phases."""
    from agents.scripted.episode import run_episode

    bar = _progress_bar(env.config.max_cycles, progress)

    def on_step(env_, step: int) -> None:
        if writer is not None:
            writer.add(env_)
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
    hazards = [
        {"kind": h.kind, "position_m": list(h.position_m), "yaw_rad": h.yaw_rad} for h in layout.hazards
    ]
    return {
        "kind": layout.scenario,
        "seed": seed,
        "victim": layout.victim,
        "victims": list(layout.victims),
        "terrain": cfg.terrain_kind,
        "fidelity": cfg.fidelity,
        "max_cycles": cfg.max_cycles,
        "hazard": hazards[0] if hazards else None,
        "hazards": hazards,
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


def format_timeline(summary: dict) -> str:
    """The mission's events, one line each, with each victim's detection delay on its alarm line."""
    lines = ["timeline (simulated time):"]
    victims = {v["victim"]: v for v in summary.get("victims", ())}
    # The (first) victim's alarm line uses the summary's own figures.
    victims[summary["victim"]] = {
        "entrapped_t_s": summary["entrapped_t_s"],
        "alarm_t_s": summary["alarm_t_s"],
    }
    for e in summary["events"]:
        text = _TIMELINE_TEXT.get(e["event"], e["event"])
        victim = victims.get(e["agent"])
        if e["event"] == "sos_sent" and victim is not None and victim["entrapped_t_s"] is not None:
            if math.isclose(e["t"], victim["alarm_t_s"] or -1):
                text += f" (t + {e['t'] - victim['entrapped_t_s']:.1f} s after the entrapment)"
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
        outputs.get("video_preview"),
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
        f"  ground truth      stuck_truth (physical) held {num(summary['truth_s']['stuck_truth'])}, "
        f"entrapped_truth (formal criterion) {num(summary['truth_s']['entrapped_truth'])}",
        *(
            f"  victim {v['victim']:<10} {'freed' if v['freed'] else 'NOT freed'}, "
            f"time to free {num(v['time_to_free_s'])}, rescuer {v['rescuer'] or '-'}"
            for v in summary.get("victims", ())
            if len(summary["victims"]) > 1
        ),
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
        "video_config": VideoConfig(width_px=args.resolution[0], height_px=args.resolution[1], fps=args.fps),
        "bag": args.bag,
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
