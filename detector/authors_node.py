"""The authors' entrapment node as they deployed it: 10 Hz, planar features, decay filter, argmax latch.

The Roverside Assistance team's ROS node (``scripts/entrapment_detector.py``
with ``scripts/DecayFilter.py`` of their entrapment repository), algorithm for
algorithm. At each tick of its own rate (10 Hz) it reads the latest wheel
odometry and reference odometry and

1. reduces each to the 2-vector ``(|(v_x, v_y)|, w_z)``: planar speed and yaw
   rate, normed *before* smoothing;
2. smooths each stream with a decay filter: the weighted mean of the last
   ``window`` ticks with weights ``decay^age``, normalised over the ticks held;
3. computes ``L = sqrt(e^T R e)`` of ``e = X - Y``, the filtered difference;
4. multiplies the previous posteriors by the likelihoods of ``L`` (divergence)
   and of the filtered reference speed ``Y_0`` (movement) and normalises, each
   probability then clamped to ``[floor, 1 - floor]`` without renormalising;
5. takes the argmax of ``(entrapped, slipping, stopped, moving)`` and latches:
   "entrapped" stays through later "stopped" ticks and clears on one
   "slipping" or "moving" tick.

Between its ticks the node publishes nothing new, so the estimate holds. A
missing reference sample (``valid`` False) leaves the node with the last one it
received, as its subscriber does. Where both likelihoods of a variable underflow
to zero the node would divide by zero; here that posterior holds instead.

:class:`~detector.baselines.AuthorsClampedDetector` is the project's variant
(the paper's 3-axis features smoothed before the norm, run at the sensor rate):
a different detector, kept under its own name.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from detector.baselines import _Batched
from detector.model import AUTHORS_MODEL, EntrapmentModel, get_fixed_model
from detector.protocol import RoverSelection
from detector.validation import (
    check_batch_shape,
    missing_samples,
    open_unit_float,
    positive_float,
    positive_int,
    twist_arrays,
)

TWIST_NAMES = ("v_assumed", "w_assumed", "v_measured", "w_measured")
#: The node's status order (``p_health``) and the codes of :attr:`NodeEstimate.status`.
NODE_STATUSES = ("entrapped", "slipping", "stopped", "moving")
ENTRAPPED, SLIPPING, STOPPED, MOVING = range(4)


def _normpdf(x: np.ndarray, mean: float, var: float) -> np.ndarray:
    # The node's own expression, so the posteriors match it to the last bit.
    return np.exp(-((x - mean) ** 2) / (2 * var)) / np.sqrt(2 * np.pi * var)


def _density(density, x: np.ndarray) -> np.ndarray:
    """A model density in the node's arithmetic: a half-normal is twice the normal at 0."""
    if hasattr(density, "mean"):
        return _normpdf(x, density.mean, density.var)
    return _normpdf(x, 0.0, density.var) * 2


@dataclass(frozen=True)
class NodeEstimate:
    """The node's output after an update, per rover (read-only arrays).

    Attributes:
        divergence: the node's divergence feature ``L`` of the last tick.
        speed_mps: the filtered planar reference speed ``Y_0`` of the last tick.
        p_diverged: posterior ``P(D = diverged)``.
        p_moving, p_stopped: the two components of the movement posterior (the node clamps each, so
            they need not sum to 1 exactly).
        status: argmax of the four status probabilities (``NODE_STATUSES`` order).
        latched: the node's filtered status is "entrapped".
    """

    divergence: np.ndarray
    speed_mps: np.ndarray
    p_diverged: np.ndarray
    p_moving: np.ndarray
    p_stopped: np.ndarray
    status: np.ndarray
    latched: np.ndarray

    @property
    def p_entrapped(self) -> np.ndarray:
        """``P(diverged) P(stopped)``, the node's ``health/prob/entrapped``."""
        return self.p_diverged * self.p_stopped

    @property
    def p_stationary(self) -> np.ndarray:
        """``p_stopped``, under the name :class:`~detector.naive_bayes.StatusEstimate` uses."""
        return self.p_stopped

    @property
    def q(self) -> np.ndarray:
        """``divergence``, under the name :class:`~detector.naive_bayes.StatusEstimate` uses."""
        return self.divergence

    @property
    def score(self) -> np.ndarray:
        """The streaming-protocol score: ``p_entrapped``."""
        return self.p_entrapped

    @property
    def moving(self) -> np.ndarray:
        """The last tick's argmax was "slipping" or "moving" (what clears the node's latch)."""
        return (self.status == SLIPPING) | (self.status == MOVING)


class AuthorsNodeDetector(_Batched):
    """The deployed node (see the module docstring), batched over rovers, fed at the sensor rate.

    Args:
        model: the four densities and the weight ``R`` (default: the node's re-tuned model).
        decay: the decay filter's factor ``d``.
        window: ticks the decay filter holds.
        node_rate_hz: the node's loop rate; it ticks on every ``1 / (node_rate_hz * update_interval_s)``-th
            sample, the first one included, using that sample (the latest it received).
        update_interval_s: the interval of the samples :meth:`update` is fed.
        prior_diverged, prior_moving: the node's initial posteriors.
        probability_floor: the clamp of every probability.
    """

    default_threshold = 0.5
    score_is_probability = True

    def __init__(
        self,
        model: EntrapmentModel | str = AUTHORS_MODEL,
        decay: float = 0.95,
        window: int = 16,
        node_rate_hz: float = 10.0,
        update_interval_s: float = 0.01,
        prior_diverged: float = 0.01,
        prior_moving: float = 0.01,
        probability_floor: float = 1e-4,
    ) -> None:
        self.model = get_fixed_model(model)
        self.decay = open_unit_float("decay", decay)
        self.window = positive_int("window", window)
        self.node_rate_hz = positive_float("node_rate_hz", node_rate_hz)
        super().__init__(update_interval_s, 0.0)
        stride = 1.0 / (self.node_rate_hz * self.update_interval_s)
        if stride < 1 - 1e-9 or abs(stride - round(stride)) > 1e-6 * stride:
            raise ValueError(
                f"node_rate_hz={node_rate_hz!r} must divide the sample rate 1/update_interval_s="
                f"{1.0 / self.update_interval_s:g} Hz evenly"
            )
        self.stride = round(stride)
        self.prior_diverged = open_unit_float("prior_diverged", prior_diverged)
        self.prior_moving = open_unit_float("prior_moving", prior_moving)
        self.probability_floor = open_unit_float("probability_floor", probability_floor)
        self._weights = self.decay ** np.arange(self.window)
        (r00, r01), (r10, r11) = self.model.weight
        self._r = np.array([[r00, r01], [r10, r11]], dtype=float)

    def _restart(self, rovers: RoverSelection) -> None:
        assert self._shape is not None
        index = np.zeros(self._shape, dtype=bool)
        index[rovers] = True
        self._start(index)

    def _allocate(self, shape: tuple[int, ...]) -> None:
        self._shape = shape
        self._history = np.zeros((self.window, *shape, 2, 2))  # (age slot, ..., X|Y, 2-vector)
        self._count = np.zeros(shape, dtype=int)
        self._samples = np.zeros(shape, dtype=int)
        self._latest = np.zeros((*shape, 4, 3))
        # Both components of each posterior, as the node keeps them: after its clamp they need not
        # sum to 1 in floating point, and the next update multiplies each by its own likelihood.
        self._p_d = np.zeros((*shape, 2))
        self._p_m = np.zeros((*shape, 2))
        self._l = np.full(shape, np.nan)
        self._speed = np.full(shape, np.nan)
        self._status = np.full(shape, STOPPED, dtype=np.int8)
        self._latched = np.zeros(shape, dtype=bool)
        self._start(np.ones(shape, dtype=bool))

    def _start(self, rovers: np.ndarray) -> None:
        self._history[:, rovers] = 0.0
        self._count[rovers] = 0
        self._samples[rovers] = 0
        self._p_d[rovers] = (self.prior_diverged, 1.0 - self.prior_diverged)
        self._p_m[rovers] = (self.prior_moving, 1.0 - self.prior_moving)
        self._l[rovers] = np.nan
        self._speed[rovers] = np.nan
        self._status[rovers] = STOPPED
        self._latched[rovers] = False  # the node starts "stopped"

    def update(
        self,
        v_assumed: object,
        w_assumed: object,
        v_measured: object,
        w_measured: object,
        valid: object = None,
    ) -> NodeEstimate:
        """Receive one sample per rover (arrays of shape (..., 3)); the node ticks on its own rate.

        ``valid`` (bool per rover): False where the reference has no sample; the node then keeps
        the reference reading it received last (the wheel odometry still arrives).
        """
        arrays = twist_arrays(TWIST_NAMES, (v_assumed, w_assumed, v_measured, w_measured))
        shape = arrays[0].shape[:-1]
        missing = missing_samples("valid", valid, shape) if valid is not None else None
        for k, (name, array) in enumerate(zip(TWIST_NAMES, arrays, strict=True)):
            finite = np.isfinite(array).all(axis=-1)
            if k >= 2 and missing is not None:
                finite |= missing
            if not finite.all():
                raise ValueError(f"{name} must be finite where the sample is present, got {array}")
        if self._shape is None:
            self._allocate(shape)
        else:
            check_batch_shape(self._shape, shape, type(self).__name__)
        sample = np.stack(arrays, axis=-2)
        if missing is not None:
            keep = missing[..., None] & np.array([False, False, True, True])
            sample = np.where(keep[..., None], self._latest, sample)
        self._latest = sample
        tick = self._samples % self.stride == 0
        self._samples += 1
        if tick.any():
            self._tick(tick, sample)
        return self._estimate()

    def _tick(self, tick: np.ndarray, sample: np.ndarray) -> None:
        """One loop iteration of the node for the rovers in ``tick``."""
        x = np.stack([np.hypot(sample[..., 0, 0], sample[..., 0, 1]), sample[..., 1, 2]], axis=-1)
        y = np.stack([np.hypot(sample[..., 2, 0], sample[..., 2, 1]), sample[..., 3, 2]], axis=-1)
        # The newest tick goes into slot 0; older ones move one slot along (the node's deque).
        history = self._history
        shifted = np.concatenate([np.stack([x, y], axis=-2)[None], history[:-1]], axis=0)
        history[:] = np.where(tick[None, ..., None, None], shifted, history)
        self._count = np.where(tick, np.minimum(self._count + 1, self.window), self._count)
        axes = (1,) * tick.ndim  # the batch axes
        held = np.arange(self.window).reshape(-1, *axes) < self._count[None]
        w = self._weights.reshape(-1, *axes) * held
        filtered = np.einsum("k...,k...ij->...ij", w, history) / w.sum(axis=0)[..., None, None]
        e = filtered[..., 0, :] - filtered[..., 1, :]
        l_feature = np.sqrt(np.einsum("...i,ij,...j->...", e, self._r, e))
        speed = filtered[..., 1, 0]
        m = self.model
        p_d = self._posterior(_density(m.diverged, l_feature), _density(m.consistent, l_feature), self._p_d)
        p_m = self._posterior(_density(m.moving, speed), _density(m.stopped, speed), self._p_m)
        # p_health of the node: entrapped, slipping, stopped, moving.
        health = np.stack(
            [
                p_d[..., 0] * p_m[..., 1],
                p_d[..., 0] * p_m[..., 0],
                p_d[..., 1] * p_m[..., 1],
                p_d[..., 1] * p_m[..., 0],
            ],
            axis=-1,
        )
        status = np.argmax(health, axis=-1).astype(np.int8)
        latched = np.where(status == ENTRAPPED, True, np.where(status == STOPPED, self._latched, False))
        self._p_d = np.where(tick[..., None], p_d, self._p_d)
        self._p_m = np.where(tick[..., None], p_m, self._p_m)
        self._l = np.where(tick, l_feature, self._l)
        self._speed = np.where(tick, speed, self._speed)
        self._status = np.where(tick, status, self._status).astype(np.int8)
        self._latched = np.where(tick, latched, self._latched)

    def _posterior(self, likelihood_a: np.ndarray, likelihood_b: np.ndarray, prior: np.ndarray) -> np.ndarray:
        """The node's ``normalize`` of ``(l_a p_a, l_b p_b)``: each share clamped, not renormalised."""
        floor = self.probability_floor
        n = np.stack([likelihood_a * prior[..., 0], likelihood_b * prior[..., 1]], axis=-1)
        z = n[..., 0] + n[..., 1]
        with np.errstate(invalid="ignore", divide="ignore"):
            share = np.minimum(np.maximum(n / z[..., None], floor), 1.0 - floor)
        return np.where((z > 0)[..., None], share, prior)

    def _estimate(self) -> NodeEstimate:
        out = NodeEstimate(
            divergence=self._l.copy(),
            speed_mps=self._speed.copy(),
            p_diverged=self._p_d[..., 0].copy(),
            p_moving=self._p_m[..., 0].copy(),
            p_stopped=self._p_m[..., 1].copy(),
            status=self._status.copy(),
            latched=self._latched.copy(),
        )
        for array in (
            out.divergence,
            out.speed_mps,
            out.p_diverged,
            out.p_moving,
            out.p_stopped,
            out.status,
            out.latched,
        ):
            array.setflags(write=False)
        return out
