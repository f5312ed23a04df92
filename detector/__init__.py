"""Naive Bayes entrapment detection for planetary rovers (numpy only; usable on any log).

The paper's detector (``recursion="paper"``, with the literal rule at
``probability_floor=0``), an HMM filter that works in practice (the default),
a latched alarm for the SOS, the formal entrapment criteria used to label data,
model fitting, baselines and an evaluation harness.
"""

from detector.alarm import EntrapmentAlarm
from detector.criteria import (
    DEFAULT_THRESHOLDS,
    ENTRAPPED,
    NOT_ENTRAPPED,
    UNDEFINED,
    CriterionThresholds,
    Label,
    entrapment_measured,
    entrapment_truth,
)
from detector.distributions import Gaussian, HalfGaussian
from detector.model import AUTHORS_MODEL, AUTHORS_WEIGHT, MODELS, PAPER_MODEL, EntrapmentModel, get_model
from detector.naive_bayes import NaiveBayesEntrapmentDetector, RoverStatus, StatusEstimate, switch_probability

__all__ = [
    "AUTHORS_MODEL",
    "AUTHORS_WEIGHT",
    "DEFAULT_THRESHOLDS",
    "ENTRAPPED",
    "MODELS",
    "NOT_ENTRAPPED",
    "PAPER_MODEL",
    "UNDEFINED",
    "CriterionThresholds",
    "EntrapmentAlarm",
    "EntrapmentModel",
    "Gaussian",
    "HalfGaussian",
    "Label",
    "NaiveBayesEntrapmentDetector",
    "RoverStatus",
    "StatusEstimate",
    "entrapment_measured",
    "entrapment_truth",
    "get_model",
    "switch_probability",
]
