"""Checks of arguments and configuration fields, shared by every package of the project.

Every check raises ``ValueError`` naming the argument (or ``Owner.field``) and
the offending value, so a bad configuration or a corrupted log fails loudly
instead of producing a silently wrong answer.

Two ways to use them:

* on a value: ``positive_float("rate_hz", value)`` returns the value as a
  float or raises;
* on a frozen dataclass: declare the check beside the field (:func:`checked`
  with a default, :func:`required` without one) and call
  :func:`validate_fields` first thing in ``__post_init__``; every checked
  field is checked in declaration order and replaced by its normalised value
  (a ``float`` for a float check, a ``tuple`` for a sequence check)::

      @dataclass(frozen=True)
      class ChannelConfig:
          latency_s: float = checked(0.2, non_negative_float)
          drop_probability: float = checked(0.0, unit_float)

          def __post_init__(self) -> None:
              validate_fields(self)
              # rules that tie several fields together go here

A check is any callable ``check(name, value) -> value``; the factories below
(:func:`one_of`, :func:`optional`, :func:`instance_of`, :func:`at_least`,
:func:`float_in`, :func:`tuple_of`) build the common ones.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from _typeshed import DataclassInstance

Check = Callable[[str, Any], Any]

_CHECKS_KEY = "checks"


def _is_bool(value: object) -> bool:
    return isinstance(value, (bool, np.bool_))


def finite_float(name: str, value: object) -> float:
    """``value`` as a float, or ``ValueError`` if it is not a finite real number.

    A bool is not a number here, and neither is a string that looks like one (``"5"``): a
    configuration that got a string has a bug upstream.
    """
    if _is_bool(value) or isinstance(value, (str, bytes)):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    try:
        # Any object may define __float__; whatever cannot be converted raises below.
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


def unit_float(name: str, value: object) -> float:
    """A probability or fraction in [0, 1]."""
    number = finite_float(name, value)
    if not 0.0 <= number <= 1.0:
        raise ValueError(f"{name} must lie in [0, 1], got {value!r}")
    return number


def _integer(name: str, value: object, what: str) -> int:
    if _is_bool(value) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be {what}, got {value!r}")
    return int(value)


def positive_int(name: str, value: object) -> int:
    number = _integer(name, value, "a positive integer")
    if number <= 0:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return number


def non_negative_int(name: str, value: object) -> int:
    number = _integer(name, value, "an integer >= 0")
    if number < 0:
        raise ValueError(f"{name} must be an integer >= 0, got {value!r}")
    return number


def boolean(name: str, value: object) -> bool:
    """A real ``bool`` (numpy's included), not a number that happens to be 0 or 1."""
    if not _is_bool(value):
        raise ValueError(f"{name} must be a bool, got {value!r}")
    return bool(value)


def at_least(low: int) -> Check:
    """An integer >= ``low``."""

    def check(name: str, value: object) -> int:
        number = _integer(name, value, f"an integer >= {low}")
        if number < low:
            raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
        return number

    return check


def float_in(low: float, high: float, *, closed: bool = True) -> Check:
    """A finite float in ``[low, high]`` (or ``(low, high)`` when not ``closed``)."""
    bounds = f"[{low}, {high}]" if closed else f"({low}, {high})"

    def check(name: str, value: object) -> float:
        number = finite_float(name, value)
        inside = low <= number <= high if closed else low < number < high
        if not inside:
            raise ValueError(f"{name} must lie in {bounds}, got {value!r}")
        return number

    return check


def one_of(*choices: object) -> Check:
    """One of ``choices`` (compared with ``==``, so a ``str`` enum member matches its value)."""

    def check(name: str, value: object) -> object:
        if value not in choices:
            raise ValueError(f"{name} must be one of {choices}, got {value!r}")
        return value

    return check


def optional(inner: Check) -> Check:
    """``None``, or a value that passes ``inner``."""

    def check(name: str, value: object) -> object:
        return None if value is None else inner(name, value)

    return check


def instance_of(*types: type) -> Check:
    """An instance of one of ``types`` (e.g. a nested configuration)."""
    names = " or ".join(t.__name__ for t in types)

    def check(name: str, value: object) -> object:
        if not isinstance(value, types):
            raise ValueError(f"{name} must be a {names}, got {value!r}")
        return value

    return check


def tuple_of(item: Check, *, length: int | None = None, min_length: int = 0) -> Check:
    """A sequence (not a string) of items that pass ``item``, returned as a tuple."""

    def check(name: str, value: object) -> tuple:
        if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
            raise ValueError(f"{name} must be a sequence, got {value!r}")
        if length is not None and len(value) != length:
            raise ValueError(f"{name} must have {length} entries, got {value!r}")
        if len(value) < min_length:
            raise ValueError(f"{name} must have at least {min_length} entries, got {value!r}")
        return tuple(item(f"{name}[{k}]", v) for k, v in enumerate(value))

    return check


def checked(
    default: Any = dataclasses.MISSING, *checks: Check, default_factory: Any = dataclasses.MISSING
) -> Any:
    """A dataclass field whose value :func:`validate_fields` passes through ``checks`` in turn."""
    metadata = {_CHECKS_KEY: tuple(checks)}
    if default_factory is not dataclasses.MISSING:
        return dataclasses.field(default_factory=default_factory, metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


def required(*checks: Check) -> Any:
    """A dataclass field without a default whose value :func:`validate_fields` passes through ``checks``."""
    return checked(dataclasses.MISSING, *checks)


def validate_fields(obj: DataclassInstance) -> None:
    """Check every field of dataclass ``obj`` declared with :func:`checked`; store the normalised values.

    Errors name ``ClassName.field``. Works on frozen dataclasses.
    """
    owner = type(obj).__name__
    for f in dataclasses.fields(obj):
        checks = f.metadata.get(_CHECKS_KEY)
        if not checks:
            continue
        value = original = getattr(obj, f.name)
        for check in checks:
            value = check(f"{owner}.{f.name}", value)
        if value is not original:
            object.__setattr__(obj, f.name, value)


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


def missing_samples(name: str, valid: object, shape: tuple[int, ...]) -> np.ndarray | None:
    """The missing samples of a validity mask: ``~valid`` as a bool array of ``shape``, or None if none is.

    ``valid`` is None (every sample present) or a boolean array of exactly ``shape`` (True: the
    sample is there).
    """
    if valid is None:
        return None
    mask = np.asarray(valid)
    if mask.dtype != bool or mask.shape != shape:
        raise ValueError(
            f"{name} must be None or a boolean array of shape {shape}, got {mask.dtype} of shape {mask.shape}"
        )
    if mask.all():
        return None
    return ~mask


def without_missing(arrays: Sequence[np.ndarray], missing: np.ndarray) -> list[np.ndarray]:
    """(..., 3) arrays with the samples ``missing`` marks (an array of their leading shape) set to 0.

    What a missing sample holds (NaN, a held value) must not reach a check or a sum.
    """
    rows = missing[..., None]
    return [np.where(rows, 0.0, array) for array in arrays]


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


class UnknownFieldError(TypeError, ValueError):
    """A configuration was given a field it does not have.

    A ``TypeError`` worded as Python words an unknown keyword argument, so callers that probe
    optional keywords and retry on that error (TorchRL's ``GymEnv`` probing ``frameskip``) work;
    also a ``ValueError``, as every other bad configuration value.
    """


def check_known_fields(owner: str, given: Iterable[str], known: Iterable[str]) -> None:
    """Raise :class:`UnknownFieldError` naming the first of ``given`` not in ``known``, and ``known``."""
    known = sorted(known)
    unknown = sorted(set(given) - set(known))
    if unknown:
        raise UnknownFieldError(
            f"{owner} got an unexpected keyword argument {unknown[0]!r}"
            + (f" (and {unknown[1:]})" if len(unknown) > 1 else "")
            + f"; known fields: {known}"
        )
