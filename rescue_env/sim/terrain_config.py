"""What ground to build: :class:`TerrainConfig`, and the obstacles and footprints a built terrain reports.

Plain data with its checks, no physics: the mission's configuration and the
hazards' shapes use it without loading PyBullet (:mod:`rescue_env.sim.terrain`
builds the ground from it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from detector.validation import (
    boolean,
    checked,
    finite_float,
    non_negative_float,
    non_negative_int,
    one_of,
    positive_float,
    required,
    tuple_of,
    validate_fields,
)

TerrainKind = Literal["flat", "rocky"]

#: (x, y) in metres.
_xy = tuple_of(finite_float, length=2)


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
    center_m: tuple[float, float] = required(_xy)
    radius_m: float = required(positive_float)
    height_m: float = required(finite_float)
    footprint_m: tuple[tuple[float, float], ...]
    body_id: int = -1
    blocking: bool = True

    def __post_init__(self) -> None:
        validate_fields(self)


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


def size_range(name: str, value: object) -> tuple[float, float]:
    """A (low, high) range of sizes with 0 < low <= high."""
    low, high = tuple_of(positive_float, length=2)(name, value)
    if low > high:
        raise ValueError(f"{name} must be (low, high) with 0 < low <= high, got {value!r}")
    return low, high


def _keep_clear_zone(name: str, value: object) -> tuple[float, float, float]:
    x, y, radius = tuple_of(finite_float, length=3)(name, value)
    if radius <= 0:
        raise ValueError(f"{name} must be (x, y, radius_m > 0), got {value!r}")
    return x, y, radius


def _clear_segment(name: str, value: object) -> tuple[float, float, float, float, float]:
    x0, y0, x1, y1, half_width = tuple_of(finite_float, length=5)(name, value)
    if half_width <= 0:
        raise ValueError(f"{name} must be (x0, y0, x1, y1, half_width_m > 0), got {value!r}")
    return x0, y0, x1, y1, half_width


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
            bounding box (a handful at 0.2 m cells, four times as many at
            0.1 m), and those queries are most of a rocky physics step
            (benchmarks/bench_physics.py ``--all`` times finer cells). The
            relief keeps its scale (the bilinear ``height_at`` still matches
            the triangles within a few millimetres), small bumps come from the
            rocks, which are separate bodies, and the ground stays drivable
            but shaking.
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

    kind: TerrainKind = checked("flat", one_of("flat", "rocky"))
    friction: float = checked(0.9, non_negative_float)
    rock_friction: float = checked(0.8, non_negative_float)
    size_m: tuple[float, float] = checked((12.8, 12.8), _xy)
    center_m: tuple[float, float] = checked((0.0, 0.0), _xy)
    cell_m: float = checked(0.2, positive_float)
    undulation_std_m: float = checked(0.025, non_negative_float)
    undulation_length_m: float = checked(1.2, positive_float)
    roughness_std_m: float = checked(0.006, non_negative_float)
    roughness_length_m: float = checked(0.15, positive_float)
    rock_density_per_m2: float = checked(0.5, non_negative_float)
    rock_radius_m: tuple[float, float] = checked((0.04, 0.10), size_range)
    rock_protrusion_m: tuple[float, float] = checked((0.012, 0.03), size_range)
    boulder_count: int = checked(0, non_negative_int)
    boulder_radius_m: tuple[float, float] = checked((0.15, 0.30), size_range)
    boulder_protrusion_m: tuple[float, float] = checked((0.15, 0.30), size_range)
    keep_clear: tuple[tuple[float, float, float], ...] = checked((), tuple_of(_keep_clear_zone))
    level_keep_clear: bool = checked(True, boolean)
    level_blend_m: float = checked(0.5, positive_float)
    clear_segments: tuple[tuple[float, float, float, float, float], ...] = checked(
        (), tuple_of(_clear_segment)
    )

    def __post_init__(self) -> None:
        validate_fields(self)
        if not all(v >= 2 * self.cell_m for v in self.size_m):
            raise ValueError(f"TerrainConfig.size_m must be two finite sizes >= 2 cells, got {self.size_m!r}")

    @property
    def grid_shape(self) -> tuple[int, int]:
        """Vertices of the heightfield along x and y."""
        return tuple(int(round(s / self.cell_m)) + 1 for s in self.size_m)  # type: ignore[return-value]
