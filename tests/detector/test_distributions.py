"""Gaussian and half-Gaussian densities against their closed forms, and their maximum-likelihood fits."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from detector import Gaussian, HalfGaussian

N = 20_000
means = st.floats(min_value=-5.0, max_value=5.0)
variances = st.floats(min_value=1e-6, max_value=10.0)
seeds = st.integers(min_value=0, max_value=2**32 - 1)


def test_gaussian_pdf_matches_closed_form():
    g = Gaussian(0.426055, 0.011208)
    x = np.array([-0.3, 0.0, 0.2, 0.426055, 0.9])
    expected = np.exp(-((x - 0.426055) ** 2) / (2 * 0.011208)) / math.sqrt(2 * math.pi * 0.011208)
    np.testing.assert_allclose(g.pdf(x), expected, rtol=1e-13)
    np.testing.assert_allclose(g.logpdf(x), np.log(expected), rtol=1e-13)


def test_half_gaussian_is_twice_the_centred_gaussian_on_the_positive_axis():
    h = HalfGaussian(0.042947)
    x = np.array([0.0, 0.05, 0.3, 1.0])
    expected = 2 * np.exp(-(x**2) / (2 * 0.042947)) / math.sqrt(2 * math.pi * 0.042947)
    np.testing.assert_allclose(h.pdf(x), expected, rtol=1e-13)
    np.testing.assert_allclose(h.logpdf(x), np.log(expected), rtol=1e-13)


def test_half_gaussian_has_no_mass_below_zero():
    h = HalfGaussian(0.5)
    assert h.pdf(-0.1) == 0.0
    assert h.logpdf(-1e-9) == -np.inf


@pytest.mark.parametrize("density", [Gaussian(0.25, 0.02), HalfGaussian(0.000137), HalfGaussian(2.0)])
def test_densities_integrate_to_one(density):
    sd = density.std
    centre = getattr(density, "mean", 0.0)
    # Half-Gaussians start at their jump at 0 so the trapezoid rule does not straddle it.
    low = centre - 12 * sd if isinstance(density, Gaussian) else 0.0
    x = np.linspace(low, centre + 12 * sd, 400_001)
    assert np.trapezoid(density.pdf(x), x) == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize("density", [Gaussian(0.3, 0.05), HalfGaussian(0.07)])
def test_log_density_coefficients_reproduce_logpdf(density):
    a, b, c = density.log_density_coefficients()
    x = np.linspace(0.0, 2.0, 11)
    np.testing.assert_allclose(a * x**2 + b * x + c, density.logpdf(x), rtol=1e-12, atol=1e-12)


def test_parameters_are_variances_not_standard_deviations():
    assert Gaussian(0.0, 4.0).std == 2.0
    assert HalfGaussian(9.0).std == 3.0


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: Gaussian(0.0, 0.0), "Gaussian.var"),
        (lambda: Gaussian(0.0, -1.0), "Gaussian.var"),
        (lambda: Gaussian(float("nan"), 1.0), "Gaussian.mean"),
        (lambda: Gaussian(0.0, float("inf")), "Gaussian.var"),
        (lambda: HalfGaussian(-0.1), "HalfGaussian.var"),
        (lambda: HalfGaussian("wide"), "HalfGaussian.var"),
    ],
)
def test_invalid_parameters_raise_naming_the_field(make, field):
    with pytest.raises(ValueError, match=field):
        make()


def test_nan_evaluation_point_is_an_error():
    with pytest.raises(ValueError, match="NaN"):
        Gaussian(0.0, 1.0).pdf([0.0, float("nan")])


def test_fit_rejects_bad_samples():
    with pytest.raises(ValueError, match="at least 2"):
        Gaussian.fit([1.0])
    with pytest.raises(ValueError, match="zero variance"):
        Gaussian.fit([0.3, 0.3, 0.3])
    with pytest.raises(ValueError, match=">= 0"):
        HalfGaussian.fit([0.1, -0.2])
    with pytest.raises(ValueError, match="finite"):
        HalfGaussian.fit([0.1, float("inf")])


def test_fit_is_maximum_likelihood_on_a_small_sample():
    x = np.array([0.1, 0.4, 0.7])
    g = Gaussian.fit(x)
    assert g.mean == pytest.approx(0.4)
    assert g.var == pytest.approx(((0.3**2) * 2) / 3)  # ddof = 0
    assert HalfGaussian.fit(x).var == pytest.approx((0.01 + 0.16 + 0.49) / 3)


@settings(max_examples=40, deadline=None)
@given(mean=means, var=variances, seed=seeds)
def test_gaussian_fit_recovers_mean_and_variance(mean, var, seed):
    x = np.random.default_rng(seed).normal(mean, np.sqrt(var), N)
    fitted = Gaussian.fit(x)
    # Five standard errors: mean se = sd / sqrt(N); variance se = var sqrt(2 / N).
    assert abs(fitted.mean - mean) < 5 * np.sqrt(var / N)
    assert abs(fitted.var - var) < 5 * var * np.sqrt(2 / N)


@settings(max_examples=40, deadline=None)
@given(var=variances, seed=seeds)
def test_half_gaussian_fit_by_mirroring_recovers_the_variance(var, seed):
    x = np.abs(np.random.default_rng(seed).normal(0.0, np.sqrt(var), N))
    fitted = HalfGaussian.fit(x)
    assert abs(fitted.var - var) < 5 * var * np.sqrt(2 / N)
    # Mirroring: identical to fitting N(0, var) to x and -x.
    assert fitted.var == pytest.approx(np.mean(np.concatenate([x, -x]) ** 2), rel=1e-12)
