"""The scripted team in a harder world: rescue success over a matrix of world and radio variations.

Each variation is a list of ``--set FIELD=VALUE`` settings, the syntax of
``rover-rescue demo --set`` (read by the same :func:`agents.app.settings.mission_settings`),
run on both hazards for ``--seeds`` seeds (victim ``rover_1``; with two
victims, the second drawn from the seed, each on its own hazard of the same
kind) at each ``--fidelity``. Printed per variation and hazard: success (every
victim freed), median time to free (over every victim), false SOS and the
failure reasons; then the success over the matrix.

    python benchmarks/bench_robustness.py [--seeds 8] [--fidelity fast|default|both] [--workers 2]
        [--only NAME ...] [--set FIELD=VALUE ...] [--json]

Freed counts the victims pulled free, success the missions done (freed, and both rovers back on
their routes) before the time limit.
``--set`` adds settings to every variation (``--set tow.victim_side=auto``: the front hook for a
rescuer that answers from ahead of the victim).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import time
from collections import Counter

import numpy as np

import rescue_env
from agents.app.settings import mission_settings
from agents.scripted.behaviours.team import ScriptedTeam
from agents.scripted.episode import run_episode, summarize

#: Name -> settings. Two victims served in turn by one rescuer take about twice one rescue's time,
#: so those variations get twice the default 180 s.
VARIATIONS: dict[str, tuple[str, ...]] = {
    "defaults": (),
    "radio drop 0.3": ("channel.drop_probability=0.3",),
    "radio drop 0.6": ("channel.drop_probability=0.6",),
    "radio drop 0.9": ("channel.drop_probability=0.9",),
    "latency 1 s": ("channel.latency_s=1.0",),
    "hazard yaw 0.3 rad": ("layout.hazard_yaw_jitter_rad=0.3",),
    "hazard yaw 0.6 rad": ("layout.hazard_yaw_jitter_rad=0.6",),
    "lane spacing 3x": ("layout.lane_spacing_m=15.0",),
    "3 rovers": ("num_rovers=3",),
    "4 rovers": ("num_rovers=4",),
    "two victims": ("num_rovers=3", "num_victims=2", "max_cycles=3600"),
    "two victims, 4 rovers": ("num_rovers=4", "num_victims=2", "max_cycles=3600"),
    "rough terrain": ("world.rock_density_per_m2=1.5", "world.rock_protrusion_m=(0.02, 0.045)"),
    "low friction": ("world.ground_friction=0.5",),
    "taller ridge, deeper trap": ("world.ridge_height_m=0.1", "world.trap_depth_m=0.1"),
    "hazard offset 0.2 m": ("layout.hazard_lateral_offset_m=0.2",),
}
SCENARIOS = ("high_centered", "jiggling")


def run(job: tuple[str, str, int, str, tuple[str, ...]]) -> dict:
    """One episode: (variation, scenario, seed, fidelity, extra settings) -> its summary row."""
    name, scenario, seed, fidelity, extra = job
    config = mission_settings(VARIATIONS[name] + extra, scenario=scenario, fidelity=fidelity)
    env = rescue_env.parallel_env(**config)
    try:
        record = run_episode(env, ScriptedTeam.for_env(env), seed, {"victim": "rover_1"}, record_truth=False)
    finally:
        env.close()
    summary = summarize(record)
    keep = ("success", "time_to_free_s", "false_sos", "failure_reason")
    return (
        {"variation": name, "scenario": scenario, "seed": seed, "fidelity": fidelity}
        | {k: summary[k] for k in keep}
        | {"times_to_free_s": [v["time_to_free_s"] for v in summary["victims"]]}
    )


def table(rows: list[dict]) -> list[dict]:
    """Per (fidelity, variation, scenario): episodes, successes, median time to free, false SOS, failures."""
    out = []
    keys = sorted({(r["fidelity"], r["variation"], r["scenario"]) for r in rows}, key=_order)
    for key in keys:
        fidelity, name, scenario = key
        mine = [r for r in rows if (r["fidelity"], r["variation"], r["scenario"]) == key]
        freed = [t for r in mine for t in r["times_to_free_s"] if t is not None]
        failures = Counter(r["failure_reason"] or "no reason" for r in mine if not r["success"])
        out.append(
            {
                "fidelity": fidelity,
                "variation": name,
                "scenario": scenario,
                "episodes": len(mine),
                "success": sum(r["success"] for r in mine),
                "freed": len(freed),
                "median_time_to_free_s": round(float(np.median(freed)), 1) if freed else None,
                "false_sos": sum(r["false_sos"] for r in mine),
                "failures": dict(failures),
            }
        )
    return out


def _order(key: tuple[str, str, str]) -> tuple[str, int, int]:
    fidelity, name, scenario = key
    return fidelity, list(VARIATIONS).index(name), SCENARIOS.index(scenario)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=8)
    parser.add_argument("--first-seed", type=int, default=6100)
    parser.add_argument("--fidelity", choices=("fast", "default", "both"), default="both")
    parser.add_argument("--workers", type=int, default=2, help="processes (seeded episodes: same results)")
    parser.add_argument("--only", nargs="+", choices=list(VARIATIONS), default=None, metavar="NAME")
    parser.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE", dest="settings")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    extra = tuple(args.settings)
    fidelities = ("fast", "default") if args.fidelity == "both" else (args.fidelity,)
    names = args.only or list(VARIATIONS)
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    jobs = [(n, s, seed, f, extra) for f in fidelities for n in names for s in SCENARIOS for seed in seeds]
    start = time.perf_counter()
    if args.workers > 1:
        with multiprocessing.get_context("spawn").Pool(args.workers) as pool:
            rows = pool.map(run, jobs, chunksize=1)
    else:
        rows = [run(job) for job in jobs]
    wall = time.perf_counter() - start
    result = table(rows)
    if args.json:
        print(json.dumps({"table": result, "wall_s": round(wall, 1)}))
        return 0
    also = f", with {' '.join(extra)}" if extra else ""
    print(f"scripted team over world variations, seeds {seeds.start}-{seeds.stop - 1}, victim rover_1{also}:")
    for t in result:
        median = "-" if t["median_time_to_free_s"] is None else f"{t['median_time_to_free_s']:.1f} s"
        reasons = "; ".join(f"{k} x{v}" for k, v in t["failures"].items())
        print(
            f"  {t['fidelity']:7s} {t['variation']:26s} {t['scenario']:13s} "
            f"{t['success']:2d}/{t['episodes']:<2d}  freed {t['freed']:2d}  median free {median:>7s}  "
            f"false SOS {t['false_sos']}  {reasons}"
        )
    for fidelity in fidelities:
        mine = [t for t in result if t["fidelity"] == fidelity]
        done, total = sum(t["success"] for t in mine), sum(t["episodes"] for t in mine)
        print(f"  {fidelity}: {done}/{total} = {done / total:.1%} over the matrix")
    print(f"({wall:.0f} s wall, {args.workers} workers)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
