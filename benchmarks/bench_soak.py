"""Soak: long runs of the mission env with random and scripted actions, random resets and reset options.

For each fidelity, ``--steps`` control steps (default 200,000) in episodes of
random length: each episode resets with a random seed and random reset options
(scenario, victim, start), then drives with uniform random actions, random
actions biased forward, or the scripted team, until it ends or a random step
limit. Printed per fidelity: steps run, episodes, exceptions (must be 0),
non-finite observations or rewards (must be 0), the process's RSS after a
warm-up and at the end (growth must stay <= 20 MB), and the median step time of
the first and the last tenth of the steps (drift must stay <= 10%).

    python benchmarks/bench_soak.py [--steps 200000] [--fidelity fast|default|both] [--seed 0] [--json]

The run is seeded: the same seed gives the same episodes.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
import traceback

import numpy as np
import psutil

import rescue_env
from agents.scripted.behaviours.team import ScriptedTeam

SCENARIOS = ("flat", "rocky", "high_centered", "jiggling")
HAZARD_SCENARIOS = ("high_centered", "jiggling")
STARTS = ("lanes", "behind_victim")
POLICIES = ("random", "forward", "scripted")
TARGET_RSS_GROWTH_MB = 20.0
TARGET_DRIFT = 0.10
WARM_UP_STEPS = 2_000


def soak(fidelity: str, steps: int, seed: int) -> dict:
    rng = np.random.default_rng(seed)
    env = rescue_env.parallel_env(fidelity=fidelity)
    process = psutil.Process()
    times: list[float] = []
    exceptions: list[str] = []
    non_finite = episodes = done = 0
    rss_warm = None
    while done < steps:
        scenario = str(rng.choice(SCENARIOS))
        options = {"scenario": scenario}
        if scenario in HAZARD_SCENARIOS:  # the behind-victim start needs a victim
            options["start"] = str(rng.choice(STARTS))
        if rng.random() < 0.5:
            options["victim"] = str(rng.choice(env.possible_agents))
        policy = str(rng.choice(POLICIES))
        limit = int(rng.integers(50, 1500))
        try:
            observations, _ = env.reset(seed=int(rng.integers(2**31)), options=options)
            team = None
            if policy == "scripted":
                team = ScriptedTeam.for_env(env)
                team.reset(env.known_map())
            episodes += 1
            for _ in range(limit):
                if not env.agents or done >= steps:
                    break
                actions = _actions(policy, env, observations, team, rng)
                start = time.perf_counter()
                observations, rewards, _, _, _ = env.step(actions)
                times.append(time.perf_counter() - start)
                done += 1
                non_finite += sum(not np.all(np.isfinite(o)) for o in observations.values())
                non_finite += sum(not np.isfinite(r) for r in rewards.values())
                if rss_warm is None and done >= WARM_UP_STEPS:
                    rss_warm = process.memory_info().rss
        except Exception:  # a soak counts failures instead of stopping at the first
            exceptions.append(traceback.format_exc(limit=3))
    env.close()
    rss_end = process.memory_info().rss
    tenth = max(len(times) // 10, 1)
    first, last = statistics.median(times[:tenth]), statistics.median(times[-tenth:])
    return {
        "fidelity": fidelity,
        "steps": done,
        "episodes": episodes,
        "exceptions": len(exceptions),
        "first_exceptions": exceptions[:3],
        "non_finite": int(non_finite),
        "rss_warm_mb": round((rss_warm or rss_end) / 2**20, 1),
        "rss_end_mb": round(rss_end / 2**20, 1),
        "rss_growth_mb": round((rss_end - (rss_warm or rss_end)) / 2**20, 1),
        "step_ms_first_tenth": round(1e3 * first, 3),
        "step_ms_last_tenth": round(1e3 * last, 3),
        "drift": round(last / first - 1.0, 3),
    }


def _actions(policy: str, env, observations: dict, team, rng: np.random.Generator) -> dict:
    if policy == "scripted":
        return team.act(observations)
    if policy == "forward":
        return {
            a: np.array([rng.uniform(0.2, 1), rng.uniform(-0.3, 0.3), rng.uniform(-1, 1)], np.float32)
            for a in env.agents
        }
    return {a: rng.uniform(-1, 1, 3).astype(np.float32) for a in env.agents}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200_000, help="control steps per fidelity")
    parser.add_argument("--fidelity", choices=("fast", "default", "both"), default="both")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    fidelities = ("fast", "default") if args.fidelity == "both" else (args.fidelity,)
    results = []
    for fidelity in fidelities:
        start = time.perf_counter()
        result = soak(fidelity, args.steps, args.seed)
        result["wall_s"] = round(time.perf_counter() - start, 1)
        results.append(result)
        if not args.json:
            ok = (
                result["exceptions"] == 0
                and result["non_finite"] == 0
                and result["rss_growth_mb"] <= TARGET_RSS_GROWTH_MB
                and result["drift"] <= TARGET_DRIFT
            )
            print(
                f"{fidelity}: {result['steps']} steps in {result['episodes']} episodes "
                f"({result['wall_s']:.0f} s); "
                f"exceptions {result['exceptions']}, non-finite {result['non_finite']}; "
                f"RSS {result['rss_warm_mb']} -> {result['rss_end_mb']} MB ({result['rss_growth_mb']:+.1f}); "
                f"step {result['step_ms_first_tenth']:.2f} -> {result['step_ms_last_tenth']:.2f} ms "
                f"({100 * result['drift']:+.1f}%); {'targets met' if ok else 'TARGETS NOT MET'}",
                flush=True,
            )
            for text in result["first_exceptions"]:
                print(text)
    if args.json:
        print(json.dumps(results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
