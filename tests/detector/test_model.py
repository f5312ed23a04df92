"""EntrapmentModel: presets, weight validation, serialisation, likelihood ratios."""

from __future__ import annotations

import numpy as np
import pytest

from detector import (
    AUTHORS_MODEL,
    MODELS,
    PAPER_MODEL,
    EntrapmentModel,
    Gaussian,
    HalfGaussian,
    get_model,
)


def test_paper_model_holds_the_papers_fitted_variances_and_the_authors_weight():
    assert PAPER_MODEL.diverged == Gaussian(0.426055, 0.011208)
    assert PAPER_MODEL.consistent == HalfGaussian(0.042947)
    assert PAPER_MODEL.moving == Gaussian(0.252618, 0.022222)
    assert PAPER_MODEL.stopped == HalfGaussian(0.000137)
    np.testing.assert_array_equal(PAPER_MODEL.weight_matrix, np.diag([1.0, 0.05]))


def test_authors_model_holds_the_retuned_values():
    assert AUTHORS_MODEL.diverged == Gaussian(0.40272, 0.10208)
    assert AUTHORS_MODEL.consistent == HalfGaussian(0.08947)
    assert AUTHORS_MODEL.moving == Gaussian(0.252618, 0.12222)
    assert AUTHORS_MODEL.stopped == HalfGaussian(0.03013)


def test_paper_model_single_sample_crossovers():
    # One sample favours "diverged" above Q ~ 0.28 and "stopped" below |v_m| ~ 0.034 m/s.
    q, speed = PAPER_MODEL.likelihood_crossovers()
    assert q == pytest.approx(0.283, abs=0.002)
    assert speed == pytest.approx(0.0344, abs=0.0005)
    (a, b, c), (am, bm, cm) = PAPER_MODEL.log_likelihood_ratio_coefficients()
    assert a * q**2 + b * q + c == pytest.approx(0.0, abs=1e-9)
    assert am * speed**2 + bm * speed + cm == pytest.approx(0.0, abs=1e-9)


def test_log_likelihood_ratios_match_the_densities():
    x = np.array([0.0, 0.1, 0.283, 0.5])
    (a, b, c), (am, bm, cm) = PAPER_MODEL.log_likelihood_ratio_coefficients()
    np.testing.assert_allclose(
        a * x**2 + b * x + c, PAPER_MODEL.diverged.logpdf(x) - PAPER_MODEL.consistent.logpdf(x), atol=1e-10
    )
    np.testing.assert_allclose(
        am * x**2 + bm * x + cm, PAPER_MODEL.stopped.logpdf(x) - PAPER_MODEL.moving.logpdf(x), atol=1e-10
    )


def _model(weight):
    return EntrapmentModel(
        Gaussian(0.4, 0.01), HalfGaussian(0.04), Gaussian(0.25, 0.02), HalfGaussian(1e-4), weight
    )


@pytest.mark.parametrize(
    ("weight", "message"),
    [
        ([[1.0, 0.2], [0.0, 1.0]], "symmetric"),
        ([[1.0, 2.0], [2.0, 1.0]], "positive semi-definite"),
        ([[-1.0, 0.0], [0.0, 1.0]], "positive semi-definite"),
        ([[1.0, 0.0, 0.0]], "2x2"),
        ([[np.nan, 0.0], [0.0, 1.0]], "finite"),
        ([[0.0, 0.0], [0.0, 0.0]], "all zero"),
    ],
)
def test_bad_weight_is_rejected(weight, message):
    with pytest.raises(ValueError, match=message):
        _model(weight)


def test_semi_definite_weight_is_accepted():
    assert _model([[1.0, 0.0], [0.0, 0.0]]).weight == ((1.0, 0.0), (0.0, 0.0))


def test_densities_must_be_gaussian_or_half_gaussian():
    with pytest.raises(ValueError, match="EntrapmentModel.stopped"):
        EntrapmentModel(Gaussian(0.4, 0.01), HalfGaussian(0.04), Gaussian(0.25, 0.02), 0.001)


def test_dict_round_trip_and_hashability():
    data = PAPER_MODEL.to_dict()
    assert EntrapmentModel.from_dict(data) == PAPER_MODEL
    assert hash(EntrapmentModel.from_dict(data)) == hash(PAPER_MODEL)
    with pytest.raises(ValueError, match="missing keys"):
        EntrapmentModel.from_dict({"diverged": data["diverged"]})


def test_presets_registry_is_read_only_and_looked_up_by_name():
    assert get_model("paper") is PAPER_MODEL
    assert get_model("authors") is AUTHORS_MODEL
    assert get_model(PAPER_MODEL) is PAPER_MODEL
    with pytest.raises(ValueError, match="paper"):
        get_model("nonexistent")
    with pytest.raises(TypeError):
        MODELS["mine"] = PAPER_MODEL  # type: ignore[index]
