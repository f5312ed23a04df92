"""NaiveBayesEntrapmentDetector: the math, the batch contract, both recursions, the HMM's behaviour,
and windows: ``update_window`` over T samples equals T calls of ``update``."""

from __future__ import annotations

import math

import numpy as np
import pytest

from detector import (
    AUTHORS_WEIGHT,
    PAPER_MODEL,
    ROCKY_NOISE,
    SIM_MODEL,
    EntrapmentAlarm,
    EntrapmentModel,
    Gaussian,
    HalfGaussian,
    NaiveBayesEntrapmentDetector,
    RoverStatus,
    Segment,
    TraceNoise,
    divergence_features,
    driving_trace,
    paper_like_trace,
    synthetic_trace,
)
from tests.detector.stream_helpers import (
    TWISTS,
    WINDOWS,
    by_windows,
    first,
    stack_traces,
    stream,
    truth_onset_and_end,
)

VA, WA, VM, WM = [0.3, 0.0, 0.01], [0.0, 0.0, 0.1], [0.1, 0.02, 0.0], [0.01, 0.0, 0.05]


def _normal(x, mean, var):
    return math.exp(-((x - mean) ** 2) / (2 * var)) / math.sqrt(2 * math.pi * var)


def _hand_posteriors(recursion: str) -> tuple[float, float, float, float]:
    """One update computed from the paper's formulas with scalar math."""
    e_v = math.dist(VA, VM)
    e_w = math.dist(WA, WM)
    q = math.sqrt(e_v**2 + 0.05 * e_w**2)
    speed = math.hypot(*VM)
    l_div, l_con = _normal(q, 0.426055, 0.011208), 2 * _normal(q, 0.0, 0.042947)
    l_stop, l_move = 2 * _normal(speed, 0.0, 0.000137), _normal(speed, 0.252618, 0.022222)
    pd, ps = 0.01, 0.99
    if recursion == "hmm":
        # Exact two-state matrix exponential for rates 0.05 (enter) and 0.5 (leave) per second.
        dt, total = 0.01, 0.55
        scale = (1 - math.exp(-total * dt)) / total
        enter_d, leave_d = 0.05 * scale, 0.5 * scale
        enter_s, leave_s = 0.05 * scale, 0.5 * scale
        pd = pd * (1 - leave_d) + (1 - pd) * enter_d
        ps = ps * (1 - leave_s) + (1 - ps) * enter_s
    pd = l_div * pd / (l_div * pd + l_con * (1 - pd))
    ps = l_stop * ps / (l_stop * ps + l_move * (1 - ps))
    return q, speed, pd, ps


@pytest.mark.parametrize("recursion", ["hmm", "paper"])
@pytest.mark.parametrize("batch", [None, 3])
def test_one_update_matches_a_hand_computation(recursion, batch):
    q, speed, pd, ps = _hand_posteriors(recursion)
    detector = NaiveBayesEntrapmentDetector(PAPER_MODEL, recursion=recursion, probability_floor=0.0)
    inputs = [np.array(x) if batch is None else np.tile(x, (batch, 1)) for x in (VA, WA, VM, WM)]
    estimate = detector.update(*inputs)
    np.testing.assert_allclose(estimate.q, q, rtol=1e-12)
    np.testing.assert_allclose(estimate.speed_mps, speed, rtol=1e-12)
    np.testing.assert_allclose(estimate.p_diverged, pd, rtol=1e-10)
    np.testing.assert_allclose(estimate.p_stationary, ps, rtol=1e-10)
    np.testing.assert_allclose(estimate.p_entrapped, pd * ps, rtol=1e-10)
    expected = [pd * ps, pd * (1 - ps), (1 - pd) * (1 - ps), (1 - pd) * ps]
    np.testing.assert_allclose(
        estimate.status_probabilities, np.broadcast_to(expected, (*estimate.q.shape, 4))
    )
    assert (estimate.status == int(np.argmax(expected))).all()


def test_status_probabilities_are_ordered_as_rover_status():
    detector = NaiveBayesEntrapmentDetector()
    rows = {
        RoverStatus.ENTRAPPED: ([0.42, 0, 0], [0.0, 0, 0]),  # wheels spin, body still
        RoverStatus.SLIPPING: ([0.8, 0, 0], [0.25, 0, 0]),  # wheels far ahead of a moving body
        RoverStatus.MOVING: ([0.25, 0, 0], [0.25, 0, 0]),
        RoverStatus.STOPPED: ([0.0, 0, 0], [0.0, 0, 0]),
    }
    va = np.array([v for v, _ in rows.values()])
    vm = np.array([m for _, m in rows.values()])
    zeros = np.zeros_like(va)
    for _ in range(50):
        estimate = detector.update(va, zeros, vm, zeros)
    assert estimate.status.tolist() == [int(s) for s in rows]
    np.testing.assert_allclose(estimate.status_probabilities.sum(axis=-1), 1.0)


def _random_streams(rng, steps, shape):
    """Streams that visit every status: regimes switch every 40 steps."""
    regimes = np.array([[0.25, 0.25], [0.42, 0.0], [0.0, 0.0], [0.6, 0.2]])
    choice = rng.integers(0, 4, size=(steps // 40 + 1, *shape)).repeat(40, axis=0)[:steps]
    wheel, body = regimes[choice, 0], regimes[choice, 1]
    va = np.zeros((steps, *shape, 3))
    vm = np.zeros((steps, *shape, 3))
    va[..., 0] = wheel
    vm[..., 0] = body
    va += rng.normal(0, 0.01, va.shape)
    vm += rng.normal(0, 0.007, vm.shape)
    wa = rng.normal(0, 0.05, va.shape)
    wm = rng.normal(0, 0.05, va.shape)
    return va, wa, vm, wm


@pytest.mark.parametrize("recursion", ["hmm", "paper"])
@pytest.mark.parametrize("shape", [(5,), (2, 3)])
def test_batch_equals_a_loop_of_single_rovers(recursion, shape):
    rng = np.random.default_rng(7)
    va, wa, vm, wm = _random_streams(rng, 400, shape)
    batch = NaiveBayesEntrapmentDetector(recursion=recursion)
    singles = {index: NaiveBayesEntrapmentDetector(recursion=recursion) for index in np.ndindex(shape)}
    for k in range(va.shape[0]):
        estimate = batch.update(va[k], wa[k], vm[k], wm[k])
        assert estimate.p_entrapped.shape == shape
        for index, single in singles.items():
            one = single.update(va[k][index], wa[k][index], vm[k][index], wm[k][index])
            assert one.p_entrapped.shape == ()
            for field in ("q", "speed_mps", "p_diverged", "p_stationary", "p_entrapped"):
                np.testing.assert_allclose(
                    getattr(one, field), getattr(estimate, field)[index], rtol=1e-12, atol=1e-300
                )
            assert one.status == estimate.status[index]


def test_detector_features_equal_the_reference_features_for_a_full_weight_matrix():
    model = EntrapmentModel(
        PAPER_MODEL.diverged,
        PAPER_MODEL.consistent,
        PAPER_MODEL.moving,
        PAPER_MODEL.stopped,
        [[1.0, 0.1], [0.1, 0.2]],
    )
    rng = np.random.default_rng(3)
    va, wa, vm, wm = (rng.normal(0, 0.3, (50, 3)) for _ in range(4))
    q, speed = divergence_features(va, wa, vm, wm, model.weight)
    batch = NaiveBayesEntrapmentDetector(model).update(va, wa, vm, wm)
    np.testing.assert_allclose(batch.q, q, rtol=1e-12)
    np.testing.assert_allclose(batch.speed_mps, speed, rtol=1e-12)
    single = NaiveBayesEntrapmentDetector(model).update(va[0], wa[0], vm[0], wm[0])
    np.testing.assert_allclose(single.q, q[0], rtol=1e-12)
    q_diag, _ = divergence_features(va, wa, vm, wm, AUTHORS_WEIGHT)
    assert not np.allclose(q, q_diag)  # the off-diagonal term matters


# -- the paper's recursion -------------------------------------------------------


def test_literal_rule_saturates_and_never_flags_the_entrapment():
    trace = paper_like_trace(np.random.default_rng(0))
    onset, _ = truth_onset_and_end(trace["entrapped_truth"])
    out = stream(NaiveBayesEntrapmentDetector(PAPER_MODEL, recursion="paper", probability_floor=0.0), trace)
    # In double precision the posteriors become exactly 0 during the drive ...
    saturated_d = first(out["p_diverged"] == 0.0)
    saturated_m = first(out["p_stationary"] == 0.0)
    assert saturated_d is not None and saturated_d < 600
    assert saturated_m is not None and saturated_m < 10
    # ... and 0 is absorbing: Bayes' rule multiplies it by the likelihood ratio.
    assert (out["p_diverged"][saturated_d:] == 0.0).all()
    assert (out["p_entrapped"][onset:] == 0.0).all()


def test_clamped_rule_detects_the_entrapment_the_literal_rule_misses():
    trace = paper_like_trace(np.random.default_rng(0))
    onset, end = truth_onset_and_end(trace["entrapped_truth"])
    out = stream(NaiveBayesEntrapmentDetector(PAPER_MODEL, recursion="paper", probability_floor=1e-4), trace)
    assert out["p_diverged"].min() >= 1e-4 and out["p_diverged"].max() <= 1 - 1e-4
    detected = first(out["p_entrapped"] > 0.5, onset)
    assert detected is not None and detected - onset <= 100
    assert (out["p_entrapped"][:onset] < 0.5).all()


# -- the HMM -----------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(5))
def test_hmm_detects_within_one_second_and_releases_within_one_second_of_freedom(seed):
    trace = paper_like_trace(np.random.default_rng(seed))
    onset, end = truth_onset_and_end(trace["entrapped_truth"])
    alarm = EntrapmentAlarm(threshold=0.5, hold_s=0.5, release_hold_s=0.5)
    # The synthetic trace follows the paper's data (stuck wheels spin up, Q ~ 0.42).
    out = stream(NaiveBayesEntrapmentDetector(PAPER_MODEL), trace, alarm)
    assert (out["p_entrapped"][:onset] < 0.5).all()
    detected = first(out["p_entrapped"] > 0.5, onset)
    assert detected is not None and (detected - onset) * 0.01 <= 1.0
    sos = first(out["raised"], onset)
    assert sos is not None and (sos - onset) * 0.01 <= 1.5
    released = first(out["p_entrapped"] < 0.5, end)
    assert released is not None and (released - end) * 0.01 <= 1.0
    assert not out["raised"][-1]


def _sos_delay_s(rate_hz: float, seed: int) -> float:
    steps = lambda seconds: round(seconds * rate_hz)  # noqa: E731
    trace = paper_like_trace(
        np.random.default_rng(seed),
        rate_hz=rate_hz,
        drive_steps=steps(6),
        stuck_steps=steps(5),
        free_steps=steps(4),
    )
    onset, _ = truth_onset_and_end(trace["entrapped_truth"])
    dt = 1.0 / rate_hz
    alarm = EntrapmentAlarm(update_interval_s=dt)
    out = stream(NaiveBayesEntrapmentDetector(update_interval_s=dt), trace, alarm)
    return (first(out["raised"], onset) - onset) * dt


def test_hmm_transitions_compose_to_the_same_dynamics_at_any_rate():
    per_step = {
        hz: NaiveBayesEntrapmentDetector(update_interval_s=1 / hz).transition_matrices for hz in (50, 100)
    }
    one_second = {hz: np.stack([np.linalg.matrix_power(t, hz) for t in per_step[hz]]) for hz in per_step}
    np.testing.assert_allclose(one_second[50], one_second[100], rtol=1e-10)
    assert not np.allclose(per_step[50], per_step[100])


def test_hmm_detection_delay_does_not_depend_on_the_sensor_rate():
    delays = {hz: np.median([_sos_delay_s(hz, seed) for seed in range(3)]) for hz in (50, 100)}
    assert delays[50] == pytest.approx(delays[100], abs=0.1)


def test_paper_recursion_has_no_transitions():
    matrices = NaiveBayesEntrapmentDetector(recursion="paper").transition_matrices
    np.testing.assert_array_equal(matrices, np.stack([np.eye(2), np.eye(2)]))


@pytest.mark.parametrize("noise", [TraceNoise(), ROCKY_NOISE], ids=["flat", "rocky"])
def test_hmm_raises_no_alarm_in_an_hour_of_normal_driving(noise):
    # 20 rovers x 3 minutes = 1 rover-hour, one batched update per tick.
    rng = np.random.default_rng(11)
    batch = stack_traces([driving_trace(rng, 18_000, noise=noise) for _ in range(20)])
    assert not batch["entrapped_truth"].any()
    out = stream(NaiveBayesEntrapmentDetector(), batch, EntrapmentAlarm())
    assert not out["raised"].any()
    assert out["p_entrapped"].max() < 0.01


@pytest.mark.slow
def test_hmm_raises_no_alarm_in_ten_hours_of_rocky_driving():
    rng = np.random.default_rng(12)
    batch = stack_traces([driving_trace(rng, 36_000, noise=ROCKY_NOISE) for _ in range(100)])
    out = stream(NaiveBayesEntrapmentDetector(), batch, EntrapmentAlarm())
    assert not out["raised"].any()


@pytest.mark.parametrize(("stall_s", "alarm_expected"), [(0.3, False), (2.0, True)])
def test_transient_stall_does_not_trip_the_alarm_but_a_long_one_does(stall_s, alarm_expected):
    rng = np.random.default_rng(5)
    # Unloaded wheels spin up as in the paper's data (Q ~ 0.42, above the paper model's crossover).
    segments = [Segment(300, 0.25, 0.25), Segment(round(stall_s * 100), 0.42, 0.0), Segment(300, 0.25, 0.25)]
    noise = TraceNoise(body_time_constant_s=0.03)  # a sudden stall, not a slow stop
    trace = synthetic_trace(rng, segments, noise=noise)
    assert trace["entrapped_truth"].any()  # by the criterion the stall is a brief entrapment
    out = stream(NaiveBayesEntrapmentDetector(), trace, EntrapmentAlarm(hold_s=0.5))
    assert out["raised"].any() == alarm_expected


def test_partial_slip_is_slipping_not_entrapped():
    trace = synthetic_trace(
        np.random.default_rng(6),
        [Segment(300, 0.25, 0.25), Segment(100, 0.6, 0.15), Segment(300, 0.25, 0.25)],
    )
    out = stream(NaiveBayesEntrapmentDetector(), trace, EntrapmentAlarm())
    assert out["p_diverged"][330:400].mean() > 0.9  # the wheels do outrun the body
    assert out["p_entrapped"].max() < 0.5
    assert not out["raised"].any()


# -- contract: validation, state, determinism ----------------------------------------


def _inputs(n=None):
    arrays = [np.array(x, dtype=float) for x in (VA, WA, VM, WM)]
    return arrays if n is None else [np.tile(a, (n, 1)) for a in arrays]


@pytest.mark.parametrize("n", [None, 4])
@pytest.mark.parametrize("argument", range(4))
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_input_names_the_argument_and_leaves_state_unchanged(n, argument, bad):
    detector, twin = NaiveBayesEntrapmentDetector(), NaiveBayesEntrapmentDetector()
    good = _inputs(n)
    detector.update(*good)
    twin.update(*good)
    corrupted = [a.copy() for a in good]
    corrupted[argument][..., 1] = bad
    with pytest.raises(ValueError, match=TWISTS[argument]):
        detector.update(*corrupted)
    np.testing.assert_array_equal(detector.update(*good).p_entrapped, twin.update(*good).p_entrapped)


@pytest.mark.parametrize("n", [None, 3])
def test_a_rejected_first_update_leaves_no_state(n):
    detector = NaiveBayesEntrapmentDetector()
    bad = _inputs(n)
    bad[2] = bad[2] * np.nan
    with pytest.raises(ValueError, match="v_measured"):
        detector.update(*bad)
    assert detector.batch_shape is None
    assert detector.update(*_inputs(2)).p_entrapped.shape == (2,)


def test_overflowing_squares_are_reported_not_silently_accepted():
    huge = [a * 1e200 for a in _inputs(3)]
    with pytest.raises(ValueError, match="too large"):
        NaiveBayesEntrapmentDetector().update(*huge)


def test_shape_errors_name_the_argument():
    detector = NaiveBayesEntrapmentDetector()
    va, wa, vm, wm = _inputs(3)
    with pytest.raises(ValueError, match="w_measured"):
        detector.update(va, wa, vm, wm[:2])
    with pytest.raises(ValueError, match="v_assumed.*last dimension 3"):
        detector.update(va[:, :2], wa, vm, wm)
    with pytest.raises(ValueError, match="v_measured"):
        detector.update(va, wa, "fast", wm)
    assert detector.batch_shape is None  # nothing was accepted


def test_batch_shape_is_fixed_until_reset():
    detector = NaiveBayesEntrapmentDetector()
    detector.update(*_inputs(3))
    with pytest.raises(ValueError, match=r"batch shape \(3,\).*reset"):
        detector.update(*_inputs(2))
    detector.reset()
    assert detector.update(*_inputs(2)).p_entrapped.shape == (2,)
    fixed = NaiveBayesEntrapmentDetector(batch_shape=(4,))
    with pytest.raises(ValueError, match="batch shape"):
        fixed.update(*_inputs(3))


def test_reset_of_selected_rovers_restarts_only_them():
    rng = np.random.default_rng(2)
    va, wa, vm, wm = _random_streams(rng, 200, (3,))
    detector = NaiveBayesEntrapmentDetector()
    for k in range(100):
        detector.update(va[k], wa[k], vm[k], wm[k])
    before = NaiveBayesEntrapmentDetector()
    for k in range(100):
        before.update(va[k], wa[k], vm[k], wm[k])
    detector.reset(np.array([False, True, False]))
    fresh = NaiveBayesEntrapmentDetector()
    for k in range(100, 200):
        estimate = detector.update(va[k], wa[k], vm[k], wm[k])
        reference = before.update(va[k], wa[k], vm[k], wm[k])
        restarted = fresh.update(va[k][1], wa[k][1], vm[k][1], wm[k][1])
    np.testing.assert_allclose(estimate.p_diverged[[0, 2]], reference.p_diverged[[0, 2]], rtol=0)
    np.testing.assert_allclose(estimate.p_diverged[1], restarted.p_diverged, rtol=1e-12)
    with pytest.raises(ValueError, match="does not index"):
        detector.reset(7)


def test_estimates_are_read_only_snapshots():
    detector = NaiveBayesEntrapmentDetector()
    first_estimate = detector.update(*_inputs(2))
    kept = first_estimate.p_entrapped.copy()
    for _ in range(20):
        detector.update(*_inputs(2))
    np.testing.assert_array_equal(first_estimate.p_entrapped, kept)
    with pytest.raises(ValueError, match="read-only"):
        first_estimate.p_diverged[0] = 0.5


def test_same_inputs_give_bit_identical_outputs_and_instances_share_nothing():
    rng = np.random.default_rng(9)
    va, wa, vm, wm = _random_streams(rng, 300, (4,))
    a, b, other = (NaiveBayesEntrapmentDetector() for _ in range(3))
    for k in range(300):
        ea = a.update(va[k], wa[k], vm[k], wm[k])
        other.update(vm[k], wm[k], va[k], wa[k])  # interleaved, different data
        eb = b.update(va[k], wa[k], vm[k], wm[k])
        assert ea.p_entrapped.tobytes() == eb.p_entrapped.tobytes()


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"prior_diverged": 0.0}, "prior_diverged"),
        ({"prior_diverged": 1.0}, "prior_diverged"),
        ({"prior_stationary": float("nan")}, "prior_stationary"),
        ({"probability_floor": -1e-4}, "probability_floor"),
        ({"probability_floor": 0.5}, "probability_floor"),
        ({"recursion": "kalman"}, "recursion"),
        ({"update_interval_s": 0.0}, "update_interval_s"),
        ({"diverge_rate_per_s": -1.0}, "diverge_rate_per_s"),
        ({"start_rate_per_s": float("inf")}, "start_rate_per_s"),
        ({"model": "martian"}, "model"),
        ({"batch_shape": (0,)}, "batch_shape"),
    ],
)
def test_bad_configuration_is_rejected_by_name(kwargs, name):
    with pytest.raises(ValueError, match=name):
        NaiveBayesEntrapmentDetector(**kwargs)


def test_any_model_works_in_the_hmm():
    # A model fitted elsewhere (here: narrower, lower diverged mean) plugs in unchanged.
    model = EntrapmentModel(
        Gaussian(0.25, 0.002), HalfGaussian(0.002), Gaussian(0.24, 0.001), HalfGaussian(2e-4)
    )
    trace = paper_like_trace(np.random.default_rng(4), stuck_wheel_speed_mps=0.25)
    onset, end = truth_onset_and_end(trace["entrapped_truth"])
    out = stream(NaiveBayesEntrapmentDetector(model), trace)
    assert (first(out["p_entrapped"] > 0.5, onset) - onset) * 0.01 <= 1.0
    assert (first(out["p_entrapped"] < 0.5, end) - end) * 0.01 <= 1.0
    # The paper's model cannot see this entrapment: Q ~ 0.25 is below its 0.283 crossover.
    paper = stream(NaiveBayesEntrapmentDetector(PAPER_MODEL), trace)
    assert paper["p_entrapped"][onset:end].max() < 0.5


def test_default_model_is_the_one_fitted_on_simulated_data():
    # detect fit: the paper's and the authors' models flag no simulated entrapment.
    assert NaiveBayesEntrapmentDetector().model == SIM_MODEL


# -- windows: update_window over T samples equals T calls of update -------------------

FIELDS = ("q", "speed_mps", "p_diverged", "p_stationary", "p_entrapped")


def _streams(rng: np.random.Generator, steps: int, shape: tuple[int, ...]) -> list[np.ndarray]:
    """Driving, stalling and slipping mixed, so both filters swing through their whole range."""
    stuck = (np.arange(steps) // 20) % 3 == 1
    va = np.zeros((steps, *shape, 3))
    vm = np.zeros((steps, *shape, 3))
    va[..., 0] = 0.25
    vm[..., 0] = np.where(stuck, 0.0, 0.25).reshape(steps, *(1,) * len(shape))
    va += rng.normal(0.0, 0.02, va.shape)
    vm += rng.normal(0.0, 0.01, vm.shape)
    return [va, rng.normal(0.0, 0.05, va.shape), vm, rng.normal(0.0, 0.05, va.shape)]


@pytest.mark.parametrize("recursion", ["hmm", "paper"])
@pytest.mark.parametrize("shape", [(), (1,), (2,), (2, 3), (40,)])
def test_detector_windows_equal_single_updates(recursion, shape):
    # Up to 4 rovers and 64 samples (rovers x steps) take the float path, larger ones the array path:
    # for (2,) the 40-sample window takes the array path and the single updates the float one.
    arrays = _streams(np.random.default_rng(3), sum(WINDOWS), shape)
    ticks = NaiveBayesEntrapmentDetector(recursion=recursion)
    windows = NaiveBayesEntrapmentDetector(recursion=recursion)
    k = 0
    for chunk in by_windows(arrays):
        window = windows.update_window(*chunk)
        for j in range(len(chunk[0])):
            estimate = ticks.update(*(a[k + j] for a in arrays))
            for field in FIELDS:
                got, expected = getattr(window, field)[j], getattr(estimate, field)
                assert got.shape == shape
                np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-300, err_msg=field)
            np.testing.assert_array_equal(window.status[j], estimate.status)
        k += len(chunk[0])
    # Both end in the same state, so they keep agreeing sample by sample.
    after = [a[:1] for a in _streams(np.random.default_rng(4), 1, shape)]
    np.testing.assert_allclose(
        windows.update_window(*after).p_entrapped[0],
        ticks.update(*(a[0] for a in after)).p_entrapped,
        rtol=1e-12,
    )
    assert windows.batch_shape == ticks.batch_shape == shape


def test_detector_windows_of_a_batch_are_bit_identical_to_windows_of_single_rovers():
    # Windows of a few samples, like the env's (10 ticks of a few rovers): both take the float path.
    # (Across paths the results agree to rounding only, as the test above checks.)
    windows = (10, 3, 1, 7, 10)
    arrays = _streams(np.random.default_rng(5), sum(windows), (3,))
    batch = NaiveBayesEntrapmentDetector()
    singles = [NaiveBayesEntrapmentDetector() for _ in range(3)]
    for chunk in by_windows(arrays, windows):
        window = batch.update_window(*chunk)
        for i, single in enumerate(singles):
            one = single.update_window(*(a[:, i : i + 1] for a in chunk))
            assert one.p_entrapped[:, 0].tobytes() == window.p_entrapped[:, i].tobytes()


def test_detector_window_estimates_are_read_only_and_the_state_is_not_shared():
    arrays = _streams(np.random.default_rng(6), 10, (2,))
    detector = NaiveBayesEntrapmentDetector()
    window = detector.update_window(*arrays)
    kept = window.p_entrapped.copy()
    detector.update_window(*arrays)
    np.testing.assert_array_equal(window.p_entrapped, kept)
    for field in FIELDS:
        with pytest.raises(ValueError, match="read-only"):
            getattr(window, field)[0, 0] = 0.5


@pytest.mark.parametrize("argument", range(4))
def test_a_rejected_window_names_the_argument_and_leaves_the_state_unchanged(argument):
    arrays = _streams(np.random.default_rng(7), 12, (2,))
    detector, twin = NaiveBayesEntrapmentDetector(), NaiveBayesEntrapmentDetector()
    detector.update_window(*(a[:5] for a in arrays))
    twin.update_window(*(a[:5] for a in arrays))
    corrupted = [a[5:].copy() for a in arrays]
    corrupted[argument][4, 1, 2] = np.nan
    with pytest.raises(ValueError, match=TWISTS[argument]):
        detector.update_window(*corrupted)
    np.testing.assert_array_equal(
        detector.update_window(*(a[5:] for a in arrays)).p_entrapped,
        twin.update_window(*(a[5:] for a in arrays)).p_entrapped,
    )


def test_a_rejected_first_window_leaves_no_state_and_bad_shapes_are_named():
    arrays = _streams(np.random.default_rng(8), 6, (2,))
    detector = NaiveBayesEntrapmentDetector()
    bad = [a.copy() for a in arrays]
    bad[2][0] = np.inf
    with pytest.raises(ValueError, match="v_measured"):
        detector.update_window(*bad)
    assert detector.batch_shape is None
    with pytest.raises(ValueError, match=r"v_assumed must have shape \(T, \.\.\., 3\)"):
        detector.update_window(*(a[0, 0] for a in arrays))
    with pytest.raises(ValueError, match="T >= 1"):
        detector.update_window(*(a[:0] for a in arrays))
    with pytest.raises(ValueError, match="w_measured"):
        detector.update_window(*arrays[:3], arrays[3][:, :1])
    detector.update_window(*arrays)
    with pytest.raises(ValueError, match=r"batch shape \(2,\)"):
        detector.update_window(*(a[:, :1] for a in arrays))


def _floats_as_first_written(detector, arrays, steps):
    """The float path's loop before its loop was tuned (builtin min/max, one flat sample index)."""
    from detector.naive_bayes import LLR_LIMIT

    n = detector._n
    m = steps * n
    va, wa, vm, wm = (np.asarray(x).reshape(m, 3).tolist() for x in arrays)
    r00, r01, r11 = detector._r00, detector._r01, detector._r11
    (ad, bd, cd), (am, bm, cm) = detector._llr_f
    hmm = detector.recursion == "hmm"
    (keep_d, keep_m), (enter_d, enter_m) = detector._keep_f, detector._enter_f
    floor = detector.probability_floor if detector.recursion == "paper" else 0.0
    ceiling = 1.0 - floor
    p_d, p_m = detector._p.tolist()
    out = []
    for j in range(m):
        i = j % n
        (a0, a1, a2), (b0, b1, b2), (m0, m1, m2), (n0, n1, n2) = va[j], wa[j], vm[j], wm[j]
        dx, dy, dz = a0 - m0, a1 - m1, a2 - m2
        ev2 = dx * dx + dy * dy + dz * dz
        dx, dy, dz = b0 - n0, b1 - n1, b2 - n2
        ew2 = dx * dx + dy * dy + dz * dz
        s2 = m0 * m0 + m1 * m1 + m2 * m2
        q2 = r11 * ew2 + r00 * ev2
        if r01 != 0.0:
            q2 = max(q2 + 2.0 * r01 * math.sqrt(ev2 * ew2), 0.0)
        q, s = math.sqrt(q2), math.sqrt(s2)
        ld = max(min((ad * q + bd) * q + cd, LLR_LIMIT), -LLR_LIMIT)
        lm = max(min((am * s + bm) * s + cm, LLR_LIMIT), -LLR_LIMIT)
        pd, pm = p_d[i], p_m[i]
        if hmm:
            pd = pd * keep_d + enter_d
            pm = pm * keep_m + enter_m
        ed, em = math.exp(ld) * pd, math.exp(lm) * pm
        pd, pm = ed / ((1.0 - pd) + ed), em / ((1.0 - pm) + em)
        if floor > 0.0:
            pd = min(max(pd, floor), ceiling)
            pm = min(max(pm, floor), ceiling)
        p_d[i], p_m[i] = pd, pm
        out.append((q, s, pd, pm, pd * pm))
    return np.array(out).T, np.array([p_d, p_m])


@pytest.mark.parametrize("recursion", ["hmm", "paper"])
@pytest.mark.parametrize("weight", [AUTHORS_WEIGHT, [[1.0, 0.3], [0.3, 0.2]], [[1.0, -0.4], [-0.4, 0.2]]])
@pytest.mark.parametrize("shape", [(1,), (2,), (4,)])
def test_the_float_path_keeps_the_bits_of_its_first_loop(recursion, weight, shape):
    # Extreme speeds saturate the log-likelihood ratios at both limits; an exact stop gives Q = 0.
    model = EntrapmentModel(
        SIM_MODEL.diverged, SIM_MODEL.consistent, SIM_MODEL.moving, SIM_MODEL.stopped, weight
    )
    rng = np.random.default_rng(11)
    kwargs = dict(recursion=recursion, probability_floor=1e-3, batch_shape=shape)
    detector, reference = (
        NaiveBayesEntrapmentDetector(model, **kwargs),
        NaiveBayesEntrapmentDetector(model, **kwargs),
    )
    for steps in (5, 10, 1, 16, 5, 5):
        arrays = [rng.normal(0, 0.3, (steps, *shape, 3)) * rng.choice([0.0, 1.0, 1e3], (steps, *shape, 1))]
        arrays += [rng.normal(0, 0.3, (steps, *shape, 3)) for _ in range(3)]
        arrays[2][0] = arrays[0][0]
        arrays[3][0] = arrays[1][0]
        expected, state = _floats_as_first_written(reference, arrays, steps)
        reference._p = state
        window = detector.update_window(*arrays)
        for row, field in zip(
            expected, ("q", "speed_mps", "p_diverged", "p_stationary", "p_entrapped"), strict=True
        ):
            assert getattr(window, field).ravel().tobytes() == row.tobytes(), field
    assert detector._p.tobytes() == reference._p.tobytes()
