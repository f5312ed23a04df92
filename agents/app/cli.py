"""The ``rover-rescue`` command line.

Each subcommand's arguments are declared here and its work lives in the module
that owns the domain; modules are imported only when their subcommand runs, so
``rover-rescue detect replay`` never loads PyBullet or torch.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Callable, Sequence


def _noise_levels(text: str) -> float | tuple[float, ...]:
    """``--bc-noise``: one level (``0.2``) or comma-separated levels (``0.2,0.3``)."""
    try:
        levels = tuple(float(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be numbers separated by commas, got {text!r}") from None
    return levels[0] if len(levels) == 1 else levels


def _lazy(target: str) -> Callable[[argparse.Namespace], int | None]:
    module_name, func_name = target.split(":")

    def run(args: argparse.Namespace) -> int | None:
        return getattr(importlib.import_module(module_name), func_name)(args)

    return run


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rover-rescue",
        description="Planetary rovers that detect their own entrapment and rescue each other.",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    detect = sub.add_parser("detect", help="entrapment detector tools").add_subparsers(
        dest="detect_command", required=True
    )
    replay = detect.add_parser("replay", help="replay the paper's experiment through the detectors")
    replay.add_argument("--out", default="out/replay", help="output folder (default: out/replay)")
    replay.add_argument("--seed", type=int, default=0)
    replay.add_argument(
        "--source",
        choices=["synthetic", "sim"],
        default=None,
        help="trace source: synthetic noise model or a PyBullet recording (default: sim if available)",
    )
    replay.set_defaults(func=_lazy("rescue_env.data.replay:cli_replay"))

    fit = detect.add_parser("fit", help="record scenarios, fit a model, evaluate it on held-out seeds")
    fit.add_argument("--seeds", type=int, default=4, help="training seeds per scenario")
    fit.add_argument("--eval-seeds", type=int, default=4, help="held-out seeds per scenario")
    fit.add_argument("--duration", type=float, default=None, help="seconds per recording")
    fit.add_argument("--out", default="out/fit", help="output folder")
    fit.add_argument("--json", action="store_true", help="print the result as JSON only")
    fit.set_defaults(func=_lazy("rescue_env.data.fitting:cli_fit"))

    record = sub.add_parser("record", help="drive one rover through a scenario and log its sensors")
    record.add_argument("--scenario", required=True, choices=["flat", "rocky", "high_centered", "jiggling"])
    record.add_argument("--seed", type=int, default=0)
    record.add_argument("--duration", type=float, default=None, help="seconds (default: scenario's)")
    record.add_argument("--out", required=True, help="output .npz file")
    record.add_argument("--csv", default=None, help="also export the log as CSV to this path")
    record.set_defaults(func=_lazy("rescue_env.data.recording:cli_record"))

    demo = sub.add_parser("demo", help="run the scripted rescue end to end and write video, plots, timeline")
    demo.add_argument("--seed", type=int, default=0)
    demo.add_argument("--scenario", choices=["high_centered", "jiggling"], default="high_centered")
    demo.add_argument("--rescuer", default="scripted", help="scripted, learned, or a path to an SB3 policy")
    demo.add_argument("--out", default="out/demo", help="output folder (default: out/demo)")
    demo.add_argument("--no-video", action="store_true", help="skip the video")
    demo.add_argument("--json", action="store_true", help="print summary.json to stdout and nothing else")
    demo.add_argument("--max-cycles", type=int, default=None, help="cap on control steps")
    demo.set_defaults(func=_lazy("agents.app.demo:cli_demo"))

    train = sub.add_parser("train", help="train an approach policy with Stable-Baselines3")
    train.add_argument("--algo", choices=["ppo", "sac"], default="ppo")
    train.add_argument("--timesteps", type=int, default=200_000)
    train.add_argument("--n-envs", type=int, default=2)
    train.add_argument("--seed", type=int, default=0)
    train.add_argument("--out", default="out/train")
    train.add_argument("--eval-freq", type=int, default=10_000, help="timesteps between evaluations")
    train.add_argument("--eval-episodes", type=int, default=10)
    train.add_argument(
        "--bc-episodes",
        type=int,
        default=0,
        help="scripted demonstrations to behaviour-clone before PPO fine-tunes (default: 0, none)",
    )
    train.add_argument(
        "--bc-noise",
        type=_noise_levels,
        default=0.0,
        help="noise std on the demonstrations' executed throttle and steering, or comma-separated "
        "levels for equal blocks of the episodes, e.g. 0.2,0.3 (default: 0)",
    )
    train.set_defaults(func=_lazy("agents.app.train_commands:cli_train"))

    evaluate = sub.add_parser("evaluate", help="evaluate an approach policy against the scripted rescuer")
    evaluate.add_argument("--policy", default="learned", help="learned, scripted, or a path")
    evaluate.add_argument("--episodes", type=int, default=50)
    evaluate.add_argument("--seed", type=int, default=1000)
    evaluate.add_argument("--json", action="store_true")
    evaluate.add_argument("--workers", type=int, default=1, help="processes (seeded episodes: same results)")
    evaluate.set_defaults(func=_lazy("agents.app.train_commands:cli_evaluate"))

    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    result = args.func(args)
    return int(result or 0)


if __name__ == "__main__":
    sys.exit(main())
