"""Checks of the sensors' arguments: rover counts, noise streams, tick times, unit quaternions.

Every error is a ``ValueError`` that starts with the sensor's name (``owner``).
These run at every sensor tick, so they favour plain Python over numpy on the
handful of values a tick has.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from detector.validation import positive_int
from rescue_env.sim.sensors.readings import RoverRngs

# Quaternions from a simulator are unit to float precision; anything further off is a caller bug.
_QUATERNION_NORM_TOLERANCE = 1e-3
_MIN_SQUARED_NORM = (1.0 - _QUATERNION_NORM_TOLERANCE) ** 2
_MAX_SQUARED_NORM = (1.0 + _QUATERNION_NORM_TOLERANCE) ** 2


def check_n_rovers(owner: str, n_rovers: int) -> int:
    """``n_rovers`` as an int, or a ``ValueError`` unless it is a positive integer."""
    return positive_int(f"{owner}: n_rovers", n_rovers)


def rover_generators(rng: RoverRngs, n_rovers: int, owner: str) -> list[np.random.Generator]:
    """One generator per rover: children spawned from one, or a sequence taken as given."""
    if isinstance(rng, np.random.Generator):
        return rng.spawn(n_rovers)
    rngs = list(rng) if isinstance(rng, Sequence) else []
    if len(rngs) != n_rovers or not all(isinstance(g, np.random.Generator) for g in rngs):
        raise ValueError(
            f"{owner}: rng must be a numpy.random.Generator or a sequence of {n_rovers} of them, got {rng!r}"
        )
    return rngs


def check_time(owner: str, t_s: float, last_t_s: float) -> float:
    """A tick time (s) as a float: finite and not before ``last_t_s``."""
    t = float(t_s)
    if not math.isfinite(t):
        raise ValueError(f"{owner}: t_s must be finite, got {t_s!r}")
    if t < last_t_s:
        raise ValueError(f"{owner}: t_s must not decrease, got {t!r} after {last_t_s!r}")
    return t


def check_times(owner: str, t_s: np.ndarray | Sequence[float], last_t_s: float) -> list[float]:
    """A window's tick times (s) as a list of floats: finite, non-decreasing, not before ``last_t_s``."""
    if isinstance(t_s, list) and t_s and all(type(x) is float for x in t_s):
        times = t_s  # the env's own list: no array round trip
    else:
        t = np.asarray(t_s, dtype=float)
        if t.ndim != 1 or t.size < 1:
            raise ValueError(
                f"{owner}: t_s must be a 1-d array of at least one tick time, got shape {t.shape}"
            )
        times = t.tolist()
    previous = last_t_s
    for x in times:
        if not math.isfinite(x):
            raise ValueError(f"{owner}: t_s must be finite, got {times}")
        if x < previous:
            raise ValueError(f"{owner}: t_s must not decrease, got {x!r} after {previous!r}")
        previous = x
    return times


def check_unit(owner: str, name: str, squared_norms: np.ndarray) -> None:
    """A ValueError unless every quaternion is unit (beyond float noise), given their squared norms."""
    # A handful of rovers: Python's min/max on a list beat numpy's reductions here.
    values = squared_norms.tolist()
    if min(values) < _MIN_SQUARED_NORM or max(values) > _MAX_SQUARED_NORM:
        norms = np.sqrt(squared_norms).tolist()
        raise ValueError(f"{owner}: {name} must be unit quaternions (x, y, z, w), got norms {norms}")
