"""Evaluation: episodes on shared seeds against the scripted rescuer, the summary figures, errors."""

from __future__ import annotations

import numpy as np
import pytest

from agents.learned import CLONE_POLICY, POLICY_DIR, LearnedRescuer
from agents.training.evaluation import (
    EpisodeResult,
    ScriptedRescuer,
    evaluate,
    make_policy,
    map_seeds,
    run_episodes,
    summarize,
)
from rescue_env.envs.approach import ApproachConfig

QUICK = ApproachConfig.quick()
QUICK_OVERRIDES = {"mission": QUICK.mission, "terrains": QUICK.terrains, "hazard_kinds": QUICK.hazard_kinds}
CLONE_MODEL = POLICY_DIR / f"{CLONE_POLICY}.zip"  # a flat policy: the approach task's evaluator


def _row(seed, success, collision, t, episode_return=0.0):
    return EpisodeResult(
        seed, success, collision, False, t, 10, episode_return, "high_centered", "flat", 5.0, 0.2
    )


def test_evaluate_compares_on_the_same_seeds():
    report = evaluate(
        str(CLONE_MODEL), episodes=2, seed=3, env_overrides={**QUICK_OVERRIDES, "max_steps": 15}
    )
    seeds = [row["seed"] for row in report["per_episode"]["policy"]]
    assert seeds == [row["seed"] for row in report["per_episode"]["scripted"]] == [3, 4]
    starts = [row["start_distance_m"] for row in report["per_episode"]["policy"]]
    assert starts == [row["start_distance_m"] for row in report["per_episode"]["scripted"]]
    assert report["policy"] == str(CLONE_MODEL) and report["wall_time_s"] >= 0


def test_summarize_counts_success_time_and_collisions():
    s = summarize(
        [
            _row(0, True, False, 20.0),
            _row(1, True, False, 30.0),
            _row(2, False, True, None),
            _row(3, False, False, None),
        ]
    )
    assert s["success_rate"] == 0.5 and s["collision_rate"] == 0.25 and s["mean_time_to_dock_s"] == 25.0
    assert summarize([_row(0, False, False, None)])["mean_time_to_dock_s"] is None
    with pytest.raises(ValueError, match="at least one"):
        summarize([])


def test_evaluate_rejects_bad_arguments(tmp_path):
    with pytest.raises(ValueError, match="episodes"):
        evaluate("scripted", episodes=0)
    with pytest.raises(ValueError, match="seed"):
        evaluate("scripted", episodes=1, seed=-1)
    with pytest.raises(ValueError, match="neither best_model.zip nor final_model.zip"):
        evaluate(str(tmp_path), episodes=1)
    with pytest.raises(ValueError, match="does not exist"):
        evaluate(str(tmp_path / "missing.zip"), episodes=1)
    with pytest.raises(ValueError, match="policy must be"):
        evaluate(3, episodes=1)
    with pytest.raises(ValueError, match="workers"):
        run_episodes("scripted", [1], workers=0)


def test_scripted_evaluation_reuses_its_own_episodes():
    report = evaluate("scripted", episodes=1, seed=5, env_overrides={**QUICK_OVERRIDES, "max_steps": 10})
    assert report["per_episode"]["policy"] == report["per_episode"]["scripted"]
    assert report["scripted_success_rate"] == report["success_rate"]
    assert report["per_episode"]["policy"][0]["steps"] <= 10


def test_policies_by_name():
    assert isinstance(make_policy("scripted"), ScriptedRescuer)
    assert isinstance(make_policy(str(CLONE_MODEL)), LearnedRescuer)
    with pytest.raises(RuntimeError, match="reset"):
        ScriptedRescuer()(np.zeros(3, np.float32))


def _chunk(seeds, offset):
    return [_row(s, s % 2 == 0, False, None, episode_return=float(s + offset)) for s in seeds]


def test_map_seeds_in_one_process_keeps_the_seed_order():
    results = map_seeds(_chunk, [4, 1, 3], 1, 0.5)
    assert [r.seed for r in results] == [4, 1, 3] and results[0].episode_return == 4.5
    assert map_seeds(_chunk, [7], 3, 0.0)[0].seed == 7  # one seed never starts workers
