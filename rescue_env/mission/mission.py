"""The mission's state machine: roles and phases of N rovers, the SOS over comms, rescues, rewards.

Pure logic over sensor outputs, detector estimates and the tow line's status;
it never touches PyBullet (the environment hands it a
:class:`~rescue_env.mission.step_io.MissionInputs` per control step) and it
owns the comms :class:`~rescue_env.mission.comms.Channel` through which every
SOS and position report travels. Roles, phases and events are the enums of
:mod:`rescue_env.mission.phases`; timing, thresholds and reward weights are in
:mod:`rescue_env.mission.rules`.

A control step runs these stages, in this order:

1. **broadcast**: every ``1 / position_broadcast_hz`` each rover reports its
   own pose estimate; a rover whose alarm rose and that is not in a rescue
   (phase ``explore``, ``entrapped`` or ``resumed``) becomes a victim and
   opens a rescue, and so does a rescuer stuck on its way (it hands its
   rescue back, :mod:`rescue_env.mission.handover`); a victim
   without a rescuer (re-)sends its SOS every ``sos_repeat_s``.
2. **deliver**: the messages due arrive; an SOS that reaches the nearest free
   rover to the victim's reported position (judged on the rovers' own pose
   estimates) makes it the rescuer (both rovers ``approaching``). A rover of a
   resumed rescue is free again once that rescue is done (stage 6).
3. **ground truth**: an exploring rover whose formal criterion holds while its
   alarm is down is ``entrapped``; it explores again once the criterion has
   been clear for ``entrapped_clear_s`` (the criterion flickers while a stuck
   rover rocks).
4. **rescues**, each in turn: its tow line (latch -> ``docked``, tension above
   ``tow_tension_threshold_n`` -> ``towing``, unlatched -> ``approaching``, the
   last line broken or the claw slipped off ``max_claw_slips`` times before the
   victim was freed -> failure; misses, stalls, hook switches: :mod:`.recovery`); the freed test
   (``freed_hold_s`` of free motion without the criterion, see
   :func:`~rescue_env.mission.rules.moving_freely`; self-rescue counts too);
   once freed, the release (the rescuer opens the claw; after
   ``release_grace_s`` the mission opens it) and the resume: both rovers back
   on their routes, the victim's re-planned around the hazard it reported;
   the rescuer's time penalty and approach reward.
5. **route progress** rewards for explorers (rovers resumed after a rescue too).
6. **finish**: a resumed rescue is done once both rovers made
   ``resume_progress_m`` of route progress after the release; they explore
   again (and may answer the next SOS) until the mission is over.
7. **mishaps**: collisions and flips (a flip fails the mission).
8. **end**: ``done`` for everyone once the rescue of every expected victim
   (``victims``; without any, the first rescue) is done, or ``failed`` with
   ``failure_reason`` saying why.

A rover already in a rescue sends no new SOS of its own, but for a rescuer
stuck on its way (stage 1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from rescue_env.mission.assignment import nearest_pairs
from rescue_env.mission.comms import Channel
from rescue_env.mission.docking import docking_goal_pose, hook_side, tow_gap_m
from rescue_env.mission.handover import RescueHandovers
from rescue_env.mission.phases import Event, MessageKind, Phase, Role
from rescue_env.mission.recovery import RescueAttempts, other_side, timeout_reason
from rescue_env.mission.routes import RouteTracker, detour_with_index
from rescue_env.mission.rules import MissionRules, RewardConfig
from rescue_env.mission.step_io import MissionInputs, MissionStep, TowStatus

__all__ = ["Mission", "Rescue"]

# Times are sums like k * 0.1: a hair early counts as on time.
_EPS_S = 1e-9

#: A rover in one of these phases is not in a rescue: its alarm opens a new one.
_SOS_FROM = (Phase.EXPLORE, Phase.ENTRAPPED, Phase.RESUMED)
#: The victim still needs freeing: the freed test runs.
_AWAITING_FREEDOM = (Phase.SOS_SENT, Phase.APPROACHING, Phase.DOCKED, Phase.TOWING)
#: The rescuer is on its way to the victim or attached to it; it docks on a latch.
_AT_THE_VICTIM = (Phase.APPROACHING, Phase.DOCKED, Phase.TOWING)
#: The line holds the victim.
_ATTACHED = (Phase.DOCKED, Phase.TOWING)
#: The rescuer pays the rescue's time until the release.
_ON_DUTY = (Phase.APPROACHING, Phase.DOCKED, Phase.TOWING, Phase.FREED)
#: The victim is off the hazard.
_OUT = (Phase.FREED, Phase.RESUMED)
#: Tow line events the victim sees too.
_SHARED_LINE_EVENTS = (Event.LATCHED, Event.RELEASED, Event.LINE_BROKEN, Event.CLAW_SLIPPED)


@dataclass
class Rescue:
    """The mission's record of one rescue (rover indices; times in s, positions in world m).

    Attributes:
        victim: the rover that sent the SOS.
        rescuer: the rover that answered it, ``None`` until one does.
        side: the victim's tow point the rescuer hooks (``"front"`` or ``"rear"``).
        hazard_xy: where the victim reported itself stuck; its new route avoids it.
        freed_for_s: how long the victim has moved freely without a break.
        freed_t_s, released_t_s: when it passed the freed test, when the line opened.
        progress_at_release: per rover of the pair, its route progress (m) at the release.
        last_sos_t_s: when the victim last sent its SOS.
        claw_slips: how often the rescuer's claw slipped off the victim's hook.
        attempts: missed dockings, stalled tows and hook switches
            (:mod:`rescue_env.mission.recovery`).
    """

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
    claw_slips: int = 0
    attempts: RescueAttempts = field(default_factory=RescueAttempts)

    @property
    def pair(self) -> list[int]:
        """The victim, then the rescuer if there is one."""
        return [self.victim] + ([self.rescuer] if self.rescuer is not None else [])


@dataclass
class _StepOutcome:
    """What one step decides, per rover index, as the stages build it."""

    rewards: list[float]
    events: list[list[Event]]
    auto_release: list[str] = field(default_factory=list)
    assignments: list[tuple[str, str, str]] = field(default_factory=list)
    hook_switches: list[tuple[str, str, str]] = field(default_factory=list)

    @classmethod
    def empty(cls, n: int) -> _StepOutcome:
        return cls(rewards=[0.0] * n, events=[[] for _ in range(n)])


class Mission(RescueHandovers[Rescue]):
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
        victims: the rovers the mission ends with once each was rescued (the layout's victims);
            empty = the first rescue done ends it.

    Per rover ``i``, :attr:`phase` ``[i]`` is a :class:`Phase` and :attr:`role`
    ``[i]`` a :class:`Role`; :attr:`failure_reason` is ``None`` or a plain string.
    """

    def __init__(
        self,
        agents: tuple[str, ...],
        routes: tuple[np.ndarray, ...],
        channel: Channel,
        rules: MissionRules,
        rewards: RewardConfig,
        tow_points_x_m: tuple[float, float],
        rescuer_side: str,
        victim_side: str,
        control_dt_s: float,
        victims: tuple[str, ...] = (),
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
        unknown = [v for v in victims if v not in self._index]
        if unknown:
            raise ValueError(f"Mission victims must be among {self.agents}, got {tuple(victims)!r}")
        self._victims = frozenset(self._index[v] for v in victims)
        designated = rules.designated_rescuer
        if designated is not None and designated not in self._index:
            raise ValueError(
                f"MissionRules.designated_rescuer must be one of {self.agents}, got {designated!r}"
            )
        self._designated = None if designated is None else self._index[designated]
        self._base_routes = tuple(np.asarray(r, dtype=float) for r in routes)
        self.reset(routes)

    # -- state ------------------------------------------------------------------------------------

    def reset(self, routes: tuple[np.ndarray, ...] | None = None) -> None:
        if routes is not None:
            self._base_routes = tuple(np.asarray(r, dtype=float) for r in routes)
        self.routes = [RouteTracker(r, self.rules.waypoint_reached_m) for r in self._base_routes]
        self.phase: list[Phase] = [Phase.EXPLORE] * self.n
        self.role: list[Role] = [Role.EXPLORER] * self.n
        self.sos_received = [False] * self.n
        #: per receiver, per sender: (sent time, reported pose (3,))
        self.heard: list[dict[int, tuple[float, np.ndarray]]] = [{} for _ in range(self.n)]
        self.rescues: dict[int, Rescue] = {}  # by victim index
        self._rescue_of: dict[int, Rescue] = {}  # by rescuer index
        self.failure_reason: str | None = None
        self.finished = False
        #: Victims whose rescue is done (rover indices).
        self.rescued: set[int] = set()
        self._last_position_t = -math.inf
        self._approach_dist: dict[int, float] = {}
        self._progress = [0.0] * self.n
        self._own_est: dict[int, np.ndarray] = {}
        self._truth_clear_s = [math.inf] * self.n
        self._collided_t_s = [-math.inf] * self.n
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
        if len(heard) == 1:
            return next(iter(heard))  # the nearest of one
        return min(heard, key=lambda j: (float(np.hypot(*(heard[j][1][:2] - own[:2]))), j))

    def rescue_for_rescuer(self, i: int) -> Rescue | None:
        return self._rescue_of.get(i)

    def rescue_for_victim(self, i: int) -> Rescue | None:
        return self.rescues.get(i)

    def waypoint(self, i: int) -> np.ndarray:
        """The world (x, y) the rover should head for: the docking goal for a rescuer, else its route."""
        rescue = self._rescue_of.get(i)
        if rescue is not None and self.phase[i] in _AT_THE_VICTIM:
            goal = self.docking_goal(rescue)
            if goal is not None:
                return goal[:2]
        return self.routes[i].current.copy()

    def docking_goal(self, rescue: Rescue) -> np.ndarray | None:
        """Rescuer centre pose (x, y, yaw) that puts its claw ``dock_gap_m`` from the victim's
        tow point, from the victim's last reported pose as the rescuer heard it."""
        heard = self.heard[rescue.rescuer].get(rescue.victim) if rescue.rescuer is not None else None
        if heard is None:
            return None
        return docking_goal_pose(heard[1], rescue.side, self.rescuer_side, self.tow_x, self.rules.dock_gap_m)

    def truncation_reason(self) -> str | None:
        """Why an episode cut off at ``max_cycles`` counts as a failed rescue, if it does."""
        if self.failure_reason is not None:
            return self.failure_reason
        for v, rescue in self.rescues.items():
            if self.phase[v] in (Phase.ENTRAPPED, *_AWAITING_FREEDOM, *_OUT):
                return timeout_reason(self.agents[v], self.phase[v], rescue.attempts)
        for i in range(self.n):
            if self.phase[i] == Phase.ENTRAPPED:
                return timeout_reason(self.agents[i], Phase.ENTRAPPED, None)
        for v in sorted(self._victims - self.rescued):
            # e.g. a yawed ridge the victim drove past: no rescue failed, yet the mission is unfinished
            return f"victim_not_entrapped: max_cycles reached with {self.agents[v]} free and never rescued"
        return None

    # -- one control step -------------------------------------------------------------------------

    def step(self, inp: MissionInputs) -> MissionStep:
        """Advance the mission by one control step ending at ``inp.t_s``; the stages are in the module
        docstring, in order."""
        self._own_est = {i: inp.est_pose[i] for i in range(self.n)}
        out = _StepOutcome.empty(self.n)
        if not self._started:
            self._start_routes(inp)
        self._broadcast(inp, out)
        self._deliver(inp, out)
        self._update_truth_phases(inp, out)
        for rescue in list(self.rescues.values()):
            self._tend_rescue(rescue, inp, out)
        self._reward_route_progress(inp, out)
        self._finish_resumed_rescues()
        self._record_mishaps(inp, out)
        self._end_if_over(out)
        return MissionStep(
            rewards={a: float(out.rewards[i]) for i, a in enumerate(self.agents)},
            events={a: out.events[i] for i, a in enumerate(self.agents)},
            terminated=self.finished or self.failure_reason is not None,
            failure_reason=self.failure_reason,
            auto_release=out.auto_release,
            assignments=out.assignments,
            hook_switches=out.hook_switches,
        )

    # -- the stages, in the order step() runs them ----------------------------------------------

    def _start_routes(self, inp: MissionInputs) -> None:
        """Route progress starts from where each rover stands at its first step."""
        for i in range(self.n):
            self._progress[i] = self.routes[i].advance(inp.true_pose[i, :2])
        self._started = True

    def _broadcast(self, inp: MissionInputs, out: _StepOutcome) -> None:
        """Position reports and (re-)sent SOS go out before anything due arrives."""
        t = inp.t_s
        if t - self._last_position_t >= 1.0 / self.rules.position_broadcast_hz - _EPS_S:
            self._last_position_t = t
            for i in range(self.n):
                self._send(t, i, MessageKind.POSITION, inp)
        for i in range(self.n):
            if inp.collided[i]:
                self._collided_t_s[i] = inp.t_s
            if inp.alarm_rose[i] and self._stuck_on_the_way(i, inp):
                self._hand_back(i)
            if inp.alarm_rose[i] and self.phase[i] in _SOS_FROM:
                self._open_rescue(i, inp)
            rescue = self.rescues.get(i)
            if (
                rescue is not None
                and rescue.rescuer is None
                and t - rescue.last_sos_t_s >= self.rules.sos_repeat_s - _EPS_S
            ):
                rescue.last_sos_t_s = t
                self._send(t, i, MessageKind.SOS, inp)
                out.events[i].append(Event.SOS_SENT)

    def _deliver(self, inp: MissionInputs, out: _StepOutcome) -> None:
        """Every message due arrives; an SOS may assign a rescuer."""
        true_positions = {a: inp.true_pose[i, :2] for i, a in enumerate(self.agents)}
        for msg in self.channel.deliver(inp.t_s, true_positions):
            r, s = self._index[msg.recipient], self._index[msg.sender]
            pose = np.asarray(msg.payload["pose"], dtype=float)
            self.heard[r][s] = (float(msg.sent_t_s), pose)
            if msg.kind == MessageKind.SOS:
                assignment = self._maybe_assign(r, s, inp)
                if assignment is not None:
                    out.assignments.append(assignment)
                    out.events[r].append(Event.SOS_RECEIVED)

    def _update_truth_phases(self, inp: MissionInputs, out: _StepOutcome) -> None:
        """``explore`` <-> ``entrapped`` on ground truth; the way back waits ``entrapped_clear_s``."""
        for i in range(self.n):
            if inp.entrapped_truth[i]:
                self._truth_clear_s[i] = 0.0
            else:
                self._truth_clear_s[i] += self.dt
            if self.phase[i] == Phase.EXPLORE and inp.entrapped_truth[i] and not inp.alarm[i]:
                self.phase[i] = Phase.ENTRAPPED
                out.events[i].append(Event.ENTRAPPED)
            elif (
                self.phase[i] == Phase.ENTRAPPED
                and self._truth_clear_s[i] >= self.rules.entrapped_clear_s - _EPS_S
            ):
                self.phase[i] = Phase.EXPLORE

    def _tend_rescue(self, rescue: Rescue, inp: MissionInputs, out: _StepOutcome) -> None:
        """One rescue's tow line, freed test, release and the rescuer's running costs."""
        v, r = rescue.victim, rescue.rescuer
        status = self._tow_status(inp, r)
        if r is not None and status is not None:
            self._follow_tow_line(rescue, r, status, out)
            self._follow_attempts(rescue, r, status, inp, out)
        if self.phase[v] in _AWAITING_FREEDOM:
            self._test_freed(rescue, inp, out)
        if self.phase[v] == Phase.FREED:
            self._release_freed(rescue, status, inp, out)
        if r is not None and self.phase[r] in _ON_DUTY:
            self._charge_rescuer(rescue, r, inp, out)

    def _follow_tow_line(self, rescue: Rescue, r: int, status: TowStatus, out: _StepOutcome) -> None:
        """The pair's phase follows the rescuer's line: latched, pulling, unlatched, broken."""
        v, rw = rescue.victim, self.reward_config
        for name in status.events:
            event = Event(name)
            out.events[r].append(event)
            if event in _SHARED_LINE_EVENTS:
                out.events[v].append(event)
        if Event.LINE_BROKEN in status.events:
            out.rewards[r] -= rw.line_broken_penalty
        if status.exhausted and self.phase[v] not in _OUT:
            self._fail(
                f"line_broken: the last tow line of {self.agents[r]} broke "
                f"while {self.agents[v]} was still entrapped"
            )
        rescue.claw_slips += status.events.count(Event.CLAW_SLIPPED)
        if rescue.claw_slips >= self.rules.max_claw_slips and self.phase[v] not in _OUT:
            self._fail(
                f"claw_slipped: the claw of {self.agents[r]} slipped off {self.agents[v]} "
                f"{rescue.claw_slips} times while {self.agents[v]} was still entrapped"
            )
        if Event.LATCHED in status.events and self.phase[v] in _AT_THE_VICTIM:
            out.rewards[r] += rw.dock_bonus
            self._set_pair(rescue, Phase.DOCKED)
        if (
            status.latched
            and self.phase[v] == Phase.DOCKED
            and status.tension_n > self.rules.tow_tension_threshold_n
        ):
            self._set_pair(rescue, Phase.TOWING)
            out.events[r].append(Event.TOWING)
            out.events[v].append(Event.TOWING)
        if not status.latched and self.phase[v] in _ATTACHED:
            self._set_pair(rescue, Phase.APPROACHING)

    def _follow_attempts(
        self, rescue: Rescue, r: int, status: TowStatus, inp: MissionInputs, out: _StepOutcome
    ) -> None:
        """Missed dockings, stalled tows, hook switches and their bounds (:mod:`.recovery`)."""
        v, names = rescue.victim, (self.agents[r], self.agents[rescue.victim])
        step = rescue.attempts.update(status, inp.true_pose[v, :2], self.phase[v], self.rules, self.dt, names)
        for i in (r, v):
            out.events[i].extend(step.events)
        if step.switch_hook:
            rescue.side = other_side(rescue.side)
            out.hook_switches.append((*names, rescue.side))
        if step.failure is not None:
            self._fail(step.failure)

    def _test_freed(self, rescue: Rescue, inp: MissionInputs, out: _StepOutcome) -> None:
        """Free motion without the criterion for ``freed_hold_s``: the pair is ``freed``."""
        v, r = rescue.victim, rescue.rescuer
        ok = bool(inp.moving_freely[v]) and not bool(inp.entrapped_truth[v])
        rescue.freed_for_s = rescue.freed_for_s + self.dt if ok else 0.0
        if rescue.freed_for_s >= self.rules.freed_hold_s - _EPS_S:
            bonus = self.reward_config.extrication_bonus
            rescue.freed_t_s = inp.t_s
            self._set_pair(rescue, Phase.FREED)
            out.events[v].append(Event.FREED)
            out.rewards[v] += bonus
            if r is not None:
                out.events[r].append(Event.FREED)
                out.rewards[r] += bonus

    def _release_freed(
        self, rescue: Rescue, status: TowStatus | None, inp: MissionInputs, out: _StepOutcome
    ) -> None:
        """Resume once the line is open; open it for the rescuer after ``release_grace_s``."""
        latched = status is not None and status.latched
        if not latched:
            self._resume(rescue, inp, out)
            return
        # Latched: the line exists, so there is a rescuer, and the pair is freed, so freed_t_s is set.
        assert rescue.rescuer is not None and rescue.freed_t_s is not None
        if inp.t_s - rescue.freed_t_s >= self.rules.release_grace_s - _EPS_S:
            out.auto_release.append(self.agents[rescue.rescuer])

    def _charge_rescuer(self, rescue: Rescue, r: int, inp: MissionInputs, out: _StepOutcome) -> None:
        """The rescue's time penalty, and reward for the claw closing in on the victim's tow point."""
        rw = self.reward_config
        out.rewards[r] -= rw.rescue_time_penalty_per_s * self.dt
        pose, tow_x = inp.true_pose, self.tow_x
        d = tow_gap_m(pose[r], tow_x[self.rescuer_side], pose[rescue.victim], tow_x[rescue.side])
        prev = self._approach_dist.get(r, d)
        out.rewards[r] += rw.approach_per_m * (prev - d)
        self._approach_dist[r] = d

    def _reward_route_progress(self, inp: MissionInputs, out: _StepOutcome) -> None:
        """Explorers (rovers resumed after a rescue too) earn their route progress."""
        for i, pose in enumerate(inp.true_pose.tolist()):
            p = self.routes[i].advance((pose[0], pose[1]))
            if self.role[i] == Role.EXPLORER:
                out.rewards[i] += self.reward_config.progress_per_m * (p - self._progress[i])
            self._progress[i] = p

    def _finish_resumed_rescues(self) -> None:
        """A resumed rescue is done once both rovers made ``resume_progress_m`` since the release."""
        for v, rescue in list(self.rescues.items()):
            if self.phase[v] != Phase.RESUMED:
                continue
            pair = rescue.pair
            if all(
                self._progress[i] - rescue.progress_at_release[i] >= self.rules.resume_progress_m
                for i in pair
            ):
                for i in pair:
                    self.phase[i] = Phase.EXPLORE  # done for everyone if this ends the mission
                    self.role[i] = Role.EXPLORER
                del self.rescues[v]
                if rescue.rescuer is not None:
                    self._rescue_of.pop(rescue.rescuer, None)
                self.rescued.add(v)
                self.finished = self._victims <= self.rescued if self._victims else True

    def _record_mishaps(self, inp: MissionInputs, out: _StepOutcome) -> None:
        """Collisions cost ``collision_penalty``; a flip costs ``flip_penalty`` and fails the mission."""
        rw = self.reward_config
        for i in range(self.n):
            if inp.collided[i]:
                out.events[i].append(Event.COLLISION)
                out.rewards[i] -= rw.collision_penalty
            if inp.flipped[i]:
                out.events[i].append(Event.FLIPPED)
                out.rewards[i] -= rw.flip_penalty
                self._fail(f"flipped: {self.agents[i]} turned over")

    def _end_if_over(self, out: _StepOutcome) -> None:
        """Everyone ``done`` (with ``success_bonus``) after a finished rescue, or ``failed``."""
        if self.finished and self.failure_reason is None:
            for i in range(self.n):
                self.phase[i] = Phase.DONE
                out.events[i].append(Event.DONE)
                out.rewards[i] += self.reward_config.success_bonus
        elif self.failure_reason is not None:
            for i in range(self.n):
                self.phase[i] = Phase.FAILED
                out.events[i].append(Event.FAILED)

    # -- helpers ----------------------------------------------------------------------------------

    def _send(self, t: float, i: int, kind: MessageKind, inp: MissionInputs) -> None:
        self.channel.send(
            t,
            self.agents[i],
            kind,
            {"pose": tuple(inp.est_pose[i].tolist())},
            inp.true_pose[i, :2],
            inp.est_pose[i, :2],
        )

    def _open_rescue(self, i: int, inp: MissionInputs) -> None:
        """Rover ``i`` becomes a victim: a new rescue, at the position it believes it is stuck."""
        self._end_resumed_rescues_of(i)
        self.rescues[i] = Rescue(victim=i, hazard_xy=inp.est_pose[i, :2].copy())
        self.role[i] = Role.VICTIM
        self.phase[i] = Phase.SOS_SENT

    def _maybe_assign(self, r: int, v: int, inp: MissionInputs) -> tuple[str, str, str] | None:
        """Make ``r`` the rescuer of ``v`` if it is the rover that answers (see ``designated_rescuer``):
        the designated one while it is free, else the nearest free rover to ``v``'s reported position
        (with several victims waiting, nearest pairs first: :mod:`rescue_env.mission.assignment`)."""
        rescue = self.rescues.get(v)
        if rescue is None or rescue.rescuer is not None or not self._is_free(r):
            return None
        designated = self._designated
        if designated is not None and designated != v and self._is_free(designated):
            if r != designated:
                return None
        else:
            free = {i: inp.est_pose[i, :2] for i in range(self.n) if i != v and self._is_free(i)}
            heard, rescues = self.heard[r], self.rescues.items()
            waiting = {u: heard[u][1][:2] for u, o in rescues if o.rescuer is None and u in heard}
            if nearest_pairs(free, waiting).get(v) != r:
                return None
        rescue.rescuer = r
        rescue.side = hook_side(
            self.victim_side, self.heard[r][v][1], inp.est_pose[r], self.rules.front_hook_min_ahead_m
        )
        self._rescue_of[r] = rescue
        self.role[r] = Role.RESCUER
        self.sos_received[r] = True
        self._set_pair(rescue, Phase.APPROACHING)
        return self.agents[r], self.agents[v], rescue.side

    def _tow_status(self, inp: MissionInputs, r: int | None) -> TowStatus | None:
        return None if r is None else inp.tow.get(self.agents[r])

    def _set_pair(self, rescue: Rescue, phase: Phase) -> None:
        self.phase[rescue.victim] = phase
        if rescue.rescuer is not None:
            self.phase[rescue.rescuer] = phase

    def _resume(self, rescue: Rescue, inp: MissionInputs, out: _StepOutcome) -> None:
        """The line is open: both rovers back on their routes, the victim's around its hazard."""
        rescue.released_t_s = inp.t_s
        v = rescue.victim
        # Send the freed victim around the hazard it reported instead of back onto it.
        tracker = self.routes[v]
        new_route, new_index = detour_with_index(
            tracker.waypoints, tracker.index, rescue.hazard_xy, self.rules.hazard_clearance_m
        )
        tracker.set_route(new_route, new_index)
        for i in rescue.pair:
            self.phase[i] = Phase.RESUMED
            self.role[i] = Role.EXPLORER
            out.events[i].append(Event.RESUMED)
            self._progress[i] = self.routes[i].advance(inp.true_pose[i, :2])
            rescue.progress_at_release[i] = self._progress[i]
            self._approach_dist.pop(i, None)

    def _fail(self, reason: str) -> None:
        if self.failure_reason is None:
            self.failure_reason = reason
