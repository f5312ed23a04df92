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
    replay.set_defaults(func=_lazy("rescue_env.replay:cli_replay"))

    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    result = args.func(args)
    return int(result or 0)


if __name__ == "__main__":
    sys.exit(main())
