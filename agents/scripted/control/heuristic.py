"""The Hybrid A* planner's cost-to-go estimates: a table of Dubins lengths and a 2-D wavefront.

Each estimates the length (m) of the drive still to go, and each knows what
the other does not; the planner takes the larger:

* :class:`DubinsTable`: the obstacle-free, curvature-bounded length from a pose
  to a goal, looked up in a table around the goal. It knows the heading, which
  the 2-D distance does not, and so matters near the goal.
* :func:`wavefront_distance_m`: the obstacle-aware length of the shortest
  8-connected walk from every cell of a coarser copy of the free-space grid to
  the goal. It knows the obstacles, and so matters far from the goal; an
  infinite distance at the start means that no path exists at all.
"""

from __future__ import annotations

import math

import numpy as np

from rescue_env.mission.dubins import dubins_length_m


class DubinsTable:
    """Dubins lengths (m) from poses on a grid in a goal's frame to that goal.

    Args:
        turn_radius_m: the paths' turning radius.
        resolution_m: spacing of the table's (x, y) grid (the search's bin size).
        yaw_bins: the search's heading bins; the table uses half as many (at least 8),
            plenty for a heuristic and half the set-up.
        extent_m: half-width of the table; poses farther from the goal get 0
            (the 2-D distance dominates there anyway).
        reverse_cost_factor: when reversing is allowed, what a reverse metre costs in
            forward metres; the lookup then takes the cheaper of driving forward and
            reversing all the way. None for forward-only planning.

    Attributes:
        table: (nx, ny, nyaw) lengths; index ``(n, n, 0)`` is the goal itself.
    """

    def __init__(
        self,
        turn_radius_m: float,
        resolution_m: float,
        yaw_bins: int,
        extent_m: float,
        reverse_cost_factor: float | None,
    ) -> None:
        self.resolution_m = resolution_m
        self.reverse_cost_factor = reverse_cost_factor
        n = int(round(extent_m / resolution_m))
        axis = np.arange(-n, n + 1) * resolution_m
        n_yaw = max(8, yaw_bins // 2)
        yaws = np.arange(n_yaw) * (2 * math.pi / n_yaw)
        # Mirror symmetry: (x, y, yaw) and (x, -y, -yaw) are equally far, so compute y >= 0 only.
        x, y, yaw = np.meshgrid(axis, axis[n:], yaws, indexing="ij")
        upper = dubins_length_m(np.stack([x, y, yaw], axis=-1), turn_radius_m)
        mirrored = upper[:, :0:-1, (-np.arange(n_yaw)) % n_yaw]
        self.table = np.concatenate([mirrored, upper], axis=1)

    def lengths_m(self, from_poses: np.ndarray, to_poses: np.ndarray) -> np.ndarray:
        """Table lookup between (N, 3) or (1, 3) poses (broadcast); 0 off the table."""
        table = self.table
        n = (table.shape[0] - 1) // 2
        c, s = np.cos(to_poses[:, 2]), np.sin(to_poses[:, 2])
        dx, dy = from_poses[:, 0] - to_poses[:, 0], from_poses[:, 1] - to_poses[:, 1]
        ix = np.rint((c * dx + s * dy) / self.resolution_m).astype(np.intp) + n
        iy = np.rint((-s * dx + c * dy) / self.resolution_m).astype(np.intp) + n
        n_yaw = table.shape[2]
        it = np.rint((from_poses[:, 2] - to_poses[:, 2]) * (n_yaw / (2 * math.pi))).astype(np.intp) % n_yaw
        inside = (ix >= 0) & (ix <= 2 * n) & (iy >= 0) & (iy <= 2 * n)
        out = np.zeros(ix.shape)
        out[inside] = table[ix[inside], iy[inside], it[inside]]
        if self.reverse_cost_factor is not None:
            # Reversing from A to B is driving forward from A turned round to B turned round:
            # in the goal frame that is the table at the mirrored position.
            rev = self.reverse_cost_factor * table[2 * n - ix[inside], 2 * n - iy[inside], it[inside]]
            out[inside] = np.minimum(out[inside], rev)
        return out


def wavefront_distance_m(
    free: np.ndarray,
    cell_m: float,
    origin_m: tuple[float, float],
    coarse_cell_m: float,
    goal_xy: np.ndarray,
) -> tuple[np.ndarray, float]:
    """Obstacle-aware distance (m) from every coarse cell to the one holding ``goal_xy``.

    ``free[iy, ix]`` is the fine grid (cells of ``cell_m``, corner ``origin_m``),
    coarsened by the whole factor nearest ``coarse_cell_m / cell_m``. Returns
    the distances, indexed like ``free`` but per coarse cell (``inf`` where the
    goal cannot be reached, everywhere if the goal is off the grid or
    blocked), and the coarse cell size (m).
    """
    f = max(1, int(round(coarse_cell_m / cell_m)))
    ny, nx = free.shape
    py, px = -ny % f, -nx % f
    padded = np.pad(free, ((0, py), (0, px)), constant_values=False)
    # A coarse cell is free if any fine cell in it is: optimistic, so coarsening
    # never closes a passage that the fine search could use.
    coarse_free = padded.reshape((ny + py) // f, f, (nx + px) // f, f).any(axis=(1, 3))
    coarse = f * cell_m
    ox, oy = origin_m
    gx = int((goal_xy[0] - ox) // coarse)
    gy = int((goal_xy[1] - oy) // coarse)
    dist = np.full(coarse_free.shape, np.inf)
    if not (0 <= gy < coarse_free.shape[0] and 0 <= gx < coarse_free.shape[1]) or not coarse_free[gy, gx]:
        return dist, coarse
    dist[gy, gx] = 0.0
    diag = math.sqrt(2.0) * coarse
    moves = [(dy, dx, diag if dy and dx else coarse) for dy in (-1, 0, 1) for dx in (-1, 0, 1) if dy or dx]
    padded_dist = np.full((coarse_free.shape[0] + 2, coarse_free.shape[1] + 2), np.inf)
    inner = (slice(1, -1), slice(1, -1))
    blocked = ~coarse_free
    # Relax every cell against its 8 neighbours at once until nothing changes.
    while True:
        padded_dist[inner] = dist
        new = dist.copy()
        for dy, dx, w in moves:
            np.minimum(
                new,
                padded_dist[1 + dy : 1 + dy + dist.shape[0], 1 + dx : 1 + dx + dist.shape[1]] + w,
                out=new,
            )
        new[blocked] = np.inf
        if np.array_equal(new, dist):
            return dist, coarse
        dist = new
