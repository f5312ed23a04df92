"""The mission's rules for a rescue that goes wrong: missed dockings, stalled tows, hook switches.

These are mission rules, enforced on ground truth for every policy (scripted,
learned or hand-driven); how a rescuer recovers (pulling out and backing in
again, releasing a stalled tow, re-planning to the other hook) is its own
business (the scripted one: :mod:`agents.scripted.behaviours.rescuer`).
Thresholds are in :class:`~rescue_env.mission.rules.MissionRules`. Per rescue,
one :class:`RescueAttempts` follows the rescuer's line every control step:

* **a docking attempt** begins when the claw comes within ``dock_attempt_near_m``
  of the victim's hook (3-D, the claw's own capture geometry) facing it within
  90 deg, and ends with the latch, or as a miss (event ``docking_missed``): the
  claw went back out beyond ``dock_attempt_far_m``, the closing claw lost the
  hook (``latch_missed``), the claw came no ``dock_attempt_progress_m`` closer
  for ``dock_attempt_stall_s`` (a rescuer stuck on a bank just out of reach),
  or ``dock_attempt_max_s`` passed without a latch. After a miss with the claw
  still near, the next attempt begins at once.
* **a tow stalls** (event ``tow_stalled``) when, latched, the line has pulled at
  ``tow_stall_tension_fraction`` of the winch's force limit or more while
  neither the victim moved nor the line paid out ``tow_stall_motion_m`` for
  ``tow_stall_s`` (the timer then starts again; a slipping drum that still has
  line to pay out is no stall: at full length the line holds and the rescuer's
  tyres pull), or when the rescuer opens the claw before the victim is freed
  (it judged the tow hopeless) without a stall counted on that latch.
* **the hook switches** to the victim's other tow point (event ``hook_switched``)
  once the line is open after a stalled tow, and after every
  ``dock_attempts_per_hook`` missed dockings on one hook: the mission's docking
  goal, the docking sensor and the claw then aim at the other hook.
* **the rescue fails** with ``docking_failed: ...`` after ``max_dock_attempts``
  missed dockings, and with ``tow_stalled: ...`` after ``max_tow_stalls`` stalls.

An episode cut off by the time limit names the stage it was stuck in too
(:func:`timeout_reason`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from rescue_env.mission.phases import Event, Phase
from rescue_env.mission.rules import MissionRules
from rescue_env.mission.step_io import TowStatus

__all__ = ["RecoveryStep", "RescueAttempts", "other_side", "timeout_reason"]

# Times are sums like k * 0.1: a hair early counts as on time.
_EPS_S = 1e-9


def other_side(side: str) -> str:
    """The victim's other tow point."""
    return "front" if side == "rear" else "rear"


@dataclass
class RecoveryStep:
    """What one step of :meth:`RescueAttempts.update` decided.

    Attributes:
        events: this step's recovery events, for both rovers of the pair.
        switch_hook: the next docking goes to the victim's other hook (the line is open).
        failure: the rescue's failure reason, or ``None``.
    """

    events: list[Event] = field(default_factory=list)
    switch_hook: bool = False
    failure: str | None = None


@dataclass
class RescueAttempts:
    """One rescue's docking attempts and tows, as the module docstring counts them.

    Attributes:
        dock_misses: missed docking attempts in the rescue.
        misses_on_hook: of those, since the hook last changed.
        tow_stalls: stalled tows in the rescue.
        hook_switches: how often the hook changed.
    """

    dock_misses: int = 0
    misses_on_hook: int = 0
    tow_stalls: int = 0
    hook_switches: int = 0
    _attempt_s: float | None = None  # time in the current docking attempt; None outside one
    _closest_m: float = math.inf  # the claw's closest approach since the attempt last progressed
    _no_progress_s: float = 0.0
    _stall_s: float = 0.0
    _stall_from: np.ndarray | None = None  # the victim's position when the stall timer started
    _stall_line_m: float = 0.0  # the line paid out then
    _stalled_this_latch: bool = False
    _switch_pending: bool = False

    def update(
        self,
        status: TowStatus,
        victim_xy: np.ndarray,
        victim_phase: Phase,
        rules: MissionRules,
        dt_s: float,
        names: tuple[str, str],
    ) -> RecoveryStep:
        """Follow the rescuer's line one control step (``names``: rescuer, victim).

        ``victim_xy`` is the victim's true position; nothing is counted once the victim is out
        (``freed`` or later).
        """
        step = RecoveryStep()
        if victim_phase in (Phase.FREED, Phase.RESUMED, Phase.DONE, Phase.FAILED):
            return step
        if Event.LATCHED in status.events:
            self._attempt_s = None
            self._stalled_this_latch = False
        if status.latched:
            self._follow_tow(status, victim_xy, rules, dt_s, step)
        else:
            if Event.RELEASED in status.events and not self._stalled_this_latch:
                self._count_stall(step)  # opened by the rescuer before the victim was free
            self._stall_s, self._stall_from = 0.0, None
            self._follow_docking(status, rules, dt_s, step)
            if self._switch_pending:
                self._switch_pending = False
                self._attempt_s = None  # the claw's distance was to the old hook
                self.misses_on_hook = 0
                self.hook_switches += 1
                step.switch_hook = True
                step.events.append(Event.HOOK_SWITCHED)
        rescuer, victim = names
        if self.dock_misses >= rules.max_dock_attempts:
            step.failure = (
                f"docking_failed: {rescuer} missed docking on {victim} {self.dock_misses} times "
                f"({self.hook_switches} hook switches)"
            )
        elif self.tow_stalls >= rules.max_tow_stalls:
            step.failure = (
                f"tow_stalled: the tow of {victim} by {rescuer} stalled {self.tow_stalls} times "
                f"({self.hook_switches} hook switches)"
            )
        return step

    def _follow_docking(
        self, status: TowStatus, rules: MissionRules, dt_s: float, step: RecoveryStep
    ) -> None:
        """Start, time and end docking attempts on the claw's distance to the hook."""
        facing = status.misalignment_rad <= 0.5 * math.pi
        distance = status.claw_distance_m
        if self._attempt_s is None:
            if distance <= rules.dock_attempt_near_m and facing:
                self._start_attempt(distance)
            return
        self._attempt_s += dt_s
        if distance < self._closest_m - rules.dock_attempt_progress_m:
            self._closest_m, self._no_progress_s = distance, 0.0
        else:
            self._no_progress_s += dt_s
        missed = (
            Event.LATCH_MISSED in status.events
            or distance > rules.dock_attempt_far_m
            or self._no_progress_s >= rules.dock_attempt_stall_s - _EPS_S
            or self._attempt_s >= rules.dock_attempt_max_s - _EPS_S
        )
        if not missed:
            return
        self.dock_misses += 1
        self.misses_on_hook += 1
        step.events.append(Event.DOCKING_MISSED)
        # Still close after a missed latch, a stall or a timeout: the next try starts now.
        self._attempt_s = None
        if distance <= rules.dock_attempt_near_m:
            self._start_attempt(distance)
        if self.misses_on_hook >= rules.dock_attempts_per_hook:
            self._switch_pending = True

    def _start_attempt(self, distance_m: float) -> None:
        self._attempt_s, self._closest_m, self._no_progress_s = 0.0, distance_m, 0.0

    def _follow_tow(
        self, status: TowStatus, victim_xy: np.ndarray, rules: MissionRules, dt_s: float, step: RecoveryStep
    ) -> None:
        """Time a pull at the winch's limit that does not move the victim."""
        if status.tension_fraction < rules.tow_stall_tension_fraction:
            self._stall_s, self._stall_from = 0.0, None
            return
        moved = self._stall_from is None or (
            float(np.hypot(*(victim_xy[:2] - self._stall_from))) >= rules.tow_stall_motion_m
            or status.line_length_m - self._stall_line_m >= rules.tow_stall_motion_m
        )
        if moved:
            self._stall_s, self._stall_from = 0.0, np.array(victim_xy[:2], dtype=float)
            self._stall_line_m = status.line_length_m
            return
        self._stall_s += dt_s
        if self._stall_s >= rules.tow_stall_s - _EPS_S:
            self._count_stall(step)
            self._stalled_this_latch = True
            self._stall_s, self._stall_from = 0.0, None

    def _count_stall(self, step: RecoveryStep) -> None:
        self.tow_stalls += 1
        step.events.append(Event.TOW_STALLED)
        self._switch_pending = True


#: The stage a rescue is stuck in, by the victim's phase, for a cut-off episode.
_STAGE = {
    Phase.SOS_SENT: "sos_unanswered",
    Phase.APPROACHING: "docking_failed",
    Phase.DOCKED: "tow_stalled",
    Phase.TOWING: "tow_stalled",
    Phase.FREED: "resume_unfinished",
    Phase.RESUMED: "resume_unfinished",
}


def timeout_reason(victim: str, phase: Phase, attempts: RescueAttempts | None) -> str:
    """Why a rescue still open at ``max_cycles`` failed, led by its stage's name.

    ``victim`` is the victim's agent name and ``phase`` its phase; ``attempts`` is ``None`` for a
    rover entrapped without a rescue (its alarm never rose).
    """
    if attempts is None:
        return f"detection_missed: max_cycles reached with {victim} entrapped and never detected"
    stage = _STAGE.get(phase, "rescue_unfinished")
    if phase in (Phase.FREED, Phase.RESUMED):
        return f"{stage}: max_cycles reached in the rescue of {victim}, freed (phase {phase})"
    return (
        f"{stage}: max_cycles reached with {victim} still entrapped (phase {phase}; "
        f"{attempts.dock_misses} missed dockings, {attempts.tow_stalls} stalled tows, "
        f"{attempts.hook_switches} hook switches)"
    )
