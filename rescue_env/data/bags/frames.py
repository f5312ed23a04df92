"""Frames and derived velocities: quaternions, world-to-body rotation, poses differentiated and low-passed.

Conventions: quaternions are ``(x, y, z, w)`` as in ROS ``geometry_msgs/Quaternion``
and rotate body vectors into the world (``v_world = R(q) v_body``). Twists are
``(N, 6)`` rows ``vx vy vz wx wy wz`` (m/s, rad/s). The detector wants body-frame
twists (REP-103: x forward, y left, z up), so a world-frame twist is rotated
by the transpose of the orientation at the same instant.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "body_twist_from_pose",
    "low_pass",
    "normalised_quaternions",
    "rotate_to_body",
    "yaw_quaternions",
]


def yaw_quaternions(yaw_rad: np.ndarray) -> np.ndarray:
    """(N, 4) quaternions of headings about +z (roll and pitch zero)."""
    half = 0.5 * np.asarray(yaw_rad, dtype=float)
    out = np.zeros((half.size, 4))
    out[:, 2] = np.sin(half)
    out[:, 3] = np.cos(half)
    return out


def normalised_quaternions(q: np.ndarray, where: str) -> np.ndarray:
    """``q`` (N, 4) scaled to unit length, with signs made continuous (q and -q are the same rotation).

    Continuity matters because the samples are interpolated and differenced:
    a sign flip between neighbours would look like a full turn.

    Raises:
        ValueError: a zero quaternion (``where`` names the source).
    """
    q = np.array(q, dtype=float)
    norm = np.linalg.norm(q, axis=1)
    bad = np.flatnonzero(norm < 1e-9)
    if bad.size:
        raise ValueError(f"{where}: orientation quaternion {q[bad[0]].tolist()} at sample {bad[0]} is zero")
    q /= norm[:, None]
    flips = np.cumsum(np.concatenate([[0], (np.sum(q[1:] * q[:-1], axis=1) < 0).astype(int)])) % 2
    q[flips == 1] *= -1.0
    return q


def _rotation_matrices(q: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotation matrices of unit quaternions (x, y, z, w)."""
    x, y, z, w = q.T
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], axis=-1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], axis=-1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], axis=-1),
        ],
        axis=1,
    )


def rotate_to_body(twist_world: np.ndarray, q: np.ndarray) -> np.ndarray:
    """World-frame twists (N, 6) expressed in the body frame given by orientations ``q`` (N, 4)."""
    r_t = np.swapaxes(_rotation_matrices(q), 1, 2)
    v = np.einsum("nij,nj->ni", r_t, twist_world[:, :3])
    w = np.einsum("nij,nj->ni", r_t, twist_world[:, 3:])
    return np.hstack([v, w])


def _quaternion_product(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ax, ay, az, aw = a.T
    bx, by, bz, bw = b.T
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=-1,
    )


def low_pass(x: np.ndarray, cutoff_hz: float, interval_s: float) -> np.ndarray:
    """Causal first-order low-pass along axis 0 (what an on-board filter would see, lag ~1/(2 pi fc)).

    Causal rather than zero-phase on purpose: the detector runs online, and a
    filter that looks ahead would let the offline replay detect earlier than
    the rover could.
    """
    alpha = 1.0 - math.exp(-2.0 * math.pi * cutoff_hz * interval_s)
    out = np.empty_like(x)
    state = x[0].copy()
    for k in range(x.shape[0]):
        state += alpha * (x[k] - state)
        out[k] = state
    return out


def body_twist_from_pose(
    position_m: np.ndarray, q: np.ndarray, interval_s: float, cutoff_hz: float
) -> np.ndarray:
    """Body-frame twists (N, 6) of a pose sampled uniformly every ``interval_s``.

    Central differences (one-sided at the ends) give the world linear velocity,
    rotated into the body frame at each sample; the relative rotation between
    the neighbours gives the body angular velocity. Both are then low-passed
    (:func:`low_pass`): differencing a motion-capture pose amplifies its noise.

    Args:
        position_m: (N, 3) world positions, N >= 2.
        q: (N, 4) unit orientations (x, y, z, w), continuous in sign.
        interval_s: the uniform sample interval.
        cutoff_hz: the low-pass cutoff.
    """
    n = position_m.shape[0]
    if n < 2:
        raise ValueError(f"a pose needs at least 2 samples to be differentiated, got {n}")
    lo = np.concatenate([[0], np.arange(n - 1)])
    hi = np.concatenate([np.arange(1, n), [n - 1]])
    span_s = (hi - lo) * interval_s
    v_world = (position_m[hi] - position_m[lo]) / span_s[:, None]
    v_body = np.einsum("nij,nj->ni", np.swapaxes(_rotation_matrices(q), 1, 2), v_world)
    conj = q[lo] * np.array([-1.0, -1.0, -1.0, 1.0])
    relative = _quaternion_product(conj, q[hi])  # rotation from lo to hi, in lo's body frame
    relative[relative[:, 3] < 0] *= -1.0
    vector = relative[:, :3]
    sin_half = np.linalg.norm(vector, axis=1)
    angle = 2.0 * np.arctan2(sin_half, relative[:, 3])
    axis = np.divide(vector, sin_half[:, None], out=np.zeros_like(vector), where=sin_half[:, None] > 1e-15)
    w_body = axis * (angle / span_s)[:, None]
    return low_pass(np.hstack([v_body, w_body]), cutoff_hz, interval_s)
