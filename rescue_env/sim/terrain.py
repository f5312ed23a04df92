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

from rescue_env.sim.bullet import Sim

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
        blocking: whether a rover should plan around it (small rocks are
            driven over; boulders and hazards are not).
    """

    kind: str
    center_m: tuple[float, float]
    radius_m: float
    height_m: float
    footprint_m: tuple[tuple[float, float], ...]
    body_id: int = -1
    blocking: bool = True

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


def _check_range(name: str, value: tuple[float, float], allow_zero: bool = False) -> None:
    ok = len(value) == 2 and all(math.isfinite(v) for v in value) and value[0] <= value[1]
    ok = ok and (value[0] >= 0 if allow_zero else value[0] > 0)
    if not ok:
        raise ValueError(f"TerrainConfig.{name} must be (low, high) with 0 < low <= high, got {value!r}")


@dataclass(frozen=True)
class TerrainConfig:
    """What ground to build.

    Rocky ground is a heightfield of smooth noise at two scales (gentle
    undulation and small-scale roughness) plus static rocks made from convex
    ``.obj`` hulls. Small rocks (``rock_*``) stick out less than the rover's
    ground clearance, so a rover drives over them (they jolt the body and
    perturb the sensors but do not entrap it); boulders are taller and block,
    and are kept off ``clear_segments``. ``keep_clear`` circles stay free of
    any rock (start positions, hazard sites) and, with ``level_keep_clear``,
    are levelled: a hazard then meets the rover on level ground whatever the
    seed, so that its geometry (a ledge's height above the approach, a
    wheel's hang above the ground beyond it) is the one designed.

    Attributes:
        kind: "flat" (an infinite plane at z = 0) or "rocky".
        friction: Coulomb coefficient of the ground (PyBullet multiplies it
            with the tyre's).
        rock_friction: Coulomb coefficient of rocks and boulders.
        size_m: (x, y) extent of the heightfield, centred on ``center_m``.
        center_m: centre of the heightfield.
        cell_m: heightfield cell size. 0.2 m: a wheel's contact with the
            heightfield is one convex query per triangle under the wheel's
            bounding box, about 30 triangles at 0.1 m cells and 8 at 0.2 m, and
            those queries are most of a rocky physics step (0.1 m cells cost
            about 1.4x per step with the default wheels: benchmarks/
            bench_physics.py ``--all``; 0.05 m cost 40% more again, REFERENCE.md
            §4). The relief keeps its scale (the bilinear ``height_at`` still
            matches the triangles within 2.5 mm), small bumps come from the
            rocks, which are separate bodies, and the rocky driving test still
            finds the ground drivable but shaking.
        undulation_std_m, undulation_length_m: large-scale relief (std of
            height, correlation length).
        roughness_std_m, roughness_length_m: small-scale relief.
        rock_density_per_m2: small rocks per square metre.
        rock_radius_m: (min, max) ground radius of a small rock.
        rock_protrusion_m: (min, max) height of a small rock above the ground.
        boulder_count: number of blocking boulders.
        boulder_radius_m, boulder_protrusion_m: their size ranges.
        keep_clear: (x, y, radius_m) circles with no rocks at all.
        level_keep_clear: level each ``keep_clear`` circle to the mean height of
            the relief inside it, blending back to the relief over
            ``level_blend_m`` beyond its edge.
        level_blend_m: width of that blend.
        clear_segments: (x0, y0, x1, y1, half_width_m) corridors with no boulders.
    """

    kind: TerrainKind = "flat"
    friction: float = 0.9
    rock_friction: float = 0.8
    size_m: tuple[float, float] = (12.8, 12.8)
    center_m: tuple[float, float] = (0.0, 0.0)
    cell_m: float = 0.2
    undulation_std_m: float = 0.025
    undulation_length_m: float = 1.2
    roughness_std_m: float = 0.006
    roughness_length_m: float = 0.15
    rock_density_per_m2: float = 0.5
    rock_radius_m: tuple[float, float] = (0.04, 0.10)
    rock_protrusion_m: tuple[float, float] = (0.012, 0.03)
    boulder_count: int = 0
    boulder_radius_m: tuple[float, float] = (0.15, 0.30)
    boulder_protrusion_m: tuple[float, float] = (0.15, 0.30)
    keep_clear: tuple[tuple[float, float, float], ...] = ()
    level_keep_clear: bool = True
    level_blend_m: float = 0.5
    clear_segments: tuple[tuple[float, float, float, float, float], ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in ("flat", "rocky"):
            raise ValueError(f"TerrainConfig.kind must be 'flat' or 'rocky', got {self.kind!r}")
        for name in (
            "friction",
            "rock_friction",
            "undulation_std_m",
            "roughness_std_m",
            "rock_density_per_m2",
        ):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0:
                raise ValueError(f"TerrainConfig.{name} must be finite and >= 0, got {value!r}")
        for name in ("cell_m", "undulation_length_m", "roughness_length_m", "level_blend_m"):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0:
                raise ValueError(f"TerrainConfig.{name} must be positive and finite, got {value!r}")
        if len(self.size_m) != 2 or not all(math.isfinite(v) and v >= 2 * self.cell_m for v in self.size_m):
            raise ValueError(f"TerrainConfig.size_m must be two finite sizes >= 2 cells, got {self.size_m!r}")
        if len(self.center_m) != 2 or not all(math.isfinite(v) for v in self.center_m):
            raise ValueError(f"TerrainConfig.center_m must be 2 finite numbers, got {self.center_m!r}")
        for name in ("rock_radius_m", "rock_protrusion_m", "boulder_radius_m", "boulder_protrusion_m"):
            _check_range(name, getattr(self, name))
        if not isinstance(self.boulder_count, int) or self.boulder_count < 0:
            raise ValueError(
                f"TerrainConfig.boulder_count must be an integer >= 0, got {self.boulder_count!r}"
            )
        for zone in self.keep_clear:
            if len(zone) != 3 or not all(math.isfinite(v) for v in zone) or zone[2] <= 0:
                raise ValueError(
                    f"TerrainConfig.keep_clear entries must be (x, y, radius_m > 0), got {zone!r}"
                )
        for seg in self.clear_segments:
            if len(seg) != 5 or not all(math.isfinite(v) for v in seg) or seg[4] <= 0:
                raise ValueError(
                    "TerrainConfig.clear_segments entries must be (x0, y0, x1, y1, half_width_m > 0), "
                    f"got {seg!r}"
                )

    @property
    def grid_shape(self) -> tuple[int, int]:
        """Vertices of the heightfield along x and y."""
        return tuple(int(round(s / self.cell_m)) + 1 for s in self.size_m)  # type: ignore[return-value]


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


def smooth_noise(
    rng: np.random.Generator, shape: tuple[int, int], cell_m: float, length_m: float, std_m: float
) -> np.ndarray:
    """Gaussian-correlated noise on a grid: white noise low-passed in Fourier space.

    ``length_m`` is the standard deviation of the Gaussian smoothing kernel; the
    result is rescaled to exactly ``std_m``. Periodic at the edges, which a
    terrain does not mind.
    """
    white = rng.standard_normal(shape)
    if std_m == 0:
        return np.zeros(shape)
    kx = np.fft.fftfreq(shape[0], d=cell_m)[:, None]
    ky = np.fft.rfftfreq(shape[1], d=cell_m)[None, :]
    response = np.exp(-2.0 * (math.pi * length_m) ** 2 * (kx**2 + ky**2))
    field = np.fft.irfft2(np.fft.rfft2(white) * response, s=shape)
    field -= field.mean()
    sd = field.std()
    return field * (std_m / sd) if sd > 0 else field


def smooth_field(field: np.ndarray, cell_m: float, length_m: float) -> np.ndarray:
    """Gaussian blur (standard deviation ``length_m``) of a grid, with edge values held beyond the edges."""
    pad = int(math.ceil(4 * length_m / cell_m))
    padded = np.pad(np.asarray(field, dtype=float), pad, mode="edge")
    kx = np.fft.fftfreq(padded.shape[0], d=cell_m)[:, None]
    ky = np.fft.rfftfreq(padded.shape[1], d=cell_m)[None, :]
    response = np.exp(-2.0 * (math.pi * length_m) ** 2 * (kx**2 + ky**2))
    out = np.fft.irfft2(np.fft.rfft2(padded) * response, s=padded.shape)
    return out[pad:-pad, pad:-pad] if pad else out


def level_zones(
    heights_m: np.ndarray,
    origin_m: tuple[float, float],
    cell_m: float,
    zones: tuple[tuple[float, float, float], ...],
    blend_m: float,
) -> np.ndarray:
    """The grid with each (x, y, radius) circle set to a level, blended smoothly outside it.

    The weight is 1 inside a circle and falls to 0 along a smoothstep over
    ``blend_m`` beyond it. Zones whose blends overlap share one level (the mean
    height inside all of them), so that a start and a hazard near it sit on
    one plane rather than on two levels with a step between.
    """
    out = np.array(heights_m, dtype=float)
    if not zones:
        return out
    nx, ny = out.shape
    gx = origin_m[0] + cell_m * np.arange(nx)[:, None]
    gy = origin_m[1] + cell_m * np.arange(ny)[None, :]
    # Group zones whose blended discs overlap (union-find over the few zones).
    group = list(range(len(zones)))

    def root(k: int) -> int:
        while group[k] != k:
            k = group[k]
        return k

    for i, (xi, yi, ri) in enumerate(zones):
        for j in range(i):
            xj, yj, rj = zones[j]
            if math.hypot(xi - xj, yi - yj) < ri + rj + 2 * blend_m:
                group[root(i)] = root(j)
    levelled = out.copy()
    for g in {root(k) for k in range(len(zones))}:
        members = [zones[k] for k in range(len(zones)) if root(k) == g]
        inside = np.zeros(out.shape, dtype=bool)
        weight = np.zeros(out.shape)
        for x, y, r in members:
            d = np.hypot(gx - x, gy - y)
            inside |= d <= r
            t = np.clip((r + blend_m - d) / blend_m, 0.0, 1.0)
            weight = np.maximum(weight, t * t * (3 - 2 * t))
        if np.any(inside):
            levelled = levelled * (1 - weight) + float(out[inside].mean()) * weight
    return levelled


def rock_obj(rng: np.random.Generator, n_lat: int = 6, n_lon: int = 10, jitter: float = 0.25) -> str:
    """Wavefront .obj text of a lumpy unit rock (a perturbed UV sphere).

    PyBullet turns a mesh file into its convex hull for collisions, so the
    lumps only shape the hull; creating the shape from a file (and never from
    ``vertices=``) avoids the 146 KB-per-shape leak of REFERENCE.md §4.
    """
    verts = [(0.0, 0.0, 1.0)]
    for i in range(1, n_lat):
        theta = math.pi * i / n_lat
        for j in range(n_lon):
            phi = 2 * math.pi * j / n_lon
            verts.append((math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi), math.cos(theta)))
    verts.append((0.0, 0.0, -1.0))
    v = np.array(verts) * (1.0 + jitter * rng.uniform(-1.0, 1.0, size=(len(verts), 1)))
    # Unit half-extents (x, y within [-1, 1], z exactly from -1 to 1), so that
    # meshScale gives the ground radius and the top height directly.
    v[:, :2] /= np.abs(v[:, :2]).max(axis=0)
    v[:, 2] = 2 * (v[:, 2] - v[:, 2].min()) / (v[:, 2].max() - v[:, 2].min()) - 1
    faces = []
    for j in range(n_lon):
        faces.append((1, 2 + j, 2 + (j + 1) % n_lon))
    for i in range(n_lat - 2):
        a, b = 2 + i * n_lon, 2 + (i + 1) * n_lon
        for j in range(n_lon):
            j1 = (j + 1) % n_lon
            faces.append((a + j, b + j, b + j1))
            faces.append((a + j, b + j1, a + j1))
    last = len(verts)
    base = 2 + (n_lat - 2) * n_lon
    for j in range(n_lon):
        faces.append((base + j, last, base + (j + 1) % n_lon))
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in v]
    lines += [f"f {a} {b} {c}" for a, b, c in faces]
    return "\n".join(lines) + "\n"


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
    nx, ny = config.grid_shape
    cell = config.cell_m
    heights = smooth_noise(rng, (nx, ny), cell, config.undulation_length_m, config.undulation_std_m)
    heights += smooth_noise(rng, (nx, ny), cell, config.roughness_length_m, config.roughness_std_m)
    origin = (config.center_m[0] - (nx - 1) * cell / 2, config.center_m[1] - (ny - 1) * cell / 2)
    if config.level_keep_clear:
        heights = level_zones(heights, origin, cell, config.keep_clear, config.level_blend_m)
    body = sim.create_heightfield(heights, cell, config.center_m)
    sim.change_dynamics(body, -1, lateralFriction=config.friction)
    sim.set_colour(body, -1, (0.72, 0.45, 0.3, 1.0))
    sim.register("terrain", body)
    # A floor just under the lowest point catches anything that leaves the
    # heightfield's edge instead of letting it fall forever.
    floor = sim.create_plane((0, 0, float(heights.min()) - 0.01))
    sim.change_dynamics(floor, -1, lateralFriction=config.friction)
    sim.register("terrain_floor", floor)
    terrain = Terrain(config, body, heights, origin, cell)

    templates = [sim.file_path(f"rock{k}.obj", rock_obj(rng)) for k in range(ROCK_TEMPLATES)]
    area = config.size_m[0] * config.size_m[1]
    n_rocks = int(rng.poisson(config.rock_density_per_m2 * area))
    x_min, x_max, y_min, y_max = terrain.extent_m

    def placements(n: int, radius_range: tuple[float, float], blocking: bool) -> list[tuple[float, ...]]:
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
            out.append((float(x), float(y), float(r)))
        return out

    rocks = [(*p, False) for p in placements(n_rocks, config.rock_radius_m, blocking=False)]
    rocks += [(*p, True) for p in placements(config.boulder_count, config.boulder_radius_m, blocking=True)]
    for idx, (x, y, r, blocking) in enumerate(rocks):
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
    return terrain
