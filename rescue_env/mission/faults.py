"""Faults a researcher injects into a mission: ``MissionConfig.faults``.

A :class:`FaultConfig` is a fixed schedule in simulated episode time (s, the
``t_s`` of the infos). The schedule itself draws nothing: the seed does not
move a window. The one fault with randomness, the noise burst, draws its noise
from a stream of its own derived from the episode's seed, so the same seed
gives the same episode bit for bit, and a fault leaves everything before it
unchanged. The default injects nothing, and an episode without faults is the
same as before faults existed. The faults, and how the mission copes:

* **a wheel motor that fails or weakens**: from ``motor_start_s`` on, the
  ``motor_wheel`` of ``motor_rover`` delivers ``motor_strength`` of its torque
  limit (0: the motor is dead and its wheel rolls freely; 0.3: a worn
  gearbox). Its encoder keeps reading the wheel's true spin, so odometry stays
  honest about what the wheel does, not about what was commanded. The other
  three wheels carry the rover; the tow is the winch's work.
* **a velocity-reference outage** (the tracker loses the rover, visual
  odometry loses its texture): every sample of ``reference_outage_rover``'s
  reference taken inside one of ``reference_outage_s``'s ``[start, end)``
  windows is missing. The sensor handles it as one of its own dropouts: the
  reading is marked invalid (``VelocityMeasurement.valid`` False) and holds the
  last estimate (velocity and pose), never zeros; the next good sample
  differences against the last good one. The rover's detector skips the
  missing samples: its posteriors hold their last values, and the estimate's
  ``q`` and ``speed_mps`` are NaN (undefined) there, so an outage cannot raise
  an SOS, a false one included. A victim whose reference fails while it is
  stuck raises its SOS once the samples come back; its pose reports carry its
  last estimate meanwhile.
* **a noise burst on the velocity reference**: every sample of
  ``reference_noise_burst_rover``'s reference taken inside one of
  ``reference_noise_burst_s``'s windows carries extra Gaussian noise of
  ``reference_noise_burst_std_mps`` per body axis on its linear velocity (a
  tracker base station in the sun, motion blur); a held reading between
  samples repeats its sample's noise. Readings outside the windows are
  unchanged. The detector sees the noise as divergence while the rover moves
  (slipping, not entrapped); the bench counts the false SOS it raises.
* **a tow line that slips**: from ``tow_slip_start_s`` on, a latched claw
  holds the hook with at most ``tow_slip_force_limit_n`` of line tension; a
  pull above it makes the claw slip off (the claw opens with the event
  ``claw_slipped``, the line stays whole), so the line stops pulling in the
  physics the substep it slips. The pair goes back to ``approaching`` and the
  rescuer may latch again; after ``MissionRules.max_claw_slips`` slips in one
  rescue the mission fails with the ``failure_reason`` ``claw_slipped: ...``
  rather than running out the clock.

Radio blackouts are a property of the link: ``ChannelConfig.blackouts_s``
(:mod:`rescue_env.mission.comms`). During one the victim re-sends its SOS
every ``MissionRules.sos_repeat_s`` until it is answered.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from detector.validation import (
    checked,
    non_negative_float,
    one_of,
    optional,
    positive_float,
    tuple_of,
    unit_float,
    validate_fields,
)

#: Wheel names of ``motor_wheel``, in the rover's joint order.
WHEELS = ("fl", "fr", "rl", "rr")

#: A schedule: ``(start_s, end_s)`` windows of simulated time, each ``[start, end)``.
Windows = tuple[tuple[float, float], ...]

_pairs = tuple_of(tuple_of(non_negative_float, length=2))


def _windows(name: str, value: object) -> Windows:
    """``(start_s, end_s)`` pairs with ``0 <= start_s < end_s < inf``."""
    windows = _pairs(name, value)
    for k, (start, end) in enumerate(windows):
        if not (math.isfinite(end) and end > start):
            raise ValueError(
                f"{name}[{k}] must be (start_s, end_s) with a finite end_s > start_s, got {(start, end)!r}"
            )
    return windows


def _agent_name(name: str, value: object) -> str:
    if not isinstance(value, str) or not value.startswith("rover_"):
        raise ValueError(f"{name} must be None or an agent name like 'rover_1', got {value!r}")
    return value


_rover = optional(_agent_name)


def inside(windows: Windows, t_s: float) -> bool:
    """Whether ``t_s`` lies in one of the ``[start, end)`` windows."""
    return any(start <= t_s < end for start, end in windows)


@dataclass(frozen=True)
class FaultConfig:
    """The faults of one mission (see the module docstring); the defaults inject none.

    Attributes:
        motor_rover: the rover whose wheel motor fails (an agent name), or None.
        motor_wheel: which wheel, one of :data:`WHEELS`.
        motor_start_s: simulated time from which it fails.
        motor_strength: the fraction of its torque limit it still delivers, in [0, 1].
        reference_outage_rover: the rover whose velocity reference (tracker or
            visual odometry) fails, or None.
        reference_outage_s: ``(start_s, end_s)`` windows in which its samples are missing.
        reference_noise_burst_rover: the rover whose velocity reference gets noise bursts, or None.
        reference_noise_burst_s: ``(start_s, end_s)`` windows of the bursts.
        reference_noise_burst_std_mps: the bursts' extra noise std per body axis
            of the linear velocity (> 0 when there are bursts).
        tow_slip_start_s: simulated time from which every latched claw slips off
            above ``tow_slip_force_limit_n``; None: claws never slip.
        tow_slip_force_limit_n: the line tension a slipping claw still holds.
    """

    motor_rover: str | None = checked(None, _rover)
    motor_wheel: str = checked("rl", one_of(*WHEELS))
    motor_start_s: float = checked(0.0, non_negative_float)
    motor_strength: float = checked(0.0, unit_float)
    reference_outage_rover: str | None = checked(None, _rover)
    reference_outage_s: Windows = checked((), _windows)
    reference_noise_burst_rover: str | None = checked(None, _rover)
    reference_noise_burst_s: Windows = checked((), _windows)
    reference_noise_burst_std_mps: float = checked(0.0, non_negative_float)
    tow_slip_start_s: float | None = checked(None, optional(non_negative_float))
    tow_slip_force_limit_n: float = checked(20.0, positive_float)

    def __post_init__(self) -> None:
        validate_fields(self)
        # A schedule without its rover (or a burst without noise) would silently inject nothing.
        for rover, windows in (
            ("reference_outage_rover", "reference_outage_s"),
            ("reference_noise_burst_rover", "reference_noise_burst_s"),
        ):
            if getattr(self, windows) and getattr(self, rover) is None:
                raise ValueError(
                    f"FaultConfig.{rover} must name the rover when {windows} is given, "
                    f"got None with {windows}={getattr(self, windows)!r}"
                )
        if self.reference_noise_burst_s and self.reference_noise_burst_std_mps <= 0.0:
            raise ValueError(
                "FaultConfig.reference_noise_burst_std_mps must be > 0 when reference_noise_burst_s is "
                f"given, got {self.reference_noise_burst_std_mps!r}"
            )

    @property
    def rovers(self) -> dict[str, str]:
        """Each configured rover field's agent name (fields left None are left out)."""
        names = ("motor_rover", "reference_outage_rover", "reference_noise_burst_rover")
        return {name: getattr(self, name) for name in names if getattr(self, name) is not None}

    def wheel_strengths(self, agent: str, t_s: float) -> tuple[float, float, float, float] | None:
        """The four wheels' torque fractions of ``agent`` at ``t_s``, or None when it has no fault then."""
        if agent != self.motor_rover or t_s < self.motor_start_s:
            return None
        strengths = [1.0] * len(WHEELS)
        strengths[WHEELS.index(self.motor_wheel)] = self.motor_strength
        return (strengths[0], strengths[1], strengths[2], strengths[3])

    def reference_outages(self, agents: Sequence[str]) -> tuple[Windows, ...]:
        """Per agent (in ``agents`` order), the windows in which its reference samples are missing."""
        return tuple(self.reference_outage_s if a == self.reference_outage_rover else () for a in agents)

    def noise_bursts(self, agents: Sequence[str]) -> tuple[Windows, ...]:
        """Per agent (in ``agents`` order), the windows of its reference's noise bursts."""
        return tuple(
            self.reference_noise_burst_s if a == self.reference_noise_burst_rover else () for a in agents
        )

    def tow_grip_limit_n(self, t_s: float) -> float | None:
        """The tension (N) above which a latched claw slips off at ``t_s``, or None when it holds anything."""
        if self.tow_slip_start_s is None or t_s < self.tow_slip_start_s:
            return None
        return self.tow_slip_force_limit_n
