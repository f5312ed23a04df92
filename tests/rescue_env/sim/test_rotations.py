"""Batched quaternion arithmetic against independent formulas."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rescue_env.sim.rotations import (
    CONJUGATE,
    exp_rotations,
    quat_multiply,
    rotation_matrices,
    rotation_matrices_and_norms,
    rotation_vectors,
    yaw_from_matrices,
)


def random_unit_quaternions(n: int, seed: int = 0) -> np.ndarray:
    q = np.random.default_rng(seed).normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def rodrigues(rotvec: np.ndarray) -> np.ndarray:
    """Rotation matrix of one rotation vector, by Rodrigues' formula."""
    angle = np.linalg.norm(rotvec)
    if angle == 0:
        return np.eye(3)
    k = rotvec / angle
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def test_rotation_matrices_match_rodrigues():
    rng = np.random.default_rng(1)
    rotvec = rng.normal(size=(20, 3)) * rng.uniform(0, 3, size=(20, 1))
    matrices = rotation_matrices(exp_rotations(rotvec))
    for m, r in zip(matrices, rotvec, strict=True):
        np.testing.assert_allclose(m, rodrigues(r), atol=1e-12)


def test_yaw_quaternion_gives_yaw_matrix_and_heading():
    yaw = np.array([0.0, 0.3, -2.0, math.pi - 1e-9])
    q = np.stack([0 * yaw, 0 * yaw, np.sin(yaw / 2), np.cos(yaw / 2)], axis=1)
    m = rotation_matrices(q)
    np.testing.assert_allclose(m[:, 0, 0], np.cos(yaw), atol=1e-15)
    np.testing.assert_allclose(m[:, 1, 0], np.sin(yaw), atol=1e-15)
    np.testing.assert_allclose(yaw_from_matrices(m), yaw, atol=1e-12)


def test_products_compose_like_matrices_and_conjugates_invert():
    a, b = random_unit_quaternions(50, 2), random_unit_quaternions(50, 3)
    np.testing.assert_allclose(
        rotation_matrices(quat_multiply(a, b)), rotation_matrices(a) @ rotation_matrices(b), atol=1e-12
    )
    identity = quat_multiply(a, a * CONJUGATE)
    np.testing.assert_allclose(identity, np.tile([0, 0, 0, 1.0], (50, 1)), atol=1e-15)


def test_non_unit_quaternions_are_normalised_and_their_norms_reported():
    q = random_unit_quaternions(10, 4)
    scale = np.linspace(0.5, 2.0, 10)
    matrices, squared_norms = rotation_matrices_and_norms(q * scale[:, None])
    np.testing.assert_allclose(matrices, rotation_matrices(q), atol=1e-14)
    np.testing.assert_allclose(squared_norms, scale**2, rtol=1e-14)
    np.testing.assert_allclose(rotation_vectors(q * scale[:, None]), rotation_vectors(q), atol=1e-14)


@pytest.mark.parametrize("angle", [0.0, 1e-12, 1e-5, 0.5, 3.0, math.pi - 1e-6])
def test_rotation_vectors_invert_exp_rotations(angle):
    axes = np.random.default_rng(5).normal(size=(8, 3))
    rotvec = axes / np.linalg.norm(axes, axis=1, keepdims=True) * angle
    q = exp_rotations(rotvec)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-15)
    np.testing.assert_allclose(rotation_vectors(q), rotvec, atol=1e-12)
    # q and -q are the same rotation: the short way round either way.
    np.testing.assert_allclose(rotation_vectors(-q), rotvec, atol=1e-12)


def test_rows_do_not_depend_on_the_batch():
    a, b = random_unit_quaternions(64, 6), random_unit_quaternions(64, 7)
    full = (rotation_matrices(a), quat_multiply(a, b), rotation_vectors(a))
    for i in range(64):
        single = (
            rotation_matrices(a[i : i + 1]),
            quat_multiply(a[i : i + 1], b[i : i + 1]),
            rotation_vectors(a[i : i + 1]),
        )
        for f, s in zip(full, single, strict=True):
            assert np.array_equal(f[i], s[0])


def test_a_zero_quaternion_gives_its_zero_norm_without_warnings():
    with np.errstate(all="raise"):
        _, squared_norms = rotation_matrices_and_norms(np.zeros((1, 4)))
    assert squared_norms[0] == 0.0
