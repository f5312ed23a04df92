"""Replay the paper's experiment through the entrapment detectors.

Builds a 100 Hz trace like the paper's (flat driving at 0.25 m/s for 600
steps, then strictly high-centered, then freed), streams it through the literal
rule, the authors' clamped rule, the authors' node and the HMM detector,
prints each one's detection, SOS and release steps, and writes the paper-style
figure. The same as ``rover-rescue detect replay --source synthetic``.

    python examples/detector_replay.py --out out/replay --seed 0
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from detector import paper_like_trace
from rescue_env.data.replay import run_replay, write_figure


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/replay", help="output folder")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    # Any mapping with the log schema works here, e.g. rescue_env.data.logs.load_log("run.npz").
    trace = paper_like_trace(np.random.default_rng(args.seed))
    result = run_replay(trace)
    print(result.table())
    figure = write_figure(
        result, Path(args.out) / "detector_replay.png", title=f"Paper replay, seed {args.seed}"
    )
    print(f"figure: {figure}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
