"""Small array operations every sensor shares: read-only readings, stacking ticks, poses, noise draws."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TypeVar

import numpy as np

from rescue_env.sim.rotations import yaw_from_matrices

ReadingT = TypeVar("ReadingT", bound=tuple)


def readonly(*arrays: np.ndarray) -> None:
    """Freeze arrays handed out in readings, so that no caller can corrupt a sensor's state."""
    for a in arrays:
        a.setflags(write=False)


def stack(readings: Sequence[ReadingT]) -> ReadingT:
    """Readings of consecutive ticks stacked into one reading with a leading time axis."""
    kind = type(readings[0])
    fields = [np.stack([np.asarray(r[i]) for r in readings]) for i in range(len(kind._fields))]
    readonly(*fields)
    return kind._make(fields)


def pose_xyyaw(position: np.ndarray, matrices: np.ndarray) -> np.ndarray:
    """(N, 3) x (m), y (m), yaw (rad) from world positions (N, >=2) and body-to-world rotation matrices."""
    pose = np.empty((position.shape[0], 3))
    pose[:, :2] = position[:, :2]
    pose[:, 2] = yaw_from_matrices(matrices)
    return pose


def draw_normals(rngs: Sequence[np.random.Generator], out: np.ndarray) -> None:
    """Fill row ``i`` of ``out`` with standard normals from rover ``i``'s own stream."""
    for row, g in zip(out, rngs, strict=True):
        g.standard_normal(out=row)
