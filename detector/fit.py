"""Learning an :class:`~detector.model.EntrapmentModel` from labelled samples.

The paper's recipe: ``Q | diverged`` and ``|v_m| | moving`` are Gaussians,
``Q | consistent`` and ``|v_m| | stopped`` half-Gaussians (fitted by
mirroring), and diverged samples with ``Q <= 0.075`` (transients while
commands switch) are dropped before fitting.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from detector.distributions import Density, Gaussian, HalfGaussian
from detector.model import AUTHORS_WEIGHT, EntrapmentModel, Weight, psd_weight
from detector.validation import finite_array, non_negative_float

#: The paper's preprocessing threshold for diverged samples.
PAPER_MIN_DIVERGED_Q = 0.075


@dataclass(frozen=True)
class FitReport:
    """A fitted model and the samples behind each of its distributions."""

    model: EntrapmentModel
    n_diverged: int
    n_diverged_dropped: int
    n_consistent: int
    n_moving: int
    n_stopped: int

    def to_dict(self) -> dict:
        return {
            "model": self.model.to_dict(),
            "n_diverged": self.n_diverged,
            "n_diverged_dropped": self.n_diverged_dropped,
            "n_consistent": self.n_consistent,
            "n_moving": self.n_moving,
            "n_stopped": self.n_stopped,
        }


def fit_model(
    q_diverged: object,
    q_consistent: object,
    speed_moving: object,
    speed_stopped: object,
    *,
    weight: Weight | np.ndarray = AUTHORS_WEIGHT,
    min_diverged_q: float = PAPER_MIN_DIVERGED_Q,
) -> FitReport:
    """Fit the four distributions from per-class feature samples.

    Args:
        q_diverged, q_consistent: Q samples (>= 0) of each divergence class.
        speed_moving, speed_stopped: measured speeds (m/s, >= 0) of each movement class.
        weight: R used to compute the Q samples (stored in the model).
        min_diverged_q: diverged samples with ``Q <=`` this are dropped
            (0 keeps all of them).

    Raises:
        ValueError: non-finite or negative samples, or too few samples left
            in a class to fit it.
    """
    floor = non_negative_float("min_diverged_q", min_diverged_q)
    weight = psd_weight("weight", weight)
    classes = {}
    for name, samples in (
        ("q_diverged", q_diverged),
        ("q_consistent", q_consistent),
        ("speed_moving", speed_moving),
        ("speed_stopped", speed_stopped),
    ):
        x = finite_array(name, samples).ravel()
        if (x < 0.0).any():
            raise ValueError(f"{name} must be >= 0 (a norm), found {float(x.min())!r}")
        classes[name] = x
    diverged = classes["q_diverged"]
    kept = diverged[diverged > floor] if floor > 0.0 else diverged

    def fitted(name: str, family: type[Gaussian] | type[HalfGaussian], x: np.ndarray) -> Density:
        try:
            return family.fit(x)
        except ValueError as error:
            raise ValueError(f"cannot fit {name} ({x.size} samples): {error}") from None

    model = EntrapmentModel(
        diverged=fitted("q_diverged", Gaussian, kept),
        consistent=fitted("q_consistent", HalfGaussian, classes["q_consistent"]),
        moving=fitted("speed_moving", Gaussian, classes["speed_moving"]),
        stopped=fitted("speed_stopped", HalfGaussian, classes["speed_stopped"]),
        weight=weight,
    )
    return FitReport(
        model=model,
        n_diverged=int(kept.size),
        n_diverged_dropped=int(diverged.size - kept.size),
        n_consistent=int(classes["q_consistent"].size),
        n_moving=int(classes["speed_moving"].size),
        n_stopped=int(classes["speed_stopped"].size),
    )


def fit_labelled(
    q: object,
    speed: object,
    diverged: object,
    moving: object,
    *,
    weight: Weight | np.ndarray = AUTHORS_WEIGHT,
    min_diverged_q: float = PAPER_MIN_DIVERGED_Q,
) -> FitReport:
    """Fit from per-sample features and labels.

    Args:
        q, speed: (N,) features (see :func:`detector.features.divergence_features`).
        diverged: (N,) divergence label: 1 diverged, 0 consistent, -1 unlabelled
            (booleans are accepted).
        moving: (N,) movement label: 1 moving, 0 stopped, -1 unlabelled.
    """
    q = finite_array("q", q, ndim=1)
    speed = finite_array("speed", speed, ndim=1)
    labels = {}
    for name, value in (("diverged", diverged), ("moving", moving)):
        label = np.asarray(value)
        if label.shape != q.shape:
            raise ValueError(f"{name} has shape {label.shape}, but q has shape {q.shape}")
        label = label.astype(np.int8) if label.dtype == bool else label
        if not np.isin(label, (-1, 0, 1)).all():
            raise ValueError(
                f"{name} labels must be 1, 0 or -1 (unlabelled), found {np.unique(label).tolist()}"
            )
        labels[name] = label
    if speed.shape != q.shape:
        raise ValueError(f"speed has shape {speed.shape}, but q has shape {q.shape}")
    return fit_model(
        q[labels["diverged"] == 1],
        q[labels["diverged"] == 0],
        speed[labels["moving"] == 1],
        speed[labels["moving"] == 0],
        weight=weight,
        min_diverged_q=min_diverged_q,
    )
