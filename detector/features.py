"""The detector's two features, computed from velocity streams: ``Q`` and ``|v_m|``.

The reference (allocating) implementation used for fitting, baselines and
plots; :class:`~detector.naive_bayes.NaiveBayesEntrapmentDetector` computes
the same quantities in place for speed, and the tests hold the two equal.
"""

from __future__ import annotations

import numpy as np

from detector.model import AUTHORS_WEIGHT, Weight, psd_weight
from detector.validation import finite_array


def divergence_features(
    v_assumed: object,
    w_assumed: object,
    v_measured: object,
    w_measured: object,
    weight: Weight | np.ndarray = AUTHORS_WEIGHT,
) -> tuple[np.ndarray, np.ndarray]:
    """``(Q, |v_m|)`` per sample.

    ``e_v = |v_a - v_m|``, ``e_w = |w_a - w_m|``,
    ``Q = sqrt([e_v e_w] R [e_v e_w]^T)`` with ``R = weight``.

    Args:
        v_assumed, w_assumed, v_measured, w_measured: (..., 3) arrays.
        weight: the 2x2 symmetric PSD matrix R.
    """
    names = ("v_assumed", "w_assumed", "v_measured", "w_measured")
    va, wa, vm, wm = (
        finite_array(n, x) for n, x in zip(names, (v_assumed, w_assumed, v_measured, w_measured), strict=True)
    )
    for name, array in zip(names, (va, wa, vm, wm), strict=True):
        if array.ndim == 0 or array.shape[-1] != 3 or array.shape != va.shape:
            raise ValueError(
                f"{name} must have shape (..., 3) equal to v_assumed's {va.shape}, got {array.shape}"
            )
    (r00, r01), (_, r11) = psd_weight("weight", weight)
    e_v = np.linalg.norm(va - vm, axis=-1)
    e_w = np.linalg.norm(wa - wm, axis=-1)
    q2 = r00 * e_v**2 + 2.0 * r01 * e_v * e_w + r11 * e_w**2
    return np.sqrt(np.maximum(q2, 0.0)), np.linalg.norm(vm, axis=-1)
