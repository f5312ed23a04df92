"""Faults a researcher injects into a mission: ``MissionConfig.faults``.

A :class:`FaultConfig` is a fixed schedule (no randomness: the episode's seed
does not change it), applied by the environment at each control step:

* **a wheel motor that fails or weakens**: from ``motor_start_s`` on, the
  ``motor_wheel`` of ``motor_rover`` delivers ``motor_strength`` of its torque
  limit (0: the motor is dead and its wheel rolls freely; 0.3: a worn
  gearbox). Its encoder keeps reading the wheel's true spin, so odometry stays
  honest about what the wheel does, not about what was commanded.

Radio blackouts are a property of the link: ``ChannelConfig.blackouts_s``
(:mod:`rescue_env.mission.comms`).
"""

from __future__ import annotations

from dataclasses import dataclass

from detector.validation import checked, non_negative_float, one_of, optional, unit_float, validate_fields

#: Wheel names of ``motor_wheel``, in the rover's joint order.
WHEELS = ("fl", "fr", "rl", "rr")


@dataclass(frozen=True)
class FaultConfig:
    """The faults of one mission (see the module docstring); the defaults inject none.

    Attributes:
        motor_rover: the rover whose wheel motor fails (an agent name), or None.
        motor_wheel: which wheel, one of :data:`WHEELS`.
        motor_start_s: simulated time from which it fails.
        motor_strength: the fraction of its torque limit it still delivers, in [0, 1].
    """

    motor_rover: str | None = checked(None, optional(lambda name, v: _agent_name(name, v)))
    motor_wheel: str = checked("rl", one_of(*WHEELS))
    motor_start_s: float = checked(0.0, non_negative_float)
    motor_strength: float = checked(0.0, unit_float)

    def __post_init__(self) -> None:
        validate_fields(self)

    def wheel_strengths(self, agent: str, t_s: float) -> tuple[float, float, float, float] | None:
        """The four wheels' torque fractions of ``agent`` at ``t_s``, or None when it has no fault then."""
        if agent != self.motor_rover or t_s < self.motor_start_s:
            return None
        strengths = [1.0] * len(WHEELS)
        strengths[WHEELS.index(self.motor_wheel)] = self.motor_strength
        return (strengths[0], strengths[1], strengths[2], strengths[3])


def _agent_name(name: str, value: object) -> str:
    if not isinstance(value, str) or not value.startswith("rover_"):
        raise ValueError(f"{name} must be None or an agent name like 'rover_1', got {value!r}")
    return value
