"""Batched rotation arithmetic on ``(N, 4)`` quaternions ``(x, y, z, w)``, PyBullet's order.

The sensors call these every tick for a handful of rovers, where the cost is
the number of numpy calls rather than the arithmetic; so each function is a few
vectorised calls. Products and rotation matrices are bilinear in the
quaternion components and are computed as one contraction of the two
quaternions with a constant table. (SciPy's ``Rotation`` does the same maths but is
not a dependency and costs tens of microseconds per construction.)

Rotation matrices map body to world coordinates: ``v_world = R @ v_body``;
with row vectors, ``v_body = v_world @ R``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = [
    "CONJUGATE",
    "exp_rotations",
    "quat_multiply",
    "rotation_matrices",
    "rotation_matrices_and_norms",
    "rotation_vectors",
    "yaw_from_matrices",
]


def _bilinear_table(entries: Sequence[Sequence[tuple[float, int, int]]]) -> np.ndarray:
    """(4, 4, K) table T with ``out_k = sum_ij a_i b_j T_ijk`` for ``out_k = sum c a_i b_j``."""
    table = np.zeros((4, 4, len(entries)))
    for column, terms in enumerate(entries):
        for coefficient, i, j in terms:
            table[i, j, column] += coefficient
    table.flags.writeable = False
    return table


def _bilinear(a: np.ndarray, b: np.ndarray, table: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    # einsum rather than a BLAS product: BLAS picks kernels by batch size, and then row i of a batch
    # can differ in the last bit from the same row alone; einsum's loops do not depend on N.
    return np.einsum("ni,nj,ijk->nk", a, b, table, out=out)


_X, _Y, _Z, _W = 0, 1, 2, 3
# Rotation matrix entries, row-major, as quadratic forms, then |q|^2 as a tenth column. The diagonal
# uses 1 = xx + yy + zz + ww so that the form is homogeneous: dividing by the last column normalises.
_MATRIX_TABLE = _bilinear_table(
    [
        [(1, _W, _W), (1, _X, _X), (-1, _Y, _Y), (-1, _Z, _Z)],
        [(2, _X, _Y), (-2, _Z, _W)],
        [(2, _X, _Z), (2, _Y, _W)],
        [(2, _X, _Y), (2, _Z, _W)],
        [(1, _W, _W), (-1, _X, _X), (1, _Y, _Y), (-1, _Z, _Z)],
        [(2, _Y, _Z), (-2, _X, _W)],
        [(2, _X, _Z), (-2, _Y, _W)],
        [(2, _Y, _Z), (2, _X, _W)],
        [(1, _W, _W), (-1, _X, _X), (-1, _Y, _Y), (1, _Z, _Z)],
        [(1, _X, _X), (1, _Y, _Y), (1, _Z, _Z), (1, _W, _W)],
    ]
)
# Hamilton product a * b as bilinear forms in (a_i, b_j).
_PRODUCT_TABLE = _bilinear_table(
    [
        [(1, _W, _X), (1, _X, _W), (1, _Y, _Z), (-1, _Z, _Y)],
        [(1, _W, _Y), (-1, _X, _Z), (1, _Y, _W), (1, _Z, _X)],
        [(1, _W, _Z), (1, _X, _Y), (-1, _Y, _X), (1, _Z, _W)],
        [(1, _W, _W), (-1, _X, _X), (-1, _Y, _Y), (-1, _Z, _Z)],
    ]
)

CONJUGATE = np.array([-1.0, -1.0, -1.0, 1.0])
"""Multiply a quaternion by this to conjugate (invert, for a unit one) it."""
CONJUGATE.flags.writeable = False


def rotation_matrices_and_norms(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3, 3) body-to-world rotation matrices of quaternions (N, 4) of any norm, and their ``|q|^2``.

    The matrices are those of the normalised quaternions; the squared norms
    come with them at no extra cost, for callers that check their inputs.
    """
    flat = _bilinear(q, q, _MATRIX_TABLE)
    squared_norms = flat[:, 9]
    # The floor keeps a zero quaternion (a caller bug the caller checks for) from raising warnings.
    return (flat[:, :9] / np.maximum(squared_norms, 1e-300)[:, None]).reshape(-1, 3, 3), squared_norms


def rotation_matrices(q: np.ndarray) -> np.ndarray:
    """(N, 3, 3) body-to-world rotation matrices of quaternions (N, 4), normalised."""
    return rotation_matrices_and_norms(q)[0]


def quat_multiply(a: np.ndarray, b: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Hamilton products ``a * b`` (rotate by ``b`` in ``a``'s frame, then by ``a``) of (N, 4) arrays.

    ``out``: an (N, 4) array to write the products into (it must not overlap ``a`` or ``b``).
    """
    return _bilinear(a, b, _PRODUCT_TABLE, out)


def rotation_vectors(q: np.ndarray) -> np.ndarray:
    """(N, 3) rotation vectors (axis times angle, the short way round) of quaternions of any norm."""
    vec = q[:, :3]
    vec_norm = np.sqrt(np.einsum("ij,ij->i", vec, vec))
    # angle / |vector part|: both arguments of arctan2 scale with |q|, so the norm drops out. Where the
    # vector part is 0 any finite factor will do; the tiny offset changes no other value.
    factor = np.arctan2(vec_norm, np.abs(q[:, 3])) / (vec_norm + 1e-300)
    # The sign of w picks the representative with |angle| <= pi.
    return vec * np.copysign(2.0 * factor, q[:, 3])[:, None]


def exp_rotations(rotvec: np.ndarray) -> np.ndarray:
    """Unit quaternions (N, 4) of rotation vectors (N, 3) of any size."""
    angle = np.sqrt(np.einsum("ij,ij->i", rotvec, rotvec))
    half = 0.5 * angle
    q = np.empty((rotvec.shape[0], 4))
    # sin(half) / angle tends to 1/2 as the angle vanishes; below 1e-8 rad the difference is below 1e-17.
    q[:, :3] = rotvec * np.where(angle > 1e-8, np.sin(half) / np.maximum(angle, 1e-300), 0.5)[:, None]
    q[:, 3] = np.cos(half)
    return q


def yaw_from_matrices(matrices: np.ndarray) -> np.ndarray:
    """Heading (rad, in (-pi, pi]) of the body x axis projected on the world xy plane."""
    return np.arctan2(matrices[:, 1, 0], matrices[:, 0, 0])


def yaw_quaternion(yaw_rad: float) -> tuple[float, float, float, float]:
    """The (x, y, z, w) quaternion of a turn by ``yaw_rad`` about z."""
    return (0.0, 0.0, math.sin(yaw_rad / 2), math.cos(yaw_rad / 2))


def quat_to_matrix(quat_xyzw: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of a unit quaternion in PyBullet's (x, y, z, w) order."""
    x, y, z, w = (float(v) for v in quat_xyzw)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
