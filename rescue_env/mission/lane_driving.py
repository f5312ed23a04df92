"""Lane driving: a rover following its route's legs, backing off when it stalls, yielding to a peer.

This is how a rover drives its lane when nothing is wrong, and how the
environments drive every rover that no agent controls (see
:mod:`rescue_env.mission.drivers`); the scripted explorer
(``agents.scripted.behaviours.explorer``) extends it with the post-rescue
choreography.

The route is the mission's: the observation carries the current waypoint
(relative to the estimated pose), and the mission advances it as the rover
comes within ``MissionRules.waypoint_reached_m``. The driver follows the leg
from the previous waypoint to the current one, aiming at a lookahead point on
it (pure pursuit on the rear-axle reference pose, curvature saturated at the
Ackermann limit, speed shed in turns). The first leg starts where the rover is.

Pure pursuit steers the rear axle onto the circle through a lookahead point:
``curvature = 2 y / (x^2 + y^2)`` with ``(x, y)`` the point in the body frame.

Minor slip: when the reference sensor's speed stays below a fraction of the
commanded speed (:class:`StallRecovery`), the rover backs off with some steer
and tries again. The stall time is kept longer than the entrapment detector's
delay, so a real entrapment is left to the detector and its SOS rather than to
the back-off, which is for the transient stalls of rocky ground.
"""

from __future__ import annotations

import math
from dataclasses import MISSING, dataclass

import numpy as np

from detector.validation import (
    checked,
    finite_float,
    float_in,
    instance_of,
    non_negative_float,
    non_negative_int,
    open_unit_float,
    positive_float,
    validate_fields,
)
from rescue_env.mission.geometry import RoverSpec, command_from_motion, world_to_body
from rescue_env.mission.rover_view import RoverView, action


def pursuit_curvature(pose: np.ndarray, target_xy: np.ndarray) -> float:
    """Curvature (1/m, positive left) of the arc from ``pose`` through ``target_xy``."""
    lx, ly = world_to_body(pose, np.asarray(target_xy, dtype=float))
    d2 = lx * lx + ly * ly
    if d2 < 1e-12:
        return 0.0
    return float(2.0 * ly / d2)


def slowdown_fraction(name: str, value: object) -> float:
    """A check (:mod:`detector.validation`): the fraction of speed a turn sheds, in [0, 1).

    Shedding all of it would stop the rover in every full-lock turn.
    """
    number = non_negative_float(name, value)
    if number >= 1.0:
        raise ValueError(f"{name} must lie in [0, 1), got {value!r}")
    return number


# -- stall recovery -------------------------------------------------------------------


@dataclass(frozen=True)
class StallRecoveryConfig:
    """When a forward command counts as "not progressing", and how the rover backs off."""

    stall_speed_ratio: float = checked(0.3, open_unit_float)
    """Measured speed below this fraction of the commanded speed counts as not progressing."""
    min_command_mps: float = checked(0.04, positive_float)
    """Below this commanded forward speed nothing is judged (the rover is meant to be slow)."""
    stall_time_s: float = checked(2.0, positive_float)
    """How long the rover must fail to progress before it backs off."""
    backoff_time_s: float = checked(3.0, positive_float)
    backoff_speed_mps: float = checked(0.15, positive_float)
    backoff_steer: float = checked(0.6, float_in(-1.0, 1.0))
    """Normalized steer while reversing; its sign alternates between retries so the rover
    comes back at the obstacle from a different angle."""
    max_retries: int = checked(3, non_negative_int)
    """Back-offs allowed for one target before :class:`StallRecovery` reports ``gave_up``."""

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class RecoveryAction:
    """What :meth:`StallRecovery.update` decided: pass the drive command through, or override it."""

    throttle: float
    steer: float
    backing_off: bool
    retries: int
    gave_up: bool
    event: str | None
    """``"stall"`` when a back-off starts, ``"retry"`` when it ends, ``"gave_up"`` once."""


class StallRecovery:
    """The back-off-and-retry state machine.

    ``drive`` -> (forward command, measured speed below ``stall_speed_ratio`` of it,
    for ``stall_time_s``) -> ``backoff`` (reverse at ``backoff_speed_mps`` with some
    steer for ``backoff_time_s``) -> ``drive`` again. The input is the measured
    speed the policy reads from its observation, against the speed it commanded.
    """

    def __init__(self, spec: RoverSpec | None = None, config: StallRecoveryConfig | None = None):
        self.spec = spec or RoverSpec()
        self.config = config or StallRecoveryConfig()
        self.reset()

    def reset(self) -> None:
        """Forget the stall history (call when the target changes)."""
        self._stalled_s = 0.0
        self._backoff_left_s = 0.0
        self._retries = 0
        self._gave_up = False

    @property
    def backing_off(self) -> bool:
        return self._backoff_left_s > 0.0

    @property
    def retries(self) -> int:
        return self._retries

    def update(self, throttle: float, steer: float, measured_speed_mps: float, dt_s: float) -> RecoveryAction:
        """Judge one control step; returns the command to send."""
        throttle = finite_float("throttle", throttle)
        steer = finite_float("steer", steer)
        v_meas = finite_float("measured_speed_mps", measured_speed_mps)
        dt = positive_float("dt_s", dt_s)
        cfg = self.config
        if self._backoff_left_s > 0.0:
            self._backoff_left_s -= dt
            if self._backoff_left_s > 0.0:
                return self._backoff_action(None)
            self._backoff_left_s = 0.0
            return RecoveryAction(throttle, steer, False, self._retries, self._gave_up, "retry")
        v_cmd = throttle * self.spec.max_speed_mps
        if v_cmd >= cfg.min_command_mps and v_meas < cfg.stall_speed_ratio * v_cmd:
            self._stalled_s += dt
        else:
            self._stalled_s = 0.0
        if self._stalled_s >= cfg.stall_time_s and not self._gave_up:
            self._stalled_s = 0.0
            if self._retries >= cfg.max_retries:
                self._gave_up = True
                return RecoveryAction(throttle, steer, False, self._retries, True, "gave_up")
            self._retries += 1
            self._backoff_left_s = cfg.backoff_time_s
            return self._backoff_action("stall")
        return RecoveryAction(throttle, steer, False, self._retries, self._gave_up, None)

    def _backoff_action(self, event: str | None) -> RecoveryAction:
        cfg = self.config
        sign = 1.0 if self._retries % 2 else -1.0
        throttle = -min(1.0, cfg.backoff_speed_mps / self.spec.max_speed_mps)
        return RecoveryAction(throttle, sign * cfg.backoff_steer, True, self._retries, self._gave_up, event)


# -- lane driving ---------------------------------------------------------------------


@dataclass(frozen=True)
class WaypointConfig:
    """Speed, lookahead and acceptance of the explorer's waypoint follower."""

    cruise_speed_mps: float = checked(0.25, positive_float)
    min_speed_mps: float = checked(0.08, positive_float)
    lookahead_m: float = checked(0.9, positive_float)
    acceptance_radius_m: float = checked(0.5, positive_float)
    turn_slowdown: float = checked(0.4, slowdown_fraction)
    """Fraction of speed shed when the steering is at full lock."""

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.min_speed_mps > self.cruise_speed_mps:
            raise ValueError(
                f"WaypointConfig.min_speed_mps ({self.min_speed_mps}) must not exceed cruise_speed_mps "
                f"({self.cruise_speed_mps})"
            )


@dataclass(frozen=True)
class LaneDriverConfig:
    """Leg following, stall back-off and yielding to a peer ahead."""

    legs: WaypointConfig = checked(MISSING, instance_of(WaypointConfig), default_factory=WaypointConfig)
    """Cruise speed, lookahead and turn slow-down of leg following."""
    recovery: StallRecoveryConfig = checked(
        MISSING,
        instance_of(StallRecoveryConfig),
        default_factory=lambda: StallRecoveryConfig(stall_time_s=6.0),
    )
    """Back-off on a stall. 6 s of stall is well beyond the alarm's delay on a real entrapment."""
    waypoint_change_m: float = checked(0.05, positive_float)
    """A waypoint that moved more than this is a new one (the mission advanced the route)."""
    yield_distance_m: float = checked(1.3, positive_float)
    """Centre distance below which a peer ahead makes the rover stop and wait (bodies are 0.8 m long)."""
    yield_max_s: float = checked(5.0, positive_float)
    """Longest wait (s) for one peer ahead; then the rover drives on."""

    def __post_init__(self) -> None:
        validate_fields(self)


class LaneDriver:
    """One rover driving its route's legs from its own observation (see the module docstring)."""

    def __init__(self, spec: RoverSpec, config: LaneDriverConfig | None = None) -> None:
        self.spec = spec
        self.config = config or LaneDriverConfig()
        self._recovery = StallRecovery(spec, self.config.recovery)
        self.reset()

    def reset(self) -> None:
        self._waypoint: np.ndarray | None = None
        self._anchor: np.ndarray | None = None
        self._recovery.reset()
        self._yield_s = 0.0
        self.events: list[str] = []

    @property
    def stage(self) -> str:
        return "legs"

    def act(self, view: RoverView, dt_s: float) -> np.ndarray:
        """The (3,) float32 action for one decoded observation."""
        self.events = []
        ref = view.reference_pose(self.spec)
        self._track_waypoint(view, ref)
        return self._yield_to_peer(view, self._drive(view, ref, dt_s), dt_s)

    def _drive(self, view: RoverView, ref: np.ndarray, dt_s: float) -> np.ndarray:
        """The drive command before yielding; subclasses add behaviours in front of the legs."""
        return self._leg_step(view, ref, dt_s)

    def _on_new_waypoint(self, ref: np.ndarray) -> None:
        """Called when the mission advanced the route (after the new leg's anchor is set)."""

    def _yield_to_peer(self, view: RoverView, out: np.ndarray, dt_s: float) -> np.ndarray:
        """Stop while the peer's reported centre is close ahead in the direction of travel.

        After a rescue the two rovers start side by side and their ways back may cross. A
        rover waits at most ``yield_max_s`` per encounter, so two rovers facing each other
        cannot block each other for ever.
        """
        cfg = self.config
        peer = view.peer_pose
        if peer is None or abs(float(out[0])) < 1e-3:
            self._yield_s = 0.0
            return out
        lx, ly = world_to_body(view.pose, peer[:2])
        lx *= 1.0 if out[0] > 0 else -1.0
        ahead = (
            lx > 0
            and math.hypot(lx, ly) < cfg.yield_distance_m
            and abs(math.atan2(ly, lx)) < math.radians(50)
        )
        if not ahead or self._yield_s >= cfg.yield_max_s:
            if not ahead:
                self._yield_s = 0.0
            return out
        if self._yield_s == 0.0:
            self.events.append("yield")
        self._yield_s += dt_s
        return action(0.0, float(out[1]))

    def _track_waypoint(self, view: RoverView, ref: np.ndarray) -> None:
        wp = view.waypoint
        if self._waypoint is None:
            self._anchor = ref[:2].copy()
        elif float(np.hypot(*(wp - self._waypoint))) > self.config.waypoint_change_m:
            # The mission advanced the route: the new leg starts at the waypoint just reached.
            self._anchor = self._waypoint.copy()
            self._recovery.reset()
            self._on_new_waypoint(ref)
        self._waypoint = wp.copy()

    def _leg_step(self, view: RoverView, ref: np.ndarray, dt_s: float) -> np.ndarray:
        cfg = self.config.legs
        assert self._waypoint is not None  # set by _track_waypoint before every step
        target = self._lookahead(ref)
        curvature = pursuit_curvature(ref, target)
        if self._inside_turning_circle(ref, self._waypoint):
            # A waypoint inside the turning circle would be circled for ever: drive on until it is not.
            curvature = 0.0
        k_frac = min(1.0, abs(curvature) / self.spec.max_curvature_1pm)
        speed = max(cfg.min_speed_mps, cfg.cruise_speed_mps * (1.0 - cfg.turn_slowdown * k_frac))
        throttle, steer = command_from_motion(speed, curvature, self.spec)
        decision = self._recovery.update(throttle, steer, view.measured_speed_mps, dt_s)
        if decision.event is not None:
            self.events.append(decision.event)
        return action(decision.throttle, decision.steer)

    def _lookahead(self, ref: np.ndarray) -> np.ndarray:
        """A point ``lookahead_m`` ahead of the rover's projection on the leg; the waypoint when near."""
        wp, a = self._waypoint, self._anchor
        assert wp is not None and a is not None  # set by _track_waypoint before every step
        lookahead = self.config.legs.lookahead_m
        leg = wp - a
        length = float(np.hypot(*leg))
        if length < 1e-6 or float(np.hypot(*(wp - ref[:2]))) <= lookahead:
            return wp
        u = leg / length
        along = float(np.clip(np.dot(ref[:2] - a, u), 0.0, length))
        return a + min(along + lookahead, length) * u

    def _inside_turning_circle(self, ref: np.ndarray, point: np.ndarray) -> bool:
        lx, ly = world_to_body(ref, point)
        r = self.spec.min_turn_radius_m
        return math.hypot(lx, abs(ly) - r) < 0.9 * r
