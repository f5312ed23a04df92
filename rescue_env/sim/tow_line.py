"""The rescuer's claw and winch, and the tow line between two rovers.

The rescue hardware follows the authors' tow controller: a claw (states
``open``, ``closing``, ``closed``) at the end of a winch line (states
``extending``, ``holding``, ``retracting``) mounted at the rescuer's rear tow
point. The victim is hooked at its front or rear tow point.

The line is a physical tether, not a kinematic link: every physics substep a
unilateral spring-damper along the segment between the two tow points gives a
tension ``T = k (d - L) + c d_dot`` (``d`` the distance between the tow points,
``L`` the line length, ``d_dot`` the separation rate), zero while the line is
slack (``d <= L``) and never negative (a rope cannot push). The tension is
applied as equal and opposite external forces at the two tow points; PyBullet
clears external forces after each ``stepSimulation``, so the ``TowRig``
re-applies them before every substep.

Bounds that keep the line physical:

* the winch holds at most ``winch_force_limit_n``: above it the drum slips and
  pays line out, so the tension stays at the limit (unless the line is already
  at ``max_length_m``, where nothing can pay out and the spring takes it);
* retracting shortens the line at ``retract_rate_mps`` at most;
* a tension above ``breaking_force_n`` breaks the line. The rescuer carries
  ``spare_lines`` replacements: after a break the claw is open again and a new
  latch is possible until the spares run out (:attr:`TowLine.exhausted`);
* a claw whose grip is limited (:attr:`TowLine.grip_limit_n`, set by an
  injected fault) slips off the hook at a tension above that limit: the claw
  opens (event ``claw_slipped``) and the line, whole, stops pulling. Of the
  two limits the lower gives first.

The tow command (third action component, in [-1, 1]) is read in three bands,
see :func:`tow_band`: below -1/3 release (open the claw, drop the line),
between -1/3 and +1/3 hold, above +1/3 latch (when not latched and the tow
points are within the capture distance and angle) or retract the winch (when
latched).

:class:`TowLine` is pure arithmetic (testable without PyBullet);
:class:`rescue_env.sim.tow_rig.TowRig` binds one line to two rovers and
applies its forces.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

from detector.validation import (
    checked,
    non_negative_float,
    non_negative_int,
    one_of,
    positive_float,
    validate_fields,
)
from rescue_env.sim.capture import CAPTURE_ANGLE_RAD, CAPTURE_DISTANCE_M, capture_geometry, within_capture

__all__ = [
    "LATCH_ABOVE",
    "RELEASE_BELOW",
    "ClawState",
    "TowCommand",
    "TowConfig",
    "TowLine",
    "WinchState",
    "capture_geometry",
    "tow_band",
]

#: Command bands of the tow action component; values exactly on a boundary hold.
RELEASE_BELOW = -1.0 / 3.0
LATCH_ABOVE = 1.0 / 3.0


class TowCommand(Enum):
    """What the tow action component asks for this control step."""

    RELEASE = "release"
    HOLD = "hold"
    LATCH_OR_RETRACT = "latch_or_retract"


class ClawState(Enum):
    OPEN = "open"
    CLOSING = "closing"
    CLOSED = "closed"


class WinchState(Enum):
    EXTENDING = "extending"
    HOLDING = "holding"
    RETRACTING = "retracting"


def tow_band(value: float) -> TowCommand:
    """Map the tow action component (already clipped to [-1, 1]) to its command band."""
    if not math.isfinite(value):
        raise ValueError(f"tow command must be finite, got {value!r}")
    if value < RELEASE_BELOW:
        return TowCommand.RELEASE
    if value > LATCH_ABOVE:
        return TowCommand.LATCH_OR_RETRACT
    return TowCommand.HOLD


def _capture_angle(name: str, value: object) -> float:
    """An angle in (0, pi] rad."""
    angle = positive_float(name, value)
    if angle > math.pi:
        raise ValueError(f"{name} must be in (0, pi], got {value!r}")
    return angle


@dataclass(frozen=True)
class TowConfig:
    """Claw, winch and line parameters (SI units in the names).

    Defaults suit two ~5 kg rovers (``RoverConfig``'s default): the winch
    limit is above what the rescuer's tyres can pull (about 0.9 x its 50 N
    weight) and a few times what a hazard needs to be escaped, the line breaks
    well above it, and the spring-damper is stiff enough to pull yet stable at
    the 200 Hz physics rate (``sqrt(k / m_eff) * dt`` is about 0.1, far below 2).
    """

    capture_distance_m: float = checked(CAPTURE_DISTANCE_M, positive_float)
    """Reach of the claw: the 3-D distance between the tow points (:mod:`rescue_env.sim.capture`)."""
    capture_angle_rad: float = checked(CAPTURE_ANGLE_RAD, _capture_angle)
    claw_close_time_s: float = checked(0.5, positive_float)
    stiffness_n_per_m: float = checked(800.0, positive_float)
    damping_n_s_per_m: float = checked(40.0, non_negative_float)
    winch_force_limit_n: float = checked(60.0, positive_float)
    breaking_force_n: float = checked(150.0, positive_float)
    max_length_m: float = checked(3.0, positive_float)
    min_length_m: float = checked(0.05, positive_float)
    retract_rate_mps: float = checked(0.1, positive_float)
    spare_lines: int = checked(1, non_negative_int)
    rescuer_side: str = checked("rear", one_of("front", "rear"))
    #: Victim tow point: "rear", "front", or "auto" (``rescue_env.mission.mission.Mission``: the front
    #: when the rescuer answers from more than ``MissionRules.front_hook_min_ahead_m`` ahead of the
    #: victim). The rear is the default because it is the way the victim drove in, ground it has just
    #: crossed, on every hazard: a sand trap's front hook faces its back bank, taller than a wheel
    #: with a loose-sand outer face no rover climbs, so a rescuer that answers late, from past the
    #: victim, can neither reach that hook nor pull the victim out through it; from there it drives
    #: round the trap to the rear. "auto" only saves that drive on hazards the victim can be pulled
    #: over (a ridge).
    victim_side: str = checked("rear", one_of("front", "rear", "auto"))

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.min_length_m >= self.max_length_m:
            raise ValueError(
                f"TowConfig.min_length_m ({self.min_length_m!r}) must be below "
                f"max_length_m ({self.max_length_m!r})"
            )


class TowLine:
    """State of one claw, winch and line; pure arithmetic, no PyBullet.

    Call :meth:`command` once per control step with the band of the tow action
    and the current capture geometry, and :meth:`tension` once per physics
    substep with the distance and separation rate of the tow points. Events
    (``latched``, ``released``, ``line_broken``, ``latch_missed``,
    ``claw_slipped``) accumulate until :meth:`drain_events`.

    Attributes:
        grip_limit_n: the tension (N) above which the latched claw slips off
            the hook, or None (the claw holds whatever the line carries). Not
            touched by :meth:`reset`: it belongs to the hardware's condition,
            which whoever injects the fault sets.
    """

    def __init__(self, config: TowConfig) -> None:
        self.config = config
        self.grip_limit_n: float | None = None
        self.reset()

    def reset(self) -> None:
        """Open claw, no line out, all spares back."""
        self.claw = ClawState.OPEN
        self.winch = WinchState.HOLDING
        self.length_m = 0.0
        self.tension_n = 0.0
        self.peak_tension_n = 0.0
        self.lines_left = self.config.spare_lines + 1
        self._closing_s = 0.0
        self._retract = False
        self._events: list[str] = []

    @property
    def latched(self) -> bool:
        return self.claw is ClawState.CLOSED

    @property
    def exhausted(self) -> bool:
        """True when the last line broke: no further tow is possible."""
        return self.lines_left <= 0

    def in_capture(self, distance_m: float, misalignment_rad: float) -> bool:
        """The capture rule of :func:`rescue_env.sim.capture.within_capture` with this claw's limits."""
        cfg = self.config
        return within_capture(distance_m, misalignment_rad, cfg.capture_distance_m, cfg.capture_angle_rad)

    def drain_events(self) -> list[str]:
        events, self._events = self._events, []
        return events

    def command(self, band: TowCommand, distance_m: float, misalignment_rad: float, dt_s: float) -> None:
        """Apply one control step's tow command; ``dt_s`` is the control period."""
        if self.exhausted:
            return
        capture = self.in_capture(distance_m, misalignment_rad)
        if band is TowCommand.RELEASE:
            if self.claw is not ClawState.OPEN:
                if self.claw is ClawState.CLOSED:
                    self._events.append("released")
                self._open()
            return
        if self.claw is ClawState.OPEN:
            if band is TowCommand.LATCH_OR_RETRACT and capture:
                self.claw = ClawState.CLOSING
                self._closing_s = 0.0
            return
        if self.claw is ClawState.CLOSING:
            # The claw only grips if the hook stays in its jaws while it closes.
            if not capture:
                self._events.append("latch_missed")
                self._open()
                return
            self._closing_s += dt_s
            if self._closing_s + 1e-9 >= self.config.claw_close_time_s:
                self.claw = ClawState.CLOSED
                self.length_m = min(max(distance_m, self.config.min_length_m), self.config.max_length_m)
                self._events.append("latched")
            return
        self._retract = band is TowCommand.LATCH_OR_RETRACT
        self.winch = WinchState.RETRACTING if self._retract else WinchState.HOLDING

    def tension(self, distance_m: float, separation_rate_mps: float, dt_s: float) -> float:
        """Advance the winch by one physics substep and return the line tension (N, >= 0)."""
        cfg = self.config
        if self.claw is not ClawState.CLOSED:
            self.tension_n = 0.0
            return 0.0
        if self._retract:
            self.length_m = max(cfg.min_length_m, self.length_m - cfg.retract_rate_mps * dt_s)
            self.winch = WinchState.RETRACTING
        elif self.winch is WinchState.EXTENDING:
            self.winch = WinchState.HOLDING
        stretch = distance_m - self.length_m
        if stretch <= 0.0:
            self.tension_n = 0.0
            return 0.0
        damping = cfg.damping_n_s_per_m * separation_rate_mps
        tension = max(0.0, cfg.stiffness_n_per_m * stretch + damping)
        if tension > cfg.winch_force_limit_n and self.length_m < cfg.max_length_m:
            # The drum slips: pay out just enough line to bring the tension down to the limit.
            paid = distance_m - (cfg.winch_force_limit_n - damping) / cfg.stiffness_n_per_m
            self.length_m = min(cfg.max_length_m, max(self.length_m, paid))
            self.winch = WinchState.EXTENDING
            tension = max(0.0, cfg.stiffness_n_per_m * (distance_m - self.length_m) + damping)
        self.peak_tension_n = max(self.peak_tension_n, tension)
        grip = self.grip_limit_n
        if tension > cfg.breaking_force_n and (grip is None or grip >= cfg.breaking_force_n):
            self.lines_left -= 1
            self._events.append("line_broken")
            self._open()
            return 0.0
        if grip is not None and tension > grip:
            # The claw loses the hook: the line stays whole (no spare used) and the claw is open.
            self._events.append("claw_slipped")
            self._open()
            return 0.0
        self.tension_n = tension
        return tension

    def _open(self) -> None:
        self.claw = ClawState.OPEN
        self.winch = WinchState.HOLDING
        self.length_m = 0.0
        self.tension_n = 0.0
        self._closing_s = 0.0
        self._retract = False
