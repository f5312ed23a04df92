"""The reference features: Q and |v_m| by hand, shapes, the weight R, and errors by name."""

from __future__ import annotations

import math

import numpy as np
import pytest

from detector import AUTHORS_WEIGHT, divergence_features

VA, WA, VM, WM = [0.3, 0.0, 0.01], [0.0, 0.0, 0.1], [0.1, 0.02, 0.0], [0.01, 0.0, 0.05]


def test_one_sample_by_hand_with_the_authors_weight():
    q, speed = divergence_features(VA, WA, VM, WM)
    e_v, e_w = math.dist(VA, VM), math.dist(WA, WM)
    assert q.shape == () and speed.shape == ()
    assert float(q) == pytest.approx(math.sqrt(e_v**2 + 0.05 * e_w**2), rel=1e-12)
    assert float(speed) == pytest.approx(math.hypot(*VM), rel=1e-12)


def test_a_full_weight_matrix_adds_the_cross_term():
    weight = [[1.0, 0.1], [0.1, 0.2]]
    q, _ = divergence_features(VA, WA, VM, WM, weight)
    e_v, e_w = math.dist(VA, VM), math.dist(WA, WM)
    assert float(q) == pytest.approx(math.sqrt(e_v**2 + 2 * 0.1 * e_v * e_w + 0.2 * e_w**2), rel=1e-12)


def test_a_semi_definite_weight_can_ignore_the_angular_error():
    q, _ = divergence_features(VA, WA, VM, WM, [[1.0, 0.0], [0.0, 0.0]])
    assert float(q) == pytest.approx(math.dist(VA, VM), rel=1e-12)


def test_batches_keep_their_shape_and_agree_with_single_samples():
    rng = np.random.default_rng(0)
    va, wa, vm, wm = (rng.normal(0.0, 0.3, (4, 5, 3)) for _ in range(4))
    q, speed = divergence_features(va, wa, vm, wm, AUTHORS_WEIGHT)
    assert q.shape == speed.shape == (4, 5)
    one_q, one_speed = divergence_features(va[2, 3], wa[2, 3], vm[2, 3], wm[2, 3])
    assert float(one_q) == pytest.approx(q[2, 3], rel=1e-12)
    assert float(one_speed) == pytest.approx(speed[2, 3], rel=1e-12)
    assert (q >= 0).all() and (speed >= 0).all()


def test_bad_inputs_and_weights_are_rejected_by_name():
    with pytest.raises(ValueError, match="w_measured must have shape"):
        divergence_features(VA, WA, VM, [0.0, 0.0])
    with pytest.raises(ValueError, match="v_measured must contain only finite values"):
        divergence_features(VA, WA, [0.0, math.nan, 0.0], WM)
    with pytest.raises(ValueError, match="weight must be symmetric"):
        divergence_features(VA, WA, VM, WM, [[1.0, 0.5], [0.0, 1.0]])
