"""Where a hazard stands: its pose on the ground, its own frame, and the ground height it is built on."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from detector.validation import checked, finite_float, tuple_of

if TYPE_CHECKING:  # for annotations only: the shapes load without PyBullet
    from rescue_env.sim.terrain import Terrain


@dataclass(frozen=True)
class HazardSite:
    """The pose every hazard has, and what follows from it; subclasses add the shape.

    The hazard frame has u along ``yaw_rad`` (the heading of a rover meeting
    the hazard head-on), v to its left, and its origin at ``position_m``, the
    hazard's reference point on the ground.

    Attributes:
        position_m: (x, y) of the reference point, world frame.
        yaw_rad: heading of the u axis, counter-clockwise from +x.
        kind: the hazard's name on maps (``Obstacle.kind``).
        has_profile: whether the hazard offers :meth:`profile_at`, a height
            profile that its footprint with one top height would misrepresent
            (a height patch then samples the profile instead).
    """

    position_m: tuple[float, float] = checked((0.0, 0.0), tuple_of(finite_float, length=2))
    yaw_rad: float = checked(0.0, finite_float)

    kind: ClassVar[str] = "hazard"
    has_profile: ClassVar[bool] = False

    def footprint_m(self) -> tuple[tuple[float, float], ...]:
        """Counter-clockwise (x, y) corners of the hazard's outline on the ground."""
        raise NotImplementedError

    def to_local(self, x_m: np.ndarray | float, y_m: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """World points (m) into the hazard frame: ``(u, v)``."""
        x = np.asarray(x_m, dtype=float) - self.position_m[0]
        y = np.asarray(y_m, dtype=float) - self.position_m[1]
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
            raise ValueError("height_above_ground_m: x_m and y_m must be finite")
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        return c * x + s * y, -s * x + c * y

    def ground_z(self, terrain: Terrain) -> float:
        """Ground height the hazard stands on (m): the highest ground under its footprint.

        Sampled at the footprint's corners, edge midpoints and centre and at
        the reference point. Taking the maximum keeps the hazard's designed
        heights above the ground everywhere over it; its solids reach
        ``SINK_M`` below, so they stay embedded on uneven ground.
        """
        pts = np.array(self.footprint_m())
        mids = (pts + np.roll(pts, -1, axis=0)) / 2
        samples = np.vstack([pts, mids, [np.mean(pts, axis=0)], [self.position_m]])
        return float(np.max(terrain.height_at(samples[:, 0], samples[:, 1])))

    def ground_position_m(self, terrain: Terrain) -> tuple[float, float, float]:
        """(x, y, z) at which the hazard's solids are placed: the reference point at :meth:`ground_z`."""
        return (float(self.position_m[0]), float(self.position_m[1]), self.ground_z(terrain))
