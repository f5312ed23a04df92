"""Naive Bayes entrapment detection for planetary rovers (numpy only; usable on any log).

The paper's detector (``recursion="paper"``, with the literal rule at
``probability_floor=0``), an HMM filter that works in practice (the default),
a latched alarm for the SOS, the formal entrapment criteria used to label data,
model fitting, a speed-aware model whose class densities depend on the assumed
speed (:mod:`detector.speed_model`), baselines and an evaluation harness.
"""

from detector.alarm import AlarmTrace, EntrapmentAlarm
from detector.authors_node import AuthorsNodeDetector, NodeEstimate
from detector.baselines import AuthorsClampedDetector, BaselineEstimate, CusumDetector, SlipRatioDetector
from detector.criteria import (
    DEFAULT_THRESHOLDS,
    ENTRAPPED,
    NOT_ENTRAPPED,
    UNDEFINED,
    CriterionThresholds,
    Label,
    TruthCriterion,
    entrapment_measured,
    entrapment_truth,
)
from detector.distributions import Gaussian, HalfGaussian
from detector.evaluate import (
    DelayStats,
    Episode,
    EvaluationReport,
    EvaluationSettings,
    evaluate,
    evaluate_traces,
    roc_curve,
    run_detector,
)
from detector.features import divergence_features
from detector.fit import PAPER_MIN_DIVERGED_Q, FitReport, fit_labelled, fit_model
from detector.model import (
    AUTHORS_MODEL,
    AUTHORS_WEIGHT,
    MODELS,
    PAPER_MODEL,
    SIM_MODEL,
    AnyModel,
    EntrapmentModel,
    get_fixed_model,
    get_model,
)
from detector.naive_bayes import (
    NaiveBayesEntrapmentDetector,
    RoverStatus,
    StatusEstimate,
    switch_probabilities,
)
from detector.protocol import Estimate, StreamingDetector
from detector.speed_model import (
    SIM_SPEED_MODEL,
    LinearGaussian,
    LinearHalfGaussian,
    SpeedAwareModel,
    SpeedFitReport,
    assumed_speed,
    fit_speed_model,
)
from detector.synthetic import (
    ROCKY_NOISE,
    TRACE_KEYS,
    Segment,
    TraceNoise,
    driving_trace,
    paper_like_trace,
    synthetic_trace,
)

__all__ = [
    "AUTHORS_MODEL",
    "AUTHORS_WEIGHT",
    "AlarmTrace",
    "AnyModel",
    "AuthorsClampedDetector",
    "AuthorsNodeDetector",
    "BaselineEstimate",
    "CriterionThresholds",
    "CusumDetector",
    "DEFAULT_THRESHOLDS",
    "DelayStats",
    "ENTRAPPED",
    "EntrapmentAlarm",
    "EntrapmentModel",
    "Episode",
    "Estimate",
    "EvaluationReport",
    "EvaluationSettings",
    "FitReport",
    "Gaussian",
    "HalfGaussian",
    "Label",
    "LinearGaussian",
    "LinearHalfGaussian",
    "MODELS",
    "NOT_ENTRAPPED",
    "NaiveBayesEntrapmentDetector",
    "NodeEstimate",
    "PAPER_MIN_DIVERGED_Q",
    "PAPER_MODEL",
    "ROCKY_NOISE",
    "RoverStatus",
    "SIM_MODEL",
    "SIM_SPEED_MODEL",
    "Segment",
    "SlipRatioDetector",
    "SpeedAwareModel",
    "SpeedFitReport",
    "StatusEstimate",
    "StreamingDetector",
    "TRACE_KEYS",
    "TraceNoise",
    "TruthCriterion",
    "UNDEFINED",
    "assumed_speed",
    "divergence_features",
    "driving_trace",
    "entrapment_measured",
    "entrapment_truth",
    "evaluate",
    "evaluate_traces",
    "fit_labelled",
    "fit_model",
    "fit_speed_model",
    "get_fixed_model",
    "get_model",
    "paper_like_trace",
    "roc_curve",
    "run_detector",
    "switch_probabilities",
    "synthetic_trace",
]
