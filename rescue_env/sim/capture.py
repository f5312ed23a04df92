"""The claw's capture rule: when the claw can close on a hook. Pure arithmetic, no PyBullet.

One rule for everyone who asks "captured?": the claw itself
(:meth:`rescue_env.sim.tow_line.TowLine.in_capture`, fed by
:meth:`rescue_env.sim.tow_rig.TowRig.geometry`), the mission's docking sensor
and the scripted docking controller. The distance is between the two tow points
in 3-D, as the rig places them on the rovers' bodies: on a slope a pitched
rover's tow point rises or sinks, and a claw that is level with the hook in
plan view may still be out of reach above it. The angle is between the two tow
axes projected on the ground plane (the claw's jaws open sideways, so pitch
does not misalign them).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["CAPTURE_ANGLE_RAD", "CAPTURE_DISTANCE_M", "capture_geometry", "within_capture"]

#: Default reach of the claw (m): the tow points at most this far apart in 3-D.
CAPTURE_DISTANCE_M = 0.3
#: Default angle (rad) the two tow axes may be off facing each other.
CAPTURE_ANGLE_RAD = math.radians(45.0)


def capture_geometry(
    rescuer_point: np.ndarray,
    rescuer_outward: np.ndarray,
    victim_point: np.ndarray,
    victim_outward: np.ndarray,
) -> tuple[float, float]:
    """Distance (m) between the tow points and their misalignment angle (rad).

    Points are world positions (3-D for the rule above; 2-D gives the plan-view distance).
    ``*_outward`` are unit vectors (world, 2-D or 3-D) pointing out of each
    rover through its tow point. The claw can grip when the two points face
    each other: the misalignment is the angle between the rescuer's outward
    axis and the reverse of the victim's, on the ground plane (0 = perfectly facing).
    """
    distance = float(np.linalg.norm(np.asarray(victim_point) - np.asarray(rescuer_point)))
    a = np.asarray(rescuer_outward, dtype=float)[:2]
    b = -np.asarray(victim_outward, dtype=float)[:2]
    cos = float(np.dot(a, b) / max(np.linalg.norm(a) * np.linalg.norm(b), 1e-12))
    return distance, math.acos(max(-1.0, min(1.0, cos)))


def within_capture(
    distance_m: float, misalignment_rad: float, capture_distance_m: float, capture_angle_rad: float
) -> bool:
    """The capture rule: the tow points within ``capture_distance_m`` (3-D) and facing within
    ``capture_angle_rad``."""
    return distance_m <= capture_distance_m and misalignment_rad <= capture_angle_rad
