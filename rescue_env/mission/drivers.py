"""The rovers no agent drives: how the environments move their other traffic.

As other vehicles are part of a traffic simulator, the rovers an agent does
not control are part of the environment: the victim drives its lane onto the
hazard and, once its SOS is out, behaves as a stranded rover does; bystanders
drive their lanes; before an approach episode starts, the rovers that could
answer the SOS drive at random (:class:`RandomDrive`). Every behaviour reads
only the rover's own observation (:class:`~rescue_env.mission.rover_view.RoverView`),
as it would on board.

The victim behaviour (:class:`VictimPolicy`), by stage:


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

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from detector.validation import (
    checked,
    float_in,
    non_negative_float,
    non_negative_int,
    positive_float,
    tuple_of,
    unit_float,
    validate_fields,
)
from rescue_env.mission.geometry import RoverSpec, body_point_world, command_from_motion
from rescue_env.mission.lane_driving import LaneDriver, LaneDriverConfig, pursuit_curvature
from rescue_env.mission.rover_view import RoverView, action, hold_action, observation_size

#: The phases in which a rover's mission is over: it holds still.
_ENDED_PHASES = ("done", "failed")


@dataclass(frozen=True)
class VictimConfig:
    """Timing and speeds of the victim's behaviour (see the module docstring)."""

    stop_s: float = checked(1.0, positive_float)
    rock_cycles: int = checked(0, non_negative_int)
    """Self-rescue pulses back and forth; none by default. The scenario is a rescue: the victim
    never counts on freeing itself, and with the present hazards a single reverse pulse often
    frees it, which would leave the rescuer nothing to do."""
    rock_pulse_s: float = checked(1.0, positive_float)
    rock_throttle: float = checked(0.5, float_in(0.0, 1.0), positive_float)
    """Normalized throttle of a rocking pulse, in (0, 1]."""
    assist_speed_mps: float = checked(0.15, positive_float)
    assist_min_tension: float = checked(0.05, non_negative_float)
    """Line tension (fraction of the winch limit) above which the victim starts to assist."""
    assist_min_gap_m: float = checked(0.06, non_negative_float)
    """The victim stops assisting when its hook comes this close to the claw (the line went slack)."""
    follow_distance_m: float = checked(1.0, positive_float)
    """How far along the line the victim's steering aims."""

    def __post_init__(self) -> None:
        validate_fields(self)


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


class RandomDrive:
    """Piecewise-constant random throttle and steering for some rovers, from a seeded generator.

    Each rover holds a command for a duration drawn from ``segment_s`` (s),
    then draws a new one: throttle and steer uniform in [-1, 1], the throttle
    scaled by ``throttle_scale``; the tow command stays 0. Draws happen in the
    order of ``agents``, so the same generator gives the same drive.
    """

    def __init__(
        self,
        agents: Sequence[str],
        rng: np.random.Generator,
        segment_s: tuple[float, float],
        control_dt_s: float,
        throttle_scale: float = 1.0,
    ) -> None:
        self.agents = tuple(agents)
        self._rng = rng
        lo, hi = tuple_of(positive_float, length=2)("segment_s", segment_s)
        if lo > hi:
            raise ValueError(f"segment_s must be (min, max), got {segment_s!r}")
        self._segment_s = (lo, hi)
        self._dt = positive_float("control_dt_s", control_dt_s)
        self._scale = unit_float("throttle_scale", throttle_scale)
        self._segments = {a: (0.0, np.zeros(3, dtype=np.float32)) for a in self.agents}

    def act(self) -> dict[str, np.ndarray]:
        """This control step's command of every rover."""
        lo, hi = self._segment_s
        out = {}
        for a in self.agents:
            left, command = self._segments[a]
            if left <= 0.0:
                throttle, steer = self._rng.uniform(-1.0, 1.0, 2)
                command = np.array([throttle * self._scale, steer, 0.0], dtype=np.float32)
                left = float(self._rng.uniform(lo, hi))
            self._segments[a] = (left - self._dt, command)
            out[a] = command
        return out


class _TrafficRover:
    """One rover's behaviour, switched by the role its observation shows."""

    def __init__(
        self, spec: RoverSpec, tow_offsets_m: dict[str, float], lane: LaneDriverConfig, victim: VictimConfig
    ) -> None:
        self.lane = LaneDriver(spec, lane)
        self.victim = VictimPolicy(spec, tow_offsets_m, victim)
        self.role = "explorer"

    def reset(self) -> None:
        self.lane.reset()
        self.victim.reset()
        self.role = "explorer"

    def act(self, view: RoverView, dt_s: float) -> np.ndarray:
        if view.phase in _ENDED_PHASES:
            return hold_action()
        if view.role != self.role:
            self.role = view.role
            if view.role == "victim":
                self.victim.reset()
        if view.role == "victim":
            return self.victim.act(view, dt_s)
        if view.role == "rescuer":
            return hold_action()  # a rescuer is what an agent drives
        return self.lane.act(view, dt_s)


class TrafficDrivers:
    """The environment's drivers of every rover, from each rover's own observation.

    Explorers drive their lane (:class:`~rescue_env.mission.lane_driving.LaneDriver`),
    a victim runs :class:`VictimPolicy` once its SOS is out, a rescuer holds
    (its agent drives it), and every rover holds once the mission has ended.

    Args:
        agents: agent names (``env.possible_agents``).
        spec: the rovers' geometry and limits.
        tow_offsets_m: body-frame x of the ``front`` and ``rear`` tow points.
        control_dt_s: the env's control period.
        height_patch_size: the observation's height patch size (sets its length).
        lane, victim: behaviour parameters.
    """

    def __init__(
        self,
        agents: Sequence[str],
        spec: RoverSpec,
        tow_offsets_m: dict[str, float],
        control_dt_s: float,
        height_patch_size: int = 7,
        lane: LaneDriverConfig | None = None,
        victim: VictimConfig | None = None,
    ) -> None:
        self.agents = tuple(agents)
        self.control_dt_s = positive_float("control_dt_s", control_dt_s)
        self._size = observation_size(height_patch_size)
        lane, victim = lane or LaneDriverConfig(), victim or VictimConfig()
        self._rovers = {a: _TrafficRover(spec, tow_offsets_m, lane, victim) for a in self.agents}

    @classmethod
    def for_config(cls, config) -> TrafficDrivers:
        """Drivers for the rovers of a :class:`~rescue_env.mission.config.MissionConfig`."""
        rover = config.rover_config
        offsets = {side: float(rover.tow_point_m(side)[0]) for side in ("front", "rear")}
        return cls(
            config.agents,
            RoverSpec.from_rover_config(rover),
            offsets,
            1.0 / config.control_rate_hz,
            config.height_patch_size,
        )

    def reset(self) -> None:
        """Start a new episode."""
        for rover in self._rovers.values():
            rover.reset()

    def act(self, observations: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Actions for every agent in ``observations``."""
        unknown = [a for a in observations if a not in self._rovers]
        if unknown:
            raise ValueError(f"unknown agent(s) {unknown}; the drivers have {list(self.agents)}")
        out = {}
        for agent, obs in observations.items():
            view = RoverView.from_observation(obs, self._size, agent)
            out[agent] = self._rovers[agent].act(view, self.control_dt_s)
        return out
