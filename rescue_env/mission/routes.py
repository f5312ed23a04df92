"""Routes: a rover's progress along its closed loop of waypoints, and the detour around a hazard.

World frame (REP-103), metres. A route is an (M, 2) array of waypoints
driven in order and closed back to the first.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["RouteTracker", "detour_route", "detour_with_index"]


class RouteTracker:
    """Progress of one rover along a closed loop of waypoints.

    Progress (m) is the path length to the current waypoint minus the straight
    distance left to it; the waypoint advances when the rover comes within
    ``reached_m`` of it, so progress grows steadily while the rover follows the
    loop and shrinks if it drives away from it.
    """

    def __init__(self, waypoints: np.ndarray, reached_m: float) -> None:
        self.set_route(waypoints, 0)
        self.reached_m = reached_m

    def set_route(self, waypoints: np.ndarray, index: int) -> None:
        """Follow ``waypoints`` from ``waypoints[index]`` on; the progress made so far is kept."""
        wp = np.asarray(waypoints, dtype=float)
        if wp.ndim != 2 or wp.shape[1] != 2 or len(wp) < 2 or not np.all(np.isfinite(wp)):
            raise ValueError(f"waypoints must be a finite (M >= 2, 2) array, got shape {wp.shape}")
        self.waypoints = wp
        self.index = int(index) % len(wp)
        self._leg = np.linalg.norm(np.roll(wp, -1, axis=0) - wp, axis=1)  # leg k: wp[k] -> wp[k+1]
        self._legs = self._leg.tolist()
        self._points = wp.tolist()
        self._done_m = getattr(self, "_done_m", 0.0)

    @property
    def current(self) -> np.ndarray:
        """The waypoint the rover heads for, world (x, y) in m."""
        return self.waypoints[self.index]

    def _distance(self, xy: np.ndarray) -> float:
        """Straight distance to the current waypoint: ``np.hypot`` of the same differences, on floats."""
        x, y = xy.tolist() if isinstance(xy, np.ndarray) else xy
        wx, wy = self._points[self.index]
        return float(np.hypot(wx - x, wy - y))

    def progress(self, xy: np.ndarray) -> float:
        """Route progress (m) of a rover at world ``xy``."""
        return self._done_m - self._distance(xy)

    def update(self, xy: np.ndarray) -> None:
        """Advance past every waypoint within ``reached_m`` of world ``xy``."""
        while self._distance(xy) < self.reached_m:
            self._done_m += self._legs[self.index]
            self.index = (self.index + 1) % len(self._points)

    def advance(self, xy: np.ndarray | tuple[float, float]) -> float:
        """:meth:`update`, then :meth:`progress` at ``xy`` (m), with one distance per waypoint."""
        x, y = xy.tolist() if isinstance(xy, np.ndarray) else xy
        while True:
            wx, wy = self._points[self.index]
            distance = float(np.hypot(wx - x, wy - y))
            if not distance < self.reached_m:
                return self._done_m - distance
            self._done_m += self._legs[self.index]
            self.index = (self.index + 1) % len(self._points)


def detour_route(
    route: np.ndarray, centre_xy: np.ndarray, clearance_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """The route with every waypoint inside ``clearance_m`` of a hazard pushed out of it.

    Used after a rescue so the freed victim does not drive back onto the hazard
    it was pulled off: waypoints near the reported hazard move radially (or to
    the route's left when a waypoint sits on the centre) to the clearance
    circle, and two side-step waypoints are inserted on every leg that crosses it.

    Returns:
        ``(new_route, starts)``: the new (M', 2) loop, and for each original
        waypoint ``k`` the index of its (pushed) copy in ``new_route``; the
        side-steps of leg ``k`` follow it.
    """
    route = np.asarray(route, dtype=float)
    centre = np.asarray(centre_xy, dtype=float)
    if not np.isfinite(clearance_m) or clearance_m <= 0:
        raise ValueError(f"clearance_m must be positive and finite, got {clearance_m!r}")
    out: list[np.ndarray] = []
    starts = np.zeros(len(route), dtype=int)
    m = len(route)
    for k in range(m):
        a, b = route[k], route[(k + 1) % m]
        starts[k] = len(out)
        out.append(_push_out(a, centre, clearance_m, b - a))
        seg = b - a
        length2 = float(seg @ seg)
        if length2 <= 0:
            continue
        s = float(np.clip((centre - a) @ seg / length2, 0.0, 1.0))
        closest = a + s * seg
        if 0.0 < s < 1.0 and np.linalg.norm(closest - centre) < clearance_m:
            # Step around on the leg's left, the side every lane loop turns to.
            normal = np.array([-seg[1], seg[0]]) / math.sqrt(length2)
            tangent = seg / math.sqrt(length2)
            out.append(centre - tangent * clearance_m * 0.7 + normal * clearance_m)
            out.append(centre + tangent * clearance_m * 0.7 + normal * clearance_m)
    return np.array(out), starts


def _push_out(p: np.ndarray, centre: np.ndarray, clearance_m: float, direction: np.ndarray) -> np.ndarray:
    d = p - centre
    dist = float(np.linalg.norm(d))
    if dist >= clearance_m:
        return p
    if dist < 1e-9:
        n = float(np.linalg.norm(direction))
        d = np.array([-direction[1], direction[0]]) / n if n > 0 else np.array([0.0, 1.0])
        dist = 1.0
    return centre + d / dist * clearance_m


def detour_with_index(
    route: np.ndarray, index: int, hazard_xy: np.ndarray | None, clearance_m: float
) -> tuple[np.ndarray, int]:
    """:func:`detour_route` plus the index of the waypoint to head for next.

    The rover was heading for ``route[index]`` along the leg from the previous
    waypoint; it now heads for the first new waypoint after that leg's start,
    a side-step when one was inserted there. ``hazard_xy=None`` keeps the route.
    """
    if hazard_xy is None:
        return route, index
    new, starts = detour_route(route, hazard_xy, clearance_m)
    prev = (index - 1) % len(route)
    return new, int((starts[prev] + 1) % len(new))
