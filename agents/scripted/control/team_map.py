"""The scripted team's prior map: the terrain's height grid and its blocking obstacles, for planning.

The mission environment hands every team the map a mission planner would have
from orbit (``RoverRescueEnv.known_map()``: the height grid and the obstacle
list with footprints), once per episode. :class:`TeamMap` turns it into a
:class:`~agents.scripted.control.costmap.CostGrid`: cells too steep or too rough are
blocked (``TerrainThresholds``), and so is every cell inside the footprint of
a *blocking* obstacle (hazards, boulders; the small rocks a rover drives over
are not blocking). Footprints are rasterised as the polygons they are, not as
their enclosing circles: a sand trap's circle would swallow the docking
approach to a rover stuck inside it.

Flat ground has no height grid (the terrain is an infinite plane); the map
then covers the rovers' surroundings with a flat grid.

Planners are built on demand with extra circular keep-outs (the peer rover,
whose position changes); the height grid and the footprints are rasterised
once.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import MISSING, dataclass, replace

import numpy as np

from agents.scripted.control.costmap import CostGrid, TerrainThresholds, build_cost_grid, obstacle_mask
from agents.scripted.control.path import Path
from agents.scripted.control.planner import HybridAStarPlanner, NoPathError, PlannerConfig
from detector.validation import checked, instance_of, positive_float, validate_fields
from rescue_env.mission.geometry import RoverSpec


@dataclass(frozen=True)
class MapConfig:
    """How the prior map is turned into a planning grid."""

    thresholds: TerrainThresholds = checked(
        MISSING, instance_of(TerrainThresholds), default_factory=TerrainThresholds
    )
    flat_margin_m: float = checked(8.0, positive_float)
    """On flat ground, the grid spans the rovers' positions plus this margin on every side."""
    flat_cell_m: float = checked(0.1, positive_float)

    def __post_init__(self) -> None:
        validate_fields(self)


def polygon_mask(grid: CostGrid, polygon: Sequence[Sequence[float]]) -> np.ndarray:
    """Cells whose centre lies inside a convex polygon given counter-clockwise."""
    poly = np.asarray(polygon, dtype=float)
    if poly.ndim != 2 or poly.shape[1] != 2 or len(poly) < 3 or not np.all(np.isfinite(poly)):
        raise ValueError(f"polygon must be a finite (M >= 3, 2) array of corners, got shape {poly.shape}")
    xs, ys = grid.cell_centres_m()
    mask = np.zeros(grid.shape, dtype=bool)
    # Only the polygon's bounding box is tested cell by cell.
    ix0, ix1 = np.searchsorted(xs, [poly[:, 0].min(), poly[:, 0].max()])
    iy0, iy1 = np.searchsorted(ys, [poly[:, 1].min(), poly[:, 1].max()])
    if ix0 >= ix1 or iy0 >= iy1:
        return mask
    px = xs[ix0:ix1][None, :]
    py = ys[iy0:iy1][:, None]
    inside = np.ones((iy1 - iy0, ix1 - ix0), dtype=bool)
    for a, b in zip(poly, np.roll(poly, -1, axis=0), strict=True):
        inside &= (b[0] - a[0]) * (py - a[1]) - (b[1] - a[1]) * (px - a[0]) >= 0.0
    mask[iy0:iy1, ix0:ix1] = inside
    return mask


class TeamMap:
    """A planning grid from a prior map; makes Hybrid A* planners with extra keep-out discs."""

    def __init__(self, grid: CostGrid, spec: RoverSpec, planner_config: PlannerConfig | None = None):
        if not isinstance(grid, CostGrid):
            raise ValueError(f"grid must be a CostGrid, got {type(grid).__name__}")
        self.grid = grid
        self.spec = spec
        self.planner_config = planner_config or PlannerConfig()
        self._base: HybridAStarPlanner | None = None

    @classmethod
    def from_known_map(
        cls,
        known_map: Mapping,
        around_xy: np.ndarray,
        spec: RoverSpec,
        planner_config: PlannerConfig | None = None,
        config: MapConfig | None = None,
    ) -> TeamMap:
        """Build from ``RoverRescueEnv.known_map()``; ``around_xy`` (N, 2) places a flat map."""
        config = config or MapConfig()
        missing = [k for k in ("heights_m", "origin_m", "cell_m", "obstacles") if k not in known_map]
        if missing:
            raise ValueError(f"known_map is missing {missing}; expected RoverRescueEnv.known_map()")
        heights = np.asarray(known_map["heights_m"], dtype=float)
        if heights.ndim != 2:
            raise ValueError(f"known_map['heights_m'] must be 2-D, got shape {heights.shape}")
        cell = float(known_map["cell_m"])
        if min(heights.shape) >= 2:
            # The terrain samples heights at grid vertices, heights[i, j] at origin + (i, j) * cell;
            # the cost grid is cell-centred and indexed [iy, ix], hence the shift and transpose.
            ox, oy = (float(v) - cell / 2 for v in known_map["origin_m"])
            grid = build_cost_grid(heights.T, cell, (ox, oy), thresholds=config.thresholds)
        else:
            pts = np.asarray(around_xy, dtype=float).reshape(-1, 2)
            if len(pts) == 0 or not np.all(np.isfinite(pts)):
                raise ValueError("around_xy must hold finite (x, y) positions to place a flat map")
            lo = pts.min(axis=0) - config.flat_margin_m
            hi = pts.max(axis=0) + config.flat_margin_m
            shape = tuple(int(math.ceil(v)) for v in (hi - lo)[::-1] / config.flat_cell_m)
            grid = CostGrid(np.zeros(shape), (float(lo[0]), float(lo[1])), config.flat_cell_m)
        cost = np.array(grid.cost)
        for obstacle in known_map["obstacles"]:
            if not getattr(obstacle, "blocking", True):
                continue
            footprint = getattr(obstacle, "footprint_m", ())
            if len(footprint) >= 3:
                cost[polygon_mask(grid, footprint)] = np.inf
            else:
                cx, cy = obstacle.center_m
                cost[obstacle_mask(grid, [(cx, cy, obstacle.radius_m)])] = np.inf
        return cls(CostGrid(cost, grid.origin_m, grid.cell_m), spec, planner_config)

    def planner(
        self, discs: Sequence[tuple[float, float, float]] = (), allow_reverse: bool = True
    ) -> HybridAStarPlanner:
        """A planner on this map with extra blocked discs ``(x, y, radius_m)`` (e.g. a rover).

        ``allow_reverse=False`` plans forward-only paths (see :class:`PlannerConfig`).
        """
        config = self.planner_config
        if config.allow_reverse != allow_reverse:
            config = replace(config, allow_reverse=allow_reverse)
        if len(discs) == 0 and allow_reverse == self.planner_config.allow_reverse:
            if self._base is None:
                self._base = HybridAStarPlanner(self.grid, self.spec, config)
            return self._base
        grid = self.grid.with_obstacles(discs) if len(discs) else self.grid
        return HybridAStarPlanner(grid, self.spec, config)

    def plan(
        self,
        start: np.ndarray,
        goal: np.ndarray,
        discs: Sequence[tuple[float, float, float]] = (),
        tolerance_m: float | None = None,
        tolerance_rad: float | None = None,
        cost: Callable[[Path], float] | None = None,
    ) -> Path:
        """A path from ``start`` to ``goal`` (or :class:`NoPathError`); see :meth:`plan_each`."""
        path = self.plan_each(start, [goal], discs, tolerance_m, tolerance_rad, cost)[0]
        if isinstance(path, NoPathError):
            raise path
        return path

    def plan_each(
        self,
        start: np.ndarray,
        goals: Sequence[np.ndarray],
        discs: Sequence[tuple[float, float, float]] = (),
        tolerance_m: float | None = None,
        tolerance_rad: float | None = None,
        cost: Callable[[Path], float] | None = None,
    ) -> list[Path | NoPathError]:
        """A path to each of several goals on the same map (the planners are built once).

        Two searches per goal: forward-only and with reverse legs. The planner ends a
        search on its first collision-free Dubins shot, and an all-reverse shot can be
        the only one that clears a nearby obstacle: a long blind reverse at reverse speed
        where a forward path a little longer exists; a forward-only search can instead
        loop far round where a short three-point turn would do. With ``cost`` (e.g. the
        drive time) the cheaper of the two is kept; without it the forward path when
        there is one. A goal with no path gets its :class:`NoPathError`.
        """
        forward = self.planner(discs, allow_reverse=False)
        both = self.planner(discs) if self.planner_config.allow_reverse else None
        out: list[Path | NoPathError] = []
        for goal in goals:
            found: list[Path] = []
            error: NoPathError | None = None
            for planner in (forward, both):
                if planner is None or (found and cost is None):
                    continue
                try:
                    found.append(planner.plan(start, goal, tolerance_m, tolerance_rad))
                except NoPathError as exc:
                    error = exc
            if not found:
                out.append(error)
            else:
                out.append(min(found, key=cost) if cost is not None else found[0])
        return out

    def blocked_at(self, xy: np.ndarray) -> bool:
        """Whether the (un-inflated) cell under a world point is blocked or off the map."""
        ox, oy = self.grid.origin_m
        ny, nx = self.grid.shape
        ix = int(math.floor((xy[0] - ox) / self.grid.cell_m))
        iy = int(math.floor((xy[1] - oy) / self.grid.cell_m))
        if not (0 <= ix < nx and 0 <= iy < ny):
            return True
        return bool(np.isinf(self.grid.cost[iy, ix]))
