"""The victim: stops on its alarm, rocks briefly, then waits for the rescuer and helps the tow.

Stages, in order (:attr:`VictimPolicy.stage`):

``stop``
    The alarm rose (the SOS is out): stand still for ``stop_s``.
``rock``
    An optional, short self-rescue attempt (off by default): ``rock_cycles``
    pulses back and forth at ``rock_throttle`` (back first, the way it came).
    It is brief on purpose: the victim does not count on freeing itself, and
    it stops rocking as soon as a rescuer comes within its docking sensor's
    range, so it never shakes the hook out of an approaching claw. If a pulse
    frees it, the mission's freed test counts that as a rescue too.
``wait``
    Stand still, wheels braked, for the rescuer to dock and latch.
``assist``
    Latched: the victim drives its wheels in the tow direction (towards the
    rescuer's claw, as the docking sensor sees it) at ``assist_speed_mps``,
    steering to follow the line. Its speed stays below the rescuer's tow speed
    so the line stays taut and the victim never runs into its rescuer; once
    off the hazard it moves under its own wheels with the line's help, which
    is what the mission's freed test looks for (own drive, odometry agreeing
    with motion). It assists only while the line carries load, and stops if
    the gap to the claw closes.
``freed``
    The line is off after the mission declared it free: stop (the team then
    moves it on, away from the hazard).

The direction it was towed in (:attr:`VictimPolicy.tow_gear`) is what the
team uses afterwards to move it on, away from the hazard.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agents.scripted.behaviours.view import RoverView, action
from agents.scripted.control.geometry import RoverSpec, body_point_world, command_from_motion
from agents.scripted.control.pure_pursuit import pursuit_curvature


@dataclass(frozen=True)
class VictimConfig:
    """Timing and speeds of the victim's behaviour (see the module docstring)."""

    stop_s: float = 1.0
    rock_cycles: int = 0
    """Self-rescue pulses back and forth; none by default. The scenario is a rescue: the victim
    never counts on freeing itself, and with the present hazards a single reverse pulse often
    frees it, which would leave the rescuer nothing to do."""
    rock_pulse_s: float = 1.0
    rock_throttle: float = 0.5
    assist_speed_mps: float = 0.15
    assist_min_tension: float = 0.05
    """Line tension (fraction of the winch limit) above which the victim starts to assist."""
    assist_min_gap_m: float = 0.06
    """The victim stops assisting when its hook comes this close to the claw (the line went slack)."""
    follow_distance_m: float = 1.0
    """How far along the line the victim's steering aims."""

    def __post_init__(self) -> None:
        for name in ("stop_s", "rock_pulse_s", "assist_speed_mps", "follow_distance_m"):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0:
                raise ValueError(f"VictimConfig.{name} must be positive and finite, got {value!r}")
        for name in ("assist_min_tension", "assist_min_gap_m"):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0:
                raise ValueError(f"VictimConfig.{name} must be >= 0 and finite, got {value!r}")
        if (
            not isinstance(self.rock_cycles, int)
            or isinstance(self.rock_cycles, bool)
            or self.rock_cycles < 0
        ):
            raise ValueError(f"VictimConfig.rock_cycles must be an integer >= 0, got {self.rock_cycles!r}")
        if not (math.isfinite(self.rock_throttle) and 0.0 < self.rock_throttle <= 1.0):
            raise ValueError(f"VictimConfig.rock_throttle must be in (0, 1], got {self.rock_throttle!r}")


class VictimPolicy:
    """One rover's victim behaviour; call :meth:`reset` when it becomes a victim."""

    def __init__(
        self, spec: RoverSpec, victim_tow_offsets_m: dict[str, float], config: VictimConfig | None = None
    ):
        """``victim_tow_offsets_m``: chassis-frame x of the ``front`` and ``rear`` tow points."""
        self.spec = spec
        self.tow_offsets_m = dict(victim_tow_offsets_m)
        self.config = config or VictimConfig()
        self.reset()

    def reset(self) -> None:
        self.stage = "stop"
        self._t = 0.0
        self.tow_gear = -1  # a hazard lies ahead of the victim: by default it leaves backwards
        self._assisting = False
        self.events: list[str] = []

    def act(self, view: RoverView, dt_s: float) -> np.ndarray:
        self.events = []
        cfg = self.config
        self._t += dt_s
        if view.tow_latched:
            # Freed or not, it drives with the line until the rescuer lets go.
            self._set("assist")
            return self._assist(view)
        if view.phase in ("freed", "resumed", "done", "failed"):
            self._set("freed")
            return action(0.0, 0.0)
        self._assisting = False
        if self.stage == "assist":
            # The line came off (released or broken) before the victim was free: wait for another latch.
            self._set("wait")
        rescuer_near = view.target is not None
        if self.stage == "stop" and self._t >= cfg.stop_s:
            self._set("rock" if cfg.rock_cycles > 0 and not rescuer_near else "wait")
        if self.stage == "rock":
            pulse = int(self._t // cfg.rock_pulse_s)
            if pulse >= 2 * cfg.rock_cycles or rescuer_near:
                self._set("wait")
            else:
                direction = -1.0 if pulse % 2 == 0 else 1.0
                return action(direction * cfg.rock_throttle, 0.0)
        return action(0.0, 0.0)

    def _set(self, stage: str) -> None:
        if stage != self.stage:
            self.stage = stage
            self._t = 0.0
            self.events.append(stage)

    def _assist(self, view: RoverView) -> np.ndarray:
        cfg = self.config
        if view.target is None:
            return action(0.0, 0.0)
        gap = float(np.hypot(*view.target))
        # The docking sensor sees the claw from the victim's own hook: its x sign is the tow direction.
        gear = 1 if view.target[0] > 0 else -1
        self.tow_gear = gear
        if not self._assisting and view.tow_tension >= cfg.assist_min_tension:
            self._assisting = True
        if gap < cfg.assist_min_gap_m:
            self._assisting = False
        if not self._assisting:
            return action(0.0, 0.0)
        # Steer along the line: aim at a point on it, beyond the claw.
        side = "front" if gear > 0 else "rear"
        hook = body_point_world(view.pose, self.tow_offsets_m[side])
        direction = (
            body_point_world(view.pose, self.tow_offsets_m[side] + view.target[0], view.target[1]) - hook
        )
        norm = float(np.hypot(*direction))
        aim = hook + (direction / norm if norm > 1e-6 else np.zeros(2)) * cfg.follow_distance_m
        curvature = pursuit_curvature(view.reference_pose(self.spec), aim)
        return action(*command_from_motion(gear * cfg.assist_speed_mps, curvature, self.spec))
