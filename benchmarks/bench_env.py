"""Mission env speed: env steps/s and real-time factor beside the raw physics floor of the same scene.

For each fidelity preset the env runs random actions on rocky terrain (no
hazard, so nothing ends the episode). The floor is the same world, same
bodies and same number of substeps per control step, driven by plain
``stepSimulation`` calls plus the rovers' motor commands: what any loop over
this scene must pay. Env and floor run in alternating blocks in the same
process so machine load hits both alike; medians over the blocks are printed.

Targets (issue 4): default fidelity >= 10x real time, env step <= 1.3x the
floor, fast preset >= 40x real time.

    .venv/bin/python benchmarks/bench_env.py [--blocks 5] [--steps 40]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import rescue_env


def measure(fidelity: str, blocks: int, steps: int, seed: int) -> dict[str, float]:
    env = rescue_env.parallel_env(scenario="rocky", fidelity=fidelity, max_cycles=10**6)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    sim = env.sim
    step_simulation = sim.client.stepSimulation
    substeps = env._substeps
    control_dt = 1.0 / env.config.control_rate_hz

    def actions():
        return {a: rng.uniform(-1, 1, 3).astype(np.float32) for a in env.possible_agents}

    for _ in range(10):  # warm up caches and contacts
        env.step(actions())
    env_times, floor_times = [], []
    for _ in range(blocks):
        acts = [actions() for _ in range(steps)]
        t0 = time.perf_counter()
        for a in acts:
            env.step(a)
        env_times.append((time.perf_counter() - t0) / steps)
        acts = [actions() for _ in range(steps)]
        t0 = time.perf_counter()
        for a in acts:
            for i, rover in enumerate(env.rovers):
                cmd = a[env.possible_agents[i]]
                rover.command(float(cmd[0]), float(cmd[1]))
            for _ in range(substeps):
                step_simulation()
        floor_times.append((time.perf_counter() - t0) / steps)
    env.close()
    env_s = statistics.median(env_times)
    floor_s = statistics.median(floor_times)
    return {
        "env_step_ms": env_s * 1e3,
        "env_steps_per_s": 1.0 / env_s,
        "env_rtf": control_dt / env_s,
        "floor_step_ms": floor_s * 1e3,
        "floor_rtf": control_dt / floor_s,
        "ratio": env_s / floor_s,
        "substeps": substeps,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--blocks", type=int, default=5)
    parser.add_argument("--steps", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    targets = {"default": 10.0, "fast": 40.0}
    header = ("fidelity", "env ms", "steps/s", "RTF", "floor ms", "floor RTF", "env/floor")
    print("{:<9} {:>7} {:>8} {:>6} {:>9} {:>9} {:>9}".format(*header))
    for fidelity in ("default", "fast"):
        r = measure(fidelity, args.blocks, args.steps, args.seed)
        print(
            f"{fidelity:<9} {r['env_step_ms']:7.2f} {r['env_steps_per_s']:8.1f} {r['env_rtf']:6.1f} "
            f"{r['floor_step_ms']:9.2f} {r['floor_rtf']:9.1f} {r['ratio']:9.2f}"
            f"   (target RTF >= {targets[fidelity]:.0f}x, env/floor <= 1.3; {r['substeps']} substeps/step)"
        )


if __name__ == "__main__":
    main()
