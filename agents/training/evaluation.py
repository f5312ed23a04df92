"""Approach policies on seeded Approach-v0 episodes, against the scripted rescuer on the same seeds.

:func:`evaluate` (``rover-rescue evaluate``) runs a policy (``learned``,
``scripted`` or a path) on ``episodes`` seeds from ``seed`` and reports
``success_rate`` (latched), ``mean_time_to_dock_s`` (SOS reception to latch,
successes only), ``collision_rate``, and the scripted rescuer's
``scripted_success_rate`` (and time and collisions) on the same seeds.
:func:`map_seeds` splits seeded work over worker processes; the
demonstrations of the behaviour-cloning warm start use it too.
"""

from __future__ import annotations

import multiprocessing
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from agents.training.config import EVALUATE_SEED
from detector.validation import non_negative_int, positive_int


class ApproachPolicy(Protocol):
    """What an evaluated policy offers: ``reset(env)`` at each episode start, then observation -> action."""

    def reset(self, env: Any) -> None: ...

    def __call__(self, observation: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True)
class EpisodeResult:
    """One approach episode.

    Attributes:
        seed: the episode's reset seed.
        success: the claw latched.
        collision: the rescuer collided (which ends the episode).
        flipped: the rescuer flipped (which ends the episode).
        time_to_dock_s: SOS reception to latch, or None without a latch.
        steps: control steps taken.
        episode_return: sum of the rewards.
        hazard, terrain: the episode's hazard and terrain kinds.
        start_distance_m: rescuer centre to victim centre at SOS reception.
        final_claw_distance_m: the env's ``claw_distance_m`` after the last step.
    """

    seed: int
    success: bool
    collision: bool
    flipped: bool
    time_to_dock_s: float | None
    steps: int
    episode_return: float
    hazard: str
    terrain: str
    start_distance_m: float
    final_claw_distance_m: float


class ScriptedRescuer:
    """The scripted team's rescuer as an approach policy: the baseline every learned one is judged by.

    At each episode start it builds :class:`agents.scripted.behaviours.team.ScriptedTeam` for the episode's
    mission env with the env's prior map (what the team gets in Mission-v0) and then maps the
    rescuer's observation to its action: Hybrid A* to a pre-dock pose, pure pursuit, a slow
    straight reverse into the capture region, latch (:mod:`agents.scripted.behaviours.rescuer`).
    """

    def __init__(self) -> None:
        self._team = None
        self._agent: str | None = None

    def reset(self, env) -> None:
        """``env``: the :class:`rescue_env.envs.approach.ApproachEnv` or
        :class:`rescue_env.envs.approach_goal.ApproachGoalEnv` just reset."""
        from agents.scripted.behaviours.team import ScriptedTeam

        mission = env.mission_env
        self._agent = env.rescuer
        self._team = ScriptedTeam.for_env(mission)
        self._team.reset(mission.known_map())

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        if self._team is None:
            raise RuntimeError("ScriptedRescuer needs reset(env) at the start of each episode")
        return self._team.act({self._agent: observation})[self._agent]


def make_policy(spec: str) -> ApproachPolicy:
    """``learned``, ``scripted`` or a model path -> an object with ``reset(env)`` and ``__call__(obs)``."""
    if spec == "scripted":
        return ScriptedRescuer()
    from agents.learned import LearnedRescuer

    return LearnedRescuer.load(spec)


def run_episode(env, policy: ApproachPolicy, seed: int) -> EpisodeResult:
    """Run one seeded approach episode with ``policy`` (``reset(env)`` then obs -> action)."""
    obs, info = env.reset(seed=int(seed))
    policy.reset(env.unwrapped)
    total, steps = 0.0, 0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        total += reward
        steps += 1
        if terminated or truncated:
            break
    return EpisodeResult(
        seed=int(seed),
        success=bool(info["is_success"]),
        collision=bool(info["collision"]),
        flipped=bool(info["flipped"]),
        time_to_dock_s=float(info["time_to_dock_s"]) if info["is_success"] else None,
        steps=steps,
        episode_return=float(total),
        hazard=info["hazard"],
        terrain=info["terrain"],
        start_distance_m=float(info["start_distance_m"]),
        final_claw_distance_m=float(info["claw_distance_m"]),
    )


def _run_chunk(seeds: Sequence[int], spec: str, env_overrides: dict) -> list[EpisodeResult]:
    import torch

    from rescue_env.envs.approach import ApproachConfig, ApproachEnv

    torch.set_num_threads(1)
    env = ApproachEnv(config=ApproachConfig(**env_overrides))
    policy = make_policy(spec)
    try:
        return [run_episode(env, policy, s) for s in seeds]
    finally:
        env.close()


def run_episodes(
    spec: str, seeds: Sequence[int], workers: int = 1, env_overrides: dict | None = None
) -> list[EpisodeResult]:
    """Run ``spec``'s policy on every seed, split over ``workers`` processes; results in seed order."""
    positive_int("run_episodes.workers", workers)
    return map_seeds(_run_chunk, [int(s) for s in seeds], workers, spec, dict(env_overrides or {}))


def map_seeds(chunk_fn: Callable[..., list], seeds: list[int], workers: int, *args: Any) -> list:
    """``chunk_fn(seeds_part, *args)`` over ``workers`` forkserver processes; results in seed order.

    Each result must carry its ``seed``. Seeded episodes give the same results in any split, so the
    number of workers changes only the wall time.
    """
    if workers == 1 or len(seeds) < 2:
        return chunk_fn(seeds, *args)
    chunks = [seeds[k::workers] for k in range(workers) if seeds[k::workers]]
    context = multiprocessing.get_context("forkserver")
    with ProcessPoolExecutor(max_workers=len(chunks), mp_context=context) as pool:
        parts = list(pool.map(chunk_fn, chunks, *[[a] * len(chunks) for a in args]))
    by_seed = {r.seed: r for part in parts for r in part}
    return [by_seed[s] for s in seeds]


def summarize(results: Sequence[Any]) -> dict:
    """success_rate, collision_rate, flip_rate, mean / median / p95 time to dock (successes; None
    without any) and mean_return (None when no episode has one) of episode results
    (:class:`EpisodeResult` or :class:`agents.training.goal_evaluation.GoalEpisode`)."""
    n = len(results)
    if n == 0:
        raise ValueError("summarize needs at least one episode result")
    times = [r.time_to_dock_s for r in results if r.success]
    returns = [r.episode_return for r in results if r.episode_return is not None]
    return {
        "episodes": n,
        "success_rate": sum(r.success for r in results) / n,
        "mean_time_to_dock_s": float(np.mean(times)) if times else None,
        "median_time_to_dock_s": float(np.median(times)) if times else None,
        "p95_time_to_dock_s": float(np.percentile(times, 95)) if times else None,
        "collision_rate": sum(r.collision for r in results) / n,
        "flip_rate": sum(r.flipped for r in results) / n,
        "mean_return": float(np.mean(returns)) if returns else None,
    }


def evaluate(
    policy: str | Path = "learned",
    episodes: int = 50,
    seed: int = EVALUATE_SEED,
    workers: int = 1,
    env_overrides: dict | None = None,
    with_scripted: bool = True,
) -> dict:
    """Evaluate ``policy`` on seeds ``seed .. seed + episodes - 1`` and the scripted rescuer on the same.

    Returns the policy's :func:`summarize` figures plus ``scripted_success_rate``,
    ``scripted_mean_time_to_dock_s`` and ``scripted_collision_rate`` (when ``with_scripted``),
    ``wall_time_s``, and per-episode rows under ``"per_episode"``.
    """
    positive_int("evaluate.episodes", episodes)
    non_negative_int("evaluate.seed", seed)
    if not isinstance(policy, (str, Path)):
        raise ValueError(f"policy must be 'learned', 'scripted' or a path, got {policy!r}")
    policy = str(policy)
    if policy not in ("learned", "scripted"):
        from agents.learned import resolve_policy_path

        policy = str(resolve_policy_path(policy))  # fail before starting workers
    seeds = list(range(seed, seed + episodes))
    start = time.perf_counter()
    results = run_episodes(policy, seeds, workers, env_overrides)
    report = {"policy": policy, "seed": seed, **summarize(results)}
    rows = {"policy": [asdict(r) for r in results]}
    if with_scripted:
        scripted = (
            results if policy == "scripted" else run_episodes("scripted", seeds, workers, env_overrides)
        )
        s = summarize(scripted)
        report.update(
            scripted_success_rate=s["success_rate"],
            scripted_mean_time_to_dock_s=s["mean_time_to_dock_s"],
            scripted_collision_rate=s["collision_rate"],
        )
        rows["scripted"] = [asdict(r) for r in scripted]
    report["wall_time_s"] = round(time.perf_counter() - start, 1)
    report["per_episode"] = rows
    return report


__all__ = [
    "ApproachPolicy",
    "EpisodeResult",
    "ScriptedRescuer",
    "evaluate",
    "make_policy",
    "map_seeds",
    "run_episode",
    "run_episodes",
    "summarize",
]
