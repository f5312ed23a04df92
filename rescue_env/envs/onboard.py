"""Each rover's onboard entrapment detector and alarm, batched over the rovers and run over sensor windows."""

from __future__ import annotations

import dataclasses

import numpy as np

from detector.alarm import AlarmTrace, EntrapmentAlarm
from detector.baselines import AuthorsClampedDetector
from detector.naive_bayes import NaiveBayesEntrapmentDetector, StatusEstimate
from rescue_env.mission.config import MissionConfig
from rescue_env.sim.sensors import EncoderReading, VelocityMeasurement

#: The probability floor of the ``paper`` recursion: the authors' clamp. The literal recursion
#: multiplies the odds by a tiny likelihood ratio at every step of normal driving, reaches exactly
#: 0 in double precision within a few hundred steps and can then never flag an entrapment.
PAPER_PROBABILITY_FLOOR = 1e-4


def make_detector(cfg: MissionConfig):
    """The onboard detector named by ``cfg.detector``, batched over the rovers.

    ``hmm``: the Naive Bayes detector with a sticky two-state transition;
    ``paper``: the paper's recursion with the authors' clamp;
    ``authors``: the authors' ROS node (smoothed velocities, re-tuned model, clamped recursion).
    """
    interval = 1.0 / cfg.sensor_rate
    if cfg.detector == "hmm":
        return NaiveBayesEntrapmentDetector(
            model=cfg.detector_model, recursion="hmm", update_interval_s=interval
        )
    if cfg.detector == "paper":
        return NaiveBayesEntrapmentDetector(
            model=cfg.detector_model,
            recursion="paper",
            probability_floor=PAPER_PROBABILITY_FLOOR,
            update_interval_s=interval,
        )
    return AuthorsClampedDetector(update_interval_s=interval)


def make_alarm(cfg: MissionConfig) -> EntrapmentAlarm:
    """The alarm that raises a rover's SOS."""
    return EntrapmentAlarm(
        threshold=cfg.alarm_threshold,
        hold_s=cfg.alarm_hold_s,
        release_hold_s=cfg.alarm_release_hold_s,
        update_interval_s=1.0 / cfg.sensor_rate,
    )


class Onboard:
    """The detector and alarm of every rover, run over one control step's sensor ticks.

    Args:
        detector: batched detector (``update`` per tick, or ``update_window`` over a window).
        alarm: batched alarm (``update_window`` over a window of estimates).
    """

    def __init__(self, detector, alarm) -> None:
        self.detector = detector
        self.alarm = alarm

    @classmethod
    def for_config(cls, cfg: MissionConfig) -> Onboard:
        return cls(make_detector(cfg), make_alarm(cfg))

    def update(self, enc: EncoderReading, ref: VelocityMeasurement) -> tuple[StatusEstimate, AlarmTrace]:
        """The estimates (T, N) over one window of ticks and the alarm's trace.

        Ticks at which a rover's reference has no sample (``ref.valid`` False: a
        dropout or an injected outage) are skipped by its detector, which holds
        its estimate through them, so a reference that fails cannot raise an SOS.
        Detectors without a window method (e.g. the authors' node baseline) are
        stepped tick by tick.
        """
        detector, alarm = self.detector, self.alarm
        twists = (enc.v_body_mps, enc.w_body_radps, ref.v_body_mps, ref.w_body_radps)
        valid = ref.valid
        present = None if valid.all() else valid
        if hasattr(detector, "update_window"):
            window = detector.update_window(*twists, valid=present)
            return window, alarm.update_window(window)
        estimates = [
            detector.update(*(x[k] for x in twists), valid=None if present is None else present[k])
            for k in range(twists[0].shape[0])
        ]
        window = StatusEstimate(
            **{
                f.name: np.stack([getattr(e, f.name) for e in estimates])
                for f in dataclasses.fields(StatusEstimate)
            }
        )
        return window, alarm.update_window(window)
