"""Every rescuer's claw, winch and line in a running mission: commands, forces, status.

One :class:`~rescue_env.sim.tow_line.TowLine` per rover (reset per episode)
and, while a rover is assigned a rescue or still latched, a
:class:`~rescue_env.sim.tow_rig.TowRig` that binds its line to the victim's
tow point. The mission decides assignments and automatic releases;
:class:`TowRigs` carries them out and reports each line's status back.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from rescue_env.mission.observation_builder import TowReading
from rescue_env.mission.step_io import MissionStep, TowStatus
from rescue_env.sim.rover import Rover
from rescue_env.sim.tow_line import TowCommand, TowConfig, TowLine, tow_band
from rescue_env.sim.tow_rig import TowRig


class TowRigs:
    """The lines and rigs of ``rovers`` (see the module docstring).

    Args:
        rovers: the rovers, in agent order.
        config: claw, winch and line.
    """

    def __init__(self, rovers: Sequence[Rover], config: TowConfig) -> None:
        self.rovers = list(rovers)
        self.lines = [TowLine(config) for _ in self.rovers]
        self.rigs: dict[int, TowRig] = {}
        #: Per rig owner, the peak tension (N) of the last control step.
        self.peak_force_n: dict[int, float] = {}
        self._latched: list[tuple[int, TowRig]] = []
        self._dt_physics = 0.0

    def command(self, tow_commands: Sequence[float], dt_control_s: float) -> None:
        """Pass each rescuer's tow action component (in [-1, 1]) to its claw and winch."""
        for i, rig in self.rigs.items():
            rig.command(tow_band(tow_commands[i]), dt_control_s)

    def start_step(self, dt_physics_s: float) -> bool:
        """Get ready for one control step of physics; returns whether any line is latched."""
        self._latched = [(r, rig) for r, rig in self.rigs.items() if rig.line.latched]
        self.peak_force_n = dict.fromkeys(self.rigs, 0.0)
        self._dt_physics = dt_physics_s
        return bool(self._latched)

    def apply(self) -> None:
        """Apply every latched line's tension before one physics step (PyBullet clears forces after it)."""
        peak, dt = self.peak_force_n, self._dt_physics
        for r, rig in self._latched:
            force = rig.apply(dt)
            if force > peak[r]:
                peak[r] = force

    def statuses(self, agents: Sequence[str]) -> dict[str, TowStatus]:
        """Each rig owner's line status after the step, for the mission (drains the lines' events)."""
        out = {}
        for r, rig in self.rigs.items():
            line = rig.line
            distance, misalignment = rig.geometry()
            peak = self.peak_force_n[r]
            out[agents[r]] = TowStatus(
                latched=line.latched,
                tension_n=peak,
                events=tuple(line.drain_events()),
                exhausted=line.exhausted,
                tension_fraction=peak / line.config.winch_force_limit_n,
                claw_distance_m=distance,
                misalignment_rad=misalignment,
                line_length_m=line.length_m,
            )
        return out

    def readings(self) -> dict[int, TowReading]:
        """What each rescuer's own sensors say of its claw and line (see ``TowReading``)."""
        out = {}
        for r, rig in self.rigs.items():
            line = rig.line
            offset, distance, misalignment = rig.offset()
            out[r] = TowReading(
                latched=line.latched,
                line_length_m=line.length_m,
                tension_fraction=self.peak_force_n.get(r, 0.0) / line.config.winch_force_limit_n,
                in_capture=line.in_capture(distance, misalignment),
                claw_to_hook_m=(float(offset[0]), float(offset[1]), float(offset[2])),
            )
        return out

    def release(self, rescuer: int, dt_control_s: float) -> None:
        """Open the claw of ``rescuer``'s rig (the mission's release after the grace time)."""
        rig = self.rigs.get(rescuer)
        if rig is not None:
            rig.line.command(TowCommand.RELEASE, 0.0, 0.0, dt_control_s)

    def carry_out(
        self, result: MissionStep, agents: Sequence[str], in_rescue: Sequence[bool], dt_control_s: float
    ) -> None:
        """The mission's decisions on the lines: automatic releases, new rescues, hook switches,
        and the rigs of rovers no longer in a rescue (``in_rescue`` per rover) dropped."""
        index = list(agents).index
        for name in result.auto_release:
            self.release(index(name), dt_control_s)
        for rescuer, victim, side in result.assignments:
            self.assign(index(rescuer), index(victim), side)
        for rescuer, victim, side in result.hook_switches:
            self.rebind(index(rescuer), index(victim), side)
        self.drop_unused(in_rescue)

    def assign(self, rescuer: int, victim: int, victim_side: str) -> None:
        """Bind ``rescuer``'s fresh line to ``victim``'s tow point on ``victim_side``."""
        self.lines[rescuer].reset()
        self.rigs[rescuer] = TowRig(
            self.lines[rescuer], self.rovers[rescuer], self.rovers[victim], victim_side
        )

    def rebind(self, rescuer: int, victim: int, victim_side: str) -> None:
        """Aim ``rescuer``'s line, as it is (open, its spares left), at ``victim``'s other hook."""
        line = self.lines[rescuer]
        if line.latched:
            raise RuntimeError(f"rover {rescuer}'s claw is latched: open it before switching hooks")
        self.rigs[rescuer] = TowRig(line, self.rovers[rescuer], self.rovers[victim], victim_side)

    def drop_unused(self, in_rescue: Sequence[bool]) -> None:
        """Remove the rigs of rovers no longer in a rescue whose claw is open."""
        for r in list(self.rigs):
            if not in_rescue[r] and not self.rigs[r].line.latched:
                del self.rigs[r]

    def claw_geometry(self, rescuer: int) -> tuple[float, float]:
        """(distance m, misalignment rad) of ``rescuer``'s claw to its hook now; NaN without a rig."""
        rig = self.rigs.get(rescuer)
        if rig is None:
            return math.nan, math.nan
        distance, misalignment = rig.geometry()
        return float(distance), float(misalignment)

    def force_on(self, i: int, owner: int | None) -> float:
        """The peak tension (N) of the line rover ``i`` is part of (its own or its rescuer's)."""
        return float(self.peak_force_n.get(owner, 0.0)) if owner is not None else 0.0

    def segments(self) -> list[tuple[np.ndarray, np.ndarray, float]]:
        """World endpoints and tension of every latched line (for rendering)."""
        out = []
        for rig in self.rigs.values():
            if rig.line.latched:
                a = rig.rescuer.tow_point_world(rig.rescuer_side)
                b = rig.victim.tow_point_world(rig.victim_side)
                out.append((a, b, rig.line.tension_n))
        return out
