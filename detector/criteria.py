"""The paper's formal entrapment criteria, used to label data.

With ground truth::

    entrapped  <=>  |x_g| < eps0  and  |x_a - x_g| > eps_ag

and, with a measured velocity, the same test with ``x_m`` in place of ``x_g``,
valid only where ``|x_m - x_g| < eps_mg``; elsewhere entrapment is *undefined*
(not false).

``x`` is the body twist ``[v; w]``. Its norm mixes m/s and rad/s, so the
angular part is scaled by a length (``angular_scale_m``, default 1 m, about the
AutoKrawler's minimum turning radius): 1 rad/s then weighs like 1 m/s.

Labels are int8 arrays: :data:`ENTRAPPED` (1), :data:`NOT_ENTRAPPED` (0) and
:data:`UNDEFINED` (-1), so they can be stored in a log beside the velocities
and masked with ``label >= 0``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from detector.validation import checked, finite_array, positive_float, validate_fields


class Label(IntEnum):
    """Tri-state entrapment label."""

    UNDEFINED = -1
    NOT_ENTRAPPED = 0
    ENTRAPPED = 1


UNDEFINED = np.int8(Label.UNDEFINED)
NOT_ENTRAPPED = np.int8(Label.NOT_ENTRAPPED)
ENTRAPPED = np.int8(Label.ENTRAPPED)


@dataclass(frozen=True)
class CriterionThresholds:
    """The criteria's tolerances, chosen for an AutoKrawler at about 0.25 m/s.

    Attributes:
        eps0_mps: below this twist norm the rover counts as not moving; 0.04
            m/s lets a jiggling-but-stuck rover count as stopped while a rover
            creeping at a sixth of its nominal speed still counts as moving.
        eps_ag_mps: odometry must exceed the true motion by more than this
            (0.1 m/s, 40% of the nominal speed) for the rover to be "driving".
        eps_mg_mps: the measured twist may differ from the truth by at most
            this for the measured criterion to be defined (0.1 m/s, a few
            standard deviations of a tracker or visual odometry).
        angular_scale_m: length converting rad/s to m/s in twist norms.
    """

    eps0_mps: float = checked(0.04, positive_float)
    eps_ag_mps: float = checked(0.10, positive_float)
    eps_mg_mps: float = checked(0.10, positive_float)
    angular_scale_m: float = checked(1.0, positive_float)

    def __post_init__(self) -> None:
        validate_fields(self)


DEFAULT_THRESHOLDS = CriterionThresholds()


def _thresholds(thresholds: CriterionThresholds | None, **overrides: float | None) -> CriterionThresholds:
    base = DEFAULT_THRESHOLDS if thresholds is None else thresholds
    if not isinstance(base, CriterionThresholds):
        raise ValueError(f"thresholds must be a CriterionThresholds, got {type(base).__name__}")
    changes = {name: value for name, value in overrides.items() if value is not None}
    return dataclasses.replace(base, **changes) if changes else base


def _twists(names: tuple[str, ...], values: tuple[object, ...]) -> list[np.ndarray]:
    arrays = [finite_array(name, value) for name, value in zip(names, values, strict=True)]
    for name, array in zip(names, arrays, strict=True):
        if array.ndim == 0 or array.shape[-1] != 3:
            raise ValueError(f"{name} must have last dimension 3, got shape {array.shape}")
        if array.shape != arrays[0].shape:
            raise ValueError(f"{name} has shape {array.shape}, but {names[0]} has shape {arrays[0].shape}")
    return arrays


def twist_norm(v: np.ndarray, w: np.ndarray, angular_scale_m: float) -> np.ndarray:
    """``|[v; L w]|`` over the last axis."""
    return np.sqrt(np.einsum("...i,...i->...", v, v) + angular_scale_m**2 * np.einsum("...i,...i->...", w, w))


def entrapment_truth(
    v_assumed: object,
    w_assumed: object,
    v_true: object,
    w_true: object,
    thresholds: CriterionThresholds | None = None,
    *,
    eps0: float | None = None,
    eps_ag: float | None = None,
) -> np.ndarray:
    """The ground-truth criterion per sample: int8 ENTRAPPED or NOT_ENTRAPPED.

    Args:
        v_assumed, w_assumed: (..., 3) odometry twist.
        v_true, w_true: (..., 3) true twist (same frame).
        thresholds: tolerances (default :data:`DEFAULT_THRESHOLDS`).
        eps0, eps_ag: override single tolerances (m/s).
    """
    th = _thresholds(thresholds, eps0_mps=eps0, eps_ag_mps=eps_ag)
    names = ("v_assumed", "w_assumed", "v_true", "w_true")
    va, wa, vg, wg = _twists(names, (v_assumed, w_assumed, v_true, w_true))
    return np.asarray(TruthCriterion(th).holds(va, wa, vg, wg)).astype(np.int8)


class TruthCriterion:
    """:func:`entrapment_truth` with its tolerances checked once, for a loop's own arrays.

    ``holds(v_assumed, w_assumed, v_true, w_true)`` is
    ``entrapment_truth(...) == ENTRAPPED`` (a bool array) without the per-call
    checks: for callers that test the criterion at every step on float arrays
    they built themselves (finite, last dimension 3, all of one shape), such
    as the mission env, where the checks cost more than the test. Other input
    is not checked; use :func:`entrapment_truth` for it.
    """

    def __init__(self, thresholds: CriterionThresholds | None = None) -> None:
        self.thresholds = _thresholds(thresholds)
        th = self.thresholds
        self._scale, self._eps0, self._eps_ag = th.angular_scale_m, th.eps0_mps, th.eps_ag_mps

    def holds(self, v_assumed: np.ndarray, w_assumed: np.ndarray, v_true: np.ndarray, w_true: np.ndarray):
        """Bool array: the criterion holds (:func:`entrapment_truth` computes through this)."""
        L = self._scale
        still = twist_norm(v_true, w_true, L) < self._eps0
        driven = twist_norm(v_assumed - v_true, w_assumed - w_true, L) > self._eps_ag
        return still & driven


def entrapment_measured(
    v_assumed: object,
    w_assumed: object,
    v_measured: object,
    w_measured: object,
    v_true: object,
    w_true: object,
    thresholds: CriterionThresholds | None = None,
    *,
    eps0: float | None = None,
    eps_ag: float | None = None,
    eps_mg: float | None = None,
) -> np.ndarray:
    """The measured criterion per sample: int8 ENTRAPPED, NOT_ENTRAPPED or UNDEFINED.

    UNDEFINED where the measurement is not ``eps_mg``-close to the truth.
    """
    th = _thresholds(thresholds, eps0_mps=eps0, eps_ag_mps=eps_ag, eps_mg_mps=eps_mg)
    names = ("v_assumed", "w_assumed", "v_measured", "w_measured", "v_true", "w_true")
    va, wa, vm, wm, vg, wg = _twists(names, (v_assumed, w_assumed, v_measured, w_measured, v_true, w_true))
    L = th.angular_scale_m
    still = twist_norm(vm, wm, L) < th.eps0_mps
    driven = twist_norm(va - vm, wa - wm, L) > th.eps_ag_mps
    off = twist_norm(vm - vg, wm - wg, L) >= th.eps_mg_mps
    return np.where(off, UNDEFINED, np.asarray(still & driven).astype(np.int8)).astype(np.int8)
