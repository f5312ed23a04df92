"""Fitting the entrapment model on simulated data, judged on held-out seeds (``rover-rescue detect fit``).

1. Record the four scenarios (:mod:`rescue_env.data.scenarios`) over training
   seeds ``0 .. n-1`` with :func:`rescue_env.data.recording.record`.
2. Label every sample from ground truth with the tolerances stored in its
   log (:func:`class_labels`): *diverged* when the odometry exceeds the true
   twist by more than ``eps_ag``, *moving* when the true twist is at least
   ``eps0``; samples whose velocity reference is invalid are left out. Compute
   the detector's features (``Q`` with the authors' weight R, ``|v_m|``) from
   the sensors (:func:`detector.features.divergence_features`) and fit the
   four densities with :func:`detector.fit.fit_labelled`, dropping diverged
   samples with ``Q <= 0.075`` as the paper did.
3. Record held-out seeds (from :data:`EVAL_SEED_START` on, never used for
   fitting) and run :func:`detector.evaluate.evaluate` for the paper's model,
   the authors' re-tuned model and the sim-fitted one, each in the detector's
   default HMM filter and in the paper's recursion with the authors' clamp, plus
   the authors' node as deployed and the project's variant of it: detection delay, misses,
   false alarms per hour of nominal driving, release delay, AUC and Brier score.

The shipped preset :data:`detector.sim_model.SIM_MODEL` holds the output of
``rover-rescue detect fit`` with its defaults.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from detector import (
    AUTHORS_MODEL,
    AUTHORS_WEIGHT,
    PAPER_MIN_DIVERGED_Q,
    PAPER_MODEL,
    AuthorsClampedDetector,
    AuthorsNodeDetector,
    CriterionThresholds,
    EntrapmentModel,
    Episode,
    EvaluationReport,
    FitReport,
    NaiveBayesEntrapmentDetector,
    divergence_features,
    evaluate,
    fit_labelled,
)
from detector.criteria import twist_norm
from rescue_env.data.atomic import write_json_atomic
from rescue_env.data.logs import RoverLog
from rescue_env.data.recording import RecordingConfig, ScenarioSimulation, log_summary, record
from rescue_env.data.scenarios import SCENARIO_NAMES

__all__ = [
    "EVAL_SEED_START",
    "FitResult",
    "candidate_detectors",
    "class_labels",
    "cli_fit",
    "evaluate_logs",
    "fit_logs",
    "record_scenarios",
    "run_fit",
]

#: Held-out seeds start here, far from any training seed.
EVAL_SEED_START = 1000
#: Scenarios with an entrapment, whose detection delays are also reported apart.
HAZARD_SCENARIOS = ("high_centered", "jiggling")
#: Row of the evaluation whose model is being judged for the detector's default.
DEFAULT_RECURSION = "hmm"


def class_labels(log: RoverLog) -> tuple[np.ndarray, np.ndarray]:
    """Per-sample ``(diverged, moving)`` labels from ground truth: int8 1, 0, or -1 (left out).

    Uses the criterion tolerances stored in the log's metadata, so the classes
    agree with its ``entrapped_truth`` (entrapped = diverged and not moving).
    """
    th = CriterionThresholds(**log.metadata.criterion)
    length = th.angular_scale_m
    driven = twist_norm(log.v_assumed - log.v_true, log.w_assumed - log.w_true, length) > th.eps_ag_mps
    moving = twist_norm(log.v_true, log.w_true, length) >= th.eps0_mps
    diverged = driven.astype(np.int8)
    movement = moving.astype(np.int8)
    invalid = ~log.measured_valid
    diverged[invalid] = -1
    movement[invalid] = -1
    return diverged, movement


def fit_logs(logs: Sequence[RoverLog], min_diverged_q: float = PAPER_MIN_DIVERGED_Q) -> FitReport:
    """Fit an :class:`EntrapmentModel` (authors' weight R) to labelled logs."""
    if not logs:
        raise ValueError("fit_logs needs at least one log")
    q, speed, diverged, moving = [], [], [], []
    for log in logs:
        if not isinstance(log, RoverLog):
            raise ValueError(f"fit_logs takes RoverLog objects, got {type(log).__name__}")
        fq, fs = divergence_features(
            log.v_assumed, log.w_assumed, log.v_measured, log.w_measured, AUTHORS_WEIGHT
        )
        d, m = class_labels(log)
        q.append(fq)
        speed.append(fs)
        diverged.append(d)
        moving.append(m)
    return fit_labelled(
        np.concatenate(q),
        np.concatenate(speed),
        np.concatenate(diverged),
        np.concatenate(moving),
        weight=AUTHORS_WEIGHT,
        min_diverged_q=min_diverged_q,
    )


def candidate_detectors(fitted: EntrapmentModel, interval_s: float = 0.01) -> dict[str, Any]:
    """The detectors the evaluation compares, fresh, keyed ``"<model> <recursion>"``."""
    models = {"paper": PAPER_MODEL, "authors": AUTHORS_MODEL, "sim": fitted}
    detectors: dict[str, Any] = {}
    for name, model in models.items():
        detectors[f"{name} hmm"] = NaiveBayesEntrapmentDetector(
            model, recursion="hmm", update_interval_s=interval_s
        )
    for name, model in models.items():
        detectors[f"{name} clamped"] = NaiveBayesEntrapmentDetector(
            model, recursion="paper", probability_floor=1e-4, update_interval_s=interval_s
        )
    detectors["authors' node"] = AuthorsNodeDetector(update_interval_s=interval_s)  # as deployed, 10 Hz
    detectors["authors' variant"] = AuthorsClampedDetector(update_interval_s=interval_s)
    return detectors


def evaluate_logs(logs: Sequence[RoverLog], detectors: Mapping[str, Any]) -> dict[str, EvaluationReport]:
    """:func:`detector.evaluate.evaluate` of every detector on the same episodes."""
    if not logs:
        raise ValueError("evaluate_logs needs at least one log")
    episodes = [Episode.from_trace(log, name=f"{log.metadata.scenario}/{log.metadata.seed}") for log in logs]
    return {name: evaluate(detector, episodes) for name, detector in detectors.items()}


def record_scenarios(
    seeds: Sequence[int],
    duration_s: float | None = None,
    config: RecordingConfig | None = None,
    scenarios: Sequence[str] = SCENARIO_NAMES,
    progress: bool = False,
) -> list[RoverLog]:
    """One log per (scenario, seed), scenarios in the given order; one simulation reused throughout."""
    logs = []
    with ScenarioSimulation(1, config) as simulation:
        for name in scenarios:
            for seed in seeds:
                logs.append(record(name, seed, duration_s, simulation=simulation))
                if progress:
                    print(f"  recorded {name} seed {seed}", file=sys.stderr, flush=True)
    return logs


def best_model(evaluation: Mapping[str, EvaluationReport]) -> str:
    """The model that works best in the default recursion: fewest false alarms per hour, then misses,
    then the median detection delay."""
    rows = {k.split()[0]: v for k, v in evaluation.items() if k.endswith(f" {DEFAULT_RECURSION}")}

    def key(name: str) -> tuple[float, int, float]:
        r = rows[name]
        delay = r.detection_delay_s.median
        return (r.false_alarms_per_hour, r.n_missed, math.inf if math.isnan(delay) else delay)

    return min(rows, key=key)


@dataclass(frozen=True)
class FitResult:
    """What :func:`run_fit` found."""

    train_seeds: tuple[int, ...]
    eval_seeds: tuple[int, ...]
    duration_s: float | None
    fit: FitReport
    evaluation: dict[str, EvaluationReport]
    by_scenario: dict[str, dict[str, EvaluationReport]]
    best: str
    recordings: dict[str, list[dict[str, Any]]]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (NaN becomes None)."""
        return _json_clean(
            {
                "train_seeds": list(self.train_seeds),
                "eval_seeds": list(self.eval_seeds),
                "duration_s": self.duration_s,
                "fit": self.fit.to_dict(),
                "paper_model": PAPER_MODEL.to_dict(),
                "authors_model": AUTHORS_MODEL.to_dict(),
                "evaluation": {name: report.to_dict() for name, report in self.evaluation.items()},
                "evaluation_by_scenario": {
                    scenario: {name: report.to_dict() for name, report in reports.items()}
                    for scenario, reports in self.by_scenario.items()
                },
                "best_model": self.best,
                "recordings": self.recordings,
            }
        )


def _json_clean(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_clean(v) for v in value]
    return value


def run_fit(
    train_seeds: int = 4,
    eval_seeds: int = 4,
    duration_s: float | None = None,
    config: RecordingConfig | None = None,
    progress: bool = False,
) -> FitResult:
    """Record, fit on ``train_seeds`` seeds per scenario, evaluate on ``eval_seeds`` held-out ones."""
    for name, value in (("train_seeds", train_seeds), ("eval_seeds", eval_seeds)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"{name} must be a positive integer, got {value!r}")
    if train_seeds > EVAL_SEED_START:
        raise ValueError(f"train_seeds must be at most {EVAL_SEED_START}, or they overlap the held-out seeds")
    train = tuple(range(train_seeds))
    held_out = tuple(range(EVAL_SEED_START, EVAL_SEED_START + eval_seeds))
    train_logs = record_scenarios(train, duration_s, config, progress=progress)
    report = fit_logs(train_logs)
    eval_logs = record_scenarios(held_out, duration_s, config, progress=progress)
    interval = 1.0 / eval_logs[0].metadata.sensor_rate_hz
    evaluation = evaluate_logs(eval_logs, candidate_detectors(report.model, interval))
    by_scenario = {
        name: evaluate_logs(
            [log for log in eval_logs if log.metadata.scenario == name],
            candidate_detectors(report.model, interval),
        )
        for name in HAZARD_SCENARIOS
    }
    recordings: dict[str, list[dict[str, Any]]] = {}
    for log in train_logs + eval_logs:
        recordings.setdefault(log.metadata.scenario, []).append(
            {"seed": log.metadata.seed, **log_summary(log)}
        )
    return FitResult(
        train, held_out, duration_s, report, evaluation, by_scenario, best_model(evaluation), recordings
    )


def _density_text(density: Any) -> str:
    if hasattr(density, "mean"):
        return f"N({density.mean:.6f}, {density.var:.6f})"
    return f"half-N({density.var:.6f})"


def model_table(fit: FitReport) -> str:
    """The fitted model beside the paper's (variances, as the paper reports them)."""
    counts = {
        "diverged": f"{fit.n_diverged} (+{fit.n_diverged_dropped} dropped, Q <= {PAPER_MIN_DIVERGED_Q})",
        "consistent": str(fit.n_consistent),
        "moving": str(fit.n_moving),
        "stopped": str(fit.n_stopped),
    }
    lines = [f"{'':<22}{'paper (AutoKrawler)':<24}{'sim-fitted':<24}samples"]
    for role, what in (
        ("diverged", "Q | diverged"),
        ("consistent", "Q | consistent"),
        ("moving", "|v_m| | moving"),
        ("stopped", "|v_m| | stopped"),
    ):
        paper = _density_text(getattr(PAPER_MODEL, role))
        sim = _density_text(getattr(fit.model, role))
        lines.append(f"{what:<22}{paper:<24}{sim:<24}{counts[role]}")
    q, s = fit.model.likelihood_crossovers()
    pq, ps = PAPER_MODEL.likelihood_crossovers()
    lines.append(f"{'crossover Q, |v_m|':<22}{f'{pq:.3f}, {ps:.3f} m/s':<24}{f'{q:.3f}, {s:.3f} m/s':<24}")
    return "\n".join(lines)


def evaluation_table(evaluation: Mapping[str, EvaluationReport]) -> str:
    """One line per detector."""

    def num(value: float, fmt: str = ".2f") -> str:
        return "-" if math.isnan(value) else format(value, fmt)

    lines = [
        f"{'detector':<17}{'detected':>9}{'delay med':>10}{'p95':>7}{'FA/h':>8}{'release':>9}"
        f"{'unrel.':>7}{'AUC':>7}{'Brier':>7}"
    ]
    for name, r in evaluation.items():
        lines.append(
            f"{name:<17}{f'{r.n_detected}/{r.n_events}':>9}{num(r.detection_delay_s.median):>10}"
            f"{num(r.detection_delay_s.p95):>7}{num(r.false_alarms_per_hour, '.1f'):>8}"
            f"{num(r.release_delay_s.median):>9}{r.n_unreleased:>7}"
            f"{num(r.auc, '.3f'):>7}{num(r.brier, '.3f'):>7}"
        )
    return "\n".join(lines)


def scenario_table(recordings: Mapping[str, Sequence[Mapping[str, Any]]]) -> str:
    """Per scenario: recordings entrapped at their end (criterion on most of the last 2 s), and never."""
    lines = [
        f"{'scenario':<15}{'recordings':>11}{'entrapped at end':>18}{'never entrapped':>17}{'onset s':>9}"
    ]
    for name, rows in recordings.items():
        stuck = sum(r["tail_entrapped_fraction"] >= 0.5 for r in rows)
        never = sum(r["entrapped_fraction"] == 0.0 for r in rows)
        onsets = [r["first_entrapped_s"] for r in rows if r["first_entrapped_s"] is not None]
        onset = f"{np.median(onsets):.1f}" if onsets else "-"
        lines.append(f"{name:<15}{len(rows):>11}{stuck:>18}{never:>17}{onset:>9}")
    return "\n".join(lines)


def delay_table(by_scenario: Mapping[str, Mapping[str, EvaluationReport]]) -> str:
    """Detected events and median detection delay (s) per hazard scenario and detector."""
    names = list(next(iter(by_scenario.values())))
    lines = [f"{'detector':<17}" + "".join(f"{scenario:>24}" for scenario in by_scenario)]
    for name in names:
        cells = []
        for reports in by_scenario.values():
            r = reports[name]
            delay = r.detection_delay_s.median
            cells.append(f"{r.n_detected}/{r.n_events}, " + ("-" if math.isnan(delay) else f"{delay:.2f} s"))
        lines.append(f"{name:<17}" + "".join(f"{c:>24}" for c in cells))
    return "\n".join(lines)


def preset_literal(model: EntrapmentModel) -> str:
    """Python lines for :mod:`detector.sim_model` holding ``model``'s densities."""
    d, c, m, s = model.diverged, model.consistent, model.moving, model.stopped
    return (
        f"DIVERGED = Gaussian({d.mean!r}, {d.var!r})\n"
        f"CONSISTENT = HalfGaussian({c.var!r})\n"
        f"MOVING = Gaussian({m.mean!r}, {m.var!r})\n"
        f"STOPPED = HalfGaussian({s.var!r})"
    )


def cli_fit(args: argparse.Namespace) -> int:
    """``rover-rescue detect fit [--seeds N] [--eval-seeds M] [--duration S] [--out DIR] [--json]``;
    with ``--speed-aware``, :func:`rescue_env.data.speed_sweep.cli_fit_speed`."""
    if getattr(args, "speed_aware", False):
        from rescue_env.data.speed_sweep import cli_fit_speed

        return cli_fit_speed(args)
    result = run_fit(args.seeds, args.eval_seeds, args.duration, progress=not args.json)
    data = result.to_dict()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "fit_result.json"
    write_json_atomic(path, data, sort_keys=True)
    if args.json:
        print(json.dumps(data, sort_keys=True))
        return 0
    e = result.eval_seeds
    print(
        f"recorded seeds {list(result.train_seeds)} (fit) and {e[0]}..{e[-1]} (held out) of every scenario:"
    )
    print(scenario_table(result.recordings))
    print(f"\nfitted on seeds {list(result.train_seeds)} of {', '.join(SCENARIO_NAMES)}")
    print(model_table(result.fit))
    print(f"\nheld-out seeds {e[0]}..{e[-1]} of every scenario (delays in s, false alarms per nominal hour):")
    print(evaluation_table(result.evaluation))
    print("\ndetected and median delay by hazard scenario:")
    print(delay_table(result.by_scenario))
    print(f"\nbest in the default ({DEFAULT_RECURSION}) filter: {result.best} model")
    print("\npreset literal for detector/sim_model.py:")
    print(preset_literal(result.fit.model))
    print(f"\nresult: {path}")
    return 0
