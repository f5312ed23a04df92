"""EntrapmentAlarm: hold, latch, release, edges, batching, and windows of updates."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from detector import EntrapmentAlarm, NaiveBayesEntrapmentDetector
from detector.alarm import AlarmTrace
from tests.detector.stream_helpers import WINDOWS, by_windows


def _run(alarm, scores, moving):
    raised, rising, falling = [], [], []
    for s, m in zip(scores, moving, strict=True):
        raised.append(alarm.update(np.array(s, dtype=float), np.array(m, dtype=bool)))
        rising.append(alarm.rising_edge)
        falling.append(alarm.falling_edge)
    return np.array(raised), np.array(rising), np.array(falling)


def test_raises_exactly_when_the_score_has_stayed_above_for_the_hold_time():
    alarm = EntrapmentAlarm(threshold=0.5, hold_s=0.05, release_hold_s=0.0, update_interval_s=0.01)
    scores = [0.1, 0.9, 0.9, 0.9, 0.9, 0.9, 0.9, 0.9]
    raised, rising, _ = _run(alarm, scores, [False] * len(scores))
    # Above from index 1; 0.05 s later is index 6.
    assert raised.tolist() == [False] * 6 + [True] * 2
    assert rising.tolist() == [False] * 6 + [True, False]


def test_a_dip_below_the_threshold_restarts_the_hold():
    alarm = EntrapmentAlarm(threshold=0.5, hold_s=0.03, update_interval_s=0.01)
    scores = [0.9, 0.9, 0.9, 0.2, 0.9, 0.9, 0.9, 0.9]
    raised, _, _ = _run(alarm, scores, [False] * len(scores))
    assert raised.tolist() == [False] * 7 + [True]


def test_latches_while_stopped_and_releases_after_moving_for_the_release_hold():
    alarm = EntrapmentAlarm(threshold=0.5, hold_s=0.0, release_hold_s=0.02, update_interval_s=0.01)
    scores = [0.9, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1]
    moving = [False, False, False, True, False, True, True, True]
    raised, _, falling = _run(alarm, scores, moving)
    # Score low from index 1 but the rover stays put: latched. Moving 3 updates in a row from index 5.
    assert raised.tolist() == [True] * 7 + [False]
    assert falling.tolist() == [False] * 7 + [True]


def test_never_releases_while_the_score_stays_above_the_threshold():
    alarm = EntrapmentAlarm(threshold=0.2, hold_s=0.0, release_hold_s=0.0)
    raised, _, _ = _run(alarm, [0.9, 0.3, 0.3], [False, True, True])
    assert raised.tolist() == [True, True, True]


def test_rovers_in_a_batch_are_independent():
    alarm = EntrapmentAlarm(hold_s=0.01, release_hold_s=0.0, update_interval_s=0.01)
    scores = [[0.9, 0.1], [0.9, 0.9], [0.1, 0.9]]
    moving = [[False, False], [False, False], [True, False]]
    raised, rising, _ = _run(alarm, scores, moving)
    assert raised.tolist() == [[False, False], [True, False], [False, True]]
    assert rising.tolist() == [[False, False], [True, False], [False, True]]


def test_takes_a_detector_estimate_directly():
    detector = NaiveBayesEntrapmentDetector()
    alarm = EntrapmentAlarm(hold_s=0.0)
    stuck = (np.array([[0.42, 0, 0]]), np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((1, 3)))
    for _ in range(20):
        raised = alarm.update(detector.update(*stuck))
    assert raised.tolist() == [True]


def test_hold_is_counted_in_updates_so_it_scales_with_the_rate():
    assert EntrapmentAlarm(hold_s=0.5, update_interval_s=0.01).hold_ticks == 51
    assert EntrapmentAlarm(hold_s=0.5, update_interval_s=0.02).hold_ticks == 26
    assert EntrapmentAlarm(hold_s=0.0).hold_ticks == 1


def test_reset_clears_selected_rovers_or_everything():
    alarm = EntrapmentAlarm(hold_s=0.0)
    alarm.update(np.array([0.9, 0.9]), np.array([False, False]))
    alarm.reset(np.array([True, False]))
    assert alarm.raised.tolist() == [False, True]
    alarm.reset()
    assert alarm.batch_shape is None
    alarm.update(np.array([0.1, 0.1, 0.1]), np.zeros(3, dtype=bool))


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"threshold": float("nan")}, "threshold"),
        ({"hold_s": -0.1}, "hold_s"),
        ({"release_hold_s": float("inf")}, "release_hold_s"),
        ({"update_interval_s": 0.0}, "update_interval_s"),
    ],
)
def test_bad_configuration_is_rejected(kwargs, name):
    with pytest.raises(ValueError, match=name):
        EntrapmentAlarm(**kwargs)


def test_bad_updates_are_rejected():
    alarm = EntrapmentAlarm()
    with pytest.raises(ValueError, match="moving is required"):
        alarm.update(np.array([0.3]))
    with pytest.raises(ValueError, match="moving is required"):
        alarm.update(SimpleNamespace(score=np.array([0.3])))  # an estimate without moving flags
    with pytest.raises(ValueError, match="boolean"):
        alarm.update(np.array([0.3]), np.array([1.0]))
    with pytest.raises(ValueError, match="shape"):
        alarm.update(np.array([0.3, 0.4]), np.array([True]))
    with pytest.raises(ValueError, match="NaN"):
        alarm.update(np.array([np.nan]), np.array([True]))
    alarm.update(np.array([0.3]), np.array([True]))
    with pytest.raises(ValueError, match="batch shape"):
        alarm.update(np.array([0.3, 0.3]), np.array([True, True]))
    with pytest.raises(ValueError, match="before its first update"):
        _ = EntrapmentAlarm().raised


# -- windows: update_window over T updates equals T calls of update -------------------


@pytest.mark.parametrize("n", [1, 3, 40])  # windows of more than 32 updates are vectorised, others loop
@pytest.mark.parametrize("seed", range(6))
def test_alarm_windows_equal_single_updates(n, seed):
    rng = np.random.default_rng(seed)
    alarm_args = {"hold_s": float(rng.uniform(0, 0.08)), "release_hold_s": float(rng.uniform(0, 0.08))}
    windows = WINDOWS * 4
    steps = sum(windows)
    # Long runs above and below the threshold, moving and not, in random alternation.
    scores = np.repeat(rng.uniform(0.0, 1.0, (steps // 4 + 1, n)), 4, axis=0)[:steps]
    moving = np.repeat(rng.uniform(0.0, 1.0, (steps // 3 + 1, n)) < 0.4, 3, axis=0)[:steps]
    raised, rising, falling = _run(EntrapmentAlarm(**alarm_args), scores, moving)
    assert rising.any() and falling.any()  # the streams exercise both edges
    windowed = EntrapmentAlarm(**alarm_args)
    traces = [windowed.update_window(s, m) for s, m in by_windows([scores, moving], windows)]
    assert all(isinstance(t, AlarmTrace) for t in traces)
    np.testing.assert_array_equal(np.concatenate([t.raised for t in traces]), raised)
    np.testing.assert_array_equal(np.concatenate([t.rising_edge for t in traces]), rising)
    np.testing.assert_array_equal(np.concatenate([t.falling_edge for t in traces]), falling)
    # The state after the windows is the state after the updates.
    np.testing.assert_array_equal(windowed.raised, raised[-1])
    np.testing.assert_array_equal(windowed.rising_edge, rising[-1])
    single = EntrapmentAlarm(**alarm_args)
    _run(single, scores, moving)
    np.testing.assert_array_equal(windowed.update(scores[0], moving[0]), single.update(scores[0], moving[0]))


def test_alarm_window_takes_a_detector_window_and_raises_at_the_right_sample():
    detector = NaiveBayesEntrapmentDetector()
    stuck = [np.zeros((60, 1, 3)) for _ in range(4)]
    stuck[0][..., 0] = 0.42  # wheels turn, the rover does not move
    alarm = EntrapmentAlarm(hold_s=0.1, update_interval_s=0.01)
    trace = alarm.update_window(detector.update_window(*stuck))
    twin, twin_alarm = NaiveBayesEntrapmentDetector(), EntrapmentAlarm(hold_s=0.1, update_interval_s=0.01)
    expected = [twin_alarm.update(twin.update(*(a[k] for a in stuck)))[0] for k in range(60)]
    assert trace.raised[:, 0].tolist() == expected
    assert trace.rising_edge[:, 0].sum() == 1 and trace.raised[-1, 0]


def test_bad_alarm_windows_are_rejected():
    alarm = EntrapmentAlarm()
    with pytest.raises(ValueError, match="moving is required"):
        alarm.update_window(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="boolean"):
        alarm.update_window(np.zeros((3, 2)), np.zeros((3, 2)))
    with pytest.raises(ValueError, match="NaN"):
        alarm.update_window(np.full((3, 2), np.nan), np.zeros((3, 2), dtype=bool))
    with pytest.raises(ValueError, match="T >= 1"):
        alarm.update_window(np.zeros((0, 2)), np.zeros((0, 2), dtype=bool))
    alarm.update_window(np.zeros((3, 2)), np.zeros((3, 2), dtype=bool))
    with pytest.raises(ValueError, match="batch shape"):
        alarm.update_window(np.zeros((3, 4)), np.zeros((3, 4), dtype=bool))
    trace = alarm.update_window(np.zeros((3, 2)), np.zeros((3, 2), dtype=bool))
    with pytest.raises(ValueError, match="read-only"):
        trace.raised[0, 0] = True
