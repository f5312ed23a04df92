"""``detect run``'s outputs: detections.csv, summary.json, the figure, and the metrics of a labelled log."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from rescue_env.data.bags.detect import DetectConfig, detect_run, format_summary, run_detector_on
from rescue_env.data.bags.inputs import load_input, parse_ranges
from tests.rescue_env.data.bags.bag_factory import STUCK_S


def test_detect_run_writes_the_detections_the_summary_and_the_figure(tmp_path, rover_bag):
    summary, inp, det = detect_run(
        rover_bag,
        tmp_path / "out",
        assumed="odom:/wheel/odom",
        measured="pose:/mocap/pose",
        label="bool:/stuck",
    )
    with (tmp_path / "out" / "detections.csv").open() as file:
        rows = list(csv.DictReader(file))
    assert len(rows) == inp.t_s.size
    assert set(rows[0]) >= {"t", "elapsed_s", "p_entrapped", "status", "alarm", "sos", "in_gap", "label"}
    np.testing.assert_array_equal([float(r["p_entrapped"]) for r in rows], det.p_entrapped)
    assert {r["status"] for r in rows} <= {"entrapped", "slipping", "moving", "stopped"}
    assert sum(int(r["sos"]) for r in rows) == len(summary["alarms"]) == 1
    assert sum(int(r["in_gap"]) for r in rows) == 60
    stored = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert stored["evaluation"]["n_events"] == stored["evaluation"]["n_detected"] == 1
    assert stored["evaluation"]["n_false_alarms"] == 0
    assert 0 < stored["evaluation"]["detection_delay_s"]["median"] < 1.5
    assert stored["alarms"][0]["raised_elapsed_s"] > STUCK_S
    assert stored["sources"]["measured"]["message_type"] == "geometry_msgs/msg/PoseStamped"
    assert (tmp_path / "out" / "detections.png").stat().st_size > 10_000
    assert "1/1 events detected" in format_summary(summary)


def test_a_label_given_as_time_ranges_is_evaluated(tmp_path, rover_bag):
    summary, inp, _ = detect_run(
        rover_bag,
        tmp_path,
        assumed="odom:/wheel/odom",
        measured="pose:/mocap/pose",
        label=f"ranges:{STUCK_S}-100",
        figure=False,
    )
    assert inp.label is not None and inp.label[inp.elapsed_s >= STUCK_S].all()
    assert summary["evaluation"]["n_detected"] == 1 and summary["figure_note"] == "not asked for"


def test_without_a_label_there_are_no_metrics(tmp_path, rover_bag):
    summary, inp, _ = detect_run(
        rover_bag, tmp_path, assumed="odom:/wheel/odom", measured="tf:/tf", label="none", figure=False
    )
    assert inp.label is None and summary["evaluation"] is None and summary["label"] is None
    assert "label" not in (tmp_path / "detections.csv").read_text().splitlines()[0].split(",")


def test_a_slower_detector_rate_resamples_every_source(tmp_path, rover_bag):
    inp = load_input(rover_bag, assumed="odom:/wheel/odom", measured="pose:/mocap/pose", rate_hz=20.0)
    assert inp.interval_s == 0.05 and inp.report["rate_hz"] == 20.0


@pytest.mark.parametrize("text", ["5", "3-1", "a-b", "-1-2"])
def test_bad_ranges_are_named(text):
    with pytest.raises(ValueError, match="--label ranges"):
        parse_ranges(text)


def test_the_detector_settings_are_checked_and_used():
    with pytest.raises(ValueError, match="recursion"):
        DetectConfig(recursion="kalman")
    with pytest.raises(ValueError, match="threshold"):
        DetectConfig(threshold=1.5)
    still = np.zeros((300, 3))
    spinning = np.tile([0.3, 0.0, 0.0], (300, 1))
    det = run_detector_on(spinning, still, still, still, 0.01, DetectConfig(hold_s=0.2))
    assert det.alarm[-1] and det.p_entrapped[-1] > 0.9 and det.status[-1] == 0  # entrapped


def test_samples_in_a_gap_are_skipped_and_the_posteriors_held(tmp_path, rover_bag):
    _, inp, det = detect_run(
        rover_bag, tmp_path, assumed="odom:/wheel/odom", measured="pose:/mocap/pose", figure=False
    )
    gap = np.flatnonzero(inp.in_gap)
    assert gap.size == 60 and not inp.valid[gap].any() and inp.valid[~inp.in_gap].all()
    held = det.p_entrapped[gap[0] - 1 : gap[-1] + 1]
    assert (held == held[0]).all() and np.isnan(det.q[gap]).all()
    rows = (tmp_path / "detections.csv").read_text().splitlines()
    valid_column = rows[0].split(",").index("valid")
    assert sum(row.split(",")[valid_column] == "0" for row in rows[1:]) == 60


def test_a_stale_reference_is_skipped_alike_from_npz_csv_and_bag(tmp_path, synthetic_log):
    import dataclasses

    from rescue_env.data.bags.detect import save_log_bag

    stale = np.ones(synthetic_log.n_samples, dtype=bool)
    stale[700:760] = False
    log = dataclasses.replace(synthetic_log, measured_valid=stale)
    paths = [
        log.save_npz(tmp_path / "log.npz"),
        log.to_csv(tmp_path / "log.csv"),
        save_log_bag(log, tmp_path / "log.mcap", "mcap"),
    ]
    runs = [detect_run(path, tmp_path / path.suffix[1:], figure=False) for path in paths]
    for summary, inp, det in runs:
        np.testing.assert_array_equal(inp.valid, stale)
        assert summary["samples_skipped"] == 60
        np.testing.assert_allclose(det.p_entrapped, runs[0][2].p_entrapped, rtol=1e-12, atol=1e-15)
