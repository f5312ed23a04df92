"""The rescuer: plans to the victim around hazards, docks its claw on the victim's hook, tows, releases.

Stages (:attr:`RescuerPolicy.stage`), driven by the observation alone:

``plan``
    The victim's pose is its last comms report (the observation's peer block).
    Which of its tow points to hook is the mission's choice; the observation's
    waypoint is the docking goal derived from it, so the side is the one whose
    docking pose lies nearest that waypoint. The rescuer plans a Hybrid A*
    path (:mod:`agents.scripted.control.planner`) on the team's prior map, with the
    victim's body as a keep-out, to the pre-dock pose: out along the victim's
    tow axis, already aligned, ready to back in (:mod:`agents.scripted.control.docking`).
    If that pose is blocked (a rover stuck deep in a sand trap), a pre-dock
    pose further out is tried. A start pose inside an inflated obstacle is
    left first by driving away from the victim (``escape``).
``approach``
    Pure pursuit along the path, with stall back-off. It replans when it falls
    off the path, when a stall back-off ends, or when the victim reports a pose
    that moved.
``dock``
    :class:`~agents.scripted.control.docking.DockingController`: a slow straight
    reverse along the docking axis into the capture region, pulling out and
    trying again if misaligned. Within range the docking sensor's offset from
    the claw to the hook replaces the comms report as the victim's position
    (centimetre-accurate, smoothed). "Captured" is the claw's own verdict
    (``tow_in_capture``, the 3-D capture rule), not the plan-view distance: on a
    slope the two can differ. Attempts are counted per hook across re-docks (a
    missed latch, a lost line, a re-plan); once ``DockingConfig.max_attempts``
    are used up the rescuer re-plans from another pre-dock distance, one
    approach per plan.
``latch``
    Stopped in the capture region, the claw closes (tow command in the latch
    band, 0.5 s). If the hook leaves the jaws or nothing latches in time, back
    to ``dock`` (a new attempt).
``tow``
    Latched: drive away along the docking axis, i.e. straight out through the
    victim's hook: for the usual rear hook, back along the track the victim
    came in on, ground it has just crossed safely. The winch holds the line;
    the victim helps by driving its wheels the same way (:mod:`.victim`).
    If the line breaks and a spare is left, dock again. A tow that makes no
    progress (the victim's reported position moves less than ``stall_motion_m``
    in ``stall_s`` while the line pulls at ``stall_tension_fraction`` of the
    winch limit, or after the straight run has ended) is released
    (``release_stalled``), and the rescuer plans afresh to the hook the mission
    names next (the mission moves a stalled rescue to the victim's other hook,
    :mod:`rescue_env.mission.recovery`).
``release``
    The mission declared the victim free: tow on for ``release_after_freed_m``
    (its wheels onto firm ground: the freed test passes while a rover pulled
    out of a sand hollow is still on the lip), then open the claw (release
    band). The team then hands the rover back to its explorer behaviour.

What is behaviour and what is rule: pulling out, re-docking, releasing a stalled
tow and re-planning are this rescuer's choices; counting missed dockings and
stalled tows, switching the hook and failing the rescue once they are used up
are the mission's rules, the same for every policy.
"""

from __future__ import annotations

import math
from dataclasses import MISSING, dataclass, replace

import numpy as np

from agents.scripted.behaviours.explorer import drive_time_s
from agents.scripted.control.docking import DockingConfig, DockingController, docking_pose, pre_dock_pose
from agents.scripted.control.path import Path
from agents.scripted.control.planner import NoPathError
from agents.scripted.control.pure_pursuit import PurePursuitFollower, PursuitConfig
from agents.scripted.control.team_map import TeamMap
from detector.validation import checked, float_in, instance_of, positive_float, tuple_of, validate_fields
from rescue_env.mission.geometry import (
    RoverSpec,
    body_point_world,
    chassis_to_reference,
    command_from_motion,
    pose_within,
    reference_to_chassis,
    world_to_body,
)
from rescue_env.mission.lane_driving import StallRecovery, StallRecoveryConfig
from rescue_env.mission.rover_view import RoverView, action

#: Tow command values inside the env's release / hold / latch-or-retract bands.
TOW_RELEASE, TOW_HOLD, TOW_LATCH = -1.0, 0.0, 1.0


@dataclass(frozen=True)
class RescuerConfig:
    """Planning, docking and towing parameters of the scripted rescuer."""

    pre_dock_distances_m: tuple[float, ...] = checked(
        (1.75, 2.25, 2.75), tuple_of(positive_float, min_length=1)
    )
    """Pre-dock distances tried in turn until the pose and a path to it are free."""
    approach: PursuitConfig = checked(
        MISSING,
        instance_of(PursuitConfig),
        default_factory=lambda: PursuitConfig(
            cruise_speed_mps=0.3, reverse_speed_mps=0.2, turn_slowdown=0.1, stop_distance_m=0.5
        ),
    )
    """Path following on the way to the victim: top speed on the straights (it is on call)."""
    stall: StallRecoveryConfig = checked(
        MISSING,
        instance_of(StallRecoveryConfig),
        default_factory=lambda: StallRecoveryConfig(stall_time_s=3.0, backoff_time_s=2.0, max_retries=20),
    )
    victim_keep_out_m: float = checked(0.5, positive_float)
    """Radius of the disc around the victim's centre that the planned path keeps out of."""
    replan_victim_moved_m: float = checked(0.8, positive_float)
    """Replan when the victim's reported position moves more than this from the planned one (a
    rover in a sand trap slides back slowly; the docking stage follows small moves anyway)."""
    docking_speed_mps: float = checked(0.12, positive_float)
    """Final-approach speed of the docking reverse (``DockingConfig.approach_speed_mps``)."""
    near_pre_dock_m: float = checked(0.3, positive_float)
    near_pre_dock_rad: float = checked(math.radians(15.0), positive_float)
    """Close enough to the pre-dock pose to start docking without a path."""
    escape_s: float = checked(2.0, positive_float)
    escape_speed_mps: float = checked(0.15, positive_float)
    no_path_wait_s: float = checked(2.0, positive_float)
    latch_timeout_s: float = checked(2.0, positive_float)
    dock_stall_s: float = checked(10.0, positive_float)
    """A docking approach whose claw came no 2 cm closer for this long (stuck on a bank) is given
    up as a missed attempt; longer than ``MissionRules.dock_attempt_stall_s``, so the mission's
    hook switch comes first."""
    target_smoothing: float = checked(0.3, float_in(0.0, 1.0), positive_float)
    """Weight in (0, 1] of each new docking-sensor fix in the running estimate of the victim's hook."""
    tow_speed_mps: float = checked(0.2, positive_float)
    """Above the victim's assist speed, so the line stays taut while it helps."""
    release_after_freed_m: float = checked(0.8, positive_float)
    """After the mission declares the victim freed, tow on this far (its wheels onto firm ground)..."""
    release_after_freed_s: float = checked(4.0, positive_float)
    """...or this long, whichever comes first; below ``MissionRules.release_grace_s`` (5 s), after
    which the claw opens by itself."""
    tow_distance_m: float = checked(4.0, positive_float)
    """Length of the straight tow run; the mission frees the victim long before it ends."""
    stall_s: float = checked(6.0, positive_float)
    """A tow stalls when the victim's reported position moved less than ``stall_motion_m`` for
    this long while the line pulled hard (or after the run ended)..."""
    stall_motion_m: float = checked(0.05, positive_float)
    stall_tension_fraction: float = checked(0.15, float_in(0.0, 1.0), positive_float)
    """...at this fraction of the winch's force limit or more (the observation's ``tow_tension``),
    and the line paid out less than ``stall_motion_m`` (a slipping drum with line left is no stall)."""

    def __post_init__(self) -> None:
        validate_fields(self)


class RescuerPolicy:
    """One rover's rescuer behaviour; call :meth:`reset` when it answers an SOS.

    Args:
        spec: the rover's geometry and limits.
        docking: per victim tow side (``front`` / ``rear``), the docking geometry
            (:meth:`DockingConfig.from_configs` with the env's rover and tow configs).
        team_map: the prior map to plan on.
    """

    def __init__(
        self,
        spec: RoverSpec,
        docking: dict[str, DockingConfig],
        team_map: TeamMap,
        config: RescuerConfig | None = None,
    ) -> None:
        missing = {"front", "rear"} - set(docking)
        if missing:
            raise ValueError(
                f"docking must hold a DockingConfig for 'front' and 'rear', missing {sorted(missing)}"
            )
        self.spec = spec
        self.config = config or RescuerConfig()
        self.docking = {
            side: replace(dc, approach_speed_mps=self.config.docking_speed_mps)
            for side, dc in docking.items()
        }
        self.team_map = team_map
        self._stall = StallRecovery(spec, self.config.stall)
        self.reset()

    def reset(self, team_map: TeamMap | None = None) -> None:
        if team_map is not None:
            self.team_map = team_map
        self.stage = "plan"
        self.side: str | None = None
        self.events: list[str] = []
        self._t = 0.0
        self._follower: PurePursuitFollower | None = None
        self._dock_config: DockingConfig | None = None
        self._controller: DockingController | None = None
        self._planned_victim: np.ndarray | None = None
        self._hook_fix: np.ndarray | None = None
        self._escape_gear = 1
        self._freed_xy: np.ndarray | None = None
        self._freed_t = 0.0
        self._stall.reset()
        self.tow_gear = 1
        #: Docking approaches made on the current hook, across re-docks and re-plans.
        self.dock_attempts = 0
        self._avoid_pre_dock_m: float | None = None
        self._dock_closest_m = math.inf
        self._dock_still_s = 0.0
        self._tow_still_from: np.ndarray | None = None
        self._tow_still_line_m = 0.0
        self._tow_still_s = 0.0

    # -- the step ---------------------------------------------------------------------------------

    def act(self, view: RoverView, dt_s: float) -> np.ndarray:
        self.events = []
        self._t += dt_s
        ref = view.reference_pose(self.spec)
        if view.phase == "freed" and view.tow_latched and self.stage == "tow":
            # The freed test passes as soon as the victim moves under its own wheels, which in a
            # sand hollow is while it is still on the lip: pull it a little further, onto firm
            # ground, before letting go (within the mission's release grace).
            if self._freed_xy is None:
                self._freed_xy, self._freed_t = ref[:2].copy(), 0.0
            self._freed_t += dt_s
            moved = float(np.hypot(*(ref[:2] - self._freed_xy)))
            cfg = self.config
            if moved < cfg.release_after_freed_m and self._freed_t < cfg.release_after_freed_s:
                return self._tow(view, ref, dt_s)
        if view.phase in ("freed", "resumed", "done", "failed"):
            self._set("release")
            return action(0.0, 0.0, TOW_RELEASE)
        if view.tow_latched:
            if self.stage == "release_stalled":
                return action(0.0, 0.0, TOW_RELEASE)
            if self.stage != "tow":
                self._start_tow(ref)
            return self._tow(view, ref, dt_s)
        if self.stage == "tow":
            # Latched no more and not freed: the line broke or the claw slipped; hook up again.
            self.events.append("line_lost")
            self._start_dock(view, ref)
        if self.stage == "release_stalled":
            self._set("plan")  # to the hook the mission names now (it moves a stalled rescue)
        if view.peer_pose is None:
            return action(0.0, 0.0)
        side = self._infer_side(view)
        if self.side is not None and side != self.side:
            # The mission moved the rescue to the other hook: a fresh count and a fresh plan.
            self.events.append("hook_switched")
            self.dock_attempts, self._avoid_pre_dock_m, self._dock_config = 0, None, None
            self._set("plan")
        self.side = side
        victim = self._victim_reference(view)
        if self.stage == "escape":
            if self._t < self.config.escape_s:
                return action(
                    *command_from_motion(self._escape_gear * self.config.escape_speed_mps, 0.0, self.spec)
                )
            self._set("plan")
        if self.stage == "wait":
            if self._t < self.config.no_path_wait_s:
                return action(0.0, 0.0)
            self._set("plan")
        if self.stage == "plan":
            self._plan(view, ref, victim)
        if self.stage == "approach":
            out = self._approach(view, ref, victim, dt_s)
            if out is not None:
                return out
        if self.stage == "dock":
            out = self._dock(view, ref, victim, dt_s)
            if out is not None:
                return out
        if self.stage == "latch":
            return self._latch(view, ref)
        return action(0.0, 0.0)

    def _set(self, stage: str) -> None:
        if stage != self.stage:
            self.stage = stage
            self._t = 0.0
            self.events.append(stage)

    # -- the victim -------------------------------------------------------------------------------

    def _infer_side(self, view: RoverView) -> str:
        """The victim tow point the mission names: the one the observation's hook faces out of, or
        without a hook, the one whose docking pose is nearest the mission's docking goal (the waypoint)."""
        if view.dock is not None:
            return "front" if math.cos(view.dock[2] - view.peer_pose[2]) > 0.0 else "rear"
        victim = chassis_to_reference(view.peer_pose, self.spec)

        def miss(side: str) -> float:
            dock = reference_to_chassis(docking_pose(victim, self.spec, self.docking[side]), self.spec)
            return float(np.hypot(*(dock[:2] - view.waypoint)))

        return min(("rear", "front"), key=miss)

    def _victim_reference(self, view: RoverView) -> np.ndarray:
        """The victim's reference pose: its report, or the docking sensor's fix once in range."""
        reported = view.peer_pose
        if view.target is None or self.stage not in ("dock", "latch"):
            self._hook_fix = None
            return chassis_to_reference(reported, self.spec)
        cfg = self.docking[self.side]
        claw = body_point_world(view.pose, cfg.rescuer_tow_offset_m)
        c, s = math.cos(view.pose[2]), math.sin(view.pose[2])
        tx, ty = view.target
        hook = claw + np.array([c * tx - s * ty, s * tx + c * ty])
        if self._hook_fix is None:
            self._hook_fix = hook
        else:
            a = self.config.target_smoothing
            self._hook_fix = (1.0 - a) * self._hook_fix + a * hook
        yaw = float(reported[2])
        centre = self._hook_fix - cfg.victim_tow_offset_m * np.array([math.cos(yaw), math.sin(yaw)])
        return chassis_to_reference(np.array([centre[0], centre[1], yaw]), self.spec)

    # -- plan and approach ------------------------------------------------------------------------

    def _plan(self, view: RoverView, ref: np.ndarray, victim: np.ndarray) -> None:
        cfg = self.config
        centre = view.peer_pose
        disc = (float(centre[0]), float(centre[1]), cfg.victim_keep_out_m)
        planner = self.team_map.planner([disc])
        self._planned_victim = centre[:2].copy()
        if not planner.is_pose_free(ref):
            # Too close to the victim or a hazard to plan from: move away from the victim first.
            ahead = world_to_body(view.pose, centre[:2])[0]
            self._escape_gear = -1 if ahead > 0 else 1
            self._set("escape")
            self.events.append("escape")
            return
        candidates = []
        distances = [d for d in cfg.pre_dock_distances_m if d != self._avoid_pre_dock_m]
        for distance in distances or cfg.pre_dock_distances_m:
            dock_config = replace(self.docking[self.side], pre_dock_distance_m=distance)
            goal = pre_dock_pose(victim, self.spec, dock_config)
            if not planner.is_pose_free(goal):
                continue
            if pose_within(ref, goal, cfg.near_pre_dock_m, cfg.near_pre_dock_rad):
                self._dock_config = dock_config
                self._start_dock(view, ref)
                return
            candidates.append((goal, dock_config))
        paths = self.team_map.plan_each(
            ref, [goal for goal, _ in candidates], [disc], cost=lambda p: drive_time_s(p, cfg.approach)
        )
        error: NoPathError | None = None
        best: tuple[float, Path, DockingConfig] | None = None
        for (_, dock_config), path in zip(candidates, paths, strict=True):
            if isinstance(path, NoPathError):
                error = path
                continue
            # A pre-dock pose further out is easier to reach but leaves a longer slow reverse.
            reverse_s = dock_config.pre_dock_distance_m / dock_config.approach_speed_mps
            duration = drive_time_s(path, cfg.approach) + reverse_s
            if best is None or duration < best[0]:
                best = (duration, path, dock_config)
        if best is None:
            self.events.append(
                f"no_path: {error.reason}" if error is not None else "no_path: pre-dock poses blocked"
            )
            self._set("wait")
            return
        _, path, self._dock_config = best
        self._follower = PurePursuitFollower(path, self.spec, cfg.approach)
        self._stall.reset()
        self._set("approach")
        self.events.append("planned")

    def _approach(
        self, view: RoverView, ref: np.ndarray, victim: np.ndarray, dt_s: float
    ) -> np.ndarray | None:
        cfg = self.config
        moved = float(np.hypot(*(view.peer_pose[:2] - self._planned_victim)))
        if moved > cfg.replan_victim_moved_m:
            self.events.append("victim_moved")
            self._set("plan")
            self._plan(view, ref, victim)
            return None if self.stage != "approach" else self._approach(view, ref, victim, dt_s)
        cmd = self._follower.command(ref)
        if cmd.done:
            # The victim may have slid since the plan: dock only from near the current pre-dock pose.
            goal = pre_dock_pose(victim, self.spec, self._dock_config)
            if not pose_within(ref, goal, 2 * cfg.near_pre_dock_m, 2 * cfg.near_pre_dock_rad):
                self.events.append("replan_at_end")
                self._set("plan")
                return action(0.0, 0.0)
            self._start_dock(view, ref)
            return None
        if cmd.off_path:
            self.events.append("off_path")
            self._set("plan")
            return action(0.0, 0.0)
        decision = self._stall.update(cmd.throttle, cmd.steer, view.measured_speed_mps, dt_s)
        if decision.event == "retry":
            self._set("plan")
            return action(0.0, 0.0)
        if decision.event is not None:
            self.events.append(decision.event)
        return action(decision.throttle, decision.steer)

    # -- dock and latch ---------------------------------------------------------------------------

    def _start_dock(self, view: RoverView, ref: np.ndarray) -> None:
        """A new docking approach: its controller numbers it after every earlier one on this hook."""
        dock_config = self._dock_config or self.docking[self.side or "rear"]
        victim = chassis_to_reference(view.peer_pose, self.spec) if view.peer_pose is not None else ref
        self.dock_attempts += 1
        self._controller = DockingController(victim, self.spec, dock_config, first_attempt=self.dock_attempts)
        self._dock_closest_m, self._dock_still_s = math.inf, 0.0
        self._set("dock")

    def _dock(self, view: RoverView, ref: np.ndarray, victim: np.ndarray, dt_s: float) -> np.ndarray | None:
        ctrl = self._controller
        ctrl.update_victim(victim)
        # Within the docking sensor's range the claw's own capture verdict decides "captured".
        cmd = ctrl.command(ref, view.tow_in_capture if view.target is not None else None)
        if cmd.phase == "approach" and self._dock_stalled(cmd.error.distance_m, dt_s):
            self.events.append("dock_stalled")
            cmd = ctrl.abort(ref)
        self.dock_attempts = max(self.dock_attempts, ctrl.attempts)
        if cmd.phase == "captured" or (
            view.tow_in_capture and cmd.error.along_m - ctrl.config.standoff_m < 0.05
        ):
            self.events.append("docked")
            self._set("latch")
            return None
        if cmd.phase == "failed":
            # Every approach on this line failed: plan again, from another pre-dock distance.
            self.events.append("dock_failed")
            self._avoid_pre_dock_m = ctrl.config.pre_dock_distance_m
            self._set("plan")
            return action(0.0, 0.0)
        return action(cmd.throttle, cmd.steer)

    def _dock_stalled(self, distance_m: float, dt_s: float) -> bool:
        """The claw has come no 2 cm closer for ``dock_stall_s`` (the timer restarts when it does)."""
        if distance_m < self._dock_closest_m - 0.02:
            self._dock_closest_m, self._dock_still_s = distance_m, 0.0
            return False
        self._dock_still_s += dt_s
        if self._dock_still_s < self.config.dock_stall_s:
            return False
        self._dock_closest_m, self._dock_still_s = math.inf, 0.0
        return True

    def _latch(self, view: RoverView, ref: np.ndarray) -> np.ndarray:
        if self._t > self.config.latch_timeout_s or (self._t > 0.3 and not view.tow_in_capture):
            self.events.append("latch_retry")
            self._start_dock(view, ref)
            return action(0.0, 0.0)
        return action(0.0, 0.0, TOW_LATCH)

    # -- tow --------------------------------------------------------------------------------------

    def _start_tow(self, ref: np.ndarray) -> None:
        dock_config = self._dock_config or self.docking[self.side or "rear"]
        # A rear claw faces away from the victim, so the tow is a forward drive (and the reverse
        # for a front claw); the run starts where the rescuer is, along its current heading.
        self.tow_gear = -dock_config.approach_gear
        path = Path.from_segments(ref, [(0.0, self.tow_gear * self.config.tow_distance_m)], spacing_m=0.05)
        speed = self.config.tow_speed_mps
        pursuit = PursuitConfig(
            cruise_speed_mps=speed,
            reverse_speed_mps=speed,
            min_speed_mps=min(0.04, speed),
            lookahead_min_m=0.8,
            lookahead_time_s=0.0,
            lookahead_max_m=0.8,
        )
        self._follower = PurePursuitFollower(path, self.spec, pursuit)
        self._tow_still_from, self._tow_still_s = None, 0.0
        self._set("tow")

    def _tow(self, view: RoverView, ref: np.ndarray, dt_s: float) -> np.ndarray:
        cmd = self._follower.command(ref)
        if view.phase != "freed" and self._tow_stalled(view, cmd.done, dt_s):
            self.events.append("tow_stalled")
            self._set("release_stalled")
            return action(0.0, 0.0, TOW_RELEASE)
        if cmd.done:
            return action(0.0, 0.0, TOW_HOLD)
        return action(cmd.throttle, cmd.steer, TOW_HOLD)

    def _tow_stalled(self, view: RoverView, run_done: bool, dt_s: float) -> bool:
        """Neither the victim's reported position moved nor the line paid out ``stall_motion_m`` for
        ``stall_s`` while the line pulled at ``stall_tension_fraction`` of the winch limit or the run
        was over."""
        cfg = self.config
        pulling = view.tow_tension >= cfg.stall_tension_fraction or run_done
        if not pulling or view.peer_pose is None:
            self._tow_still_from, self._tow_still_s = None, 0.0
            return False
        victim, line = view.peer_pose[:2], view.tow_line_length_m
        if (
            self._tow_still_from is None
            or float(np.hypot(*(victim - self._tow_still_from))) >= cfg.stall_motion_m
            or line - self._tow_still_line_m >= cfg.stall_motion_m
        ):
            self._tow_still_from, self._tow_still_line_m, self._tow_still_s = victim.copy(), line, 0.0
            return False
        self._tow_still_s += dt_s
        return self._tow_still_s >= cfg.stall_s
