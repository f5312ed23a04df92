"""The synthetic trace generator: schema, determinism and the stated noise model."""

from __future__ import annotations

import numpy as np
import pytest

from detector import TRACE_KEYS, Segment, TraceNoise, driving_trace, paper_like_trace, synthetic_trace
from detector.features import divergence_features


def test_trace_has_the_log_schema():
    trace = paper_like_trace(np.random.default_rng(0))
    assert tuple(trace) == TRACE_KEYS
    n = 1500
    assert trace["t"].shape == (n,) and trace["entrapped_truth"].dtype == bool
    for key in TRACE_KEYS[1:-1]:
        assert trace[key].shape == (n, 3)
    np.testing.assert_allclose(np.diff(trace["t"]), 0.01)


def test_same_seed_same_bits_and_different_seeds_differ():
    a, b = paper_like_trace(np.random.default_rng(3)), paper_like_trace(np.random.default_rng(3))
    c = paper_like_trace(np.random.default_rng(4))
    for key in TRACE_KEYS:
        assert a[key].tobytes() == b[key].tobytes()
    assert not np.array_equal(a["v_measured"], c["v_measured"])


def test_entrapment_follows_the_paper_experiment():
    trace = paper_like_trace(np.random.default_rng(1))
    stuck = np.flatnonzero(trace["entrapped_truth"])
    assert 600 <= stuck[0] <= 650  # after the body has decelerated
    assert 1100 <= stuck[-1] <= 1110  # freed at step 1100
    q, speed = divergence_features(
        *(trace[k] for k in ("v_assumed", "w_assumed", "v_measured", "w_measured"))
    )
    assert np.mean(speed[:600]) == pytest.approx(0.25 * 0.97, abs=0.01)
    assert np.mean(q[700:1100]) == pytest.approx(0.42, abs=0.02)  # the paper's diverged mean Q


def test_stopped_speed_noise_matches_the_papers_stopped_model():
    noise = TraceNoise(stuck_jitter_std_mps=0.0)
    trace = synthetic_trace(np.random.default_rng(2), [Segment(20_000, 0.4, 0.0)], noise=noise)
    _, speed = divergence_features(
        *(trace[k] for k in ("v_assumed", "w_assumed", "v_measured", "w_measured"))
    )
    # Half-normal fit by mirroring: mean(|v_m|^2) = 3 sigma^2 ~ the paper's 0.000137.
    assert np.mean(speed**2) == pytest.approx(3 * 0.0068**2, rel=0.03)


def test_driving_trace_is_never_entrapped():
    assert not driving_trace(np.random.default_rng(5), 3000)["entrapped_truth"].any()


def test_bad_arguments_are_rejected():
    with pytest.raises(ValueError, match="rng"):
        paper_like_trace(0)
    with pytest.raises(ValueError, match="Segment.steps"):
        Segment(0, 0.25, 0.25)
    with pytest.raises(ValueError, match="body_time_constant_s"):
        TraceNoise(body_time_constant_s=0.0)
    with pytest.raises(ValueError, match="segments"):
        synthetic_trace(np.random.default_rng(0), [])
