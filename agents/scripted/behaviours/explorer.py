"""The explorer: a lane driver (:mod:`rescue_env.mission.lane_driving`) plus the post-rescue choreography.

After a rescue (phase ``resumed``) both rovers sit next to each other and to
a known hazard, off their routes. :meth:`ExplorerPolicy.resume` runs a short
choreography before leg following resumes: the former rescuer drives away
from the victim, the former victim waits for it to clear, then moves on in
the direction it was towed until its footprint is clear of the hazard; then
each plans its way back to its current waypoint with Hybrid A* on the team's
map (the peer as a keep-out), falling back to leg following if no path exists.
"""

from __future__ import annotations

import math
from dataclasses import MISSING, dataclass

import numpy as np

from agents.scripted.control.path import Path
from agents.scripted.control.pure_pursuit import PurePursuitFollower, PursuitConfig
from agents.scripted.control.team_map import TeamMap
from detector.validation import (
    checked,
    finite_float,
    instance_of,
    non_negative_int,
    positive_float,
    tuple_of,
)
from rescue_env.mission.geometry import RoverSpec, command_from_motion, wrap_angle
from rescue_env.mission.lane_driving import LaneDriver, LaneDriverConfig
from rescue_env.mission.rover_view import RoverView, action


@dataclass(frozen=True)
class ExplorerConfig(LaneDriverConfig):
    """Leg following, stall back-off and the post-rescue choreography."""

    separation_distance_m: float = checked(1.2, positive_float)
    """After a rescue, how far the former rescuer drives away from the victim before planning."""
    separation_speed_mps: float = checked(0.2, positive_float)
    peer_clear_m: float = checked(1.8, positive_float)
    """The former victim waits until its rescuer's reported centre is this far away..."""
    peer_wait_max_s: float = checked(20.0, positive_float)
    """...or this long, whichever comes first."""
    hazard_exit_max_m: float = checked(3.0, positive_float)
    """Most the former victim moves on in its tow direction to get clear of the hazard (a sand
    trap's channel is 1.8 m long)."""
    exit_margin_m: float = checked(0.4, positive_float)
    """Distance moved on past the point where the footprint became clear, before planning (and
    again after each failed plan)."""
    goal_search_radius_m: float = checked(2.0, positive_float)
    """A waypoint inside a blocked area is replaced by the nearest free point within this radius."""
    peer_keep_out_m: float = checked(0.6, positive_float)
    """Radius of the keep-out disc around the peer when planning the way back."""
    rejoin_tolerance_m: float = checked(0.35, positive_float)
    rejoin_tolerance_rad: float = checked(math.radians(35.0), positive_float)
    rejoin_headings_deg: tuple[float, ...] = checked(
        (0.0, -45.0, 45.0, -90.0, 90.0), tuple_of(finite_float, min_length=1)
    )
    """Headings at the waypoint tried for the way back, relative to the bearing to it."""
    rejoin_pursuit: PursuitConfig = checked(
        MISSING,
        instance_of(PursuitConfig),
        default_factory=lambda: PursuitConfig(
            cruise_speed_mps=0.3, reverse_speed_mps=0.2, turn_slowdown=0.2, stop_distance_m=0.5
        ),
    )
    """Path following on the way back: brisk, since the mission waits for both rovers' progress."""
    replans_per_waypoint: int = checked(3, non_negative_int)
    """After a rescue, plans to one waypoint after a re-join path ended short of it, or for a
    waypoint inside the turning circle (legs would drive on past it)."""


class ExplorerPolicy(LaneDriver):
    """One rover's explorer behaviour; keeps its own leg, stall and resume state."""

    def __init__(
        self, spec: RoverSpec, config: ExplorerConfig | None = None, team_map: TeamMap | None = None
    ):
        self.team_map = team_map
        super().__init__(spec, config or ExplorerConfig())

    def reset(self, team_map: TeamMap | None = None) -> None:
        if team_map is not None:
            self.team_map = team_map
        super().reset()
        self._plan: PurePursuitFollower | None = None
        self._resume: _Resume | None = None
        self._replans_left = self.config.replans_per_waypoint
        self._after_rescue = False
        self._route_heading: float | None = None

    @property
    def stage(self) -> str:
        """``legs``, ``planned`` (following a re-join path) or a resume stage."""
        if self._resume is not None:
            return self._resume.stage
        return "planned" if self._plan is not None else "legs"

    def resume(self, former_role: str, gear: int) -> None:
        """Start the post-rescue choreography; ``gear`` is the direction to move away in (+1 / -1)."""
        if former_role not in ("rescuer", "victim"):
            raise ValueError(f"former_role must be 'rescuer' or 'victim', got {former_role!r}")
        if gear not in (1, -1):
            raise ValueError(f"gear must be +1 or -1, got {gear!r}")
        self._plan = None
        self._after_rescue = True
        self._replans_left = self.config.replans_per_waypoint
        self._resume = _Resume(former_role, gear, self.config.exit_margin_m)

    def _drive(self, view: RoverView, ref: np.ndarray, dt_s: float) -> np.ndarray:
        if self._resume is not None:
            out = self._resume_step(view, ref, dt_s)
            if out is not None:
                return out
        if self._plan is not None:
            cmd = self._plan.command(ref)
            if not (cmd.done or cmd.off_path):
                return action(cmd.throttle, cmd.steer)
            self.events.append("rejoined" if cmd.done else "off_path")
            self._plan = None
            self._anchor = ref[:2].copy()
            # The waypoint did not advance (tracking error at the path's end): plan again from here.
            if self._replans_left > 0 and self._plan_rejoin(view, ref):
                self._replans_left -= 1
                return self._drive(view, ref, dt_s)
        elif (
            self._after_rescue
            and self._replans_left > 0
            and self.team_map is not None
            and self._inside_turning_circle(ref, self._waypoint)
            and self._plan_rejoin(view, ref)
        ):
            # A waypoint inside the turning circle needs a manoeuvre (e.g. a reverse) the legs lack.
            self._replans_left -= 1
            return self._drive(view, ref, dt_s)
        return self._leg_step(view, ref, dt_s)

    # -- leg following ----------------------------------------------------------------------------

    def _on_new_waypoint(self, ref: np.ndarray) -> None:
        self._replans_left = self.config.replans_per_waypoint
        if self._plan is not None:
            self._plan = None
            self._anchor = ref[:2].copy()

    def _track_waypoint(self, view: RoverView, ref: np.ndarray) -> None:
        super()._track_waypoint(view, ref)
        if self._resume is None and not self._after_rescue:
            leg = self._waypoint - self._anchor
            if float(np.hypot(*leg)) > 0.5:
                self._route_heading = math.atan2(leg[1], leg[0])

    # -- after a rescue ---------------------------------------------------------------------------

    def _resume_step(self, view: RoverView, ref: np.ndarray, dt_s: float) -> np.ndarray | None:
        """One step of the post-rescue choreography; None once it hands over to the plan or legs."""
        cfg = self.config
        r = self._resume
        r.elapsed_s += dt_s
        if r.start_xy is None:
            r.start_xy = ref[:2].copy()
        moved = float(np.hypot(*(ref[:2] - r.start_xy)))
        drive = action(*command_from_motion(r.gear * cfg.separation_speed_mps, 0.0, self.spec))
        if r.stage == "separate":
            waited_out = r.elapsed_s >= cfg.peer_wait_max_s
            if r.former_role == "rescuer":
                if moved < cfg.separation_distance_m and not waited_out:
                    return drive
            else:
                peer = view.peer_pose
                far = peer is None or float(np.hypot(*(peer[:2] - view.pose[:2]))) >= cfg.peer_clear_m
                if not far and not waited_out:
                    return action(0.0, 0.0)
            r.stage, r.start_xy, moved = "exit", ref[:2].copy(), 0.0
        # Exit: keep moving the same way until the footprint is clear of every blocked area, plus a
        # margin to turn in; then plan, and if no path is found yet, move on a little and try again.
        if r.clear_at_m is None and (self.team_map is None or self.team_map.planner().is_pose_free(ref)):
            r.clear_at_m = moved
        far_enough = r.clear_at_m is not None and moved >= r.clear_at_m + r.margin_m
        if not far_enough and moved < cfg.hazard_exit_max_m:
            return drive
        if self._plan_rejoin(view, ref) or moved >= cfg.hazard_exit_max_m:
            self._resume = None
            return None
        r.margin_m += cfg.exit_margin_m
        return drive

    def _plan_rejoin(self, view: RoverView, ref: np.ndarray) -> bool:
        """Plan the way back to the current waypoint; False if there is none from here."""
        self._anchor = ref[:2].copy()
        if self.team_map is None:
            return True
        cfg = self.config
        offset = self.spec.rear_axle_offset_m
        discs = []
        if view.peer_pose is not None:
            discs.append((float(view.peer_pose[0]), float(view.peer_pose[1]), cfg.peer_keep_out_m))
        planner = self.team_map.planner(discs)
        centre = self._free_goal_centre(planner, ref, self._waypoint)
        if centre is None:
            self.events.append("rejoin_no_goal")
            return False
        # The route goes on from the waypoint, most likely the way it went before the rescue (a
        # detour side-steps the hazard along it): headings around the bearing to the waypoint and
        # around that route direction are tried, and the quickest path wins once the turn still to
        # make at its end is counted. A fixed heading would force loops on a near goal.
        bearing = math.atan2(centre[1] - ref[1], centre[0] - ref[0])
        bases = [bearing] if self._route_heading is None else [bearing, self._route_heading]
        goals = []
        for base in bases:
            for turn in np.radians(cfg.rejoin_headings_deg):
                yaw = base + float(turn)
                pose = np.array([centre[0] - offset * math.cos(yaw), centre[1] - offset * math.sin(yaw), yaw])
                if planner.is_pose_free(pose):
                    goals.append(pose)
        paths = self.team_map.plan_each(
            ref, goals, discs, cfg.rejoin_tolerance_m, cfg.rejoin_tolerance_rad, cost=self._rejoin_cost
        )
        found = [p for p in paths if isinstance(p, Path)]
        if not found:
            self.events.append("rejoin_no_path")
            return False
        path = min(found, key=self._rejoin_cost)
        self._plan = PurePursuitFollower(path, self.spec, cfg.rejoin_pursuit)
        self.events.append("rejoin_planned")
        return True

    def _rejoin_cost(self, path: Path) -> float:
        """Drive time of a re-join path plus the time of the turn left to face the route direction."""
        pursuit = self.config.rejoin_pursuit
        cost = drive_time_s(path, pursuit)
        if self._route_heading is not None:
            turn = abs(wrap_angle(path.goal[2] - self._route_heading))
            cost += turn * self.team_map.planner_config.turn_radius_m / pursuit.cruise_speed_mps
        return cost

    def _free_goal_centre(self, planner, ref: np.ndarray, wp: np.ndarray) -> np.ndarray | None:
        """The waypoint, or the nearest point around it where the rover fits (facing any way).

        A waypoint inside a blocked area (a detour that clips a hazard's footprint) is
        approached as closely as the map allows.
        """
        offset = self.spec.rear_axle_offset_m
        step = max(0.1, self.team_map.grid.cell_m)
        headings = np.radians(self.config.rejoin_headings_deg)
        for radius in np.arange(0.0, self.config.goal_search_radius_m + 1e-9, step):
            n = 1 if radius == 0.0 else max(8, int(2 * math.pi * radius / step))
            angles = np.arange(n) * (2 * math.pi / n)
            centres = wp + radius * np.stack([np.cos(angles), np.sin(angles)], axis=1)
            bearing = np.arctan2(centres[:, 1] - ref[1], centres[:, 0] - ref[0])
            yaw = bearing[:, None] + headings[None, :]
            poses = np.stack(
                [centres[:, 0:1] - offset * np.cos(yaw), centres[:, 1:2] - offset * np.sin(yaw), yaw], axis=-1
            )
            free = planner.poses_free(poses).any(axis=1)
            if free.any():
                k = np.flatnonzero(free)
                return centres[k[np.argmin(np.hypot(centres[k, 0] - ref[0], centres[k, 1] - ref[1]))]]
        return None


def drive_time_s(path: Path, pursuit: PursuitConfig) -> float:
    """Time to drive ``path`` at the cruise and reverse speeds of ``pursuit``."""
    steps = np.diff(path.s_m)
    forward = path.directions[1:] > 0
    return float(
        steps[forward].sum() / pursuit.cruise_speed_mps + steps[~forward].sum() / pursuit.reverse_speed_mps
    )


@dataclass
class _Resume:
    former_role: str
    gear: int
    margin_m: float
    stage: str = "separate"
    elapsed_s: float = 0.0
    start_xy: np.ndarray | None = None
    clear_at_m: float | None = None
