"""Baselines: hand-checked streams, batches, input and configuration checks."""

from __future__ import annotations

import numpy as np
import pytest

from detector import (
    AUTHORS_MODEL,
    AuthorsClampedDetector,
    CusumDetector,
    SlipRatioDetector,
)

ZERO = np.zeros(3)


def _x(v):
    return np.array([v, 0.0, 0.0])


def test_slip_ratio_over_the_window():
    detector = SlipRatioDetector(window_s=0.1, update_interval_s=0.01)  # 10 samples
    for _ in range(15):
        estimate = detector.update(_x(0.5), ZERO, _x(0.2), ZERO)
    assert float(estimate.score) == pytest.approx(0.6)
    for _ in range(5):  # half the window now shows full progress
        estimate = detector.update(_x(0.5), ZERO, _x(0.5), ZERO)
    assert float(estimate.score) == pytest.approx(1 - (5 * 0.2 + 5 * 0.5) / (10 * 0.5))


def test_slip_ratio_is_zero_without_drive_and_never_negative():
    parked = SlipRatioDetector()
    assert float(parked.update(ZERO, ZERO, _x(0.001), ZERO).score) == 0.0
    towed = SlipRatioDetector()
    for _ in range(100):
        estimate = towed.update(_x(0.1), ZERO, _x(0.3), ZERO)
    assert float(estimate.score) == 0.0


def test_slip_ratio_flags_a_stuck_rover_at_the_mer_limit():
    detector = SlipRatioDetector()
    assert detector.default_threshold == 0.4
    for _ in range(100):
        estimate = detector.update(_x(0.25), ZERO, _x(0.01), ZERO)
    assert float(estimate.score) == pytest.approx(0.96)
    assert not estimate.moving


def test_cusum_accumulates_excess_divergence_per_second_and_is_capped():
    detector = CusumDetector(reference_q=0.1, default_threshold=0.5, update_interval_s=0.1)
    scores = [float(detector.update(_x(0.4), ZERO, ZERO, ZERO).score) for _ in range(5)]
    np.testing.assert_allclose(scores, [0.03, 0.06, 0.09, 0.12, 0.15])
    for _ in range(100):
        score = float(detector.update(_x(0.4), ZERO, ZERO, ZERO).score)
    assert score == pytest.approx(1.0)  # twice the threshold
    for _ in range(3):
        score = float(detector.update(_x(0.05), ZERO, _x(0.05), ZERO).score)
    assert score == pytest.approx(1.0 - 3 * 0.1 * 0.1)


def test_authors_detector_smooths_with_a_decaying_window_before_computing_q():
    detector = AuthorsClampedDetector(decay=0.5, window=3)
    step = [float(detector.update(ZERO, ZERO, _x(v), ZERO).q) for v in (0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0)]
    # Weights 1, 0.5, 0.25 over the last 3 samples (newest first).
    expected = [0.0, 0.0, 0.0, 1 / 1.75, 1.5 / 1.75, 1.0, 1.0]
    np.testing.assert_allclose(step, expected)
    warm = AuthorsClampedDetector(decay=0.5, window=3)
    # While the window fills only the samples held are weighted.
    np.testing.assert_allclose(
        [float(warm.update(ZERO, ZERO, _x(v), ZERO).q) for v in (1.0, 0.0)], [1.0, 0.5 / 1.5]
    )


def test_authors_detector_uses_their_model_and_the_clamped_recursion():
    detector = AuthorsClampedDetector()
    assert detector.detector.model is AUTHORS_MODEL
    assert detector.detector.recursion == "paper"
    assert detector.detector.probability_floor == 1e-4
    for _ in range(300):
        estimate = detector.update(_x(0.25), ZERO, _x(0.25), ZERO)
    assert 1e-4 <= float(estimate.p_diverged) < 0.01


@pytest.mark.parametrize("make", [SlipRatioDetector, CusumDetector, AuthorsClampedDetector])
def test_baseline_batch_equals_single_rovers(make):
    rng = np.random.default_rng(1)
    va, wa, vm, wm = (rng.normal(0.2, 0.2, (60, 3, 3)) for _ in range(4))
    batch, singles = make(), [make() for _ in range(3)]
    for k in range(60):
        estimate = batch.update(va[k], wa[k], vm[k], wm[k])
        for j, single in enumerate(singles):
            one = single.update(va[k, j], wa[k, j], vm[k, j], wm[k, j])
            np.testing.assert_allclose(one.score, estimate.score[j], rtol=1e-12, atol=1e-300)


@pytest.mark.parametrize("make", [SlipRatioDetector, CusumDetector, AuthorsClampedDetector])
def test_baselines_reject_bad_input_by_name_and_restart_selected_rovers(make):
    detector = make()
    good = [np.full((2, 3), 0.1) for _ in range(4)]
    detector.update(*good)
    bad = [a.copy() for a in good]
    bad[3][1, 2] = np.nan
    with pytest.raises(ValueError, match="w_measured"):
        detector.update(*bad)
    with pytest.raises(ValueError, match="batch shape"):
        detector.update(*(a[:1] for a in good))
    detector.reset(1)
    detector.update(*good)
    with pytest.raises(ValueError, match="does not index"):
        detector.reset(5)


@pytest.mark.parametrize(
    ("make", "name"),
    [
        (lambda: SlipRatioDetector(window_s=0), "window_s"),
        (lambda: CusumDetector(reference_q=-1), "reference_q"),
        (lambda: CusumDetector(weight=[[1, 1], [0, 1]]), "symmetric"),
        (lambda: AuthorsClampedDetector(decay=1.0), "decay"),
        (lambda: AuthorsClampedDetector(window=0), "window"),
    ],
)
def test_baseline_configuration_is_checked(make, name):
    with pytest.raises(ValueError, match=name):
        make()
