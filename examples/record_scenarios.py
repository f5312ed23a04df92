"""Record the paper's four scenarios from physics and print what happened in each.

Drives one rover through ``flat``, ``rocky``, ``high_centered`` and
``jiggling`` with their scripted commands, logs its sensors at 100 Hz and
labels every sample with the paper's formal entrapment criterion on ground
truth. The same as ``rover-rescue record --scenario NAME`` for each scenario.

    python examples/record_scenarios.py --seed 0 [--duration S] [--out DIR]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from rescue_env.data.recording import format_summary, log_summary, record
from rescue_env.data.scenarios import SCENARIO_NAMES


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--duration", type=float, default=None, help="seconds each (default: each scenario's)"
    )
    parser.add_argument("--out", default=None, help="also save each log as DIR/<scenario>.npz")
    args = parser.parse_args(argv)

    for name in SCENARIO_NAMES:
        log = record(name, args.seed, args.duration)
        print(format_summary(name, log_summary(log)))
        if args.out:
            log.save_npz(Path(args.out) / f"{name}.npz")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
