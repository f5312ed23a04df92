"""A drivable path: reference poses with their direction of travel and curvature."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from rescue_env.mission.geometry import as_pose, integrate_arc


@dataclass(frozen=True, eq=False)
class Path:
    """Rear-axle reference poses ``(x, y, yaw)`` spaced along the path.

    ``directions[i]`` is +1 (forward) or -1 (reverse): the gear used to arrive
    at pose ``i`` (pose 0 takes the gear of the first move). A change of sign
    marks a cusp, where the rover stops and changes gear. ``curvatures_1pm[i]``
    is the curvature of the move arriving at pose ``i``. Read-only once built.
    """

    poses: np.ndarray
    directions: np.ndarray
    curvatures_1pm: np.ndarray

    def __post_init__(self) -> None:
        poses = np.array(self.poses, dtype=float)
        if poses.ndim != 2 or poses.shape[1] != 3 or len(poses) < 1:
            raise ValueError(f"Path.poses must have shape (M >= 1, 3), got {poses.shape}")
        if not np.all(np.isfinite(poses)):
            raise ValueError("Path.poses must be finite")
        directions = np.array(self.directions, dtype=np.int8)
        if directions.shape != (len(poses),) or not np.all(np.abs(directions) == 1):
            raise ValueError(f"Path.directions must be {len(poses)} values of +1 or -1")
        curvatures = np.array(self.curvatures_1pm, dtype=float)
        if curvatures.shape != (len(poses),) or not np.all(np.isfinite(curvatures)):
            raise ValueError(f"Path.curvatures_1pm must be {len(poses)} finite values")
        for name, arr in (("poses", poses), ("directions", directions), ("curvatures_1pm", curvatures)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        steps = np.hypot(*np.diff(poses[:, :2], axis=0).T) if len(poses) > 1 else np.zeros(0)
        s = np.concatenate([[0.0], np.cumsum(steps)])
        s.setflags(write=False)
        object.__setattr__(self, "s_m", s)

    s_m: np.ndarray = field(init=False, repr=False)
    """Cumulative distance (m) along the poses, from pose 0."""

    @property
    def length_m(self) -> float:
        return float(self.s_m[-1])

    @property
    def goal(self) -> np.ndarray:
        return self.poses[-1].copy()

    def runs(self) -> list[tuple[int, int, int]]:
        """Maximal single-gear stretches as ``(first, last, direction)``; cusps are shared."""
        d = self.directions
        if len(d) == 1:
            return [(0, 0, int(d[0]))]
        # A run arriving in gear g covers the poses whose arriving gear is g, plus
        # the cusp pose it starts from.
        changes = np.flatnonzero(d[2:] != d[1:-1]) + 1
        bounds = [0, *changes.tolist(), len(d) - 1]
        return [(a, b, int(d[b])) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]

    @classmethod
    def from_segments(
        cls, start: object, segments: Sequence[tuple[float, float]], spacing_m: float = 0.1
    ) -> Path:
        """Sample constant-curvature segments ``(curvature_1pm, signed_length_m)`` from ``start``.

        Each segment is sampled at no more than ``spacing_m`` with the closed-form
        arc, so the poses lie exactly on the segments.
        """
        if not math.isfinite(spacing_m) or spacing_m <= 0:
            raise ValueError(f"spacing_m must be positive and finite, got {spacing_m!r}")
        pose = as_pose(start, "start")
        poses = [pose[None, :]]
        dirs: list[np.ndarray] = []
        curvs: list[np.ndarray] = []
        for k, length in segments:
            if not (math.isfinite(k) and math.isfinite(length)):
                raise ValueError(
                    f"segment (curvature_1pm, signed_length_m) must be finite, got {(k, length)!r}"
                )
            if abs(length) < 1e-9:
                continue
            n = max(1, math.ceil(abs(length) / spacing_m - 1e-9))
            samples = integrate_arc(pose, k, np.linspace(0.0, length, n + 1)[1:])
            poses.append(samples)
            dirs.append(np.full(n, 1 if length > 0 else -1))
            curvs.append(np.full(n, k))
            pose = samples[-1]
        if dirs:
            directions = np.concatenate([dirs[0][:1], *dirs])
            curvatures = np.concatenate([curvs[0][:1], *curvs])
        else:
            directions, curvatures = np.ones(1), np.zeros(1)
        all_poses = np.concatenate(poses)
        all_poses[:, 2] = (all_poses[:, 2] + math.pi) % (2 * math.pi) - math.pi
        return cls(all_poses, directions, curvatures)

    @classmethod
    def from_poses(cls, poses: np.ndarray, direction: int = 1) -> Path:
        """A single-gear path through given poses; curvature estimated from the headings."""
        p = np.array(poses, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3 or len(p) < 2:
            raise ValueError(f"poses must have shape (M >= 2, 3), got {p.shape}")
        if direction not in (1, -1):
            raise ValueError(f"direction must be +1 or -1, got {direction!r}")
        ds = np.hypot(*np.diff(p[:, :2], axis=0).T)
        if (ds <= 0).any():
            raise ValueError("poses must not repeat a position")
        dyaw = (np.diff(p[:, 2]) + math.pi) % (2 * math.pi) - math.pi
        k = dyaw / (ds * direction)
        return cls(p, np.full(len(p), direction), np.concatenate([k[:1], k]))
