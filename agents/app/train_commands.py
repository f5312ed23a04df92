"""``rover-rescue train`` and ``rover-rescue evaluate``: arguments to a run, the run, what is printed.

The work itself lives in :mod:`agents.training` (:func:`agents.training.train.train`,
:func:`agents.training.evaluation.evaluate`). :mod:`agents.app.cli` imports this
module only when one of the two commands runs.
"""

from __future__ import annotations

import argparse
import json
import sys

from agents.training import evaluation
from agents.training.config import TrainConfig


def cli_train(args: argparse.Namespace) -> int:
    """Train with the command's settings; prints one line (two after a warm start); exit code 0."""
    # Here, not at the top: it loads Stable-Baselines3, which `evaluate --policy scripted` does without.
    from agents.training import train as training

    config = TrainConfig(
        algo=args.algo,
        timesteps=args.timesteps,
        n_envs=args.n_envs,
        seed=args.seed,
        out=args.out,
        eval_freq=args.eval_freq,
        eval_episodes=args.eval_episodes,
        bc_episodes=getattr(args, "bc_episodes", 0),
        bc_noise=getattr(args, "bc_noise", TrainConfig.bc_noise),
    )
    summary = training.train(config)
    best = summary["best_evaluation"] or {}
    print(
        f"trained {summary['algo']} for {summary['timesteps']} steps in {summary['wall_time_s']:.0f} s "
        f"({summary['env_steps_per_s']:.0f} steps/s); best held-out success "
        f"{best.get('success_rate', float('nan')):.2f}; outputs in {config.out}"
    )
    held_out = (summary["bc"] or {}).get("held_out")
    if held_out is not None:
        print(
            f"behaviour cloning from {summary['bc']['kept_episodes']} scripted episodes "
            f"({summary['bc']['samples']} samples): held-out success {held_out['success_rate']:.2f} "
            f"before fine-tuning; {summary['total_wall_time_s']:.0f} s in total"
        )
    return 0


def format_report(report: dict) -> str:
    """An :func:`agents.training.evaluation.evaluate` report as the command prints it without ``--json``."""

    def fmt(value: float | None, unit: str = "") -> str:
        return "n/a" if value is None else f"{value:.2f}{unit}"

    lines = [
        f"policy {report['policy']} on {report['episodes']} seeds from {report['seed']}:",
        f"  success_rate          {report['success_rate']:.2f}",
        f"  mean_time_to_dock_s   {fmt(report['mean_time_to_dock_s'], ' s')}",
        f"  collision_rate        {report['collision_rate']:.2f}",
    ]
    if "scripted_success_rate" in report:
        lines += [
            "scripted rescuer on the same seeds:",
            f"  scripted_success_rate {report['scripted_success_rate']:.2f}",
            f"  mean_time_to_dock_s   {fmt(report['scripted_mean_time_to_dock_s'], ' s')}",
            f"  collision_rate        {report['scripted_collision_rate']:.2f}",
        ]
    return "\n".join(lines)


def cli_evaluate(args: argparse.Namespace) -> int:
    """Evaluate with the command's settings; prints the report (``--json``: one JSON line); exit code 0."""
    report = evaluation.evaluate(
        policy=args.policy, episodes=args.episodes, seed=args.seed, workers=getattr(args, "workers", 1)
    )
    if args.json:
        sys.stdout.write(json.dumps({k: v for k, v in report.items() if k != "per_episode"}) + "\n")
    else:
        print(format_report(report))
    return 0


__all__ = ["cli_evaluate", "cli_train", "format_report"]
