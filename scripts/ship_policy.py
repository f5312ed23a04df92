"""Ship a trained goal policy as ``agents/policies/NAME.zip`` and ``NAME.json``.

    python scripts/ship_policy.py RUN_DIR --evaluation EVAL.json [--model PATH] [--at-steps N] [--name NAME]

``RUN_DIR`` is a ``rover-rescue train`` output folder. The model (its
``best_model.zip`` by default, or ``--model``: a copy of ``best_model.zip`` taken
while the run went on, when a later evaluation replaced it; ``--at-steps`` names
the periodic evaluation it was chosen at) is saved again with fresh optimiser states: the
Adam moments double the file and only matter to a run that resumes training,
which starts from a checkpoint of its own run. ``NAME.json`` is the run's
``training.json`` plus ``shipped_model`` (the file and the periodic
evaluation it was chosen at, with its wall time) and ``evaluation``: the policy's figures from
``EVAL.json``, the ``--json`` output of
``rover-rescue evaluate --task goal --policy RUN_DIR/best_model.zip ...`` or of
``benchmarks/bench_training.py``. Both files are written to a temporary name and
renamed into place.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from rescue_env.data.atomic import atomic_path, write_json_atomic

REPO = Path(__file__).resolve().parents[1]


def _policy_figures(report: dict, model: Path) -> dict:
    """The figures of ``model`` in an evaluation report (``evaluate --json`` or bench_training)."""
    report = report.get("docking", report)
    policies, paths = report.get("policies", {}), report.get("paths", {})
    for spec, path in paths.items():
        if path is not None and Path(path).resolve() == model.resolve():
            figures = dict(policies[spec])
            break
    else:
        held = sorted(str(p) for p in paths.values())
        raise ValueError(f"the evaluation report does not hold {model} (it has {held})")
    for key in ("episodes", "seed", "fidelity", "env_id"):
        figures.setdefault(key, report.get(key))
    return figures


def _evaluation_at(run_dir: Path, steps: int) -> dict:
    """The run's periodic evaluation at ``steps`` (from ``eval/evaluations.npz``)."""
    import numpy as np

    data = np.load(run_dir / "eval" / "evaluations.npz")
    hits = np.flatnonzero(data["timesteps"] == steps)
    if not hits.size:
        raise ValueError(
            f"{run_dir} has no periodic evaluation at {steps} steps (it has {list(data['timesteps'])})"
        )
    k = int(hits[0])
    return {
        "timesteps": steps,
        "success_rate": float(data["successes"][k].mean()),
        "collision_rate": float(data["collisions"][k].mean()),
        "mean_return": float(data["results"][k].mean()),
        "wall_time_s": round(float(data["wall_time_s"][k]), 1),
    }


def ship(run_dir: Path, evaluation: Path, model: str, name: str, at_steps: int | None) -> tuple[Path, Path]:
    from agents.learned import POLICY_DIR, load_model

    model_path = Path(model) if Path(model).is_absolute() else run_dir / model
    summary_path = run_dir / "training.json"
    for path in (model_path, summary_path, evaluation):
        if not path.is_file():
            raise FileNotFoundError(f"{path} does not exist")
    summary = json.loads(summary_path.read_text())
    figures = _policy_figures(json.loads(evaluation.read_text()), model_path)
    model = load_model(model_path)
    for part in ("actor", "critic"):
        optimizer = getattr(getattr(model, part, None), "optimizer", None)
        if optimizer is not None:
            optimizer.state.clear()
    if getattr(model, "ent_coef_optimizer", None) is not None:
        model.ent_coef_optimizer.state.clear()
    chosen = _evaluation_at(run_dir, at_steps) if at_steps is not None else summary.get("best_evaluation")
    summary["shipped_model"] = {"file": model_path.name, "chosen_at": chosen}
    summary["evaluation"] = figures
    zip_out, json_out = POLICY_DIR / f"{name}.zip", POLICY_DIR / f"{name}.json"
    # SB3 appends ".zip" to a name without it, so the temporary name keeps the suffix.
    with atomic_path(zip_out) as tmp:
        model.save(str(tmp), exclude=["replay_buffer"])
    write_json_atomic(json_out, summary)
    return zip_out, json_out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--evaluation", type=Path, required=True)
    parser.add_argument("--model", default="best_model.zip", help="a file of RUN_DIR or an absolute path")
    parser.add_argument("--at-steps", type=int, default=None, help="the periodic evaluation it was chosen at")
    parser.add_argument("--name", default="approach_goal_sac")
    args = parser.parse_args(argv)
    sys.path.insert(0, str(REPO))
    try:
        paths = ship(args.run_dir, args.evaluation, args.model, args.name, args.at_steps)
    except (FileNotFoundError, ValueError, KeyError) as exc:
        print(f"ship_policy: {exc}", file=sys.stderr)
        return 2
    for path in paths:
        print(f"wrote {path} ({path.stat().st_size} bytes)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
