"""The rescue team on the mission: success rate, detection delay, time to free, false SOS.

The team is the scripted one; ``--rescuer learned`` (or a model path) gives its
rescuers a learned approach, followed by the scripted tow, as ``rover-rescue demo
--rescuer`` does.

Runs ``--episodes`` seeds (default 50) of each hazard scenario (``high_centered``
and ``jiggling``, on rocky terrain) and as many no-hazard missions on rocky
terrain (scenario ``rocky``, each ``--nominal-s`` simulated seconds long), with
the environment's default configuration (detector, alarm, fidelity) unless
told otherwise, on ``--workers`` processes. Every figure follows the
definitions of :mod:`agents.scripted.episode`; the targets are the issue's:
success >= 95% per scenario, zero false SOS, median detection delay <= 1.5 s.

    python benchmarks/bench_mission.py                 # 3 x 50 episodes
    python benchmarks/bench_mission.py --episodes 4    # a quick look
    python benchmarks/bench_mission.py --fidelity fast --json
    python benchmarks/bench_mission.py --rescuer learned --episodes 5 --scenarios high_centered jiggling
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import sys
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor

import numpy as np

HAZARD_SCENARIOS = ("high_centered", "jiggling")
NOMINAL_SCENARIO = "rocky"
TARGET_SUCCESS = 0.95
TARGET_MEDIAN_DELAY_S = 1.5


def run_case(case: tuple[str, int, dict, str]) -> dict:
    """One episode in a worker: ``(scenario, seed, env overrides, rescuer)`` -> its summary plus wall
    time; ``rescuer`` is a ``rover-rescue demo --rescuer`` value (scripted, learned or a model path)."""
    import rescue_env
    from agents.app.demo import rescuer_factory
    from agents.scripted.behaviours.team import ScriptedTeam
    from agents.scripted.episode import run_episode, summarize

    scenario, seed, overrides, rescuer = case
    env = rescue_env.parallel_env(scenario=scenario, **overrides)
    team = ScriptedTeam.for_env(env, rescuer_factory=rescuer_factory(rescuer))
    start = time.perf_counter()
    record = run_episode(env, team, seed, record_truth=False)
    wall = time.perf_counter() - start
    env.close()
    summary = summarize(record)
    summary.update(scenario=scenario, seed=seed, wall_s=wall)
    return summary


def _quiet_worker() -> None:
    # PyBullet's C code prints to fd 1 on import; keep the benchmark's table readable.
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)


def percentile(values: list[float], q: float) -> float | None:
    return float(np.percentile(values, q)) if values else None


def aggregate(results: list[dict], scenario: str) -> dict:
    rows = [r for r in results if r["scenario"] == scenario]
    delays = [r["detection_delay_s"] for r in rows if r["detection_delay_s"] is not None]
    ttf = [r["time_to_free_s"] for r in rows if r["time_to_free_s"] is not None]
    sim_s = sum(r["sim_time_s"] for r in rows)
    out = {
        "scenario": scenario,
        "episodes": len(rows),
        "false_sos": sum(r["false_sos"] for r in rows),
        "simulated_h": sim_s / 3600.0,
        "wall_s_per_episode": float(np.mean([r["wall_s"] for r in rows])) if rows else None,
        "realtime_factor": sim_s / max(sum(r["wall_s"] for r in rows), 1e-9),
    }
    if scenario != NOMINAL_SCENARIO:
        failures = Counter(_reason_kind(r["failure_reason"]) for r in rows if not r["success"])
        out.update(
            success_rate=sum(r["success"] for r in rows) / max(len(rows), 1),
            towed=sum(r["towed"] for r in rows),
            detected=len(delays),
            alarm_before_criterion=sum(r["alarm_before_criterion"] for r in rows),
            detection_delay_median_s=percentile(delays, 50),
            detection_delay_p95_s=percentile(delays, 95),
            time_to_free_median_s=percentile(ttf, 50),
            failures=dict(failures),
            failed_seeds=[r["seed"] for r in rows if not r["success"]],
        )
    return out


def _reason_kind(reason: str | None) -> str:
    if reason is None:
        return "none"
    return reason.split(" (")[0]


def _cell(stat: dict, key: str, fmt: str = "{:.2f}") -> str:
    value = stat.get(key)
    return "-" if value is None else fmt.format(value)


def print_table(stats: list[dict], wall_s: float, workers: int) -> None:
    print(
        f"{'scenario':<14} {'n':>3} {'success':>8} {'detected':>8} {'towed':>5} "
        f"{'delay med':>9} {'delay p95':>9} "
        f"{'free med':>8} {'false SOS':>9} {'sim h':>6} {'x real':>6}"
    )
    for s in stats:
        f = functools.partial(_cell, s)
        print(
            f"{s['scenario']:<14} {s['episodes']:>3} {f('success_rate', '{:.0%}'):>8} "
            f"{f('detected', '{}'):>8} "
            f"{f('towed', '{}'):>5} "
            f"{f('detection_delay_median_s'):>9} {f('detection_delay_p95_s'):>9} "
            f"{f('time_to_free_median_s', '{:.1f}'):>8} {s['false_sos']:>9} {s['simulated_h']:>6.2f} "
            f"{s['realtime_factor']:>6.1f}"
        )
    for s in stats:
        if s.get("alarm_before_criterion"):
            print(
                f"  {s['scenario']}: {s['alarm_before_criterion']} alarm(s) rose before the criterion was "
                "sampled true (delay counted as 0)"
            )
        if s.get("failures"):
            print(f"  {s['scenario']} failures: {s['failures']} (seeds {s['failed_seeds']})")
    print(f"wall time {wall_s:.0f} s on {workers} worker(s)")
    checks = []
    for s in stats:
        if "success_rate" in s:
            checks.append(
                (f"{s['scenario']} success >= {TARGET_SUCCESS:.0%}", s["success_rate"] >= TARGET_SUCCESS)
            )
            median = s["detection_delay_median_s"]
            met = median is not None and median <= TARGET_MEDIAN_DELAY_S
            checks.append((f"{s['scenario']} median delay <= {TARGET_MEDIAN_DELAY_S} s", met))
    checks.append(("zero false SOS", sum(s["false_sos"] for s in stats) == 0))
    for name, ok in checks:
        print(f"  target {name}: {'met' if ok else 'MISSED'}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=50, help="seeds per scenario (default 50)")
    parser.add_argument("--seed", type=int, default=0, help="first seed")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--fidelity", choices=["default", "fast"], default="default")
    parser.add_argument("--nominal-s", type=float, default=60.0, help="length of each no-hazard mission (s)")
    parser.add_argument(
        "--scenarios",
        nargs="+",
        default=[*HAZARD_SCENARIOS, NOMINAL_SCENARIO],
        choices=[*HAZARD_SCENARIOS, NOMINAL_SCENARIO],
    )
    parser.add_argument(
        "--detector-model", default=None, help="detector model preset (default: the environment's default)"
    )
    parser.add_argument("--max-cycles", type=int, default=None, help="control steps per hazard mission")
    parser.add_argument(
        "--victim-side", choices=["auto", "front", "rear"], default=None, help="TowConfig.victim_side"
    )
    parser.add_argument(
        "--hazard-clearance-m", type=float, default=None, help="MissionRules.hazard_clearance_m (detour)"
    )
    parser.add_argument(
        "--rescuer",
        default="scripted",
        help="scripted, learned or a model path (the approach; the tow is scripted)",
    )
    parser.add_argument("--json", action="store_true", help="also print every episode's summary as JSON")
    args = parser.parse_args(argv)
    if args.episodes < 1 or args.workers < 1 or not args.nominal_s > 0:
        parser.error("--episodes and --workers must be >= 1 and --nominal-s > 0")

    from dataclasses import replace

    from rescue_env.mission.config import MissionConfig
    from rescue_env.mission.rules import MissionRules
    from rescue_env.sim.tow_line import TowConfig

    base: dict = {"fidelity": args.fidelity}
    if args.detector_model is not None:
        base["detector_model"] = args.detector_model
    if args.victim_side is not None:
        base["tow"] = replace(TowConfig(), victim_side=args.victim_side)
    if args.hazard_clearance_m is not None:
        base["rules"] = replace(MissionRules(), hazard_clearance_m=args.hazard_clearance_m)
    if args.max_cycles is not None:
        base["max_cycles"] = args.max_cycles
    defaults = MissionConfig().with_overrides(**base)
    cases = []
    for scenario in args.scenarios:
        overrides = dict(base)
        if scenario == NOMINAL_SCENARIO:
            overrides["max_cycles"] = int(round(args.nominal_s * defaults.control_rate_hz))
        cases += [(scenario, args.seed + k, overrides, args.rescuer) for k in range(args.episodes)]
    start = time.perf_counter()
    if args.workers == 1:
        results = [run_case(c) for c in cases]
    else:
        with ProcessPoolExecutor(args.workers, initializer=_quiet_worker) as pool:
            results = list(pool.map(run_case, cases, chunksize=1))
    wall = time.perf_counter() - start
    stats = [aggregate(results, s) for s in args.scenarios]
    print(
        f"mission benchmark: {args.episodes} seed(s) from {args.seed} per scenario, "
        f"fidelity {args.fidelity}, detector {defaults.detector} ({defaults.detector_model}), "
        f"alarm at P > {defaults.alarm_threshold:g} for {defaults.alarm_hold_s:g} s, "
        f"no-hazard missions {args.nominal_s:g} s, max_cycles {defaults.max_cycles}, "
        f"victim_side {defaults.tow.victim_side}, hazard_clearance_m {defaults.rules.hazard_clearance_m:g}"
    )
    print_table(stats, wall, args.workers)
    if args.json:
        json.dump({"stats": stats, "episodes": results}, sys.stdout, indent=1, default=str)
        print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
