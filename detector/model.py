"""The entrapment model: four likelihoods and the weight matrix of the divergence Q.

Presets live in :data:`MODELS` (read-only); add one by defining the constant in
its own module and listing it there, then every tool that takes a model name
(``get_model``, the CLI) knows it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from detector import sim_model
from detector.distributions import Density, Gaussian, HalfGaussian, density_from_dict
from detector.speed_model import SIM_SPEED_MODEL, SpeedAwareModel
from detector.validation import checked, instance_of, required, validate_fields
from detector.weight import AUTHORS_WEIGHT, Weight, psd_weight

_ROLES = ("diverged", "consistent", "moving", "stopped")

_density = instance_of(Gaussian, HalfGaussian)


@dataclass(frozen=True)
class EntrapmentModel:
    """``Q | D`` and ``|v_m| | M`` likelihoods plus the weight R of ``Q``.

    Attributes:
        diverged: density of Q when odometry and measurement diverge.
        consistent: density of Q when they agree.
        moving: density of the measured speed |v_m| (m/s) when moving.
        stopped: density of |v_m| when stopped.
        weight: R in ``Q = sqrt([e_v e_w] R [e_v e_w]^T)``, symmetric PSD,
            stored as a tuple of tuples so the model stays hashable.
    """

    diverged: Density = required(_density)
    consistent: Density = required(_density)
    moving: Density = required(_density)
    stopped: Density = required(_density)
    weight: Weight = checked(AUTHORS_WEIGHT, psd_weight)

    def __post_init__(self) -> None:
        validate_fields(self)

    @property
    def weight_matrix(self) -> np.ndarray:
        """R as a fresh (2, 2) array."""
        return np.array(self.weight)

    def log_likelihood_ratio_coefficients(self) -> np.ndarray:
        """(2, 3) array: row 0 gives ``log p(Q|diverged) - log p(Q|consistent)`` and
        row 1 ``log p(s|stopped) - log p(s|moving)`` as ``a x^2 + b x + c`` (x >= 0)."""
        d = np.subtract(self.diverged.log_density_coefficients(), self.consistent.log_density_coefficients())
        m = np.subtract(self.stopped.log_density_coefficients(), self.moving.log_density_coefficients())
        return np.stack([d, m])

    def likelihood_crossovers(self) -> tuple[float, float]:
        """Smallest ``Q`` and ``|v_m|`` >= 0 at which one sample favours diverged / stopped
        equally to consistent / moving (NaN when the two densities never cross)."""

        def crossing(a: float, b: float, c: float) -> float:
            # Smallest root of a x^2 + b x + c = 0 on x >= 0.
            roots = np.roots([a, b, c]) if a != 0.0 else np.array([-c / b]) if b != 0.0 else np.array([])
            real = sorted(float(r.real) for r in np.atleast_1d(roots) if abs(r.imag) < 1e-12 and r.real >= 0)
            return real[0] if real else math.nan

        (a_d, b_d, c_d), (a_m, b_m, c_m) = self.log_likelihood_ratio_coefficients()
        return crossing(a_d, b_d, c_d), crossing(a_m, b_m, c_m)

    def to_dict(self) -> dict:
        """JSON-ready description, the inverse of :meth:`from_dict`."""
        data: dict = {role: getattr(self, role).to_dict() for role in _ROLES}
        data["weight"] = [list(row) for row in self.weight]
        return data

    @classmethod
    def from_dict(cls, data: Mapping) -> EntrapmentModel:
        missing = [key for key in (*_ROLES, "weight") if key not in data]
        if missing:
            raise ValueError(f"EntrapmentModel.from_dict: missing keys {missing}")
        return cls(**{role: density_from_dict(data[role]) for role in _ROLES}, weight=data["weight"])


#: The four distributions fitted in the paper (AutoKrawler data, variances) with the authors' R.
PAPER_MODEL = EntrapmentModel(
    diverged=Gaussian(0.426055, 0.011208),
    consistent=HalfGaussian(0.042947),
    moving=Gaussian(0.252618, 0.022222),
    stopped=HalfGaussian(0.000137),
    weight=AUTHORS_WEIGHT,
)

#: The re-tuned values of the authors' later ROS node.
AUTHORS_MODEL = EntrapmentModel(
    diverged=Gaussian(0.40272, 0.10208),
    consistent=HalfGaussian(0.08947),
    moving=Gaussian(0.252618, 0.12222),
    stopped=HalfGaussian(0.03013),
    weight=AUTHORS_WEIGHT,
)

#: Fitted on the simulator's recordings of the paper's four scenarios (see :mod:`detector.sim_model`).
SIM_MODEL = EntrapmentModel(
    diverged=sim_model.DIVERGED,
    consistent=sim_model.CONSISTENT,
    moving=sim_model.MOVING,
    stopped=sim_model.STOPPED,
    weight=AUTHORS_WEIGHT,
)

#: Any model the Naive Bayes detector takes.
AnyModel = EntrapmentModel | SpeedAwareModel

#: Named presets. Read-only: presets are code, not runtime state.
MODELS: Mapping[str, AnyModel] = MappingProxyType(
    {"paper": PAPER_MODEL, "authors": AUTHORS_MODEL, "sim": SIM_MODEL, "sim_speed": SIM_SPEED_MODEL}
)


def get_model(name: str | AnyModel) -> AnyModel:
    """A preset by name (see :data:`MODELS`); an ``EntrapmentModel`` or ``SpeedAwareModel`` passes through."""
    if isinstance(name, (EntrapmentModel, SpeedAwareModel)):
        return name
    try:
        return MODELS[name]
    except (KeyError, TypeError):
        choices = sorted(MODELS)
        raise ValueError(
            f"model must be one of {choices}, an EntrapmentModel or a SpeedAwareModel, got {name!r}"
        ) from None


def get_fixed_model(name: str | AnyModel) -> EntrapmentModel:
    """:func:`get_model` for a tool that needs the paper's fixed densities (not a speed-aware model)."""
    model = get_model(name)
    if not isinstance(model, EntrapmentModel):
        raise ValueError(f"model must have fixed densities (an EntrapmentModel), got {name!r}")
    return model
