"""What the sensors report: one named tuple per kind of reading, and the velocity reference's interface.

Arrays have a leading rover axis of length ``N`` (and, from ``measure_window``,
a time axis ``T`` before it). Body-frame velocities are of the chassis centre,
in m/s and rad/s, with x forward, y left, z up (REP-103).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np

# A sensor's noise source: one generator (a child is spawned per rover) or one generator per rover.
RoverRngs = np.random.Generator | Sequence[np.random.Generator]


class EncoderReading(NamedTuple):
    """What the wheel encoders report for all rovers at one sample.

    ``v_body_mps`` / ``w_body_radps`` are the velocities the wheels *assume*
    (the paper's ``x_a = J(q) q_dot``), in the body frame.
    """

    ticks: np.ndarray  # (N, 4) int64, counts since reset
    wheel_speed_radps: np.ndarray  # (N, 4) differenced over the last sample period
    steer_angle_rad: np.ndarray  # (N, 2) measured steering angles
    v_body_mps: np.ndarray  # (N, 3) assumed linear velocity
    w_body_radps: np.ndarray  # (N, 3) assumed angular velocity
    fresh: bool  # a new sample was taken at this call


class VelocityMeasurement(NamedTuple):
    """What a velocity reference reports for all rovers (the paper's ``x_m``)."""

    v_body_mps: np.ndarray  # (N, 3) measured linear velocity, body frame
    w_body_radps: np.ndarray  # (N, 3) measured angular velocity, body frame
    pose_xyyaw: np.ndarray  # (N, 3) estimated x (m), y (m), yaw (rad) in the world frame
    valid: np.ndarray  # (N,) bool: the estimate is current (initialised, not in a dropout/failure)
    fresh: np.ndarray  # (N,) bool: a new estimate was produced at this call


class TruthReading(NamedTuple):
    """The simulator's true state of all rovers."""

    v_body_mps: np.ndarray  # (N, 3) true linear velocity, body frame
    w_body_radps: np.ndarray  # (N, 3) true angular velocity, body frame
    pose_xyyaw: np.ndarray  # (N, 3) true x (m), y (m), yaw (rad)
    position_m: np.ndarray  # (N, 3) world position of the body origin


@runtime_checkable
class MeasuredVelocitySensor(Protocol):
    """The interface the environment uses for a rover's velocity reference."""

    @property
    def n_rovers(self) -> int: ...

    @property
    def rate_hz(self) -> float: ...

    def reset(
        self,
        t_s: float = 0.0,
        position: np.ndarray | None = None,
        quaternion: np.ndarray | None = None,
        rng: RoverRngs | None = None,
    ) -> None: ...

    def measure(self, t_s: float, position: np.ndarray, quaternion: np.ndarray) -> VelocityMeasurement: ...

    def measure_window(
        self, t_s: np.ndarray, position: np.ndarray, quaternion: np.ndarray
    ) -> VelocityMeasurement: ...
