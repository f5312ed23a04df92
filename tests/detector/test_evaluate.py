"""Every evaluate metric on hand-made streams, and evaluate() on a real detector."""

from __future__ import annotations

import math

import numpy as np
import pytest

from detector import (
    CusumDetector,
    Episode,
    NaiveBayesEntrapmentDetector,
    evaluate,
    evaluate_traces,
    paper_like_trace,
    roc_curve,
)
from detector.evaluate import events

DT = 0.1


def _stream(n=200):
    t = np.arange(n) * DT
    label = np.zeros(n, dtype=np.int8)
    score = np.full(n, 0.1)
    moving = np.ones(n, dtype=bool)
    return t, label, score, moving


def _report(streams, **kwargs):
    settings = {"threshold": 0.5, "hold_s": 0.2, "release_hold_s": 0.2, "deadline_s": 3.0, "grace_s": 1.0}
    settings.update(kwargs)
    return evaluate_traces(
        [s[0] for s in streams],
        [s[2] for s in streams],
        [s[3] for s in streams],
        [s[1] for s in streams],
        **settings,
    )


def _detected_stream():
    t, label, score, moving = _stream()
    label[50:100] = 1  # 5 s entrapment
    score[53:100] = 0.9  # detector rises 0.3 s in; the alarm holds 0.2 s more
    moving[50:110] = False  # the rover stays put 1 s after being freed
    return t, label, score, moving


def test_detection_delay_and_release_delays():
    report = _report([_detected_stream()])
    assert (report.n_events, report.n_detected, report.n_missed) == (1, 1, 0)
    assert report.detection_delay_s.values == pytest.approx((0.5,))  # raised at index 55
    # Released after moving for 0.2 s (3 updates) from index 110: index 112, 1.2 s after the end.
    assert report.release_delay_s.values == pytest.approx((1.2,))
    assert report.score_release_delay_s.values == pytest.approx((0.0,))
    assert report.n_unreleased == 0


def test_delay_statistics():
    streams = []
    for rise in (51, 53, 55, 57):  # delays 0.3, 0.5, 0.7, 0.9 s with the 0.2 s hold
        t, label, score, moving = _stream()
        label[50:100] = 1
        score[rise:100] = 0.9
        streams.append((t, label, score, moving))
    stats = _report(streams).detection_delay_s
    assert stats.median == pytest.approx(0.6)
    assert stats.p95 == pytest.approx(np.percentile([0.3, 0.5, 0.7, 0.9], 95))
    assert stats.max == pytest.approx(0.9)


def test_misses_beyond_the_deadline():
    t, label, score, moving = _stream()
    label[50:150] = 1
    score[90:150] = 0.9  # alarm at index 92: 4.2 s after onset
    assert _report([(t, label, score, moving)], deadline_s=3.0).n_missed == 1
    late = _report([(t, label, score, moving)], deadline_s=5.0)
    assert late.n_missed == 0 and late.detection_delay_s.values == pytest.approx((4.2,))


def test_never_released_is_counted():
    t, label, score, moving = _detected_stream()
    moving[:] = False  # stays put until the end: the latched alarm never releases
    report = _report([(t, label, score, moving)])
    assert report.n_unreleased == 1 and report.release_delay_s.count == 0


def test_an_event_ending_too_close_to_the_recording_end_is_censored_not_unreleased():
    # Freed one sample before the recording ends: a release needs release_hold_s (0.2 s) of
    # moving, so it could not show. Freed four samples before the end, it had room to show,
    # and the same alarm still up counts as unreleased.
    def stream(end):
        t, label, score, moving = _stream()
        label[150:end] = 1
        score[153:] = 0.9
        moving[:] = False
        return t, label, score, moving

    near = _report([stream(199)])
    assert (near.n_detected, near.n_unreleased, near.n_release_censored) == (1, 0, 1)
    far = _report([stream(196)])
    assert (far.n_detected, far.n_unreleased, far.n_release_censored) == (1, 1, 0)
    assert near.to_dict()["n_release_censored"] == 1


def test_false_alarms_per_hour_of_nominal_time():
    t, label, score, moving = _detected_stream()
    score[150:160] = 0.9
    moving[150:165] = False
    report = _report([(t, label, score, moving)])
    assert report.n_false_alarms == 1
    # 150 samples labelled 0, minus those within 1 s of the event ([4.0 s, 11.0 s) -> 20 of them).
    assert report.nominal_hours == pytest.approx(130 * DT / 3600)
    assert report.false_alarms_per_hour == pytest.approx(3600 / 13)


def test_an_alarm_just_before_the_onset_is_not_a_false_alarm():
    t, label, score, moving = _stream()
    label[50:100] = 1
    score[45:100] = 0.9
    moving[45:100] = False
    report = _report([(t, label, score, moving)])
    assert report.n_false_alarms == 0
    assert report.detection_delay_s.values == pytest.approx((0.0,))


def test_undefined_labels_are_neither_nominal_nor_scored():
    t, label, score, moving = _stream(100)
    label[:50] = -1
    score[:50] = 0.9  # a "false alarm" while undefined does not count
    moving[:50] = False
    report = _report([(t, label, score, moving)])
    assert report.n_false_alarms == 0
    assert report.nominal_hours == pytest.approx(50 * DT / 3600)
    assert report.brier == pytest.approx(0.01)  # only the 50 defined samples, score 0.1 vs 0


def test_events_merge_short_gaps_and_ignore_transients():
    t = np.arange(100) * DT
    label = np.zeros(100, dtype=np.int8)
    label[10:30] = 1
    label[34:50] = 1  # 0.5 s gap: same event
    label[70:73] = 1  # 0.3 s: a transient
    assert events(label, t, merge_gap_s=1.0) == [(10, 50), (70, 73)]
    assert events(label, t, merge_gap_s=0.2) == [(10, 30), (34, 50), (70, 73)]
    score = np.where(label == 1, 0.9, 0.1)
    report = _report([(t, label, score, np.ones(100, dtype=bool))], min_event_s=1.0)
    assert report.n_events == 1


def test_roc_and_auc_by_hand():
    fpr, tpr, thresholds, auc = roc_curve(np.array([0.1, 0.4, 0.35, 0.8]), np.array([0, 0, 1, 1], dtype=bool))
    np.testing.assert_allclose(thresholds, [np.inf, 0.8, 0.4, 0.35, 0.1])
    np.testing.assert_allclose(tpr, [0, 0.5, 0.5, 1.0, 1.0])
    np.testing.assert_allclose(fpr, [0, 0, 0.5, 0.5, 1.0])
    assert auc == pytest.approx(0.75)  # 3 of 4 positive-negative pairs ordered correctly
    assert roc_curve(np.array([0.5, 0.5]), np.array([False, True]))[3] == pytest.approx(
        0.5
    )  # ties count half
    assert math.isnan(roc_curve(np.array([0.2, 0.3]), np.array([True, True]))[3])


def test_brier_score_by_hand_and_only_for_probabilities():
    t, label, score, moving = _stream(4)
    label[:] = [0, 1, 1, 0]
    score[:] = [0.2, 0.6, 1.0, 0.0]
    assert _report([(t, label, score, moving)]).brier == pytest.approx((0.04 + 0.16 + 0 + 0) / 4)
    assert math.isnan(_report([(t, label, score * 3, moving)]).brier)
    assert math.isnan(_report([(t, label, score, moving)], probabilistic=False).brier)


def test_bad_streams_are_rejected():
    t, label, score, moving = _stream(10)
    with pytest.raises(ValueError, match="uniformly sampled"):
        _report([(np.r_[t[:5], t[5:] + 0.05], label, score, moving)])
    with pytest.raises(ValueError, match="labels"):
        _report([(t, label + 2, score, moving)])
    with pytest.raises(ValueError, match="NaN"):
        _report([(t, label, np.full(10, np.nan), moving)])
    with pytest.raises(ValueError, match="same episodes"):
        evaluate_traces([t], [score, score], [moving], [label], threshold=0.5)


@pytest.mark.parametrize(
    ("setting", "value"),
    [("threshold", math.nan), ("hold_s", -0.1), ("deadline_s", 0.0), ("merge_gap_s", math.inf)],
)
def test_bad_settings_are_rejected_naming_the_setting_and_the_value(setting, value):
    t, label, score, moving = _stream(10)
    with pytest.raises(ValueError, match=rf"EvaluationSettings\.{setting} must .*, got {value}"):
        _report([(t, label, score, moving)], **{setting: value})


def _episodes(seeds, rate_hz=100.0):
    return [Episode.from_trace(paper_like_trace(np.random.default_rng(s), rate_hz=rate_hz)) for s in seeds]


def test_evaluate_runs_a_detector_over_episodes():
    report = evaluate(NaiveBayesEntrapmentDetector(), _episodes(range(3)))
    assert report.n_episodes == 3 and report.n_events == 3 and report.n_missed == 0
    assert report.detection_delay_s.median <= 1.5
    assert report.score_release_delay_s.max <= 1.0
    # The default (sim-fitted) model stays calibrated on these paper-like traces too.
    assert report.auc > 0.99 and report.brier < 0.015
    assert report.n_false_alarms == 0
    literal = evaluate(
        NaiveBayesEntrapmentDetector(recursion="paper", probability_floor=0.0), _episodes(range(3))
    )
    assert literal.n_missed == 3
    assert set(report.to_dict()) >= {"false_alarms_per_hour", "auc", "brier", "detection_delay_s"}


def test_evaluate_uses_the_detectors_threshold_and_checks_its_rate():
    report = evaluate(CusumDetector(), _episodes([0]))
    assert report.threshold == CusumDetector().default_threshold
    assert math.isnan(report.brier)
    with pytest.raises(ValueError, match="update_interval_s"):
        evaluate(NaiveBayesEntrapmentDetector(update_interval_s=0.02), _episodes([0]))


def test_episode_validation():
    trace = paper_like_trace(np.random.default_rng(0))
    with pytest.raises(ValueError, match="missing keys"):
        Episode.from_trace({"t": trace["t"]})
    with pytest.raises(ValueError, match="v_measured"):
        Episode(
            trace["t"],
            trace["v_assumed"],
            trace["w_assumed"],
            trace["v_measured"][:-1],
            trace["w_measured"],
            trace["entrapped_truth"],
        )
    with pytest.raises(ValueError, match="increasing"):
        Episode(
            trace["t"][::-1],
            trace["v_assumed"],
            trace["w_assumed"],
            trace["v_measured"],
            trace["w_measured"],
            trace["entrapped_truth"],
        )
