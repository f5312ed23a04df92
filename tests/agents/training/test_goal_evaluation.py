"""Evaluation on the goal task: policies side by side on the same fresh starts, the figures, errors."""

from __future__ import annotations

import pytest

from agents.learned import LearnedRescuer
from agents.training.evaluation import summarize
from agents.training.goal_evaluation import GoalEpisode, evaluate_goal, goal_task_config, run_goal_episode
from rescue_env.envs.approach_goal import ApproachGoalConfig, ApproachGoalEnv

QUICK = ApproachGoalConfig.quick()
QUICK_OVERRIDES = {
    **{
        name: getattr(QUICK, name) for name in ("mission", "terrains", "hazard_kinds", "victims", "pool_size")
    },
    "max_steps": 12,
}


@pytest.fixture(scope="module")
def goal_policy(tmp_path_factory):
    """A tiny (untrained) goal policy: the task's spaces, no training.json (the task's defaults)."""
    from stable_baselines3 import SAC

    env = ApproachGoalEnv(config=QUICK)
    path = tmp_path_factory.mktemp("goal_policy") / "policy.zip"
    SAC("MultiInputPolicy", env, buffer_size=10, policy_kwargs={"net_arch": [8]}, seed=0, device="cpu").save(
        str(path)
    )
    env.close()
    return path


def _row(seed, success, collision, t, episode_return=None):
    return GoalEpisode(
        seed, success, collision, False, t, t or 60.0, 10, episode_return, "s", "rover_0", 5.0, 0.2
    )


def test_scripted_and_a_goal_policy_on_the_same_fresh_starts(goal_policy):
    report = evaluate_goal([str(goal_policy)], episodes=2, seed=3, env_overrides=QUICK_OVERRIDES)
    assert list(report["policies"]) == [str(goal_policy), "scripted"]  # the scripted rescuer is added
    assert report["paths"] == {str(goal_policy): str(goal_policy), "scripted": None}
    assert report["task"] == "goal" and report["fidelity"] == "fast" and report["episodes"] == 2
    rows = report["per_episode"]
    for key in ("seed", "site", "rescuer", "start_distance_m"):
        assert [r[key] for r in rows[str(goal_policy)]] == [r[key] for r in rows["scripted"]], key
    assert [r["seed"] for r in rows["scripted"]] == [3, 4]
    learned, scripted = rows[str(goal_policy)][0], rows["scripted"][0]
    assert learned["episode_return"] is not None and scripted["episode_return"] is None
    assert (
        learned["steps"] <= 12 and scripted["steps"] <= 12 * QUICK.action_repeat
    )  # actions vs mission steps
    for figures in report["policies"].values():
        for key in ("success_rate", "collision_rate", "mean_time_to_dock_s", "p95_time_to_dock_s"):
            assert key in figures


def test_the_clone_runs_on_mission_steps_and_the_same_episode_repeats():
    env = ApproachGoalEnv(config=QUICK.with_overrides(max_steps=8))
    clone = LearnedRescuer.load("clone")
    try:
        first = run_goal_episode(env, clone, 5)
        assert run_goal_episode(env, clone, 5) == first  # a fresh start again, the same episode
        assert run_goal_episode(env, clone, 5, fresh=False) == first  # and from the pool
    finally:
        env.close()
    # 8 actions of the task are 8 * action_repeat mission steps of 0.1 s.
    steps = 8 * QUICK.action_repeat
    assert (
        first.steps == steps
        and first.episode_return is None
        and first.duration_s == pytest.approx(steps / 10)
    )


def test_summary_counts_success_collisions_and_time_to_dock():
    rows = [
        _row(0, True, False, 20.0, -3.0),
        _row(1, True, False, 40.0, -1.0),
        _row(2, False, True, None, -9.0),
    ]
    s = summarize(rows)
    assert s["success_rate"] == pytest.approx(2 / 3) and s["collision_rate"] == pytest.approx(1 / 3)
    assert s["mean_time_to_dock_s"] == 30.0 and s["p95_time_to_dock_s"] == pytest.approx(39.0)
    assert s["mean_return"] == pytest.approx(-13 / 3)
    none = summarize([_row(0, False, False, None)])
    assert (
        none["mean_time_to_dock_s"] is None
        and none["p95_time_to_dock_s"] is None
        and none["mean_return"] is None
    )
    with pytest.raises(ValueError, match="at least one"):
        summarize([])


def test_fidelity_and_bad_arguments(tmp_path):
    assert goal_task_config("default").mission_config.fidelity == "default"
    assert goal_task_config().mission_config.fidelity == "fast"
    with pytest.raises(ValueError, match="fidelity"):
        evaluate_goal("scripted", episodes=1, fidelity="slow")
    with pytest.raises(ValueError, match="episodes"):
        evaluate_goal("scripted", episodes=0)
    with pytest.raises(ValueError, match="policies"):
        evaluate_goal([], episodes=1)
    with pytest.raises(ValueError, match="does not exist"):
        evaluate_goal(str(tmp_path / "missing.zip"), episodes=1)  # before any episode runs
    assert goal_task_config(env_overrides={"max_steps": 5}).max_steps == 5
