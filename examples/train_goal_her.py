"""Train the docking approach with plain Stable-Baselines3: SAC + HER on RoverRescue/ApproachGoal-v0.

No project code in the learning loop: the goal task is a standard goal-conditioned
Gymnasium env (a Dict observation with ``achieved_goal`` / ``desired_goal`` and a
vectorised ``compute_reward``), so SB3's ``HerReplayBuffer`` relabels it unchanged.
The script then saves the model, loads it back as a mission rescuer
(:class:`agents.learned.LearnedRescuer`) and runs one held-out docking episode.

Run::

    python examples/train_goal_her.py --timesteps 30000   # about 30 min on 2 cores: docks reliably

``rover-rescue train --algo sac --her`` is the same with evaluation, checkpoints and a
learning curve (the shipped policy's command is in ``agents/policies/approach_goal_sac.json``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import gymnasium
from stable_baselines3 import SAC, HerReplayBuffer

import rescue_env  # noqa: F401  (registers the RoverRescue ids)
from agents.learned import LearnedRescuer
from agents.training.goal_evaluation import run_goal_episode
from rescue_env.envs.approach_goal import ApproachGoalConfig


def train_her(timesteps: int, out: Path, quick: bool = False, seed: int = 0) -> Path:
    """SAC + HER from reward alone; returns the saved model's path."""
    config = ApproachGoalConfig.quick() if quick else ApproachGoalConfig(near_start_probability=0.25)
    env = gymnasium.make("RoverRescue/ApproachGoal-v0", config=config)
    model = SAC(
        "MultiInputPolicy",
        env,
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs={"n_sampled_goal": 4, "goal_selection_strategy": "future"},
        learning_rate=1e-3,
        gamma=0.95,
        tau=0.05,
        batch_size=32 if quick else 256,
        # HER samples finished episodes only: random steps until the first one has ended.
        learning_starts=max(min(1000, timesteps // 2), config.max_steps + 1),
        policy_kwargs={"net_arch": [16] if quick else [256, 256]},
        seed=seed,
        device="cpu",
    )
    model.learn(timesteps)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "goal_sac.zip"
    model.save(str(path))
    env.close()
    return path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timesteps", type=int, default=30_000)
    parser.add_argument("--out", type=Path, default=Path("out/example_goal_her"))
    parser.add_argument("--quick", action="store_true", help="one flat site and a tiny network (a smoke run)")
    args = parser.parse_args(argv)
    path = train_her(args.timesteps, args.out, args.quick)
    rescuer = LearnedRescuer.load(path)
    config = ApproachGoalConfig.quick() if args.quick else ApproachGoalConfig()
    env = rescue_env.envs.approach_goal.ApproachGoalEnv(config=config)
    try:
        episode = run_goal_episode(env, rescuer, seed=1000)
    finally:
        env.close()
    print(
        "goal episode:",
        json.dumps({"seed": episode.seed, "success": episode.success, "steps": episode.steps}),
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
