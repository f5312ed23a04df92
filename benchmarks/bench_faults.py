"""The scripted team under injected faults: rescue success, time to free and false SOS per fault.

For each hazard scenario and ``--seeds`` seeds (victim ``rover_1``, rescuer
``rover_0``, the fast preset unless ``--fidelity default``), the mission runs
without faults, then with each fault of :data:`FAULTS`:

* ``blackout 10 s``: every radio transmission lost from 0.5 s before the
  victim's alarm (as the fault-free run of the same seed raised it) for 10 s;
* ``victim motor dead``: the victim's rear-left wheel motor fails from the start;
* ``rescuer motor 30%``: the rescuer's rear-left motor keeps 30% of its torque;
* ``victim reference out 5 s``: the victim's tracker loses it for 5 s from its
  entrapment (as the fault-free run of the same seed saw it begin);
* ``rover_0 reference out 20 s``: the rescuer's tracker loses it from 5 s to
  25 s while it drives (and answers the SOS);
* ``rover_0 noise burst 0.1 m/s``: 0.1 m/s of extra noise per axis on the
  rescuer's measured velocity from 5 s to 15 s;
* ``claw slips above 20 N`` / ``12 N``: every latched claw slips off the hook
  at a line tension above 20 N (12 N), from the start.

The false SOS column counts the alarms raised by a rover that was neither
stuck by the formal criterion nor at the hazard (``agents.scripted.episode``).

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

FAULTS = (
    "none",
    "blackout 10 s",
    "victim motor dead",
    "rescuer motor 30%",
    "victim reference out 5 s",
    "rover_0 reference out 20 s",
    "rover_0 noise burst 0.1 m/s",
    "claw slips above 20 N",
    "claw slips above 12 N",
)


def _config(fault: str, clear: dict | None) -> dict:
    """The env overrides of ``fault``, timed on ``clear``, the fault-free run of the same seed."""
    alarm_t_s = clear["alarm_t_s"] if clear else None
    if fault == "blackout 10 s":
        start = max((alarm_t_s or 0.0) - 0.5, 0.0)
        return {"channel": ChannelConfig(blackouts_s=((start, start + 10.0),))}
    if fault == "victim motor dead":
        return {"faults": FaultConfig(motor_rover="rover_1", motor_wheel="rl", motor_strength=0.0)}
    if fault == "rescuer motor 30%":
        return {"faults": FaultConfig(motor_rover="rover_0", motor_wheel="rl", motor_strength=0.3)}
    if fault == "victim reference out 5 s":
        onset = clear["entrapped_t_s"] if clear and clear["entrapped_t_s"] is not None else alarm_t_s
        start = max((onset or 0.0), 0.0)
        outage = FaultConfig(reference_outage_rover="rover_1", reference_outage_s=((start, start + 5.0),))
        return {"faults": outage}
    if fault == "rover_0 reference out 20 s":
        return {"faults": FaultConfig(reference_outage_rover="rover_0", reference_outage_s=((5.0, 25.0),))}
    if fault == "rover_0 noise burst 0.1 m/s":
        burst = FaultConfig(
            reference_noise_burst_rover="rover_0",
            reference_noise_burst_s=((5.0, 15.0),),
            reference_noise_burst_std_mps=0.1,
        )
        return {"faults": burst}
    if fault.startswith("claw slips above "):
        limit_n = float(fault.removeprefix("claw slips above ").removesuffix(" N"))
        return {"faults": FaultConfig(tow_slip_start_s=0.0, tow_slip_force_limit_n=limit_n)}
    return {}


def run(scenario: str, seed: int, fault: str, fidelity: str, clear: dict | None) -> dict:
    env = rescue_env.parallel_env(scenario=scenario, fidelity=fidelity, **_config(fault, clear))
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
    parser.add_argument("--faults", nargs="+", choices=FAULTS[1:], default=list(FAULTS[1:]))
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    rows = []
    start = time.perf_counter()
    for scenario in args.scenarios:
        for seed in range(args.first_seed, args.first_seed + args.seeds):
            clear = run(scenario, seed, "none", args.fidelity, None)
            rows.append({"scenario": scenario, "seed": seed, "fault": "none", **clear})
            for fault in args.faults:
                summary = run(scenario, seed, fault, args.fidelity, clear)
                rows.append({"scenario": scenario, "seed": seed, "fault": fault, **summary})
    table = []
    for scenario in args.scenarios:
        for fault in ("none", *args.faults):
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
            f"  {t['scenario']:14s} {t['fault']:28s} success {t['success']:2d}/{t['episodes']:<2d} "
            f"median free {median:>8s}  false SOS {t['false_sos']}  {'; '.join(t['failures'])}"
        )
    print(f"({wall:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
