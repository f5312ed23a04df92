"""Pure-pursuit path following and a waypoint follower for a car-like rover.

All poses are rear-axle reference poses (see ``rescue_env.mission.geometry``);
outputs are the normalized ``(throttle, steer)`` the mission environment takes.

Pure pursuit steers the rear axle onto the circle through a lookahead point on
the path: ``curvature = 2 y / (x^2 + y^2)`` with ``(x, y)`` the point in the
body frame. The same circle serves in reverse (the rover runs along it
backward), so reverse segments need no special geometry. The curvature is
saturated at the rover's ``1 / min_turn_radius_m``; paths planned at a larger
radius leave the follower that margin to correct errors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agents.scripted.control.path import Path
from detector.validation import checked, non_negative_float, positive_float, validate_fields
from rescue_env.mission.geometry import (
    RoverSpec,
    as_points,
    as_pose,
    command_from_motion,
    world_to_body,
    wrap_angle,
)
from rescue_env.mission.lane_driving import (
    StallRecovery,
    StallRecoveryConfig,
    WaypointConfig,
    pursuit_curvature,
    slowdown_fraction,
)


@dataclass(frozen=True)
class PursuitConfig:
    """Speeds, lookahead and slow-down rules of the path follower."""

    cruise_speed_mps: float = checked(0.25, positive_float)
    """Forward speed on straight path (the AutoKrawler's nominal speed)."""
    reverse_speed_mps: float = checked(0.12, positive_float)
    """Reverse is slower: the rover backs up blind."""
    min_speed_mps: float = checked(0.04, positive_float)
    """Floor of every slow-down, so the rover still creeps onto the goal."""
    lookahead_min_m: float = checked(0.45, positive_float)
    lookahead_time_s: float = checked(2.0, non_negative_float)
    """Lookahead = lookahead_min_m + lookahead_time_s * target speed, up to lookahead_max_m."""
    lookahead_max_m: float = checked(1.2, positive_float)
    turn_slowdown: float = checked(0.5, slowdown_fraction)
    """Fraction of speed shed at full-lock curvature (scaled linearly below it)."""
    curvature_preview_m: float = checked(0.8, non_negative_float)
    """How far ahead the path's curvature is inspected for the turn slow-down."""
    stop_distance_m: float = checked(0.8, positive_float)
    """Speed ramps down linearly over this distance before the goal and before each cusp."""
    goal_tolerance_m: float = checked(0.08, positive_float)
    """A run (and the path) is finished once less than this remains, or it has been passed."""
    off_path_m: float = checked(1.0, positive_float)
    """Cross-track error beyond which the command reports ``off_path`` (time to replan)."""
    search_window_m: float = checked(1.5, positive_float)
    """The nearest path point is looked for this far ahead of the last progress, so a
    path that crosses itself never makes progress jump."""

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.lookahead_max_m < self.lookahead_min_m:
            raise ValueError(
                f"PursuitConfig.lookahead_max_m ({self.lookahead_max_m}) must be >= lookahead_min_m "
                f"({self.lookahead_min_m})"
            )
        if self.min_speed_mps > min(self.cruise_speed_mps, self.reverse_speed_mps):
            raise ValueError(
                f"PursuitConfig.min_speed_mps ({self.min_speed_mps}) must not exceed the cruise and "
                f"reverse speeds"
            )


@dataclass(frozen=True)
class PursuitCommand:
    """One control decision of the path follower, with its progress report."""

    throttle: float
    steer: float
    gear: int
    """+1 forward, -1 reverse: the gear of the run being followed."""
    progress_m: float
    """Arc length along the path of the rover's projection."""
    remaining_m: float
    """Path length still to go (negative once the goal has been overshot)."""
    cross_track_m: float
    """Signed distance from the path (positive = rover left of the path)."""
    heading_error_rad: float
    """Rover yaw minus path yaw at the projection, wrapped."""
    done: bool
    off_path: bool

    @property
    def progress_fraction(self) -> float:
        total = self.progress_m + max(self.remaining_m, 0.0)
        return 1.0 if total <= 0 else min(1.0, self.progress_m / total)


class PurePursuitFollower:
    """Follows one :class:`Path`, run by run (stopping at cusps); one instance per path."""

    def __init__(self, path: Path, spec: RoverSpec | None = None, config: PursuitConfig | None = None):
        if not isinstance(path, Path):
            raise ValueError(f"path must be an agents.scripted.control.path.Path, got {type(path).__name__}")
        self.path = path
        self.spec = spec or RoverSpec()
        self.config = config or PursuitConfig()
        self._runs = path.runs()
        self._run = 0
        self._segment = self._runs[0][0]  # index of the polyline segment holding the projection
        self._localised = False  # until the first command, the rover may be anywhere along the run
        self._done = len(path.poses) < 2

    @property
    def done(self) -> bool:
        return self._done

    @property
    def run_index(self) -> int:
        return self._run

    def command(self, pose: object) -> PursuitCommand:
        """The command for the rover at ``pose``; advances the follower's progress."""
        p = as_pose(pose, "pose")
        if self._done:
            return self._report(p, 0.0, 0.0, *self._project(p, final=True))
        while True:
            first, last, gear = self._runs[self._run]
            s, seg, lateral, heading_err, overshoot = self._project(p, final=False)
            run_end_s = float(self.path.s_m[last])
            remaining_run = run_end_s - s - overshoot
            if remaining_run > self.config.goal_tolerance_m:
                break
            if self._run == len(self._runs) - 1:
                self._done = True
                return self._report(p, 0.0, 0.0, s, seg, lateral, heading_err, overshoot)
            # Cusp reached: the next run starts here, in the other gear.
            self._run += 1
            self._segment = self._runs[self._run][0]
            self._localised = True
        self._segment = seg
        self._localised = True
        speed = self._target_speed(s, gear, remaining_run)
        lookahead = float(
            np.clip(
                self.config.lookahead_min_m + self.config.lookahead_time_s * speed,
                self.config.lookahead_min_m,
                self.config.lookahead_max_m,
            )
        )
        target = self._point_at(s + lookahead, first, last, gear)
        curvature = pursuit_curvature(p, target)
        throttle, steer = command_from_motion(gear * speed, curvature, self.spec)
        return self._report(p, throttle, steer, s, seg, lateral, heading_err, overshoot)

    # -- geometry along the path -----------------------------------------------------

    def _project(self, p: np.ndarray, final: bool) -> tuple[float, int, float, float, float]:
        """(s, segment, signed lateral, heading error, overshoot past the run end) of the projection."""
        path = self.path
        first, last, gear = self._runs[-1 if final else self._run]
        if last == first:
            pose = path.poses[last]
            lat = float(world_to_body(pose, p[:2])[1])
            return float(path.s_m[last]), last, lat, wrap_angle(p[2] - pose[2]), 0.0
        lo = max(first, min(self._segment, last - 1))
        if self._localised:
            s_limit = path.s_m[lo] + self.config.search_window_m
            hi = int(np.searchsorted(path.s_m, s_limit, side="right"))
            hi = max(lo + 1, min(hi, last))
        else:
            hi = last
        a = path.poses[lo:hi, :2]
        b = path.poses[lo + 1 : hi + 1, :2]
        ab = b - a
        seg_len2 = np.einsum("ij,ij->i", ab, ab)
        t = np.clip(np.einsum("ij,ij->i", p[:2] - a, ab) / np.maximum(seg_len2, 1e-12), 0.0, 1.0)
        closest = a + t[:, None] * ab
        d2 = np.sum((closest - p[:2]) ** 2, axis=1)
        j = int(np.argmin(d2))
        seg = lo + j
        s = float(path.s_m[seg] + t[j] * math.sqrt(seg_len2[j]))
        ref = path.poses[seg + 1] if t[j] > 0.5 else path.poses[seg]
        lat = float(world_to_body(np.array([*closest[j], ref[2]]), p[:2])[1])
        overshoot = 0.0
        if seg == last - 1 and t[j] >= 1.0:
            # Past the run's end: how far, along the direction of travel there.
            end = path.poses[last]
            overshoot = max(0.0, gear * float(world_to_body(end, p[:2])[0]))
        return s, seg, lat, wrap_angle(p[2] - ref[2]), overshoot

    def _point_at(self, s: float, first: int, last: int, gear: int) -> np.ndarray:
        """The path point at arc length ``s`` within the run; beyond its end, straight on."""
        path = self.path
        end_s = float(path.s_m[last])
        if s >= end_s:
            end = path.poses[last]
            # Extending along the final heading makes the rover line up with it at the goal.
            extra = s - end_s
            return end[:2] + gear * extra * np.array([math.cos(end[2]), math.sin(end[2])])
        i = int(np.searchsorted(path.s_m, s, side="right")) - 1
        i = min(max(i, first), last - 1)
        span = path.s_m[i + 1] - path.s_m[i]
        t = 0.0 if span <= 0 else (s - path.s_m[i]) / span
        return path.poses[i, :2] + t * (path.poses[i + 1, :2] - path.poses[i, :2])

    def _target_speed(self, s: float, gear: int, remaining_run: float) -> float:
        cfg = self.config
        path = self.path
        v = cfg.cruise_speed_mps if gear > 0 else cfg.reverse_speed_mps
        v = min(v, self.spec.max_speed_mps)
        i0 = int(np.searchsorted(path.s_m, s, side="left"))
        i1 = int(np.searchsorted(path.s_m, s + cfg.curvature_preview_m, side="right"))
        if i1 > i0:
            k = float(np.max(np.abs(path.curvatures_1pm[i0:i1])))
            v *= 1.0 - cfg.turn_slowdown * min(1.0, k / self.spec.max_curvature_1pm)
        v = min(v, v * remaining_run / cfg.stop_distance_m)
        return max(v, cfg.min_speed_mps)

    def _report(
        self,
        p: np.ndarray,
        throttle: float,
        steer: float,
        s: float,
        seg: int,
        lateral: float,
        heading_err: float,
        overshoot: float,
    ) -> PursuitCommand:
        remaining = self.path.length_m - s - overshoot
        return PursuitCommand(
            throttle=throttle,
            steer=steer,
            gear=self._runs[self._run][2],
            progress_m=s + overshoot,
            remaining_m=remaining,
            cross_track_m=lateral,
            heading_error_rad=heading_err,
            done=self._done,
            off_path=abs(lateral) > self.config.off_path_m,
        )


# -- waypoint following ---------------------------------------------------------------


@dataclass(frozen=True)
class WaypointCommand:
    throttle: float
    steer: float
    waypoint_index: int
    """Index of the waypoint being driven to (after any advance this step)."""
    laps: int
    backing_off: bool
    retries: int
    done: bool
    events: tuple[str, ...]
    """This step's events: ``waypoint_reached``, ``waypoint_skipped``, ``stall``, ``retry``, ``done``."""


class WaypointFollower:
    """Drives through (x, y) waypoints with pure pursuit, looped or not, backing off when stuck.

    Steering aims at a lookahead point on the leg from the previous waypoint to
    the current one (then onto the next leg), so the rover tracks the legs
    rather than cutting toward each point. A waypoint counts as reached inside
    ``acceptance_radius_m`` or once the rover has passed it along its leg (a
    point inside the turning circle could otherwise be circled forever). After
    ``max_retries`` failed back-offs on one waypoint it is skipped.
    """

    def __init__(
        self,
        waypoints: object,
        spec: RoverSpec | None = None,
        config: WaypointConfig | None = None,
        recovery: StallRecoveryConfig | None = None,
        loop: bool = False,
    ):
        self.waypoints = as_points(waypoints, "waypoints")
        self.waypoints.setflags(write=False)
        self.spec = spec or RoverSpec()
        self.config = config or WaypointConfig()
        self.loop = bool(loop)
        if self.loop and len(self.waypoints) < 2:
            raise ValueError("a looped waypoint list needs at least 2 waypoints")
        self._recovery = StallRecovery(self.spec, recovery)
        self._index = 0
        self._laps = 0
        self._anchor: np.ndarray | None = None  # start of the current leg
        self._done = False

    @property
    def index(self) -> int:
        return self._index

    @property
    def done(self) -> bool:
        return self._done

    def command(self, pose: object, measured_speed_mps: float, dt_s: float) -> WaypointCommand:
        """The command at ``pose`` given the speed measured over the last step."""
        p = as_pose(pose, "pose")
        events: list[str] = []
        if self._anchor is None:
            self._anchor = p[:2].copy()
        if not self._done:
            self._advance(p, events)
        if self._done:
            return WaypointCommand(
                0.0, 0.0, self._index, self._laps, False, self._recovery.retries, True, tuple(events)
            )
        target = self._lookahead_point(p)
        curvature = pursuit_curvature(p, target)
        k_frac = min(1.0, abs(curvature) / self.spec.max_curvature_1pm)
        cfg = self.config
        speed = max(cfg.min_speed_mps, cfg.cruise_speed_mps * (1.0 - cfg.turn_slowdown * k_frac))
        throttle, steer = command_from_motion(speed, curvature, self.spec)
        action = self._recovery.update(throttle, steer, measured_speed_mps, dt_s)
        if action.event is not None:
            events.append(action.event)
        if action.gave_up:
            events.append("waypoint_skipped")
            self._next_waypoint(p, events, reached=False)
            if self._done:
                return WaypointCommand(0.0, 0.0, self._index, self._laps, False, 0, True, tuple(events))
        return WaypointCommand(
            action.throttle,
            action.steer,
            self._index,
            self._laps,
            action.backing_off,
            action.retries,
            False,
            tuple(events),
        )

    def _advance(self, p: np.ndarray, events: list[str]) -> None:
        # Several waypoints can be passed in one step when they are close together.
        for _ in range(len(self.waypoints)):
            wp = self.waypoints[self._index]
            leg = wp - self._anchor
            leg_len = float(np.hypot(*leg))
            dist = float(np.hypot(*(wp - p[:2])))
            passed = leg_len > 1e-9 and float(np.dot(p[:2] - self._anchor, leg)) >= leg_len * leg_len
            if dist > self.config.acceptance_radius_m and not passed:
                return
            events.append("waypoint_reached")
            self._next_waypoint(p, events, reached=True)
            if self._done:
                return

    def _next_waypoint(self, p: np.ndarray, events: list[str], reached: bool) -> None:
        self._anchor = self.waypoints[self._index].copy() if reached else p[:2].copy()
        self._recovery.reset()
        self._index += 1
        if self._index == len(self.waypoints):
            if self.loop:
                self._index = 0
                self._laps += 1
            else:
                self._index = len(self.waypoints) - 1
                self._done = True
                events.append("done")

    def _lookahead_point(self, p: np.ndarray) -> np.ndarray:
        """The point ``lookahead_m`` ahead of the rover's projection on the current leg and beyond."""
        remaining = self.config.lookahead_m
        a = self._anchor
        idx = self._index
        for _ in range(len(self.waypoints) + 1):
            b = self.waypoints[idx]
            leg = b - a
            leg_len = float(np.hypot(*leg))
            if leg_len > 1e-9:
                u = leg / leg_len
                along = float(np.clip(np.dot(p[:2] - a, u), 0.0, leg_len)) if idx == self._index else 0.0
                if along + remaining <= leg_len:
                    return a + (along + remaining) * u
                remaining -= leg_len - along
            nxt = idx + 1
            if nxt == len(self.waypoints):
                if not self.loop:
                    return b  # last waypoint: aim at it
                nxt = 0
            a, idx = b, nxt
        return self.waypoints[self._index]
