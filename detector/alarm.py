"""The entrapment alarm: turns a stream of scores into a latched SOS decision.

It raises when the score stays above ``threshold`` for ``hold_s``; once raised
it stays raised while the rover stays put (the authors' node keeps reporting
"entrapped" through later "stopped" readings) and releases only when the
rover has been seen moving or slipping for ``release_hold_s``. The rising edge
is the moment to send an SOS.

Durations are counted in whole updates (integers), so the decision is exactly
reproducible and independent of floating-point time accumulation.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from detector.protocol import RoverSelection
from detector.validation import check_batch_shape, finite_float, non_negative_float, positive_float


def _ticks(duration_s: float, interval_s: float) -> int:
    """Consecutive updates needed for a condition to have lasted ``duration_s``:
    the first update starts the clock, so a zero duration needs one update."""
    # The small tolerance keeps e.g. 0.5 s / 0.01 s = 50.000000000000007 at 50.
    return 1 + max(0, math.ceil(duration_s / interval_s - 1e-9))


#: Windows of up to this many rover-updates are stepped through on Python scalars, larger ones
#: vectorised (numpy's fixed cost per call dominates small windows).
_SCALAR_LOOP_MAX_UPDATES = 32


class AlarmTrace(NamedTuple):
    """The alarm over a window of ``T`` updates: (T, ...) bool arrays, entry ``k`` after update ``k``."""

    raised: np.ndarray
    rising_edge: np.ndarray  # the updates at which an SOS goes out
    falling_edge: np.ndarray


class EntrapmentAlarm:
    """Batched latched alarm over any detector's estimates.

    Args:
        threshold: the score must be strictly above this to count.
        hold_s: how long the score must stay above the threshold to raise.
        release_hold_s: how long the rover must be seen moving to release.
        update_interval_s: time between updates (the detector's).
        batch_shape: fix the batch shape now instead of at the first update.
    """

    def __init__(
        self,
        threshold: float = 0.5,
        hold_s: float = 0.5,
        release_hold_s: float = 0.5,
        update_interval_s: float = 0.01,
        batch_shape: tuple[int, ...] | None = None,
    ) -> None:
        self.threshold = finite_float("threshold", threshold)
        self.hold_s = non_negative_float("hold_s", hold_s)
        self.release_hold_s = non_negative_float("release_hold_s", release_hold_s)
        self.update_interval_s = positive_float("update_interval_s", update_interval_s)
        self.hold_ticks = _ticks(self.hold_s, self.update_interval_s)
        self.release_ticks = _ticks(self.release_hold_s, self.update_interval_s)
        self._shape: tuple[int, ...] | None = None
        if batch_shape is not None:
            self._allocate(tuple(int(k) for k in batch_shape))

    def _allocate(self, shape: tuple[int, ...]) -> None:
        self._shape = shape
        self._above = np.zeros(shape, dtype=np.int64)  # consecutive updates above threshold
        self._moving = np.zeros(shape, dtype=np.int64)  # consecutive updates seen moving
        self._raised = np.zeros(shape, dtype=bool)
        self._rising = np.zeros(shape, dtype=bool)
        self._falling = np.zeros(shape, dtype=bool)

    @property
    def batch_shape(self) -> tuple[int, ...] | None:
        return self._shape

    @property
    def raised(self) -> np.ndarray:
        """Alarm state per rover after the last update (a copy)."""
        return self._state_copy("_raised")

    @property
    def rising_edge(self) -> np.ndarray:
        """Rovers whose alarm went up at the last update: send the SOS now."""
        return self._state_copy("_rising")

    @property
    def falling_edge(self) -> np.ndarray:
        """Rovers whose alarm was released at the last update."""
        return self._state_copy("_falling")

    def _state_copy(self, name: str) -> np.ndarray:
        if self._shape is None:
            raise ValueError("the alarm has no state before its first update")
        return getattr(self, name).copy()

    def reset(self, rovers: RoverSelection | None = None) -> None:
        """Forget everything (``rovers=None``), or clear the selected rovers' alarms."""
        if rovers is None:
            self._shape = None
            return
        if self._shape is None:
            raise ValueError("reset(rovers=...) needs alarm state; none exists before the first update")
        try:
            for array in (self._above, self._moving, self._raised, self._rising, self._falling):
                array[rovers] = 0
        except IndexError as error:
            raise ValueError(f"rovers={rovers!r} does not index batch shape {self._shape}: {error}") from None

    def _inputs(self, estimate: object, moving: object) -> tuple[np.ndarray, np.ndarray]:
        """Scores and moving flags as arrays of one shape, checked."""
        if hasattr(estimate, "score"):
            score = estimate.score
            if moving is None:
                if not hasattr(estimate, "moving"):
                    raise ValueError("moving is required when the estimate has no moving flags")
                moving = estimate.moving
        else:
            score = estimate
            if moving is None:
                raise ValueError("moving is required when estimate is a plain score array")
        score = np.asarray(score, dtype=float)
        moving = np.asarray(moving)
        if moving.dtype != bool:
            raise ValueError(f"moving must be a boolean array, got dtype {moving.dtype}")
        if moving.shape != score.shape:
            raise ValueError(f"moving has shape {moving.shape}, but score has shape {score.shape}")
        if np.isnan(score).any():
            raise ValueError("score must not contain NaN")
        return score, moving

    def _check_shape(self, shape: tuple[int, ...]) -> None:
        """Allocate the state for batch ``shape`` at the first update; later updates must keep it."""
        if self._shape is None:
            self._allocate(shape)
        else:
            check_batch_shape(self._shape, shape, type(self).__name__)

    def update(self, estimate: object, moving: object = None) -> np.ndarray:
        """Advance one update; returns the raised state per rover (a fresh bool array).

        Args:
            estimate: a detector estimate with ``score`` and ``moving`` arrays,
                or an array of scores (then ``moving`` is required).
            moving: per-rover "seen moving or slipping" flags; overrides the
                estimate's.
        """
        score, moving = self._inputs(estimate, moving)
        self._check_shape(score.shape)
        above = score > self.threshold
        self._above = np.where(above, self._above + 1, 0)
        self._moving = np.where(moving, self._moving + 1, 0)
        was = self._raised
        rise = ~was & (self._above >= self.hold_ticks)
        # Moving implies a low P(entrapped) for the Naive Bayes detector; the
        # extra "not above" keeps the rule sound for scores that ignore motion.
        release = was & (self._moving >= self.release_ticks) & ~above
        self._raised = (was | rise) & ~release
        self._rising = rise
        self._falling = release
        return self._raised.copy()

    def update_window(self, estimate: object, moving: object = None) -> AlarmTrace:
        """Advance ``T`` updates at once, exactly as ``T`` calls of :meth:`update` would.

        Args:
            estimate: a detector estimate whose ``score`` and ``moving`` arrays
                have a leading time axis (e.g. from
                ``NaiveBayesEntrapmentDetector.update_window``), or a (T, ...)
                array of scores (then ``moving`` is required).
            moving: (T, ...) "seen moving or slipping" flags; overrides the estimate's.

        Returns:
            The :class:`AlarmTrace` of the window. Afterwards ``raised``,
            ``rising_edge`` and ``falling_edge`` describe its last update.
        """
        score, moving = self._inputs(estimate, moving)
        if score.ndim < 1 or score.shape[0] < 1:
            raise ValueError(f"score must have shape (T, ...) with T >= 1 updates, got shape {score.shape}")
        self._check_shape(score.shape[1:])
        if score.size <= _SCALAR_LOOP_MAX_UPDATES:
            return self._window_loop(score, moving, score.shape[1:])
        # No loop over the window: run lengths come from the index of the last
        # break, and the latch from the last set or reset event.
        steps = score.shape[0]
        index = np.arange(steps).reshape((steps,) + (1,) * (score.ndim - 1))
        above = score > self.threshold
        above_run = _run_lengths(above, index, self._above)
        moving_run = _run_lengths(moving, index, self._moving)
        # Set and reset are exclusive (setting needs the score above the threshold, resetting
        # needs it below), so the latch holds the value of its most recent event, and the two
        # "last event" indices are equal only where neither has happened yet (both -1).
        last_set = _last_index(above_run >= self.hold_ticks, index)
        last_reset = _last_index((moving_run >= self.release_ticks) & ~above, index)
        raised = np.where(last_set == last_reset, self._raised, last_set > last_reset)
        before = np.concatenate([self._raised[None], raised[:-1]])
        rising = raised & ~before
        falling = before & ~raised
        self._above, self._moving = above_run[-1].copy(), moving_run[-1].copy()
        self._raised, self._rising, self._falling = raised[-1].copy(), rising[-1].copy(), falling[-1].copy()
        for array in (raised, rising, falling):
            array.flags.writeable = False
        return AlarmTrace(raised, rising, falling)

    def _window_loop(self, score: np.ndarray, moving: np.ndarray, shape: tuple[int, ...]) -> AlarmTrace:
        """:meth:`update`'s rule stepped through the window on Python scalars (for a few rovers)."""
        steps = score.shape[0]
        threshold, hold, release_after = self.threshold, self.hold_ticks, self.release_ticks
        above_count = self._above.ravel().tolist()
        moving_count = self._moving.ravel().tolist()
        raised = self._raised.ravel().tolist()
        flags: list[bool] = []  # per step and rover: raised, rising, falling
        rows = zip(score.reshape(steps, -1).tolist(), moving.reshape(steps, -1).tolist(), strict=True)
        for scores, movings in rows:
            for i, (value, seen_moving) in enumerate(zip(scores, movings, strict=True)):
                above = value > threshold
                above_count[i] = above_count[i] + 1 if above else 0
                moving_count[i] = moving_count[i] + 1 if seen_moving else 0
                was = raised[i]
                rise = not was and above_count[i] >= hold
                release = was and moving_count[i] >= release_after and not above
                raised[i] = (was or rise) and not release
                flags += (raised[i], rise, release)
        trace = np.array(flags, dtype=bool).reshape(steps, *shape, 3)
        self._above = np.array(above_count, dtype=np.int64).reshape(shape)
        self._moving = np.array(moving_count, dtype=np.int64).reshape(shape)
        self._raised, self._rising, self._falling = (trace[-1, ..., j].copy() for j in range(3))
        trace.flags.writeable = False
        return AlarmTrace(trace[..., 0], trace[..., 1], trace[..., 2])


def _last_index(flags: np.ndarray, index: np.ndarray) -> np.ndarray:
    """(T, ...) index of the latest true flag up to each step, -1 before the first."""
    return np.maximum.accumulate(np.where(flags, index, -1), axis=0)


def _run_lengths(flags: np.ndarray, index: np.ndarray, carried: np.ndarray) -> np.ndarray:
    """(T, ...) counts of consecutive true flags ending at each step, continuing ``carried`` counts."""
    # The last false step so far; before any, a virtual one ``carried + 1`` steps before the window.
    last_break = np.maximum.accumulate(np.where(flags, -1 - carried, index), axis=0)
    return index - last_break
