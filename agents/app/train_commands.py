"""``rover-rescue train`` and ``rover-rescue evaluate``: arguments to a run, the run, what is printed.

The work itself lives in :mod:`agents.training` (:func:`agents.training.train.train`,
:func:`agents.training.goal_evaluation.evaluate_goal`,
:func:`agents.training.evaluation.evaluate`). :mod:`agents.app.cli` imports this
module only when one of the two commands runs.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys

from agents.app.train_options import HYPERPARAMETER_OPTIONS
from agents.training import evaluation, goal_evaluation
from agents.training.config import TrainConfig


def train_config_from_args(args: argparse.Namespace) -> TrainConfig:
    """The :class:`TrainConfig` of ``rover-rescue train``'s arguments (options not given keep the
    config's defaults)."""
    given = {name: getattr(args, name, None) for name in HYPERPARAMETER_OPTIONS}
    return TrainConfig(
        task=getattr(args, "task", None),
        algo=args.algo,
        her=getattr(args, "her", False),
        timesteps=args.timesteps if args.timesteps is not None else TrainConfig.timesteps,
        n_envs=args.n_envs if args.n_envs is not None else TrainConfig.n_envs,
        seed=args.seed,
        out=args.out,
        eval_freq=args.eval_freq,
        eval_episodes=args.eval_episodes,
        bc_episodes=getattr(args, "bc_episodes", 0),
        bc_noise=getattr(args, "bc_noise", TrainConfig.bc_noise),
        **{name: value for name, value in given.items() if value is not None},
    )


def cli_train(args: argparse.Namespace) -> int:
    """Train with the command's settings; prints one line, one more after a warm start and one
    for the final evaluation; exit code 0."""
    if getattr(args, "engine", "sb3") == "rllib":
        from agents.app.rllib_commands import cli_train_rllib

        return cli_train_rllib(args)
    if getattr(args, "address", None) is not None:
        raise ValueError("--address is an option of --engine rllib")
    # Here, not at the top: it loads Stable-Baselines3, which `evaluate --policy scripted` does without.
    from agents.training import resume
    from agents.training import train as training

    state = None
    if getattr(args, "resume", None) is not None:
        _refuse_settings_with_resume(args)
        state = resume.load_resume_state(args.resume)
        config = resume.resumed_config(args.resume, state, args.timesteps, args.max_wall_minutes)
    else:
        config = train_config_from_args(args)
    summary = training.train(config) if state is None else training.train(config, resume_state=state)
    if summary.get("interrupted") is not None:
        signum = int(getattr(signal, summary["interrupted"]))
        print(
            f"interrupted by {summary['interrupted']} at {summary['timesteps']} steps; the state is in "
            f"{config.out}/resume: continue with rover-rescue train --resume {config.out} --timesteps N"
        )
        return 128 + signum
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
    final = summary.get("final_evaluation")
    if final is not None:
        print(
            f"final model on {final['episodes']} held-out seeds: success {final['success_rate']:.2f}, "
            f"collisions {final['collision_rate']:.2f}, mean time to dock "
            f"{_seconds(final['mean_time_to_dock_s'])}"
        )
    return 0


#: What ``--resume`` may change: the total steps and the time budget; the rest is the run's own.
RESUME_OPTIONS = ("resume", "timesteps", "max_wall_minutes", "engine", "func", "command", "debug")


def _refuse_settings_with_resume(args: argparse.Namespace) -> None:
    from agents.app.cli import build_parser

    defaults = vars(build_parser().parse_args(["train"]))
    changed = [
        "--" + name.replace("_", "-")
        for name, value in vars(args).items()
        if name in defaults and name not in RESUME_OPTIONS and value != defaults[name]
    ]
    if changed:
        raise ValueError(
            f"{', '.join(changed)}: --resume continues the run with its own settings "
            "(only --timesteps and --max-wall-minutes apply)"
        )


def _seconds(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.2f} s"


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


def format_goal_report(report: dict) -> str:
    """An :func:`agents.training.goal_evaluation.evaluate_goal` report as a table, one row per policy."""
    lines = [
        f"{report['env_id']} on {report['episodes']} seeds from {report['seed']} "
        f"(fidelity {report['fidelity']}, fresh starts):",
        f"  {'policy':24s} {'success':>8s} {'collisions':>11s} {'mean dock':>10s} {'p95 dock':>9s}",
    ]
    for name, figures in report["policies"].items():
        lines.append(
            f"  {name[-24:]:24s} {figures['success_rate']:8.2f} {figures['collision_rate']:11.2f} "
            f"{_short_seconds(figures['mean_time_to_dock_s']):>10s} "
            f"{_short_seconds(figures['p95_time_to_dock_s']):>9s}"
        )
    return "\n".join(lines)


def _short_seconds(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.1f} s"


def cli_evaluate(args: argparse.Namespace) -> int:
    """Evaluate with the command's settings; prints the report (``--json``: one JSON line); exit code
    0. Options the task does not take raise ``ValueError`` (the CLI's one error line, status 2)."""
    task = getattr(args, "task", "goal")
    policies = [p for p in str(args.policy).split(",") if p]
    workers = getattr(args, "workers", 1)
    settings = getattr(args, "settings", [])
    if settings and task != "mission":
        raise ValueError(f"--set applies to --task mission; the {task} task fixes its own mission")
    if task == "mission":
        from agents.app.settings import mission_settings
        from agents.training import mission_evaluation

        fidelity = getattr(args, "fidelity", None) or "default"
        overrides = mission_settings(settings, fidelity=fidelity)
        overrides.pop("fidelity")
        report = mission_evaluation.evaluate_mission(
            policy=args.policy,
            episodes=args.episodes,
            seed=args.seed,
            fidelity=fidelity,
            mission_overrides=overrides,
        )
        text = mission_evaluation.format_mission_report
    elif task == "goal":
        report = goal_evaluation.evaluate_goal(
            policies=policies,
            episodes=args.episodes,
            seed=args.seed,
            workers=workers,
            fidelity=getattr(args, "fidelity", None) or "fast",
        )
        text = format_goal_report
    else:
        if getattr(args, "fidelity", None) is not None or len(policies) != 1:
            raise ValueError("evaluate --task approach takes one --policy and no --fidelity")
        report = evaluation.evaluate(
            policy=args.policy, episodes=args.episodes, seed=args.seed, workers=workers
        )
        text = format_report
    if args.json:
        sys.stdout.write(json.dumps({k: v for k, v in report.items() if k != "per_episode"}) + "\n")
    else:
        print(text(report))
    return 0


__all__ = [
    "HYPERPARAMETER_OPTIONS",
    "cli_evaluate",
    "cli_train",
    "format_goal_report",
    "format_report",
    "train_config_from_args",
]
