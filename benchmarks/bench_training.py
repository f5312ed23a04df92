"""Benchmark of the learned approach: the shipped PPO policy against the scripted rescuer, and training speed.

Prints, measured in this run (tests assert none of these):

1. docking: the shipped PPO policy (``agents/policies/approach_ppo.zip``) on
   ``--episodes`` held-out seeds of RoverRescue/Approach-v0 (default 50, seeds
   1000..1049, used neither for training nor for its model selection), and the
   scripted rescuer on the same seeds: success (latch) rate, time to dock
   (SOS reception to latch), collision rate;
2. training cost of the shipped policy, as recorded by ``rover-rescue train``
   when it was trained (wall time, CPU time of the trainer and its workers,
   steps), read from ``agents/policies/approach_ppo.json``;
3. rollout throughput of Approach-v0 with random actions: ``SubprocVecEnv``
   with 2 workers against one env in the main process (``DummyVecEnv``), in
   alternating blocks, and the median of the paired ratios (target >= 1.6x on
   2 free cores; other work on the machine lowers it, so the load average is
   printed beside it), then the same over a pure-CPU stand-in env with the same
   spaces, info and mean step time: the ceiling this machine's process hand-offs
   leave for any env of that step time, and the bound lockstep alone sets (two
   envs stepped in turn in one process: summed step times over summed maxima).

Usage::

    python benchmarks/bench_training.py [--episodes 50] [--seed 1000] [--workers 2]
                                        [--throughput-steps 3000] [--blocks 6] [--skip-docking] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np


def _make_venv(n_envs: int, seed: int, env=None):
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    from agents.training.config import ENV_ENTRY

    cls = SubprocVecEnv if n_envs > 1 else DummyVecEnv
    kwargs = {"start_method": "forkserver"} if n_envs > 1 else None
    return make_vec_env(env or ENV_ENTRY, n_envs=n_envs, seed=seed, vec_env_cls=cls, vec_env_kwargs=kwargs)


def stand_in_env(step_s: float):
    """A pure-CPU stand-in for Approach-v0: its spaces and its reset info dict, and a busy loop
    of ``step_s`` per step instead of the simulation (no memory traffic, no resets).

    SubprocVecEnv over it measures what this machine's process hand-offs alone leave of 2x for
    an env of that step time: the ceiling of the real env's ratio. The class is local so that
    cloudpickle ships it to the forkserver workers by value.
    """
    import gymnasium

    from agents.training.config import ENV_ENTRY

    real = gymnasium.make(ENV_ENTRY)
    _, info = real.reset(seed=0)
    spaces = real.observation_space, real.action_space
    real.close()

    class StandIn(gymnasium.Env):
        observation_space, action_space = spaces

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            return np.zeros(self.observation_space.shape, np.float32), dict(info)

        def step(self, action):
            deadline = time.perf_counter() + step_s
            while time.perf_counter() < deadline:
                pass
            return np.zeros(self.observation_space.shape, np.float32), 0.0, False, False, dict(info)

    return StandIn


def lockstep_bound(steps: int, seed: int = 0) -> dict:
    """What SubprocVecEnv's lockstep alone leaves of 2x: two Approach-v0 envs stepped in turn in
    this process under random actions (resets included, timed as part of the step that triggers
    them); a lockstep step of both lasts as long as the slower of the pair, so the bound is the
    sum of both envs' step times over the sum of the pairwise maxima."""
    import gymnasium

    from agents.training.config import ENV_ENTRY

    envs = [gymnasium.make(ENV_ENTRY) for _ in range(2)]
    rng = np.random.default_rng(seed)
    times = np.zeros((max(1, steps // 2), 2))
    try:
        for i, env in enumerate(envs):
            env.reset(seed=seed + 200 + i)
        for k in range(len(times)):
            actions = rng.uniform(-1.0, 1.0, (2, 3)).astype(np.float32)
            for i, env in enumerate(envs):
                start = time.perf_counter()
                _, _, terminated, truncated, _ = env.step(actions[i])
                if terminated or truncated:
                    env.reset()
                times[k, i] = time.perf_counter() - start
    finally:
        for env in envs:
            env.close()
    return {"ratio": round(float(times.sum() / times.max(axis=1).sum()), 2), "pairs": len(times)}


def throughput(steps: int, blocks: int = 6, seed: int = 0, env=None) -> dict:
    """Env steps per second under random actions, resets included: one env (``DummyVecEnv``)
    against ``SubprocVecEnv`` with 2 workers, in alternating blocks of ``steps / blocks`` env
    steps each (the idle side's workers wait on their pipes), so a change of machine load hits
    both sides alike; the ratio is the median of the paired blocks. ``env``: Approach-v0 by
    default, or an env class (:func:`stand_in_env`)."""
    single, double = _make_venv(1, seed, env), _make_venv(2, seed + 100, env)
    rng = np.random.default_rng(seed)
    per_block = max(2, steps // blocks)
    rates: dict[int, list[float]] = {1: [], 2: []}
    try:
        single.reset()
        double.reset()
        for _ in range(blocks):
            for n_envs, venv in ((1, single), (2, double)):
                rounds = per_block // n_envs
                start = time.perf_counter()
                for _ in range(rounds):
                    venv.step(rng.uniform(-1.0, 1.0, (n_envs, 3)).astype(np.float32))
                rates[n_envs].append(rounds * n_envs / (time.perf_counter() - start))
    finally:
        single.close()
        double.close()
    ratios = np.array(rates[2]) / np.array(rates[1])
    return {
        "dummy_1_env_steps_per_s": round(float(np.median(rates[1])), 1),
        "subproc_2_workers_steps_per_s": round(float(np.median(rates[2])), 1),
        "ratio": round(float(np.median(ratios)), 2),
        "ratio_min": round(float(ratios.min()), 2),
        "ratio_max": round(float(ratios.max()), 2),
        "blocks": blocks,
        "steps_per_block": per_block,
    }


def _parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument("--workers", type=int, default=2, help="processes for the docking episodes")
    parser.add_argument("--throughput-steps", type=int, default=3000, help="env steps per side, all blocks")
    parser.add_argument("--blocks", type=int, default=6, help="alternating blocks per side")
    parser.add_argument("--skip-docking", action="store_true")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON only")
    return parser.parse_args(argv)


def measure(args: argparse.Namespace) -> dict:
    """Every figure of the module docstring: ``docking`` (unless skipped), ``training``,
    ``throughput``, ``throughput_ceiling`` and ``lockstep_bound``."""
    from agents.learned import shipped_metadata
    from agents.training.evaluation import evaluate

    figures: dict = {}
    if not args.skip_docking:
        report = evaluate("learned", args.episodes, args.seed, workers=args.workers)
        report.pop("per_episode")
        figures["docking"] = report
    meta = shipped_metadata()
    figures["training"] = {
        k: meta.get(k)
        for k in ("algo", "timesteps", "n_envs", "wall_time_s", "total_wall_time_s", "cpu_time_s", "command")
    }
    load_before = os.getloadavg()[0]
    figures["throughput"] = {
        **throughput(args.throughput_steps, args.blocks),
        "load_average_1min_before": round(load_before, 2),
        "cpu_count": os.cpu_count(),
    }
    step_s = 1.0 / figures["throughput"]["dummy_1_env_steps_per_s"]
    ceiling = throughput(args.throughput_steps, args.blocks, env=stand_in_env(step_s))
    figures["throughput_ceiling"] = {"stand_in_step_ms": round(1e3 * step_s, 2), **ceiling}
    figures["lockstep_bound"] = lockstep_bound(args.throughput_steps // 2)
    return figures


def _print_docking(d: dict) -> None:
    def fmt(v):
        return "n/a" if v is None else f"{v:.1f} s"

    print(f"Docking on {d['episodes']} held-out seeds from {d['seed']} (Approach-v0):")
    print(f"  {'':22s} {'success':>8s} {'time to dock':>13s} {'collisions':>11s}")
    print(
        f"  {'shipped PPO policy':22s} {d['success_rate']:8.2f} {fmt(d['mean_time_to_dock_s']):>13s} "
        f"{d['collision_rate']:11.2f}"
    )
    print(
        f"  {'scripted rescuer':22s} {d['scripted_success_rate']:8.2f} "
        f"{fmt(d['scripted_mean_time_to_dock_s']):>13s} {d['scripted_collision_rate']:11.2f}"
    )
    print(f"  (evaluation wall time {d['wall_time_s']:.0f} s)")


def _print_training_and_throughput(figures: dict) -> None:
    t = figures["training"]
    print(
        f"Shipped policy training: {t['algo']} {t['timesteps']} steps, {t['n_envs']} workers, "
        f"PPO wall {t['wall_time_s']} s, total wall {t['total_wall_time_s']} s "
        f"(demonstrations and cloning included), CPU {t['cpu_time_s']} s"
    )
    print(f"  reproduce: {t['command']}")
    th = figures["throughput"]
    print(
        f"Rollout throughput (random actions): 1 env {th['dummy_1_env_steps_per_s']:.0f} steps/s, "
        f"SubprocVecEnv x2 {th['subproc_2_workers_steps_per_s']:.0f} steps/s (medians of {th['blocks']} "
        f"alternating blocks of {th['steps_per_block']} steps), ratio {th['ratio']:.2f}x "
        f"(blocks {th['ratio_min']:.2f}-{th['ratio_max']:.2f}x; load average before: "
        f"{th['load_average_1min_before']}, {th['cpu_count']} CPUs)"
    )
    c = figures["throughput_ceiling"]
    print(
        f"  ceiling on this machine: a pure-CPU stand-in with Approach-v0's spaces and info and a "
        f"{c['stand_in_step_ms']:.2f} ms busy step gives {c['ratio']:.2f}x "
        f"(blocks {c['ratio_min']:.2f}-{c['ratio_max']:.2f}x): what SubprocVecEnv's hand-offs leave"
    )
    b = figures["lockstep_bound"]
    print(
        f"  lockstep bound: two Approach-v0 envs stepped in turn in one process, {b['pairs']} pairs: "
        f"their summed step time is {b['ratio']:.2f}x the summed slower-of-each-pair, what lockstep leaves"
    )


def main(argv: list[str] | None = None) -> int:
    args = _parse_args(argv)
    figures = measure(args)
    if args.json:
        print(json.dumps(figures))
        return 0
    if "docking" in figures:
        _print_docking(figures["docking"])
    _print_training_and_throughput(figures)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
