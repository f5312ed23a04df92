"""The formal entrapment criteria: truth, measured, undefined."""

from __future__ import annotations

import numpy as np
import pytest

from detector import (
    DEFAULT_THRESHOLDS,
    ENTRAPPED,
    NOT_ENTRAPPED,
    UNDEFINED,
    CriterionThresholds,
    entrapment_measured,
    entrapment_truth,
)

Z = [0.0, 0.0, 0.0]


def test_truth_needs_both_standstill_and_divergence():
    va = np.array([[0.25, 0, 0], [0.25, 0, 0], [0.0, 0, 0], [0.25, 0, 0]])
    vg = np.array([[0.01, 0, 0], [0.25, 0, 0], [0.0, 0, 0], [0.2, 0, 0]])
    zeros = np.zeros_like(va)
    labels = entrapment_truth(va, zeros, vg, zeros)
    assert labels.dtype == np.int8
    # stuck; driving; parked; slipping but moving
    assert labels.tolist() == [ENTRAPPED, NOT_ENTRAPPED, NOT_ENTRAPPED, NOT_ENTRAPPED]


def test_angular_velocity_counts_through_the_length_scale():
    # Still in translation but turning at 0.1 rad/s: moving with a 1 m scale, still with a 0.1 m one.
    w_true = [0.0, 0.0, 0.1]
    assert entrapment_truth([0.25, 0, 0], Z, Z, w_true) == NOT_ENTRAPPED
    small_scale = CriterionThresholds(angular_scale_m=0.1)
    assert entrapment_truth([0.25, 0, 0], Z, Z, w_true, small_scale) == ENTRAPPED


def test_keyword_overrides_replace_single_thresholds():
    v_true = [0.03, 0, 0]
    assert entrapment_truth([0.25, 0, 0], Z, v_true, Z) == ENTRAPPED
    assert entrapment_truth([0.25, 0, 0], Z, v_true, Z, eps0=0.02) == NOT_ENTRAPPED
    assert entrapment_truth([0.1, 0, 0], Z, v_true, Z, eps_ag=0.05) == ENTRAPPED


def test_measured_criterion_is_undefined_where_the_measurement_is_off():
    va = np.array([[0.25, 0, 0]] * 3)
    vg = np.zeros((3, 3))
    vm = np.array([[0.01, 0, 0], [0.3, 0, 0], [0.09, 0, 0]])
    zeros = np.zeros((3, 3))
    labels = entrapment_measured(va, zeros, vm, zeros, vg, zeros)
    # close and stuck; far off (undefined, not "not entrapped"); close but above eps0
    assert labels.tolist() == [ENTRAPPED, UNDEFINED, NOT_ENTRAPPED]
    tight = entrapment_measured(va, zeros, vm, zeros, vg, zeros, eps_mg=0.005)
    assert (tight == UNDEFINED).all()


def test_single_samples_give_zero_dimensional_labels():
    truth = entrapment_truth([0.25, 0, 0], Z, Z, Z)
    measured = entrapment_measured([0.25, 0, 0], Z, [0.3, 0, 0], Z, Z, Z)
    assert truth.shape == () and truth.dtype == np.int8 and truth == ENTRAPPED
    assert measured.shape == () and measured.dtype == np.int8 and measured == UNDEFINED


def test_default_thresholds_suit_an_autokrawler():
    assert 0.03 <= DEFAULT_THRESHOLDS.eps0_mps <= 0.05
    assert DEFAULT_THRESHOLDS.eps_ag_mps == pytest.approx(0.1)


@pytest.mark.parametrize("field", ["eps0_mps", "eps_ag_mps", "eps_mg_mps", "angular_scale_m"])
def test_thresholds_must_be_positive(field):
    with pytest.raises(ValueError, match=field):
        CriterionThresholds(**{field: 0.0})


def test_bad_inputs_are_rejected_by_name():
    with pytest.raises(ValueError, match="w_true"):
        entrapment_truth(Z, Z, Z, [0.0, np.nan, 0.0])
    with pytest.raises(ValueError, match="v_true"):
        entrapment_truth(Z, Z, [0.0, 0.0], Z)
    with pytest.raises(ValueError, match="w_measured"):
        entrapment_measured(
            np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 3)), Z, np.zeros((2, 3)), np.zeros((2, 3))
        )
