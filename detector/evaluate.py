"""Judging a detector: delays, misses, false alarms per hour, release, ROC/AUC, Brier.

Works on plain arrays. An :class:`Episode` is one timestamped stream of the
four velocities with a per-sample entrapment label (1 entrapped, 0 not, -1
undefined, as produced by :mod:`detector.criteria`). :func:`evaluate` runs a
detector over episodes (all episodes in one batch, one update per time step)
and passes its scores through an :class:`~detector.alarm.EntrapmentAlarm`;
:func:`evaluate_traces` computes the same report from score streams alone.

Definitions (times in seconds):

- An *event* is a run of entrapped samples; runs separated by less than
  ``merge_gap_s`` of other labels are one event (a jiggling rover flickers
  across eps0). Its onset is the first entrapped sample, its end the first
  sample after the run. Events shorter than ``min_event_s`` are transients:
  not detection targets, and not nominal time either.
- *Detection delay*: time from onset to the first sample at or after it with
  the alarm raised; an event is *missed* if that takes longer than
  ``deadline_s`` (or the episode ends first).
- *False alarms*: alarm rising edges at nominal samples, i.e. labelled 0 and
  farther than ``grace_s`` from any event. Rate per hour of nominal samples.
- *Release delay*: for detected events that end before the episode does, time
  from the end to the first sample with the alarm down (``release_delay_s``),
  and to the first sample with the score back at or below the threshold
  (``score_release_delay_s``); events never released are counted
  (``n_unreleased``), except those whose recording ends less than
  ``release_hold_s`` after the event, before any release could show: they are
  censored (``n_release_censored``), neither released nor unreleased.
- *ROC/AUC*: per sample over labelled samples, sweeping the threshold over
  every score value; AUC is the area under it (ties count half).
- *Brier score*: mean squared difference of score and label over labelled
  samples; NaN unless the scores are probabilities (a detector says so with
  ``score_is_probability``; plain arrays are judged by their range).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from detector.alarm import EntrapmentAlarm
from detector.protocol import StreamingDetector
from detector.validation import (
    checked,
    finite_array,
    finite_float,
    non_negative_float,
    positive_float,
    required,
    validate_fields,
)

#: Relative tolerance on the sample interval of an episode.
INTERVAL_RTOL = 1e-3


@dataclass(frozen=True)
class Episode:
    """One stream: times (N,), velocities (N, 3) and labels (N,) int8."""

    t_s: np.ndarray
    v_assumed: np.ndarray
    w_assumed: np.ndarray
    v_measured: np.ndarray
    w_measured: np.ndarray
    label: np.ndarray
    name: str = ""

    def __post_init__(self) -> None:
        where = f"Episode {self.name!r}" if self.name else "Episode"
        t = finite_array(f"{where}.t_s", self.t_s, ndim=1)
        if t.size < 2:
            raise ValueError(f"{where}.t_s needs at least 2 samples, got {t.size}")
        if not (np.diff(t) > 0).all():
            raise ValueError(f"{where}.t_s must be strictly increasing")
        object.__setattr__(self, "t_s", t)
        for key in ("v_assumed", "w_assumed", "v_measured", "w_measured"):
            array = finite_array(f"{where}.{key}", getattr(self, key))
            if array.shape != (t.size, 3):
                raise ValueError(f"{where}.{key} must have shape ({t.size}, 3), got {array.shape}")
            object.__setattr__(self, key, array)
        object.__setattr__(self, "label", _labels(f"{where}.label", self.label, t.size))

    @classmethod
    def from_trace(
        cls, trace: Mapping[str, np.ndarray], label_key: str = "entrapped_truth", name: str = ""
    ) -> Episode:
        """An episode from a log/trace mapping (``t``, the four velocities, a label array)."""
        missing = [
            k
            for k in ("t", "v_assumed", "w_assumed", "v_measured", "w_measured", label_key)
            if k not in trace
        ]
        if missing:
            raise ValueError(f"trace {name!r} is missing keys {missing}")
        return cls(
            trace["t"],
            trace["v_assumed"],
            trace["w_assumed"],
            trace["v_measured"],
            trace["w_measured"],
            trace[label_key],
            name,
        )

    @property
    def interval_s(self) -> float:
        return _interval(self.t_s, self.name)


def _labels(name: str, value: object, n: int) -> np.ndarray:
    label = np.asarray(value)
    if label.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got {label.shape}")
    if label.dtype == bool:
        return label.astype(np.int8)
    if not np.isin(label, (-1, 0, 1)).all():
        raise ValueError(f"{name} must hold 1, 0 or -1 (undefined), found {np.unique(label).tolist()}")
    return label.astype(np.int8)


def _interval(t: np.ndarray, name: str) -> float:
    steps = np.diff(t)
    dt = float(np.median(steps))
    if not np.allclose(steps, dt, rtol=INTERVAL_RTOL, atol=0.0):
        raise ValueError(
            f"episode {name!r} is not uniformly sampled (intervals {steps.min():.6g}..{steps.max():.6g} s)"
        )
    return dt


@dataclass(frozen=True)
class DelayStats:
    """Summary of a set of delays (s); NaN when empty."""

    values: tuple[float, ...]

    @property
    def count(self) -> int:
        return len(self.values)

    def _stat(self, fn: Callable[[np.ndarray], Any]) -> float:
        return float(fn(np.asarray(self.values))) if self.values else math.nan

    @property
    def median(self) -> float:
        return self._stat(np.median)

    @property
    def p95(self) -> float:
        return self._stat(lambda x: np.percentile(x, 95))

    @property
    def max(self) -> float:
        return self._stat(np.max)

    def to_dict(self) -> dict:
        return {"count": self.count, "median": self.median, "p95": self.p95, "max": self.max}


@dataclass(frozen=True)
class EvaluationReport:
    """Everything :func:`evaluate` measures; see the module docstring for definitions."""

    threshold: float
    hold_s: float
    release_hold_s: float
    deadline_s: float
    n_episodes: int
    n_events: int
    n_missed: int
    detection_delay_s: DelayStats
    n_false_alarms: int
    nominal_hours: float
    release_delay_s: DelayStats
    score_release_delay_s: DelayStats
    n_unreleased: int
    auc: float
    brier: float
    roc_fpr: np.ndarray = field(repr=False)
    roc_tpr: np.ndarray = field(repr=False)
    roc_thresholds: np.ndarray = field(repr=False)
    n_release_censored: int = 0

    @property
    def n_detected(self) -> int:
        return self.n_events - self.n_missed

    @property
    def false_alarms_per_hour(self) -> float:
        return self.n_false_alarms / self.nominal_hours if self.nominal_hours > 0 else math.nan

    def to_dict(self) -> dict:
        """JSON-ready summary (without the ROC arrays)."""
        return {
            "threshold": self.threshold,
            "hold_s": self.hold_s,
            "release_hold_s": self.release_hold_s,
            "deadline_s": self.deadline_s,
            "n_episodes": self.n_episodes,
            "n_events": self.n_events,
            "n_detected": self.n_detected,
            "n_missed": self.n_missed,
            "detection_delay_s": self.detection_delay_s.to_dict(),
            "n_false_alarms": self.n_false_alarms,
            "nominal_hours": self.nominal_hours,
            "false_alarms_per_hour": self.false_alarms_per_hour,
            "release_delay_s": self.release_delay_s.to_dict(),
            "score_release_delay_s": self.score_release_delay_s.to_dict(),
            "n_unreleased": self.n_unreleased,
            "n_release_censored": self.n_release_censored,
            "auc": self.auc,
            "brier": self.brier,
        }


def events(label: np.ndarray, t_s: np.ndarray, merge_gap_s: float) -> list[tuple[int, int]]:
    """``(onset, end)`` index pairs of entrapment events; ``end`` is exclusive."""
    entrapped = np.asarray(label) == 1
    padded = np.concatenate([[False], entrapped, [False]])
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    runs = list(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))
    merged: list[tuple[int, int]] = []
    for onset, end in runs:
        if merged and t_s[onset] - t_s[merged[-1][1] - 1] <= merge_gap_s + 1e-9 * abs(t_s[onset]):
            merged[-1] = (merged[-1][0], end)
        else:
            merged.append((onset, end))
    return merged


def roc_curve(score: np.ndarray, positive: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Per-sample ROC: ``(fpr, tpr, thresholds, auc)``, alarm meaning ``score >= threshold``.

    The curve starts at (0, 0) (threshold +inf) and ends at (1, 1); AUC is the
    trapezoidal area, which equals the probability that a random positive
    outscores a random negative with ties counted half. NaN AUC if a class is empty.
    """
    score = np.asarray(score, dtype=float)
    positive = np.asarray(positive, dtype=bool)
    order = np.argsort(-score, kind="stable")
    s, y = score[order], positive[order]
    distinct = np.flatnonzero(np.diff(s)) if s.size else np.array([], dtype=int)
    cut = np.concatenate([distinct, [s.size - 1]]) if s.size else np.array([], dtype=int)
    tp = np.cumsum(y)[cut] if s.size else np.array([])
    fp = (cut + 1) - tp
    n_pos, n_neg = int(y.sum()), int(y.size - y.sum())
    tpr = np.concatenate([[0.0], tp / n_pos]) if n_pos else np.full(cut.size + 1, math.nan)
    fpr = np.concatenate([[0.0], fp / n_neg]) if n_neg else np.full(cut.size + 1, math.nan)
    thresholds = np.concatenate([[math.inf], s[cut]])
    auc = float(np.trapezoid(tpr, fpr)) if n_pos and n_neg else math.nan
    return fpr, tpr, thresholds, auc


def alarm_states(
    score: np.ndarray,
    moving: np.ndarray,
    *,
    threshold: float,
    hold_s: float,
    release_hold_s: float,
    interval_s: float,
) -> np.ndarray:
    """Raised state over time (T, ...) of an :class:`EntrapmentAlarm` fed (T, ...) scores."""
    alarm = EntrapmentAlarm(threshold, hold_s, release_hold_s, interval_s)
    return np.stack([alarm.update(s, m) for s, m in zip(score, moving, strict=True)])


def _batched_alarm_states(
    scores: list[np.ndarray], moving: list[np.ndarray], intervals: list[float], **settings: float
) -> list[np.ndarray]:
    """:func:`alarm_states` per episode, episodes of one interval run as one batch.

    The alarm is causal, so padding shorter episodes at the end changes nothing.
    """
    raised: dict[int, np.ndarray] = {}
    groups: dict[float, list[int]] = {}
    for i, dt in enumerate(intervals):
        key = next((k for k in groups if math.isclose(k, dt, rel_tol=INTERVAL_RTOL)), dt)
        groups.setdefault(key, []).append(i)
    for dt, members in groups.items():
        longest = max(scores[i].size for i in members)
        s = np.full((longest, len(members)), -math.inf)
        m = np.ones((longest, len(members)), dtype=bool)
        for j, i in enumerate(members):
            s[: scores[i].size, j] = scores[i]
            m[: scores[i].size, j] = moving[i]
        states = alarm_states(s, m, interval_s=dt, **settings)
        for j, i in enumerate(members):
            raised[i] = states[: scores[i].size, j]
    return [raised[i] for i in range(len(scores))]


@dataclass(frozen=True)
class EvaluationSettings:
    """How :func:`evaluate_traces` judges a score stream; durations in seconds (see the module docstring).

    Attributes:
        threshold: the alarm counts a score strictly above this.
        hold_s, release_hold_s: the alarm's hold before raising and before releasing.
        deadline_s: an event not detected within this of its onset is missed.
        grace_s: samples this close to an event are not nominal time.
        merge_gap_s: entrapped runs separated by at most this are one event.
        min_event_s: shorter events are transients, neither targets nor nominal time.
    """

    threshold: float = required(finite_float)
    hold_s: float = checked(0.5, non_negative_float)
    release_hold_s: float = checked(0.5, non_negative_float)
    deadline_s: float = checked(5.0, positive_float)
    grace_s: float = checked(1.0, non_negative_float)
    merge_gap_s: float = checked(1.0, non_negative_float)
    min_event_s: float = checked(1.0, non_negative_float)

    def __post_init__(self) -> None:
        validate_fields(self)


class _Stream(NamedTuple):
    """One episode's checked arrays, all (N,), and its sample interval (s)."""

    t_s: np.ndarray
    score: np.ndarray
    moving: np.ndarray
    label: np.ndarray
    interval_s: float


def _checked_stream(i: int, t: object, score: object, moving: object, label: object) -> _Stream:
    t_s = finite_array(f"t_s[{i}]", t, ndim=1)
    n = t_s.size
    s = np.asarray(score, dtype=float)
    m = np.asarray(moving)
    if s.shape != (n,) or m.shape != (n,):
        raise ValueError(f"episode {i}: scores {s.shape} and moving {m.shape} must have shape ({n},)")
    if np.isnan(s).any():
        raise ValueError(f"scores[{i}] must not contain NaN")
    if m.dtype != bool:
        raise ValueError(f"moving[{i}] must be a boolean array, got dtype {m.dtype}")
    return _Stream(t_s, s, m, _labels(f"labels[{i}]", label, n), _interval(t_s, str(i)))


@dataclass
class _EventTally:
    """Event counts and delays (s) summed over episodes, in episode order."""

    delays: list[float] = field(default_factory=list)
    release: list[float] = field(default_factory=list)
    score_release: list[float] = field(default_factory=list)
    n_events: int = 0
    n_missed: int = 0
    n_false: int = 0
    n_unreleased: int = 0
    n_censored: int = 0
    nominal_s: float = 0.0

    def add_episode(self, stream: _Stream, raised: np.ndarray, settings: EvaluationSettings) -> None:
        """Judge one episode's events and false alarms against its raised alarm states (N,)."""
        t, y, dt = stream.t_s, stream.label, stream.interval_s
        rising = raised & ~np.concatenate([[False], raised[:-1]])
        nominal = y == 0
        for onset, end in events(y, t, settings.merge_gap_s):
            nominal &= ~((t >= t[onset] - settings.grace_s) & (t < t[end - 1] + dt + settings.grace_s))
            if t[end - 1] + dt - t[onset] < settings.min_event_s - 1e-9:
                continue  # a transient: neither a target nor nominal time
            self._add_event(stream, raised, onset, end, settings)
        self.n_false += int((rising & nominal).sum())
        self.nominal_s += float(nominal.sum()) * dt

    def _add_event(
        self, stream: _Stream, raised: np.ndarray, onset: int, end: int, settings: EvaluationSettings
    ) -> None:
        """Detection and release of the event of samples ``[onset, end)``."""
        t, s = stream.t_s, stream.score
        self.n_events += 1
        up = np.flatnonzero(raised[onset:] & (t[onset:] <= t[onset] + settings.deadline_s + 1e-9))
        if up.size == 0:
            self.n_missed += 1
            return
        detected = onset + int(up[0])
        self.delays.append(float(t[detected] - t[onset]))
        if end >= t.size:
            return  # still entrapped when the episode ends
        start = max(end, detected)
        down = np.flatnonzero(~raised[start:])
        if down.size:
            self.release.append(float(t[start + down[0]] - t[end]))
        elif t[-1] < t[start] + settings.release_hold_s - 1e-9:
            self.n_censored += 1  # the earliest possible release lies beyond the recording
        else:
            self.n_unreleased += 1
        low = np.flatnonzero(s[end:] <= settings.threshold)
        if low.size:
            self.score_release.append(float(t[end + low[0]] - t[end]))


class _ScoreQuality(NamedTuple):
    fpr: np.ndarray
    tpr: np.ndarray
    thresholds: np.ndarray
    auc: float
    brier: float


def _score_quality(streams: Sequence[_Stream], probabilistic: bool | None) -> _ScoreQuality:
    """Per-sample ROC, AUC and Brier score over the labelled samples of every stream."""
    defined = [stream.label >= 0 for stream in streams]
    score_all = np.concatenate([stream.score[d] for stream, d in zip(streams, defined, strict=True)])
    label_all = np.concatenate([stream.label[d] == 1 for stream, d in zip(streams, defined, strict=True)])
    fpr, tpr, thresholds, auc = roc_curve(score_all, label_all)
    in_range = score_all.size > 0 and score_all.min() >= 0.0 and score_all.max() <= 1.0
    if probabilistic and not in_range:
        raise ValueError("probabilistic=True but some scores lie outside [0, 1]")
    probabilistic = in_range if probabilistic is None else probabilistic
    brier = float(np.mean((score_all - label_all) ** 2)) if probabilistic else math.nan
    return _ScoreQuality(fpr, tpr, thresholds, auc, brier)


def evaluate_traces(
    t_s: Sequence[np.ndarray],
    scores: Sequence[np.ndarray],
    moving: Sequence[np.ndarray],
    labels: Sequence[np.ndarray],
    *,
    threshold: float,
    hold_s: float = 0.5,
    release_hold_s: float = 0.5,
    deadline_s: float = 5.0,
    grace_s: float = 1.0,
    merge_gap_s: float = 1.0,
    min_event_s: float = 1.0,
    probabilistic: bool | None = None,
) -> EvaluationReport:
    """The report from per-episode arrays: times, scores, moving flags and labels (each (N_i,)).

    The keyword settings are those of :class:`EvaluationSettings`. ``probabilistic``
    says whether scores are probabilities (for the Brier score); None infers it
    from their range.
    """
    if not len(t_s) == len(scores) == len(moving) == len(labels):
        raise ValueError(
            f"t_s, scores, moving and labels must list the same episodes, got lengths "
            f"{len(t_s)}, {len(scores)}, {len(moving)}, {len(labels)}"
        )
    if not t_s:
        raise ValueError("no episodes to evaluate")
    settings = EvaluationSettings(
        threshold=threshold,
        hold_s=hold_s,
        release_hold_s=release_hold_s,
        deadline_s=deadline_s,
        grace_s=grace_s,
        merge_gap_s=merge_gap_s,
        min_event_s=min_event_s,
    )
    episodes = zip(t_s, scores, moving, labels, strict=True)
    streams = [_checked_stream(i, t, s, m, y) for i, (t, s, m, y) in enumerate(episodes)]
    raised_list = _batched_alarm_states(
        [stream.score for stream in streams],
        [stream.moving for stream in streams],
        [stream.interval_s for stream in streams],
        threshold=settings.threshold,
        hold_s=settings.hold_s,
        release_hold_s=settings.release_hold_s,
    )
    tally = _EventTally()
    for stream, raised in zip(streams, raised_list, strict=True):
        tally.add_episode(stream, raised, settings)
    quality = _score_quality(streams, probabilistic)
    return EvaluationReport(
        threshold=settings.threshold,
        hold_s=settings.hold_s,
        release_hold_s=settings.release_hold_s,
        deadline_s=settings.deadline_s,
        n_episodes=len(t_s),
        n_events=tally.n_events,
        n_missed=tally.n_missed,
        detection_delay_s=DelayStats(tuple(tally.delays)),
        n_false_alarms=tally.n_false,
        nominal_hours=tally.nominal_s / 3600.0,
        release_delay_s=DelayStats(tuple(tally.release)),
        score_release_delay_s=DelayStats(tuple(tally.score_release)),
        n_unreleased=tally.n_unreleased,
        n_release_censored=tally.n_censored,
        auc=quality.auc,
        brier=quality.brier,
        roc_fpr=quality.fpr,
        roc_tpr=quality.tpr,
        roc_thresholds=quality.thresholds,
    )


def run_detector(
    detector: StreamingDetector, episodes: Sequence[Episode]
) -> list[tuple[np.ndarray, np.ndarray]]:
    """``(score, moving)`` per episode, all episodes updated as one batch.

    Shorter episodes are padded with their last sample (outputs discarded).
    The detector is reset before and after.
    """
    if not episodes:
        raise ValueError("no episodes to run")
    interval = float(detector.update_interval_s)
    for episode in episodes:
        if not math.isclose(episode.interval_s, interval, rel_tol=INTERVAL_RTOL):
            raise ValueError(
                f"episode {episode.name!r} is sampled every {episode.interval_s:.6g} s, "
                f"but the detector expects update_interval_s={interval:.6g}"
            )
    lengths = [e.t_s.size for e in episodes]
    longest = max(lengths)

    def stacked(key: str) -> np.ndarray:
        out = np.empty((longest, len(episodes), 3))
        for j, episode in enumerate(episodes):
            values = getattr(episode, key)
            out[: values.shape[0], j] = values
            out[values.shape[0] :, j] = values[-1]
        return out

    va, wa, vm, wm = (stacked(k) for k in ("v_assumed", "w_assumed", "v_measured", "w_measured"))
    score = np.empty((longest, len(episodes)))
    moving = np.empty((longest, len(episodes)), dtype=bool)
    detector.reset()
    try:
        for k in range(longest):
            estimate = detector.update(va[k], wa[k], vm[k], wm[k])
            score[k] = estimate.score
            moving[k] = estimate.moving
    finally:
        detector.reset()
    return [(score[:n, j].copy(), moving[:n, j].copy()) for j, n in enumerate(lengths)]


def evaluate(
    detector: StreamingDetector,
    episodes: Sequence[Episode],
    *,
    threshold: float | None = None,
    hold_s: float = 0.5,
    release_hold_s: float = 0.5,
    deadline_s: float = 5.0,
    grace_s: float = 1.0,
    merge_gap_s: float = 1.0,
    min_event_s: float = 1.0,
) -> EvaluationReport:
    """Run ``detector`` over ``episodes`` and report (threshold defaults to the detector's)."""
    traces = run_detector(detector, episodes)
    return evaluate_traces(
        [e.t_s for e in episodes],
        [score for score, _ in traces],
        [moving for _, moving in traces],
        [e.label for e in episodes],
        threshold=detector.default_threshold if threshold is None else threshold,
        hold_s=hold_s,
        release_hold_s=release_hold_s,
        deadline_s=deadline_s,
        grace_s=grace_s,
        merge_gap_s=merge_gap_s,
        min_event_s=min_event_s,
        probabilistic=getattr(detector, "score_is_probability", None),
    )
