"""Rescuer policies side by side on the same seeded ``RoverRescue/ApproachGoal-v0`` starts.

:func:`evaluate_goal` (``rover-rescue evaluate --task goal``) runs each policy
on the episodes of seeds ``seed .. seed + episodes - 1``, every start simulated
afresh (``reset(seed=s, options={"fresh": True})``), so every policy starts
from exactly the same physical state. Two kinds of policy run:

* **goal policies** (a :class:`agents.learned.LearnedRescuer` over a model of the
  goal task) act through the task's ``step()``: one (throttle, steer) per
  ``action_repeat`` mission steps, the claw armed;
* **mission-level rescuers** (the scripted team's rescuer behaviour,
  :class:`agents.training.evaluation.ScriptedRescuer`; a flat learned policy such
  as the shipped behaviour clone) act through ``step_rescuer()``: a full
  mission action (throttle, steer, tow) every mission step.

Both end under the same rules (latch, collision, flip, the task's time limit).
Reported per policy: ``success_rate`` (latched), ``collision_rate``,
``flip_rate``, ``mean_time_to_dock_s`` and ``p95_time_to_dock_s`` (SOS reception
to latch, ``info["time_since_sos_s"]`` at the success, successes only), and for
goal policies ``mean_return`` (the task's reward). :func:`run_goal_episode` is
also the periodic and the final evaluation of a goal-task training run.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

from agents.training.config import EVALUATE_SEED
from agents.training.evaluation import ApproachPolicy, make_policy, map_seeds, summarize
from detector.validation import non_negative_int, one_of, positive_int

#: Mission presets the evaluation can build the task over.
FIDELITIES = ("fast", "default")


@dataclass(frozen=True)
class GoalEpisode:
    """One ApproachGoal-v0 episode of one policy.

    Attributes:
        seed: the episode's reset seed.
        success: the claw latched.
        collision: the rescuer collided (which ends the episode).
        flipped: the rescuer flipped (which ends the episode).
        time_to_dock_s: SOS reception to latch (simulated s), or None without a latch.
        duration_s: SOS reception to the episode's end (simulated s).
        steps: decisions taken: actions of a goal policy, mission steps of a mission-level one.
        episode_return: sum of the task's rewards (goal policies; None for mission-level ones).
        site: ``hazard/terrain/victim`` of the start.
        rescuer: the agent that answered the SOS.
        start_distance_m: rescuer centre to victim centre at SOS reception.
        final_claw_distance_m: the env's ``claw_distance_m`` after the last step.
    """

    seed: int
    success: bool
    collision: bool
    flipped: bool
    time_to_dock_s: float | None
    duration_s: float
    steps: int
    episode_return: float | None
    site: str
    rescuer: str
    start_distance_m: float
    final_claw_distance_m: float


def run_goal_episode(env, policy: ApproachPolicy, seed: int, fresh: bool = True) -> GoalEpisode:
    """One seeded episode of ``env`` (an ``ApproachGoalEnv``) driven by ``policy``.

    A policy with a true ``goal`` attribute drives through ``step()`` with ``policy.drive``;
    any other is a mission-level rescuer (``reset(env)``, mission observation -> action) and
    drives through ``step_rescuer()``. ``fresh``: simulate the start even if it is pooled.
    """
    obs, info = env.reset(seed=int(seed), options={"fresh": True} if fresh else None)
    policy.reset(env)
    total: float | None = 0.0
    steps = 0
    if getattr(policy, "goal", False):
        while True:
            obs, reward, terminated, truncated, info = env.step(policy.drive(obs))
            total += reward
            steps += 1
            if terminated or truncated:
                break
    else:
        total = None
        mission_obs = env.rescuer_observation()
        while True:
            mission_obs, terminated, truncated, info = env.step_rescuer(policy(mission_obs))
            steps += 1
            if terminated or truncated:
                break
    success = bool(info["is_success"])
    return GoalEpisode(
        seed=int(seed),
        success=success,
        collision=bool(info["collision"]),
        flipped=bool(info["flipped"]),
        time_to_dock_s=float(info["time_since_sos_s"]) if success else None,
        duration_s=float(info["time_since_sos_s"]),
        steps=steps,
        episode_return=None if total is None else float(total),
        site=str(info["site"]),
        rescuer=str(info["rescuer"]),
        start_distance_m=float(info["start_distance_m"]),
        final_claw_distance_m=float(info["claw_distance_m"]),
    )


def goal_task_config(fidelity: str = "fast", env_overrides: dict | None = None):
    """The ApproachGoal-v0 configuration evaluated: the task over ``goal_mission_config(fidelity=...)``
    with ``env_overrides`` (ApproachGoalConfig fields; a ``mission`` there wins)."""
    from rescue_env.envs.approach_goal_config import ApproachGoalConfig, goal_mission_config

    one_of(*FIDELITIES)("fidelity", fidelity)
    fields = {"mission": goal_mission_config(fidelity=fidelity), **dict(env_overrides or {})}
    return ApproachGoalConfig(**fields)


def _goal_chunk(seeds: Sequence[int], spec: str, fidelity: str, env_overrides: dict) -> list[GoalEpisode]:
    import torch

    from rescue_env.envs.approach_goal import ApproachGoalEnv

    torch.set_num_threads(1)
    env = ApproachGoalEnv(config=goal_task_config(fidelity, env_overrides))
    policy = make_policy(spec)
    try:
        return [run_goal_episode(env, policy, s) for s in seeds]
    finally:
        env.close()


def run_goal_episodes(
    spec: str,
    seeds: Sequence[int],
    workers: int = 1,
    fidelity: str = "fast",
    env_overrides: dict | None = None,
) -> list[GoalEpisode]:
    """``spec``'s policy (``scripted``, ``learned``, ``clone`` or a path) on every seed's fresh
    start, split over ``workers`` processes; results in seed order."""
    positive_int("run_goal_episodes.workers", workers)
    one_of(*FIDELITIES)("fidelity", fidelity)
    seeds = [int(s) for s in seeds]
    return map_seeds(_goal_chunk, seeds, workers, spec, fidelity, dict(env_overrides or {}))


def _checked_policies(policies: str | Sequence[str], with_scripted: bool) -> list[str]:
    """The policy specs in order, each once, the scripted rescuer last when asked for; each path
    checked before any worker starts."""
    from pathlib import Path

    from agents.learned import resolve_policy_path

    if isinstance(policies, (str, Path)):
        policies = [str(policies)]
    if not isinstance(policies, Sequence) or not policies:
        raise ValueError(
            f"policies must be one or more of learned, clone, scripted or paths, got {policies!r}"
        )
    specs: list[str] = []
    for spec in [*(str(p) for p in policies), *(["scripted"] if with_scripted else [])]:
        if spec != "scripted":
            resolve_policy_path(spec)
        if spec not in specs:
            specs.append(spec)
    return specs


def evaluate_goal(
    policies: str | Sequence[str] = "learned",
    episodes: int = 50,
    seed: int = EVALUATE_SEED,
    workers: int = 1,
    fidelity: str = "fast",
    env_overrides: dict | None = None,
    with_scripted: bool = True,
) -> dict:
    """Every policy of ``policies`` (and the scripted rescuer when ``with_scripted``) on the fresh
    starts of seeds ``seed .. seed + episodes - 1`` (see the module docstring).

    Returns ``task``, ``env_id``, ``episodes``, ``seed``, ``fidelity``, per policy spec its
    :func:`agents.training.evaluation.summarize` figures under ``"policies"`` (in order) and its
    model file under ``"paths"``, ``wall_time_s``, and per-episode rows under ``"per_episode"``.
    """
    from agents.learned import resolve_policy_path
    from rescue_env import APPROACH_GOAL_ENV_ID

    positive_int("evaluate_goal.episodes", episodes)
    non_negative_int("evaluate_goal.seed", seed)
    one_of(*FIDELITIES)("evaluate_goal.fidelity", fidelity)
    specs = _checked_policies(policies, with_scripted)
    seeds = list(range(seed, seed + episodes))
    start = time.perf_counter()
    report: dict[str, Any] = {
        "task": "goal",
        "env_id": APPROACH_GOAL_ENV_ID,
        "episodes": episodes,
        "seed": seed,
        "fidelity": fidelity,
        "policies": {},
        "paths": {s: None if s == "scripted" else str(resolve_policy_path(s)) for s in specs},
    }
    rows = {}
    for spec in specs:
        results = run_goal_episodes(spec, seeds, workers, fidelity, env_overrides)
        report["policies"][spec] = summarize(results)
        rows[spec] = [asdict(r) for r in results]
    report["wall_time_s"] = round(time.perf_counter() - start, 1)
    report["per_episode"] = rows
    return report


__all__ = [
    "FIDELITIES",
    "GoalEpisode",
    "evaluate_goal",
    "goal_task_config",
    "run_goal_episode",
    "run_goal_episodes",
]
