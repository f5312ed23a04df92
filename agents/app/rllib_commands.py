"""``rover-rescue train --engine rllib``: the train command's options for :mod:`agents.training.rllib`.

RLlib is optional (its own venv, the ``rllib`` extra); without it the command
raises ``ImportError`` with the install line, which :func:`agents.app.cli.main`
prints as one error line with exit status 2, as for every other user error.
"""

from __future__ import annotations

import argparse

from agents.app.train_options import HYPERPARAMETER_OPTIONS

#: What RLlib's PPO also takes from the train command (as learning rate, discount, train batch).
SHARED_HYPERPARAMETERS = ("learning_rate", "gamma", "batch_size")
#: Train options that only the Stable-Baselines3 engine reads (their parser defaults are None or False).
SB3_ONLY_OPTIONS = (
    "task",
    "n_envs",
    "her",
    *(name for name in HYPERPARAMETER_OPTIONS if name not in SHARED_HYPERPARAMETERS),
)


def rllib_config_from_args(args: argparse.Namespace):
    """The :class:`~agents.training.rllib.RllibTrainConfig` of the train command's arguments."""
    from agents.training.rllib import RllibTrainConfig

    sb3_only = [name for name in SB3_ONLY_OPTIONS if getattr(args, name, None) not in (None, False)]
    if args.algo != "ppo":
        sb3_only.insert(0, "algo")
    if getattr(args, "bc_episodes", 0):
        sb3_only.append("bc_episodes")
    if sb3_only:
        names = ", ".join("--" + name.replace("_", "-") for name in sb3_only)
        raise ValueError(f"{names}: not an option of --engine rllib (multi-agent PPO on the mission)")
    overrides = {
        "learning_rate": args.learning_rate,
        "gamma": args.gamma,
        "train_batch_size": args.batch_size,
    }
    return RllibTrainConfig(
        timesteps=args.timesteps if args.timesteps is not None else RllibTrainConfig.timesteps,
        env_runners=args.env_runners,
        seed=args.seed,
        out=args.resume or args.out,
        address=args.address,
        **{name: value for name, value in overrides.items() if value is not None},
    )


def cli_train_rllib(args: argparse.Namespace) -> int:
    """Train (or resume) a multi-agent PPO run; one line per iteration and a last one; exit code 0."""
    try:
        import ray  # noqa: F401
    except ImportError:
        raise ImportError(
            '--engine rllib needs Ray RLlib: pip install -e ".[rllib]" in a venv of its own '
            "(RLlib pins gymnasium; see the README)"
        ) from None
    from agents.training import rllib

    config = rllib_config_from_args(args)

    def report(line: dict) -> None:
        print(
            f"iteration {line['iteration']}: {line['env_steps']} env steps, "
            f"{line['env_steps_per_s']} steps/s, mean return {line['episode_return_mean']}",
            flush=True,
        )

    summary = rllib.train(config, resume=args.resume is not None, on_iteration=report)
    print(
        f"trained multi-agent PPO to {summary['env_steps']} env steps in {summary['wall_time_s']:.0f} s "
        f"({summary['env_steps_per_s']} steps/s while training); outputs in {config.out}"
    )
    return 0
