"""Ground for the rovers: a flat plane, or seeded rocky terrain.

A built ``Terrain`` answers what a planner or an observation needs without a
physics call: ``height_at(x, y)`` (vectorised, bilinear on the height grid),
the grid itself with its origin and cell size, and the obstacles (rocks and
hazards) with their footprints.
"""

from __future__ import annotations

import math

import numpy as np

from rescue_env.sim.bullet import Sim
from rescue_env.sim.relief import level_zones, rock_obj, smooth_noise
from rescue_env.sim.terrain_config import (
    Obstacle,
    TerrainConfig,
    TerrainKind,
    circle_footprint,
    rectangle_footprint,
    size_range,
)

__all__ = [
    "Obstacle",
    "Terrain",
    "TerrainConfig",
    "TerrainKind",
    "build_terrain",
    "circle_footprint",
    "rectangle_footprint",
    "size_range",
]


class Terrain:
    """A built ground: its bodies in the Sim and a numpy description of its shape.

    Build one with ``build_terrain``. For flat ground the height grid is a
    single zero cell and ``height_at`` returns 0 everywhere.
    """

    def __init__(
        self,
        config: TerrainConfig,
        body_id: int,
        heights_m: np.ndarray,
        origin_m: tuple[float, float],
        cell_m: float,
        obstacles: list[Obstacle] | None = None,
    ) -> None:
        self.config = config
        self.body_id = body_id
        self._heights = np.array(heights_m, dtype=float)
        self._heights.setflags(write=False)
        self.origin_m = (float(origin_m[0]), float(origin_m[1]))
        self.cell_m = float(cell_m)
        nx, ny = self._heights.shape
        # Constants of the bilinear lookup (heights_at_points): x and y stacked on a first axis.
        self._flat = self._heights.ravel()
        self._origin_xy = np.array(self.origin_m).reshape(2, 1)
        self._hi_xy = np.array([nx - 1.0, ny - 1.0]).reshape(2, 1)
        self._last_xy = np.array([nx - 2, ny - 2]).reshape(2, 1)
        # Flat offsets of the cell corners (i + a, j + b) as [a, b]: rows a = 0, 1 are x-neighbours.
        self._corner_offsets = np.array([[0, 1], [ny, ny + 1]]).reshape(2, 2, 1)
        self._obstacles: list[Obstacle] = list(obstacles or [])

    @property
    def heights_m(self) -> np.ndarray:
        """Read-only (nx, ny) grid: ``heights_m[i, j]`` is the height at
        ``(origin_x + i * cell_m, origin_y + j * cell_m)``."""
        return self._heights

    @property
    def extent_m(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) of the height grid."""
        nx, ny = self._heights.shape
        x0, y0 = self.origin_m
        return x0, x0 + (nx - 1) * self.cell_m, y0, y0 + (ny - 1) * self.cell_m

    @property
    def obstacles(self) -> tuple[Obstacle, ...]:
        """Rocks and hazards on this terrain."""
        return tuple(self._obstacles)

    def add_obstacle(self, obstacle: Obstacle) -> None:
        """Record an obstacle built on this terrain (hazards call this)."""
        self._obstacles.append(obstacle)

    def height_at(self, x_m: np.ndarray | float, y_m: np.ndarray | float) -> np.ndarray:
        """Ground height (m) at world points, bilinear in the grid, clamped at its edges.

        Rocks are not included: they are obstacles, not ground.
        """
        x = np.asarray(x_m, dtype=float)
        y = np.asarray(y_m, dtype=float)
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
            raise ValueError("height_at: x_m and y_m must be finite")
        return self.heights_at_points(np.stack(np.broadcast_arrays(x, y)))

    def heights_at_points(self, points_m: np.ndarray) -> np.ndarray:
        """:meth:`height_at` of ``points_m`` (2, ...) = x and y stacked: one gather for all corners.

        For hot loops that build their points themselves (finite floats; checked in one sum).
        """
        w = np.asarray(points_m, dtype=float)
        if w.ndim < 1 or w.shape[0] != 2:
            raise ValueError(f"heights_at_points: points_m must have shape (2, ...), got {w.shape}")
        if not math.isfinite(float(w.sum())):
            raise ValueError("heights_at_points: points_m must be finite")
        nx, ny = self._heights.shape
        if nx == 1 and ny == 1:
            return np.full(w.shape[1:], self._heights[0, 0])
        shape = w.shape[1:]
        w = w.reshape(2, -1)
        # Clamped at the edges (maximum then minimum: np.clip's values for finite input).
        f = np.minimum(np.maximum((w - self._origin_xy) / self.cell_m, 0.0), self._hi_xy)
        i = np.minimum(np.floor(f).astype(int), self._last_xy)
        tx, ty = f - i
        corners = self._flat[i[0] * ny + i[1] + self._corner_offsets]  # h[i + a, j + b] as [a, b]
        rows = corners[0] * (1 - tx) + corners[1] * tx  # along x on both rows, then along y
        return (rows[0] * (1 - ty) + rows[1] * ty).reshape(shape)

    def max_height_near(self, x_m: float, y_m: float, radius_m: float) -> float:
        """Highest ground within ``radius_m`` of a point: where to drop a rover in."""
        n = max(3, int(math.ceil(2 * radius_m / max(self.cell_m, 1e-9))) + 1)
        gx, gy = np.meshgrid(np.linspace(-radius_m, radius_m, n), np.linspace(-radius_m, radius_m, n))
        inside = gx**2 + gy**2 <= radius_m**2 + 1e-12
        return float(np.max(self.height_at(x_m + gx[inside], y_m + gy[inside])))


def build_terrain(sim: Sim, config: TerrainConfig | None = None, seed: int = 0) -> Terrain:
    """Create the ground bodies in ``sim`` and register them ("terrain", "rock_<i>", ...).

    ``seed`` fixes the rocky terrain's relief and rocks (one
    ``numpy.random.Generator`` per build); flat ground ignores it.
    """
    config = config if config is not None else TerrainConfig()
    if config.kind == "flat":
        return _build_flat(sim, config)
    return _build_rocky(sim, config, np.random.default_rng(seed))


def _build_flat(sim: Sim, config: TerrainConfig) -> Terrain:
    body = sim.create_plane()
    sim.change_dynamics(body, -1, lateralFriction=config.friction)
    sim.register("terrain", body)
    return Terrain(config, body, np.zeros((1, 1)), (0.0, 0.0), 1.0)


ROCK_TEMPLATES = 6  # distinct rock meshes per terrain; scaling and yaw vary each rock further


def _segment_distance(
    px: np.ndarray, py: np.ndarray, seg: tuple[float, float, float, float, float]
) -> np.ndarray:
    x0, y0, x1, y1, _ = seg
    dx, dy = x1 - x0, y1 - y0
    n2 = dx * dx + dy * dy
    t = np.clip(((px - x0) * dx + (py - y0) * dy) / n2, 0.0, 1.0) if n2 > 0 else np.zeros_like(px)
    return np.hypot(px - (x0 + t * dx), py - (y0 + t * dy))


def _build_rocky(sim: Sim, config: TerrainConfig, rng: np.random.Generator) -> Terrain:
    # The draws from ``rng`` come in a fixed order (relief, rock meshes, sites, each rock's
    # size and pose): the same seed must keep giving the same ground.
    heights, origin = _relief(config, rng)
    terrain = _build_ground(sim, config, heights, origin)
    templates = [sim.file_path(f"rock{k}.obj", rock_obj(rng)) for k in range(ROCK_TEMPLATES)]
    for idx, site in enumerate(_rock_sites(config, terrain.extent_m, rng)):
        _build_rock(sim, terrain, idx, site, templates, rng)
    return terrain


def _relief(config: TerrainConfig, rng: np.random.Generator) -> tuple[np.ndarray, tuple[float, float]]:
    """The height grid (undulation plus roughness, keep-clear circles levelled) and its origin."""
    nx, ny = config.grid_shape
    cell = config.cell_m
    heights = smooth_noise(rng, (nx, ny), cell, config.undulation_length_m, config.undulation_std_m)
    heights += smooth_noise(rng, (nx, ny), cell, config.roughness_length_m, config.roughness_std_m)
    origin = (config.center_m[0] - (nx - 1) * cell / 2, config.center_m[1] - (ny - 1) * cell / 2)
    if config.level_keep_clear:
        heights = level_zones(heights, origin, cell, config.keep_clear, config.level_blend_m)
    return heights, origin


def _build_ground(
    sim: Sim, config: TerrainConfig, heights: np.ndarray, origin: tuple[float, float]
) -> Terrain:
    """The heightfield body ("terrain") and a catch floor under it ("terrain_floor")."""
    body = sim.create_heightfield(heights, config.cell_m, config.center_m)
    sim.change_dynamics(body, -1, lateralFriction=config.friction)
    sim.set_colour(body, -1, (0.72, 0.45, 0.3, 1.0))
    sim.register("terrain", body)
    # A floor just under the lowest point catches anything that leaves the
    # heightfield's edge instead of letting it fall forever.
    floor = sim.create_plane((0, 0, float(heights.min()) - 0.01))
    sim.change_dynamics(floor, -1, lateralFriction=config.friction)
    sim.register("terrain_floor", floor)
    return Terrain(config, body, heights, origin, config.cell_m)


#: Where a rock goes: (x m, y m, ground radius m, blocking).
RockSite = tuple[float, float, float, bool]


def _rock_sites(
    config: TerrainConfig, extent_m: tuple[float, float, float, float], rng: np.random.Generator
) -> list[RockSite]:
    """Small rocks (a Poisson number of them) then boulders, at uniform sites off the keep-clear
    circles (and, for boulders, the clear segments), 0.5 m inside the grid's edge."""
    x_min, x_max, y_min, y_max = extent_m
    area = config.size_m[0] * config.size_m[1]
    n_rocks = int(rng.poisson(config.rock_density_per_m2 * area))

    def placements(n: int, radius_range: tuple[float, float], blocking: bool) -> list[RockSite]:
        out = []
        xs = rng.uniform(x_min + 0.5, x_max - 0.5, size=n)
        ys = rng.uniform(y_min + 0.5, y_max - 0.5, size=n)
        radii = rng.uniform(*radius_range, size=n)
        for x, y, r in zip(xs, ys, radii, strict=True):
            if any(math.hypot(x - zx, y - zy) < zr + r for zx, zy, zr in config.keep_clear):
                continue
            if blocking and any(
                _segment_distance(np.array(x), np.array(y), seg) < seg[4] + r for seg in config.clear_segments
            ):
                continue
            out.append((float(x), float(y), float(r), blocking))
        return out

    rocks = placements(n_rocks, config.rock_radius_m, blocking=False)
    return rocks + placements(config.boulder_count, config.boulder_radius_m, blocking=True)


def _build_rock(
    sim: Sim, terrain: Terrain, idx: int, site: RockSite, templates: list[str], rng: np.random.Generator
) -> None:
    """One static rock or boulder ("rock_<idx>", "boulder_<idx>"), recorded as an obstacle."""
    config = terrain.config
    x, y, r, blocking = site
    protrusion_range = config.boulder_protrusion_m if blocking else config.rock_protrusion_m
    protrusion = float(rng.uniform(*protrusion_range))
    aspect = float(rng.uniform(0.7, 1.0))
    yaw = float(rng.uniform(-math.pi, math.pi))
    template = templates[int(rng.integers(ROCK_TEMPLATES))]
    # More than half of each rock is buried (its half-height is at least
    # the protrusion), so it reaches into the ground even on a slope.
    half_h = max(protrusion, 0.6 * r) if blocking else max(protrusion * 1.5, 0.5 * r)
    scale = [r, r * aspect, half_h]
    ground = float(terrain.height_at(x, y))
    center_z = ground + protrusion - half_h
    rock_body = sim.create_mesh_body(
        template,
        (x, y, center_z),
        (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)),
        (0.45, 0.4, 0.37, 1.0),
        mesh_scale=scale,
    )
    sim.change_dynamics(rock_body, -1, lateralFriction=config.rock_friction)
    kind = "boulder" if blocking else "rock"
    sim.register(f"{kind}_{idx}", rock_body)
    terrain.add_obstacle(
        Obstacle(
            kind=kind,
            center_m=(x, y),
            radius_m=r,
            height_m=protrusion,
            footprint_m=circle_footprint((x, y), r, 8),
            body_id=rock_body,
            blocking=blocking,
        )
    )
