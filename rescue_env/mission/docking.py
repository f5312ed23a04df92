"""Docking geometry on the rovers' centre lines: where a tow point is, where the rescuer docks.

World frame (REP-103), metres and radians; a pose is (x, y, yaw). Tow points
sit on the body's x axis, at ``x_body_m`` (front > 0, rear < 0); a side is
``"front"`` or ``"rear"``.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["docking_goal_pose", "hook_side", "tow_gap_m", "tow_point_xy"]


def tow_point_xy(pose: np.ndarray, x_body_m: float) -> np.ndarray:
    """World (x, y) of a tow point at ``x_body_m`` on the centre line of a rover at ``pose``."""
    return np.array([pose[0] + x_body_m * math.cos(pose[2]), pose[1] + x_body_m * math.sin(pose[2])])


def tow_gap_m(pose_a: np.ndarray, x_body_a_m: float, pose_b: np.ndarray, x_body_b_m: float) -> float:
    """Plan-view distance (m) between a tow point of one rover and a tow point of another."""
    a, b = tow_point_xy(pose_a, x_body_a_m), tow_point_xy(pose_b, x_body_b_m)
    return float(np.hypot(*(a - b)))


def docking_goal_pose(
    victim_pose: np.ndarray,
    victim_side: str,
    rescuer_side: str,
    tow_x: dict[str, float],
    gap_m: float,
) -> np.ndarray:
    """Rescuer centre (x, y, yaw) with its claw ``gap_m`` out from the victim's tow point,
    both tow points facing each other.

    ``tow_x`` maps a side to its tow point's body x (m); ``victim_side`` is
    the victim's hooked side, ``rescuer_side`` the rescuer's claw side.
    """
    vx, vy, vyaw = (float(v) for v in victim_pose[:3])
    hook = tow_point_xy(victim_pose, tow_x[victim_side])
    out_yaw = vyaw if victim_side == "front" else vyaw + math.pi  # outward through the hook
    out = np.array([math.cos(out_yaw), math.sin(out_yaw)])
    claw = hook + gap_m * out
    # The rescuer's claw axis points back at the victim: rear claw -> rescuer faces along `out`.
    yaw = out_yaw if rescuer_side == "rear" else out_yaw + math.pi
    centre = claw - tow_x[rescuer_side] * np.array([math.cos(yaw), math.sin(yaw)])
    return np.array([centre[0], centre[1], math.atan2(math.sin(yaw), math.cos(yaw))])


def hook_side(
    choice: str, victim_pose: np.ndarray, rescuer_pose: np.ndarray, front_min_ahead_m: float
) -> str:
    """The victim's tow point to hook: ``choice`` (``TowConfig.victim_side``) unless it is ``"auto"``.

    With ``"auto"``: the rear, unless the rescuer stands more than ``front_min_ahead_m`` ahead
    of the victim along its heading. A hazard lies ahead of the victim (it drove onto it), so
    the rear hook, the way back out, is the default.
    """
    if choice != "auto":
        return choice
    heading = np.array([math.cos(victim_pose[2]), math.sin(victim_pose[2])])
    ahead = float(heading @ (np.asarray(rescuer_pose[:2]) - np.asarray(victim_pose[:2])))
    return "front" if ahead > front_min_ahead_m else "rear"
