"""The paper's Naive Bayes entrapment detector, with its literal recursion and an HMM filter.

Two binary variables are tracked per rover: divergence ``D`` (odometry vs
measurement, from ``Q``) and movement ``M`` (from the measured speed
``|v_m|``). ``P(entrapped) = P(D = diverged) P(M = stopped)``.

``recursion="paper"``
    The prior of each step is the previous posterior, then each probability is
    clamped to ``[floor, 1 - floor]`` (the authors' fix). With ``floor = 0``
    this is the paper's literal rule: in double precision both posteriors reach
    exactly 0 or 1 within a few hundred steps of normal driving and stay there,
    so the rule cannot flag an entrapment that starts later.
``recursion="hmm"`` (default)
    A two-state forward filter per variable with sticky transitions, ``prior_t
    = T posterior_{t-1}``. Switching rates are given per second and turned into
    the exact per-step transition matrix ``expm(G dt)`` (about ``1 - exp(-rate
    dt)`` per switch), so the prior dynamics do not depend on the sensor rate.
    The transitions bound how far a posterior can saturate, so it reacts to an
    entrapment after hours of driving and falls again once the rover is freed.

Missing samples. ``update`` and ``update_window`` take an optional ``valid``
mask (a velocity reference in an outage has no sample): a missing sample is
skipped, its values (NaN or a held reading) never read. The rover's posteriors
hold their last values through it (no correction and no transition), and the
estimate's ``q`` and ``speed_mps`` are NaN there, so no run of missing samples
can raise an alarm. Without a mask, or with every sample present, the results
are those of the plain update, bit for bit.

Each update costs one pass of a few fused array operations over the batch;
a few rovers (up to 4, and 64 rover-samples) take a pure-float path instead
(same math, no array overhead). ``update_window`` folds in several consecutive samples per rover in
one call (the environment's sensor ticks of one control step).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum
from functools import cached_property
from typing import Literal

import numpy as np

from detector.model import SIM_MODEL, AnyModel, get_model
from detector.protocol import RoverSelection
from detector.speed_model import SpeedAwareModel
from detector.validation import (
    check_batch_shape,
    missing_samples,
    non_negative_float,
    open_unit_float,
    positive_float,
    report_non_finite,
    twist_arrays,
    without_missing,
)

TWIST_NAMES = ("v_assumed", "w_assumed", "v_measured", "w_measured")

#: Log-likelihood ratios are limited to this magnitude so ``exp`` never
#: overflows; exp(700) ~ 1e304 already saturates any posterior whose prior is
#: above 1e-300, so the literal rule's saturation is unaffected.
LLR_LIMIT = 700.0

Recursion = Literal["hmm", "paper"]

#: Updates of at most this many rovers and samples (rovers times steps) run on Python floats,
#: where numpy's fixed cost per call would dominate; larger ones on arrays.
_FLOAT_PATH_MAX_ROVERS = 4
_FLOAT_PATH_MAX_SAMPLES = 64


class RoverStatus(IntEnum):
    """The paper's four statuses, in the order of ``status_probabilities``."""

    ENTRAPPED = 0  # diverged and stopped
    SLIPPING = 1  # diverged and moving
    MOVING = 2  # consistent and moving
    STOPPED = 3  # consistent and stopped


@dataclass(frozen=True)
class StatusEstimate:
    """One update's output for a batch of rovers; arrays are read-only.

    Attributes:
        q: the weighted divergence ``Q`` of this sample.
        speed_mps: measured speed ``|v_m|``.
        p_diverged: posterior ``P(D = diverged)``.
        p_stationary: posterior ``P(M = stopped)``.
        p_entrapped: ``p_diverged * p_stationary``.
    """

    q: np.ndarray
    speed_mps: np.ndarray
    p_diverged: np.ndarray
    p_stationary: np.ndarray
    p_entrapped: np.ndarray

    @property
    def score(self) -> np.ndarray:
        """The streaming-protocol score (here the probability of entrapment)."""
        return self.p_entrapped

    @cached_property
    def status_probabilities(self) -> np.ndarray:
        """(..., 4) probabilities ordered as :class:`RoverStatus`."""
        d, s = self.p_diverged, self.p_stationary
        return np.stack([d * s, d * (1.0 - s), (1.0 - d) * (1.0 - s), (1.0 - d) * s], axis=-1)

    @cached_property
    def status(self) -> np.ndarray:
        """Most probable :class:`RoverStatus` per rover (int8 codes)."""
        return np.argmax(self.status_probabilities, axis=-1).astype(np.int8)

    @cached_property
    def moving(self) -> np.ndarray:
        """Rover seen moving (moving or slipping): ``P(M = stopped) < 0.5``."""
        return self.p_stationary < 0.5


def _readonly(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array


#: The posteriors of a detector without state: zero rovers.
_NO_POSTERIORS = _readonly(np.empty((2, 0)))


class NaiveBayesEntrapmentDetector:
    """Batched streaming entrapment detector (see the module docstring).

    Args:
        model: likelihoods and weight R (an :class:`EntrapmentModel`, a
            :class:`~detector.speed_model.SpeedAwareModel` whose likelihoods also
            depend on the assumed speed, or a preset name).
        recursion: ``"hmm"`` (default) or ``"paper"``.
        prior_diverged: initial ``P(D = diverged)``.
        prior_stationary: initial ``P(M = stopped)``.
        probability_floor: clamp of the paper recursion, in [0, 0.5); 0 is the
            literal rule. The HMM ignores it: its transitions already keep the
            posteriors off 0 and 1.
        update_interval_s: time between samples, used to convert the rates.
        diverge_rate_per_s, reconverge_rate_per_s: HMM switching rates
            consistent -> diverged and diverged -> consistent.
        stop_rate_per_s, start_rate_per_s: HMM switching rates moving ->
            stopped and stopped -> moving. The defaults (0.05 and 0.5 per
            second) say a priori that divergences and stops begin about once
            per 20 s and last about 2 s; what matters more is the floor they
            put under each posterior (5e-4 per step at 100 Hz), which keeps a
            few strong samples enough to flip it after any time of driving.
        batch_shape: fix the batch shape now instead of at the first update.

    Attributes:
        transition_matrices: (2, 2, 2) per-step transition matrices of the D and
            M filters over ``[alarm state (diverged / stopped), other state]``,
            ``T[i, j] = P(j at t | i at t-1)``; identities for the paper recursion.

    The priors are the belief one update interval before the first sample
    (the HMM applies its transition once before the first correction).
    """

    default_threshold = 0.5
    score_is_probability = True

    def __init__(
        self,
        model: AnyModel | str = SIM_MODEL,
        recursion: Recursion = "hmm",
        prior_diverged: float = 0.01,
        prior_stationary: float = 0.99,
        probability_floor: float = 1e-4,
        update_interval_s: float = 0.01,
        diverge_rate_per_s: float = 0.05,
        reconverge_rate_per_s: float = 0.5,
        stop_rate_per_s: float = 0.05,
        start_rate_per_s: float = 0.5,
        batch_shape: tuple[int, ...] | None = None,
    ) -> None:
        self.model = get_model(model)
        if recursion not in ("hmm", "paper"):
            raise ValueError(f"recursion must be 'hmm' or 'paper', got {recursion!r}")
        self.recursion: Recursion = recursion
        self.prior_diverged = open_unit_float("prior_diverged", prior_diverged)
        self.prior_stationary = open_unit_float("prior_stationary", prior_stationary)
        self.probability_floor = non_negative_float("probability_floor", probability_floor)
        if self.probability_floor >= 0.5:
            raise ValueError(f"probability_floor must be below 0.5, got {probability_floor!r}")
        self.update_interval_s = positive_float("update_interval_s", update_interval_s)
        self.diverge_rate_per_s = non_negative_float("diverge_rate_per_s", diverge_rate_per_s)
        self.reconverge_rate_per_s = non_negative_float("reconverge_rate_per_s", reconverge_rate_per_s)
        self.stop_rate_per_s = non_negative_float("stop_rate_per_s", stop_rate_per_s)
        self.start_rate_per_s = non_negative_float("start_rate_per_s", start_rate_per_s)
        dt = self.update_interval_s
        # Per-step switching probabilities into the "alarm" state (diverged,
        # stopped) and out of it, per filter row [D, M]. The paper's recursion
        # has no transitions at all.
        hmm = self.recursion == "hmm"
        rates = (
            (self.diverge_rate_per_s, self.reconverge_rate_per_s),
            (self.stop_rate_per_s, self.start_rate_per_s),
        )
        enter, leave = np.array([switch_probabilities(e, lv, dt) for e, lv in rates]).T * hmm
        matrices = [[[1.0 - lv, lv], [en, 1.0 - en]] for en, lv in zip(enter, leave, strict=True)]
        self.transition_matrices = _readonly(np.array(matrices))
        self._enter = enter[:, None]
        self._keep = (1.0 - enter - leave)[:, None]
        self._enter_f = tuple(enter.tolist())
        self._keep_f = tuple((1.0 - enter - leave).tolist())
        self._prior = np.array([[self.prior_diverged], [self.prior_stationary]])

        weight = self.model.weight
        self._r00, self._r01, self._r11 = weight[0][0], weight[0][1], weight[1][1]
        # A speed-aware model's ratios depend on each sample's assumed speed: no fixed coefficients.
        self._speed_model = self.model if isinstance(self.model, SpeedAwareModel) else None
        coefficients = (
            np.zeros((2, 3))
            if isinstance(self.model, SpeedAwareModel)
            else self.model.log_likelihood_ratio_coefficients()
        )
        self._llr = coefficients[:, :, None]  # (2, 3, 1): broadcast over the batch
        self._llr_f = tuple(tuple(row) for row in coefficients.tolist())

        # No state until the first update (or after reset()): no batch shape, and no posteriors.
        self._batch_shape: tuple[int, ...] | None = None
        self._p: np.ndarray = _NO_POSTERIORS  # (2, n): rows P(D = diverged), P(M = stopped)
        if batch_shape is not None:
            self._allocate(tuple(int(k) for k in batch_shape))

    # -- state ---------------------------------------------------------------

    @property
    def batch_shape(self) -> tuple[int, ...] | None:
        """Batch shape of the current filter state (None before the first update)."""
        return self._batch_shape

    def _allocate(self, batch_shape: tuple[int, ...]) -> None:
        if any(k <= 0 for k in batch_shape):
            raise ValueError(f"batch_shape must have positive sizes, got {batch_shape}")
        n = math.prod(batch_shape)
        self._batch_shape = batch_shape
        self._n = n
        self._p = _readonly(np.repeat(self._prior, n, axis=1))
        # Scratch buffers owned by this instance (never shared, never returned).
        self._diff = np.empty((3, n, 3))
        self._sq = np.empty((3, n))
        self._work = np.empty((2, n))
        self._work2 = np.empty((2, n))

    def reset(self, rovers: RoverSelection | None = None) -> None:
        """Forget all state (``rovers=None``; the batch shape may then change), or
        restart the filters of the rovers selected by an index or boolean mask."""
        if rovers is None:
            self._batch_shape = None
            self._p = _NO_POSTERIORS
            return
        shape = self._batch_shape
        if shape is None:
            raise ValueError("reset(rovers=...) needs filter state; none exists before the first update")
        selected = np.zeros(shape, dtype=bool)
        try:
            selected[rovers] = True
        except IndexError as error:
            raise ValueError(f"rovers={rovers!r} does not index batch shape {shape}: {error}") from None
        self._p = _readonly(np.where(selected.reshape(1, self._n), self._prior, self._p))

    # -- update --------------------------------------------------------------

    def update(
        self,
        v_assumed: object,
        w_assumed: object,
        v_measured: object,
        w_measured: object,
        valid: object = None,
    ) -> StatusEstimate:
        """Fold in one sample per rover.

        Args:
            v_assumed, w_assumed: (..., 3) linear (m/s) and angular (rad/s)
                velocity from wheel odometry, body frame.
            v_measured, w_measured: (..., 3) the same from an independent sensor.
            valid: None (every sample present) or a (...) bool mask; a rover
                whose sample is missing (False) holds its posteriors, and its
                ``q`` and ``speed_mps`` are NaN (its values are not read).

        Raises:
            ValueError: non-finite values of a present sample, mismatched shapes,
                a bad mask, or a batch shape different from the current state's.
                The state is then unchanged.
        """
        arrays = twist_arrays(TWIST_NAMES, (v_assumed, w_assumed, v_measured, w_measured))
        batch = arrays[0].shape[:-1]
        return self._fold(arrays, 1, batch, batch, valid)

    def update_window(
        self,
        v_assumed: object,
        w_assumed: object,
        v_measured: object,
        w_measured: object,
        valid: object = None,
    ) -> StatusEstimate:
        """Fold in ``T`` consecutive samples per rover at once, as ``T`` calls of :meth:`update` would.

        A window of many samples computes the features and likelihood ratios
        in one vectorised pass and only the two-state recursion steps through
        the samples; a window of a few (up to 4 rovers and 64 rover-samples,
        e.g. one env control step) runs on Python floats. Either way a window costs little
        more than one update, and the results agree with ``T`` single updates
        to rounding (bit for bit when both take the same path).

        Args:
            v_assumed, w_assumed, v_measured, w_measured: (T, ..., 3) arrays,
                sample ``k`` of the window at index ``k``; the middle axes are
                the batch of rovers, as in :meth:`update`.
            valid: None or a (T, ...) bool mask of the samples present, as in :meth:`update`.

        Returns:
            A :class:`StatusEstimate` whose arrays have the leading time axis
            ``T``: entry ``k`` is the estimate after sample ``k``.

        Raises:
            ValueError: as :meth:`update`, or an empty window. The state is then unchanged.
        """
        arrays = twist_arrays(TWIST_NAMES, (v_assumed, w_assumed, v_measured, w_measured))
        shape = arrays[0].shape
        if len(shape) < 2 or shape[0] < 1:
            raise ValueError(
                f"{TWIST_NAMES[0]} must have shape (T, ..., 3) with T >= 1 samples, got shape {shape}"
            )
        steps, batch = shape[0], shape[1:-1]
        return self._fold(arrays, steps, batch, (steps, *batch), valid)

    def _fold(
        self,
        arrays: list[np.ndarray],
        steps: int,
        batch: tuple[int, ...],
        shape: tuple[int, ...],
        valid: object,
    ) -> StatusEstimate:
        """:meth:`_estimate` for a batch of rovers, which the first update fixes and later ones must keep."""
        missing = missing_samples("valid", valid, shape)
        if missing is not None:
            arrays = without_missing(arrays, missing)
        first = self._batch_shape is None
        if first:
            self._allocate(batch)
        else:
            check_batch_shape(self._batch_shape, batch, type(self).__name__)
        try:
            return self._estimate(arrays, steps, shape, None if missing is None else missing.reshape(-1))
        except ValueError:
            if first:  # a rejected first update must not fix the batch shape either
                self.reset()
            raise

    def _estimate(
        self, arrays: list[np.ndarray], steps: int, shape: tuple[int, ...], missing: np.ndarray | None
    ) -> StatusEstimate:
        """Fold in ``steps`` samples of every rover; the estimate's arrays get ``shape``.

        ``missing`` is None or a (steps * n,) bool array (steps slowest) of the samples to skip.

        A few rovers and samples go through Python floats, where numpy's fixed
        cost per call would dominate; more through arrays. Both do the same
        operations in the same order; they differ only in the last bits of
        ``exp``. Either raises before touching the state.
        """
        if self._n <= _FLOAT_PATH_MAX_ROVERS and steps * self._n <= _FLOAT_PATH_MAX_SAMPLES:
            q, s, pd, pm, pe = self._floats(arrays, steps, missing)
        else:
            q, s, pd, pm, pe = self._arrays(arrays, steps, missing)
        return StatusEstimate(
            q=q.reshape(shape),
            speed_mps=s.reshape(shape),
            p_diverged=pd.reshape(shape),
            p_stationary=pm.reshape(shape),
            p_entrapped=pe.reshape(shape),
        )

    def _arrays(
        self, arrays: list[np.ndarray], steps: int, missing: np.ndarray | None
    ) -> tuple[np.ndarray, ...]:
        """``(q, speed, p_diverged, p_stationary, p_entrapped)``, read-only, (steps, n) or (steps * n,)."""
        n = self._n
        m = steps * n
        if steps == 1:
            scratch = (self._diff, self._sq, self._work)
        else:
            scratch = (np.empty((3, m, 3)), np.empty((3, m)), np.empty((2, m)))
        f, ratio = self._likelihood_ratios(arrays, m, scratch)
        # (T, 2, n): one contiguous (2, n) block per step; for one step the scratch row is that block.
        ratio = ratio.reshape(2, steps, n).transpose(1, 0, 2)
        if steps > 1:
            ratio = np.ascontiguousarray(ratio)
        posterior = np.empty((steps, 2, n))  # fresh: returned, and its last step kept as the state
        held = None if missing is None else missing.reshape(steps, 1, n)
        p = self._p
        for k in range(steps):
            self._correct(ratio[k], p, self._work2, posterior[k])
            if held is not None:
                np.copyto(posterior[k], p, where=held[k])  # a missing sample changes nothing
            p = posterior[k]
        self._p = _readonly(posterior[-1])
        if missing is not None:
            f[:, missing] = np.nan
        p_entrapped = np.multiply(posterior[:, 0], posterior[:, 1])
        for array in (f, posterior, p_entrapped):
            _readonly(array)
        return f[0], f[1], posterior[:, 0], posterior[:, 1], p_entrapped

    def _floats(
        self, arrays: list[np.ndarray], steps: int, missing: np.ndarray | None
    ) -> tuple[np.ndarray, ...]:
        """The same as :meth:`_arrays` on Python floats, sample by sample (rovers fastest)."""
        n = self._n
        m = steps * n
        va, wa, vm, wm = (x.reshape(m, 3).tolist() for x in arrays)
        r00, r01, r11 = self._r00, self._r01, self._r11
        two_r01 = 2.0 * r01
        (ad, bd, cd), (am, bm, cm) = self._llr_f
        hmm = self.recursion == "hmm"
        (keep_d, keep_m), (enter_d, enter_m) = self._keep_f, self._enter_f
        floor = self.probability_floor if self.recursion == "paper" else 0.0
        ceiling = 1.0 - floor
        limit, exp, sqrt, isfinite = LLR_LIMIT, math.exp, math.sqrt, math.isfinite
        speed_model = self._speed_model
        p_d, p_m = self._p.tolist()
        out: list[float] = []
        rovers = range(n)
        samples = zip(va, wa, vm, wm, strict=True)
        skips = None if missing is None else iter(missing.tolist())
        nan = math.nan
        for _ in range(steps):
            # The next n samples, one per rover (zip stops at the rovers without drawing another).
            for i, sample in zip(rovers, samples, strict=False):
                if skips is not None and next(skips):
                    pd, pm = p_d[i], p_m[i]
                    out += (nan, nan, pd, pm, pd * pm)
                    continue
                (a0, a1, a2), (b0, b1, b2), (m0, m1, m2), (n0, n1, n2) = sample
                dx, dy, dz = a0 - m0, a1 - m1, a2 - m2
                ev2 = dx * dx + dy * dy + dz * dz
                dx, dy, dz = b0 - n0, b1 - n1, b2 - n2
                ew2 = dx * dx + dy * dy + dz * dz
                s2 = m0 * m0 + m1 * m1 + m2 * m2
                q2 = r11 * ew2 + r00 * ev2
                if r01 != 0.0:
                    q2 = q2 + two_r01 * sqrt(ev2 * ew2)
                    q2 = 0.0 if 0.0 > q2 else q2  # max(q2, 0.0), the builtin's result for -0.0 and NaN too
                if not isfinite(q2 + s2):
                    report_non_finite(TWIST_NAMES, arrays)
                q, s = sqrt(q2), sqrt(s2)
                # max(min(x, limit), -limit) as conditional expressions (NaN passes through both).
                if speed_model is not None:
                    ld, lm = speed_model.log_ratios_float(
                        q, s, a0 * a0 + a1 * a1 + a2 * a2, b0 * b0 + b1 * b1 + b2 * b2
                    )
                else:
                    ld = (ad * q + bd) * q + cd
                    ld = -limit if ld < -limit else (limit if ld > limit else ld)
                    lm = (am * s + bm) * s + cm
                    lm = -limit if lm < -limit else (limit if lm > limit else lm)
                pd, pm = p_d[i], p_m[i]
                if hmm:
                    pd = pd * keep_d + enter_d
                    pm = pm * keep_m + enter_m
                ed, em = exp(ld) * pd, exp(lm) * pm
                pd, pm = ed / ((1.0 - pd) + ed), em / ((1.0 - pm) + em)
                if floor > 0.0:
                    pd = min(max(pd, floor), ceiling)
                    pm = min(max(pm, floor), ceiling)
                p_d[i], p_m[i] = pd, pm
                out += (q, s, pd, pm, pd * pm)
        self._p = _readonly(np.array([p_d, p_m]))
        # One read-only allocation holds every output; its rows are the five fields.
        values = _readonly(np.array(out).reshape(m, 5).T)
        return values[0], values[1], values[2], values[3], values[4]

    def _likelihood_ratios(
        self, arrays: list[np.ndarray], m: int, scratch: tuple[np.ndarray, np.ndarray, np.ndarray]
    ) -> tuple[np.ndarray, np.ndarray]:
        """Features ``[Q, |v_m|]`` (2, m), fresh, and alarm-state likelihood ratios (2, m), in ``scratch``.

        ``m`` samples (rovers, or rovers times steps) side by side; ``scratch``
        holds (3, m, 3), (3, m) and (2, m) buffers. Raises the ValueError naming
        a non-finite argument before any state is touched.
        """
        va, wa, vm, wm = (a.reshape(m, 3) for a in arrays)
        diff, sq, work = scratch
        # Bad inputs (NaN, inf, huge values) are reported below by name; their
        # RuntimeWarnings on the way would only be noise.
        with np.errstate(over="ignore", invalid="ignore"):
            np.subtract(va, vm, out=diff[0])
            np.subtract(wa, wm, out=diff[1])
            np.multiply(diff[:2], diff[:2], out=diff[:2])
            np.multiply(vm, vm, out=diff[2])
            # Rows e_v^2, e_w^2, |v_m|^2, summed x + y + z in the scalar path's order.
            np.add(diff[..., 0], diff[..., 1], out=sq)
            np.add(sq, diff[..., 2], out=sq)
            # Q^2 goes into sq[1], so sq[1:] holds the squared features [Q^2, |v_m|^2].
            if self._r01 != 0.0:
                np.multiply(sq[0], sq[1], out=work[0])
                np.sqrt(work[0], out=work[0])
                np.multiply(work[0], 2.0 * self._r01, out=work[0])
            np.multiply(sq[1], self._r11, out=sq[1])
            if self._r00 != 1.0:
                np.multiply(sq[0], self._r00, out=sq[0])
            np.add(sq[1], sq[0], out=sq[1])
            if self._r01 != 0.0:
                np.add(sq[1], work[0], out=sq[1])
                np.maximum(sq[1], 0.0, out=sq[1])  # rounding can push a PSD form just below 0
        f2 = sq[1:]
        # NaN/inf in any argument propagates into these sums; one reduction
        # checks all four inputs, the slow search only runs on failure.
        if not math.isfinite(float(np.add.reduce(f2, axis=None))):
            report_non_finite(TWIST_NAMES, arrays)

        f = np.sqrt(f2)  # fresh: rows Q, |v_m| are returned
        llr = work
        if self._speed_model is not None:
            u = self._speed_model.assumed_speed_from_squares(np.sum(va * va, axis=1), np.sum(wa * wa, axis=1))
            np.exp(self._speed_model.log_ratios(f[0], f[1], u), out=llr)
            return f, llr
        a, b, c = self._llr[:, 0], self._llr[:, 1], self._llr[:, 2]
        np.multiply(f, a, out=llr)
        np.add(llr, b, out=llr)
        np.multiply(llr, f, out=llr)
        np.add(llr, c, out=llr)
        # minimum/maximum rather than clip: the same result without clip's Python-level dispatch.
        np.minimum(llr, LLR_LIMIT, out=llr)
        np.maximum(llr, -LLR_LIMIT, out=llr)
        np.exp(llr, out=llr)  # likelihood ratio of the alarm state
        return f, llr

    def _correct(self, ratio: np.ndarray, p: np.ndarray, work: np.ndarray, out: np.ndarray) -> None:
        """One Bayes step of both filters: posterior (2, n) into ``out`` from ``p`` and the ratios.

        ``ratio`` is overwritten; ``work`` is a (2, n) scratch buffer that must not alias ``p``.
        """
        if self.recursion == "hmm":
            prior = work
            np.multiply(p, self._keep, out=prior)
            np.add(prior, self._enter, out=prior)
        else:
            prior = p
        np.multiply(ratio, prior, out=ratio)  # numerator of Bayes' rule
        np.subtract(1.0, prior, out=work)
        np.add(work, ratio, out=work)  # denominator
        np.divide(ratio, work, out=out)
        floor = self.probability_floor
        if self.recursion == "paper" and floor > 0.0:
            np.clip(out, floor, 1.0 - floor, out=out)


def switch_probabilities(
    enter_rate_per_s: float, leave_rate_per_s: float, interval_s: float
) -> tuple[float, float]:
    """Per-step probabilities ``(enter, leave)`` of a two-state Markov chain with switching rates per second.

    The exact transition matrix over ``interval_s`` is ``expm(G dt)`` for the
    generator ``G = [[-leave, leave], [enter, -enter]]``, which for two states is
    ``I + G (1 - exp(-(enter + leave) dt)) / (enter + leave)``. Composing ``k``
    steps of ``dt`` therefore gives exactly one step of ``k dt``: the filter's
    prior dynamics do not depend on the sensor rate. For small rates each
    probability is about ``1 - exp(-rate dt)``.
    """
    total = enter_rate_per_s + leave_rate_per_s
    if total == 0.0:
        return 0.0, 0.0
    scale = -math.expm1(-total * interval_s) / total
    return enter_rate_per_s * scale, leave_rate_per_s * scale


__all__ = [
    "LLR_LIMIT",
    "NaiveBayesEntrapmentDetector",
    "RoverStatus",
    "StatusEstimate",
    "TWIST_NAMES",
    "switch_probabilities",
]
