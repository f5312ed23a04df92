"""Fitting a model: the paper's preprocessing, counts per class, labelled samples, errors by class."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from detector import (
    AUTHORS_WEIGHT,
    PAPER_MIN_DIVERGED_Q,
    Gaussian,
    HalfGaussian,
    NaiveBayesEntrapmentDetector,
    divergence_features,
    entrapment_truth,
    fit_labelled,
    fit_model,
    paper_like_trace,
)

seeds = st.integers(min_value=0, max_value=2**32 - 1)


@settings(max_examples=25, deadline=None)
@given(
    mu=st.floats(min_value=0.2, max_value=0.6),
    var=st.floats(min_value=1e-4, max_value=0.02),
    floor=st.floats(min_value=0.0, max_value=0.15),
    seed=seeds,
)
def test_fit_model_drops_low_diverged_samples_and_reports_counts(mu, var, floor, seed):
    rng = np.random.default_rng(seed)
    diverged = np.abs(rng.normal(mu, np.sqrt(var), 5000))
    consistent = np.abs(rng.normal(0.0, 0.2, 3000))
    moving = np.abs(rng.normal(0.25, 0.15, 4000))
    stopped = np.abs(rng.normal(0.0, 0.01, 2000))
    report = fit_model(diverged, consistent, moving, stopped, min_diverged_q=floor)
    kept = diverged[diverged > floor] if floor > 0 else diverged
    assert report.n_diverged == kept.size
    assert report.n_diverged_dropped == diverged.size - kept.size
    assert (report.n_consistent, report.n_moving, report.n_stopped) == (3000, 4000, 2000)
    assert report.model.diverged == Gaussian.fit(kept)
    assert report.model.consistent == HalfGaussian.fit(consistent)
    assert report.model.moving == Gaussian.fit(moving)
    assert report.model.stopped == HalfGaussian.fit(stopped)


def test_paper_preprocessing_is_the_default():
    assert PAPER_MIN_DIVERGED_Q == 0.075
    report = fit_model([0.05, 0.07, 0.4, 0.5], [0.1, 0.2], [0.2, 0.3], [0.01, 0.02])
    assert report.n_diverged_dropped == 2
    assert report.model.diverged.mean == pytest.approx(0.45)
    assert report.model.weight == AUTHORS_WEIGHT


def test_fit_errors_name_the_class():
    with pytest.raises(ValueError, match="q_diverged"):
        fit_model([0.01, 0.02], [0.1, 0.2], [0.2, 0.3], [0.01, 0.02])  # all dropped
    with pytest.raises(ValueError, match="speed_stopped"):
        fit_model([0.3, 0.4], [0.1, 0.2], [0.2, 0.3], [-0.01, 0.02])
    with pytest.raises(ValueError, match="q_consistent"):
        fit_model([0.3, 0.4], [0.1, np.nan], [0.2, 0.3], [0.01, 0.02])


def test_fit_labelled_uses_tri_state_labels():
    q = np.array([0.4, 0.5, 0.1, 0.2, 0.9])
    speed = np.array([0.0, 0.01, 0.25, 0.3, 5.0])
    report = fit_labelled(q, speed, diverged=[1, 1, 0, 0, -1], moving=[0, 0, 1, 1, -1])
    assert report.model.diverged == Gaussian.fit([0.4, 0.5])
    assert report.model.stopped == HalfGaussian.fit([0.0, 0.01])
    with pytest.raises(ValueError, match="moving labels"):
        fit_labelled(q, speed, diverged=[1, 1, 0, 0, 0], moving=[0, 0, 2, 1, 1])
    with pytest.raises(ValueError, match="diverged has shape"):
        fit_labelled(q, speed, diverged=[1, 0], moving=[0, 0, 1, 1, 1])


def test_a_model_fitted_on_labelled_traces_detects_their_entrapments():
    # Wheels at the commanded speed while stuck (Q ~ 0.25): the paper's model misses this,
    # a model fitted on criterion-labelled data does not.
    rng = np.random.default_rng(21)
    q, speed, label = [], [], []
    for _ in range(4):
        trace = paper_like_trace(rng, stuck_wheel_speed_mps=0.25)
        qq, ss = divergence_features(
            *(trace[k] for k in ("v_assumed", "w_assumed", "v_measured", "w_measured"))
        )
        q.append(qq)
        speed.append(ss)
        label.append(
            entrapment_truth(trace["v_assumed"], trace["w_assumed"], trace["v_true"], trace["w_true"])
        )
    label = np.concatenate(label)
    report = fit_labelled(np.concatenate(q), np.concatenate(speed), diverged=label, moving=1 - label)
    test = paper_like_trace(rng, stuck_wheel_speed_mps=0.25)
    detector = NaiveBayesEntrapmentDetector(report.model)
    p = np.array(
        [
            float(
                detector.update(
                    *(test[k][i] for k in ("v_assumed", "w_assumed", "v_measured", "w_measured"))
                ).score
            )
            for i in range(test["t"].size)
        ]
    )
    truth = test["entrapped_truth"]
    assert (p[truth] > 0.5).mean() > 0.95
    assert (p[~truth] < 0.5).mean() > 0.99
