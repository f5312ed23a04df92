"""Seeded relief for rocky ground, in numpy alone: smooth noise, blurs, levelled zones and rock meshes.

Grids are indexed ``[i, j]`` along x and y, ``cell_m`` apart; heights and
lengths are in metres.
"""

from __future__ import annotations

import math

import numpy as np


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
    lumps only shape the hull; the terrain creates the shape from a file
    (``Sim.create_mesh_body``), never from ``vertices=``, which leaks memory
    on every reset.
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
