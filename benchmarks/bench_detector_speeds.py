"""Entrapment detectors over commanded speeds: 0.05 to 0.5 m/s, forward and reversing, both hazards.

Recordings come from physics (:mod:`rescue_env.data.speed_sweep`): on held-out
seeds (from 1000), the rover drives straight onto the ridge (``high_centered``)
and into the sand hollow (``jiggling``) at each commanded speed, forward and
reversing, and drives the nominal manoeuvres (starts from rest, stops,
full-lock arcs, reversing, speed steps) on flat and rocky ground for
``--nominal-s`` each. Speeds above the default rover's 0.30 m/s top speed
are driven by ``FAST_ROVER`` (the same rover with a 0.6 m/s top speed).
Recordings are cached under ``--cache`` by their parameters.

Each detector runs over every recording of a (speed, direction) and
:func:`detector.evaluate` judges it with the shared alarm (hold 0.5 s,
release hold 0.5 s): per hazard, entrapments flagged within 5 s of onset and
the median / p95 delay of the SOS (hold included) and release delay when the
label ends; on the nominal recordings, false alarms per hour and the largest
score (a rover held by a rock, the criterion's ``entrapped_truth``, is no
false alarm); on all of them, AUC and Brier score. The onset is the log's label
``--onset``: ``stuck_truth`` by default (physical: a trap holds the body and it
moved less than 1 cm over the last 0.5 s), or ``entrapped_truth`` (the paper's
criterion on ground truth, blind at 0.06 m/s).

The speed-aware model is fitted on training seeds 0 .. ``--train-seeds``-1
at :data:`~rescue_env.data.speed_sweep.TRAIN_SPEEDS_MPS` (``--model fit``) or
is the shipped preset ``sim_speed`` (``--model preset``, the default; fitted
the same way on seeds 0 and 1).

    python benchmarks/bench_detector_speeds.py                     # table, JSON and docs/detector_speeds.png
    python benchmarks/bench_detector_speeds.py --speeds 0.25 --seeds 1 --nominal-s 10 --no-figure
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import platform
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from detector import (
    PAPER_MODEL,
    SIM_MODEL,
    AuthorsClampedDetector,
    AuthorsNodeDetector,
    CusumDetector,
    Episode,
    NaiveBayesEntrapmentDetector,
    SlipRatioDetector,
    evaluate_traces,
    get_model,
    run_detector,
)
from rescue_env.data.atomic import atomic_path, write_json_atomic
from rescue_env.data.fitting import EVAL_SEED_START
from rescue_env.data.logs import RoverLog
from rescue_env.data.speed_sweep import (
    TRAIN_SPEEDS_MPS,
    SweepCase,
    fit_speed_logs,
    record_cases,
    sweep_cases,
)

SPEEDS_MPS = (0.05, 0.1, 0.25, 0.5)
HAZARDS = {"high_centered": "ridge", "jiggling": "sand hollow"}
NOMINAL = ("flat", "rocky")


def detectors(speed_model: Any) -> dict[str, Any]:
    """Fresh detectors, keyed by the names of the table."""
    return {
        "paper hmm": NaiveBayesEntrapmentDetector(PAPER_MODEL),
        "paper clamped": NaiveBayesEntrapmentDetector(PAPER_MODEL, recursion="paper", probability_floor=1e-4),
        "authors' node": AuthorsNodeDetector(),
        "authors' variant": AuthorsClampedDetector(),
        "sim hmm": NaiveBayesEntrapmentDetector(SIM_MODEL),
        "speed-aware hmm": NaiveBayesEntrapmentDetector(speed_model),
        "MER slip": SlipRatioDetector(),
        "CUSUM": CusumDetector(),
    }


def episode(case: SweepCase, log: RoverLog, onset: str) -> Episode:
    """The recording as an episode labelled by ``onset``; on nominal ground also by the criterion.

    ``stuck_truth`` knows the hazards' traps only; a rock can hold a rover too
    (wheels spinning, body still: the criterion's ``entrapped_truth``), and
    flagging that is no false alarm.
    """
    label = np.asarray(log[onset], dtype=bool)
    if case.nominal:
        label = label | np.asarray(log.entrapped_truth, dtype=bool)
    return Episode(
        log.t,
        log.v_assumed,
        log.w_assumed,
        log.v_measured,
        log.w_measured,
        label,
        f"{case.scenario}/{case.seed}",
    )


def _num(value: float) -> float | None:
    return None if isinstance(value, float) and not math.isfinite(value) else value


def judge(detector: Any, episodes: Sequence[Episode], kinds: Sequence[str]) -> dict[str, Any]:
    """Figures of one detector on one (speed, direction): per hazard, on nominal driving, and overall."""
    traces = run_detector(detector, episodes)
    threshold = detector.default_threshold
    probabilistic = getattr(detector, "score_is_probability", None)

    def report(pick: Sequence[int]) -> Any:
        return evaluate_traces(
            [episodes[i].t_s for i in pick],
            [traces[i][0] for i in pick],
            [traces[i][1] for i in pick],
            [episodes[i].label for i in pick],
            threshold=threshold,
            probabilistic=probabilistic,
        )

    out: dict[str, Any] = {}
    for hazard in HAZARDS:
        pick = [i for i, k in enumerate(kinds) if k == hazard]
        r = report(pick)
        out[hazard] = {
            "events": r.n_events,
            "flagged": r.n_detected,
            "delay_median_s": _num(r.detection_delay_s.median),
            "delay_p95_s": _num(r.detection_delay_s.p95),
            "release_median_s": _num(r.release_delay_s.median),
            "released": r.release_delay_s.count,
            "unreleased": r.n_unreleased,
        }
    nominal = [i for i, k in enumerate(kinds) if k in NOMINAL]
    r = report(nominal)
    out["nominal"] = {
        "false_alarms": r.n_false_alarms,
        "hours": r.nominal_hours,
        "false_alarms_per_hour": _num(r.false_alarms_per_hour),
        # Over the samples not labelled entrapped (a rock holding the rover is no nominal step).
        "max_score": float(max(traces[i][0][episodes[i].label == 0].max() for i in nominal)),
        "steps_above_threshold": int(
            sum((traces[i][0][episodes[i].label == 0] > threshold).sum() for i in nominal)
        ),
        "steps": int(sum((episodes[i].label == 0).sum() for i in nominal)),
    }
    overall = report(range(len(episodes)))
    out["auc"] = _num(overall.auc)
    out["brier"] = _num(overall.brier)
    return out


def run(args: argparse.Namespace) -> dict[str, Any]:
    cache = Path(args.cache)
    if args.model == "fit":
        train = sweep_cases(range(args.train_seeds), TRAIN_SPEEDS_MPS, nominal_duration_s=args.nominal_s)
        speed_model = fit_speed_logs(record_cases(train, cache, progress=args.progress)).model
    else:
        speed_model = get_model("sim_speed")
    held_out = range(EVAL_SEED_START, EVAL_SEED_START + args.seeds)
    results: dict[str, Any] = {}
    for speed in args.speeds:
        for reverse in (False, True):
            cases = sweep_cases(held_out, (speed,), (*HAZARDS, *NOMINAL), args.nominal_s)
            cases = [
                c if c.nominal or args.hazard_s is None else dataclasses.replace(c, duration_s=args.hazard_s)
                for c in cases
                if c.reverse == reverse
            ]
            logs = record_cases(cases, cache, progress=args.progress)
            episodes = [episode(c, log, args.onset) for c, log in zip(cases, logs, strict=True)]
            kinds = [c.scenario for c in cases]
            key = f"{speed:g} {'reverse' if reverse else 'forward'}"
            results[key] = {name: judge(d, episodes, kinds) for name, d in detectors(speed_model).items()}
            if args.progress:
                print(f"  judged {key}", file=sys.stderr, flush=True)
    return {"speed_model": speed_model.to_dict(), "onset": args.onset, "results": results}


def _cell(value: float | None, fmt: str = ".2f") -> str:
    return "-" if value is None else format(value, fmt)


def table(results: Mapping[str, Any]) -> str:
    lines = [
        f"{'condition':<14}{'detector':<17}"
        + "".join(f"{HAZARDS[h] + ' flagged, med/p95':>28}" for h in HAZARDS)
        + f"{'release':>8}{'FA/h':>7}{'max P':>7}{'AUC':>7}{'Brier':>7}"
    ]
    for condition, rows in results.items():
        for name, r in rows.items():
            cells = []
            for hazard in HAZARDS:
                h = r[hazard]
                cells.append(
                    f"{h['flagged']}/{h['events']}, {_cell(h['delay_median_s'])}/{_cell(h['delay_p95_s'])} s"
                )
            releases = [r[h]["release_median_s"] for h in HAZARDS if r[h]["release_median_s"] is not None]
            release = max(releases) if releases else None
            n = r["nominal"]
            lines.append(
                f"{condition:<14}{name:<17}"
                + "".join(f"{c:>28}" for c in cells)
                + f"{_cell(release):>8}{_cell(n['false_alarms_per_hour'], '.1f'):>7}"
                + f"{n['max_score']:>7.2f}{_cell(r['auc'], '.3f'):>7}{_cell(r['brier'], '.3f'):>7}"
            )
    return "\n".join(lines)


def figure(results: Mapping[str, Any], path: Path) -> Path:
    """One panel per detector: median SOS delay (worse hazard) and false alarms per hour against speed.

    A cross at the top marks a speed where an entrapment was missed; forward solid, reverse dashed.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullLocator

    names = list(next(iter(results.values())))
    columns = 4
    rows = math.ceil(len(names) / columns)
    fig, axes = plt.subplots(rows, columns, figsize=(3.4 * columns, 2.9 * rows), squeeze=False)
    top = 3.5  # delay axis limit (s); the deadline is 5 s, a later SOS counts as missed
    for ax, name in zip(axes.flat, names, strict=False):
        alarms_ax = ax.twinx()
        for direction, style in (("forward", "-"), ("reverse", "--")):
            speeds, delays, alarms, missed = [], [], [], []
            for condition, table_rows in results.items():
                speed, which = condition.split()
                if which != direction:
                    continue
                r = table_rows[name]
                medians = [r[h]["delay_median_s"] for h in HAZARDS if r[h]["delay_median_s"] is not None]
                speeds.append(float(speed))
                delays.append(max(medians) if medians else math.nan)
                missed.append(any(r[h]["flagged"] < r[h]["events"] for h in HAZARDS))
                alarms.append(r["nominal"]["false_alarms_per_hour"] or 0.0)
            ax.plot(speeds, delays, style, marker="o", color="tab:blue", label=f"delay, {direction}")
            alarms_ax.plot(
                speeds, alarms, style, marker="s", color="tab:red", label=f"false alarms, {direction}"
            )
            gone = [s for s, m in zip(speeds, missed, strict=True) if m]
            ax.plot(gone, [top * 0.95] * len(gone), "x", color="black", markersize=9)
        ax.set_title(name, fontsize=10)
        ax.set_xscale("log")
        ax.xaxis.set_minor_locator(NullLocator())
        ax.set_xticks(SPEEDS_MPS, [f"{s:g}" for s in SPEEDS_MPS])
        ax.set_ylim(0.0, top)
        alarms_ax.set_ylim(0.0, max(20.0, alarms_ax.get_ylim()[1]))
        ax.tick_params(axis="y", colors="tab:blue")
        alarms_ax.tick_params(axis="y", colors="tab:red")
        ax.grid(alpha=0.3)
    for ax in axes.flat[len(names) :]:
        ax.set_visible(False)
    for ax in axes[:, 0]:
        ax.set_ylabel("median SOS delay (s)", color="tab:blue")
    for ax in axes[-1]:
        ax.set_xlabel("commanded speed (m/s)")
    fig.suptitle(
        "Entrapment detectors over commanded speed: SOS delay (blue, worse hazard; x = missed) and "
        "false alarms per hour of nominal driving (red); solid forward, dashed reverse",
        fontsize=10,
    )
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=90, format="png")
    plt.close(fig)
    return path


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--speeds", type=float, nargs="+", default=list(SPEEDS_MPS), help="commanded speeds m/s"
    )
    parser.add_argument("--seeds", type=int, default=2, help="held-out seeds per scenario and speed")
    parser.add_argument("--train-seeds", type=int, default=2, help="training seeds (with --model fit)")
    parser.add_argument("--model", choices=["preset", "fit"], default="preset", help="the speed-aware model")
    parser.add_argument("--nominal-s", type=float, default=60.0, help="length of each nominal recording (s)")
    parser.add_argument(
        "--hazard-s",
        type=float,
        default=None,
        help="length of each hazard recording (default: the scenario's)",
    )
    parser.add_argument(
        "--onset",
        choices=["stuck_truth", "entrapped_truth"],
        default="stuck_truth",
        help="the log's label whose runs are the entrapments",
    )
    parser.add_argument("--cache", default="out/cache/detector_speeds", help="recordings cache folder")
    parser.add_argument("--out", default="out/bench_detector_speeds.json", help="JSON result")
    parser.add_argument("--figure", default="docs/detector_speeds.png", help="figure path")
    parser.add_argument("--no-figure", action="store_true", help="write no figure")
    parser.add_argument("--progress", action="store_true", help="print each recording and condition")
    args = parser.parse_args(argv)
    if args.seeds < 1 or args.train_seeds < 1 or args.nominal_s <= 0:
        parser.error("--seeds and --train-seeds must be >= 1 and --nominal-s > 0")
    start = time.perf_counter()
    data = run(args)
    data["wall_s"] = time.perf_counter() - start
    data["machine"] = platform.processor() or platform.machine()
    print(f"onset label: {args.onset}; held-out seeds from {EVAL_SEED_START}, {args.seeds} per case")
    print(table(data["results"]))
    hours = next(iter(next(iter(data["results"].values())).values()))["nominal"]["hours"]
    print(f"nominal driving per condition: {hours * 60:.1f} min; wall {data['wall_s']:.0f} s")
    write_json_atomic(args.out, data, sort_keys=True)
    print(f"json: {args.out}")
    if not args.no_figure:
        print(f"figure: {figure(data['results'], Path(args.figure))}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
