"""Docking geometry for the tow, and the slow final-approach controller.

The rescuer carries its claw and winch at its REAR tow point (``rescuer_tow_offset_m``
on its body x axis, negative = behind the chassis centre). Docked means its tow
point sits within ``capture_distance_m`` of the victim's tow point (the victim's
front or rear one, ``victim_tow_offset_m``) and the two tow axes face each other
within ``capture_angle_rad``. A tow axis points from a rover's chassis outward
through its tow point; "facing" means the rescuer's axis is anti-parallel to the
victim's, so the line runs straight out of the victim's tow point.

Reverse-in, and why: with the tow point at the rescuer's rear, the tow itself is
a forward drive (full speed and traction forward, the rescuer looking away from
the hazard it pulls the victim off), and the final approach is a short,
straight, slow reverse along the docking axis. The planner brings the rescuer
forward to a pre-dock pose ``pre_dock_distance_m`` out along that axis, already
aligned; reversing the last 1.5-2 m on a straight line is where pure pursuit is
most precise (for the kinematic rear-axle model reverse and forward tracking
are the same geometry). If the rescuer arrives misaligned it pulls forward to
the pre-dock pose and tries again, rather than forcing a bad latch.

"Captured" is the claw's own capture rule (:func:`rescue_env.sim.capture.within_capture`): on
flat ground the plan-view distance between the tow points is the claw's 3-D one, but a rover
pitched on a slope carries its tow point up or down, so :meth:`DockingController.command` takes
the claw's own verdict (the observation's ``tow_in_capture``) when it has it: a docking reported
as captured is one the claw can close on. Attempts are counted from ``first_attempt``, so a
rescuer that starts a fresh controller (after a missed latch, a lost line) keeps its count.

Poses are rear-axle reference poses (``rescue_env.mission.geometry``); the tow
offsets are measured from the chassis centre, as a rover description gives them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agents.scripted.control.path import Path
from agents.scripted.control.pure_pursuit import PurePursuitFollower, PursuitConfig
from detector.validation import (
    checked,
    finite_float,
    float_in,
    non_negative_float,
    positive_float,
    positive_int,
    validate_fields,
)
from rescue_env.mission.geometry import RoverSpec, as_pose, body_point_world, world_to_body, wrap_angle
from rescue_env.sim.capture import CAPTURE_DISTANCE_M, within_capture


@dataclass(frozen=True)
class DockingConfig:
    """Tow-point placement, the capture region and the final approach."""

    rescuer_tow_offset_m: float = checked(-0.42, finite_float)
    """Chassis-frame x of the rescuer's tow point (its rear); not zero."""
    victim_tow_offset_m: float = checked(0.42, finite_float)
    """Chassis-frame x of the victim tow point used: positive = its front, negative = its rear; not zero."""
    capture_distance_m: float = checked(CAPTURE_DISTANCE_M, positive_float)
    capture_angle_rad: float = checked(math.radians(25.0), float_in(0.0, math.pi / 2, closed=False))
    """Stricter than the claw needs (the tow line latches within 45 degrees) so that a
    docking reported as captured always latches; :meth:`from_configs` uses the tow's own.
    Below pi/2: beyond it the tow axes would not face each other."""
    standoff_m: float = checked(0.10, non_negative_float)
    """Gap left between the tow points at the docking pose so the bodies never touch; below
    ``capture_distance_m``."""
    pre_dock_distance_m: float = checked(1.75, positive_float)
    approach_speed_mps: float = checked(0.08, positive_float)
    """Final-approach speed: slow enough to stop inside the capture region."""
    lookahead_m: float = checked(0.45, positive_float)
    abort_distance_m: float = checked(0.6, positive_float)
    """Within this distance of the docking pose a misaligned approach is abandoned..."""
    abort_lateral_m: float = checked(0.15, positive_float)
    """...if the tow point is off the docking axis by more than this..."""
    abort_angle_rad: float = checked(math.radians(15.0), positive_float)
    """...or the heading is off by more than this."""
    max_attempts: int = checked(4, positive_int)

    def __post_init__(self) -> None:
        validate_fields(self)
        for name in ("rescuer_tow_offset_m", "victim_tow_offset_m"):
            if getattr(self, name) == 0.0:
                # A tow point on the chassis centre has no tow axis to line up.
                raise ValueError(f"DockingConfig.{name} must be non-zero, got {getattr(self, name)!r}")
        if not self.standoff_m < self.capture_distance_m:
            raise ValueError(
                f"DockingConfig.standoff_m must be in [0, capture_distance_m = {self.capture_distance_m}), "
                f"got {self.standoff_m!r}"
            )

    @classmethod
    def from_configs(
        cls, rover_config: object, tow_config: object, victim_side: str, **overrides
    ) -> DockingConfig:
        """Tow points from a ``RoverConfig`` and the capture region from a ``TowConfig``.

        Read by attribute so that this package never imports the PyBullet side.
        ``victim_side`` is ``"front"`` or ``"rear"``: which of the victim's tow points to use.
        """
        if victim_side not in ("front", "rear"):
            raise ValueError(f"victim_side must be 'front' or 'rear', got {victim_side!r}")
        values = {
            "rescuer_tow_offset_m": float(rover_config.tow_point_m(tow_config.rescuer_side)[0]),
            "victim_tow_offset_m": float(rover_config.tow_point_m(victim_side)[0]),
            "capture_distance_m": float(tow_config.capture_distance_m),
            "capture_angle_rad": min(float(tow_config.capture_angle_rad), math.radians(80.0)),
        }
        values.update(overrides)
        return cls(**values)

    @property
    def approach_gear(self) -> int:
        """-1: a rear tow point is backed onto the victim; +1 for a front one."""
        return 1 if self.rescuer_tow_offset_m > 0 else -1


@dataclass(frozen=True)
class DockingError:
    """Where the rescuer's tow point is relative to where it must be."""

    distance_m: float
    """Between the two tow points."""
    angle_rad: float
    """Between the rescuer's tow axis and the reverse of the victim's (0 = facing)."""
    lateral_m: float
    """Offset of the rescuer's tow point from the docking axis (positive = left of it,
    as seen looking out from the victim)."""
    along_m: float
    """Distance of the rescuer's tow point out from the victim's along the docking axis."""


def tow_point_world(pose: object, tow_offset_m: float, spec: RoverSpec) -> np.ndarray:
    """World (x, y) of a tow point at chassis-frame x ``tow_offset_m`` of a rover at reference ``pose``."""
    return body_point_world(as_pose(pose), spec.chassis_x_to_reference_x(tow_offset_m))


def _axis(yaw: float, offset: float) -> np.ndarray:
    sign = 1.0 if offset > 0 else -1.0
    return sign * np.array([math.cos(yaw), math.sin(yaw)])


def docking_pose(victim_pose: object, spec: RoverSpec, config: DockingConfig) -> np.ndarray:
    """The rescuer reference pose that puts its tow point ``standoff_m`` out from the victim's."""
    victim = as_pose(victim_pose, "victim_pose")
    out = _axis(victim[2], config.victim_tow_offset_m)  # victim's tow axis
    target = tow_point_world(victim, config.victim_tow_offset_m, spec) + config.standoff_m * out
    # The rescuer's tow axis must point back along -out; its heading follows from which end
    # of the rescuer the tow point is on.
    heading = -out if config.rescuer_tow_offset_m > 0 else out
    yaw = math.atan2(heading[1], heading[0])
    x_ref = spec.chassis_x_to_reference_x(config.rescuer_tow_offset_m)
    xy = target - x_ref * heading
    return np.array([xy[0], xy[1], yaw])


def pre_dock_pose(victim_pose: object, spec: RoverSpec, config: DockingConfig) -> np.ndarray:
    """The docking pose moved ``pre_dock_distance_m`` further out along the docking axis (same heading)."""
    victim = as_pose(victim_pose, "victim_pose")
    dock = docking_pose(victim, spec, config)
    out = _axis(victim[2], config.victim_tow_offset_m)
    dock[:2] += config.pre_dock_distance_m * out
    return dock


def docking_error(
    rescuer_pose: object, victim_pose: object, spec: RoverSpec, config: DockingConfig
) -> DockingError:
    """Distance, angle and axis offsets between the two tow points."""
    rescuer = as_pose(rescuer_pose, "rescuer_pose")
    victim = as_pose(victim_pose, "victim_pose")
    t_r = tow_point_world(rescuer, config.rescuer_tow_offset_m, spec)
    t_v = tow_point_world(victim, config.victim_tow_offset_m, spec)
    out_v = _axis(victim[2], config.victim_tow_offset_m)
    out_r = _axis(rescuer[2], config.rescuer_tow_offset_m)
    cos_angle = float(np.clip(-np.dot(out_r, out_v), -1.0, 1.0))
    axis_pose = np.array([t_v[0], t_v[1], math.atan2(out_v[1], out_v[0])])
    along, lateral = world_to_body(axis_pose, t_r)
    return DockingError(
        distance_m=float(np.hypot(*(t_r - t_v))),
        angle_rad=math.acos(cos_angle),
        lateral_m=float(lateral),
        along_m=float(along),
    )


def is_captured(rescuer_pose: object, victim_pose: object, spec: RoverSpec, config: DockingConfig) -> bool:
    """Whether the tow points, in plan view, are within the capture distance and angle."""
    err = docking_error(rescuer_pose, victim_pose, spec, config)
    return within_capture(err.distance_m, err.angle_rad, config.capture_distance_m, config.capture_angle_rad)


@dataclass(frozen=True)
class DockingCommand:
    throttle: float
    steer: float
    phase: str
    """``approach`` (backing onto the victim), ``pull_out`` (back to the pre-dock pose
    for another try), ``captured`` (stopped in the capture region: latch now) or
    ``failed`` (``max_attempts`` used up: replan or give up)."""
    error: DockingError
    attempts: int
    captured: bool


class DockingController:
    """Final approach from around the pre-dock pose into the capture region.

    Call :meth:`command` every control step with the rescuer's reference pose;
    :meth:`update_victim` if the estimate of the victim's pose improves. ``first_attempt``
    (>= 1) numbers the first approach: the attempts of earlier controllers on the same hook
    count towards ``max_attempts``.
    """

    def __init__(
        self,
        victim_pose: object,
        spec: RoverSpec | None = None,
        config: DockingConfig | None = None,
        first_attempt: int = 1,
    ) -> None:
        if isinstance(first_attempt, bool) or not isinstance(first_attempt, int) or first_attempt < 1:
            raise ValueError(f"first_attempt must be an int >= 1, got {first_attempt!r}")
        self.spec = spec or RoverSpec()
        self.config = config or DockingConfig()
        self._pursuit_config = PursuitConfig(
            cruise_speed_mps=self.config.approach_speed_mps,
            reverse_speed_mps=self.config.approach_speed_mps,
            min_speed_mps=min(0.03, self.config.approach_speed_mps),
            lookahead_min_m=self.config.lookahead_m,
            lookahead_time_s=0.0,
            lookahead_max_m=self.config.lookahead_m,
            stop_distance_m=0.3,
            goal_tolerance_m=0.03,
        )
        self._phase = "approach"
        self._attempts = first_attempt
        self.update_victim(victim_pose)

    @property
    def phase(self) -> str:
        return self._phase

    @property
    def attempts(self) -> int:
        """The number of the current approach (``first_attempt`` for the first)."""
        return self._attempts

    @property
    def victim_pose(self) -> np.ndarray:
        return self._victim.copy()

    @property
    def dock_pose(self) -> np.ndarray:
        return self._dock.copy()

    @property
    def pre_dock_pose(self) -> np.ndarray:
        return self._pre_dock.copy()

    def update_victim(self, victim_pose: object) -> None:
        """Re-aim at a new estimate of the victim's pose (keeps the current phase)."""
        self._victim = as_pose(victim_pose, "victim_pose")
        self._dock = docking_pose(self._victim, self.spec, self.config)
        self._pre_dock = pre_dock_pose(self._victim, self.spec, self.config)
        self._follower: PurePursuitFollower | None = None

    def _line(self, rescuer: np.ndarray, towards_dock: bool) -> PurePursuitFollower:
        """Straight path along the docking axis from abreast of the rescuer to the dock or pre-dock pose."""
        gear = self.config.approach_gear if towards_dock else -self.config.approach_gear
        goal = self._dock if towards_dock else self._pre_dock
        yaw = self._dock[2]
        heading = np.array([math.cos(yaw), math.sin(yaw)])
        # Start the line at the rescuer's projection on the axis so progress starts at 0.
        along = float(np.dot(rescuer[:2] - goal[:2], heading))
        length = abs(along)
        start = np.array([goal[0] + along * heading[0], goal[1] + along * heading[1], yaw])
        if length < 1e-3:
            start[:2] = goal[:2] - gear * 1e-3 * heading
            length = 1e-3
        path = Path.from_segments(start, [(0.0, gear * length)], spacing_m=0.05)
        return PurePursuitFollower(path, self.spec, self._pursuit_config)

    def command(self, rescuer_pose: object, claw_in_capture: bool | None = None) -> DockingCommand:
        """One step's drive command; ``claw_in_capture`` is the claw's own capture verdict (3-D
        tow points) when known, which then decides "captured" instead of the plan-view test."""
        rescuer = as_pose(rescuer_pose, "rescuer_pose")
        cfg = self.config
        err = docking_error(rescuer, self._victim, self.spec, cfg)
        if claw_in_capture is None:
            captured = within_capture(
                err.distance_m, err.angle_rad, cfg.capture_distance_m, cfg.capture_angle_rad
            )
        else:
            captured = bool(claw_in_capture)
        if self._phase in ("captured", "failed"):
            return DockingCommand(0.0, 0.0, self._phase, err, self._attempts, captured)
        if self._phase == "approach":
            if self._follower is None:
                self._follower = self._line(rescuer, towards_dock=True)
            to_go = err.along_m - cfg.standoff_m
            heading_err = abs(wrap_angle(rescuer[2] - self._dock[2]))
            misaligned = abs(err.lateral_m) > cfg.abort_lateral_m or heading_err > cfg.abort_angle_rad
            cmd = self._follower.command(rescuer)
            if cmd.done or to_go <= 0.0:
                if captured:
                    self._phase = "captured"
                    return DockingCommand(0.0, 0.0, "captured", err, self._attempts, True)
                return self._retry(rescuer, err, captured)
            if to_go < cfg.abort_distance_m and misaligned and not captured:
                return self._retry(rescuer, err, captured)
            return DockingCommand(cmd.throttle, cmd.steer, "approach", err, self._attempts, captured)
        # pull_out
        if self._follower is None:
            self._follower = self._line(rescuer, towards_dock=False)
        cmd = self._follower.command(rescuer)
        if cmd.done:
            self._phase = "approach"
            self._follower = None
            return self.command(rescuer, claw_in_capture)
        return DockingCommand(cmd.throttle, cmd.steer, "pull_out", err, self._attempts, captured)

    def abort(self, rescuer_pose: object) -> DockingCommand:
        """Give up the current approach (it makes no progress): pull out and try again, or
        ``failed`` once ``max_attempts`` are used up."""
        rescuer = as_pose(rescuer_pose, "rescuer_pose")
        err = docking_error(rescuer, self._victim, self.spec, self.config)
        return self._retry(rescuer, err, False)

    def _retry(self, rescuer: np.ndarray, err: DockingError, captured: bool) -> DockingCommand:
        if self._attempts >= self.config.max_attempts:
            self._phase = "failed"
            return DockingCommand(0.0, 0.0, "failed", err, self._attempts, captured)
        self._attempts += 1
        self._phase = "pull_out"
        self._follower = self._line(rescuer, towards_dock=False)
        cmd = self._follower.command(rescuer)
        return DockingCommand(cmd.throttle, cmd.steer, "pull_out", err, self._attempts, captured)
