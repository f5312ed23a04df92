"""The solids hazards are built from: convex prisms lofted between two cross-sections, as ``.obj`` text.

A hazard's cross-section along one axis of its frame is a *top chain*: its
surface's (abscissa, height above the ground) points in increasing abscissa.
:func:`section` closes a chain into an outline reaching ``SINK_M`` below the
ground, :func:`prism_obj` lofts two outlines into a convex solid and
:func:`static_hull` creates it in a ``Sim``; :func:`chain_height` evaluates a
chain in numpy, so maps and height patches describe the same surface without
a physics call.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # for annotations only: the shapes load without PyBullet
    from rescue_env.sim.bullet import Sim


#: How far below the ground each hazard solid reaches (rocky ground varies by a
#: few centimetres over a hazard's footprint before levelling).
SINK_M = 0.1
ROCK_RGBA = (0.5, 0.42, 0.36, 1.0)
SAND_RGBA = (0.86, 0.74, 0.5, 1.0)

#: (abscissa m, height above the ground m) points of a surface, in increasing abscissa.
Chain = list[tuple[float, float]]
Point3 = tuple[float, float, float]


def quat_yaw(yaw_rad: float) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of a yaw about z."""
    return (0.0, 0.0, math.sin(yaw_rad / 2), math.cos(yaw_rad / 2))


def prism_obj(ends: tuple[list[Point3], list[Point3]]) -> str:
    """Wavefront .obj text of a convex solid lofted between two cross-sections.

    Each cross-section is the same number of (x, y, z) points in order around
    its outline; side faces join corresponding edges. PyBullet builds the
    collision hull from the vertices the faces use (all of them here); the
    faces also make the visual.
    """
    a, b = ends
    n = len(a)
    if len(b) != n or n < 3:
        raise ValueError(f"prism_obj needs two cross-sections of >= 3 points each, got {n} and {len(b)}")
    lines = [f"v {x:.9f} {y:.9f} {z:.9f}" for x, y, z in (*a, *b)]
    lines.append("f " + " ".join(str(k + 1) for k in reversed(range(n))))
    lines.append("f " + " ".join(str(n + k + 1) for k in range(n)))
    for k in range(n):
        k1 = (k + 1) % n
        lines.append(f"f {k + 1} {k1 + 1} {n + k1 + 1} {n + k + 1}")
    return "\n".join(lines) + "\n"


def section(chain: Chain) -> Chain:
    """A closed cross-section from a top chain: ends that meet the ground continue down at their
    slope to ``-SINK_M``, raised ends drop vertically (into a neighbouring solid)."""

    def foot(end: tuple[float, float], inner: tuple[float, float]) -> tuple[float, float]:
        if end[1] > 0.0:
            return (end[0], -SINK_M)
        slope = (inner[1] - end[1]) / (inner[0] - end[0])
        return (end[0] - SINK_M / slope, -SINK_M)

    return [foot(chain[0], chain[1]), *chain, foot(chain[-1], chain[-2])]


def prism_across(chain: Chain, half_width_m: float) -> str:
    """.obj text of a top chain along u extruded across v from ``-half_width_m`` to ``+half_width_m``."""
    outline = section(chain)
    return prism_obj(tuple([(u, v, z) for u, z in outline] for v in (-half_width_m, half_width_m)))


def chain_height(chain: Chain, a: np.ndarray) -> np.ndarray:
    """Height of a top chain at abscissae ``a``; -inf outside it."""
    xs, zs = zip(*chain, strict=True)
    z = np.interp(a, xs, zs)
    return np.where((a >= xs[0]) & (a <= xs[-1]), z, -np.inf)


def static_hull(
    sim: Sim,
    file_stem: str,
    obj_text: str,
    position_m: Point3,
    yaw_rad: float,
    friction: float,
    rgba: tuple[float, float, float, float],
) -> int:
    """A static convex body from generated .obj text, placed and yawed, with its friction; its body id."""
    path = sim.file_path(f"{file_stem}.obj", obj_text)
    body = sim.create_mesh_body(path, position_m, quat_yaw(yaw_rad), rgba)
    sim.change_dynamics(body, -1, lateralFriction=friction)
    return body
