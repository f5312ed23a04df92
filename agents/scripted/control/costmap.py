"""2-D cost grids for the planner: built from a height map and a list of known obstacles.

Grid convention: ``cost[iy, ix]`` covers the world square
``origin_m + (ix, iy) * cell_m`` to ``origin_m + (ix + 1, iy + 1) * cell_m``, so rows
run along world y and columns along world x (the same layout as a height map
sampled on a regular x-y grid). A finite cost ``c >= 0`` is an extra traversal
cost: crossing the cell costs ``(1 + c)`` per metre. ``inf`` is blocked.
Anything outside the grid is treated as blocked by the collision checks: the
planner does not drive where it has no map.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from detector.validation import checked, non_negative_float, positive_float, validate_fields


@dataclass(frozen=True, eq=False)
class CostGrid:
    """A cost array with its placement in the world. Read-only once built."""

    cost: np.ndarray
    """(ny, nx) float: >= 0 extra cost per metre, ``inf`` = blocked."""
    origin_m: tuple[float, float]
    """World (x, y) of the outer corner of cell [0, 0]."""
    cell_m: float

    def __post_init__(self) -> None:
        cost = np.array(self.cost, dtype=float)
        if cost.ndim != 2 or min(cost.shape) < 1:
            raise ValueError(f"CostGrid.cost must be a non-empty 2-D array, got shape {cost.shape}")
        if np.isnan(cost).any():
            raise ValueError("CostGrid.cost contains NaN; use inf for blocked cells")
        if (cost < 0).any():
            raise ValueError(f"CostGrid.cost must be >= 0 (inf = blocked), got min {cost.min()!r}")
        cell_m = positive_float("CostGrid.cell_m", self.cell_m)
        origin = np.asarray(self.origin_m, dtype=float)
        if origin.shape != (2,) or not np.all(np.isfinite(origin)):
            raise ValueError(f"CostGrid.origin_m must be a finite (x, y), got {self.origin_m!r}")
        cost.setflags(write=False)
        object.__setattr__(self, "cost", cost)
        object.__setattr__(self, "origin_m", (float(origin[0]), float(origin[1])))
        object.__setattr__(self, "cell_m", cell_m)

    @property
    def shape(self) -> tuple[int, int]:
        return self.cost.shape

    @property
    def blocked(self) -> np.ndarray:
        return np.isinf(self.cost)

    def cell_centres_m(self) -> tuple[np.ndarray, np.ndarray]:
        """World x of each column centre and y of each row centre."""
        ny, nx = self.shape
        xs = self.origin_m[0] + (np.arange(nx) + 0.5) * self.cell_m
        ys = self.origin_m[1] + (np.arange(ny) + 0.5) * self.cell_m
        return xs, ys

    def with_obstacles(self, obstacles: Sequence[Sequence[float]] | np.ndarray) -> CostGrid:
        """A copy with every cell whose centre lies inside a circle ``(x, y, radius_m)`` blocked."""
        cost = self.cost.copy()
        cost[obstacle_mask(self, obstacles)] = np.inf
        return CostGrid(cost, self.origin_m, self.cell_m)


def _as_circles(obstacles: Sequence[Sequence[float]] | np.ndarray) -> np.ndarray:
    circles = np.array(obstacles, dtype=float)
    if circles.size == 0:
        return np.zeros((0, 3))
    if circles.ndim != 2 or circles.shape[1] != 3:
        raise ValueError(f"obstacles must be a list of (x, y, radius_m), got shape {circles.shape}")
    if not np.all(np.isfinite(circles)):
        raise ValueError("obstacles must be finite")
    if (circles[:, 2] <= 0).any():
        raise ValueError(f"obstacle radius_m must be positive, got {circles[:, 2].min()!r}")
    return circles


def obstacle_mask(grid: CostGrid, obstacles: Sequence[Sequence[float]] | np.ndarray) -> np.ndarray:
    """Cells whose centre lies inside any of the circles ``(x, y, radius_m)``."""
    circles = _as_circles(obstacles)
    xs, ys = grid.cell_centres_m()
    mask = np.zeros(grid.shape, dtype=bool)
    for x, y, r in circles:
        # Only the bounding box of each circle is touched, so many small rocks stay cheap.
        ix0, ix1 = np.searchsorted(xs, [x - r, x + r])
        iy0, iy1 = np.searchsorted(ys, [y - r, y + r])
        if ix0 >= ix1 or iy0 >= iy1:
            continue
        dx = xs[ix0:ix1][None, :] - x
        dy = ys[iy0:iy1][:, None] - y
        mask[iy0:iy1, ix0:ix1] |= dx * dx + dy * dy <= r * r
    return mask


@dataclass(frozen=True)
class TerrainThresholds:
    """When terrain is impassable, and how much passable slope costs."""

    max_slope: float = checked(0.35, positive_float)
    """Largest traversable slope, rise over run (0.35 is about 19 degrees)."""
    max_step_m: float = checked(0.04, positive_float)
    """Largest height relief (max - min) inside ``step_window_m``. A little under the
    0.05 m ground clearance at which ridges and rocks high-centre the simulated
    rover, so the rescuer never drives into the victim's trap."""
    step_window_m: float = checked(0.3, positive_float)
    """Side of the square window the relief is measured in (about a wheel's footprint)."""
    slope_cost_weight: float = checked(1.0, non_negative_float)
    """Extra cost per metre at ``max_slope``, growing linearly from 0 on flat ground."""

    def __post_init__(self) -> None:
        validate_fields(self)


def build_cost_grid(
    height_m: np.ndarray,
    cell_m: float,
    origin_m: tuple[float, float] = (0.0, 0.0),
    obstacles: Sequence[Sequence[float]] | np.ndarray = (),
    thresholds: TerrainThresholds | None = None,
) -> CostGrid:
    """A cost grid from a height map ``height_m[iy, ix]`` and known circular obstacles.

    A cell is blocked when its slope exceeds ``max_slope``, when the relief in
    the window around it exceeds ``max_step_m``, or when its centre is inside an
    obstacle circle ``(x, y, radius_m)``; a passable cell costs in proportion to
    its slope. Obstacles are *not* inflated here: the planner inflates by the
    rover's footprint and its safety margin.
    """
    th = thresholds or TerrainThresholds()
    h = np.array(height_m, dtype=float)
    if h.ndim != 2 or min(h.shape) < 2:
        raise ValueError(f"height_m must be a 2-D array of at least 2 x 2 cells, got shape {h.shape}")
    if not np.all(np.isfinite(h)):
        raise ValueError("height_m must be finite everywhere")
    positive_float("cell_m", cell_m)
    gy, gx = np.gradient(h, cell_m)
    slope = np.hypot(gx, gy)
    relief = _window_relief(h, max(1, int(round(th.step_window_m / cell_m))))
    cost = th.slope_cost_weight * np.minimum(slope / th.max_slope, 1.0)
    cost[(slope > th.max_slope) | (relief > th.max_step_m)] = np.inf
    grid = CostGrid(cost, origin_m, cell_m)
    return grid.with_obstacles(obstacles) if len(obstacles) else grid


def _window_relief(h: np.ndarray, window: int) -> np.ndarray:
    """max - min of ``h`` over a ``window``-cell square around each cell (edge-padded)."""
    lo = window // 2
    hi = window - 1 - lo
    padded = np.pad(h, ((lo, hi), (lo, hi)), mode="edge")
    views = np.lib.stride_tricks.sliding_window_view(padded, (window, window))
    return views.max(axis=(-2, -1)) - views.min(axis=(-2, -1))


def distance_to_blocked_m(blocked: np.ndarray, cell_m: float, max_distance_m: float) -> np.ndarray:
    """Euclidean distance (m) from each cell centre to the nearest blocked cell centre, capped.

    Exact up to ``max_distance_m`` (then it reads ``max_distance_m``). Two
    separable passes: the column-wise distance to the nearest blocked cell comes
    from running index scans, then the row-wise lower envelope of
    ``g(l)^2 + (j - l)^2`` is taken over the few columns within the cap, so the
    cost is a handful of whole-array operations rather than a Python loop per cell.
    """
    ny, nx = blocked.shape
    cap = int(math.ceil(max_distance_m / cell_m))
    big = float(ny + nx + cap + 1)
    rows = np.arange(ny, dtype=float)[:, None]
    last = np.where(blocked, rows, -np.inf)
    last = np.maximum.accumulate(last, axis=0)
    nxt = np.where(blocked, rows, np.inf)
    nxt = np.minimum.accumulate(nxt[::-1], axis=0)[::-1]
    g = np.minimum(rows - last, nxt - rows)
    g = np.minimum(g, big)
    g2 = g * g
    best = g2.copy()
    for dj in range(1, cap + 1):
        shift2 = float(dj * dj)
        best[:, dj:] = np.minimum(best[:, dj:], g2[:, :-dj] + shift2)
        best[:, :-dj] = np.minimum(best[:, :-dj], g2[:, dj:] + shift2)
    return np.minimum(np.sqrt(best) * cell_m, max_distance_m)
