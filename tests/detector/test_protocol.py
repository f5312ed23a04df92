"""The streaming protocol: every detector speaks it, and every reset takes every RoverSelection."""

from __future__ import annotations

import numpy as np
import pytest

from detector import (
    AuthorsClampedDetector,
    CusumDetector,
    EntrapmentAlarm,
    NaiveBayesEntrapmentDetector,
    SlipRatioDetector,
    StreamingDetector,
)
from detector.protocol import Estimate

DETECTORS = [SlipRatioDetector, CusumDetector, AuthorsClampedDetector, NaiveBayesEntrapmentDetector]


@pytest.mark.parametrize(
    "detector",
    [SlipRatioDetector(), CusumDetector(), AuthorsClampedDetector(), NaiveBayesEntrapmentDetector()],
)
def test_every_detector_speaks_the_streaming_protocol(detector):
    assert isinstance(detector, StreamingDetector)
    estimate = detector.update(np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 3)))
    assert estimate.score.shape == (2,) and estimate.moving.shape == (2,)
    assert estimate.moving.dtype == bool
    detector.reset()


def test_a_plain_object_without_update_is_not_a_streaming_detector():
    assert not isinstance(object(), StreamingDetector)


def _inputs(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    """Wheels faster than the body by a random amount, so every detector's state depends on its history."""
    va = rng.normal(0.0, 0.02, (n, 3))
    va[:, 0] += rng.uniform(0.2, 0.5, n)
    vm = rng.normal(0.0, 0.02, (n, 3))
    vm[:, 0] += rng.uniform(0.0, 0.25, n)
    return [va, rng.normal(0.0, 0.05, (n, 3)), vm, rng.normal(0.0, 0.05, (n, 3))]


def _score(estimate: Estimate) -> np.ndarray:
    return np.asarray(estimate.score)


# Each selection restarts rovers 1 and 3 of a batch of 4 (a tuple would index one batch axis each).
SELECTIONS = {
    "list": [1, 3],
    "index array": np.array([1, 3]),
    "mask": np.array([False, True, False, True]),
    "slice": slice(1, 4, 2),
}


@pytest.mark.parametrize("make", DETECTORS)
@pytest.mark.parametrize("selection", SELECTIONS.values(), ids=SELECTIONS.keys())
def test_reset_restarts_exactly_the_selected_rovers(make, selection):
    rng = np.random.default_rng(0)
    history = [_inputs(rng, 4) for _ in range(30)]
    last = _inputs(rng, 4)
    detector, twin, fresh = make(), make(), make()
    for x in history:
        detector.update(*x)
        twin.update(*x)
    detector.reset(selection)
    after = _score(detector.update(*last))
    kept = _score(twin.update(*last))
    restarted = _score(fresh.update(*last))
    np.testing.assert_allclose(after[[1, 3]], restarted[[1, 3]], rtol=1e-12, atol=1e-300)
    np.testing.assert_array_equal(after[[0, 2]], kept[[0, 2]])
    assert not np.allclose(kept[[1, 3]], restarted[[1, 3]])  # the history did matter


@pytest.mark.parametrize("selection", [2, np.int64(2)])
def test_reset_takes_a_single_index(selection):
    alarm = EntrapmentAlarm(hold_s=0.0)
    alarm.update(np.ones(3), np.zeros(3, dtype=bool))
    alarm.reset(selection)
    assert alarm.raised.tolist() == [True, True, False]
