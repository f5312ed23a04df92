"""Ground for the rovers: a flat plane, or seeded rocky terrain.

A built ``Terrain`` answers what a planner or an observation needs without a
physics call: ``height_at(x, y)`` (vectorised, bilinear on the height grid),
the grid itself with its origin and cell size, and the obstacles (rocks and
hazards) with their footprints.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from rescue_env.sim import Sim

TerrainKind = Literal["flat", "rocky"]


@dataclass(frozen=True)
class Obstacle:
    """Something on the ground a map should show.

    Attributes:
        kind: "rock", "boulder", or a hazard's kind ("ridge", "pit", ...).
        center_m: (x, y) of its centre on the ground.
        radius_m: radius of a circle on the ground that contains it.
        height_m: how far its top rises above the surrounding ground (negative
            for a depression).
        footprint_m: its outline on the ground, counter-clockwise (x, y) corners.
        body_id: its PyBullet body (-1 if it is part of the terrain body).
    """

    kind: str
    center_m: tuple[float, float]
    radius_m: float
    height_m: float
    footprint_m: tuple[tuple[float, float], ...]
    body_id: int = -1

    def __post_init__(self) -> None:
        if not (math.isfinite(self.radius_m) and self.radius_m > 0):
            raise ValueError(f"Obstacle.radius_m must be positive and finite, got {self.radius_m!r}")
        if len(self.center_m) != 2 or not all(math.isfinite(v) for v in self.center_m):
            raise ValueError(f"Obstacle.center_m must be 2 finite numbers, got {self.center_m!r}")


def circle_footprint(
    center_m: tuple[float, float], radius_m: float, n: int = 12
) -> tuple[tuple[float, float], ...]:
    """A regular n-gon approximating a circle, counter-clockwise."""
    a = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    xs = center_m[0] + radius_m * np.cos(a)
    ys = center_m[1] + radius_m * np.sin(a)
    return tuple((float(x), float(y)) for x, y in zip(xs, ys, strict=True))


def rectangle_footprint(
    center_m: tuple[float, float], length_m: float, width_m: float, yaw_rad: float
) -> tuple[tuple[float, float], ...]:
    """Corners of a rectangle of the given length (along yaw) and width, counter-clockwise."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    hl, hw = length_m / 2, width_m / 2
    out = []
    for lx, ly in ((hl, -hw), (hl, hw), (-hl, hw), (-hl, -hw)):
        out.append((center_m[0] + c * lx - s * ly, center_m[1] + s * lx + c * ly))
    return tuple(out)


@dataclass(frozen=True)
class TerrainConfig:
    """What ground to build.

    Attributes:
        kind: "flat" (an infinite plane at z = 0) or "rocky" (a heightfield with
            rocks, built from ``seed``).
        friction: Coulomb coefficient of the ground (PyBullet multiplies it with
            the tyre's).
        rock_friction: Coulomb coefficient of the rocks.
    """

    kind: TerrainKind = "flat"
    friction: float = 0.9
    rock_friction: float = 0.8

    def __post_init__(self) -> None:
        if self.kind not in ("flat", "rocky"):
            raise ValueError(f"TerrainConfig.kind must be 'flat' or 'rocky', got {self.kind!r}")
        for name in ("friction", "rock_friction"):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0:
                raise ValueError(f"TerrainConfig.{name} must be finite and >= 0, got {value!r}")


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
        h = self._heights
        nx, ny = h.shape
        if nx == 1 and ny == 1:
            return np.broadcast_to(h[0, 0], np.broadcast_shapes(x.shape, y.shape)).copy()
        fx = np.clip((x - self.origin_m[0]) / self.cell_m, 0.0, nx - 1.0)
        fy = np.clip((y - self.origin_m[1]) / self.cell_m, 0.0, ny - 1.0)
        i0 = np.minimum(np.floor(fx).astype(int), nx - 2)
        j0 = np.minimum(np.floor(fy).astype(int), ny - 2)
        tx, ty = fx - i0, fy - j0
        h00 = h[i0, j0]
        h10 = h[i0 + 1, j0]
        h01 = h[i0, j0 + 1]
        h11 = h[i0 + 1, j0 + 1]
        return (h00 * (1 - tx) + h10 * tx) * (1 - ty) + (h01 * (1 - tx) + h11 * tx) * ty

    def max_height_near(self, x_m: float, y_m: float, radius_m: float) -> float:
        """Highest ground within ``radius_m`` of a point: where to drop a rover in."""
        n = max(3, int(math.ceil(2 * radius_m / max(self.cell_m, 1e-9))) + 1)
        gx, gy = np.meshgrid(np.linspace(-radius_m, radius_m, n), np.linspace(-radius_m, radius_m, n))
        inside = gx**2 + gy**2 <= radius_m**2 + 1e-12
        return float(np.max(self.height_at(x_m + gx[inside], y_m + gy[inside])))


def build_terrain(sim: Sim, config: TerrainConfig | None = None, seed: int = 0) -> Terrain:
    """Create the ground bodies in ``sim`` and register them ("terrain", "rock_<i>").

    ``seed`` fixes the rocky terrain's shape; flat ground ignores it.
    """
    config = config if config is not None else TerrainConfig()
    if config.kind == "flat":
        return _build_flat(sim, config)
    raise NotImplementedError("rocky terrain arrives with milestone 2")


def _build_flat(sim: Sim, config: TerrainConfig) -> Terrain:
    c = sim.client
    shape = c.createCollisionShape(c.GEOM_PLANE)
    body = c.createMultiBody(baseMass=0, baseCollisionShapeIndex=shape)
    c.changeDynamics(body, -1, lateralFriction=config.friction)
    sim.register("terrain", body)
    return Terrain(config, body, np.zeros((1, 1)), (0.0, 0.0), 1.0)
