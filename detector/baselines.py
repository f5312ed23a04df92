"""Baseline detectors with the same streaming interface as the Naive Bayes detector.

- :class:`SlipRatioDetector`: the Mars Exploration Rovers' check, slip = 1 -
  measured distance / odometry distance over a window; alarm above 40%.
- :class:`CusumDetector`: a one-sided CUSUM on the divergence ``Q``.
- :class:`AuthorsClampedDetector`: the authors' ROS node, i.e. the paper's
  recursion clamped to [1e-4, 1 - 1e-4] on their re-tuned model, with both
  velocities smoothed by an exponentially decaying window (decay 0.95, 16
  samples) before ``Q`` is computed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from detector.criteria import DEFAULT_THRESHOLDS
from detector.features import divergence_features
from detector.model import AUTHORS_MODEL, AUTHORS_WEIGHT, EntrapmentModel, Weight, get_model, psd_weight
from detector.naive_bayes import TWIST_NAMES, NaiveBayesEntrapmentDetector, StatusEstimate
from detector.protocol import RoverSelection
from detector.validation import (
    check_batch_shape,
    finite_array,
    missing_samples,
    non_negative_float,
    open_unit_float,
    positive_float,
    positive_int,
    twist_arrays,
    without_missing,
)

#: Speed above which a baseline considers the rover seen moving: the criterion's eps0.
MOVING_SPEED_MPS = DEFAULT_THRESHOLDS.eps0_mps


@dataclass(frozen=True)
class BaselineEstimate:
    """A baseline's output: ``score`` (higher = more likely entrapped) and ``moving``."""

    score: np.ndarray
    moving: np.ndarray


class _Batched:
    """Input checks and batch-shape bookkeeping shared by the windowed baselines."""

    def __init__(self, update_interval_s: float, moving_speed_mps: float) -> None:
        self.update_interval_s = positive_float("update_interval_s", update_interval_s)
        self.moving_speed_mps = non_negative_float("moving_speed_mps", moving_speed_mps)
        self._shape: tuple[int, ...] | None = None

    @property
    def batch_shape(self) -> tuple[int, ...] | None:
        return self._shape

    def _inputs(self, values: tuple[object, ...]) -> list[np.ndarray]:
        arrays = twist_arrays(TWIST_NAMES, values)
        for name, array in zip(TWIST_NAMES, arrays, strict=True):
            finite_array(name, array)
        shape = arrays[0].shape[:-1]
        if self._shape is None:
            self._shape = shape
            self._allocate(shape)
        else:
            check_batch_shape(self._shape, shape, type(self).__name__)
        return arrays

    def _allocate(self, shape: tuple[int, ...]) -> None:
        raise NotImplementedError

    def _restart(self, rovers: RoverSelection) -> None:
        raise NotImplementedError

    def reset(self, rovers: RoverSelection | None = None) -> None:
        """Forget all state (``rovers=None``), or restart the selected rovers."""
        if rovers is None:
            self._shape = None
            return
        if self._shape is None:
            raise ValueError("reset(rovers=...) needs state; none exists before the first update")
        try:
            self._restart(rovers)
        except IndexError as error:
            raise ValueError(f"rovers={rovers!r} does not index batch shape {self._shape}: {error}") from None


class _Window:
    """Ring buffer of the last ``length`` samples per rover, oldest overwritten first."""

    def __init__(self, length: int, batch_shape: tuple[int, ...], sample_shape: tuple[int, ...]) -> None:
        self.data = np.zeros((length, *batch_shape, *sample_shape))
        self.count = np.zeros(batch_shape, dtype=np.int64)  # samples held per rover
        self.head = 0  # slot of the newest sample

    def push(self, sample: np.ndarray) -> None:
        self.head = (self.head + 1) % self.data.shape[0]
        self.data[self.head] = sample
        np.minimum(self.count + 1, self.data.shape[0], out=self.count)

    def ages(self) -> np.ndarray:
        """Age of each slot (0 = newest)."""
        return (self.head - np.arange(self.data.shape[0])) % self.data.shape[0]

    def clear(self, rovers: RoverSelection) -> None:
        self.data[:, rovers] = 0.0
        self.count[rovers] = 0


class SlipRatioDetector(_Batched):
    """MER-style windowed slip ratio.

    Over the last ``window_s``, slip = 1 - |measured displacement| / |odometry
    displacement|, displacements being the sums of body-frame velocities times
    the interval (adequate over a window short enough for the heading to stay
    roughly constant). Slip is 0 while the odometry moved less than
    ``min_odometry_distance_m`` (no drive, no slip to judge) and is clipped to
    [0, 1]. The score is the slip; the MER limit is 40%.
    """

    default_threshold = 0.4
    score_is_probability = False

    def __init__(
        self,
        window_s: float = 1.0,
        update_interval_s: float = 0.01,
        min_odometry_distance_m: float = 0.02,
        moving_speed_mps: float = MOVING_SPEED_MPS,
    ) -> None:
        super().__init__(update_interval_s, moving_speed_mps)
        self.window_s = positive_float("window_s", window_s)
        self.window_samples = max(1, round(self.window_s / self.update_interval_s))
        self.min_odometry_distance_m = non_negative_float("min_odometry_distance_m", min_odometry_distance_m)

    def _allocate(self, shape: tuple[int, ...]) -> None:
        self._odometry = _Window(self.window_samples, shape, (3,))
        self._measured = _Window(self.window_samples, shape, (3,))

    def _restart(self, rovers: RoverSelection) -> None:
        self._odometry.clear(rovers)
        self._measured.clear(rovers)

    def update(
        self, v_assumed: object, w_assumed: object, v_measured: object, w_measured: object
    ) -> BaselineEstimate:
        va, _, vm, _ = self._inputs((v_assumed, w_assumed, v_measured, w_measured))
        self._odometry.push(va)
        self._measured.push(vm)
        dt = self.update_interval_s
        # Unfilled slots hold zeros, so plain sums are the sums over the samples held.
        odometry = np.linalg.norm(self._odometry.data.sum(axis=0), axis=-1) * dt
        measured = np.linalg.norm(self._measured.data.sum(axis=0), axis=-1) * dt
        driven = odometry >= max(self.min_odometry_distance_m, 1e-12)
        slip = np.where(driven, 1.0 - measured / np.where(driven, odometry, 1.0), 0.0)
        score = np.clip(slip, 0.0, 1.0)
        return BaselineEstimate(score=score, moving=np.linalg.norm(vm, axis=-1) > self.moving_speed_mps)


class CusumDetector(_Batched):
    """One-sided CUSUM on Q: ``S_t = min(max_sum, max(0, S_{t-1} + (Q_t - reference_q) dt))``.

    ``S`` is in units of Q x seconds, so the alarm threshold does not depend on
    the sensor rate. The cap ``max_sum`` (default twice the threshold) bounds
    how long ``S`` takes to fall back after a long divergence, as a restart
    after an alarm would. The score is ``S``.
    """

    def __init__(
        self,
        reference_q: float = 0.15,
        default_threshold: float = 0.1,
        max_sum: float | None = None,
        weight: Weight | np.ndarray = AUTHORS_WEIGHT,
        update_interval_s: float = 0.01,
        moving_speed_mps: float = MOVING_SPEED_MPS,
    ) -> None:
        super().__init__(update_interval_s, moving_speed_mps)
        self.score_is_probability = False
        self.reference_q = non_negative_float("reference_q", reference_q)
        self.default_threshold = positive_float("default_threshold", default_threshold)
        self.max_sum = positive_float("max_sum", 2.0 * self.default_threshold if max_sum is None else max_sum)
        self.weight = psd_weight("weight", weight)

    def _allocate(self, shape: tuple[int, ...]) -> None:
        self._sum = np.zeros(shape)

    def _restart(self, rovers: RoverSelection) -> None:
        self._sum[rovers] = 0.0

    def update(
        self, v_assumed: object, w_assumed: object, v_measured: object, w_measured: object
    ) -> BaselineEstimate:
        va, wa, vm, wm = self._inputs((v_assumed, w_assumed, v_measured, w_measured))
        q, speed = divergence_features(va, wa, vm, wm, self.weight)
        self._sum = np.clip(self._sum + (q - self.reference_q) * self.update_interval_s, 0.0, self.max_sum)
        return BaselineEstimate(score=self._sum.copy(), moving=speed > self.moving_speed_mps)


class AuthorsClampedDetector(_Batched):
    """The authors' node: decaying-window smoothing, then the clamped paper recursion.

    Each of the four velocity vectors is replaced by its weighted mean over the
    last ``window`` samples with weights ``decay^age`` (normalised over the
    samples held so far), and the result is fed to a
    :class:`NaiveBayesEntrapmentDetector` with ``recursion="paper"``.
    Estimates are that detector's :class:`StatusEstimate` (of the smoothed
    velocities). A missing sample (``valid`` False) enters the window as a
    repeat of the rover's newest one, and the recursion holds the rover's
    posteriors through it (see :class:`NaiveBayesEntrapmentDetector`).
    """

    default_threshold = 0.5
    score_is_probability = True

    def __init__(
        self,
        model: EntrapmentModel | str = AUTHORS_MODEL,
        probability_floor: float = 1e-4,
        decay: float = 0.95,
        window: int = 16,
        update_interval_s: float = 0.01,
        prior_diverged: float = 0.01,
        prior_stationary: float = 0.99,
    ) -> None:
        super().__init__(update_interval_s, 0.0)
        self.decay = open_unit_float("decay", decay)
        self.window = positive_int("window", window)
        self._weights = self.decay ** np.arange(self.window)
        self.detector = NaiveBayesEntrapmentDetector(
            model=get_model(model),
            recursion="paper",
            prior_diverged=prior_diverged,
            prior_stationary=prior_stationary,
            probability_floor=probability_floor,
            update_interval_s=update_interval_s,
        )

    def _allocate(self, shape: tuple[int, ...]) -> None:
        self._buffer = _Window(self.window, shape, (4, 3))
        self.detector.reset()

    def _restart(self, rovers: RoverSelection) -> None:
        self._buffer.clear(rovers)
        self.detector.reset(rovers)

    def reset(self, rovers: RoverSelection | None = None) -> None:
        super().reset(rovers)
        if rovers is None:
            self.detector.reset()

    def update(
        self,
        v_assumed: object,
        w_assumed: object,
        v_measured: object,
        w_measured: object,
        valid: object = None,
    ) -> StatusEstimate:
        values: tuple[object, ...] | list[np.ndarray] = (v_assumed, w_assumed, v_measured, w_measured)
        missing = None
        if valid is not None:
            twists = twist_arrays(TWIST_NAMES, values)
            missing = missing_samples("valid", valid, twists[0].shape[:-1])
            if missing is not None:
                values = without_missing(twists, missing)
        arrays = self._inputs(tuple(values))
        sample = np.stack(arrays, axis=-2)
        if missing is not None:
            # A missing sample repeats the rover's newest one: the smoothing holds too.
            sample = np.where(missing[..., None, None], self._buffer.data[self._buffer.head], sample)
        self._buffer.push(sample)
        ages = self._buffer.ages()
        weights = self._weights[ages]  # per slot
        # Slots a rover has not filled yet get no weight.
        held = ages[:, None] < self._buffer.count.reshape(-1)[None, :]  # (window, n)
        w = weights[:, None] * held
        data = self._buffer.data.reshape(self.window, -1, 12)
        smoothed = np.einsum("kn,knj->nj", w, data) / w.sum(axis=0)[:, None]
        smoothed = smoothed.reshape(*arrays[0].shape[:-1], 4, 3)
        va, wa, vm, wm = (smoothed[..., i, :] for i in range(4))
        return self.detector.update(va, wa, vm, wm, valid=None if missing is None else ~missing)
