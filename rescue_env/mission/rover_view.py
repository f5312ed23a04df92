"""What a scripted policy reads from one mission observation, decoded by name.

The mission environment's observation is a flat float32 vector (layout in
:mod:`rescue_env.mission.observation`); :class:`RoverView` decodes the parts the
scripted policies use into world-frame quantities, once per step, so the
policies never index the vector by hand. Poses are chassis-centre poses as the
rover estimates them (its reference sensor); the navigation code works on
rear-axle reference poses and converts with :meth:`RoverView.reference_pose`.

Nothing here reads the simulator: a view is a pure function of the vector.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rescue_env.mission.geometry import RoverSpec, body_point_world, chassis_to_reference, wrap_angle
from rescue_env.mission.observation import OBS_INDEX, obs_component_names
from rescue_env.mission.phases import PHASES, ROLES

# Every component before the height patch sits at the same index whatever the patch size.
_I = OBS_INDEX


def observation_size(patch_size: int) -> int:
    """Length of the observation vector for a given height patch size."""
    return len(obs_component_names(patch_size))


@dataclass(frozen=True)
class RoverView:
    """One rover's observation, decoded (world frame, metres, radians, seconds).

    Attributes:
        pose: estimated chassis-centre pose ``(x, y, yaw)``.
        odom_speed_mps, measured_speed_mps: signed forward speeds from the wheel
            odometry and from the reference sensor.
        p_entrapped, alarm: the onboard detector's posterior and alarm flag.
        role, phase: names from :data:`rescue_env.mission.phases.ROLES` / ``PHASES``.
        peer_pose: the peer's last reported pose (world), or None if nothing was heard.
        peer_age_s: age of that report.
        tow_latched, tow_in_capture: the claw is closed / the hook is in its jaws.
        tow_line_length_m, tow_tension: line paid out and tension over the winch limit.
        target: the docking sensor's offset from the own tow point to the peer's
            (own body frame), or None out of its range.
        dock: for a rescuer, the hook it must latch as ``(x, y, outward yaw)`` in the world
            frame, from the victim's last report; None otherwise.
        waypoint: the current goal (world x, y): the route waypoint, or for a
            rescuer the docking goal the mission derives from the victim's report.
    """

    pose: np.ndarray
    odom_speed_mps: float
    measured_speed_mps: float
    p_entrapped: float
    alarm: bool
    role: str
    phase: str
    peer_pose: np.ndarray | None
    peer_age_s: float
    tow_latched: bool
    tow_in_capture: bool
    tow_line_length_m: float
    tow_tension: float
    target: np.ndarray | None
    waypoint: np.ndarray
    dock: np.ndarray | None = None

    @classmethod
    def from_observation(cls, obs: object, size: int, agent: str = "agent") -> RoverView:
        """Decode ``obs``; a wrong shape or a non-finite value raises ``ValueError`` naming ``agent``."""
        try:
            o = np.asarray(obs, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"observation of {agent!r} must be a numeric vector, got {obs!r}") from None
        if o.shape != (size,):
            raise ValueError(f"observation of {agent!r} must have shape ({size},), got {o.shape}")
        if not np.all(np.isfinite(o)):
            raise ValueError(f"observation of {agent!r} must be finite, got non-finite entries")
        x, y = o[_I["x_m"]], o[_I["y_m"]]
        yaw = math.atan2(o[_I["sin_yaw"]], o[_I["cos_yaw"]])
        pose = np.array([x, y, yaw])
        role = ROLES[int(np.argmax(o[_I["role_explorer"] : _I["role_explorer"] + len(ROLES)]))]
        phase = PHASES[int(np.argmax(o[_I["phase_explore"] : _I["phase_explore"] + len(PHASES)]))]
        peer = None
        if o[_I["peer_valid"]] > 0.5:
            dx, dy = o[_I["peer_dx_m"]], o[_I["peer_dy_m"]]
            xy = body_point_world(pose, dx, dy)
            dyaw = math.atan2(o[_I["peer_sin_dyaw"]], o[_I["peer_cos_dyaw"]])
            peer = np.array([xy[0], xy[1], wrap_angle(yaw + dyaw)])
        target = None
        if o[_I["target_valid"]] > 0.5:
            target = np.array([o[_I["target_dx_m"]], o[_I["target_dy_m"]]])
        waypoint = body_point_world(pose, o[_I["waypoint_dx_m"]], o[_I["waypoint_dy_m"]])
        dock = None
        if o[_I["dock_valid"]] > 0.5:
            hook = body_point_world(pose, o[_I["dock_dx_m"]], o[_I["dock_dy_m"]])
            outward = wrap_angle(yaw + math.atan2(o[_I["dock_sin_dyaw"]], o[_I["dock_cos_dyaw"]]))
            dock = np.array([hook[0], hook[1], outward])
        return cls(
            pose=pose,
            odom_speed_mps=float(o[_I["odom_vx_mps"]]),
            measured_speed_mps=float(o[_I["meas_vx_mps"]]),
            p_entrapped=float(o[_I["p_entrapped"]]),
            alarm=bool(o[_I["alarm"]] > 0.5),
            role=role,
            phase=phase,
            peer_pose=peer,
            peer_age_s=float(o[_I["peer_age_s"]]),
            tow_latched=bool(o[_I["tow_latched"]] > 0.5),
            tow_in_capture=bool(o[_I["tow_in_capture"]] > 0.5),
            tow_line_length_m=float(o[_I["tow_line_length_m"]]),
            tow_tension=float(o[_I["tow_tension"]]),
            target=target,
            waypoint=waypoint,
            dock=dock,
        )

    def reference_pose(self, spec: RoverSpec) -> np.ndarray:
        """The rear-axle reference pose the navigation code works with."""
        return chassis_to_reference(self.pose, spec)


def hold_action() -> np.ndarray:
    """Stand still, claw unchanged."""
    return np.zeros(3, dtype=np.float32)


def action(throttle: float, steer: float, tow: float = 0.0) -> np.ndarray:
    """The env's float32 action, clipped to [-1, 1]."""
    return np.clip(np.array([throttle, steer, tow], dtype=np.float32), -1.0, 1.0)
