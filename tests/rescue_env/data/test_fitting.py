"""Fitting the entrapment model on simulated recordings and judging it on held-out seeds."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import rescue_env.data.fitting as fitting
from agents.app.cli import main
from detector import (
    MODELS,
    PAPER_MODEL,
    DelayStats,
    Episode,
    EvaluationReport,
    NaiveBayesEntrapmentDetector,
    evaluate,
    get_model,
)
from detector.model import SIM_MODEL
from rescue_env.data.fitting import (
    best_model,
    candidate_detectors,
    class_labels,
    evaluate_logs,
    fit_logs,
    run_fit,
)
from rescue_env.data.recording import RecordingConfig, record
from rescue_env.sim.rover_config import RoverConfig
from rescue_env.sim.sensors import VisualOdometryConfig
from tests.rescue_env.data.scenario_logs import SEEDS, recorded

NOMINAL_MPS = RoverConfig().nominal_speed_mps
# The first seeds of each scenario train, the rest are held out.
TRAIN = {"flat": SEEDS["flat"][:1], "rocky": SEEDS["rocky"][:1], "high_centered": (0, 1), "jiggling": (0, 1)}
HELD_OUT = {name: tuple(s for s in SEEDS[name] if s not in TRAIN[name]) for name in SEEDS}


def logs(split: dict[str, tuple[int, ...]]):
    return [recorded(name, seed) for name, seeds in split.items() for seed in seeds]


@pytest.fixture(scope="module")
def fitted():
    return fit_logs(logs(TRAIN))


@pytest.fixture(scope="module")
def held_out():
    return logs(HELD_OUT)


def test_class_labels_agree_with_the_logged_criterion():
    log = recorded("high_centered", 0)
    diverged, moving = class_labels(log)
    np.testing.assert_array_equal(log.entrapped_truth, (diverged == 1) & (moving == 0))
    assert (diverged == 1).any() and (diverged == 0).any() and (moving == 1).any() and (moving == 0).any()


def test_samples_without_a_valid_reference_are_left_out():
    config = RecordingConfig.fast(reference=VisualOdometryConfig(failure_probability=0.2))
    log = record("flat", 0, 3.0, config=config)
    diverged, moving = class_labels(log)
    invalid = ~log.measured_valid
    assert invalid.any()
    assert (diverged[invalid] == -1).all() and (moving[invalid] == -1).all()
    assert (diverged[~invalid] >= 0).all()


def test_the_fit_recovers_sensible_parameters(fitted):
    m = fitted.model
    # A stuck rover's odometry reads its commanded speed and the tracker about zero.
    assert m.diverged.mean == pytest.approx(NOMINAL_MPS, rel=0.2)
    assert m.moving.mean == pytest.approx(NOMINAL_MPS, rel=0.1)
    # Agreement and standstill are tight compared with the gaps to the other class.
    assert math.sqrt(m.consistent.var) < 0.05 < m.diverged.mean - 2 * math.sqrt(m.diverged.var)
    assert math.sqrt(m.stopped.var) < 0.04 < m.moving.mean - 3 * math.sqrt(m.moving.var)
    q_cross, speed_cross = m.likelihood_crossovers()
    assert math.sqrt(m.consistent.var) < q_cross < m.diverged.mean
    assert math.sqrt(m.stopped.var) < speed_cross < m.moving.mean
    assert min(fitted.n_diverged, fitted.n_consistent, fitted.n_moving, fitted.n_stopped) > 500
    assert fitted.n_diverged_dropped > 0  # command-switch transients, dropped as in the paper


def test_the_fitted_model_detects_every_held_out_entrapment_without_false_alarms(fitted, held_out):
    reports = evaluate_logs(held_out, candidate_detectors(fitted.model))
    sim = reports["sim hmm"]
    assert sim.n_events == len(HELD_OUT["high_centered"]) + len(HELD_OUT["jiggling"])
    assert sim.n_missed == 0 and sim.n_false_alarms == 0
    assert sim.detection_delay_s.median < 3.0
    assert sim.auc > 0.95
    # High-centering is seen within a second (the alarm's hold is half of it).
    hc = evaluate(
        NaiveBayesEntrapmentDetector(fitted.model),
        [ep for ep in _episodes(held_out) if ep.name.startswith("high_centered")],
    )
    assert hc.n_missed == 0 and hc.detection_delay_s.max < 1.0
    # The paper's model never flags a simulated entrapment: a speed-controlled rover's stuck
    # Q (about its 0.25 m/s) stays below where its "diverged" density takes over (0.28).
    assert reports["paper hmm"].n_detected == 0
    assert PAPER_MODEL.likelihood_crossovers()[0] > fitted.model.diverged.mean
    assert best_model(reports) == "sim"


def _episodes(logs_):
    return [Episode.from_trace(log, name=f"{log.metadata.scenario}/{log.metadata.seed}") for log in logs_]


def test_the_shipped_sim_preset_is_registered_and_matches_a_fresh_fit(fitted, held_out):
    assert get_model("sim") is SIM_MODEL and MODELS["sim"] is SIM_MODEL
    # The preset was fitted on more seeds; a smaller fit on today's physics must agree with it.
    for role in ("diverged", "moving"):
        assert getattr(fitted.model, role).mean == pytest.approx(getattr(SIM_MODEL, role).mean, rel=0.1)
    for role in ("diverged", "consistent", "moving", "stopped"):
        ratio = getattr(fitted.model, role).var / getattr(SIM_MODEL, role).var
        assert 0.5 < ratio < 2.0, role
    report = evaluate(NaiveBayesEntrapmentDetector(SIM_MODEL), _episodes(held_out))
    assert report.n_missed == 0 and report.n_false_alarms == 0


def _report(false_alarms: int, missed: int, delays: tuple[float, ...]) -> EvaluationReport:
    empty = np.zeros(0)
    return EvaluationReport(
        threshold=0.5,
        hold_s=0.5,
        release_hold_s=0.5,
        deadline_s=5.0,
        n_episodes=1,
        n_events=missed + len(delays),
        n_missed=missed,
        detection_delay_s=DelayStats(delays),
        n_false_alarms=false_alarms,
        nominal_hours=1.0,
        release_delay_s=DelayStats(()),
        score_release_delay_s=DelayStats(()),
        n_unreleased=0,
        auc=0.9,
        brier=0.1,
        roc_fpr=empty,
        roc_tpr=empty,
        roc_thresholds=empty,
    )


def test_the_best_model_has_the_fewest_false_alarms_then_misses_then_delay():
    reports = {
        "paper hmm": _report(0, 2, ()),
        "authors hmm": _report(1, 0, (0.1,)),
        "sim hmm": _report(0, 0, (0.9,)),
        "sim clamped": _report(0, 0, (0.2,)),  # another recursion: not a candidate
    }
    assert best_model(reports) == "sim"
    reports["paper hmm"] = _report(0, 0, (0.5,))
    assert best_model(reports) == "paper"
    reports["paper hmm"] = _report(0, 1, (0.5,))
    assert best_model(reports) == "sim"


def test_cli_fit_prints_the_models_side_by_side_and_writes_json(tmp_path, monkeypatch, capsys):
    # The recording is tested above; here only the command's plumbing, on the cached logs.
    def cached(seeds, duration_s=None, config=None, progress=False):
        split = TRAIN if seeds[0] < fitting.EVAL_SEED_START else HELD_OUT
        return [recorded(name, split[name][0]) for name in split]

    monkeypatch.setattr(fitting, "record_scenarios", cached)
    out = tmp_path / "fit"
    assert main(["detect", "fit", "--seeds", "1", "--eval-seeds", "1", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "0.426055" in printed and "Q | diverged" in printed  # the paper's model beside the fit
    for name in ("paper hmm", "authors hmm", "sim hmm", "authors' node", "authors' variant"):
        assert name in printed
    assert "DIVERGED = Gaussian(" in printed
    assert "by hazard scenario" in printed and "entrapped at end" in printed
    data = json.loads((out / "fit_result.json").read_text())
    assert data["best_model"] == "sim" and data["eval_seeds"] == [fitting.EVAL_SEED_START]
    assert set(data["evaluation"]) == set(candidate_detectors(SIM_MODEL))
    assert set(data["evaluation_by_scenario"]) == {"high_centered", "jiggling"}
    assert data["evaluation_by_scenario"]["high_centered"]["sim hmm"]["n_missed"] == 0

    assert main(["detect", "fit", "--seeds", "1", "--eval-seeds", "1", "--out", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == data


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: run_fit(0, 1), "train_seeds"),
        (lambda: run_fit(1, True), "eval_seeds"),
        (lambda: run_fit(2000, 1), "train_seeds"),
        (lambda: fit_logs([]), "at least one log"),
        (lambda: fit_logs([{"t": np.zeros(3)}]), "RoverLog"),
        (lambda: evaluate_logs([], {}), "at least one log"),
    ],
)
def test_bad_input_is_rejected_with_a_clear_error(call, match):
    with pytest.raises(ValueError, match=match):
        call()
