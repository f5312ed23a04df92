"""The paper's two likelihood families: a Gaussian and a half-Gaussian.

Both are parameterised by their *variance* (the paper reports variances, not
standard deviations). For ``x >= 0`` both log-densities are quadratics in
``x``; :meth:`log_density_coefficients` exposes the coefficients so the
detector can evaluate log-likelihood ratios with a few fused array operations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from detector.validation import finite_array, finite_float, positive_float, required, validate_fields

_LOG_2 = math.log(2.0)


def _points(x: object) -> np.ndarray:
    """Evaluation points: NaN is an error, +-inf is a legitimate (zero-density) point."""
    array = np.asarray(x, dtype=float)
    if np.isnan(array).any():
        raise ValueError("x must not contain NaN")
    return array


@dataclass(frozen=True)
class Gaussian:
    """Normal distribution ``N(mean, var)``."""

    mean: float = required(finite_float)
    var: float = required(positive_float)
    _log_norm: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        validate_fields(self)
        object.__setattr__(self, "_log_norm", -0.5 * math.log(2.0 * math.pi * self.var))

    @property
    def std(self) -> float:
        return math.sqrt(self.var)

    def logpdf(self, x: object) -> np.ndarray:
        x = _points(x)
        with np.errstate(invalid="ignore", over="ignore"):
            return self._log_norm - (x - self.mean) ** 2 / (2.0 * self.var)

    def pdf(self, x: object) -> np.ndarray:
        return np.exp(self.logpdf(x))

    def log_density_coefficients(self) -> tuple[float, float, float]:
        """``(a, b, c)`` with ``logpdf(x) = a x^2 + b x + c``."""
        a = -0.5 / self.var
        return a, self.mean / self.var, self._log_norm + a * self.mean**2

    @classmethod
    def fit(cls, samples: object) -> Gaussian:
        """Maximum-likelihood fit: sample mean and (biased, ddof=0) sample variance."""
        x = finite_array("samples", samples).ravel()
        if x.size < 2:
            raise ValueError(f"Gaussian.fit needs at least 2 samples, got {x.size}")
        mean = float(x.mean())
        var = float(np.mean((x - mean) ** 2))
        if var <= 0.0:
            raise ValueError(f"Gaussian.fit: samples have zero variance (all equal to {mean!r})")
        return cls(mean, var)

    def to_dict(self) -> dict[str, float | str]:
        return {"family": "gaussian", "mean": self.mean, "var": self.var}


@dataclass(frozen=True)
class HalfGaussian:
    """Half-normal distribution on ``x >= 0``: ``pdf(x) = 2 N(x; 0, var)``."""

    var: float = required(positive_float)
    _log_norm: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        validate_fields(self)
        object.__setattr__(self, "_log_norm", _LOG_2 - 0.5 * math.log(2.0 * math.pi * self.var))

    @property
    def std(self) -> float:
        """Scale parameter (standard deviation of the mirrored Gaussian)."""
        return math.sqrt(self.var)

    def logpdf(self, x: object) -> np.ndarray:
        x = _points(x)
        with np.errstate(invalid="ignore", over="ignore"):
            inside = self._log_norm - x**2 / (2.0 * self.var)
        return np.where(x >= 0.0, inside, -np.inf)

    def pdf(self, x: object) -> np.ndarray:
        return np.exp(self.logpdf(x))

    def log_density_coefficients(self) -> tuple[float, float, float]:
        """``(a, b, c)`` with ``logpdf(x) = a x^2 + b x + c`` for ``x >= 0``."""
        return -0.5 / self.var, 0.0, self._log_norm

    @classmethod
    def fit(cls, samples: object) -> HalfGaussian:
        """Fit by mirroring: the ML variance of ``N(0, var)`` on ``x`` and ``-x``, i.e. ``mean(x^2)``.

        This is how the authors fitted their half-Gaussians. Samples must be
        magnitudes (``>= 0``); a negative one means the wrong quantity was passed.
        """
        x = finite_array("samples", samples).ravel()
        if x.size < 1:
            raise ValueError("HalfGaussian.fit needs at least 1 sample, got 0")
        if (x < 0.0).any():
            raise ValueError(f"HalfGaussian.fit: samples must be >= 0 (magnitudes), found {float(x.min())!r}")
        var = float(np.mean(x**2))
        if var <= 0.0:
            raise ValueError("HalfGaussian.fit: all samples are 0, the variance would be 0")
        return cls(var)

    def to_dict(self) -> dict[str, float | str]:
        return {"family": "half_gaussian", "var": self.var}


Density = Gaussian | HalfGaussian


def density_from_dict(data: dict) -> Density:
    """Inverse of ``to_dict`` for either family."""
    family = data.get("family")
    if family == "gaussian":
        return Gaussian(data["mean"], data["var"])
    if family == "half_gaussian":
        return HalfGaussian(data["var"])
    raise ValueError(f"family must be 'gaussian' or 'half_gaussian', got {family!r}")
