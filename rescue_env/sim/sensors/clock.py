"""When a sensor samples, and when it is out: its sample clock and its two-state outage process."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

# Tolerance, in sample periods, for deciding that a sample is due: callers compute
# times like k * 0.01, which can land a hair before k / rate_hz.
CLOCK_TOLERANCE_TICKS = 1e-6


class SampleClock:
    """Sample ``k`` of a sensor is due at ``t = k / rate_hz`` (s), whatever rate the sensor is called at."""

    def __init__(self, rate_hz: float) -> None:
        self.rate_hz = float(rate_hz)
        self.next_index = 0

    def reset(self, t_s: float, sampled: bool) -> None:
        """Restart at ``t_s``; ``sampled`` means a sample was taken at ``t_s`` itself."""
        if sampled:
            self.advance(t_s)
        else:
            self.next_index = math.ceil(t_s * self.rate_hz - CLOCK_TOLERANCE_TICKS)

    def due(self, t_s: float) -> bool:
        """Whether a call at ``t_s`` takes a sample (the clock is not moved: see :meth:`advance`)."""
        return t_s * self.rate_hz >= self.next_index - CLOCK_TOLERANCE_TICKS

    def advance(self, t_s: float) -> None:
        """Record a sample taken at ``t_s``: the next one is due at the next multiple of the period."""
        self.next_index = math.floor(t_s * self.rate_hz + CLOCK_TOLERANCE_TICKS) + 1

    def all_due(self, times: Sequence[float]) -> bool:
        """Whether every one of these ticks would take a sample (the clock is not moved)."""
        rate, tolerance, next_index = self.rate_hz, CLOCK_TOLERANCE_TICKS, self.next_index
        for t in times:
            if t * rate < next_index - tolerance:
                return False
            next_index = math.floor(t * rate + tolerance) + 1
        return True


class Outages:
    """A two-state (Gilbert) outage process per rover, stepped once per sample.

    An up sensor goes down with probability ``p_start``; a down one comes back
    with probability ``p_end = period / mean_duration``. The long-run down
    fraction is ``p_start / (p_start + p_end)``, so ``p_start`` is chosen to make
    it the configured ``probability``. Sensors start up after a reset. With
    ``probability`` 0 the process is not ``enabled``: callers skip :meth:`step`
    and so draw no random numbers for it.
    """

    def __init__(self, probability: float, mean_duration_s: float, rate_hz: float, n_rovers: int) -> None:
        self.enabled = probability > 0.0
        self.p_end = min(1.0, 1.0 / (mean_duration_s * rate_hz))
        self.p_start = self.p_end * probability / (1.0 - probability)
        self.down = np.zeros(n_rovers, dtype=bool)
        self._uniform = np.empty(n_rovers)

    def reset(self) -> None:
        """Every rover's sensor up."""
        self.down = np.zeros_like(self.down)

    def step(self, rngs: Sequence[np.random.Generator]) -> np.ndarray:
        """Advance one sample (one uniform draw per rover's stream); returns the (N,) up mask, a new array."""
        u = self._uniform
        for i, g in enumerate(rngs):
            u[i] = g.random()
        self.down = np.where(self.down, u >= self.p_end, u < self.p_start)
        return ~self.down
