"""A whole team on ``RoverRescue/Mission-v0``: ``rover-rescue evaluate --task mission``.

The team is the scripted one (``scripted``) or a multi-agent policy trained with
``rover-rescue train --engine rllib`` (its run folder; needs Ray RLlib). Each
hazard scenario runs ``episodes`` seeds from ``seed``; every figure follows the
definitions of :mod:`agents.scripted.episode` (success: the mission ended in
phase ``done``; ``freed``: the victim was freed at all; time to free from the
entrapment onset; false SOS).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

import rescue_env
from agents.scripted.episode import run_episode, summarize

SCENARIOS = ("high_centered", "jiggling")


def team_factory(policy: str) -> Callable[[object], object]:
    """``env -> team`` for a ``--policy`` value: ``scripted`` or an RLlib run folder."""
    if policy == "scripted":
        from agents.scripted.behaviours.team import ScriptedTeam

        return ScriptedTeam.for_env
    path = Path(policy)
    if not path.is_dir():
        raise ValueError(f"--policy {policy!r}: the mission task takes 'scripted' or an RLlib run folder")
    from agents.training.rllib import RllibTeam

    try:
        team = RllibTeam(path)
    except ModuleNotFoundError as error:
        if error.name != "ray" and not str(error.name).startswith("ray."):
            raise
        raise ImportError(
            f"--policy {policy}: an RLlib run needs Ray RLlib to act "
            '(pip install -e ".[rllib]" in a venv of its own; see the README)'
        ) from error
    return lambda env: team


def evaluate_mission(
    policy: str,
    episodes: int,
    seed: int,
    scenarios: Sequence[str] = SCENARIOS,
    fidelity: str = "default",
    mission_overrides: dict[str, Any] | None = None,
) -> dict:
    """Figures per scenario and per episode (``per_episode``) of ``policy``'s team.

    ``mission_overrides``: further ``MissionConfig`` fields for every episode (e.g. a ``world``).
    """
    make_team = team_factory(policy)
    overrides = dict(mission_overrides or {})
    if "scenario" in overrides or "fidelity" in overrides:
        raise ValueError("evaluate_mission: give scenarios and fidelity as arguments, not as overrides")
    rows = []
    for scenario in scenarios:
        env = rescue_env.parallel_env(scenario=scenario, fidelity=fidelity, **overrides)
        try:
            team = make_team(env)
            for k in range(episodes):
                summary = summarize(run_episode(env, team, seed + k, record_truth=False))
                rows.append({**summary, "scenario": scenario, "seed": seed + k})
        finally:
            env.close()
    per_scenario = {}
    for scenario in scenarios:
        mine = [r for r in rows if r["scenario"] == scenario]
        freed = [r["time_to_free_s"] for r in mine if r["time_to_free_s"] is not None]
        per_scenario[scenario] = {
            "success_rate": sum(r["success"] for r in mine) / len(mine),
            "freed_rate": len(freed) / len(mine),
            "median_time_to_free_s": float(np.median(freed)) if freed else None,
            "false_sos": sum(r["false_sos"] for r in mine),
            "failed_seeds": [r["seed"] for r in mine if not r["success"]],
        }
    return {
        "task": "mission",
        "policy": policy,
        "episodes": episodes,
        "seed": seed,
        "fidelity": fidelity,
        "mission_overrides": {k: repr(v) for k, v in overrides.items()},
        "scenarios": per_scenario,
        "per_episode": [{k: v for k, v in r.items() if k != "events"} for r in rows],
    }


def format_mission_report(report: dict) -> str:
    """The report as the command prints it without ``--json``."""
    lines = [
        f"team {report['policy']} on Mission-v0, {report['episodes']} seeds from {report['seed']} "
        f"(fidelity {report['fidelity']}):",
        f"  {'scenario':14s} {'success':>8s} {'freed':>6s} {'median free':>12s} {'false SOS':>10s}",
    ]
    for scenario, f in report["scenarios"].items():
        median = "n/a" if f["median_time_to_free_s"] is None else f"{f['median_time_to_free_s']:.1f} s"
        lines.append(
            f"  {scenario:14s} {f['success_rate']:8.2f} {f['freed_rate']:6.2f} {median:>12s} "
            f"{f['false_sos']:10d}"
        )
    return "\n".join(lines)
