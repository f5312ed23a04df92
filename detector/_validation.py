"""Argument checks shared by the detector package.

Every check raises ``ValueError`` naming the argument and the offending value,
so a bad configuration or a corrupted log fails loudly instead of producing a
silently wrong probability.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np


def finite_float(name: str, value: object) -> float:
    """``value`` as a float, or ``ValueError`` if it is not a finite real number."""
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number, got {value!r}") from None
    if not math.isfinite(number):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return number


def positive_float(name: str, value: object) -> float:
    number = finite_float(name, value)
    if number <= 0.0:
        raise ValueError(f"{name} must be positive, got {value!r}")
    return number


def non_negative_float(name: str, value: object) -> float:
    number = finite_float(name, value)
    if number < 0.0:
        raise ValueError(f"{name} must be non-negative, got {value!r}")
    return number


def open_unit_float(name: str, value: object) -> float:
    """A probability strictly inside (0, 1)."""
    number = finite_float(name, value)
    if not 0.0 < number < 1.0:
        raise ValueError(f"{name} must lie strictly between 0 and 1, got {value!r}")
    return number


def positive_int(name: str, value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    if value <= 0:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def finite_array(name: str, value: object, *, ndim: int | None = None) -> np.ndarray:
    """``value`` as a float64 array with only finite entries."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of numbers, got {type(value).__name__}") from None
    if ndim is not None and array.ndim != ndim:
        raise ValueError(f"{name} must be {ndim}-dimensional, got shape {array.shape}")
    if not np.isfinite(array).all():
        bad = array[~np.isfinite(array)].ravel()[0]
        raise ValueError(f"{name} must contain only finite values, found {bad!r}")
    return array


def twist_arrays(names: Sequence[str], values: Sequence[object]) -> list[np.ndarray]:
    """Convert velocity arguments to float arrays of one shape ``(..., 3)``.

    Finiteness is *not* checked here: the detector checks it on derived
    quantities for speed and calls :func:`report_non_finite` to name the culprit.
    """
    try:
        arrays = [np.asarray(value, dtype=float) for value in values]
    except (TypeError, ValueError):
        for name, value in zip(names, values, strict=True):
            try:
                np.asarray(value, dtype=float)
            except (TypeError, ValueError):
                raise ValueError(f"{name} must be an array of numbers, got {type(value).__name__}") from None
        raise
    shape = arrays[0].shape
    if shape[-1:] == (3,) and all(array.shape == shape for array in arrays):
        return arrays  # the common case, checked in one pass
    for name, array in zip(names, arrays, strict=True):
        if array.ndim == 0 or array.shape[-1] != 3:
            raise ValueError(f"{name} must have last dimension 3 (x, y, z), got shape {array.shape}")
        if array.shape != shape:
            raise ValueError(f"{name} has shape {array.shape}, but {names[0]} has shape {shape}")
    return arrays


def report_non_finite(names: Sequence[str], arrays: Sequence[np.ndarray]) -> None:
    """Raise the ``ValueError`` for the first argument holding NaN or inf.

    Called after a cheap aggregate check failed; if every argument is finite the
    failure came from squares overflowing, which is reported as such.
    """
    for name, array in zip(names, arrays, strict=True):
        finite = np.isfinite(array)
        if not finite.all():
            index = tuple(int(i) for i in np.argwhere(~finite)[0])
            raise ValueError(f"{name} must contain only finite values, found {array[index]!r} at {index}")
    raise ValueError(
        f"velocities too large: squares of {', '.join(names)} overflow double precision "
        f"(max |value| {max(float(np.abs(a).max()) for a in arrays):.3g})"
    )


def check_batch_shape(expected: tuple[int, ...] | None, got: tuple[int, ...], owner: str) -> None:
    if expected is not None and got != expected:
        raise ValueError(
            f"{owner} holds state for batch shape {expected}, got inputs of batch shape {got}; "
            "call reset() before changing the number of rovers"
        )
