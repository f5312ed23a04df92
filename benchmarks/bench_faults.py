"""The scripted team under injected faults: rescue success, time to free and false SOS per fault.

For each hazard scenario and ``--seeds`` seeds (victim ``rover_1``, rescuer
``rover_0``, the fast preset unless ``--fidelity default``), the mission runs
without faults, then with each fault of :data:`FAULTS`:

* ``blackout 10 s``: every radio transmission lost from 0.5 s before the
  victim's alarm (as the fault-free run of the same seed raised it) for 10 s;
* ``victim motor dead``: the victim's rear-left wheel motor fails from the start;
* ``rescuer motor 30%``: the rescuer's rear-left motor keeps 30% of its torque.

    python benchmarks/bench_faults.py [--seeds 20] [--scenarios high_centered jiggling] [--json]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

import rescue_env
from agents.scripted.behaviours.team import ScriptedTeam
from agents.scripted.episode import run_episode, summarize
from rescue_env.mission.comms import ChannelConfig
from rescue_env.mission.faults import FaultConfig

FAULTS = ("none", "blackout 10 s", "victim motor dead", "rescuer motor 30%")


def _config(fault: str, alarm_t_s: float | None) -> dict:
    if fault == "blackout 10 s":
        start = max((alarm_t_s or 0.0) - 0.5, 0.0)
        return {"channel": ChannelConfig(blackouts_s=((start, start + 10.0),))}
    if fault == "victim motor dead":
        return {"faults": FaultConfig(motor_rover="rover_1", motor_wheel="rl", motor_strength=0.0)}
    if fault == "rescuer motor 30%":
        return {"faults": FaultConfig(motor_rover="rover_0", motor_wheel="rl", motor_strength=0.3)}
    return {}


def run(scenario: str, seed: int, fault: str, fidelity: str, alarm_t_s: float | None) -> dict:
    env = rescue_env.parallel_env(scenario=scenario, fidelity=fidelity, **_config(fault, alarm_t_s))
    try:
        record = run_episode(env, ScriptedTeam.for_env(env), seed, {"victim": "rover_1"}, record_truth=False)
    finally:
        env.close()
    return summarize(record)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--first-seed", type=int, default=7000)
    parser.add_argument("--scenarios", nargs="+", default=["high_centered", "jiggling"])
    parser.add_argument("--fidelity", choices=["fast", "default"], default="fast")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    rows = []
    start = time.perf_counter()
    for scenario in args.scenarios:
        for seed in range(args.first_seed, args.first_seed + args.seeds):
            clear = run(scenario, seed, "none", args.fidelity, None)
            rows.append({"scenario": scenario, "seed": seed, "fault": "none", **clear})
            for fault in FAULTS[1:]:
                summary = run(scenario, seed, fault, args.fidelity, clear["alarm_t_s"])
                rows.append({"scenario": scenario, "seed": seed, "fault": fault, **summary})
    table = []
    for scenario in args.scenarios:
        for fault in FAULTS:
            mine = [r for r in rows if r["scenario"] == scenario and r["fault"] == fault]
            freed = [r["time_to_free_s"] for r in mine if r["time_to_free_s"] is not None]
            table.append(
                {
                    "scenario": scenario,
                    "fault": fault,
                    "episodes": len(mine),
                    "success": sum(r["success"] for r in mine),
                    "median_time_to_free_s": round(float(np.median(freed)), 1) if freed else None,
                    "false_sos": sum(r["false_sos"] for r in mine),
                    "failures": sorted({r["failure_reason"] for r in mine if not r["success"]}),
                }
            )
    wall = time.perf_counter() - start
    if args.json:
        print(json.dumps({"table": table, "wall_s": round(wall, 1)}))
        return 0
    print(
        f"scripted team under faults, seeds {args.first_seed}-{args.first_seed + args.seeds - 1}, "
        f"{args.fidelity}:"
    )
    for t in table:
        median = "n/a" if t["median_time_to_free_s"] is None else f"{t['median_time_to_free_s']:.1f} s"
        print(
            f"  {t['scenario']:14s} {t['fault']:20s} success {t['success']:2d}/{t['episodes']:<2d} "
            f"median free {median:>8s}  false SOS {t['false_sos']}  {'; '.join(t['failures'])}"
        )
    print(f"({wall:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
