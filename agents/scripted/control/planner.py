"""Hybrid A* path planning for a car-like rover on a cost grid.

The search runs over continuous reference poses binned into (x, y, yaw) cells.
Each expansion drives short motion primitives (arcs at a few curvatures up to
``1 / turn_radius_m``, forward and optionally reverse at a penalty), so every
path it returns is a chain of constant-curvature arcs: curvature-feasible by
construction, with no smoothing step that could break the limit. Single-gear
Dubins shots (forward, and reverse when allowed) to the other end are tried
regularly; the first collision-free one ends the search with the goal pose
(position and heading) met exactly. Two trees grow in turn, from the start and
from the goal, so a hemmed-in end does not make the search flood the open one.

The heuristic is the larger of the obstacle-aware 2-D distance (a wavefront on
a coarser copy of the grid) and the obstacle-free Dubins length (a table around
the goal; the reverse length times ``reverse_cost_factor`` when reversing is
allowed). The wavefront also detects an enclosed goal before any search: if the
rover's centre cannot reach it even holonomically, no path exists.

The rover's body is covered by ``n_footprint_circles`` equal circles along its
axis; obstacles are inflated by that circle radius (a little more than the
half-width) plus a safety margin, so a pose is free when the circle centres lie
in free cells. Cells near obstacles cost extra so paths keep some clearance for
tracking error. Anything off the grid counts as blocked.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np

from agents.scripted.control.costmap import (
    CostGrid,
    TerrainThresholds,
    build_cost_grid,
    distance_to_blocked_m,
)
from agents.scripted.control.heuristic import DubinsTable, wavefront_distance_m
from agents.scripted.control.path import Path
from detector.validation import (
    at_least,
    boolean,
    checked,
    float_in,
    non_negative_float,
    positive_float,
    positive_int,
    validate_fields,
)
from rescue_env.mission.dubins import dubins_paths
from rescue_env.mission.geometry import RoverSpec, as_pose, integrate_arc, pose_within, wrap_angle

__all__ = [
    "CostGrid",
    "HybridAStarPlanner",
    "NoPathError",
    "PlannerConfig",
    "SearchResult",
    "TerrainThresholds",
    "build_cost_grid",
    "plan_path",
]


class NoPathError(RuntimeError):
    """No collision-free, curvature-feasible path exists (or none was found in budget)."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


@dataclass(frozen=True)
class PlannerConfig:
    """Search resolution, motion primitives, costs and tolerances of the Hybrid A* planner."""

    turn_radius_m: float = checked(1.2, positive_float)
    """Radius of the sharpest primitive. Kept above the rover's minimum (1.0 m) so the
    follower still has steering authority to correct errors on the tightest arcs."""
    safety_margin_m: float = checked(0.10, non_negative_float)
    """Clearance added to the footprint; also covers the grid's discretisation (~cell / sqrt 2)."""
    clearance_band_m: float = checked(0.5, non_negative_float)
    """Width of the band beyond the inflated obstacles in which cells cost extra."""
    clearance_cost: float = checked(1.0, non_negative_float)
    """Extra cost per metre right at the inflated boundary, fading to 0 across the band."""
    n_footprint_circles: int = checked(3, positive_int)
    xy_resolution_m: float = checked(0.2, positive_float)
    """Size of the (x, y) bins that decide when two search states count as the same."""
    yaw_bins: int = checked(72, at_least(8))
    step_m: float = checked(0.4, positive_float)
    """Arc length of one motion primitive."""
    n_steer: int = checked(5, positive_int)
    """Curvatures per gear, evenly spread over [-1, 1] / turn_radius_m (odd keeps straight)."""
    allow_reverse: bool = checked(True, boolean)
    reverse_cost_factor: float = checked(2.5, positive_float)
    """Reverse metres cost this many forward metres: reversing is blind and slow."""
    switch_cost_m: float = checked(2.0, non_negative_float)
    """Cost of every gear change (a stop and a cusp the follower must handle)."""
    steer_cost_per_m: float = checked(0.05, non_negative_float)
    """Extra cost per metre at full curvature: prefers straight driving."""
    steer_change_cost_m: float = checked(0.1, non_negative_float)
    """Cost of going from straight to full lock between primitives: discourages weaving."""
    heuristic_weight: float = checked(1.5, float_in(1.0, math.inf))
    """Weighted A* (>1 trades optimality for speed; 1 = plain A*)."""
    heuristic_cell_m: float = checked(0.3, positive_float)
    dubins_table_extent_m: float = checked(6.0, positive_float)
    """Half-width of the goal-centred table of obstacle-free Dubins distances that makes the
    heuristic heading-aware near the goal (beyond it the 2-D distance dominates anyway)."""
    bidirectional: bool = checked(True, boolean)
    """Grow a second tree backward from the goal (see :meth:`HybridAStarPlanner.search`)."""
    analytic_every: int = checked(4, positive_int)
    """Try the Dubins shot to the goal every this many expansions (and at the start)."""
    goal_tolerance_m: float = checked(0.15, positive_float)
    goal_tolerance_rad: float = checked(math.radians(8.0), positive_float)
    path_spacing_m: float = checked(0.1, positive_float)
    max_expansions: int = checked(10_000, positive_int)
    """Budget over both trees: it bounds the time a search that finds nothing takes."""

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class SearchResult:
    path: Path
    expansions: int
    """Nodes expanded before the goal was reached (a measure of the planning effort)."""


class HybridAStarPlanner:
    """Plans on one cost grid for one rover; the inflation is done once, so replans are cheap."""

    def __init__(self, grid: CostGrid, spec: RoverSpec | None = None, config: PlannerConfig | None = None):
        self.grid = grid
        self.spec = spec or RoverSpec()
        self.config = cfg = config or PlannerConfig()
        if cfg.turn_radius_m < self.spec.min_turn_radius_m:
            raise ValueError(
                f"PlannerConfig.turn_radius_m ({cfg.turn_radius_m}) is below the rover's "
                f"min_turn_radius_m ({self.spec.min_turn_radius_m}): the paths would be undrivable"
            )
        rear, front = self.spec.body_extent_x_m()
        n = cfg.n_footprint_circles
        half_len = (front - rear) / (2 * n)
        self.circle_offsets_m = rear + half_len * (2 * np.arange(n) + 1)
        self.circle_radius_m = math.hypot(half_len, self.spec.width_m / 2)
        self.inflation_m = self.circle_radius_m + cfg.safety_margin_m
        # The middle circle's centre stands for the rover in the heuristic.
        self._probe_index = n // 2

        cell = grid.cell_m
        clearance = distance_to_blocked_m(grid.blocked, cell, self.inflation_m + cfg.clearance_band_m + cell)
        inflated = clearance < self.inflation_m
        band = np.clip(1.0 - (clearance - self.inflation_m) / max(cfg.clearance_band_m, 1e-9), 0.0, 1.0)
        step_cost = np.where(np.isinf(grid.cost), 0.0, grid.cost) + cfg.clearance_cost * band
        # One blocked/zero-cost border so every lookup can clip instead of bounds-checking.
        self._blocked = np.pad(inflated, 1, constant_values=True)
        self._step_cost = np.pad(step_cost, 1, constant_values=0.0)
        self._primitives = self._build_primitives()
        self._dubins_table = DubinsTable(
            cfg.turn_radius_m,
            cfg.xy_resolution_m,
            cfg.yaw_bins,
            cfg.dubins_table_extent_m,
            cfg.reverse_cost_factor if cfg.allow_reverse else None,
        )

    # -- collision and cost lookups -------------------------------------------------

    def _cells_xy(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Indices into the padded arrays; anything off the map lands on the blocked border."""
        ox, oy = self.grid.origin_m
        ny, nx = self.grid.shape
        ix = np.clip(np.floor((x - ox) / self.grid.cell_m), -1, nx).astype(np.intp) + 1
        iy = np.clip(np.floor((y - oy) / self.grid.cell_m), -1, ny).astype(np.intp) + 1
        return iy, ix

    def _circle_centres(self, poses: np.ndarray) -> np.ndarray:
        c, s = np.cos(poses[..., 2:3]), np.sin(poses[..., 2:3])
        return np.stack(
            [poses[..., 0:1] + c * self.circle_offsets_m, poses[..., 1:2] + s * self.circle_offsets_m],
            axis=-1,
        )

    def poses_free(self, poses: np.ndarray) -> np.ndarray:
        """For (..., 3) reference poses, whether the inflated footprint is clear of obstacles."""
        p = np.asarray(poses, dtype=float)
        if p.shape[-1:] != (3,):
            raise ValueError(f"poses must have last dimension 3, got shape {p.shape}")
        centres = self._circle_centres(p)
        iy, ix = self._cells_xy(centres[..., 0], centres[..., 1])
        return ~self._blocked[iy, ix].any(axis=-1)

    def is_pose_free(self, pose: object) -> bool:
        return bool(self.poses_free(as_pose(pose))[()])

    # -- motion primitives ----------------------------------------------------------

    def _build_primitives(self) -> dict[str, np.ndarray]:
        cfg = self.config
        k_max = 1.0 / cfg.turn_radius_m
        curvatures = np.linspace(-k_max, k_max, cfg.n_steer) if cfg.n_steer > 1 else np.zeros(1)
        gears = (1, -1) if cfg.allow_reverse else (1,)
        n_samples = max(2, math.ceil(cfg.step_m / (0.5 * self.grid.cell_m)))
        s = np.linspace(0.0, cfg.step_m, n_samples + 1)[1:]
        origin = np.zeros(3)
        ks, gs, samples = [], [], []
        for g in gears:
            for k in curvatures:
                ks.append(k)
                gs.append(g)
                samples.append(integrate_arc(origin, float(k), g * s))
        local = np.array(samples)  # (P, S, 3)
        return {
            "curvature": np.array(ks),
            "gear": np.array(gs),
            "end": local[:, -1, :],
            "circles": self._circle_centres(local),  # (P, S, C, 2) in the primitive's start frame
        }

    # -- heuristic ------------------------------------------------------------------

    def _distance_field(self, goal_probe_xy: np.ndarray) -> tuple[np.ndarray, float]:
        """Obstacle-aware distance (m) from every coarse cell to the goal; the coarse cell size (m)."""
        free = ~self._blocked[1:-1, 1:-1]
        return wavefront_distance_m(
            free, self.grid.cell_m, self.grid.origin_m, self.config.heuristic_cell_m, goal_probe_xy
        )

    # -- search ---------------------------------------------------------------------

    def plan(
        self,
        start: object,
        goal: object,
        tolerance_m: float | None = None,
        tolerance_rad: float | None = None,
    ) -> Path:
        """A path from ``start`` to ``goal`` (rear-axle reference poses), or :class:`NoPathError`.

        The path ends exactly on ``goal`` when a Dubins shot connects, otherwise
        within ``tolerance_m`` and ``tolerance_rad`` of it (defaults: the config's).
        """
        return self.search(start, goal, tolerance_m, tolerance_rad).path

    def search(
        self,
        start: object,
        goal: object,
        tolerance_m: float | None = None,
        tolerance_rad: float | None = None,
    ) -> SearchResult:
        """:meth:`plan` with the search's statistics.

        Two trees grow in turn, one forward from the start toward the goal and one
        backward from the goal toward the start; each tries Dubins shots to the
        other end. Whichever end sits in open space is then reached in a few
        expansions even when the other end is hemmed in by obstacles (a hemmed-in
        goal is the usual case: the docking pose is next to the victim and its
        hazard), which is what keeps the search fast. A tree that runs out of
        states proves that no path exists at this resolution.
        """
        start_p = as_pose(start, "start")
        goal_p = as_pose(goal, "goal")
        cfg = self.config
        tol_m = cfg.goal_tolerance_m if tolerance_m is None else positive_float("tolerance_m", tolerance_m)
        tol_rad = (
            cfg.goal_tolerance_rad
            if tolerance_rad is None
            else positive_float("tolerance_rad", tolerance_rad)
        )
        if not self.is_pose_free(start_p):
            raise NoPathError(f"start pose {start_p.round(3).tolist()} collides with an (inflated) obstacle")
        if not self.is_pose_free(goal_p):
            raise NoPathError(f"goal pose {goal_p.round(3).tolist()} collides with an (inflated) obstacle")
        trees = [_Tree(self, start_p, goal_p, backward=False, tolerance=(tol_m, tol_rad))]
        if cfg.bidirectional:
            trees.append(_Tree(self, goal_p, start_p, backward=True, tolerance=(tol_m, tol_rad)))
        if not trees[0].reachable:
            raise NoPathError("goal is unreachable from start: obstacles enclose it (no free 2-D corridor)")
        expansions = 0
        while expansions < cfg.max_expansions:
            for tree in trees:
                segments = tree.step()
                expansions += 1
                if segments is not None:
                    return SearchResult(Path.from_segments(start_p, segments, cfg.path_spacing_m), expansions)
                if tree.exhausted:
                    raise NoPathError(
                        f"no feasible path: the {'backward' if tree.backward else 'forward'} search ran out "
                        f"of states after {expansions} expansions"
                    )
        raise NoPathError(f"no path found within max_expansions={cfg.max_expansions}")

    def dubins_shot(self, start: np.ndarray, goal: np.ndarray) -> list[tuple[float, float]] | None:
        """The cheapest collision-free single-gear Dubins path from ``start`` to ``goal``, or None.

        Tries the two shortest forward paths and, if reverse is allowed, the shortest
        all-reverse one (the forward path of the rover turned round, with its
        curvatures and lengths negated), cheapest first.
        """
        cfg = self.config
        candidates = [
            (length, segs) for length, segs in dubins_paths(start, goal, cfg.turn_radius_m, max_paths=2)
        ]
        if cfg.allow_reverse:
            flipped_start = np.array([start[0], start[1], start[2] + math.pi])
            flipped_goal = np.array([goal[0], goal[1], goal[2] + math.pi])
            for length, segs in dubins_paths(flipped_start, flipped_goal, cfg.turn_radius_m, max_paths=1):
                candidates.append((cfg.reverse_cost_factor * length, [(-k, -seg) for k, seg in segs]))
            candidates.sort(key=lambda c: c[0])
        spacing = 0.5 * self.grid.cell_m
        for _, segments in candidates:
            pieces = []
            pose = start
            for k, length in segments:
                n = max(1, math.ceil(abs(length) / spacing))
                samples = integrate_arc(pose, k, np.linspace(0.0, length, n + 1)[1:])
                pieces.append(samples)
                pose = samples[-1]
            if self.poses_free(np.concatenate(pieces)).all():
                return segments
        return None


class _Tree:
    """One Hybrid A* tree rooted at ``root`` and growing toward ``target``.

    A backward tree's primitive of signed length ``l`` is driven by the rover as
    ``-l`` (it walks the path from its end), so its gear costs use the opposite
    gear, its Dubins shots run from the target (the real start) to the node, and
    its heuristic is the Dubins length from the target to the node.
    """

    def __init__(
        self,
        planner: HybridAStarPlanner,
        root: np.ndarray,
        target: np.ndarray,
        backward: bool,
        tolerance: tuple[float, float],
    ):
        self.planner = planner
        self.tolerance = tolerance
        self.cfg = cfg = planner.config
        self.root, self.target, self.backward = root, target, backward
        self.exhausted = False
        prims = planner._primitives
        self.p_k = prims["curvature"]
        self.p_gear = prims["gear"]
        drive_gear = -self.p_gear if backward else self.p_gear
        self.k_max = 1.0 / cfg.turn_radius_m
        self.base_cost = np.where(drive_gear > 0, 1.0, cfg.reverse_cost_factor) * cfg.step_m
        self.steer_cost = cfg.steer_cost_per_m * cfg.step_m * np.abs(self.p_k) / self.k_max
        self.local_circles = prims["circles"]  # (P, S, C, 2)
        self.local_end = prims["end"]  # (P, 3)
        self.probe = planner.circle_offsets_m[planner._probe_index]

        self._target_probe = target[:2] + self.probe * np.array([math.cos(target[2]), math.sin(target[2])])
        self._field: np.ndarray | None = None
        # 2-D reachability is symmetric, so only the forward tree needs to test it (and build
        # its wavefront now); the backward tree builds its own on its first expansion, which
        # never comes when the forward tree's first Dubins shot already connects.
        self.reachable = backward or math.isfinite(float(self._heuristic(root[None, :])[0]))

        ox, oy = planner.grid.origin_m
        self.key_origin = (ox, oy)
        self.nx_bins = math.ceil(planner.grid.shape[1] * planner.grid.cell_m / cfg.xy_resolution_m) + 2
        root_key = int(self._keys(root[None, :])[0])
        self.node_pose = [root]
        self.node_key = [root_key]
        self.node_parent = [-1]
        self.node_prim = [-1]
        self.node_g = [0.0]
        self.best_g = {root_key: 0.0}
        self.closed: set[int] = set()
        self.heap: list[tuple[float, int, int]] = [(0.0, 0, 0)] if self.reachable else []
        self.counter = 1
        self.expansions = 0

    def _keys(self, poses: np.ndarray) -> np.ndarray:
        cfg = self.cfg
        ox, oy = self.key_origin
        ix = np.floor((poses[:, 0] - ox) / cfg.xy_resolution_m).astype(np.int64) + 1
        iy = np.floor((poses[:, 1] - oy) / cfg.xy_resolution_m).astype(np.int64) + 1
        it = np.floor((poses[:, 2] % (2 * math.pi)) * (cfg.yaw_bins / (2 * math.pi))).astype(np.int64)
        return (iy * self.nx_bins + ix) * cfg.yaw_bins + it % cfg.yaw_bins

    def _heuristic(self, poses: np.ndarray) -> np.ndarray:
        planner = self.planner
        if self._field is None:
            self._field, self.coarse = planner._distance_field(self._target_probe)
        field = self._field
        ox, oy = planner.grid.origin_m
        fy, fx = field.shape
        px = poses[:, 0] + self.probe * np.cos(poses[:, 2])
        py = poses[:, 1] + self.probe * np.sin(poses[:, 2])
        ix = np.floor((px - ox) / self.coarse).astype(np.intp)
        iy = np.floor((py - oy) / self.coarse).astype(np.intp)
        inside = (ix >= 0) & (ix < fx) & (iy >= 0) & (iy < fy)
        out = np.full(len(poses), np.inf)
        out[inside] = field[iy[inside], ix[inside]]
        if self.backward:
            dub = planner._dubins_table.lengths_m(self.target[None, :], poses)
        else:
            dub = planner._dubins_table.lengths_m(poses, self.target[None, :])
        return np.maximum(out, dub)

    def step(self) -> list[tuple[float, float]] | None:
        """Expand one node; the full start-to-goal segments once the trees' ends connect."""
        cfg = self.cfg
        while self.heap:
            _, _, node = heapq.heappop(self.heap)
            key = self.node_key[node]
            if key not in self.closed:
                break
        else:
            self.exhausted = True
            return None
        self.closed.add(key)
        pose = self.node_pose[node]
        if not self.backward and pose_within(pose, self.target, *self.tolerance):
            return self._segments(node, [])
        # The backward root's shot (start to goal) is the forward root's: skip the repeat.
        if self.expansions % cfg.analytic_every == 0 and (self.expansions or not self.backward):
            if self.backward:
                shot = self.planner.dubins_shot(self.target, pose)
            else:
                shot = self.planner.dubins_shot(pose, self.target)
            if shot is not None:
                return self._segments(node, shot)
        self.expansions += 1

        planner = self.planner
        c, s = math.cos(pose[2]), math.sin(pose[2])
        lc = self.local_circles
        wx = pose[0] + c * lc[..., 0] - s * lc[..., 1]
        wy = pose[1] + s * lc[..., 0] + c * lc[..., 1]
        iy, ix = planner._cells_xy(wx, wy)
        hit = planner._blocked[iy, ix].any(axis=(1, 2))
        if hit.all():
            return None
        probe = planner._probe_index
        extra = planner._step_cost[iy[:, :, probe], ix[:, :, probe]].mean(axis=1)
        le = self.local_end
        ends = np.stack(
            [
                pose[0] + c * le[:, 0] - s * le[:, 1],
                pose[1] + s * le[:, 0] + c * le[:, 1],
                pose[2] + le[:, 2],
            ],
            axis=-1,
        )
        ends[:, 2] = wrap_angle(ends[:, 2])
        h = self._heuristic(ends)
        g_new = self.node_g[node] + self.base_cost * (1.0 + extra) + self.steer_cost
        parent_prim = self.node_prim[node]
        if parent_prim >= 0:
            g_new += cfg.steer_change_cost_m * np.abs(self.p_k - self.p_k[parent_prim]) / self.k_max
            g_new += np.where(self.p_gear != self.p_gear[parent_prim], cfg.switch_cost_m, 0.0)
        succ_keys = self._keys(ends)
        for j in np.flatnonzero(~hit & np.isfinite(h)):
            kj = int(succ_keys[j])
            gj = float(g_new[j])
            if kj in self.closed or gj >= self.best_g.get(kj, math.inf):
                continue
            self.best_g[kj] = gj
            self.node_pose.append(ends[j])
            self.node_key.append(kj)
            self.node_parent.append(node)
            self.node_prim.append(int(j))
            self.node_g.append(gj)
            heapq.heappush(
                self.heap, (gj + cfg.heuristic_weight * float(h[j]), self.counter, len(self.node_pose) - 1)
            )
            self.counter += 1
        return None

    def _segments(self, node: int, shot: list[tuple[float, float]]) -> list[tuple[float, float]]:
        """Start-to-goal ``(curvature, signed length)`` segments through ``node``."""
        chain = []
        while self.node_parent[node] >= 0:
            chain.append(self.node_prim[node])
            node = self.node_parent[node]
        chain.reverse()
        step = self.cfg.step_m
        tree = [(float(self.p_k[j]), float(self.p_gear[j]) * step) for j in chain]
        if self.backward:
            # The rover drives the backward tree from its leaf to its root, in the opposite gear.
            segments = list(shot) + [(k, -length) for k, length in reversed(tree)]
        else:
            segments = tree + list(shot)
        merged: list[tuple[float, float]] = []
        for k, length in segments:
            if merged and merged[-1][0] == k and (merged[-1][1] > 0) == (length > 0):
                merged[-1] = (k, merged[-1][1] + length)
            else:
                merged.append((k, length))
        return merged


def plan_path(
    grid: CostGrid,
    start: object,
    goal: object,
    spec: RoverSpec | None = None,
    config: PlannerConfig | None = None,
) -> Path:
    """One-shot :meth:`HybridAStarPlanner.plan`; build the planner once to replan on the same grid."""
    return HybridAStarPlanner(grid, spec, config).plan(start, goal)
