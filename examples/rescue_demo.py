"""Run the scripted rescue team on the mission environment and print what happens.

The PettingZoo loop written out: build ``RoverRescue/Mission-v0``, hand the
scripted team the episode's prior map after each reset, map observations to
actions until every agent is done, and print each mission event as it
happens. ``rover-rescue demo`` does the same with a video, figures and a
summary file.

    python examples/rescue_demo.py --scenario jiggling --seed 3
"""

from __future__ import annotations

import argparse

import rescue_env
from agents.scripted import ScriptedTeam

#: Events worth a line; collisions and repeated SOS messages are left out.
SHOWN = ("entrapped", "sos_sent", "sos_received", "latched", "towing", "freed", "released", "resumed", "done")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", choices=["high_centered", "jiggling"], default="high_centered")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--max-cycles", type=int, default=None, help="cap on control steps")
    parser.add_argument("--fidelity", choices=["default", "fast"], default="default")
    args = parser.parse_args(argv)

    config = {"scenario": args.scenario, "fidelity": args.fidelity}
    if args.max_cycles is not None:
        config["max_cycles"] = args.max_cycles
    env = rescue_env.parallel_env(**config)
    team = ScriptedTeam.for_env(env)

    observations, infos = env.reset(seed=args.seed)
    team.reset(env.known_map())  # the terrain heights and blocking obstacles, as from orbit
    x, y = env.layout.hazard.position_m
    print(f"{args.scenario}, seed {args.seed}: victim {env.layout.victim}, hazard at ({x:.2f}, {y:.2f}) m")
    while env.agents:
        actions = team.act(observations)
        previous = infos
        observations, rewards, terminations, truncations, infos = env.step(actions)
        for agent, info in infos.items():
            for event in info["events"]:
                # An unanswered SOS is re-sent every few seconds; show the first one.
                resent = event == "sos_sent" and previous[agent]["role"] == "victim"
                if event in SHOWN and not resent:
                    print(f"t = {info['t_s']:6.1f} s  {agent:<8} {info['role']:<9} {event}")
    last = next(iter(infos.values()))
    outcome = "success" if last["failure_reason"] is None and last["phase"] == "done" else "no success"
    print(f"{outcome} at t = {last['t_s']:.1f} s: {last['failure_reason'] or last['phase']}")
    env.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
