"""Windows of updates: ``update_window`` over T samples equals T calls of ``update``, detector and alarm."""

from __future__ import annotations

import numpy as np
import pytest

from detector import EntrapmentAlarm, NaiveBayesEntrapmentDetector
from detector.alarm import AlarmTrace
from tests.detector.stream_helpers import TWISTS

FIELDS = ("q", "speed_mps", "p_diverged", "p_stationary", "p_entrapped")
# Window lengths of one run: windows start and end at arbitrary samples.
WINDOWS = (10, 3, 1, 25, 40, 7, 10)


def _streams(rng: np.random.Generator, steps: int, shape: tuple[int, ...]) -> list[np.ndarray]:
    """Driving, stalling and slipping mixed, so both filters swing through their whole range."""
    stuck = (np.arange(steps) // 20) % 3 == 1
    va = np.zeros((steps, *shape, 3))
    vm = np.zeros((steps, *shape, 3))
    va[..., 0] = 0.25
    vm[..., 0] = np.where(stuck, 0.0, 0.25).reshape(steps, *(1,) * len(shape))
    va += rng.normal(0.0, 0.02, va.shape)
    vm += rng.normal(0.0, 0.01, vm.shape)
    return [va, rng.normal(0.0, 0.05, va.shape), vm, rng.normal(0.0, 0.05, va.shape)]


def _by_windows(arrays: list[np.ndarray], windows=WINDOWS):
    start = 0
    for steps in windows:
        yield [a[start : start + steps] for a in arrays]
        start += steps


@pytest.mark.parametrize("recursion", ["hmm", "paper"])
@pytest.mark.parametrize("shape", [(), (1,), (2,), (2, 3), (40,)])
def test_detector_windows_equal_single_updates(recursion, shape):
    # Up to 4 rovers and 64 samples (rovers x steps) take the float path, larger ones the array path:
    # for (2,) the 40-sample window takes the array path and the single updates the float one.
    arrays = _streams(np.random.default_rng(3), sum(WINDOWS), shape)
    ticks = NaiveBayesEntrapmentDetector(recursion=recursion)
    windows = NaiveBayesEntrapmentDetector(recursion=recursion)
    k = 0
    for chunk in _by_windows(arrays):
        window = windows.update_window(*chunk)
        for j in range(len(chunk[0])):
            estimate = ticks.update(*(a[k + j] for a in arrays))
            for field in FIELDS:
                got, expected = getattr(window, field)[j], getattr(estimate, field)
                assert got.shape == shape
                np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-300, err_msg=field)
            np.testing.assert_array_equal(window.status[j], estimate.status)
        k += len(chunk[0])
    # Both end in the same state, so they keep agreeing sample by sample.
    after = [a[:1] for a in _streams(np.random.default_rng(4), 1, shape)]
    np.testing.assert_allclose(
        windows.update_window(*after).p_entrapped[0],
        ticks.update(*(a[0] for a in after)).p_entrapped,
        rtol=1e-12,
    )
    assert windows.batch_shape == ticks.batch_shape == shape


def test_detector_windows_of_a_batch_are_bit_identical_to_windows_of_single_rovers():
    # Windows of a few samples, like the env's (10 ticks of a few rovers): both take the float path.
    # (Across paths the results agree to rounding only, as the test above checks.)
    windows = (10, 3, 1, 7, 10)
    arrays = _streams(np.random.default_rng(5), sum(windows), (3,))
    batch = NaiveBayesEntrapmentDetector()
    singles = [NaiveBayesEntrapmentDetector() for _ in range(3)]
    for chunk in _by_windows(arrays, windows):
        window = batch.update_window(*chunk)
        for i, single in enumerate(singles):
            one = single.update_window(*(a[:, i : i + 1] for a in chunk))
            assert one.p_entrapped[:, 0].tobytes() == window.p_entrapped[:, i].tobytes()


def test_detector_window_estimates_are_read_only_and_the_state_is_not_shared():
    arrays = _streams(np.random.default_rng(6), 10, (2,))
    detector = NaiveBayesEntrapmentDetector()
    window = detector.update_window(*arrays)
    kept = window.p_entrapped.copy()
    detector.update_window(*arrays)
    np.testing.assert_array_equal(window.p_entrapped, kept)
    for field in FIELDS:
        with pytest.raises(ValueError, match="read-only"):
            getattr(window, field)[0, 0] = 0.5


@pytest.mark.parametrize("argument", range(4))
def test_a_rejected_window_names_the_argument_and_leaves_the_state_unchanged(argument):
    arrays = _streams(np.random.default_rng(7), 12, (2,))
    detector, twin = NaiveBayesEntrapmentDetector(), NaiveBayesEntrapmentDetector()
    detector.update_window(*(a[:5] for a in arrays))
    twin.update_window(*(a[:5] for a in arrays))
    corrupted = [a[5:].copy() for a in arrays]
    corrupted[argument][4, 1, 2] = np.nan
    with pytest.raises(ValueError, match=TWISTS[argument]):
        detector.update_window(*corrupted)
    np.testing.assert_array_equal(
        detector.update_window(*(a[5:] for a in arrays)).p_entrapped,
        twin.update_window(*(a[5:] for a in arrays)).p_entrapped,
    )


def test_a_rejected_first_window_leaves_no_state_and_bad_shapes_are_named():
    arrays = _streams(np.random.default_rng(8), 6, (2,))
    detector = NaiveBayesEntrapmentDetector()
    bad = [a.copy() for a in arrays]
    bad[2][0] = np.inf
    with pytest.raises(ValueError, match="v_measured"):
        detector.update_window(*bad)
    assert detector.batch_shape is None
    with pytest.raises(ValueError, match=r"v_assumed must have shape \(T, \.\.\., 3\)"):
        detector.update_window(*(a[0, 0] for a in arrays))
    with pytest.raises(ValueError, match="T >= 1"):
        detector.update_window(*(a[:0] for a in arrays))
    with pytest.raises(ValueError, match="w_measured"):
        detector.update_window(*arrays[:3], arrays[3][:, :1])
    detector.update_window(*arrays)
    with pytest.raises(ValueError, match=r"batch shape \(2,\)"):
        detector.update_window(*(a[:, :1] for a in arrays))


def _alarm_run(alarm: EntrapmentAlarm, scores: np.ndarray, moving: np.ndarray):
    raised, rising, falling = [], [], []
    for s, m in zip(scores, moving, strict=True):
        raised.append(alarm.update(s, m))
        rising.append(alarm.rising_edge)
        falling.append(alarm.falling_edge)
    return np.array(raised), np.array(rising), np.array(falling)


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
    raised, rising, falling = _alarm_run(EntrapmentAlarm(**alarm_args), scores, moving)
    assert rising.any() and falling.any()  # the streams exercise both edges
    windowed = EntrapmentAlarm(**alarm_args)
    traces = [windowed.update_window(s, m) for s, m in _by_windows([scores, moving], windows)]
    assert all(isinstance(t, AlarmTrace) for t in traces)
    np.testing.assert_array_equal(np.concatenate([t.raised for t in traces]), raised)
    np.testing.assert_array_equal(np.concatenate([t.rising_edge for t in traces]), rising)
    np.testing.assert_array_equal(np.concatenate([t.falling_edge for t in traces]), falling)
    # The state after the windows is the state after the updates.
    np.testing.assert_array_equal(windowed.raised, raised[-1])
    np.testing.assert_array_equal(windowed.rising_edge, rising[-1])
    single = EntrapmentAlarm(**alarm_args)
    _alarm_run(single, scores, moving)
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
