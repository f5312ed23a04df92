"""Dubins paths: the shortest forward-only curvature-bounded paths between two poses.

The planner uses them as its analytic expansion (a collision-free Dubins shot
to the goal ends the search with the goal heading met exactly). No maintained
package for this is in the project's dependencies, so the six classic words
(Shkel and Lumelsky, 2001; the closed forms also used by A. Walker's ``dubins``
library) are written here and every candidate is verified by integrating it:
a word whose end misses the goal is dropped rather than trusted.
"""

from __future__ import annotations

import math

import numpy as np

from detector.validation import positive_float
from rescue_env.mission.geometry import integrate_arc, wrap_angle

_TWO_PI = 2 * math.pi
_END_TOLERANCE_M = 1e-6
_END_TOLERANCE_RAD = 1e-6


_FULL_TURN_SLACK = 1e-9


def _mod2pi(a: float) -> float:
    v = a - _TWO_PI * math.floor(a / _TWO_PI)
    # An angle a rounding error short of a full turn is no turn: never loop a whole circle.
    return 0.0 if v > _TWO_PI - _FULL_TURN_SLACK else v


def _mod2pi_array(a: np.ndarray) -> np.ndarray:
    v = np.mod(a, _TWO_PI)
    return np.where(v > _TWO_PI - _FULL_TURN_SLACK, 0.0, v)


def _words(alpha: float, beta: float, d: float) -> list[tuple[str, float, float, float]]:
    """(word, t, p, q) in units of the turning radius, for the normalised problem."""
    sa, sb, ca, cb = math.sin(alpha), math.sin(beta), math.cos(alpha), math.cos(beta)
    c_ab = math.cos(alpha - beta)
    out = []

    p_sq = 2 + d * d - 2 * c_ab + 2 * d * (sa - sb)
    if p_sq >= 0:
        tmp = math.atan2(cb - ca, d + sa - sb)
        out.append(("LSL", _mod2pi(tmp - alpha), math.sqrt(p_sq), _mod2pi(beta - tmp)))

    p_sq = 2 + d * d - 2 * c_ab + 2 * d * (sb - sa)
    if p_sq >= 0:
        tmp = math.atan2(ca - cb, d - sa + sb)
        out.append(("RSR", _mod2pi(alpha - tmp), math.sqrt(p_sq), _mod2pi(tmp - beta)))

    p_sq = -2 + d * d + 2 * c_ab + 2 * d * (sa + sb)
    if p_sq >= 0:
        p = math.sqrt(p_sq)
        tmp = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        out.append(("LSR", _mod2pi(tmp - alpha), p, _mod2pi(tmp - beta)))

    p_sq = -2 + d * d + 2 * c_ab - 2 * d * (sa + sb)
    if p_sq >= 0:
        p = math.sqrt(p_sq)
        tmp = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        out.append(("RSL", _mod2pi(alpha - tmp), p, _mod2pi(beta - tmp)))

    tmp = (6 - d * d + 2 * c_ab + 2 * d * (sa - sb)) / 8
    if abs(tmp) <= 1:
        p = _mod2pi(_TWO_PI - math.acos(tmp))
        t = _mod2pi(alpha - math.atan2(ca - cb, d - sa + sb) + p / 2)
        out.append(("RLR", t, p, _mod2pi(alpha - beta - t + p)))

    tmp = (6 - d * d + 2 * c_ab + 2 * d * (sb - sa)) / 8
    if abs(tmp) <= 1:
        p = _mod2pi(_TWO_PI - math.acos(tmp))
        t = _mod2pi(-alpha - math.atan2(ca - cb, d + sa - sb) + p / 2)
        out.append(("LRL", t, p, _mod2pi(beta - alpha - t + p)))
    return out


def dubins_paths(
    start: np.ndarray, goal: np.ndarray, turn_radius_m: float, max_paths: int = 6
) -> list[tuple[float, list[tuple[float, float]]]]:
    """The (up to ``max_paths``) shortest valid Dubins paths from ``start`` to ``goal``, shortest first.

    Returns a list of ``(length_m, segments)`` where ``segments`` is a list of
    ``(curvature_1pm, length_m)`` (positive curvature = left turn), all forward.
    """
    positive_float("turn_radius_m", turn_radius_m)
    dx, dy = goal[0] - start[0], goal[1] - start[1]
    theta = math.atan2(dy, dx)
    d = math.hypot(dx, dy) / turn_radius_m
    alpha = _mod2pi(start[2] - theta)
    beta = _mod2pi(goal[2] - theta)
    k = 1.0 / turn_radius_m
    curv = {"L": k, "S": 0.0, "R": -k}
    candidates: list[tuple[float, list[tuple[float, float]]]] = []
    # Shortest first, and only as many verified as asked for: this runs inside the search loop.
    for word, t, p, q in sorted(_words(alpha, beta, d), key=lambda w: w[1] + w[2] + w[3]):
        if len(candidates) == max_paths:
            break
        segments = [(curv[c], n * turn_radius_m) for c, n in zip(word, (t, p, q), strict=True) if n > 1e-12]
        end = np.asarray(start, dtype=float)
        for curvature, length in segments:
            end = integrate_arc(end, curvature, length)
        yaw_err = abs(wrap_angle(end[2] - goal[2]))
        pos_err = math.hypot(end[0] - goal[0], end[1] - goal[1])
        if pos_err <= _END_TOLERANCE_M * max(1.0, turn_radius_m * d) and yaw_err <= _END_TOLERANCE_RAD:
            candidates.append((sum(length for _, length in segments), segments))
    candidates.sort(key=lambda c: c[0])
    return candidates


def dubins_length_m(start_in_goal_frame: np.ndarray, turn_radius_m: float) -> np.ndarray:
    """Length (m) of the shortest Dubins path from each start pose to the origin pose (0, 0, 0).

    Vectorised over (..., 3) start poses expressed in the goal's frame; the same
    closed forms as :func:`dubins_paths`, used by the planner as a heading-aware
    heuristic table.
    """
    p = np.asarray(start_in_goal_frame, dtype=float)
    # Normalised problem: from (0, 0, alpha) to (d, 0, beta) along the chord direction.
    dx, dy = -p[..., 0], -p[..., 1]
    theta = np.arctan2(dy, dx)
    d = np.hypot(dx, dy) / turn_radius_m
    alpha = _mod2pi_array(p[..., 2] - theta)
    beta = _mod2pi_array(-theta)
    sa, sb, ca, cb = np.sin(alpha), np.sin(beta), np.cos(alpha), np.cos(beta)
    c_ab = np.cos(alpha - beta)
    best = np.full(d.shape, np.inf)
    with np.errstate(invalid="ignore"):
        # LSL, RSR
        for sign in (1.0, -1.0):
            p_sq = 2 + d * d - 2 * c_ab + 2 * d * sign * (sa - sb)
            tmp = np.arctan2(sign * (cb - ca), d + sign * (sa - sb))
            t = _mod2pi_array(sign * (tmp - alpha))
            q = _mod2pi_array(sign * (beta - tmp))
            best = np.where(p_sq >= 0, np.minimum(best, t + np.sqrt(np.maximum(p_sq, 0)) + q), best)
        # LSR
        p_sq = -2 + d * d + 2 * c_ab + 2 * d * (sa + sb)
        pp = np.sqrt(np.maximum(p_sq, 0))
        tmp = np.arctan2(-ca - cb, d + sa + sb) - np.arctan2(-2.0, pp)
        total = _mod2pi_array(tmp - alpha) + pp + _mod2pi_array(tmp - beta)
        best = np.where(p_sq >= 0, np.minimum(best, total), best)
        # RSL
        p_sq = -2 + d * d + 2 * c_ab - 2 * d * (sa + sb)
        pp = np.sqrt(np.maximum(p_sq, 0))
        tmp = np.arctan2(ca + cb, d - sa - sb) - np.arctan2(2.0, pp)
        total = _mod2pi_array(alpha - tmp) + pp + _mod2pi_array(beta - tmp)
        best = np.where(p_sq >= 0, np.minimum(best, total), best)
        # RLR
        tmp = (6 - d * d + 2 * c_ab + 2 * d * (sa - sb)) / 8
        pp = _mod2pi_array(_TWO_PI - np.arccos(np.clip(tmp, -1, 1)))
        t = _mod2pi_array(alpha - np.arctan2(ca - cb, d - sa + sb) + pp / 2)
        total = t + pp + _mod2pi_array(alpha - beta - t + pp)
        best = np.where(np.abs(tmp) <= 1, np.minimum(best, total), best)
        # LRL
        tmp = (6 - d * d + 2 * c_ab + 2 * d * (sb - sa)) / 8
        pp = _mod2pi_array(_TWO_PI - np.arccos(np.clip(tmp, -1, 1)))
        t = _mod2pi_array(-alpha - np.arctan2(ca - cb, d + sa - sb) + pp / 2)
        total = t + pp + _mod2pi_array(beta - alpha - t + pp)
        best = np.where(np.abs(tmp) <= 1, np.minimum(best, total), best)
    return best * turn_radius_m
