"""A speed-aware entrapment model: the paper's four class densities, conditioned on the assumed speed.

The paper's features stay: the weighted divergence ``Q`` and the measured
speed ``|v_m|``. What changes is that each class density is a function of the
*assumed* speed ``u``, the R-norm of the odometry twist,
``u = sqrt([|v_a| |w_a|] R [|v_a| |w_a|]^T)`` (m/s for a straight drive):

* ``Q | diverged`` and ``|v_m| | moving`` are ``N(mean(u), std(u)^2)``,
* ``Q | consistent`` and ``|v_m| | stopped`` are half-normal with scale ``std(u)``,

with ``mean(u) = mean_mps + mean_slope u`` and ``std(u) = std_mps + std_slope u``
(:class:`LinearGaussian`, :class:`LinearHalfGaussian`). A stuck rover's ``Q`` is
about ``u`` and a sensor's noise grows with speed, so one pair of fixed
densities fitted at one speed is blind at another; these are fitted over the
whole speed range (:func:`fit_speed_model`) and hold at every speed.

Start from rest. Nothing is divided by ``u``: at ``u = 0`` every density is
still a proper one (``std_mps > 0``), so a relative divergence never blows up;
there the model is the paper's at rest (the diverged mean is ``mean_mps``).

Evidence per sample. Samples 10 ms apart are not independent (a start from
rest or a bump lasts several of them), so Naive Bayes would count one
transient many times over. Each log-likelihood ratio is limited to
``max_log_ratio``: an HMM filter then needs at least
``log(odds at its floor) / max_log_ratio`` samples (a few hundredths of a second)
to flip, which a start from rest does not last, while a real entrapment
does. :class:`~detector.naive_bayes.NaiveBayesEntrapmentDetector` takes this
model in place of an :class:`~detector.model.EntrapmentModel`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from detector.validation import (
    checked,
    finite_array,
    finite_float,
    instance_of,
    non_negative_float,
    positive_float,
    required,
    validate_fields,
)
from detector.weight import AUTHORS_WEIGHT, Weight, psd_weight

_HALF_LOG_2PI = 0.5 * math.log(2.0 * math.pi)
_LOG_2 = math.log(2.0)
#: E|x| = std sqrt(2 / pi) for a zero-mean normal x: the fit regresses sqrt(pi / 2) |x| on u.
_ABS_TO_STD = math.sqrt(math.pi / 2.0)
#: Smallest std at rest a fit returns (m/s): below it a density at rest would be a spike.
MIN_STD_MPS = 1e-4
#: Reweighting passes of the fit (the std weights the mean's least squares and back).
_FIT_PASSES = 4


def _linear_fit(
    x: np.ndarray, u: np.ndarray, weights: np.ndarray, through_origin: bool = False
) -> tuple[float, float]:
    """Weighted least squares ``x ~ a + b u`` (``a = 0`` through the origin): ``(a, b)``."""
    root = np.sqrt(weights)
    if through_origin:
        return 0.0, float(np.sum(weights * u * x) / np.sum(weights * u * u))
    design = np.stack([np.ones_like(u), u], axis=1) * root[:, None]
    (a, b), *_ = np.linalg.lstsq(design, x * root, rcond=None)
    return float(a), float(b)


def _std_fit(spread: np.ndarray, u: np.ndarray, weights: np.ndarray) -> tuple[float, float]:
    """``std(u) = a + b u`` from ``sqrt(pi/2) |residual|``, with ``b >= 0`` and ``a >= MIN_STD_MPS``."""
    a, b = _linear_fit(spread, u, weights)
    if b < 0.0:  # a std that shrank with speed would turn negative fast: fit a constant instead
        a, b = float(np.average(spread, weights=weights)), 0.0
    return max(a, MIN_STD_MPS), b


def _samples(x: object, u: object) -> tuple[np.ndarray, np.ndarray]:
    xs = finite_array("samples", x).ravel()
    us = finite_array("speeds", u).ravel()
    if xs.shape != us.shape:
        raise ValueError(f"samples and speeds must have the same size, got {xs.size} and {us.size}")
    if (us < 0.0).any():
        raise ValueError(f"speeds must be >= 0 (norms), found {float(us.min())!r}")
    return xs, us


@dataclass(frozen=True)
class LinearGaussian:
    """``x | u ~ N(mean_mps + mean_slope u, (std_mps + std_slope u)^2)`` for an assumed speed ``u >= 0``."""

    mean_mps: float = required(finite_float)
    mean_slope: float = required(finite_float)
    std_mps: float = required(positive_float)
    std_slope: float = checked(0.0, non_negative_float)

    def __post_init__(self) -> None:
        validate_fields(self)

    def mean(self, u: np.ndarray | float) -> np.ndarray | float:
        return self.mean_mps + self.mean_slope * u

    def std(self, u: np.ndarray | float) -> np.ndarray | float:
        return self.std_mps + self.std_slope * u

    def logpdf(self, x: object, u: object) -> np.ndarray:
        xs, us = np.asarray(x, dtype=float), np.asarray(u, dtype=float)
        std = self.std(us)
        z = (xs - self.mean(us)) / std
        return -0.5 * z * z - np.log(std) - _HALF_LOG_2PI

    @classmethod
    def fit(cls, samples: object, speeds: object, *, through_origin: bool = False) -> LinearGaussian:
        """Weighted least squares for the mean (``mean_mps = 0`` if ``through_origin``), then for
        the std from the absolute residuals, reweighted by ``1 / std(u)^2`` a few times."""
        x, u = _samples(samples, speeds)
        if x.size < 4:
            raise ValueError(f"LinearGaussian.fit needs at least 4 samples, got {x.size}")
        if through_origin and not (u > 0.0).any():
            raise ValueError("LinearGaussian.fit through the origin needs samples at speeds above 0")
        weights = np.ones_like(u)
        for _ in range(_FIT_PASSES):
            mean = _linear_fit(x, u, weights, through_origin)
            std = _std_fit(_ABS_TO_STD * np.abs(x - mean[0] - mean[1] * u), u, weights)
            weights = 1.0 / (std[0] + std[1] * u) ** 2
        return cls(mean[0], mean[1], std[0], std[1])

    def to_dict(self) -> dict[str, float | str]:
        return {"family": "linear_gaussian", "mean_mps": self.mean_mps, "mean_slope": self.mean_slope,
                "std_mps": self.std_mps, "std_slope": self.std_slope}  # fmt: skip


@dataclass(frozen=True)
class LinearHalfGaussian:
    """Half-normal on ``x >= 0`` with scale ``std_mps + std_slope u`` for an assumed speed ``u >= 0``."""

    std_mps: float = required(positive_float)
    std_slope: float = checked(0.0, non_negative_float)

    def __post_init__(self) -> None:
        validate_fields(self)

    def std(self, u: np.ndarray | float) -> np.ndarray | float:
        return self.std_mps + self.std_slope * u

    def logpdf(self, x: object, u: object) -> np.ndarray:
        xs, us = np.asarray(x, dtype=float), np.asarray(u, dtype=float)
        std = self.std(us)
        z = xs / std
        return np.where(xs >= 0.0, _LOG_2 - 0.5 * z * z - np.log(std) - _HALF_LOG_2PI, -np.inf)

    @classmethod
    def fit(cls, samples: object, speeds: object) -> LinearHalfGaussian:
        """Fit by mirroring, as the paper's half-Gaussians: the std from ``sqrt(pi/2) x`` against ``u``."""
        x, u = _samples(samples, speeds)
        if x.size < 4:
            raise ValueError(f"LinearHalfGaussian.fit needs at least 4 samples, got {x.size}")
        if (x < 0.0).any():
            raise ValueError(f"LinearHalfGaussian.fit: samples must be >= 0 (magnitudes), found {x.min()!r}")
        weights = np.ones_like(u)
        for _ in range(_FIT_PASSES):
            std = _std_fit(_ABS_TO_STD * x, u, weights)
            weights = 1.0 / (std[0] + std[1] * u) ** 2
        return cls(std[0], std[1])

    def to_dict(self) -> dict[str, float | str]:
        return {"family": "linear_half_gaussian", "std_mps": self.std_mps, "std_slope": self.std_slope}


def _linear_density(data: Mapping) -> LinearGaussian | LinearHalfGaussian:
    family = data.get("family")
    if family == "linear_gaussian":
        return LinearGaussian(data["mean_mps"], data["mean_slope"], data["std_mps"], data["std_slope"])
    if family == "linear_half_gaussian":
        return LinearHalfGaussian(data["std_mps"], data["std_slope"])
    raise ValueError(f"family must be 'linear_gaussian' or 'linear_half_gaussian', got {family!r}")


_ROLES = ("diverged", "consistent", "moving", "stopped")


def _speed_from_squares(va2: np.ndarray, wa2: np.ndarray, weight: Weight) -> np.ndarray:
    (r00, r01), (_, r11) = weight
    u2 = r00 * va2 + r11 * wa2
    if r01 != 0.0:
        u2 = np.maximum(u2 + 2.0 * r01 * np.sqrt(va2 * wa2), 0.0)
    return np.sqrt(u2)


def assumed_speed(
    v_assumed: object, w_assumed: object, weight: Weight | np.ndarray = AUTHORS_WEIGHT
) -> np.ndarray:
    """The assumed speed ``u = sqrt([|v_a| |w_a|] R [|v_a| |w_a|]^T)`` of (..., 3) odometry twists."""
    va = finite_array("v_assumed", v_assumed)
    wa = finite_array("w_assumed", w_assumed)
    if va.shape != wa.shape or va.shape[-1:] != (3,):
        raise ValueError(
            f"v_assumed and w_assumed must have equal shapes (..., 3), got {va.shape} and {wa.shape}"
        )
    return _speed_from_squares(
        np.sum(va * va, axis=-1), np.sum(wa * wa, axis=-1), psd_weight("weight", weight)
    )


@dataclass(frozen=True)
class SpeedAwareModel:
    """The four class densities of ``Q`` and ``|v_m|`` as functions of the assumed speed ``u``.

    Attributes:
        diverged: ``Q | diverged, u``.
        consistent: ``Q | consistent, u``.
        moving: ``|v_m| | moving, u``.
        stopped: ``|v_m| | stopped, u``.
        weight: R of ``Q`` and of ``u``.
        max_log_ratio: limit of each sample's log-likelihood ratio (see the module docstring).
        min_speed_mps: below this assumed speed a sample is no evidence of divergence (its
            ratio for "diverged" is at most 0): the velocity reference's noise at rest (about
            0.016 m/s) hides a crawl this slow, so a rover driven slower cannot be told from a
            stuck one, and one not driven cannot be entrapped.
    """

    diverged: LinearGaussian = required(instance_of(LinearGaussian))
    consistent: LinearHalfGaussian = required(instance_of(LinearHalfGaussian))
    moving: LinearGaussian = required(instance_of(LinearGaussian))
    stopped: LinearHalfGaussian = required(instance_of(LinearHalfGaussian))
    weight: Weight = checked(AUTHORS_WEIGHT, psd_weight)
    max_log_ratio: float = checked(1.0, positive_float)
    min_speed_mps: float = checked(0.025, non_negative_float)

    def __post_init__(self) -> None:
        validate_fields(self)

    @property
    def weight_matrix(self) -> np.ndarray:
        """R as a fresh (2, 2) array."""
        return np.array(self.weight)

    def assumed_speed(self, v_assumed: object, w_assumed: object) -> np.ndarray:
        """``u`` per sample from (..., 3) odometry twists (see :func:`assumed_speed`)."""
        return assumed_speed(v_assumed, w_assumed, self.weight)

    def assumed_speed_from_squares(self, va2: np.ndarray, wa2: np.ndarray) -> np.ndarray:
        """``u`` from ``|v_a|^2`` and ``|w_a|^2``."""
        return _speed_from_squares(va2, wa2, self.weight)

    def log_ratios(self, q: np.ndarray, speed: np.ndarray, u: np.ndarray) -> np.ndarray:
        """(2, ...) limited ratios ``log p(Q|diverged,u) / p(Q|consistent,u)`` and
        ``log p(|v_m||stopped,u) / p(|v_m||moving,u)``."""
        d = self.diverged.logpdf(q, u) - self.consistent.logpdf(q, u)
        d = np.where(u < self.min_speed_mps, np.minimum(d, 0.0), d)
        m = self.stopped.logpdf(speed, u) - self.moving.logpdf(speed, u)
        return np.clip(np.stack([d, m]), -self.max_log_ratio, self.max_log_ratio)

    def log_ratios_float(self, q: float, speed: float, va2: float, wa2: float) -> tuple[float, float]:
        """:meth:`log_ratios` of one sample on Python floats (``|v_a|^2``, ``|w_a|^2`` given)."""
        (r00, r01), (_, r11) = self.weight
        u2 = r00 * va2 + r11 * wa2
        if r01 != 0.0:
            u2 = max(u2 + 2.0 * r01 * math.sqrt(va2 * wa2), 0.0)
        u = math.sqrt(u2)
        dv, cs, mv, st = self.diverged, self.consistent, self.moving, self.stopped
        s_d, s_c = dv.std_mps + dv.std_slope * u, cs.std_mps + cs.std_slope * u
        s_m, s_s = mv.std_mps + mv.std_slope * u, st.std_mps + st.std_slope * u
        z_d = (q - dv.mean_mps - dv.mean_slope * u) / s_d
        z_m = (speed - mv.mean_mps - mv.mean_slope * u) / s_m
        z_c, z_s = q / s_c, speed / s_s
        ld = 0.5 * (z_c * z_c - z_d * z_d) + math.log(s_c / s_d) - _LOG_2
        lm = 0.5 * (z_m * z_m - z_s * z_s) + math.log(s_m / s_s) + _LOG_2
        limit = self.max_log_ratio
        if u < self.min_speed_mps:
            ld = min(ld, 0.0)
        return max(min(ld, limit), -limit), max(min(lm, limit), -limit)

    def to_dict(self) -> dict:
        """JSON-ready description, the inverse of :meth:`from_dict`."""
        data: dict = {role: getattr(self, role).to_dict() for role in _ROLES}
        data["weight"] = [list(row) for row in self.weight]
        data["max_log_ratio"] = self.max_log_ratio
        data["min_speed_mps"] = self.min_speed_mps
        return data

    @classmethod
    def from_dict(cls, data: Mapping) -> SpeedAwareModel:
        missing = [key for key in (*_ROLES, "weight", "max_log_ratio", "min_speed_mps") if key not in data]
        if missing:
            raise ValueError(f"SpeedAwareModel.from_dict: missing keys {missing}")
        densities: dict[str, Any] = {role: _linear_density(data[role]) for role in _ROLES}
        return cls(
            **densities,
            weight=data["weight"],
            max_log_ratio=data["max_log_ratio"],
            min_speed_mps=data["min_speed_mps"],
        )


@dataclass(frozen=True)
class SpeedFitReport:
    """A fitted speed-aware model and the samples behind each density."""

    model: SpeedAwareModel
    n_diverged: int
    n_consistent: int
    n_moving: int
    n_stopped: int

    def to_dict(self) -> dict:
        return {
            "model": self.model.to_dict(),
            "n_diverged": self.n_diverged,
            "n_consistent": self.n_consistent,
            "n_moving": self.n_moving,
            "n_stopped": self.n_stopped,
        }


def fit_speed_model(
    q: object,
    speed: object,
    assumed_speed: object,
    diverged: object,
    moving: object,
    *,
    weight: Weight | np.ndarray = AUTHORS_WEIGHT,
    max_log_ratio: float = 1.0,
    min_speed_mps: float = 0.025,
) -> SpeedFitReport:
    """Fit the four speed-conditioned densities from per-sample features and labels.

    Args:
        q, speed: (N,) ``Q`` and ``|v_m|`` (see :func:`detector.features.divergence_features`).
        assumed_speed: (N,) ``u`` (see :meth:`SpeedAwareModel.assumed_speed`).
        diverged, moving: (N,) labels 1, 0 or -1 (unlabelled); booleans are accepted.
        weight: R used for ``Q`` and ``u`` (stored in the model).
        max_log_ratio: the evidence limit stored in the model.
        min_speed_mps: stored in the model; diverged samples at a lower assumed speed are left
            out of the diverged density, whose mean is fitted through the origin. A rover not
            driven (a stop's coasting, a push) cannot be entrapped; with its samples the density
            would claim the sensor's noise at rest, and a resting rover would read "diverged".
    """
    q = finite_array("q", q, ndim=1)
    s = finite_array("speed", speed, ndim=1)
    u = finite_array("assumed_speed", assumed_speed, ndim=1)
    for name, array in (("speed", s), ("assumed_speed", u)):
        if array.shape != q.shape:
            raise ValueError(f"{name} has shape {array.shape}, but q has shape {q.shape}")
    labels = []
    for name, value in (("diverged", diverged), ("moving", moving)):
        label = np.asarray(value)
        label = label.astype(np.int8) if label.dtype == bool else label
        if label.shape != q.shape:
            raise ValueError(f"{name} has shape {label.shape}, but q has shape {q.shape}")
        if not np.isin(label, (-1, 0, 1)).all():
            raise ValueError(f"{name} labels must be 1, 0 or -1, found {np.unique(label).tolist()}")
        labels.append(label)
    d, m = labels
    driven = (d == 1) & (u >= non_negative_float("min_speed_mps", min_speed_mps))

    def fitted(name: str, family: Any, x: np.ndarray, at: np.ndarray, origin: bool = False) -> Any:
        try:
            return family.fit(x, at, through_origin=True) if origin else family.fit(x, at)
        except ValueError as error:
            raise ValueError(f"cannot fit {name} ({x.size} samples): {error}") from None

    model = SpeedAwareModel(
        diverged=fitted("diverged", LinearGaussian, q[driven], u[driven], True),
        consistent=fitted("consistent", LinearHalfGaussian, q[d == 0], u[d == 0]),
        moving=fitted("moving", LinearGaussian, s[m == 1], u[m == 1]),
        stopped=fitted("stopped", LinearHalfGaussian, s[m == 0], u[m == 0]),
        weight=psd_weight("weight", weight),
        max_log_ratio=max_log_ratio,
        min_speed_mps=min_speed_mps,
    )
    counts = (int(driven.sum()), int((d == 0).sum()), int((m == 1).sum()), int((m == 0).sum()))
    return SpeedFitReport(model, *counts)


# rover-rescue detect fit --speed-aware   (seeds 0-1 of every scenario, TRAIN_SPEEDS_MPS both ways)
#: The speed-aware model fitted on the simulator's recordings over commanded speeds 0.05-0.5 m/s.
SIM_SPEED_MODEL = SpeedAwareModel(
    diverged=LinearGaussian(0.0, 0.9556599187848924, 0.010186621410880533, 0.09173953495128959),
    consistent=LinearHalfGaussian(0.021416106117950248, 0.050254152253038704),
    moving=LinearGaussian(
        0.043740203664233736, 0.5403177224185801, 0.03854717044683956, 0.010374078133591555
    ),
    stopped=LinearHalfGaussian(0.019710168698773168, 0.0),
    weight=AUTHORS_WEIGHT,
    max_log_ratio=1.0,
    min_speed_mps=0.025,
)
