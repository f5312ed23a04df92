"""Train a PPO approach policy on RoverRescue/Approach-v0, then let it drive a rescuer in Mission-v0.

The same as ``rover-rescue train`` with a small budget, plus what to do with the result:

1. train PPO in two ``SubprocVecEnv`` workers (this script needs its main guard:
   the workers start with forkserver);
2. load the best model with its VecNormalize statistics as a
   :class:`agents.learned.LearnedRescuer` (observation -> action);
3. run one Approach-v0 episode with it;
4. plug it into the full multi-agent mission: whichever rover becomes the
   rescuer is driven by the learned policy, every other rover by the scripted team.

Run::

    python examples/train_approach.py --timesteps 20000 --out out/example_train

A flat policy that docks reliably needs far more steps (the shipped behaviour
clone: ``agents/policies/approach_ppo.json`` records how it was trained); pass
``--policy clone`` (or ``learned``, the shipped SAC + HER goal policy, see
``examples/train_goal_her.py``) to skip training and use a shipped policy.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict, fields

import numpy as np

from agents.learned import LearnedRescuer
from agents.training.config import TrainConfig
from agents.training.evaluation import run_episode
from agents.training.train import train
from rescue_env.envs.approach import ApproachConfig


def mission_with_learned_rescuer(rescuer: LearnedRescuer, seed: int, max_cycles: int, **config) -> dict:
    """Run Mission-v0 with the learned policy as the scripted team's rescuer; returns what happened.

    The learned policy gets the rescuer's observation (the layout it was trained on) and drives
    whichever rover answers the SOS; the team's own behaviours drive everything else.
    """
    import rescue_env
    from agents.scripted.behaviours.team import ScriptedTeam
    from rescue_env.envs.approach import approach_mission_config

    mission = approach_mission_config(max_cycles=max_cycles, **config)
    env = rescue_env.parallel_env(config=mission)
    team = ScriptedTeam.for_env(env, rescuer_factory=lambda agent: rescuer)
    obs, infos = env.reset(seed=seed)
    team.reset(env.known_map())
    events: list[tuple[float, str, str]] = []
    while env.agents:
        obs, rewards, terms, truncs, infos = env.step(team.act(obs))
        for agent, info in infos.items():
            events += [(info["t_s"], agent, e) for e in info["events"] if e != "collision"]
    env.close()
    return {"events": events, "failure_reason": next(iter(infos.values()))["failure_reason"]}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timesteps", type=int, default=20_000)
    parser.add_argument("--n-envs", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default="out/example_train")
    parser.add_argument(
        "--policy", default=None, help="skip training and use this policy ('learned' or a path)"
    )
    parser.add_argument("--mission-cycles", type=int, default=900, help="control steps of the mission run")
    parser.add_argument(
        "--quick", action="store_true", help="smoke run: flat ground, the ridge only, short episodes"
    )
    args = parser.parse_args(argv)
    approach = ApproachConfig.quick(max_steps=40) if args.quick else ApproachConfig()
    overrides = {f.name: getattr(approach, f.name) for f in fields(approach) if f.init}
    overrides.pop("near_start_probability")

    if args.policy is None:
        config = TrainConfig(
            task="approach",
            timesteps=args.timesteps,
            n_envs=args.n_envs,
            seed=args.seed,
            out=args.out,
            eval_freq=args.timesteps,
            eval_episodes=1 if args.quick else 3,
            checkpoint_freq=0,
            max_steps=approach.max_steps,
            env_overrides=overrides,
            n_steps=min(512, max(args.timesteps // args.n_envs, 8)),
            batch_size=min(128, max(args.timesteps // args.n_envs, 8) * args.n_envs),
        )
        summary = train(config)
        print(f"trained {summary['timesteps']} steps in {summary['wall_time_s']} s; outputs in {args.out}")
        policy = args.out
    else:
        policy = args.policy
    rescuer = LearnedRescuer.load(policy)

    import gymnasium

    env = gymnasium.make("RoverRescue/Approach-v0", config=approach)
    result = run_episode(env, rescuer, seed=1000)
    env.close()
    print("approach episode:", json.dumps(asdict(result)))

    mission = mission_with_learned_rescuer(
        rescuer, seed=args.seed, max_cycles=args.mission_cycles, **({"terrain": "flat"} if args.quick else {})
    )
    for t, agent, event in mission["events"]:
        print(f"  t={t:6.1f} s  {agent}: {event}")
    print("mission failure_reason:", mission["failure_reason"])
    return 0 if np.isfinite(result.episode_return) else 1


if __name__ == "__main__":
    raise SystemExit(main())
