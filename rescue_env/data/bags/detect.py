"""``rover-rescue detect run``: the detector over any rover log, its outputs and, given a label, its metrics.

:func:`detect_run` reads the log (:func:`~.inputs.load_input`), streams it
through :class:`detector.NaiveBayesEntrapmentDetector` and an
:class:`detector.EntrapmentAlarm` at the grid's interval, and writes to the
output folder, each file atomically:

- ``detections.csv``: one row per grid sample: ``t`` (s, the log's clock),
  ``elapsed_s``, ``p_diverged``, ``p_stationary``, ``p_entrapped``, ``q``,
  ``speed_mps``, ``status`` (``entrapped``, ``slipping``, ``moving``,
  ``stopped``), ``alarm`` (0/1, latched), ``sos`` (1 at the alarm's rising
  edge), ``in_gap`` (1 where a source was held across a gap), ``valid`` (0 where
  the detector skipped the sample, holding its posteriors: a gap, or a
  reference the log marks stale; ``q`` and ``speed_mps`` are then ``nan``) and,
  with a label, ``label`` (1, 0, -1 undefined);
- ``summary.json``: the input (format, sources, frames, clocks, each stream's
  rate, gaps, out-of-order and duplicate stamps), the detector's settings,
  the alarms, and with a label :func:`detector.evaluate_traces`' metrics;
- ``detections.png``: the paper-style figure (if matplotlib is installed).
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from detector import EntrapmentAlarm, NaiveBayesEntrapmentDetector, evaluate_traces
from rescue_env.data.atomic import atomic_path, write_json_atomic
from rescue_env.data.bags.inputs import DetectorInput, input_from_log, load_input
from rescue_env.data.bags.writer import STATUS_NAMES, write_log_bag
from rescue_env.data.logs import RoverLog

__all__ = [
    "DetectConfig",
    "Detections",
    "cli_detect_run",
    "detect_run",
    "log_detections",
    "save_log_bag",
    "run_detector_on",
]

#: Samples per detector window: bounds the memory of a vectorised window on long logs.
WINDOW_SAMPLES = 65_536


@dataclass(frozen=True)
class DetectConfig:
    """The detector and alarm ``detect run`` uses.

    Attributes:
        model: a preset of :data:`detector.MODELS` (``sim`` is fitted on the simulator's logs).
        recursion: ``hmm`` (the default, robust) or ``paper`` (the paper's rule, clamped).
        threshold: P(entrapped) above which the alarm counts.
        hold_s, release_hold_s: the alarm's holds before raising and before releasing.
    """

    model: str = "sim"
    recursion: Literal["hmm", "paper"] = "hmm"
    threshold: float = 0.5
    hold_s: float = 0.5
    release_hold_s: float = 0.5

    def __post_init__(self) -> None:
        if self.recursion not in ("hmm", "paper"):
            raise ValueError(f"DetectConfig.recursion must be 'hmm' or 'paper', got {self.recursion!r}")
        if not (math.isfinite(self.threshold) and 0.0 < self.threshold < 1.0):
            raise ValueError(f"DetectConfig.threshold must lie in (0, 1), got {self.threshold!r}")


@dataclass(frozen=True)
class Detections:
    """The detector's outputs, (T,) each."""

    p_diverged: np.ndarray = field(repr=False)
    p_stationary: np.ndarray = field(repr=False)
    p_entrapped: np.ndarray = field(repr=False)
    q: np.ndarray = field(repr=False)
    speed_mps: np.ndarray = field(repr=False)
    status: np.ndarray = field(repr=False)
    moving: np.ndarray = field(repr=False)
    alarm: np.ndarray = field(repr=False)

    @property
    def sos(self) -> np.ndarray:
        """The alarm's rising edges."""
        return self.alarm & ~np.concatenate([[False], self.alarm[:-1]])

    def as_arrays(self) -> dict[str, np.ndarray]:
        """The mapping :func:`rescue_env.data.bags.writer.write_log_bag` takes."""
        return {
            "p_diverged": self.p_diverged,
            "p_stationary": self.p_stationary,
            "p_entrapped": self.p_entrapped,
            "status": self.status,
            "alarm": self.alarm,
        }


def run_detector_on(
    v_assumed: np.ndarray,
    w_assumed: np.ndarray,
    v_measured: np.ndarray,
    w_measured: np.ndarray,
    interval_s: float,
    config: DetectConfig | None = None,
    valid: np.ndarray | None = None,
) -> Detections:
    """Stream (T, 3) body-frame twists sampled every ``interval_s`` through the detector and the alarm.

    ``valid`` (T,) marks the samples to fold in (None: all); at the others the detector holds its
    posteriors and reports NaN ``q`` and ``speed_mps``.
    """
    config = config or DetectConfig()
    detector = NaiveBayesEntrapmentDetector(
        config.model, recursion=config.recursion, update_interval_s=interval_s
    )
    alarm = EntrapmentAlarm(config.threshold, config.hold_s, config.release_hold_s, interval_s)
    keys = ("p_diverged", "p_stationary", "p_entrapped", "q", "speed_mps", "status", "moving")
    parts: dict[str, list[np.ndarray]] = {key: [] for key in (*keys, "alarm")}
    for start in range(0, v_assumed.shape[0], WINDOW_SAMPLES):
        window = slice(start, start + WINDOW_SAMPLES)
        present = None if valid is None else valid[window]
        estimate = detector.update_window(
            v_assumed[window], w_assumed[window], v_measured[window], w_measured[window], valid=present
        )
        for key in keys:
            parts[key].append(np.asarray(getattr(estimate, key)))
        parts["alarm"].append(np.asarray(alarm.update_window(estimate).raised, dtype=bool))
    return Detections(**{key: np.concatenate(value) for key, value in parts.items()})


def log_detections(log: RoverLog, config: DetectConfig | None = None) -> Detections:
    """The detector over a project log, exactly as ``detect run`` runs it on the log's file."""
    inp = input_from_log(log)
    return run_detector_on(
        inp.v_assumed, inp.w_assumed, inp.v_measured, inp.w_measured, inp.interval_s, config, inp.valid
    )


def save_log_bag(
    log: RoverLog, path: str | Path, fmt: str, events: tuple[tuple[float, str], ...] = ()
) -> Path:
    """``log`` as a bag of format ``fmt`` with the detector's posteriors, status and alarm on it."""
    return write_log_bag(log, path, fmt, detections=log_detections(log).as_arrays(), events=events)


def _finite_or_none(value: Any) -> Any:
    """JSON has no NaN: metrics that do not exist (no event, no release) become null."""
    if isinstance(value, dict):
        return {k: _finite_or_none(v) for k, v in value.items()}
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _alarms(t_s: np.ndarray, elapsed_s: np.ndarray, alarm: np.ndarray) -> list[dict[str, float | None]]:
    edges = np.diff(np.concatenate([[False], alarm, [False]]).astype(np.int8))
    rises, falls = np.flatnonzero(edges > 0), np.flatnonzero(edges < 0)
    out = []
    for rise, fall in zip(rises.tolist(), falls.tolist(), strict=True):
        out.append(
            {
                "raised_t": float(t_s[rise]),
                "raised_elapsed_s": float(elapsed_s[rise]),
                "released_t": float(t_s[fall]) if fall < t_s.size else None,
            }
        )
    return out


def _evaluation(inp: DetectorInput, det: Detections, config: DetectConfig) -> dict[str, Any] | None:
    if inp.label is None:
        return None
    report = evaluate_traces(
        [inp.elapsed_s],
        [det.p_entrapped],
        [det.moving],
        [inp.label],
        threshold=config.threshold,
        hold_s=config.hold_s,
        release_hold_s=config.release_hold_s,
        probabilistic=True,
    )
    return _finite_or_none(report.to_dict())


def write_detections_csv(path: Path, inp: DetectorInput, det: Detections) -> Path:
    """``detections.csv`` (columns in the module docstring); floats with 17 significant digits."""
    header = ["t", "elapsed_s", "p_diverged", "p_stationary", "p_entrapped", "q", "speed_mps", "status"]
    header += ["alarm", "sos", "in_gap", "valid"] + (["label"] if inp.label is not None else [])
    elapsed = inp.elapsed_s
    floats = np.column_stack(
        [inp.t_s, elapsed, det.p_diverged, det.p_stationary, det.p_entrapped, det.q, det.speed_mps]
    )
    flags = [det.alarm.astype(int), det.sos.astype(int), inp.in_gap.astype(int), inp.valid.astype(int)]
    if inp.label is not None:
        flags.append(inp.label.astype(int))
    flag_rows = np.column_stack(flags).tolist()
    statuses = [STATUS_NAMES[s] for s in det.status.tolist()]
    lines = [",".join(header)]
    for row, status, flag in zip(floats.tolist(), statuses, flag_rows, strict=True):
        lines.append(",".join([*(f"{x:.17g}" for x in row), status, *(str(f) for f in flag)]))
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    return path


def _figure(
    path: Path, inp: DetectorInput, det: Detections, config: DetectConfig
) -> tuple[Path | None, str | None]:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return None, "matplotlib is not installed (pip install -e .[viz])"
    from rescue_env.data.plots import plot_detector_trace

    rises = np.flatnonzero(det.sos)
    markers = {"SOS": float(inp.elapsed_s[rises[0]])} if rises.size else {}
    truth = inp.label == 1 if inp.label is not None else np.zeros(inp.t_s.size, dtype=bool)
    label = f"HMM, {config.model} model" if config.recursion == "hmm" else f"paper rule, {config.model} model"
    figure = plot_detector_trace(
        inp.elapsed_s,  # an epoch clock would make an unreadable axis
        q=det.q,
        speed_mps=det.speed_mps,
        series={
            label: {
                "p_diverged": det.p_diverged,
                "p_stationary": det.p_stationary,
                "p_entrapped": det.p_entrapped,
            }
        },
        entrapped_truth=truth,
        path=path,
        title=f"Entrapment detection: {Path(inp.report['input']).name}",
        threshold=config.threshold,
        markers=markers,
        notes=[] if inp.label is not None else ["no ground-truth label in this log"],
        alarm=det.alarm,
    )
    return figure, None


def detect_run(
    input_path: str | Path,
    out: str | Path,
    *,
    assumed: str | None = None,
    measured: str | None = None,
    label: str | None = None,
    columns: tuple[str, ...] = (),
    rate_hz: float | None = None,
    max_gap_s: float = 0.25,
    config: DetectConfig | None = None,
    figure: bool = True,
    rover: str | None = None,
) -> tuple[dict[str, Any], DetectorInput, Detections]:
    """Run the detector on a log and write the outputs to ``out``; returns ``(summary, input, detections)``.

    The arguments are those of :func:`~.inputs.load_input`, the detector's :class:`DetectConfig` and
    whether to draw the figure.
    """
    config = config or DetectConfig()
    inp = load_input(
        input_path,
        assumed=assumed,
        measured=measured,
        label=label,
        columns=columns,
        rate_hz=rate_hz,
        max_gap_s=max_gap_s,
        rover=rover,
    )
    det = run_detector_on(
        inp.v_assumed, inp.w_assumed, inp.v_measured, inp.w_measured, inp.interval_s, config, inp.valid
    )
    out = Path(out)
    files: dict[str, str | None] = {"detections": str(write_detections_csv(out / "detections.csv", inp, det))}
    figure_path, figure_note = (
        _figure(out / "detections.png", inp, det, config) if figure else (None, "not asked for")
    )
    files["figure"] = str(figure_path) if figure_path is not None else None
    summary = {
        **inp.report,
        "n_samples": int(inp.t_s.size),
        "t_start": float(inp.t_s[0]),
        "t_end": float(inp.t_s[-1]),
        "detector": {
            "class": "NaiveBayesEntrapmentDetector",
            "model": config.model,
            "recursion": config.recursion,
            "update_interval_s": inp.interval_s,
            "threshold": config.threshold,
            "hold_s": config.hold_s,
            "release_hold_s": config.release_hold_s,
        },
        "entrapped_fraction": float(np.mean(det.p_entrapped > config.threshold)),
        "alarms": _alarms(inp.t_s, inp.elapsed_s, det.alarm),
        "evaluation": _evaluation(inp, det, config),
        "figure_note": figure_note,
        "files": files,
    }
    files["summary"] = str(out / "summary.json")
    write_json_atomic(out / "summary.json", _finite_or_none(summary))
    return summary, inp, det


def format_summary(summary: dict[str, Any]) -> str:
    """A few lines for the terminal."""
    lines = [
        f"{summary['input']}: {summary['format']}, {summary['n_samples']} samples "
        f"at {summary['rate_hz']:g} Hz ({summary['t_end'] - summary['t_start']:.1f} s), "
        f"{summary['grid_samples_in_gaps']} in gaps",
    ]
    for stream in summary["streams"]:
        lines.append(
            f"  {stream['source']}: {stream['n_messages']} messages, {stream['n_gaps']} gaps, "
            f"{stream['out_of_order']} out of order, {stream['duplicates']} duplicate stamps "
            f"({stream['clock']})"
        )
    alarms = summary["alarms"]
    first = f", first SOS {alarms[0]['raised_elapsed_s']:.2f} s in" if alarms else ""
    lines.append(f"alarms: {len(alarms)}{first}")
    evaluation = summary["evaluation"]
    if evaluation is not None:
        delay = evaluation["detection_delay_s"]["median"]
        lines.append(
            f"label {summary['label']}: {evaluation['n_detected']}/{evaluation['n_events']} events detected"
            + (f" (median delay {delay:.2f} s)" if delay is not None else "")
            + f", {evaluation['n_false_alarms']} false alarms, AUC {evaluation['auc']}"
        )
    lines += [f"{name}: {path}" for name, path in summary["files"].items() if path is not None]
    return "\n".join(lines)


def cli_detect_run(args: argparse.Namespace) -> int:
    """``rover-rescue detect run --input FILE --out DIR [...]``."""
    config = DetectConfig(
        model=args.model,
        recursion=args.recursion,
        threshold=args.threshold,
        hold_s=args.hold,
        release_hold_s=args.release_hold,
    )
    summary, _, _ = detect_run(
        args.input,
        args.out,
        assumed=args.assumed,
        measured=args.measured,
        label=args.label,
        columns=tuple(args.column or ()),
        rate_hz=args.rate_hz,
        max_gap_s=args.max_gap,
        config=config,
        figure=not args.no_figure,
        rover=args.rover,
    )
    print(format_summary(summary))
    return 0
