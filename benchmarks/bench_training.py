"""Benchmark: learned and scripted rescuers side by side on the goal task, and training speed.

Prints, measured in this run (tests assert none of these):

1. docking on ``--episodes`` held-out seeds of RoverRescue/ApproachGoal-v0
   (default 50, seeds 1000..1049, used neither for training nor for model
   selection), every start simulated afresh and the same for every policy:
   the RL policy (``--policy``, a goal policy through the task's ``step()``),
   the shipped behaviour clone and the scripted rescuer (both mission-level,
   through ``step_rescuer()``): success (latch) rate, collision rate, mean and
   95th-percentile time to dock (SOS reception to latch);
2. reset time of the goal task: a start simulated afresh (the run-up to the SOS)
   and a pooled start restored (medians over ``--resets`` each), the wall time
   of one step (random actions), and the pooled reset's share of an average
   episode's wall time (the RL policy's mean episode length in step 1, else the
   task's limit); one decision beside its raw physics floor (the same world
   driven by motor commands and ``stepSimulation`` alone, in alternating blocks);
3. training throughput: ``--train-steps`` steps of ``--algo`` (with HER) on the
   goal task in one worker and in ``--n-envs`` ``SubprocVecEnv`` workers:
   env steps/s and gradient steps/s of the learning loop (its first 301 steps
   per worker are random, without gradient steps: HER needs a finished episode),
   and env steps per CPU second of the trainer and its workers together
   (throughput per core: what a run gets from each core it is given), beside
   the load average.

Usage::

    python benchmarks/bench_training.py [--policy PATH] [--episodes 50] [--seed 1000] [--workers 2]
                                        [--fidelity fast] [--resets 8] [--train-steps 3000]
                                        [--algo tqc] [--n-envs 2] [--skip-docking] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time

import numpy as np


def docking(policy: str, episodes: int, seed: int, workers: int, fidelity: str) -> dict:
    """The RL policy, the behaviour clone and the scripted rescuer on the same fresh starts."""
    from agents.learned import resolve_policy_path
    from agents.training.goal_evaluation import evaluate_goal

    # A policy given as the clone itself is evaluated once, by that name.
    same = resolve_policy_path(policy) == resolve_policy_path("clone")
    report = evaluate_goal(["clone"] if same else [policy, "clone"], episodes, seed, workers, fidelity)
    per_episode = report.pop("per_episode")
    rl = per_episode.get(policy) or next(iter(per_episode.values()))
    report["rl_mean_episode_steps"] = float(np.mean([e["steps"] for e in rl]))
    return report


def reset_times(resets: int, seed: int = 0) -> dict:
    """Median wall milliseconds of a fresh start (simulated) and a pooled one (restored)."""
    from rescue_env.envs.approach_goal import ApproachGoalEnv

    env = ApproachGoalEnv()
    fresh, pooled, step_s = [], [], []
    try:
        for k in range(resets):
            start = time.perf_counter()
            env.reset(seed=seed + k, options={"fresh": True})
            fresh.append(time.perf_counter() - start)
        for k in range(resets):
            start = time.perf_counter()
            _, info = env.reset(seed=seed + k)
            pooled.append(time.perf_counter() - start)
            assert info["pooled"]
            env.action_space.seed(seed + k)
            for _ in range(50):
                start = time.perf_counter()
                _, _, terminated, truncated, _ = env.step(env.action_space.sample())
                step_s.append(time.perf_counter() - start)
                if terminated or truncated:
                    break
    finally:
        env.close()
    return {
        "fresh_ms": round(1e3 * float(np.median(fresh)), 1),
        "pooled_ms": round(1e3 * float(np.median(pooled)), 2),
        "step_ms": round(1e3 * float(np.median(step_s)), 2),
        "resets": resets,
    }


def goal_step_against_floor(blocks: int = 6, steps: int = 40, seed: int = 0) -> dict:
    """The goal task's decision step beside its raw physics floor, in alternating blocks (CPU time).

    Per block: ``steps`` random decisions of the env (one reset after an episode's end, not timed),
    the time its own ``stepSimulation`` calls take inside them, and the floor: the same number of
    decisions of the same site's world driven by the motor commands and ``stepSimulation`` alone.
    Medians over blocks, milliseconds per decision (0.4 s: ``action_repeat`` control steps).
    """
    from bench_env import _Clock

    from rescue_env.envs.approach_goal import ApproachGoalEnv

    env = ApproachGoalEnv()
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    clock, wrapped = _Clock(time.process_time), set()
    env_ms, physics_ms, floor_ms = [], [], []
    try:
        for _ in range(blocks):
            clock.seconds.clear()
            spent = 0.0
            for _ in range(steps):
                mission = env.mission_env
                if id(mission.sim) not in wrapped:
                    clock.wrap(mission.sim, "step", "physics")
                    wrapped.add(id(mission.sim))
                start = time.process_time()
                _, _, terminated, truncated, _ = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
                spent += time.process_time() - start
                if terminated or truncated:
                    env.reset(seed=int(rng.integers(1000)))
            env_ms.append(1e3 * spent / steps)
            physics_ms.append(1e3 * clock.seconds["physics"] / steps)
            mission = env.mission_env
            sim, substeps = mission.sim, mission.substeps_per_control
            start = time.process_time()
            for _ in range(steps * env.config.action_repeat):
                for rover in mission.rovers:
                    rover.command(float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1)))
                for _ in range(substeps):
                    sim.step_simulation()
            floor_ms.append(1e3 * (time.process_time() - start) / steps)
            env.reset(seed=int(rng.integers(1000)))  # the floor loop drove the world: start afresh
    finally:
        env.close()
    step, physics, floor = (float(np.median(x)) for x in (env_ms, physics_ms, floor_ms))
    return {
        "decision_ms": round(step, 2),
        "physics_inside_ms": round(physics, 2),
        "floor_ms": round(floor, 2),
        "x_floor": round(step / floor, 2),
        "blocks": blocks,
        "steps_per_block": steps,
    }


def reset_share(resets: dict, episode_steps: float) -> float:
    """The pooled reset's share of an episode of ``episode_steps`` steps, reset included."""
    episode_ms = resets["pooled_ms"] + episode_steps * resets["step_ms"]
    return resets["pooled_ms"] / episode_ms


def training_throughput(steps: int, algo: str, n_envs: int) -> dict:
    """One short HER run on the goal task: the learning loop's speed (see the module docstring)."""
    from agents.training.config import TrainConfig
    from agents.training.train import train
    from rescue_env.envs.approach_goal import ApproachGoalConfig

    with tempfile.TemporaryDirectory() as out:
        config = TrainConfig(
            algo=algo,
            her=algo != "ppo",
            timesteps=steps,
            n_envs=n_envs,
            # HER samples finished episodes only: random steps until each worker has ended one.
            learning_starts=(ApproachGoalConfig.max_steps + 1) * n_envs,
            eval_freq=0,
            checkpoint_freq=0,
            final_eval=False,
            progress_bar=False,
            out=out,
        )
        summary = train(config)
    return {
        k: summary[k]
        for k in (
            "n_envs",
            "timesteps",
            "wall_time_s",
            "env_steps_per_s",
            "gradient_steps",
            "gradient_steps_per_s",
            "cpu_time_s",
            "env_steps_per_cpu_s",
        )
    }


def _parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", default="learned", help="the RL policy: learned or a path")
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument("--workers", type=int, default=2, help="processes for the docking episodes")
    parser.add_argument("--fidelity", choices=["fast", "default"], default="fast")
    parser.add_argument("--resets", type=int, default=8, help="resets of each kind")
    parser.add_argument("--train-steps", type=int, default=3000, help="env steps of each training run")
    parser.add_argument("--algo", choices=["sac", "tqc"], default="tqc")
    parser.add_argument("--n-envs", type=int, default=2, help="workers of the second training run")
    parser.add_argument("--skip-docking", action="store_true")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON only")
    return parser.parse_args(argv)


def measure(args: argparse.Namespace) -> dict:
    """Every figure of the module docstring: ``docking`` (unless skipped), ``resets`` and ``training``."""
    figures: dict = {}
    if not args.skip_docking:
        figures["docking"] = docking(args.policy, args.episodes, args.seed, args.workers, args.fidelity)
    figures["resets"] = reset_times(args.resets)
    figures["floor"] = goal_step_against_floor()
    if "docking" in figures:
        steps = figures["docking"]["rl_mean_episode_steps"]
    else:
        from rescue_env.envs.approach_goal import ApproachGoalConfig

        steps = float(ApproachGoalConfig.max_steps)
    figures["resets"]["episode_steps"] = round(steps, 1)
    figures["resets"]["pooled_share_of_episode"] = round(reset_share(figures["resets"], steps), 4)
    load_before = os.getloadavg()[0]
    figures["training"] = {
        "algo": args.algo,
        "runs": [training_throughput(args.train_steps, args.algo, n) for n in sorted({1, args.n_envs})],
        "load_average_1min_before": round(load_before, 2),
        "cpu_count": os.cpu_count(),
    }
    return figures


def _print_docking(d: dict) -> None:
    def fmt(v):
        return "n/a" if v is None else f"{v:.1f} s"

    print(
        f"Docking on {d['episodes']} held-out seeds from {d['seed']} "
        f"({d['env_id']}, fidelity {d['fidelity']}):"
    )
    print(f"  {'':28s} {'success':>8s} {'collisions':>11s} {'mean dock':>10s} {'p95 dock':>9s}")
    for name, f in d["policies"].items():
        print(
            f"  {name[-28:]:28s} {f['success_rate']:8.2f} {f['collision_rate']:11.2f} "
            f"{fmt(f['mean_time_to_dock_s']):>10s} {fmt(f['p95_time_to_dock_s']):>9s}"
        )
    print(f"  (evaluation wall time {d['wall_time_s']:.0f} s)")


def _print_resets_and_training(figures: dict) -> None:
    r = figures["resets"]
    print(
        f"Goal-task reset: fresh start {r['fresh_ms']:.0f} ms, pooled start {r['pooled_ms']:.1f} ms "
        f"(medians of {r['resets']}); one step {r['step_ms']:.1f} ms; a pooled reset is "
        f"{100 * r['pooled_share_of_episode']:.1f}% of an episode of {r['episode_steps']:.0f} steps"
    )
    f = figures["floor"]
    print(
        f"Goal-task decision (0.4 s) against its raw-physics floor, CPU time, median of {f['blocks']} "
        f"blocks: {f['decision_ms']:.1f} ms (physics inside {f['physics_inside_ms']:.1f} ms), floor "
        f"{f['floor_ms']:.1f} ms: {f['x_floor']:.2f}x the floor"
    )
    t = figures["training"]
    print(
        f"Training {t['algo']} + HER on the goal task (load average before: "
        f"{t['load_average_1min_before']}, {t['cpu_count']} CPUs):"
    )
    for run in t["runs"]:
        print(
            f"  {run['n_envs']} worker(s): {run['env_steps_per_s']:.0f} env steps/s, "
            f"{run['gradient_steps_per_s']:.0f} gradient steps/s, {run['env_steps_per_cpu_s']:.0f} env steps "
            f"per CPU second ({run['timesteps']} steps in {run['wall_time_s']:.0f} s, "
            f"CPU {run['cpu_time_s']:.0f} s)"
        )


def main(argv: list[str] | None = None) -> int:
    args = _parse_args(argv)
    figures = measure(args)
    if args.json:
        print(json.dumps(figures))
        return 0
    if "docking" in figures:
        _print_docking(figures["docking"])
    _print_resets_and_training(figures)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
