"""Missing reference samples (an outage): the detector skips them, holds its estimate and raises no alarm."""

from __future__ import annotations

import numpy as np
import pytest

from detector import EntrapmentAlarm, NaiveBayesEntrapmentDetector
from detector.baselines import AuthorsClampedDetector
from tests.detector.stream_helpers import by_windows

FIELDS = ("q", "speed_mps", "p_diverged", "p_stationary", "p_entrapped")


def _driving(steps: int, n: int, seed: int) -> list[np.ndarray]:
    """(steps, n, 3) odometry and reference of rovers driving at 0.25 m/s, with sensor-like noise."""
    rng = np.random.default_rng(seed)
    va = np.zeros((steps, n, 3))
    va[..., 0] = 0.25
    vm = va + rng.normal(0.0, 0.01, va.shape)
    wa = rng.normal(0.0, 0.005, va.shape)
    wm = wa + rng.normal(0.0, 0.01, va.shape)
    return [va + rng.normal(0.0, 0.005, va.shape), wa, vm, wm]


def _start_then_outage(n: int = 2) -> tuple[list[np.ndarray], np.ndarray]:
    """Rovers at rest for 1 s, then driving for 2 s while the reference is out and holds its value at rest.

    Returns the twists as a frozen reference reports them and the (T, n) valid mask.
    """
    rng = np.random.default_rng(3)
    steps = 300
    va = np.zeros((steps, n, 3))
    va[100:, :, 0] = 0.25
    vm = rng.normal(0.0, 0.005, va.shape)
    vm[100:] = vm[99]  # the held reading of a still rover
    wa, wm = np.zeros_like(va), np.zeros_like(va)
    valid = np.ones((steps, n), dtype=bool)
    valid[100:] = False
    return [va, wa, vm, wm], valid


def _per_update(detector, twists, valid=None):
    out = [
        detector.update(*(x[k] for x in twists), **({} if valid is None else {"valid": valid[k]}))
        for k in range(twists[0].shape[0])
    ]
    return {f: np.stack([getattr(e, f) for e in out]) for f in FIELDS}


def _per_window(detector, twists, valid=None):
    if valid is None:
        parts = [detector.update_window(*w) for w in by_windows(twists, (10,) * 20)]
    else:
        parts = [detector.update_window(*w[:4], valid=w[4]) for w in by_windows([*twists, valid], (10,) * 20)]
    return {f: np.concatenate([getattr(p, f) for p in parts]) for f in FIELDS}


@pytest.mark.parametrize("n", [2, 8])  # the float path (up to 4 rovers) and the array path
def test_a_mask_with_every_sample_present_gives_the_plain_results_bit_for_bit(n):
    twists = _driving(200, n, seed=n)
    everything = np.ones((200, n), dtype=bool)
    plain = _per_update(NaiveBayesEntrapmentDetector(), twists)
    masked = _per_update(NaiveBayesEntrapmentDetector(), twists, everything)
    windows_plain = _per_window(NaiveBayesEntrapmentDetector(), twists)
    windows_masked = _per_window(NaiveBayesEntrapmentDetector(), twists, everything)
    for f in FIELDS:
        np.testing.assert_array_equal(masked[f], plain[f])
        np.testing.assert_array_equal(windows_masked[f], windows_plain[f])


@pytest.mark.parametrize("n", [2, 8])
def test_missing_samples_hold_the_posteriors_and_leave_the_features_undefined(n):
    twists = _driving(200, n, seed=10 + n)
    valid = np.ones((200, n), dtype=bool)
    valid[50:90, 1] = False
    valid[120:121, 0] = False
    # What a missing sample holds is never read: NaN is fine there.
    for x in twists:
        x[~valid] = np.nan
    masked = _per_update(NaiveBayesEntrapmentDetector(), twists, valid)
    for f in ("q", "speed_mps"):
        assert np.isnan(masked[f][~valid]).all() and np.isfinite(masked[f][valid]).all()
    for f in ("p_diverged", "p_stationary", "p_entrapped"):
        p = masked[f][:, 1]
        assert np.all(p[50:90] == p[49])
    # A rover's later estimates are those of a detector that never saw its missing samples.
    rover_1 = NaiveBayesEntrapmentDetector()
    kept = np.flatnonzero(valid[:, 1])
    alone = _per_update(rover_1, [x[kept][:, 1:2] for x in twists])
    for f in FIELDS:
        np.testing.assert_array_equal(masked[f][kept, 1], alone[f][:, 0])
    # Windows agree with single updates (the two paths differ only in the last bits of exp).
    windows = _per_window(NaiveBayesEntrapmentDetector(), twists, valid)
    for f in FIELDS:
        np.testing.assert_allclose(windows[f], masked[f], rtol=1e-12, atol=0.0, equal_nan=True)


@pytest.mark.parametrize("n", [2, 8])
def test_a_frozen_reference_raises_no_alarm_once_its_samples_are_marked_missing(n):
    twists, valid = _start_then_outage(n)
    alarm_unmasked = EntrapmentAlarm(threshold=0.9, hold_s=0.3)
    unmasked = NaiveBayesEntrapmentDetector().update_window(*twists)
    # The counterfactual: odometry says 0.25 m/s, the held reference says still: "entrapped".
    assert alarm_unmasked.update_window(unmasked).rising_edge.any()
    alarm = EntrapmentAlarm(threshold=0.9, hold_s=0.3)
    masked = NaiveBayesEntrapmentDetector().update_window(*twists, valid=valid)
    assert not alarm.update_window(masked).raised.any()
    assert np.all(masked.p_entrapped[100:] == masked.p_entrapped[99])


def test_the_mask_is_checked_naming_it():
    detector = NaiveBayesEntrapmentDetector()
    twists = [x[0] for x in _driving(1, 2, seed=0)]
    with pytest.raises(ValueError, match=r"valid must be None or a boolean array of shape \(2,\)"):
        detector.update(*twists, valid=np.ones(3, dtype=bool))
    with pytest.raises(ValueError, match="valid must be None or a boolean array"):
        detector.update(*twists, valid=np.ones(2))
    with pytest.raises(ValueError, match="v_measured must contain only finite values"):
        bad = twists[2].copy()
        bad[0, 0] = np.nan
        detector.update(twists[0], twists[1], bad, twists[3], valid=np.array([True, False]))
    assert detector.batch_shape is None  # rejected first updates fix nothing


def test_the_authors_detector_holds_through_missing_samples():
    # Stuck for 1 s (wheels spinning at 0.45 m/s, the authors' model's divergence, reference still), then
    # driving freely; rover 0's reference is out over the first 0.6 s of the free driving, which the
    # plain detector sees as the divergence ending.
    twists = _driving(200, 2, seed=4)
    twists[0][:100, :, 0] = 0.45
    twists[2][:100] = np.random.default_rng(5).normal(0.0, 0.005, (100, 2, 3))
    valid = np.ones((200, 2), dtype=bool)
    valid[100:160, 0] = False
    holding = [x.copy() for x in twists]
    for x in holding:
        x[~valid] = np.nan
    masked, plain, present = AuthorsClampedDetector(), AuthorsClampedDetector(), AuthorsClampedDetector()
    rows = []
    for k in range(200):
        rows.append(
            (
                masked.update(*(x[k] for x in holding), valid=valid[k]).p_diverged,
                plain.update(*(x[k] for x in twists)).p_diverged,
                present.update(*(x[k] for x in twists), valid=np.ones(2, dtype=bool)).p_diverged,
            )
        )
    p_masked, p_plain, p_present = (np.array(r) for r in zip(*rows, strict=True))
    assert p_masked[99, 0] > 0.9 and np.all(p_masked[100:160, 0] == p_masked[99, 0])
    assert p_plain[159, 0] < 0.1  # what holding prevents: the plain detector saw the divergence end
    np.testing.assert_array_equal(p_masked[:100], p_plain[:100])  # nothing changes before the outage
    np.testing.assert_array_equal(p_masked[:, 1], p_plain[:, 1])  # nor for the other rover
    np.testing.assert_array_equal(p_present, p_plain)  # a mask of present samples changes nothing
