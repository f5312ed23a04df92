"""Mission env speed: env steps/s and real-time factor beside the raw physics floor of the same scene.

For each fidelity preset the env runs random actions on rocky terrain (no
hazard, so nothing ends the episode). The floor is the same world, same
bodies and same number of substeps per control step, driven by plain
``stepSimulation`` calls plus the rovers' motor commands: what any loop over
this scene must pay. Three loops run in alternating blocks in the same
process, so machine load hits them alike:

* ``env``: the environment as shipped (sensors, detector and alarm run over
  each control step's ticks as one window);
* ``env/ticks``: the same env object with its sensors, detector and alarm
  called once per sensor tick (``measure`` / ``update``, the per-tick path
  the windows replace; same readings, so the world does not notice);
* ``floor``: stepSimulation and motor commands only.

Figures are per control step: the median over blocks and, in brackets, the
minimum (the least disturbed block). ``physics`` is the time spent in
stepSimulation inside the env's own step, ``overhead`` is env minus that, and
``ovh/floor`` is the overhead relative to the floor (the issue's target is
env/floor <= 1.3, i.e. ovh/floor <= 0.3 once the motor commands, part of
the floor, are counted). ``--breakdown`` adds the env's overhead per
component, ``--profile N`` the top N functions of a cProfile run.

Targets (issue 4): default fidelity >= 10x real time, env step <= 1.3x the
floor, fast preset >= 40x real time.

    .venv/bin/python benchmarks/bench_env.py [--blocks 7] [--steps 40] [--clock cpu]
        [--breakdown] [--profile 25]

On a loaded machine ``--clock cpu`` times the blocks in this process's CPU
time, which leaves out the time spent waiting for a core (the ratios to the
floor are then comparable across loads; the env's five to ten clock reads per
step add a few microseconds to it).

A speed-up of the env must leave every trajectory bit-identical (a trained
policy and the mission benchmark's figures depend on them).
``--trajectories OUT.jsonl`` writes per-step digests of fixed rollouts
(both fidelities; rocky, high_centered, jiggling; scripted team, random and
forward-biased random actions; about 5 minutes): run it on the tree before
and after a change and ``diff`` the two files.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import statistics
import time
from collections import defaultdict
from collections.abc import Callable

import numpy as np

import rescue_env
from rescue_env.envs import mission_env

TARGET_RTF = {"default": 10.0, "fast": 40.0}
#: ``--clock``: wall time, or the process's CPU time (robust to other load; the RTF is then CPU-bound).
CLOCKS = {"wall": time.perf_counter, "cpu": time.process_time}


class _Clock:
    """Accumulates the time spent inside wrapped callables, by ``clock`` (wall clock by default)."""

    def __init__(self, clock: Callable[[], float] = time.perf_counter) -> None:
        self.seconds: defaultdict[str, float] = defaultdict(float)
        self.clock = clock

    def wrap(self, owner: object, attribute: str, label: str) -> None:
        inner = getattr(owner, attribute)
        seconds, clock = self.seconds, self.clock

        def timed(*args, **kwargs):
            start = clock()
            try:
                return inner(*args, **kwargs)
            finally:
                seconds[label] += clock() - start

        setattr(owner, attribute, timed)


def _make_env(fidelity: str, seed: int):
    env = rescue_env.parallel_env(scenario="rocky", fidelity=fidelity, max_cycles=10**6)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)

    def actions() -> dict[str, np.ndarray]:
        return {a: rng.uniform(-1, 1, 3).astype(np.float32) for a in env.possible_agents}

    for _ in range(10):  # warm up caches and contacts
        env.step(actions())
    return env, actions


def measure(
    fidelity: str, blocks: int, steps: int, seed: int, now: Callable[[], float] = time.perf_counter
) -> dict[str, object]:
    env, actions = _make_env(fidelity, seed)
    sim = env.sim
    step_simulation = sim.step_simulation
    substeps = env.substeps_per_control
    clock = _Clock(now)
    clock.wrap(sim, "step", "physics")  # the env's own substeps (one call per sensor tick)

    def run_env(per_tick: bool) -> Callable[[list], None]:
        def run(acts: list) -> None:
            env.use_tick_by_tick(per_tick)
            for a in acts:
                env.step(a)

        return run

    def run_floor(acts: list) -> None:
        for a in acts:
            for i, rover in enumerate(env.rovers):
                cmd = a[env.possible_agents[i]]
                rover.command(float(cmd[0]), float(cmd[1]))
            for _ in range(substeps):
                step_simulation()

    loops = {"env": run_env(False), "env/ticks": run_env(True), "floor": run_floor}
    times: dict[str, list[float]] = {name: [] for name in loops}
    physics: dict[str, list[float]] = {name: [] for name in loops}
    for _ in range(blocks):
        for name, loop in loops.items():
            acts = [actions() for _ in range(steps)]
            clock.seconds.clear()
            start = now()
            loop(acts)
            times[name].append((now() - start) / steps)
            physics[name].append(clock.seconds["physics"] / steps)
    env.use_tick_by_tick(False)
    env.close()
    return {"times": times, "physics": physics, "substeps": substeps, "control_dt": env.control_period_s}


def breakdown(fidelity: str, steps: int, seed: int) -> dict[str, float]:
    """ms per control step spent in each part of the env's step (instrumented run).

    CPU time of this process, not wall clock: on a loaded machine the wall clock
    also counts the time the process waits for a core, in whichever part it was
    preempted. Each timed call adds about 1 us of clock reads.
    """
    env, actions = _make_env(fidelity, seed)
    clock = _Clock(time.process_time)
    world = env.world
    encoders, reference, truth = world.sensors
    parts = [
        (env.sim, "step", "physics (stepSimulation)"),
        (world, "read_values", "state reads at each tick (PyBullet)"),
        (encoders, "measure_window", "encoders window"),
        (reference, "measure_window", "reference sensor window"),
        (env.onboard.detector, "update_window", "detector window"),
        (env.onboard.alarm, "update_window", "alarm window"),
        (truth, "measure", "ground truth"),
        (env.mission, "step", "mission"),
        (env.observation_builder, "build", "observation rows"),
        (env.height_patch, "sample_many", "height patch"),
        (env.truth_criterion, "holds", "entrapment criterion (truth)"),
    ]
    parts += [(rover, "command", "motor commands") for rover in env.rovers]
    # Module-level functions the step calls by module attribute: wrapped for this run only.
    functions = [(mission_env, "moving_freely", "freed test")]
    saved = [(owner, attribute, getattr(owner, attribute)) for owner, attribute, _ in functions]
    for owner, attribute, label in parts + functions:
        clock.wrap(owner, attribute, label)
    acts = [actions() for _ in range(steps)]
    try:
        start = time.process_time()
        for a in acts:
            env.step(a)
        total = (time.process_time() - start) / steps
    finally:
        for owner, attribute, original in saved:
            setattr(owner, attribute, original)
        env.close()
    parts += functions
    out = {label: clock.seconds[label] / steps * 1e3 for _, _, label in parts}
    accounted = sum(out.values())
    out["other (glue, collisions, infos)"] = total * 1e3 - accounted
    out["env step"] = total * 1e3
    return out


def profile(fidelity: str, steps: int, seed: int, top: int) -> None:
    env, actions = _make_env(fidelity, seed)
    acts = [actions() for _ in range(steps)]
    profiler = cProfile.Profile()
    profiler.enable()
    for a in acts:
        env.step(a)
    profiler.disable()
    env.close()
    print(f"\ncProfile, {fidelity}, {steps} steps, by own time:")
    pstats.Stats(profiler).sort_stats("tottime").print_stats(top)


#: The rollouts ``--trajectories`` digests: (fidelity, scenario, policy, control steps).
TRAJECTORY_CASES = [
    (fidelity, scenario, policy, {"scripted": 900, "random": 300, "forward": 400}[policy])
    for fidelity in ("default", "fast")
    for scenario in ("rocky", "high_centered", "jiggling")
    for policy in ("scripted", "random", "forward")
]


def _trajectory_policy(env, policy: str, seed: int) -> Callable[[dict], dict]:
    """The actions of a ``--trajectories`` policy, from the observations."""
    if policy == "scripted":
        from agents.scripted.behaviours.team import ScriptedTeam

        team = ScriptedTeam.for_env(env)
        team.reset(env.known_map())
        return team.act
    rng = np.random.default_rng(seed + 100)
    if policy == "random":
        return lambda _obs: {a: rng.uniform(-1, 1, 3).astype(np.float32) for a in env.agents}

    def forward(_obs: dict) -> dict:
        draws = {a: (rng.uniform(0.2, 1), rng.uniform(-0.3, 0.3), rng.uniform(-1, 1)) for a in env.agents}
        return {a: np.array(d, np.float32) for a, d in draws.items()}

    return forward


def trajectories(path: str, seed: int) -> None:
    """Write one digest line per control step of fixed rollouts, to compare two code trees.

    Each line digests the actions, observations (bytes), rewards, ends and infos
    (``repr``, exact for floats) and every rover's true base pose and velocity
    from PyBullet. Policies: the scripted team (``ScriptedTeam``; it rescues
    the victim of the hazard scenarios), uniform random actions, and random
    actions biased forward (reaching the hazard, SOS, random tow commands).
    Same lines, same trajectories: ``diff before.jsonl after.jsonl`` shows the
    first step that differs.
    """
    import hashlib
    import json

    with open(path, "w") as out:
        for fidelity, scenario, policy, steps in TRAJECTORY_CASES:
            env = rescue_env.parallel_env(scenario=scenario, fidelity=fidelity)
            obs, infos = env.reset(seed=seed)
            act = _trajectory_policy(env, policy, seed)
            sim = env.sim
            record = [b"".join(obs[a].tobytes() for a in sorted(obs)), repr(infos).encode()]
            for step in range(steps + 1):
                if step:
                    if not env.agents:
                        break
                    actions = act(obs)
                    obs, rewards, terms, truncs, infos = env.step(actions)
                    state = [
                        (sim.get_base_pose(r.body_id), sim.get_base_velocity(r.body_id)) for r in env.rovers
                    ]
                    record = [b"".join(np.asarray(actions[a]).tobytes() for a in sorted(actions))]
                    record += [b"".join(obs[a].tobytes() for a in sorted(obs))]
                    record += [repr(x).encode() for x in (rewards, terms, truncs, infos, state)]
                digest = hashlib.sha256(b"\0".join(record)).hexdigest()[:20]
                out.write(
                    json.dumps({"case": f"{fidelity}/{scenario}/{policy}", "step": step, "digest": digest})
                    + "\n"
                )
            env.close()
            print(f"{fidelity}/{scenario}/{policy}: {step} steps", flush=True)


def _fmt(values: list[float], scale: float = 1e3) -> str:
    return f"{statistics.median(values) * scale:6.2f} ({min(values) * scale:5.2f})"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--blocks", type=int, default=7)
    parser.add_argument("--steps", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--fidelity", choices=("default", "fast", "both"), default="both")
    parser.add_argument(
        "--clock",
        choices=tuple(CLOCKS),
        default="wall",
        help="cpu: this process's CPU time, which leaves out the waits for a core on a loaded machine",
    )
    parser.add_argument("--breakdown", action="store_true", help="time the env's parts")
    parser.add_argument("--profile", type=int, default=0, metavar="N", help="print a cProfile top N")
    parser.add_argument(
        "--trajectories",
        metavar="OUT.jsonl",
        help="instead of timing, write per-step digests of fixed rollouts (diff two trees' files)",
    )
    args = parser.parse_args()
    if args.trajectories:
        trajectories(args.trajectories, args.seed)
        return
    fidelities = ("default", "fast") if args.fidelity == "both" else (args.fidelity,)
    print(f"ms per control step ({args.clock} clock): median over blocks (minimum)")
    header = ("fidelity", "loop", "step ms", "physics ms", "overhead ms", "RTF", "x floor", "ovh/floor")
    print("{:<9} {:<10} {:>14} {:>14} {:>14} {:>6} {:>8} {:>9}".format(*header))
    for fidelity in fidelities:
        r = measure(fidelity, args.blocks, args.steps, args.seed, CLOCKS[args.clock])
        times, physics, dt = r["times"], r["physics"], r["control_dt"]
        floor = statistics.median(times["floor"])
        for name in ("env", "env/ticks", "floor"):
            t, p = times[name], physics[name]
            overhead = [a - b for a, b in zip(t, p, strict=True)] if name != "floor" else None
            median = statistics.median(t)
            print(
                f"{fidelity:<9} {name:<10} {_fmt(t)} {_fmt(p) if overhead else ' ' * 14} "
                f"{_fmt(overhead) if overhead else ' ' * 14} {dt / median:6.1f} {median / floor:8.2f} "
                + (f"{statistics.median(overhead) / floor:9.2f}" if overhead else "")
            )
        print(
            f"{'':<9} target: RTF >= {TARGET_RTF[fidelity]:.0f}x, env <= 1.3 x floor "
            f"({r['substeps']} physics substeps per control step)"
        )
    if args.breakdown:
        for fidelity in fidelities:
            parts = breakdown(fidelity, args.steps * args.blocks, args.seed)
            print(f"\n{fidelity}: CPU ms per control step, instrumented run")
            for label, value in parts.items():
                print(f"  {label:<38} {value:7.3f}")
    if args.profile:
        for fidelity in fidelities:
            profile(fidelity, args.steps * args.blocks, args.seed, args.profile)


if __name__ == "__main__":
    main()
