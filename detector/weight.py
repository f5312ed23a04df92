"""The weight matrix R of the divergence ``Q = sqrt([e_v e_w] R [e_v e_w]^T)``, shared by every model."""

from __future__ import annotations

import numpy as np

Weight = tuple[tuple[float, float], tuple[float, float]]

#: The authors' R = diag(1, 0.05): angular error (rad/s) counts 0.05 as much as
#: linear error (m/s). The paper states no R; this is from their ROS node.
AUTHORS_WEIGHT: Weight = ((1.0, 0.0), (0.0, 0.05))


def psd_weight(name: str, value: object) -> Weight:
    """``value`` as a symmetric positive semi-definite 2x2 matrix (tuple of rows), not all zero."""
    try:
        matrix = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a 2x2 matrix, got {value!r}") from None
    if matrix.shape != (2, 2):
        raise ValueError(f"{name} must be 2x2, got shape {matrix.shape}")
    if not np.isfinite(matrix).all():
        raise ValueError(f"{name} must be finite, got {matrix.tolist()}")
    if matrix[0, 1] != matrix[1, 0]:
        raise ValueError(f"{name} must be symmetric, got {matrix.tolist()}")
    scale = float(np.abs(matrix).max())
    if scale == 0.0:
        raise ValueError(f"{name} must not be all zero (Q would always be 0), got {matrix.tolist()}")
    if float(np.linalg.eigvalsh(matrix).min()) < -1e-12 * scale:
        raise ValueError(f"{name} must be positive semi-definite, got {matrix.tolist()}")
    return ((float(matrix[0, 0]), float(matrix[0, 1])), (float(matrix[1, 0]), float(matrix[1, 1])))
