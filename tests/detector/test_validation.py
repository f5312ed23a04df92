"""The shared checks: each names the argument and the value, and dataclass fields are checked in place."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from detector.validation import (
    at_least,
    boolean,
    checked,
    finite_float,
    float_in,
    instance_of,
    non_negative_int,
    one_of,
    optional,
    positive_float,
    positive_int,
    required,
    tuple_of,
    unit_float,
    validate_fields,
)


@pytest.mark.parametrize(
    ("check", "value", "message"),
    [
        (finite_float, float("nan"), "x must be finite, got nan"),
        (finite_float, "a", "x must be a finite number, got 'a'"),
        (finite_float, True, "x must be a finite number, got True"),
        (finite_float, "5", "x must be a finite number, got '5'"),
        (positive_float, 0.0, "x must be positive, got 0.0"),
        (unit_float, 1.5, r"x must lie in \[0, 1\], got 1.5"),
        (positive_int, 2.0, "x must be a positive integer, got 2.0"),
        (positive_int, np.bool_(True), "x must be a positive integer, got"),
        (non_negative_int, -1, "x must be an integer >= 0, got -1"),
        (boolean, 1, "x must be a bool, got 1"),
        (at_least(2), 1, "x must be an integer >= 2, got 1"),
        (float_in(0.0, 1.0, closed=False), 1.0, r"x must lie in \(0.0, 1.0\), got 1.0"),
        (one_of("a", "b"), "c", r"x must be one of \('a', 'b'\), got 'c'"),
        (instance_of(int), "3", "x must be a int, got '3'"),
        (tuple_of(positive_float), "ab", "x must be a sequence, got 'ab'"),
        (tuple_of(positive_float, length=2), (1.0,), r"x must have 2 entries, got \(1.0,\)"),
        (tuple_of(positive_float), (1.0, -2.0), r"x\[1\] must be positive, got -2.0"),
    ],
)
def test_each_check_names_the_argument_and_the_value(check, value, message):
    with pytest.raises(ValueError, match=message):
        check("x", value)


def test_checks_return_normalised_values():
    assert finite_float("x", np.float32(0.5)) == 0.5 and type(finite_float("x", 1)) is float
    assert positive_int("x", np.int64(3)) == 3 and type(positive_int("x", np.int64(3))) is int
    assert optional(positive_float)("x", None) is None
    assert optional(positive_float)("x", 2) == 2.0
    assert tuple_of(positive_float)("x", [1, 2]) == (1.0, 2.0)


@dataclass(frozen=True)
class _Example:
    rate_hz: float = checked(10.0, positive_float)
    names: tuple[str, ...] = checked(("a",), tuple_of(one_of("a", "b"), min_length=1))
    plain: int = 3

    def __post_init__(self) -> None:
        validate_fields(self)


def test_validate_fields_checks_declared_fields_and_stores_normalised_values():
    example = _Example(rate_hz=np.float64(20), names=["b", "a"], plain=-1)
    assert example.rate_hz == 20.0 and type(example.rate_hz) is float
    assert example.names == ("b", "a")
    assert example.plain == -1  # not declared with checked(): left alone
    with pytest.raises(ValueError, match="_Example.rate_hz must be positive, got -1"):
        _Example(rate_hz=-1)
    with pytest.raises(ValueError, match=r"_Example.names\[0\] must be one of"):
        _Example(names=("c",))
    with pytest.raises(ValueError, match="_Example.names must have at least 1 entries"):
        _Example(names=())


@dataclass(frozen=True)
class _Required:
    steps: int = required(positive_int)
    rate_hz: float = checked(10.0, positive_float)

    def __post_init__(self) -> None:
        validate_fields(self)


def test_required_fields_have_no_default_and_are_checked():
    assert _Required(3).steps == 3
    with pytest.raises(TypeError):
        _Required()
    with pytest.raises(ValueError, match="_Required.steps must be a positive integer, got 0"):
        _Required(0)


def test_an_unknown_field_is_a_type_error_worded_as_python_words_it_and_a_value_error():
    from detector.validation import UnknownFieldError, check_known_fields

    check_known_fields("Thing", ["a"], ["a", "b"])
    with pytest.raises(
        TypeError, match=r"Thing got an unexpected keyword argument 'frameskip'; known fields: \['a', 'b'\]"
    ):
        check_known_fields("Thing", ["frameskip"], ["b", "a"])
    with pytest.raises(ValueError, match=r"'x' \(and \['y'\]\)"):
        check_known_fields("Thing", ["y", "x"], ["a"])
    assert issubclass(UnknownFieldError, TypeError) and issubclass(UnknownFieldError, ValueError)
