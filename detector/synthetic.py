"""Synthetic rover traces with a stated noise model: a stand-in for recorded logs.

A trace is a sequence of segments, each holding a wheel (odometry) speed and a
body speed target; the default :func:`paper_like_trace` mimics the paper's
experiment at 100 Hz: about 600 steps of flat driving at 0.25 m/s, then
strictly high-centered, then freed and driving again.

Noise model (all draws from the ``numpy.random.Generator`` passed in):

- Speeds follow their segment targets through first-order lags (wheels
  ``wheel_time_constant_s``, body ``body_time_constant_s``), so transitions
  are smooth as on a real drive train.
- Wheel speed ripple: Ornstein-Uhlenbeck (OU) noise, std
  ``wheel_ripple_std_mps``, time constant ``ripple_time_constant_s``.
- Body speed = lagged body target x (1 - slip), slip = ``slip_mean`` + OU noise
  of std ``slip_std`` (clipped to [0, 1]).
- Body vibration while moving (lateral/vertical velocity, roll/pitch rates):
  OU noise scaled by the body speed over the nominal speed. When
  high-centered the body only jitters (white, ``stuck_jitter_std_mps``).
- Gentle steering: path curvature ``curvature_amplitude_1pm`` x sin(2 pi t /
  ``curvature_period_s`` + random phase); the yaw rate is speed x curvature
  for both odometry (wheel speed) and truth (body speed).
- Odometry (assumed twist) = [wheel speed, 0, 0] and [0, 0, wheel speed x
  curvature], the kinematic model's no-slip assumption, plus white encoder
  noise per axis.
- Measurement = true twist + white tracker noise per axis. The default
  ``tracker_velocity_std_mps`` = 0.0068 makes the measured speed of a still
  rover half-normal with variance 3 x 0.0068^2 = 1.39e-4, the paper's fitted
  "stopped" variance (1.37e-4).

While high-centered the unloaded wheels spin up to ``stuck_wheel_speed_mps``
(0.42 m/s by default): the paper's fitted "diverged" Q has mean 0.426, i.e. on
the AutoKrawler the odometry ran well above the nominal 0.25 m/s when stuck.

The ground truth ``entrapped_truth`` is the formal criterion
(:func:`detector.criteria.entrapment_truth`) on the odometry and true twists.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from detector.criteria import ENTRAPPED, CriterionThresholds, entrapment_truth
from detector.validation import (
    checked,
    non_negative_float,
    positive_float,
    positive_int,
    required,
    unit_float,
    validate_fields,
)

#: Keys of a trace mapping (the project's log schema); arrays are (N, 3) body-frame
#: velocities except ``t`` (s) and ``entrapped_truth`` (bool), both (N,).
TRACE_KEYS = (
    "t",
    "v_assumed",
    "w_assumed",
    "v_measured",
    "w_measured",
    "v_true",
    "w_true",
    "entrapped_truth",
)


@dataclass(frozen=True)
class TraceNoise:
    """Parameters of the noise model in the module docstring (SI units)."""

    tracker_velocity_std_mps: float = checked(0.0068, non_negative_float)
    tracker_angular_std_radps: float = checked(0.01, non_negative_float)
    encoder_velocity_std_mps: float = checked(0.003, non_negative_float)
    encoder_angular_std_radps: float = checked(0.005, non_negative_float)
    wheel_ripple_std_mps: float = checked(0.01, non_negative_float)
    ripple_time_constant_s: float = checked(0.3, positive_float)
    slip_mean: float = checked(0.03, unit_float)
    slip_std: float = checked(0.02, non_negative_float)
    slip_time_constant_s: float = checked(0.5, positive_float)
    vibration_std_mps: float = checked(0.01, non_negative_float)
    vibration_angular_std_radps: float = checked(0.05, non_negative_float)
    vibration_time_constant_s: float = checked(0.1, positive_float)
    stuck_jitter_std_mps: float = checked(0.002, non_negative_float)
    wheel_time_constant_s: float = checked(0.1, positive_float)
    body_time_constant_s: float = checked(0.15, positive_float)
    curvature_amplitude_1pm: float = checked(0.3, non_negative_float)
    curvature_period_s: float = checked(20.0, positive_float)

    def __post_init__(self) -> None:
        validate_fields(self)


#: Rough terrain: more wheel ripple, slip and body vibration (the sensors are unchanged).
ROCKY_NOISE = TraceNoise(
    wheel_ripple_std_mps=0.03,
    slip_mean=0.08,
    slip_std=0.06,
    vibration_std_mps=0.04,
    vibration_angular_std_radps=0.15,
)


@dataclass(frozen=True)
class Segment:
    """A stretch of ``steps`` samples with constant speed targets (m/s)."""

    steps: int = required(positive_int)
    wheel_speed_mps: float = required(non_negative_float)
    body_speed_mps: float = required(non_negative_float)

    def __post_init__(self) -> None:
        validate_fields(self)


def _ou(rng: np.random.Generator, shape: tuple[int, ...], std: float, tau_s: float, dt: float) -> np.ndarray:
    """Stationary OU noise along axis 0: white noise through a truncated exponential kernel."""
    n = shape[0]
    lags = max(1, math.ceil(6.0 * tau_s / dt))
    kernel = np.exp(-np.arange(lags) * dt / tau_s)
    kernel *= std / math.sqrt(float(np.sum(kernel**2)))
    white = rng.standard_normal((n + lags - 1, *shape[1:]))
    flat = white.reshape(n + lags - 1, -1)
    out = np.stack([np.convolve(flat[:, j], kernel, mode="valid") for j in range(flat.shape[1])], axis=1)
    return out.reshape(shape)


def _lagged(targets: np.ndarray, starts: np.ndarray, initial: float, tau_s: float, dt: float) -> np.ndarray:
    """First-order lag of a piecewise-constant target, in closed form per segment."""
    out = np.empty_like(targets)
    value = initial
    bounds = [*starts.tolist(), targets.size]
    decay = math.exp(-dt / tau_s)
    for begin, end in zip(bounds[:-1], bounds[1:], strict=True):
        target = targets[begin]
        steps = np.arange(1, end - begin + 1)
        out[begin:end] = target + (value - target) * decay**steps
        value = float(out[end - 1])
    return out


def synthetic_trace(
    rng: np.random.Generator,
    segments: Sequence[Segment],
    *,
    rate_hz: float = 100.0,
    noise: TraceNoise | None = None,
    thresholds: CriterionThresholds | None = None,
) -> dict[str, np.ndarray]:
    """A trace following ``segments`` under the module's noise model.

    The rover starts at rest at the first segment's speeds. Returns a mapping
    with :data:`TRACE_KEYS`.
    """
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    if not segments:
        raise ValueError("segments must not be empty")
    noise = TraceNoise() if noise is None else noise
    dt = 1.0 / positive_float("rate_hz", rate_hz)
    steps = np.array([s.steps for s in segments])
    starts = np.concatenate([[0], np.cumsum(steps)[:-1]])
    n = int(steps.sum())
    wheel_target = np.repeat([s.wheel_speed_mps for s in segments], steps)
    body_target = np.repeat([s.body_speed_mps for s in segments], steps)
    nominal = max(float(wheel_target.max()), 1e-9)

    wheel = _lagged(wheel_target, starts, float(wheel_target[0]), noise.wheel_time_constant_s, dt)
    wheel = wheel + _ou(rng, (n,), noise.wheel_ripple_std_mps, noise.ripple_time_constant_s, dt)
    body_lagged = _lagged(body_target, starts, float(body_target[0]), noise.body_time_constant_s, dt)
    slip = np.clip(noise.slip_mean + _ou(rng, (n,), noise.slip_std, noise.slip_time_constant_s, dt), 0.0, 1.0)
    body = body_lagged * (1.0 - slip)
    t = np.arange(n) * dt
    phase = rng.uniform(0.0, 2.0 * math.pi)
    curvature = noise.curvature_amplitude_1pm * np.sin(2.0 * math.pi * t / noise.curvature_period_s + phase)

    motion = (body_lagged / nominal)[:, None]  # vibration grows with speed
    v_true = np.zeros((n, 3))
    w_true = np.zeros((n, 3))
    v_true[:, 0] = body
    v_true[:, 1:] = motion * _ou(rng, (n, 2), noise.vibration_std_mps, noise.vibration_time_constant_s, dt)
    w_true[:, :2] = motion * _ou(
        rng, (n, 2), noise.vibration_angular_std_radps, noise.vibration_time_constant_s, dt
    )
    w_true[:, 2] = body * curvature
    v_true += (1.0 - motion) * rng.normal(0.0, noise.stuck_jitter_std_mps, (n, 3))

    v_assumed = np.zeros((n, 3))
    w_assumed = np.zeros((n, 3))
    v_assumed[:, 0] = wheel
    w_assumed[:, 2] = wheel * curvature
    v_assumed += rng.normal(0.0, noise.encoder_velocity_std_mps, (n, 3))
    w_assumed += rng.normal(0.0, noise.encoder_angular_std_radps, (n, 3))

    v_measured = v_true + rng.normal(0.0, noise.tracker_velocity_std_mps, (n, 3))
    w_measured = w_true + rng.normal(0.0, noise.tracker_angular_std_radps, (n, 3))
    truth = entrapment_truth(v_assumed, w_assumed, v_true, w_true, thresholds) == ENTRAPPED
    return {
        "t": t,
        "v_assumed": v_assumed,
        "w_assumed": w_assumed,
        "v_measured": v_measured,
        "w_measured": w_measured,
        "v_true": v_true,
        "w_true": w_true,
        "entrapped_truth": truth,
    }


def paper_like_trace(
    rng: np.random.Generator,
    *,
    rate_hz: float = 100.0,
    drive_steps: int = 600,
    stuck_steps: int = 500,
    free_steps: int = 400,
    speed_mps: float = 0.25,
    stuck_wheel_speed_mps: float = 0.42,
    noise: TraceNoise | None = None,
) -> dict[str, np.ndarray]:
    """The paper's experiment: drive, then strictly high-centered, then freed and driving.

    Step counts are at ``rate_hz``; the defaults are 6 s, 5 s and 4 s at 100 Hz.
    """
    segments = [
        Segment(drive_steps, speed_mps, speed_mps),
        Segment(stuck_steps, stuck_wheel_speed_mps, 0.0),
        Segment(free_steps, speed_mps, speed_mps),
    ]
    return synthetic_trace(rng, segments, rate_hz=rate_hz, noise=noise)


def driving_trace(
    rng: np.random.Generator,
    steps: int,
    *,
    rate_hz: float = 100.0,
    speed_mps: float = 0.25,
    noise: TraceNoise | None = None,
) -> dict[str, np.ndarray]:
    """Normal driving only, starting at speed."""
    return synthetic_trace(rng, [Segment(steps, speed_mps, speed_mps)], rate_hz=rate_hz, noise=noise)
