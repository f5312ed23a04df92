"""Filling the mission observation: every rover's row, from its own sensors, radio and docking sensor.

:class:`ObservationBuilder` owns the layout of :mod:`rescue_env.mission.observation`
and fills it, one row per rover, from an :class:`ObservationInputs` (what the
rover's sensors, detector and tow rig gave this control step) and the
:class:`~rescue_env.mission.mission.Mission` (role, phase, what the radio
brought). Nothing here reads ground truth except the short-range docking
sensor (:func:`read_docking_sensor`), which measures the relative position of
the two tow points in use, with noise: the vector between the very points the
claw's capture test uses (:mod:`rescue_env.sim.capture`), seen from above.

Rows are built in Python floats and turned into one array at the end: for a
few rovers, per-component array assignments would cost more than the values
themselves.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rescue_env.mission.docking import tow_point_xy
from rescue_env.mission.mission import Mission
from rescue_env.mission.observation import OBS_INDEX, obs_bounds, obs_layout
from rescue_env.mission.phases import PHASE_INDEX, ROLE_INDEX

#: Noise (std, m) of the short-range docking sensor.
DOCKING_SENSOR_NOISE_M = 0.01


@dataclass(frozen=True)
class TowReading:
    """One rescuer's claw and line as its own sensors see them.

    Attributes:
        latched: the claw is closed on a hook.
        line_length_m: line paid out.
        tension_fraction: the peak tension of the last control step over the winch's force limit.
        in_capture: the claw is within the capture distance and angle of the target hook.
        claw_to_hook_m: world (x, y, z) vector from the claw to the target hook (m), between
            the tow points the capture test and the line use.
    """

    latched: bool
    line_length_m: float
    tension_fraction: float
    in_capture: bool
    claw_to_hook_m: tuple[float, float, float] = (math.inf, math.inf, math.inf)


@dataclass(frozen=True)
class ObservationInputs:
    """One control step's readings, arrays over rovers in agent order (body frame unless stated).

    Attributes:
        t_s: simulated time.
        odom_v_mps, odom_w_radps: (N, 3) the wheel odometry's twist.
        meas_v_mps, meas_w_radps: (N, 3) the reference sensor's twist.
        est_pose: (N, 3) the reference sensor's pose estimate (world x, y, yaw).
        posteriors: (N, 3) P(diverged), P(stationary), P(entrapped).
        alarms: (N,) the onboard alarm.
        height_patch: (N, P * P) the local height patch.
        tow: per rescuer index, its :class:`TowReading`.
        docking: per rover, the docking sensor's target ``(dx, dy)`` (m, own heading frame) or
            None out of range.
    """

    t_s: float
    odom_v_mps: np.ndarray
    odom_w_radps: np.ndarray
    meas_v_mps: np.ndarray
    meas_w_radps: np.ndarray
    est_pose: np.ndarray
    posteriors: np.ndarray
    alarms: np.ndarray
    height_patch: np.ndarray
    tow: dict[int, TowReading]
    docking: Sequence[tuple[float, float] | None]


def rotate_into(yaw: float, dx: float, dy: float) -> tuple[float, float]:
    """A world offset expressed in a frame with heading ``yaw``, on Python floats."""
    c, s = math.cos(yaw), math.sin(yaw)
    return c * dx + s * dy, -s * dx + c * dy


def tow_link(mission: Mission, i: int, rescuer_side: str) -> tuple[int, str, int, str] | None:
    """``(rig owner, own tow side, other rover, other's tow side)`` of rover ``i``'s rescue, if any.

    For a rescuer its own rig and the victim's hook; for a victim whose rescue
    has a rescuer, that rescuer's rig and claw.
    """
    rescue = mission.rescue_for_rescuer(i)
    if rescue is not None:
        return i, rescuer_side, rescue.victim, rescue.side
    rescue = mission.rescue_for_victim(i)
    if rescue is not None and rescue.rescuer is not None:
        return rescue.rescuer, rescue.side, rescue.rescuer, rescuer_side
    return None


def read_docking_sensor(
    mission: Mission,
    true_pose: np.ndarray,
    tow: dict[int, TowReading],
    rescuer_side: str,
    range_m: float,
    rng: np.random.Generator,
) -> list[tuple[float, float] | None]:
    """Per rover, the noisy offset from its tow point in use to its peer's, in its own heading frame.

    The offset is the horizontal part of the rig's claw-to-hook vector
    (:attr:`TowReading.claw_to_hook_m`, reversed for the victim): the very points the claw's
    capture test and the line use, pitch and roll included (a pitched rover's tow point is
    nearer its centre in plan view than on flat ground). The claw's own verdict on the 3-D
    distance is the observation's ``tow_in_capture``. Only rovers in a rescue have a target;
    beyond ``range_m`` (3-D) the sensor sees nothing. Noise is drawn in rover order, only for
    rovers that see their target.
    """
    poses = true_pose.tolist()
    out: list[tuple[float, float] | None] = []
    for i in range(len(poses)):
        link = tow_link(mission, i, rescuer_side)
        owner = link[0] if link is not None else None
        reading = tow.get(owner) if owner is not None else None
        if reading is None:
            out.append(None)
            continue
        sign = 1.0 if owner == i else -1.0  # the victim looks from its hook to the claw
        d = [sign * c for c in reading.claw_to_hook_m]
        if not math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) <= range_m:
            out.append(None)
            continue
        noise = rng.normal(0.0, DOCKING_SENSOR_NOISE_M, 2)
        dx, dy = rotate_into(poses[i][2], d[0], d[1])
        out.append((dx + noise[0], dy + noise[1]))
    return out


class ObservationBuilder:
    """Fills the mission observation of ``n`` rovers (see the module docstring).

    Args:
        n: number of rovers.
        height_patch_size: cells per side of the height patch.
        rescuer_side: the tow point that carries a rescuer's claw.
        tow_x_m: body-frame x (m) of the ``front`` and ``rear`` tow points.
    """

    def __init__(self, n: int, height_patch_size: int, rescuer_side: str, tow_x_m: dict[str, float]) -> None:
        self.n = n
        self.rescuer_side = rescuer_side
        self.tow_x_m = dict(tow_x_m)
        self.low, self.high = obs_bounds(height_patch_size)
        self._patch = obs_layout(height_patch_size)["height_patch"]

    def build(self, mission: Mission, inputs: ObservationInputs) -> np.ndarray:
        """The (N, size) float32 observations, clipped to their bounds."""
        own = zip(
            inputs.odom_v_mps.tolist(),
            inputs.odom_w_radps.tolist(),
            inputs.meas_v_mps.tolist(),
            inputs.meas_w_radps.tolist(),
            np.asarray(inputs.est_pose, dtype=float).tolist(),
            inputs.posteriors.tolist(),
            inputs.alarms.tolist(),
            strict=True,
        )
        rows = [self._row(mission, inputs, i, *values) for i, values in enumerate(own)]
        patch = self._patch
        obs = np.empty((self.n, len(self.low)))
        obs[:, : patch.start] = rows
        obs[:, patch] = inputs.height_patch
        np.minimum(obs, self.high, out=obs)
        np.maximum(obs, self.low, out=obs)
        return obs.astype(np.float32)

    def _row(
        self,
        mission: Mission,
        inp: ObservationInputs,
        i: int,
        odom_v: list[float],
        odom_w: list[float],
        meas_v: list[float],
        meas_w: list[float],
        pose: list[float],
        posteriors: list[float],
        alarm: bool,
    ) -> list[float]:
        """Rover ``i``'s row before the height patch; ``odom_v`` ... ``alarm`` are row ``i`` of ``inp``."""
        idx = OBS_INDEX
        row = [0.0] * self._patch.start
        row[idx["odom_vx_mps"]], row[idx["odom_vy_mps"]] = odom_v[0], odom_v[1]
        row[idx["odom_wz_radps"]] = odom_w[2]
        row[idx["meas_vx_mps"]], row[idx["meas_vy_mps"]] = meas_v[0], meas_v[1]
        row[idx["meas_wz_radps"]] = meas_w[2]
        x, y, yaw = pose
        row[idx["x_m"]], row[idx["y_m"]] = x, y
        row[idx["cos_yaw"]], row[idx["sin_yaw"]] = math.cos(yaw), math.sin(yaw)
        row[idx["p_diverged"]], row[idx["p_stationary"]], row[idx["p_entrapped"]] = posteriors
        row[idx["alarm"]] = float(bool(alarm))
        row[idx["role_explorer"] + ROLE_INDEX[mission.role[i]]] = 1.0
        row[idx["phase_explore"] + PHASE_INDEX[mission.phase[i]]] = 1.0
        self._fill_peer(row, mission, inp.t_s, i, x, y, yaw)
        self._fill_tow(row, mission, inp, i)
        self._fill_dock(row, mission, i, x, y, yaw)
        goal = mission.waypoint(i).tolist()
        dx, dy = rotate_into(yaw, goal[0] - x, goal[1] - y)
        row[idx["waypoint_dx_m"]], row[idx["waypoint_dy_m"]] = dx, dy
        row[idx["waypoint_distance_m"]] = math.hypot(dx, dy)
        return row

    @staticmethod
    def _fill_peer(row: list[float], mission: Mission, t_s: float, i: int, x: float, y: float, yaw: float):
        """The peer's relative pose from its last radio report, and the report's age."""
        idx = OBS_INDEX
        peer = mission.peer_of(i)
        heard = mission.heard[i].get(peer) if peer is not None else None
        if heard is None:
            return
        sent_t, pose = heard
        dx, dy = rotate_into(yaw, pose[0] - x, pose[1] - y)
        row[idx["peer_dx_m"]], row[idx["peer_dy_m"]] = dx, dy
        row[idx["peer_cos_dyaw"]] = math.cos(pose[2] - yaw)
        row[idx["peer_sin_dyaw"]] = math.sin(pose[2] - yaw)
        row[idx["peer_age_s"]] = t_s - sent_t
        row[idx["peer_valid"]] = 1.0

    def _fill_dock(self, row: list[float], mission: Mission, i: int, x: float, y: float, yaw: float) -> None:
        """A rescuer's target hook and its outward heading, from the victim's last radio report."""
        rescue = mission.rescue_for_rescuer(i)
        if rescue is None:
            return
        heard = mission.heard[i].get(rescue.victim)
        if heard is None:
            return
        idx = OBS_INDEX
        pose = heard[1]
        hook = tow_point_xy(pose, self.tow_x_m[rescue.side]).tolist()
        outward = float(pose[2]) + (0.0 if rescue.side == "front" else math.pi)
        dx, dy = rotate_into(yaw, hook[0] - x, hook[1] - y)
        row[idx["dock_dx_m"]], row[idx["dock_dy_m"]] = dx, dy
        row[idx["dock_cos_dyaw"]] = math.cos(outward - yaw)
        row[idx["dock_sin_dyaw"]] = math.sin(outward - yaw)
        row[idx["dock_valid"]] = 1.0

    def _fill_tow(self, row: list[float], mission: Mission, inp: ObservationInputs, i: int) -> None:
        """Tow state and the docking sensor: for a rescuer its own rig, for a victim its rescuer's."""
        idx = OBS_INDEX
        link = tow_link(mission, i, self.rescuer_side)
        tow = inp.tow.get(link[0]) if link is not None else None
        if tow is not None:
            row[idx["tow_latched"]] = float(tow.latched)
            row[idx["tow_line_length_m"]] = tow.line_length_m
            row[idx["tow_tension"]] = tow.tension_fraction
            row[idx["tow_in_capture"]] = float(tow.in_capture)
        target = inp.docking[i]
        if target is not None:
            row[idx["target_dx_m"]], row[idx["target_dy_m"]] = target
            row[idx["target_valid"]] = 1.0
