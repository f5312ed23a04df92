"""Carrying out ``MissionConfig.faults`` on the simulated rovers (see :mod:`rescue_env.mission.faults`)."""

from __future__ import annotations

from collections.abc import Sequence

from rescue_env.mission.faults import WHEELS, FaultConfig
from rescue_env.sim.rover import Rover

HEALTHY = (1.0,) * len(WHEELS)


def apply_motor_faults(
    faults: FaultConfig, agents: Sequence[str], rovers: Sequence[Rover], t_s: float
) -> None:
    """Set the faulty rover's wheel strengths for the control step starting at ``t_s``.

    Stateless (a function of the schedule and the time), so a restored snapshot needs nothing more;
    nothing is touched when no motor fault is configured.
    """
    if faults.motor_rover is None:
        return
    strengths = faults.wheel_strengths(faults.motor_rover, t_s)
    rovers[list(agents).index(faults.motor_rover)].set_wheel_strengths(strengths or HEALTHY)
