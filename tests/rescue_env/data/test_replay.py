"""The paper replay: CLI, trace sources, any log mapping, the figure."""

from __future__ import annotations

import json
from types import MappingProxyType

import numpy as np
import pytest

import rescue_env.data.replay as replay_module
from agents.app.cli import main
from detector import MODELS, PAPER_MODEL, paper_like_trace
from rescue_env.data.plots import plot_detector_trace
from rescue_env.data.replay import load_trace, run_replay


def test_cli_replay_writes_the_figure_and_prints_every_detector(tmp_path, capsys):
    assert main(["detect", "replay", "--out", str(tmp_path), "--seed", "3", "--source", "synthetic"]) == 0
    printed = capsys.readouterr().out
    for name in ("literal rule", "clamped rule", "authors' node", "authors' variant", "HMM"):
        assert name in printed
    assert (tmp_path / "detector_replay.png").stat().st_size > 10_000
    summary = json.loads((tmp_path / "replay_summary.json").read_text())
    onset = summary["onset_step"]
    literal, hmm = summary["detectors"]["literal rule"], summary["detectors"]["HMM"]
    # The literal rule saturates during the drive and never detects; the HMM does within 1 s.
    assert literal["detection_step"] is None and literal["saturation_step"]["P(D)=0"] < onset
    assert literal["max_p_entrapped_while_entrapped"] == 0.0
    assert 0 <= hmm["detection_step"] - onset <= 100
    assert 0 <= hmm["release_step"] - summary["end_step"] <= 100


def test_sim_source_without_a_recorder_is_a_clear_error(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(replay_module, "SIM_RECORDER", ("rescue_env.no_such_recorder", "record_paper_trace"))
    assert replay_module.default_source() == "synthetic"
    assert main(["detect", "replay", "--out", str(tmp_path), "--source", "sim"]) == 2
    assert "record_paper_trace" in capsys.readouterr().err
    assert not (tmp_path / "detector_replay.png").exists()


def test_a_recorder_plugs_in_as_the_sim_source(monkeypatch):
    calls = []

    def fake_recorder(seed):
        calls.append(seed)
        return paper_like_trace(np.random.default_rng(seed))

    monkeypatch.setattr(replay_module, "_sim_recorder", lambda: fake_recorder)
    assert replay_module.default_source() == "sim"
    name, trace = load_trace(None, 5)
    assert name == "sim" and calls == [5] and "v_measured" in trace


def test_replay_accepts_any_log_mapping_at_any_rate():
    trace = paper_like_trace(
        np.random.default_rng(2), rate_hz=50.0, drive_steps=300, stuck_steps=250, free_steps=200
    )
    trace = {**trace, "position": np.zeros((trace["t"].size, 3))}  # extra keys are ignored
    result = run_replay(trace)
    hmm = result.runs["HMM"]
    assert 0 <= (hmm.detection_step - result.onset_step) * 0.02 <= 1.0
    assert hmm.sos_step is not None
    missing = {k: v for k, v in trace.items() if k != "w_measured"}
    with pytest.raises(ValueError, match="w_measured"):
        run_replay(missing)


def test_replay_is_deterministic():
    a = run_replay(paper_like_trace(np.random.default_rng(8))).summary()
    b = run_replay(paper_like_trace(np.random.default_rng(8))).summary()
    assert a == b


def test_plot_rejects_mismatched_series(tmp_path):
    t = np.arange(10) * 0.01
    with pytest.raises(ValueError, match="p_entrapped"):
        plot_detector_trace(
            t,
            q=np.zeros(10),
            speed_mps=np.zeros(10),
            series={
                "x": {"p_diverged": np.zeros(10), "p_stationary": np.zeros(10), "p_entrapped": np.zeros(9)}
            },
            entrapped_truth=np.zeros(10, dtype=bool),
            path=tmp_path / "f.png",
        )


def test_a_jiggling_truth_is_one_entrapment_and_extra_presets_get_their_own_row(monkeypatch):
    trace = paper_like_trace(np.random.default_rng(6))
    truth = trace["entrapped_truth"].copy()
    onset = int(np.flatnonzero(truth)[0])
    truth[onset + 50 : onset + 60] = False  # a 0.1 s flicker across eps0
    trace = {**trace, "entrapped_truth": truth}
    monkeypatch.setattr(replay_module, "MODELS", MappingProxyType({**MODELS, "sim": PAPER_MODEL}))
    result = run_replay(trace)
    assert result.onset_step == onset and result.end_step > onset + 300
    assert "HMM, sim model" in result.runs
    np.testing.assert_array_equal(result.runs["HMM, sim model"].p_entrapped, result.runs["HMM"].p_entrapped)


def two_label_trace():
    """The paper-like trace plus a physical label that, like a waiting victim's, outlasts the criterion."""
    trace = paper_like_trace(np.random.default_rng(4))
    formal = np.asarray(trace["entrapped_truth"], dtype=bool)
    onset, end = np.flatnonzero(formal)[[0, -1]]
    stuck = np.zeros_like(formal)
    stuck[onset + 30 : min(end + 200, formal.size)] = True  # later onset, later end
    return {**trace, "stuck_truth": stuck}


def test_the_truth_choice_changes_the_table_and_the_table_names_it():
    trace = two_label_trace()
    formal, physical = run_replay(trace, truth="formal"), run_replay(trace, truth="physical")
    assert physical.onset_step == formal.onset_step + 30 and physical.end_step != formal.end_step
    assert formal.table() != physical.table()
    assert "ground truth: formal criterion (entrapped_truth" in formal.table().splitlines()[0]
    assert "ground truth: physical label (stuck_truth" in physical.table().splitlines()[0]
    assert physical.summary()["truth"] == "physical" and formal.summary()["truth"] == "formal"
    np.testing.assert_array_equal(physical.truth_label, trace["stuck_truth"])
    # Without a choice the physical label wins where the trace has it, else the formal one.
    assert run_replay(trace).truth == "physical"
    assert run_replay({k: v for k, v in trace.items() if k != "stuck_truth"}).truth == "formal"


def test_naming_a_label_the_trace_lacks_is_a_clear_error(tmp_path, capsys):
    trace = paper_like_trace(np.random.default_rng(4))
    with pytest.raises(ValueError, match="truth='physical' needs a 'stuck_truth' label"):
        run_replay(trace, truth="physical")
    with pytest.raises(ValueError, match="truth must be one of"):
        run_replay(trace, truth="both")
    args = ["detect", "replay", "--out", str(tmp_path), "--source", "synthetic", "--truth", "physical"]
    assert main(args) != 0
    assert "stuck_truth" in capsys.readouterr().err


def test_the_cli_prints_the_label_it_used(tmp_path, capsys):
    args = ["detect", "replay", "--out", str(tmp_path), "--source", "synthetic", "--truth", "formal"]
    assert main(args) == 0
    assert capsys.readouterr().out.splitlines()[0].startswith("ground truth: formal criterion")
    assert json.loads((tmp_path / "replay_summary.json").read_text())["truth"] == "formal"
