"""Recordings over commanded speeds, and fitting the speed-aware detector model on them.

A *sweep* records the paper's scenarios at several commanded speeds, forward
and reversing: ``flat`` and ``rocky`` with the nominal manoeuvres (starts from
rest, stops, full-lock arcs, reversing, speed steps) and the two hazards
driven straight onto. Speeds above the default rover's ``max_speed_mps``
(0.30 m/s) are driven by :data:`FAST_ROVER`, the same rover with its motors'
top speed raised; the default rover drives the rest.

Recordings are deterministic, so :func:`record_case` caches each one as an
``.npz`` under a directory, named by every parameter that makes it (and a
digest of the recording configuration), and reads it back next time.

Labels for fitting (:func:`speed_class_labels`) are the paper's from ground
truth with tolerances relative to the commanded motion: *diverged* when the
odometry exceeds the true twist by more than half the odometry's own twist
(and by at least ``floor_mps``), *moving* when the true twist is at least
half the odometry's, capped at the criterion's ``eps0`` (and at least
``floor_mps``). The criterion's absolute 0.1 m/s would call a rover stuck at
0.06 m/s "consistent".
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from detector.criteria import CriterionThresholds, twist_norm
from detector.features import divergence_features
from detector.speed_model import SpeedAwareModel, SpeedFitReport, assumed_speed, fit_speed_model
from detector.validation import (
    boolean,
    checked,
    non_negative_int,
    one_of,
    optional,
    positive_float,
    required,
    validate_fields,
)
from detector.weight import AUTHORS_WEIGHT
from rescue_env.data.atomic import write_json_atomic
from rescue_env.data.logs import SCHEMA_VERSION, RoverLog, load_log
from rescue_env.data.recording import RecordingConfig, ScenarioSimulation, record
from rescue_env.data.scenarios import SCENARIO_NAMES, Drive
from rescue_env.sim.rover_config import RoverConfig

__all__ = [
    "FAST_ROVER",
    "SweepCase",
    "TRAIN_SPEEDS_MPS",
    "cli_fit_speed",
    "preset_literal",
    "fit_speed_logs",
    "record_case",
    "record_cases",
    "recording_config_for",
    "speed_class_labels",
    "sweep_cases",
]

#: A faster rover for commanded speeds above the default's 0.30 m/s: the default rover with its
#: motors' top speed (throttle 1) at 0.6 m/s. Only the sweep's drives above 0.30 m/s use it.
FAST_ROVER = RoverConfig(max_speed_mps=0.6)
#: Training speeds of the shipped speed-aware model: the whole range, between the benchmark's speeds too.
TRAIN_SPEEDS_MPS = (0.05, 0.075, 0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5)
#: The share of the odometry's twist the relative labels use.
LABEL_RATIO = 0.5
#: Smallest tolerance of the relative labels (m/s): about the velocity reference's noise at rest.
LABEL_FLOOR_MPS = 0.02
#: Nominal recordings (flat, rocky) last this long by default.
NOMINAL_DURATION_S = 60.0


@dataclass(frozen=True)
class SweepCase:
    """One recording of a sweep.

    Attributes:
        scenario: one of the scenario names.
        seed: scenario seed.
        speed_mps: commanded speed.
        reverse: drive backwards.
        duration_s: recording length (None: the scenario's, scaled onto a hazard by 0.25 / speed).
    """

    scenario: str = required(one_of(*SCENARIO_NAMES))
    seed: int = required(non_negative_int)
    speed_mps: float = required(positive_float)
    reverse: bool = checked(False, boolean)
    duration_s: float | None = checked(None, optional(positive_float))

    def __post_init__(self) -> None:
        validate_fields(self)

    @property
    def nominal(self) -> bool:
        """Driving without a hazard (the manoeuvres on flat or rocky ground)."""
        return self.scenario in ("flat", "rocky")

    @property
    def drive(self) -> Drive:
        return Drive(speed_mps=self.speed_mps, reverse=self.reverse, manoeuvres=self.nominal)

    def key(self, config: RecordingConfig) -> str:
        """A file name stem naming every parameter of the recording."""
        # The log schema is part of the key: a cache written by older code is recorded again, not misread.
        digest = hashlib.sha256(f"{config!r} schema {SCHEMA_VERSION}".encode()).hexdigest()[:10]
        duration = "default" if self.duration_s is None else f"{self.duration_s:g}s"
        direction = "rev" if self.reverse else "fwd"
        return f"{self.scenario}-s{self.seed}-{self.speed_mps:g}mps-{direction}-{duration}-{digest}"


def recording_config_for(speed_mps: float) -> RecordingConfig:
    """The default recording configuration, with :data:`FAST_ROVER` above the default rover's top speed."""
    if positive_float("speed_mps", speed_mps) > RoverConfig().max_speed_mps:
        return RecordingConfig(rover=FAST_ROVER)
    return RecordingConfig()


def sweep_cases(
    seeds: Sequence[int],
    speeds_mps: Sequence[float],
    scenarios: Sequence[str] = SCENARIO_NAMES,
    nominal_duration_s: float = NOMINAL_DURATION_S,
) -> list[SweepCase]:
    """Every (scenario, speed, direction, seed), nominal ones ``nominal_duration_s`` long."""
    return [
        SweepCase(name, seed, speed, reverse, nominal_duration_s if name in ("flat", "rocky") else None)
        for name in scenarios
        for speed in speeds_mps
        for reverse in (False, True)
        for seed in seeds
    ]


def record_case(
    case: SweepCase, cache_dir: str | Path | None = None, simulation: ScenarioSimulation | None = None
) -> RoverLog:
    """The log of ``case``: read from ``cache_dir`` if recorded before, else recorded (and cached)."""
    config = recording_config_for(case.speed_mps)
    path = None if cache_dir is None else Path(cache_dir) / f"{case.key(config)}.npz"
    if path is not None and path.exists():
        return load_log(path)
    if simulation is not None and simulation.config != config:
        simulation = None
    log = record(
        case.scenario, case.seed, case.duration_s, config=config, simulation=simulation, drive=case.drive
    )
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        log.save_npz(path)  # written atomically by the log
    return log


def record_cases(
    cases: Sequence[SweepCase], cache_dir: str | Path | None = None, progress: bool = False
) -> list[RoverLog]:
    """:func:`record_case` of each case, in order; one simulation per rover configuration."""
    logs = []
    simulations: dict[bool, ScenarioSimulation] = {}
    try:
        for case in cases:
            fast = recording_config_for(case.speed_mps).rover == FAST_ROVER
            if fast not in simulations:
                simulations[fast] = ScenarioSimulation(1, recording_config_for(case.speed_mps))
            logs.append(record_case(case, cache_dir, simulations[fast]))
            if progress:
                print(f"  {case.key(simulations[fast].config)}", file=sys.stderr, flush=True)
    finally:
        for simulation in simulations.values():
            simulation.close()
    return logs


def speed_class_labels(
    log: RoverLog, ratio: float = LABEL_RATIO, floor_mps: float = LABEL_FLOOR_MPS
) -> tuple[np.ndarray, np.ndarray]:
    """Per-sample ``(diverged, moving)`` labels, int8 1, 0 or -1, with tolerances relative to the odometry."""
    th = CriterionThresholds(**log.metadata.criterion)
    length = th.angular_scale_m
    assumed = twist_norm(log.v_assumed, log.w_assumed, length)
    error = twist_norm(log.v_assumed - log.v_true, log.w_assumed - log.w_true, length)
    true = twist_norm(log.v_true, log.w_true, length)
    diverged = (error > np.maximum(ratio * assumed, floor_mps)).astype(np.int8)
    moving = (true >= np.maximum(np.minimum(ratio * assumed, th.eps0_mps), floor_mps)).astype(np.int8)
    invalid = ~log.measured_valid
    diverged[invalid] = -1
    moving[invalid] = -1
    return diverged, moving


def fit_speed_logs(logs: Sequence[RoverLog], max_log_ratio: float = 1.0) -> SpeedFitReport:
    """Fit a :class:`~detector.speed_model.SpeedAwareModel` (authors' weight R) to logs, labelled by
    :func:`speed_class_labels`."""
    if not logs:
        raise ValueError("fit_speed_logs needs at least one log")
    columns: list[list[np.ndarray]] = [[], [], [], [], []]
    for log in logs:
        if not isinstance(log, RoverLog):
            raise ValueError(f"fit_speed_logs takes RoverLog objects, got {type(log).__name__}")
        q, s = divergence_features(
            log.v_assumed, log.w_assumed, log.v_measured, log.w_measured, AUTHORS_WEIGHT
        )
        u = assumed_speed(log.v_assumed, log.w_assumed, AUTHORS_WEIGHT)
        for column, values in zip(columns, (q, s, u, *speed_class_labels(log)), strict=True):
            column.append(values)
    q, s, u, d, m = (np.concatenate(c) for c in columns)
    return fit_speed_model(q, s, u, d, m, weight=AUTHORS_WEIGHT, max_log_ratio=max_log_ratio)


def preset_literal(model: SpeedAwareModel) -> str:
    """Python lines for the ``SIM_SPEED_MODEL`` preset of :mod:`detector.speed_model` holding ``model``."""
    d, c, m, s = model.diverged, model.consistent, model.moving, model.stopped
    return (
        "SIM_SPEED_MODEL = SpeedAwareModel(\n"
        f"    diverged=LinearGaussian({d.mean_mps!r}, {d.mean_slope!r}, {d.std_mps!r}, {d.std_slope!r}),\n"
        f"    consistent=LinearHalfGaussian({c.std_mps!r}, {c.std_slope!r}),\n"
        f"    moving=LinearGaussian({m.mean_mps!r}, {m.mean_slope!r}, {m.std_mps!r}, {m.std_slope!r}),\n"
        f"    stopped=LinearHalfGaussian({s.std_mps!r}, {s.std_slope!r}),\n"
        "    weight=AUTHORS_WEIGHT,\n"
        f"    max_log_ratio={model.max_log_ratio!r},\n"
        f"    min_speed_mps={model.min_speed_mps!r},\n"
        ")"
    )


def cli_fit_speed(args: argparse.Namespace) -> int:
    """``rover-rescue detect fit --speed-aware [--seeds N] [--out DIR] [--cache DIR] [--json]``: record
    seeds ``0 .. N-1`` of every scenario at :data:`TRAIN_SPEEDS_MPS` both ways and fit the model."""
    cases = sweep_cases(range(args.seeds), TRAIN_SPEEDS_MPS)
    logs = record_cases(cases, getattr(args, "cache", None), progress=not args.json)
    report = fit_speed_logs(logs)
    data = {
        "train_seeds": list(range(args.seeds)),
        "train_speeds_mps": list(TRAIN_SPEEDS_MPS),
        "fit": report.to_dict(),
    }
    path = write_json_atomic(Path(args.out) / "fit_speed_result.json", data, sort_keys=True)
    if args.json:
        print(json.dumps(data, sort_keys=True))
        return 0
    speeds = ", ".join(f"{s:g}" for s in TRAIN_SPEEDS_MPS)
    print(
        f"fitted on seeds 0..{args.seeds - 1} of every scenario at {speeds} m/s, "
        f"forward and reversing ({len(logs)} recordings)"
    )
    print(
        f"samples: diverged {report.n_diverged}, consistent {report.n_consistent}, "
        f"moving {report.n_moving}, stopped {report.n_stopped}"
    )
    print("\npreset literal for detector/speed_model.py:")
    print(preset_literal(report.model))
    print(f"\nresult: {path}")
    return 0
