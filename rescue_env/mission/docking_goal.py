"""Docking as a goal: where a rescuer's claw is and where it should be, from the rover's own observation.

The goal frame is the victim's hook: its origin is the hook (the victim's tow
point the mission chose), its x axis points out of the victim through the hook.
A rescuer knows the hook from the victim's radio report (the observation's
``dock`` block) and, once the docking sensor sees it (the ``target`` block), its
position from that sensor, which is far more accurate at short range. Nothing
here reads ground truth.

* ``achieved_goal`` = ``(x, y, cos a, sin a)``: the claw's position in the
  hook frame (m) and the angle ``a`` of the claw's outward axis in that frame;
* ``desired_goal`` = ``(gap, 0, -1, 0)``: the claw ``gap`` metres out from the
  hook along its axis, facing it (``a = pi``).

:func:`goal_reward` is a weighted p-norm distance between the two (HighwayEnv's
parking reward), vectorised over batches for hindsight relabelling, minus a
penalty for a step that ended in a collision or a flip.
"""

from __future__ import annotations

import math

import numpy as np

from rescue_env.mission.observation import OBS_INDEX, obs_bounds, obs_component_names

#: The mission observation's components a docking policy sees: everything the rover knows but its
#: absolute position and heading, its role and phase (always "rescuer", "approaching"), in this order.
POLICY_COMPONENTS = (
    "odom_vx_mps",
    "odom_vy_mps",
    "odom_wz_radps",
    "meas_vx_mps",
    "meas_vy_mps",
    "meas_wz_radps",
    "p_entrapped",
    "alarm",
    "peer_dx_m",
    "peer_dy_m",
    "peer_cos_dyaw",
    "peer_sin_dyaw",
    "peer_age_s",
    "peer_valid",
    "tow_latched",
    "tow_in_capture",
    "tow_line_length_m",
    "tow_tension",
    "target_dx_m",
    "target_dy_m",
    "target_valid",
    "dock_dx_m",
    "dock_dy_m",
    "dock_cos_dyaw",
    "dock_sin_dyaw",
    "dock_valid",
    "waypoint_dx_m",
    "waypoint_dy_m",
    "waypoint_distance_m",
)
GOAL_SIZE = 4
#: Position (m) bound of a goal in the hook frame.
GOAL_LIMIT_M = 50.0


def policy_indices(patch_size: int = 7) -> np.ndarray:
    """Indices into the mission observation of the components a docking policy sees (patch last)."""
    names = obs_component_names(patch_size)
    patch = [k for k, name in enumerate(names) if name.startswith("height_")]
    return np.array([OBS_INDEX[name] for name in POLICY_COMPONENTS] + patch)


def policy_bounds(patch_size: int = 7) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) float32 bounds of the policy's observation."""
    low, high = obs_bounds(patch_size)
    index = policy_indices(patch_size)
    return low[index], high[index]


def goal_bounds() -> tuple[np.ndarray, np.ndarray]:
    high = np.array([GOAL_LIMIT_M, GOAL_LIMIT_M, 1.0, 1.0], dtype=np.float32)
    return -high, high


def desired_goal(gap_m: float) -> np.ndarray:
    """The docked claw: ``gap_m`` out from the hook along its axis, facing it."""
    return np.array([gap_m, 0.0, -1.0, 0.0], dtype=np.float32)


def achieved_goal(observation: np.ndarray, claw_x_m: float) -> np.ndarray:
    """The claw in the hook frame, ``(..., 4)``, from mission observations ``(..., size)``.

    ``claw_x_m`` is the body-frame x of the rescuer's claw (its rear tow point, negative). An
    observation without a known hook (``dock_valid`` 0) gives zeros.
    """
    obs = np.asarray(observation, dtype=np.float64)
    i = OBS_INDEX
    seen = obs[..., i["target_valid"]] > 0.5
    # The docking sensor measures from the claw to the hook in the own body frame.
    hook_x = np.where(seen, claw_x_m + obs[..., i["target_dx_m"]], obs[..., i["dock_dx_m"]])
    hook_y = np.where(seen, obs[..., i["target_dy_m"]], obs[..., i["dock_dy_m"]])
    phi = np.arctan2(obs[..., i["dock_sin_dyaw"]], obs[..., i["dock_cos_dyaw"]])
    c, s = np.cos(phi), np.sin(phi)
    dx, dy = claw_x_m - hook_x, -hook_y
    # The rear claw points out backwards (angle pi in the body frame): pi - phi in the hook frame.
    out = np.stack([c * dx + s * dy, -s * dx + c * dy, np.cos(math.pi - phi), np.sin(math.pi - phi)], -1)
    known = (obs[..., i["dock_valid"]] > 0.5)[..., None]
    return np.where(known, out, 0.0).astype(np.float32)


def claw_capture(achieved: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(distance m, misalignment rad) of the claw to the hook, from achieved goals (..., 4)."""
    a = np.asarray(achieved, dtype=np.float64)
    distance = np.hypot(a[..., 0], a[..., 1])
    # Facing the hook means an outward angle of pi in the hook frame.
    misalignment = np.abs(np.arctan2(-a[..., 3], -a[..., 2]))
    return distance, misalignment


def goal_reward(
    achieved: np.ndarray,
    desired: np.ndarray,
    penalised: np.ndarray | bool,
    weights: tuple[float, float, float, float],
    power: float,
    penalty: float,
) -> np.ndarray:
    """``-(sum_i w_i |achieved_i - desired_i|) ** power - penalty * penalised``, over batches."""
    a = np.asarray(achieved, dtype=np.float64)
    d = np.asarray(desired, dtype=np.float64)
    distance = np.abs(a - d) @ np.asarray(weights, dtype=np.float64)
    return -np.power(distance, power) - penalty * np.asarray(penalised, dtype=np.float64)


#: Distances (m) out along the docking axis of the pre-dock poses the one-cusp paths of
#: :func:`docking_path_m` pass (the scripted rescuer's U-turn to its pre-dock pose is one).
PRE_DOCK_M = np.array([1.0, 1.75, 2.5, 3.5])
#: The pre-dock poses as (x, y, yaw) offsets along the docking axis.
_PRE_DOCK_OFFSETS = np.stack([PRE_DOCK_M, np.zeros(len(PRE_DOCK_M)), np.zeros(len(PRE_DOCK_M))], -1)


def _centre_pose(goal: np.ndarray, claw_x_m: float) -> np.ndarray:
    """(..., 3) chassis-centre poses of claw goals (..., 4): a rear claw points out backwards."""
    angle = np.arctan2(goal[..., 3], goal[..., 2])
    yaw = angle + (math.pi if claw_x_m < 0 else 0.0)
    x = goal[..., 0] - claw_x_m * np.cos(yaw)
    y = goal[..., 1] - claw_x_m * np.sin(yaw)
    return np.stack([x, y, yaw], -1)


def docking_path_m(
    achieved: np.ndarray,
    desired: np.ndarray,
    claw_x_m: float,
    turn_radius_m: float,
    heading_weight_m_per_rad: float = 2.0,
    lateral_weight: float = 2.0,
) -> np.ndarray:
    """How far (m) a car-like rover must drive to bring its claw from ``achieved`` to ``desired``.

    The shorter of: the shortest path at the turning radius that ends backing the claw straight in
    (a reversed Dubins path), the one-cusp paths that first drive out in the other gear to a pose on
    the docking axis :data:`PRE_DOCK_M` out and then back in (a stand-in for the Reeds-Shepp length),
    and, where those jump (a few centimetres off the axis needs a full loop), the distance plus
    weighted heading error and axis offset. Vectorised over batches of goals.
    """
    from rescue_env.mission.dubins import dubins_length_m

    pose = _centre_pose(np.asarray(achieved, dtype=np.float64), claw_x_m)
    goal = _centre_pose(np.asarray(desired, dtype=np.float64), claw_x_m)
    dx, dy = pose[..., 0] - goal[..., 0], pose[..., 1] - goal[..., 1]
    dpsi = np.arctan2(np.sin(pose[..., 2] - goal[..., 2]), np.cos(pose[..., 2] - goal[..., 2]))
    # The claw's side goes first into the dock: a reversing car is a forward one with both headings
    # turned round, so in the turned goal frame x points into the dock along the docking axis.
    frame = goal[..., 2] + (math.pi if claw_x_m < 0 else 0.0)
    c, s = np.cos(frame), np.sin(frame)
    start = np.stack([c * dx + s * dy, -s * dx + c * dy, dpsi], -1)
    other = np.stack([-start[..., 0], -start[..., 1], dpsi], -1)
    outs = other[..., None, :] - _PRE_DOCK_OFFSETS
    # One call for the direct path and the pre-dock ones: the reward runs at every decision, and
    # the closed forms cost the same for five poses as for one.
    lengths = dubins_length_m(np.concatenate([start[..., None, :], outs], axis=-2), turn_radius_m)
    direct = lengths[..., 0]
    via = np.min(lengths[..., 1:] + PRE_DOCK_M, axis=-1)
    near = np.hypot(dx, dy) + heading_weight_m_per_rad * np.abs(dpsi) + lateral_weight * np.abs(start[..., 1])
    return np.minimum(np.minimum(direct, via), near)
