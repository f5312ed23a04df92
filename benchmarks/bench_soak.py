"""Soak: long runs of the mission env with random and scripted actions, random resets and reset options.

For each fidelity, ``--steps`` control steps (default 200,000) in episodes of
random length: each episode resets with a random seed and random reset options
(scenario, victim, start), then drives with uniform random actions, random
actions biased forward, or the scripted team, until it ends or a random step
limit. Faults on and off: a share (``--fault-share``, default half) of the
episodes run under a random fault schedule (:func:`random_faults`: radio
blackouts, velocity-reference outages and noise bursts, a failing or weak wheel
motor, a slipping tow claw, each drawn with probability one half), the others
without. Printed per fidelity: steps run, episodes, exceptions (must be 0),
non-finite observations or rewards (must be 0), the process's RSS after a
warm-up and at the end (growth must stay <= 20 MB), and the median step time of
the first and the last tenth of the steps (drift must stay <= 10%).

    python benchmarks/bench_soak.py [--steps 200000] [--fidelity fast|default|both] [--seed 0]
        [--fault-share 0.5] [--json]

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
from rescue_env.mission.comms import ChannelConfig
from rescue_env.mission.faults import WHEELS, FaultConfig

SCENARIOS = ("flat", "rocky", "high_centered", "jiggling")
HAZARD_SCENARIOS = ("high_centered", "jiggling")
STARTS = ("lanes", "behind_victim")
POLICIES = ("random", "forward", "scripted")
TARGET_RSS_GROWTH_MB = 20.0
TARGET_DRIFT = 0.10
WARM_UP_STEPS = 2_000


def _windows(rng: np.random.Generator, longest_s: float) -> tuple[tuple[float, float], ...]:
    """One or two windows starting in the first minute, each up to ``longest_s`` long."""
    starts = np.sort(rng.uniform(0.0, 60.0, int(rng.integers(1, 3))))
    return tuple((float(a), float(a + rng.uniform(0.5, longest_s))) for a in starts)


def random_faults(rng: np.random.Generator, agents: list[str]) -> tuple[FaultConfig, ChannelConfig]:
    """A random fault schedule: each kind of fault present with probability one half."""
    fields: dict = {}
    if rng.random() < 0.5:
        fields.update(
            motor_rover=str(rng.choice(agents)),
            motor_wheel=str(rng.choice(WHEELS)),
            motor_start_s=float(rng.uniform(0.0, 30.0)),
            motor_strength=float(rng.uniform(0.0, 1.0)),
        )
    if rng.random() < 0.5:
        fields.update(reference_outage_rover=str(rng.choice(agents)), reference_outage_s=_windows(rng, 20.0))
    if rng.random() < 0.5:
        fields.update(
            reference_noise_burst_rover=str(rng.choice(agents)),
            reference_noise_burst_s=_windows(rng, 15.0),
            reference_noise_burst_std_mps=float(rng.uniform(0.01, 0.3)),
        )
    if rng.random() < 0.5:
        fields.update(
            tow_slip_start_s=float(rng.uniform(0.0, 60.0)),
            tow_slip_force_limit_n=float(rng.uniform(5.0, 40.0)),
        )
    blackouts = _windows(rng, 15.0) if rng.random() < 0.5 else ()
    return FaultConfig(**fields), ChannelConfig(blackouts_s=blackouts)


def soak(fidelity: str, steps: int, seed: int, fault_share: float = 0.5) -> dict:
    rng = np.random.default_rng(seed)
    env = rescue_env.parallel_env(fidelity=fidelity)
    clear = env.config
    process = psutil.Process()
    times: list[float] = []
    exceptions: list[str] = []
    non_finite = episodes = faulty = done = 0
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
        with_faults = bool(rng.random() < fault_share)
        try:
            # Faults and the channel are read at each reset and step, so the next episode runs under
            # this schedule without rebuilding the world.
            if with_faults:
                faults, channel = random_faults(rng, env.possible_agents)
                env.config = clear.with_overrides(faults=faults, channel=channel)
            else:
                env.config = clear
            observations, _ = env.reset(seed=int(rng.integers(2**31)), options=options)
            faulty += with_faults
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
        "episodes_with_faults": faulty,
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


def _share(text: str) -> float:
    value = float(text)
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be in [0, 1], got {text!r}")
    return value


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200_000, help="control steps per fidelity")
    parser.add_argument("--fidelity", choices=("fast", "default", "both"), default="both")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--fault-share", type=_share, default=0.5, help="share of episodes with faults")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    fidelities = ("fast", "default") if args.fidelity == "both" else (args.fidelity,)
    results = []
    for fidelity in fidelities:
        start = time.perf_counter()
        result = soak(fidelity, args.steps, args.seed, args.fault_share)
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
                f"({result['episodes_with_faults']} with faults; {result['wall_s']:.0f} s); "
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
