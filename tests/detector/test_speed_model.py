"""The speed-aware model: its feature and ratios by hand, its fit, and the detector running it."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from detector import NaiveBayesEntrapmentDetector, get_model
from detector.model import PAPER_MODEL, get_fixed_model
from detector.speed_model import (
    SIM_SPEED_MODEL,
    LinearGaussian,
    LinearHalfGaussian,
    SpeedAwareModel,
    assumed_speed,
    fit_speed_model,
)
from detector.weight import AUTHORS_WEIGHT


def _normal_logpdf(x: float, mean: float, std: float) -> float:
    return -0.5 * ((x - mean) / std) ** 2 - math.log(std * math.sqrt(2.0 * math.pi))


def _model(**overrides) -> SpeedAwareModel:
    base = dict(
        diverged=LinearGaussian(0.0, 0.9, 0.01, 0.08),
        consistent=LinearHalfGaussian(0.02, 0.05),
        moving=LinearGaussian(0.04, 0.5, 0.04, 0.01),
        stopped=LinearHalfGaussian(0.02, 0.0),
        max_log_ratio=50.0,
        min_speed_mps=0.025,
    )
    base.update(overrides)
    return SpeedAwareModel(**base)


def test_assumed_speed_is_the_r_norm_of_the_odometry_twist():
    # R = diag(1, 0.05): u = sqrt(0.3^2 + 0.05 * 0.4^2), signs and axes do not matter.
    u = assumed_speed([[-0.3, 0.0, 0.0], [0.0, 0.0, 0.0]], [[0.0, 0.0, 0.4], [0.0, 0.0, 0.0]], AUTHORS_WEIGHT)
    np.testing.assert_allclose(u, [math.sqrt(0.09 + 0.05 * 0.16), 0.0], rtol=1e-15)
    coupled = assumed_speed([[0.3, 0.0, 0.0]], [[0.0, 0.0, 0.4]], [[1.0, 0.2], [0.2, 0.05]])
    np.testing.assert_allclose(coupled, [math.sqrt(0.09 + 0.05 * 0.16 + 2 * 0.2 * 0.3 * 0.4)], rtol=1e-15)


def test_log_ratios_match_a_hand_computation_on_floats_and_arrays():
    model = _model()
    q, s, u = 0.18, 0.03, 0.2  # a rover commanded at 0.2 m/s, mostly not moving
    ld = _normal_logpdf(q, 0.9 * u, 0.01 + 0.08 * u) - (
        math.log(2.0) + _normal_logpdf(q, 0.0, 0.02 + 0.05 * u)
    )
    lm = math.log(2.0) + _normal_logpdf(s, 0.0, 0.02) - _normal_logpdf(s, 0.04 + 0.5 * u, 0.04 + 0.01 * u)
    assert model.log_ratios_float(q, s, u * u, 0.0) == pytest.approx((ld, lm), rel=1e-12)
    np.testing.assert_allclose(model.log_ratios(np.array([q]), np.array([s]), np.array([u]))[:, 0], [ld, lm])
    assert ld > 0 and lm > 0  # diverged and stopped: entrapped


def test_ratios_are_limited_and_a_crawl_below_min_speed_is_no_evidence_of_divergence():
    model = _model(max_log_ratio=1.0)
    # At rest (u = 0) nothing divides by u: the ratios are finite, and divergence is never claimed.
    for q in (0.0, 0.02, 0.5):
        ld, lm = model.log_ratios_float(q, q, 0.0, 0.0)
        assert math.isfinite(ld) and math.isfinite(lm) and ld <= 0.0 and abs(lm) <= 1.0
    assert model.log_ratios_float(0.5, 0.0, 0.25, 0.0) == (1.0, 1.0)  # stuck at 0.5 m/s: both at the limit
    ratios = model.log_ratios(np.array([0.0, 0.02]), np.array([0.0, 0.0]), np.array([0.0, 0.02]))
    assert (ratios[0] <= 0.0).all()


def test_fit_recovers_speed_dependent_parameters_from_samples():
    rng = np.random.default_rng(3)
    n = 200_000
    u = rng.uniform(0.0, 0.5, n)
    q_div = rng.normal(0.9 * u, 0.01 + 0.08 * u)
    q_con = np.abs(rng.normal(0.0, 0.02 + 0.05 * u))
    s_mov = rng.normal(0.04 + 0.5 * u, 0.04 + 0.01 * u)
    s_stop = np.abs(rng.normal(0.0, 0.02 + 0.0 * u))
    ones, zeros = np.ones(n, np.int8), np.zeros(n, np.int8)
    report = fit_speed_model(
        np.concatenate([q_div, q_con]),
        np.concatenate([s_mov, s_stop]),
        np.concatenate([u, u]),
        np.concatenate([ones, zeros]),
        np.concatenate([ones, zeros]),
        min_speed_mps=0.0,
    )
    m = report.model
    assert m.diverged.mean_mps == 0.0  # fitted through the origin
    assert m.diverged.mean_slope == pytest.approx(0.9, rel=0.01)
    assert (m.diverged.std_mps, m.diverged.std_slope) == pytest.approx((0.01, 0.08), rel=0.05)
    assert (m.consistent.std_mps, m.consistent.std_slope) == pytest.approx((0.02, 0.05), rel=0.05)
    assert (m.moving.mean_mps, m.moving.mean_slope) == pytest.approx((0.04, 0.5), rel=0.02)
    assert (m.moving.std_mps, m.moving.std_slope) == pytest.approx((0.04, 0.01), rel=0.1)
    assert m.stopped.std_mps == pytest.approx(0.02, rel=0.02) and m.stopped.std_slope < 1e-3
    assert (report.n_diverged, report.n_consistent) == (n, n)


def test_fit_leaves_diverged_samples_below_min_speed_out():
    rng = np.random.default_rng(4)
    u = np.concatenate([rng.uniform(0.05, 0.5, 1000), np.zeros(500)])
    q = np.concatenate([0.9 * u[:1000] + rng.normal(0, 0.01, 1000), np.full(500, 0.3)])  # coasting at rest
    labels = np.ones(1500, np.int8)
    labels[-5:] = 0
    report = fit_speed_model(q, np.abs(q), u, labels, labels, min_speed_mps=0.02)
    assert report.n_diverged == 1000  # the 495 diverged samples at rest are out
    assert report.model.diverged.mean_slope == pytest.approx(0.9, rel=0.02)
    assert report.model.diverged.std_mps < 0.02
    kept = fit_speed_model(q, np.abs(q), u, labels, labels, min_speed_mps=0.0)
    assert kept.n_diverged == 1495 and kept.model.diverged.std_mps > 0.1  # they would claim the rest


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda: LinearGaussian(0.0, 1.0, -0.01, 0.0), "std_mps"),
        (lambda: LinearHalfGaussian(0.01, -0.1), "std_slope"),
        (lambda: _model(max_log_ratio=0.0), "max_log_ratio"),
    ],
)
def test_bad_parameters_are_refused_by_name(make, field):
    with pytest.raises(ValueError, match=field):
        make()


def test_model_round_trips_through_a_dict_and_is_a_preset():
    assert SpeedAwareModel.from_dict(SIM_SPEED_MODEL.to_dict()) == SIM_SPEED_MODEL
    assert get_model("sim_speed") is SIM_SPEED_MODEL
    with pytest.raises(ValueError, match="fixed densities"):
        get_fixed_model("sim_speed")
    assert get_fixed_model("paper") is PAPER_MODEL


def _stream(rng: np.random.Generator, n: int, speed: float, stuck_from: int) -> list[np.ndarray]:
    va = np.zeros((n, 3))
    va[:, 0] = speed
    vm = np.zeros((n, 3))
    vm[:stuck_from, 0] = speed
    vm += rng.normal(0.0, 0.016 / math.sqrt(3), (n, 3))  # the reference's noise, about 0.016 m/s
    return [va, np.zeros((n, 3)), vm, np.zeros((n, 3))]


def test_the_detector_flags_a_slow_entrapment_the_single_speed_model_misses():
    rng = np.random.default_rng(5)
    va, wa, vm, wm = _stream(rng, 800, 0.05, 400)
    speed = NaiveBayesEntrapmentDetector("sim_speed").update_window(va, wa, vm, wm).p_entrapped
    single = NaiveBayesEntrapmentDetector("sim").update_window(va, wa, vm, wm).p_entrapped
    assert speed[:400].max() < 0.5 and speed[450:].min() > 0.5
    assert single.max() < 0.5


def test_float_and_array_paths_agree_and_windows_equal_single_updates():
    rng = np.random.default_rng(6)
    streams = [_stream(rng, 120, s, 60) for s in (0.05, 0.1, 0.25, 0.5, 0.3, 0.0)]
    batch = [np.stack([st[k] for st in streams], axis=1) for k in range(4)]  # (T, 6, 3): array path
    wide = NaiveBayesEntrapmentDetector(SIM_SPEED_MODEL).update_window(*batch)
    for j in range(len(streams)):
        single = NaiveBayesEntrapmentDetector(SIM_SPEED_MODEL)  # one rover: float path
        steps = [single.update(*(a[k, j : j + 1] for a in batch)).p_entrapped[0] for k in range(120)]
        np.testing.assert_allclose(steps, wide.p_entrapped[:, j], rtol=1e-12, atol=1e-15)


def test_a_start_from_rest_does_not_flip_the_posterior():
    # 1 s at rest, then 5 samples of full divergence (the wheels spin up before the body moves),
    # then driving: P(entrapped) stays below 0.5 throughout.
    rng = np.random.default_rng(7)
    n = 300
    va = np.zeros((n, 3))
    va[100:, 0] = 0.5
    vm = np.zeros((n, 3))
    vm[105:, 0] = 0.5
    vm += rng.normal(0.0, 0.01, (n, 3))
    p = NaiveBayesEntrapmentDetector(SIM_SPEED_MODEL).update_window(
        va, np.zeros((n, 3)), vm, np.zeros((n, 3))
    )
    assert p.p_entrapped.max() < 0.5
    limitless = dataclasses.replace(SIM_SPEED_MODEL, max_log_ratio=50.0)
    q = NaiveBayesEntrapmentDetector(limitless).update_window(va, np.zeros((n, 3)), vm, np.zeros((n, 3)))
    assert q.p_entrapped.max() > 0.5  # without the limit, the transient alone flips it
