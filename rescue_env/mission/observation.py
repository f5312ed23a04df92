"""The mission observation: its layout (names, units, bounds) and the builder.

Every agent gets a float32 vector with the same layout, so parameter sharing
and the single-agent approach view can reuse it. Index it by name, never by a
magic number: ``obs[OBS_LAYOUT["peer"]]`` is the peer block and
``obs[OBS_INDEX["peer_dx_m"]]`` one component. With a non-default height patch
size use :func:`obs_layout` / :func:`obs_component_names`.

Components (own body frame = REP-103, x forward, y left; "estimated" means the
rover's own reference sensor, tracker or visual odometry):

==================  ====================================================================
``odom_twist``      ``odom_vx_mps, odom_vy_mps, odom_wz_radps``: what the wheel encoders
                    assume (the paper's x_a), body frame
``meas_twist``      ``meas_vx_mps, meas_vy_mps, meas_wz_radps``: the reference sensor's
                    measured twist (x_m), body frame
``pose``            ``x_m, y_m, cos_yaw, sin_yaw``: estimated pose in the world frame
``detector``        ``p_diverged, p_stationary, p_entrapped, alarm`` (alarm 0/1)
``role``            one-hot over ``explorer, victim, rescuer``
``phase``           one-hot over the mission phases (:data:`rescue_env.mission.phases.PHASES`)
``peer``            ``peer_dx_m, peer_dy_m, peer_cos_dyaw, peer_sin_dyaw, peer_age_s,
                    peer_valid``: the peer (the victim for a rescuer, the rescuer for a
                    victim, the nearest rover for an explorer) from its last comms
                    report (its estimated pose), relative to the own estimated pose;
                    age = now - send time; zeros and valid 0 when nothing was heard
``tow``             ``tow_latched, tow_in_capture, tow_line_length_m, tow_tension``:
                    claw closed, claw within capture distance and angle of the
                    target tow point, line paid out, tension / winch force limit
``target``          ``target_dx_m, target_dy_m, target_valid``: the docking sensor, a
                    short-range relative measurement (range ``docking_sensor_range_m``)
                    from the own tow point in use to the peer's tow point in use
                    (rescuer: claw -> victim's hook; victim: hook -> claw)
``dock``            ``dock_dx_m, dock_dy_m, dock_cos_dyaw, dock_sin_dyaw, dock_valid``: for a
                    rescuer, the victim's tow point it must latch (the hook) and the
                    hook's outward direction, in the own frame, from the victim's last
                    comms report and the hook side the mission chose; zeros and valid
                    0 otherwise. With ``target`` (the docking sensor, once in range) it
                    is what a docking controller or a goal-conditioned policy needs
``waypoint``        ``waypoint_dx_m, waypoint_dy_m, waypoint_distance_m``: the current
                    goal relative to the own estimated pose; for a rescuer the
                    docking pose derived from the victim's last report, otherwise
                    the route waypoint
``height_patch``    ``height_i_j``: ground height (m) minus the height under the own
                    centre on a square grid in the own frame (``i`` along x from
                    behind to ahead, ``j`` along y from right to left); rocks and
                    hazards count at their top height
==================  ====================================================================

Every component is clipped to the finite bounds of :func:`obs_bounds`.
"""

from __future__ import annotations

import numpy as np

from rescue_env.mission.phases import PHASES, ROLES

TWIST_LIMIT_MPS = 2.0
YAW_RATE_LIMIT_RADPS = 4.0
POSITION_LIMIT_M = 100.0
RELATIVE_LIMIT_M = 50.0
AGE_LIMIT_S = 60.0
LINE_LIMIT_M = 10.0
TENSION_LIMIT = 10.0
HEIGHT_LIMIT_M = 2.0


def obs_component_names(patch_size: int = 7) -> tuple[str, ...]:
    names = [
        "odom_vx_mps",
        "odom_vy_mps",
        "odom_wz_radps",
        "meas_vx_mps",
        "meas_vy_mps",
        "meas_wz_radps",
        "x_m",
        "y_m",
        "cos_yaw",
        "sin_yaw",
        "p_diverged",
        "p_stationary",
        "p_entrapped",
        "alarm",
    ]
    names += [f"role_{r}" for r in ROLES]
    names += [f"phase_{p}" for p in PHASES]
    names += ["peer_dx_m", "peer_dy_m", "peer_cos_dyaw", "peer_sin_dyaw", "peer_age_s", "peer_valid"]
    names += ["tow_latched", "tow_in_capture", "tow_line_length_m", "tow_tension"]
    names += ["target_dx_m", "target_dy_m", "target_valid"]
    names += ["dock_dx_m", "dock_dy_m", "dock_cos_dyaw", "dock_sin_dyaw", "dock_valid"]
    names += ["waypoint_dx_m", "waypoint_dy_m", "waypoint_distance_m"]
    names += [f"height_{i}_{j}" for i in range(patch_size) for j in range(patch_size)]
    return tuple(names)


def obs_layout(patch_size: int = 7) -> dict[str, slice]:
    """Block name -> slice of the observation vector."""
    sizes = [
        ("odom_twist", 3),
        ("meas_twist", 3),
        ("pose", 4),
        ("detector", 4),
        ("role", len(ROLES)),
        ("phase", len(PHASES)),
        ("peer", 6),
        ("tow", 4),
        ("target", 3),
        ("dock", 5),
        ("waypoint", 3),
        ("height_patch", patch_size * patch_size),
    ]
    out, start = {}, 0
    for name, size in sizes:
        out[name] = slice(start, start + size)
        start += size
    return out


def obs_bounds(patch_size: int = 7) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) float32 bounds of every component."""
    names = obs_component_names(patch_size)
    high = np.ones(len(names), dtype=np.float32)
    low = np.zeros(len(names), dtype=np.float32)
    limits = {
        "odom_vx_mps": TWIST_LIMIT_MPS,
        "odom_vy_mps": TWIST_LIMIT_MPS,
        "odom_wz_radps": YAW_RATE_LIMIT_RADPS,
        "meas_vx_mps": TWIST_LIMIT_MPS,
        "meas_vy_mps": TWIST_LIMIT_MPS,
        "meas_wz_radps": YAW_RATE_LIMIT_RADPS,
        "x_m": POSITION_LIMIT_M,
        "y_m": POSITION_LIMIT_M,
        "cos_yaw": 1.0,
        "sin_yaw": 1.0,
        "peer_dx_m": RELATIVE_LIMIT_M,
        "peer_dy_m": RELATIVE_LIMIT_M,
        "peer_cos_dyaw": 1.0,
        "peer_sin_dyaw": 1.0,
        "target_dx_m": RELATIVE_LIMIT_M,
        "target_dy_m": RELATIVE_LIMIT_M,
        "dock_dx_m": RELATIVE_LIMIT_M,
        "dock_dy_m": RELATIVE_LIMIT_M,
        "dock_cos_dyaw": 1.0,
        "dock_sin_dyaw": 1.0,
        "waypoint_dx_m": RELATIVE_LIMIT_M,
        "waypoint_dy_m": RELATIVE_LIMIT_M,
    }
    for k, name in enumerate(names):
        if name in limits:
            low[k], high[k] = -limits[name], limits[name]
        elif name.startswith("height_"):
            low[k], high[k] = -HEIGHT_LIMIT_M, HEIGHT_LIMIT_M
    for name, limit in (
        ("peer_age_s", AGE_LIMIT_S),
        ("tow_line_length_m", LINE_LIMIT_M),
        ("tow_tension", TENSION_LIMIT),
        ("waypoint_distance_m", 2 * RELATIVE_LIMIT_M),
    ):
        high[names.index(name)] = limit
    return low, high


OBS_NAMES = obs_component_names()
OBS_LAYOUT = obs_layout()
OBS_INDEX = {name: i for i, name in enumerate(OBS_NAMES)}
OBS_SIZE = len(OBS_NAMES)
#: Components of the layout before the ``dock`` block was added (policies trained on it read
#: :func:`without_dock`).
LEGACY_OBS_SIZE = OBS_SIZE - (OBS_LAYOUT["dock"].stop - OBS_LAYOUT["dock"].start)


def without_dock(observation: np.ndarray, patch_size: int = 7) -> np.ndarray:
    """An observation (..., size) in the layout without the ``dock`` block (for older policies)."""
    dock = obs_layout(patch_size)["dock"]
    obs = np.asarray(observation)
    return np.concatenate([obs[..., : dock.start], obs[..., dock.stop :]], axis=-1)


def rotate_into(yaw: np.ndarray, dx: np.ndarray, dy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World offsets expressed in a frame with heading ``yaw`` (vectorised)."""
    c, s = np.cos(yaw), np.sin(yaw)
    return c * dx + s * dy, -s * dx + c * dy
