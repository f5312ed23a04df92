"""What crosses between the environment and the mission at every control step.

The environment fills a :class:`MissionInputs` from its sensors, detector and
tow lines; :meth:`rescue_env.mission.mission.Mission.step` answers with a
:class:`MissionStep`. Arrays run over rovers in agent order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from rescue_env.mission.phases import Event

__all__ = ["MissionInputs", "MissionStep", "TowStatus"]


@dataclass(frozen=True)
class TowStatus:
    """One rescuer's tow line this step.

    Attributes:
        latched: the claw holds the victim's tow point.
        tension_n: line tension (N).
        events: the line's events this step (``latched``, ``latch_missed``,
            ``released``, ``line_broken``, ``claw_slipped``; values of :class:`Event`).
        exhausted: the last line broke; no spare is left.
        tension_fraction: ``tension_n`` over the winch's force limit.
        claw_distance_m, misalignment_rad: the claw's capture geometry to the victim's hook
            after the step (3-D distance, see :mod:`rescue_env.sim.capture`).
        line_length_m: line paid out (m); it grows while the winch's drum slips.
    """

    latched: bool
    tension_n: float
    events: tuple[str, ...]
    exhausted: bool
    tension_fraction: float = 0.0
    claw_distance_m: float = math.inf
    misalignment_rad: float = math.pi
    line_length_m: float = 0.0


@dataclass
class MissionInputs:
    """What the mission reads each control step (arrays over rovers, in agent order).

    Attributes:
        t_s: simulated time at the end of the step.
        alarm: the onboard alarm's state at the last sensor tick.
        alarm_rose: the alarm rose during this step (the SOS trigger).
        entrapped_truth: the formal criterion (ground truth) held at the last tick.
        moving_freely: at every sensor tick of this step the rover moved under
            its own wheels (see :func:`rescue_env.mission.rules.moving_freely`).
        true_pose: (N, 3) true x, y, yaw; used for rewards, range and the tow geometry.
        est_pose: (N, 3) each rover's own estimate (reference sensor); what it reports.
        flipped: the rover is flipped.
        collided: the rover's chassis touched another body than the ground.
        tow: per rescuer name, the status of its line this step.
    """

    t_s: float
    alarm: np.ndarray
    alarm_rose: np.ndarray
    entrapped_truth: np.ndarray
    moving_freely: np.ndarray
    true_pose: np.ndarray
    est_pose: np.ndarray
    flipped: np.ndarray
    collided: np.ndarray
    tow: dict[str, TowStatus] = field(default_factory=dict)


@dataclass
class MissionStep:
    """What the mission decided this step.

    Attributes:
        rewards: per agent, this step's reward.
        events: per agent, this step's events in the order they happened.
        terminated: the mission is over (``done`` or ``failed``).
        failure_reason: why it failed (``"<cause>: <details>"``), else ``None``.
        auto_release: rescuers whose line the mission opens (release grace expired).
        assignments: new (rescuer, victim, victim tow side) assignments made this step.
        hook_switches: (rescuer, victim, new victim tow side) of rescues whose next docking goes
            to the victim's other hook (the rescuer's line stays as it is, open).
    """

    rewards: dict[str, float]
    events: dict[str, list[Event]]
    terminated: bool
    failure_reason: str | None
    auto_release: list[str]
    assignments: list[tuple[str, str, str]]
    hook_switches: list[tuple[str, str, str]] = field(default_factory=list)
