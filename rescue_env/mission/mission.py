"""Mission logic: roles, phases, the SOS over comms, the freed test, rewards and events.

Pure logic over sensor outputs, detector estimates and the tow line's status;
it never touches PyBullet (the environment hands it a :class:`MissionInputs`
per control step) and it owns the comms :class:`~rescue_env.mission.comms.Channel`
through which every SOS and position report travels.

Roles (:data:`ROLES`): ``explorer`` (follows its route), ``victim`` (sent an
SOS), ``rescuer`` (answered one). Phases (:data:`PHASES`), per rover:

==============  ==============================================================
``explore``     exploring its route; nothing wrong that anyone knows of
``entrapped``   the formal criterion holds on ground truth but the rover's own
                alarm has not risen yet (only the victim can be in it)
``sos_sent``    the victim's alarm rose and its SOS is out (re-sent every
                ``sos_repeat_s`` until a rescuer answers); no rescuer yet
``approaching`` a rescuer received the SOS and is on its way (both rovers)
``docked``      the claw latched on the victim's tow point; the line is slack
``towing``      the line has carried more than ``tow_tension_threshold_n``
``freed``       the victim passed the freed test; the line is still attached
``resumed``     the line is released; both are back on their routes (roles
                explorer again)
``done``        both made ``resume_progress_m`` of route progress after the
                release: mission success, every agent terminates
``failed``      unrecoverable failure (a flip, the last line broke): every
                agent terminates, ``failure_reason`` says why
==============  ==============================================================

The nearest free rover answers an SOS: when an SOS reaches a free rover that
is the nearest free rover to the victim's reported position (judged on the
rovers' own pose estimates), it becomes the rescuer. A rover already in a
rescue sends no new SOS of its own.

Freed test: the victim is freed once, for ``freed_hold_s`` without a break,
the formal criterion does not hold and it moves under its own wheels: its
true speed exceeds ``freed_speed_mps``, its wheel odometry agrees with its
true motion within ``freed_odometry_tolerance_mps`` (a rover dragged with
locked or spinning wheels does not count), and its own drive command pushes
it the way it moves (a rover dragged by the line rolls its wheels along, so
agreement alone would count it as free while it is still being towed). The rescuer should then release
the line (tow command below -1/3); if it has not after ``release_grace_s`` the
claw opens on its own. The freed victim's route is then re-planned around the
hazard it reported (see :func:`rescue_env.mission.layout.detour_route`).

Rewards (weights in :class:`RewardConfig`), every control step:

* explorer: ``progress_per_m`` x metres of progress along its route;
* rescuer: ``approach_per_m`` x metres its tow point got closer to the
  victim's tow point, ``dock_bonus`` at the latch, ``extrication_bonus`` at
  the freed test, minus ``rescue_time_penalty_per_s`` x seconds until the
  release;
* victim: ``extrication_bonus`` at the freed test;
* everyone: ``success_bonus`` at ``done``; ``-collision_penalty`` for a step
  with a collision, ``-flip_penalty`` for a flip; the rescuer
  ``-line_broken_penalty`` when its line breaks.

Events (this step's list per agent, :data:`EVENTS`): ``entrapped``,
``sos_sent``, ``sos_received``, ``latched``, ``latch_missed``, ``towing``,
``freed``, ``released``, ``resumed``, ``line_broken``, ``collision``,
``flipped``, ``done``, ``failed``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from rescue_env.mission.layout import detour_route

PHASES = (
    "explore",
    "entrapped",
    "sos_sent",
    "approaching",
    "docked",
    "towing",
    "freed",
    "resumed",
    "done",
    "failed",
)
ROLES = ("explorer", "victim", "rescuer")
EVENTS = (
    "entrapped",
    "sos_sent",
    "sos_received",
    "latched",
    "latch_missed",
    "towing",
    "freed",
    "released",
    "resumed",
    "line_broken",
    "collision",
    "flipped",
    "done",
    "failed",
)
PHASE_INDEX = {name: i for i, name in enumerate(PHASES)}
ROLE_INDEX = {name: i for i, name in enumerate(ROLES)}
#: Phases in which a rover takes part in a rescue.
RESCUE_PHASES = ("sos_sent", "approaching", "docked", "towing", "freed")


def _check(value: float, name: str, owner: str, allow_zero: bool = False) -> None:
    ok = math.isfinite(value) and (value >= 0 if allow_zero else value > 0)
    if not ok:
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{owner}.{name} must be finite and {bound}, got {value!r}")


@dataclass(frozen=True)
class MissionRules:
    """Timing and thresholds of the mission logic (SI units in the names)."""

    sos_repeat_s: float = 2.0
    position_broadcast_hz: float = 2.0
    tow_tension_threshold_n: float = 5.0
    freed_speed_mps: float = 0.04
    freed_odometry_tolerance_mps: float = 0.06
    freed_hold_s: float = 1.0
    release_grace_s: float = 5.0
    resume_progress_m: float = 1.0
    waypoint_reached_m: float = 0.6
    hazard_clearance_m: float = 1.4
    #: Distance from the victim's tow point to the rescuer's tow point in the docking goal.
    dock_gap_m: float = 0.12
    #: How long the criterion must stay clear before an undetected "entrapped" rover counts as exploring.
    entrapped_clear_s: float = 1.0
    #: With victim_side="auto", hook the victim's front only when the rescuer is this far ahead of it.
    front_hook_min_ahead_m: float = 1.0

    def __post_init__(self) -> None:
        for name in (
            "sos_repeat_s",
            "position_broadcast_hz",
            "freed_speed_mps",
            "freed_odometry_tolerance_mps",
            "freed_hold_s",
            "resume_progress_m",
            "waypoint_reached_m",
            "hazard_clearance_m",
            "entrapped_clear_s",
        ):
            _check(getattr(self, name), name, "MissionRules")
        for name in ("tow_tension_threshold_n", "release_grace_s", "dock_gap_m", "front_hook_min_ahead_m"):
            _check(getattr(self, name), name, "MissionRules", allow_zero=True)


@dataclass(frozen=True)
class RewardConfig:
    """Reward weights; see the module docstring for when each applies."""

    progress_per_m: float = 1.0
    approach_per_m: float = 1.0
    dock_bonus: float = 5.0
    extrication_bonus: float = 10.0
    success_bonus: float = 20.0
    collision_penalty: float = 0.2
    flip_penalty: float = 20.0
    line_broken_penalty: float = 5.0
    rescue_time_penalty_per_s: float = 0.05

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            _check(getattr(self, name), name, "RewardConfig", allow_zero=True)


@dataclass
class MissionInputs:
    """What the mission reads each control step (arrays over rovers, in agent order).

    Attributes:
        t_s: simulated time at the end of the step.
        alarm: the onboard alarm's state at the last sensor tick.
        alarm_rose: the alarm rose during this step (the SOS trigger).
        entrapped_truth: the formal criterion (ground truth) held at the last tick.
        moving_freely: at every sensor tick of this step the rover moved under
            its own wheels (see :func:`moving_freely`).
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


@dataclass(frozen=True)
class TowStatus:
    latched: bool
    tension_n: float
    events: tuple[str, ...]
    exhausted: bool


@dataclass
class MissionStep:
    """What the mission decided this step."""

    rewards: dict[str, float]
    events: dict[str, list[str]]
    terminated: bool
    failure_reason: str | None
    #: Rescuers whose line the mission opens (release grace expired).
    auto_release: list[str]
    #: New (rescuer, victim, victim tow side) assignments made this step.
    assignments: list[tuple[str, str, str]]


def moving_freely(
    v_assumed: np.ndarray,
    v_true: np.ndarray,
    criterion_true: np.ndarray,
    rules: MissionRules,
    commanded_speed_mps: np.ndarray,
) -> np.ndarray:
    """Per rover: moving under its own wheels now (see the module docstring).

    ``v_assumed`` and ``v_true`` are (N, 3) body-frame linear velocities;
    ``criterion_true`` is (N,) bool (the formal criterion holds);
    ``commanded_speed_mps`` (N,) is the rover's own drive command. Its own
    motors must be driving it the way it moves: a rover dragged by the line
    turns its wheels too, so agreement of odometry and motion alone would
    count a towed rover as free.
    """
    speed_true = np.hypot(v_true[:, 0], v_true[:, 1])
    agree = np.hypot(v_assumed[:, 0] - v_true[:, 0], v_assumed[:, 1] - v_true[:, 1])
    moving = speed_true > rules.freed_speed_mps
    driven = (np.abs(commanded_speed_mps) > rules.freed_speed_mps) & (
        np.sign(commanded_speed_mps) == np.sign(v_true[:, 0])
    )
    return moving & driven & (agree < rules.freed_odometry_tolerance_mps) & ~criterion_true


class RouteTracker:
    """Progress of one rover along a closed loop of waypoints.

    Progress (m) is the path length to the current waypoint minus the straight
    distance left to it; the waypoint advances when the rover comes within
    ``reached_m`` of it, so progress grows steadily while the rover follows the
    loop and shrinks if it drives away from it.
    """

    def __init__(self, waypoints: np.ndarray, reached_m: float) -> None:
        self.set_route(waypoints, 0)
        self.reached_m = reached_m

    def set_route(self, waypoints: np.ndarray, index: int) -> None:
        wp = np.asarray(waypoints, dtype=float)
        if wp.ndim != 2 or wp.shape[1] != 2 or len(wp) < 2 or not np.all(np.isfinite(wp)):
            raise ValueError(f"waypoints must be a finite (M >= 2, 2) array, got shape {wp.shape}")
        self.waypoints = wp
        self.index = int(index) % len(wp)
        self._leg = np.linalg.norm(np.roll(wp, -1, axis=0) - wp, axis=1)  # leg k: wp[k] -> wp[k+1]
        self._legs = self._leg.tolist()
        self._points = wp.tolist()
        self._done_m = getattr(self, "_done_m", 0.0)

    @property
    def current(self) -> np.ndarray:
        return self.waypoints[self.index]

    def _distance(self, xy: np.ndarray) -> float:
        """Straight distance to the current waypoint: ``np.hypot`` of the same differences, on floats."""
        x, y = xy.tolist() if isinstance(xy, np.ndarray) else xy
        wx, wy = self._points[self.index]
        return float(np.hypot(wx - x, wy - y))

    def progress(self, xy: np.ndarray) -> float:
        return self._done_m - self._distance(xy)

    def update(self, xy: np.ndarray) -> None:
        while self._distance(xy) < self.reached_m:
            self._done_m += self._legs[self.index]
            self.index = (self.index + 1) % len(self._points)


@dataclass
class _Rescue:
    victim: int
    rescuer: int | None = None
    side: str = "rear"
    hazard_xy: np.ndarray | None = None
    freed_for_s: float = 0.0
    freed_t_s: float | None = None
    released_t_s: float | None = None
    progress_at_release: dict[int, float] = field(default_factory=dict)
    last_sos_t_s: float = -math.inf
    towing: bool = False


class Mission:
    """Roles, phases and rewards for N rovers; see the module docstring.

    Args:
        agents: agent names in index order.
        routes: per rover, its closed loop of waypoints (M, 2).
        channel: the comms channel (reset by :meth:`reset` owners).
        tow_points_x_m: x of the front and rear tow points in the body frame
            (tow points are taken on the centre line for the docking geometry).
        rescuer_side: which tow point of a rescuer carries the claw.
        victim_side: "front", "rear" or "auto" (the rear, the way the victim came, unless
            the rescuer is ``front_hook_min_ahead_m`` ahead of it when it answers).
        control_dt_s: control period.
    """

    def __init__(
        self,
        agents: tuple[str, ...],
        routes: tuple[np.ndarray, ...],
        channel,
        rules: MissionRules,
        rewards: RewardConfig,
        tow_points_x_m: tuple[float, float],
        rescuer_side: str,
        victim_side: str,
        control_dt_s: float,
    ) -> None:
        if len(routes) != len(agents):
            raise ValueError(f"need one route per agent ({len(agents)}), got {len(routes)}")
        self.agents = tuple(agents)
        self.n = len(agents)
        self.channel = channel
        self.rules = rules
        self.reward_config = rewards
        self.tow_x = {"front": float(tow_points_x_m[0]), "rear": float(tow_points_x_m[1])}
        self.rescuer_side = rescuer_side
        self.victim_side = victim_side
        self.dt = float(control_dt_s)
        self._index = {a: i for i, a in enumerate(self.agents)}
        self._base_routes = tuple(np.asarray(r, dtype=float) for r in routes)
        self.reset(routes)

    # -- state ------------------------------------------------------------------------------------

    def reset(self, routes: tuple[np.ndarray, ...] | None = None) -> None:
        if routes is not None:
            self._base_routes = tuple(np.asarray(r, dtype=float) for r in routes)
        self.routes = [RouteTracker(r, self.rules.waypoint_reached_m) for r in self._base_routes]
        self.phase = ["explore"] * self.n
        self.role = ["explorer"] * self.n
        self.sos_received = [False] * self.n
        #: per receiver, per sender: (sent time, reported pose (3,))
        self.heard: list[dict[int, tuple[float, np.ndarray]]] = [{} for _ in range(self.n)]
        self.rescues: dict[int, _Rescue] = {}  # by victim index
        self._rescue_of: dict[int, _Rescue] = {}  # by rescuer index
        self.failure_reason: str | None = None
        self.finished = False
        self._last_position_t = -math.inf
        self._approach_dist: dict[int, float] = {}
        self._progress = [0.0] * self.n
        self._own_est: dict[int, np.ndarray] = {}
        self._truth_clear_s = [math.inf] * self.n
        self._started = False

    def peer_of(self, i: int) -> int | None:
        """The victim for a rescuer, the rescuer for a victim, else the nearest rover heard from."""
        rescue = self._rescue_of.get(i)
        if rescue is not None:
            return rescue.victim
        rescue = self.rescues.get(i)
        if rescue is not None and rescue.rescuer is not None:
            return rescue.rescuer
        heard = self.heard[i]
        if not heard:
            return None
        own = self._own_est.get(i)
        if own is None:
            return min(heard)
        return min(heard, key=lambda j: (float(np.hypot(*(heard[j][1][:2] - own[:2]))), j))

    def rescue_for_rescuer(self, i: int) -> _Rescue | None:
        return self._rescue_of.get(i)

    def rescue_for_victim(self, i: int) -> _Rescue | None:
        return self.rescues.get(i)

    def waypoint(self, i: int) -> np.ndarray:
        """The world (x, y) the rover should head for: the docking goal for a rescuer, else its route."""
        rescue = self._rescue_of.get(i)
        if rescue is not None and self.phase[i] in ("approaching", "docked", "towing"):
            goal = self.docking_goal(rescue)
            if goal is not None:
                return goal[:2]
        return self.routes[i].current.copy()

    def docking_goal(self, rescue: _Rescue) -> np.ndarray | None:
        """Rescuer centre pose (x, y, yaw) that puts its claw ``dock_gap_m`` from the victim's
        tow point, from the victim's last reported pose as the rescuer heard it."""
        heard = self.heard[rescue.rescuer].get(rescue.victim) if rescue.rescuer is not None else None
        if heard is None:
            return None
        return docking_goal_pose(heard[1], rescue.side, self.rescuer_side, self.tow_x, self.rules.dock_gap_m)

    # -- one control step -------------------------------------------------------------------------

    def step(self, inp: MissionInputs) -> MissionStep:
        rw = self.reward_config
        rules = self.rules
        t = inp.t_s
        self._own_est = {i: inp.est_pose[i] for i in range(self.n)}
        rewards = [0.0] * self.n
        events: list[list[str]] = [[] for _ in range(self.n)]
        auto_release: list[str] = []
        assignments: list[tuple[str, str, str]] = []
        true_positions = {a: inp.true_pose[i, :2] for i, a in enumerate(self.agents)}

        if not self._started:
            for i in range(self.n):
                self.routes[i].update(inp.true_pose[i, :2])
                self._progress[i] = self.routes[i].progress(inp.true_pose[i, :2])
            self._started = True

        # Position reports and (re-)sent SOS go out first, then whatever is due arrives.
        if t - self._last_position_t >= 1.0 / rules.position_broadcast_hz - 1e-9:
            self._last_position_t = t
            for i in range(self.n):
                self._send(t, i, "position", inp)
        for i in range(self.n):
            if inp.alarm_rose[i] and self.phase[i] in ("explore", "entrapped", "resumed"):
                self._end_resumed_rescues_of(i)
                self.rescues[i] = _Rescue(victim=i, hazard_xy=inp.est_pose[i, :2].copy())
                self.role[i] = "victim"
                self.phase[i] = "sos_sent"
            rescue = self.rescues.get(i)
            if rescue is not None and rescue.rescuer is None:
                if t - rescue.last_sos_t_s >= rules.sos_repeat_s - 1e-9:
                    rescue.last_sos_t_s = t
                    self._send(t, i, "sos", inp)
                    events[i].append("sos_sent")
        for msg in self.channel.deliver(t, true_positions):
            r, s = self._index[msg.recipient], self._index[msg.sender]
            pose = np.asarray(msg.payload["pose"], dtype=float)
            self.heard[r][s] = (float(msg.sent_t_s), pose)
            if msg.kind == "sos":
                assignment = self._maybe_assign(r, s, inp)
                if assignment is not None:
                    assignments.append(assignment)
                    events[r].append("sos_received")

        # Ground truth phases that need no message. The criterion flickers while a stuck rover
        # rocks, so "entrapped" ends only after it has been clear for entrapped_clear_s.
        for i in range(self.n):
            if inp.entrapped_truth[i]:
                self._truth_clear_s[i] = 0.0
            else:
                self._truth_clear_s[i] += self.dt
            if self.phase[i] == "explore" and inp.entrapped_truth[i] and not inp.alarm[i]:
                self.phase[i] = "entrapped"
                events[i].append("entrapped")
            elif self.phase[i] == "entrapped" and self._truth_clear_s[i] >= rules.entrapped_clear_s - 1e-9:
                self.phase[i] = "explore"

        # Tow line and freed test, per rescue.
        for v, rescue in list(self.rescues.items()):
            r = rescue.rescuer
            status = self._tow_status(inp, r)
            if r is not None and status is not None:
                for ev in status.events:
                    events[r].append(ev)
                    if ev in ("latched", "released", "line_broken"):
                        events[v].append(ev)
                if "line_broken" in status.events:
                    rewards[r] -= rw.line_broken_penalty
                if status.exhausted and self.phase[v] not in ("freed", "resumed"):
                    self._fail(
                        f"line_broken: the last tow line of {self.agents[r]} broke "
                        f"while {self.agents[v]} was still entrapped"
                    )
                if "latched" in status.events and self.phase[v] in ("approaching", "docked", "towing"):
                    rewards[r] += rw.dock_bonus
                    self._set_pair(rescue, "docked")
                if (
                    status.latched
                    and self.phase[v] == "docked"
                    and status.tension_n > rules.tow_tension_threshold_n
                ):
                    self._set_pair(rescue, "towing")
                    events[r].append("towing")
                    events[v].append("towing")
                if not status.latched and self.phase[v] in ("docked", "towing"):
                    self._set_pair(rescue, "approaching")
            # Freed test: self-rescue counts too.
            if self.phase[v] in ("sos_sent", "approaching", "docked", "towing"):
                ok = bool(inp.moving_freely[v]) and not bool(inp.entrapped_truth[v])
                rescue.freed_for_s = rescue.freed_for_s + self.dt if ok else 0.0
                if rescue.freed_for_s >= rules.freed_hold_s - 1e-9:
                    rescue.freed_t_s = t
                    self._set_pair(rescue, "freed")
                    events[v].append("freed")
                    rewards[v] += rw.extrication_bonus
                    if r is not None:
                        events[r].append("freed")
                        rewards[r] += rw.extrication_bonus
            if self.phase[v] == "freed":
                latched = status is not None and status.latched
                if not latched:
                    self._resume(rescue, t, inp, events)
                elif t - rescue.freed_t_s >= rules.release_grace_s - 1e-9:
                    auto_release.append(self.agents[r])
            if r is not None and self.phase[r] in ("approaching", "docked", "towing", "freed"):
                rewards[r] -= rw.rescue_time_penalty_per_s * self.dt
                d = self._claw_distance(rescue, inp)
                prev = self._approach_dist.get(r, d)
                rewards[r] += rw.approach_per_m * (prev - d)
                self._approach_dist[r] = d

        # Route progress for explorers (and rovers resumed after a rescue).
        for i in range(self.n):
            xy = inp.true_pose[i, :2]
            self.routes[i].update(xy)
            p = self.routes[i].progress(xy)
            if self.role[i] == "explorer":
                rewards[i] += rw.progress_per_m * (p - self._progress[i])
            self._progress[i] = p

        # Resumed rescues finish once both made progress.
        for v, rescue in list(self.rescues.items()):
            if self.phase[v] != "resumed":
                continue
            pair = [v] + ([rescue.rescuer] if rescue.rescuer is not None else [])
            if all(
                self._progress[i] - rescue.progress_at_release[i] >= rules.resume_progress_m for i in pair
            ):
                for i in pair:
                    self.phase[i] = "done"
                    self.role[i] = "explorer"
                del self.rescues[v]
                if rescue.rescuer is not None:
                    self._rescue_of.pop(rescue.rescuer, None)
                self.finished = True

        for i in range(self.n):
            if inp.collided[i]:
                events[i].append("collision")
                rewards[i] -= rw.collision_penalty
            if inp.flipped[i]:
                events[i].append("flipped")
                rewards[i] -= rw.flip_penalty
                self._fail(f"flipped: {self.agents[i]} turned over")

        if self.finished and self.failure_reason is None:
            for i in range(self.n):
                self.phase[i] = "done"
                events[i].append("done")
                rewards[i] += rw.success_bonus
        elif self.failure_reason is not None:
            for i in range(self.n):
                self.phase[i] = "failed"
                events[i].append("failed")

        return MissionStep(
            rewards={a: float(rewards[i]) for i, a in enumerate(self.agents)},
            events={a: events[i] for i, a in enumerate(self.agents)},
            terminated=self.finished or self.failure_reason is not None,
            failure_reason=self.failure_reason,
            auto_release=auto_release,
            assignments=assignments,
        )

    def truncation_reason(self) -> str | None:
        """Why an episode cut off at ``max_cycles`` counts as a failed rescue, if it does."""
        if self.failure_reason is not None:
            return self.failure_reason
        for v in self.rescues:
            if self.phase[v] in ("entrapped", "sos_sent", "approaching", "docked", "towing"):
                return f"max_cycles: {self.agents[v]} still entrapped (phase {self.phase[v]})"
            if self.phase[v] in ("freed", "resumed"):
                return f"max_cycles: rescue of {self.agents[v]} not completed (phase {self.phase[v]})"
        for i in range(self.n):
            if self.phase[i] == "entrapped":
                return f"max_cycles: {self.agents[i]} entrapped and never detected"
        return None

    # -- helpers ----------------------------------------------------------------------------------

    def _send(self, t: float, i: int, kind: str, inp: MissionInputs) -> None:
        self.channel.send(
            t,
            self.agents[i],
            kind,
            {"pose": tuple(float(v) for v in inp.est_pose[i])},
            inp.true_pose[i, :2],
            inp.est_pose[i, :2],
        )

    def _maybe_assign(self, r: int, v: int, inp: MissionInputs) -> tuple[str, str, str] | None:
        rescue = self.rescues.get(v)
        if rescue is None or rescue.rescuer is not None or not self._is_free(r):
            return None
        victim_xy = self.heard[r][v][1][:2]
        free = [i for i in range(self.n) if i != v and self._is_free(i)]
        nearest = min(free, key=lambda i: (float(np.hypot(*(inp.est_pose[i, :2] - victim_xy))), i))
        if nearest != r:
            return None
        rescue.rescuer = r
        rescue.side = self._victim_side(self.heard[r][v][1], inp.est_pose[r])
        self._rescue_of[r] = rescue
        self.role[r] = "rescuer"
        self.sos_received[r] = True
        self._set_pair(rescue, "approaching")
        return self.agents[r], self.agents[v], rescue.side

    def _is_free(self, i: int) -> bool:
        return self.role[i] == "explorer" and self.phase[i] in ("explore", "resumed")

    def _victim_side(self, victim_pose: np.ndarray, rescuer_pose: np.ndarray) -> str:
        if self.victim_side != "auto":
            return self.victim_side
        heading = np.array([math.cos(victim_pose[2]), math.sin(victim_pose[2])])
        ahead = float(heading @ (rescuer_pose[:2] - victim_pose[:2]))
        # A hazard lies ahead of the victim (it drove onto it), so the rear hook, the way back out,
        # is the default unless the rescuer is clearly ahead already.
        return "front" if ahead > self.rules.front_hook_min_ahead_m else "rear"

    def _tow_status(self, inp: MissionInputs, r: int | None) -> TowStatus | None:
        if r is None:
            return None
        return inp.tow.get(self.agents[r])

    def _claw_distance(self, rescue: _Rescue, inp: MissionInputs) -> float:
        r, v = rescue.rescuer, rescue.victim
        a = tow_point_xy(inp.true_pose[r], self.tow_x[self.rescuer_side])
        b = tow_point_xy(inp.true_pose[v], self.tow_x[rescue.side])
        return float(np.hypot(*(a - b)))

    def _set_pair(self, rescue: _Rescue, phase: str) -> None:
        self.phase[rescue.victim] = phase
        if rescue.rescuer is not None:
            self.phase[rescue.rescuer] = phase

    def _resume(self, rescue: _Rescue, t: float, inp: MissionInputs, events: list[list[str]]) -> None:
        rescue.released_t_s = t
        pair = [rescue.victim] + ([rescue.rescuer] if rescue.rescuer is not None else [])
        v = rescue.victim
        # Send the freed victim around the hazard it reported instead of back onto it.
        tracker = self.routes[v]
        new_route, new_index = detour_with_index(
            tracker.waypoints, tracker.index, rescue.hazard_xy, self.rules.hazard_clearance_m
        )
        tracker.set_route(new_route, new_index)
        for i in pair:
            self.phase[i] = "resumed"
            self.role[i] = "explorer"
            events[i].append("resumed")
            xy = inp.true_pose[i, :2]
            self.routes[i].update(xy)
            self._progress[i] = self.routes[i].progress(xy)
            rescue.progress_at_release[i] = self._progress[i]
            self._approach_dist.pop(i, None)

    def _end_resumed_rescues_of(self, i: int) -> None:
        """Drop the resumed rescues rover ``i`` is part of, as it raises an SOS of its own.

        Until both rovers of a resumed rescue made ``resume_progress_m``, the rescue stays on the
        books. If its rescuer gets stuck meanwhile, its new rescue takes the pair over: the old one
        would otherwise go on judging the old victim (now a free rover, possibly the new rescuer)
        and "free" and resume the stuck rover with the new rescue's bookkeeping unset. If its
        victim gets stuck again, the new rescue replaces the old one in :attr:`rescues`, and the
        old rescuer is unlinked: it would otherwise keep its tow and docking observations and its
        rig on a finished rescue, and never count as done.
        """
        old = self._rescue_of.pop(i, None)
        if old is not None and self.rescues.get(old.victim) is old:
            del self.rescues[old.victim]
        old = self.rescues.get(i)
        if old is not None and old.rescuer is not None and self._rescue_of.get(old.rescuer) is old:
            del self._rescue_of[old.rescuer]

    def _fail(self, reason: str) -> None:
        if self.failure_reason is None:
            self.failure_reason = reason


def tow_point_xy(pose: np.ndarray, x_body_m: float) -> np.ndarray:
    """World (x, y) of a tow point at ``x_body_m`` on the centre line of a rover at ``pose``."""
    return np.array([pose[0] + x_body_m * math.cos(pose[2]), pose[1] + x_body_m * math.sin(pose[2])])


def docking_goal_pose(
    victim_pose: np.ndarray,
    victim_side: str,
    rescuer_side: str,
    tow_x: dict[str, float],
    gap_m: float,
) -> np.ndarray:
    """Rescuer centre (x, y, yaw) with its claw ``gap_m`` out from the victim's tow point,
    both tow points facing each other."""
    vx, vy, vyaw = (float(v) for v in victim_pose[:3])
    hook = tow_point_xy(victim_pose, tow_x[victim_side])
    out_yaw = vyaw if victim_side == "front" else vyaw + math.pi  # outward through the hook
    out = np.array([math.cos(out_yaw), math.sin(out_yaw)])
    claw = hook + gap_m * out
    # The rescuer's claw axis points back at the victim: rear claw -> rescuer faces along `out`.
    yaw = out_yaw if rescuer_side == "rear" else out_yaw + math.pi
    centre = claw - tow_x[rescuer_side] * np.array([math.cos(yaw), math.sin(yaw)])
    return np.array([centre[0], centre[1], math.atan2(math.sin(yaw), math.cos(yaw))])


def detour_with_index(
    route: np.ndarray, index: int, hazard_xy: np.ndarray | None, clearance_m: float
) -> tuple[np.ndarray, int]:
    """:func:`detour_route` plus the index of the waypoint to head for next.

    The rover was heading for ``route[index]`` along the leg from the previous
    waypoint; it now heads for the first new waypoint after that leg's start,
    a side-step when one was inserted there.
    """
    if hazard_xy is None:
        return route, index
    new, starts = detour_route(route, hazard_xy, clearance_m)
    prev = (index - 1) % len(route)
    return new, int((starts[prev] + 1) % len(new))
