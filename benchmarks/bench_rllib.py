"""RLlib sampling throughput on the mission with 1 and 2 env runners, and the learner's cost per batch.

Runs in the RLlib venv (``scripts/integration.sh`` builds ``.venv-rllib``)::

    .venv-rllib/bin/python benchmarks/bench_rllib.py [--iterations 3] [--batch 2000] [--runners 1 2]

For each runner count: a multi-agent PPO run (:mod:`agents.training.rllib`, the
fast preset) of ``--iterations`` iterations after one warm-up; per iteration,
env steps over the env runners' sampling time (sampling rate, and per runner)
and the learner update's time for one train batch (sampling: the iteration's
wall time minus the update). A cluster of N nodes with
R runners each samples at most N * R times the per-runner rate; the learner's
time per batch is the bound that does not shrink with more runners, so one
iteration takes at least ``learn_s`` plus ``batch / (N * R * per_runner_rate)``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time

from agents.training import rllib


def measure(runners: int, iterations: int, batch: int) -> dict:
    lines: list[dict] = []
    with tempfile.TemporaryDirectory() as out:
        cfg = rllib.RllibTrainConfig(
            timesteps=batch * (iterations + 1),
            env_runners=runners,
            out=out,
            train_batch_size=batch,
            minibatch_size=min(250, batch),
            num_epochs=5,
        )
        start = time.perf_counter()
        rllib.train(cfg, on_iteration=lines.append)
        wall = time.perf_counter() - start
    timed = lines[1:]  # the first iteration warms up the runners and the learner
    steps = statistics.median(line["env_steps_per_s"] for line in timed)
    # RLlib's timers are smoothed over iterations (the warm-up included): the learner's is steady,
    # the sampling time is taken as the iteration's wall time minus the learner update.
    learn = statistics.median(line["learn_s"] for line in timed if line["learn_s"] is not None)
    sample_rate = statistics.median(
        line["env_steps_per_s"] * line["iteration_wall_s"] / (line["iteration_wall_s"] - learn)
        for line in timed
    )
    return {
        "env_runners": runners,
        "iterations_timed": len(timed),
        "env_steps_per_s": round(steps, 1),
        "sampling_env_steps_per_s": round(sample_rate, 1),
        "per_runner_env_steps_per_s": round(sample_rate / max(runners, 1), 1),
        "learn_s_per_batch": round(learn, 2),
        "run_wall_s": round(wall, 1),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=3, help="timed iterations per runner count")
    parser.add_argument("--batch", type=int, default=2000, help="env steps per train batch")
    parser.add_argument("--runners", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    import ray

    ray.init(include_dashboard=False, log_to_driver=False)
    results = [measure(r, args.iterations, args.batch) for r in args.runners]
    ray.shutdown()
    if args.json:
        print(json.dumps(results))
        return 0
    print(f"multi-agent PPO on the mission (fast preset), train batch {args.batch} env steps:")
    print(f"  {'runners':>7s} {'steps/s':>8s} {'sampling':>9s} {'per runner':>11s} {'learn/batch':>12s}")
    for r in results:
        print(
            f"  {r['env_runners']:7d} {r['env_steps_per_s']:8.1f} {r['sampling_env_steps_per_s']:9.1f} "
            f"{r['per_runner_env_steps_per_s']:11.1f} {r['learn_s_per_batch']:10.2f} s"
        )
    if len(results) > 1:
        base = results[0]["env_steps_per_s"]
        print("  ratio to the first: " + ", ".join(f"{r['env_steps_per_s'] / base:.2f}x" for r in results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
