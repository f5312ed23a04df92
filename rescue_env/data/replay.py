"""The paper's experiment replayed through the detectors (``rover-rescue detect replay``).

A trace (any mapping with the log schema's ``t``, the four velocities and
``entrapped_truth``, and optionally ``stuck_truth``: a synthetic trace, a
PyBullet recording, a researcher's own log) is streamed through

- the paper's literal rule (``recursion="paper"``, no floor),
- the paper's rule with the authors' clamp (floor 1e-4),
- the authors' node as deployed (:class:`detector.AuthorsNodeDetector`: 10 Hz, planar speed and
  yaw-rate features, decay filter, clamp; its SOS is its own argmax latch, with no threshold or hold),
- the project's variant of it (``authors' variant``: the same model and smoothing on the paper's
  3-axis features at the sensor rate, under the project's alarm),
- the HMM detector (the default),

all but the authors' two on the paper's fitted model (plus an HMM per extra
preset in ``detector.MODELS``). The true entrapment is the first event of the
chosen ground-truth label (``truth``, :mod:`detector.truth`: ``physical``,
``stuck_truth``, where the trace has it, else ``formal``, ``entrapped_truth``;
gaps under ``MERGE_GAP_S`` merged); the table, the summary and the figure say
which. Each detector's
detection step (first step at or after the true onset with P(entrapped) above
the threshold), SOS step (its alarm's rising edge) and release step (first
step at or after the true end with P(entrapped) back below) are printed, with
the steps at which the posteriors saturate to exactly 0 or 1, and one figure in
the paper's style is written.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import numpy as np

from detector import (
    MODELS,
    PAPER_MODEL,
    AuthorsClampedDetector,
    AuthorsNodeDetector,
    EntrapmentAlarm,
    Episode,
    NaiveBayesEntrapmentDetector,
    NodeEstimate,
    paper_like_trace,
)
from detector.evaluate import events
from detector.truth import TRUTH_DESCRIPTIONS, truth_key
from rescue_env.data.atomic import write_json_atomic

#: Module and function a PyBullet recorder provides to serve ``--source sim``:
#: ``record_paper_trace(seed: int) -> Mapping[str, np.ndarray]`` with the log schema.
SIM_RECORDER = ("rescue_env.data.recording", "record_paper_trace")

THRESHOLD = 0.5

#: Gaps shorter than this in the true label do not end the entrapment (a stuck
#: rover jiggles across eps0); the same rule as :func:`detector.evaluate.events`.
MERGE_GAP_S = 1.0


class TraceSourceUnavailable(RuntimeError):
    """The requested trace source cannot be used in this installation."""


def synthetic_source(seed: int) -> Mapping[str, np.ndarray]:
    """The stand-in trace of :func:`detector.synthetic.paper_like_trace` (noise model in its docstring)."""
    return paper_like_trace(np.random.default_rng(seed))


def _sim_recorder() -> Callable[[int], Mapping[str, np.ndarray]] | None:
    module_name, function_name = SIM_RECORDER
    if importlib.util.find_spec(module_name) is None:
        return None
    return getattr(importlib.import_module(module_name), function_name, None)


def sim_source(seed: int) -> Mapping[str, np.ndarray]:
    """A PyBullet recording of the same experiment, from the simulator's recorder."""
    recorder = _sim_recorder()
    if recorder is None:
        raise TraceSourceUnavailable(
            "--source sim needs a PyBullet recorder providing {}.{}(seed) -> trace mapping, "
            "which is not available yet; use --source synthetic".format(*SIM_RECORDER)
        )
    return recorder(seed)


TRACE_SOURCES: Mapping[str, Callable[[int], Mapping[str, np.ndarray]]] = MappingProxyType(
    {"synthetic": synthetic_source, "sim": sim_source}
)


def default_source() -> str:
    """``sim`` when the recorder exists, else ``synthetic``."""
    return "sim" if _sim_recorder() is not None else "synthetic"


def replay_detectors(interval_s: float) -> dict[str, object]:
    """The detectors the replay compares, fresh, at the trace's sample interval.

    Every preset in :data:`detector.MODELS` besides the paper's and the
    authors' (e.g. one fitted on simulator data) adds an HMM row of its own.
    """
    fitted = {
        f"HMM, {name} model": NaiveBayesEntrapmentDetector(
            model, recursion="hmm", update_interval_s=interval_s
        )
        for name, model in MODELS.items()
        if name not in ("paper", "authors")
    }
    return {
        "literal rule": NaiveBayesEntrapmentDetector(
            PAPER_MODEL, recursion="paper", probability_floor=0.0, update_interval_s=interval_s
        ),
        "clamped rule": NaiveBayesEntrapmentDetector(
            PAPER_MODEL, recursion="paper", probability_floor=1e-4, update_interval_s=interval_s
        ),
        # The node as deployed (10 Hz, planar features, its own argmax latch as the SOS) and the
        # project's variant of it (the paper's features at the sensor rate, under the alarm).
        "authors' node": AuthorsNodeDetector(update_interval_s=interval_s),
        "authors' variant": AuthorsClampedDetector(update_interval_s=interval_s),
        "HMM": NaiveBayesEntrapmentDetector(PAPER_MODEL, recursion="hmm", update_interval_s=interval_s),
        **fitted,
    }


def _first(mask: np.ndarray, start: int = 0) -> int | None:
    hits = np.flatnonzero(mask[start:])
    return int(hits[0]) + start if hits.size else None


@dataclass(frozen=True)
class DetectorRun:
    """One detector's outputs over the trace and the steps that matter."""

    p_diverged: np.ndarray = field(repr=False)
    p_stationary: np.ndarray = field(repr=False)
    p_entrapped: np.ndarray = field(repr=False)
    raised: np.ndarray = field(repr=False)
    detection_step: int | None
    sos_step: int | None
    release_step: int | None
    saturation: dict[str, int | None]

    def summary(self) -> dict:
        return {
            "detection_step": self.detection_step,
            "sos_step": self.sos_step,
            "release_step": self.release_step,
            "saturation_step": self.saturation,
        }


@dataclass(frozen=True)
class ReplayResult:
    """Outputs of :func:`run_replay`; ``truth`` names the label ``truth_label`` holds (``formal``...)."""

    t_s: np.ndarray = field(repr=False)
    q: np.ndarray = field(repr=False)
    speed_mps: np.ndarray = field(repr=False)
    truth_label: np.ndarray = field(repr=False)
    onset_step: int | None
    end_step: int | None
    runs: dict[str, DetectorRun]
    truth: str = "formal"

    def summary(self) -> dict:
        """JSON-ready steps per detector."""
        out = {
            "truth": self.truth,
            "truth_description": TRUTH_DESCRIPTIONS[self.truth],
            "onset_step": self.onset_step,
            "end_step": self.end_step,
            "detectors": {},
        }
        inside = slice(self.onset_step, self.end_step)
        for name, run in self.runs.items():
            peak = float(run.p_entrapped[inside].max()) if self.onset_step is not None else None
            out["detectors"][name] = {**run.summary(), "max_p_entrapped_while_entrapped": peak}
        return out

    def table(self) -> str:
        """Human-readable lines, one per detector."""

        def step(value: int | None) -> str:
            return "never" if value is None else str(value)

        lines = [
            f"ground truth: {TRUTH_DESCRIPTIONS[self.truth]}",
            f"true entrapment: steps {step(self.onset_step)}..{step(self.end_step)} "
            f"(dt = {float(np.median(np.diff(self.t_s))) * 1e3:g} ms)",
            f"{'detector':<17}{'detect':>8}{'SOS':>8}{'release':>9}  saturation (exactly 0 or 1)",
        ]
        for name, run in self.runs.items():
            saturated = [f"{key} at {value}" for key, value in run.saturation.items() if value is not None]
            lines.append(
                f"{name:<17}{step(run.detection_step):>8}{step(run.sos_step):>8}{step(run.release_step):>9}  "
                + (", ".join(saturated) if saturated else "none")
            )
        return "\n".join(lines)


def run_replay(
    trace: Mapping[str, np.ndarray], threshold: float = THRESHOLD, truth: str | None = None
) -> ReplayResult:
    """Stream ``trace`` through :func:`replay_detectors` one sample at a time.

    ``truth`` picks the ground-truth label (:func:`detector.truth.truth_key`:
    ``"formal"``, ``"physical"``, or None for physical where the trace has it).

    Raises:
        ValueError: the trace lacks a key (or the named label), has bad shapes or
            non-finite values, or is not uniformly sampled.
    """
    choice, key = truth_key(trace, truth)
    episode = Episode.from_trace(trace, label_key=key, name="replay")
    dt = episode.interval_s
    truth = episode.label == 1
    first_event = next(iter(events(episode.label, episode.t_s, MERGE_GAP_S)), None)
    onset, end = (None, None) if first_event is None else first_event
    if end is not None and end >= truth.size:
        end = None  # still entrapped when the trace ends
    twists = (episode.v_assumed, episode.w_assumed, episode.v_measured, episode.w_measured)
    n = episode.t_s.size
    runs: dict[str, DetectorRun] = {}
    q = speed = None
    for name, detector in replay_detectors(dt).items():
        alarm = EntrapmentAlarm(threshold=threshold, update_interval_s=dt)
        out = {key: np.empty(n) for key in ("p_diverged", "p_stationary", "p_entrapped", "q", "speed_mps")}
        raised = np.empty(n, dtype=bool)
        for k in range(n):
            estimate = detector.update(*(x[k] for x in twists))
            for key in out:
                out[key][k] = getattr(estimate, key)
            # The deployed node's SOS is its latched status, with no threshold or hold.
            raised[k] = estimate.latched if isinstance(estimate, NodeEstimate) else alarm.update(estimate)
        if name == "HMM":  # raw features (the authors' detectors see smoothed ones)
            q, speed = out["q"], out["speed_mps"]
        above = out["p_entrapped"] > threshold
        saturation = {
            "P(D)=0": _first(out["p_diverged"] == 0.0),
            "P(D)=1": _first(out["p_diverged"] == 1.0),
            "P(M)=0": _first(out["p_stationary"] == 0.0),
            "P(M)=1": _first(out["p_stationary"] == 1.0),
        }
        runs[name] = DetectorRun(
            p_diverged=out["p_diverged"],
            p_stationary=out["p_stationary"],
            p_entrapped=out["p_entrapped"],
            raised=raised,
            detection_step=None if onset is None else _first(above, onset),
            sos_step=None if onset is None else _first(raised, onset),
            # A release only means something after a detection.
            release_step=None if end is None or not above[onset:end].any() else _first(~above, end),
            saturation=saturation,
        )
    return ReplayResult(
        t_s=episode.t_s,
        q=q,
        speed_mps=speed,
        truth_label=truth,
        onset_step=onset,
        end_step=end,
        runs=runs,
        truth=choice,
    )


def write_figure(result: ReplayResult, path: str | Path, title: str | None = None) -> Path:
    """The paper-style figure of a replay."""
    from rescue_env.data.plots import plot_detector_trace

    series = {
        name: {"p_diverged": run.p_diverged, "p_stationary": run.p_stationary, "p_entrapped": run.p_entrapped}
        for name, run in result.runs.items()
    }
    markers = {}
    hmm = result.runs.get("HMM")
    if hmm is not None and hmm.sos_step is not None:
        markers["HMM SOS"] = float(result.t_s[hmm.sos_step])
    notes = []
    literal = result.runs.get("literal rule")
    if literal is not None:
        saturated = [
            f"{key} from step {value}" for key, value in literal.saturation.items() if value is not None
        ]
        if saturated:
            notes.append("literal rule saturates: " + ", ".join(saturated))
            notes.append("(exact 0 is absorbing: it never flags the entrapment)")
    return plot_detector_trace(
        result.t_s,
        q=result.q,
        speed_mps=result.speed_mps,
        series=series,
        entrapped_truth=result.truth_label,
        path=path,
        title=title,
        threshold=THRESHOLD,
        markers=markers,
        notes=notes,
        truth_label=f"ground truth: {TRUTH_DESCRIPTIONS[result.truth]}",
    )


def load_trace(source: str | None, seed: int) -> tuple[str, Mapping[str, np.ndarray]]:
    """``(source actually used, trace)``; ``None`` picks :func:`default_source`."""
    name = default_source() if source is None else source
    if name not in TRACE_SOURCES:
        raise ValueError(f"source must be one of {sorted(TRACE_SOURCES)}, got {source!r}")
    return name, TRACE_SOURCES[name](seed)


def replay(
    out: str | Path, seed: int = 0, source: str | None = None, truth: str | None = None
) -> tuple[ReplayResult, Path]:
    """Load a trace, run the replay, write ``detector_replay.png`` and ``replay_summary.json`` to ``out``.

    ``truth`` as :func:`run_replay` (the synthetic trace has the formal label only).
    """
    name, trace = load_trace(source, seed)
    result = run_replay(trace, truth=truth)
    out = Path(out)
    figure = write_figure(
        result, out / "detector_replay.png", title=f"Entrapment detection replay ({name} trace, seed {seed})"
    )
    summary = {"source": name, "seed": seed, "threshold": THRESHOLD, **result.summary()}
    write_json_atomic(out / "replay_summary.json", summary)
    return result, figure


def cli_replay(args: argparse.Namespace) -> int:
    """``rover-rescue detect replay --out DIR --seed N --source synthetic|sim --truth formal|physical``."""
    try:
        result, figure = replay(
            args.out, seed=args.seed, source=args.source, truth=getattr(args, "truth", None)
        )
    except TraceSourceUnavailable as error:
        print(f"rover-rescue: error: {error}", file=sys.stderr)
        return 2
    print(result.table())
    print(f"figure: {figure}")
    return 0
