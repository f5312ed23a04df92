"""The local height patch: ground and obstacle heights on a grid around each rover, in its own frame."""

from __future__ import annotations

import math

import numpy as np


class HeightPatch:
    """Local height samples around a rover from a terrain's ``height_at`` and obstacle footprints.

    Obstacles (rocks, hazards) are convex footprints with a top height; a sample
    inside one reads the larger of the ground and the obstacle's top.
    """

    def __init__(self, terrain, size: int, spacing_m: float, profiles=(), skip_body_ids=()) -> None:
        """``profiles``: callables ``(x, y) -> height above the terrain (m)`` of bodies whose
        shape a flat-topped footprint would misrepresent (a trap's floor and walls); their
        obstacles (``skip_body_ids``) are then not rasterised as footprints."""
        self.terrain = terrain
        self._profiles = tuple(profiles)
        offsets = (np.arange(size) - (size - 1) / 2) * spacing_m
        gx, gy = np.meshgrid(offsets, offsets, indexing="ij")
        self._gx = np.append(gx.ravel(), 0.0)
        self._gy = np.append(gy.ravel(), 0.0)
        self._reach = float(math.hypot(offsets[-1], offsets[-1]))
        self._obstacles = []
        centres, radii = [], []
        for ob in terrain.obstacles:
            poly = np.asarray(ob.footprint_m, dtype=float)
            if ob.body_id in skip_body_ids or poly.ndim != 2 or len(poly) < 3:
                continue
            base = float(terrain.height_at(ob.center_m[0], ob.center_m[1]))
            edges = np.roll(poly, -1, axis=0) - poly
            self._obstacles.append((poly, edges, base + float(ob.height_m)))
            centres.append(ob.center_m)
            radii.append(ob.radius_m)
        n = len(self._obstacles)
        self._centres = np.asarray(centres, dtype=float).reshape(n, 2)
        # Only obstacles whose circle reaches the patch are tested point by point.
        self._radii = np.asarray(radii, dtype=float).reshape(n) + self._reach
        self._radii2 = self._radii**2
        self._cx = np.ascontiguousarray(self._centres[:, 0])
        self._cy = np.ascontiguousarray(self._centres[:, 1])
        # Every footprint padded to the most corners: the padding edges are (0, 0), whose cross
        # product is zero, so they pass the inside test and change nothing. (K, E) arrays let all
        # nearby obstacles be tested in one pass.
        corners = max((len(poly) for poly, _, _ in self._obstacles), default=0)
        self._corners = np.zeros((n, corners, 2))
        self._edges = np.zeros((n, corners, 2))
        for k, (poly, edges, _) in enumerate(self._obstacles):
            self._corners[k, : len(poly)] = poly
            self._edges[k, : len(poly)] = edges
        self._tops = np.array([top for _, _, top in self._obstacles], dtype=float)

    def sample(self, x: float, y: float, yaw: float) -> np.ndarray:
        """The patch (size * size,) of one rover at pose (x, y, yaw)."""
        return self.sample_many(np.array([[x, y, yaw]], dtype=float))[0]

    def sample_many(self, poses: np.ndarray) -> np.ndarray:
        """Patches (N, size * size) of N rovers at poses (N, 3), in one vectorised pass."""
        x, y, yaw = poses[:, 0:1], poses[:, 1:2], poses[:, 2:3]
        c, s = np.cos(yaw), np.sin(yaw)
        # The last sample of each row is the rover's own centre, the patch's zero.
        w = np.empty((2, len(poses), len(self._gx)))
        wx, wy = w
        np.subtract(x + c * self._gx, s * self._gy, out=wx)
        np.add(y + s * self._gx, c * self._gy, out=wy)
        ground = self.terrain.heights_at_points(w)
        h = ground
        if len(self._obstacles):
            d2 = (self._cx - x) ** 2 + (self._cy - y) ** 2
            # Obstacles whose circle reaches any rover's patch.
            near = (np.minimum.reduce(d2, axis=0) <= self._radii2).nonzero()[0]
            if near.size:
                # Inside a counter-clockwise convex polygon: left of every edge. (K, E, N, P) at once.
                corners, edges = self._corners[near], self._edges[near]
                cross = edges[..., 0, None, None] * (wy - corners[..., 1, None, None])
                cross -= edges[..., 1, None, None] * (wx - corners[..., 0, None, None])
                inside = (cross >= 0.0).all(axis=1)
                # The highest top each sample is inside of: max is exact, so the order of the
                # obstacles does not matter.
                tops = np.where(inside, self._tops[near, None, None], -np.inf).max(axis=0)
                h = np.maximum(h, tops)
        for profile in self._profiles:
            h = np.maximum(h, ground + profile(wx, wy))
        return h[:, :-1] - ground[:, -1:]
