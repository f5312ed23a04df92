"""Helpers for the detector tests (imported by name; not a conftest, so it cannot clash with others)."""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence

import numpy as np

from detector import EntrapmentAlarm

TWISTS = ("v_assumed", "w_assumed", "v_measured", "w_measured")
# Window lengths of one run: windows start and end at arbitrary samples.
WINDOWS = (10, 3, 1, 25, 40, 7, 10)


def stack_traces(traces: list[Mapping[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """Traces of one length as a batch: (T, n_rovers, 3) velocities, (T, n_rovers) truth."""
    return {key: np.stack([t[key] for t in traces], axis=1) for key in (*TWISTS, "entrapped_truth")}


def stream(detector, trace: Mapping[str, np.ndarray], alarm: EntrapmentAlarm | None = None) -> dict:
    """Feed a trace (leading axis = time) sample by sample; returns the stacked outputs."""
    rows: dict[str, list] = {"p_entrapped": [], "p_diverged": [], "p_stationary": [], "q": [], "raised": []}
    for k in range(trace["v_assumed"].shape[0]):
        estimate = detector.update(*(trace[key][k] for key in TWISTS))
        rows["p_entrapped"].append(estimate.p_entrapped)
        rows["p_diverged"].append(estimate.p_diverged)
        rows["p_stationary"].append(estimate.p_stationary)
        rows["q"].append(estimate.q)
        if alarm is not None:
            rows["raised"].append(alarm.update(estimate))
    return {key: np.array(value) for key, value in rows.items() if value}


def first(mask: np.ndarray, start: int = 0) -> int | None:
    """First index >= start where mask is true (None if never)."""
    hits = np.flatnonzero(np.asarray(mask)[start:])
    return int(hits[0]) + start if hits.size else None


def truth_onset_and_end(truth: np.ndarray) -> tuple[int, int]:
    """First entrapped sample and first sample after the last entrapped one."""
    entrapped = np.flatnonzero(truth)
    return int(entrapped[0]), int(entrapped[-1]) + 1


def by_windows(arrays: list[np.ndarray], windows: Sequence[int] = WINDOWS) -> Iterator[list[np.ndarray]]:
    """Consecutive windows of ``windows[k]`` samples (leading axis) of every array."""
    start = 0
    for steps in windows:
        yield [a[start : start + steps] for a in arrays]
        start += steps
