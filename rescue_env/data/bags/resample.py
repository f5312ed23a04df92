"""Streams on their own clocks, aligned to the detector's rate.

A :class:`Stream` is what one source yields: integer nanosecond stamps and
one row of values per message, in arrival order. :func:`clean_stream` sorts
it by stamp (counting the stamps that arrived out of order) and keeps the last
of any messages with the same stamp (counting them). :func:`align` puts every
stream on one uniform grid:

- the grid runs from the latest first stamp to the earliest last stamp of all
  streams (the span they all cover) every ``1 / rate_hz``, computed in
  integer nanoseconds so that a grid that coincides with a stream's stamps
  reproduces its values exactly;
- between two samples closer than ``max_gap_s`` values are interpolated
  linearly (``interpolation="linear"``) or held (``"hold"``, for flags);
- inside a *gap* (consecutive samples farther apart than ``max_gap_s``) the
  last value before the gap is held, as an on-board detector would keep its
  last message (a pose is interpolated through the gap instead:
  ``hold_gaps=False``), and the grid samples are flagged so the outputs say
  which samples rest on stale data.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from rescue_env.data.bags.frames import normalised_quaternions

__all__ = ["AlignedStream", "AlignmentConfig", "Stream", "align", "clean_stream", "grid_interval_s"]

Interpolation = Literal["linear", "hold"]


@dataclass(frozen=True)
class Stream:
    """One source's samples: ``t_ns`` (N,) int64 stamps and ``values`` (N, K) float64, arrival order.

    Attributes:
        name: the source as the user wrote it (used in every message about it).
        clock: where the stamps come from (``header``, ``bag`` receive time, ``csv`` column).
        out_of_order: stamps earlier than the one before them, as read (set by :func:`clean_stream`).
        duplicates: messages dropped because a later one had the same stamp.
    """

    name: str
    t_ns: np.ndarray = field(repr=False)
    values: np.ndarray = field(repr=False)
    clock: str = "header"
    interpolation: Interpolation = "linear"
    #: First of four columns holding an orientation quaternion (x, y, z, w), or None.
    quaternion_column: int | None = None
    #: Hold the last value across a gap (velocities, flags); a pose is interpolated through it
    #: instead, as a held position would read as a stop and then a jump.
    hold_gaps: bool = True
    out_of_order: int = 0
    duplicates: int = 0

    def __post_init__(self) -> None:
        t = np.asarray(self.t_ns, dtype=np.int64)
        values = np.asarray(self.values, dtype=float)
        if values.ndim == 1:
            values = values[:, None]
        if t.ndim != 1 or values.shape[0] != t.size:
            raise ValueError(f"{self.name}: {t.size} stamps but values of shape {values.shape}")
        object.__setattr__(self, "t_ns", t)
        object.__setattr__(self, "values", values)

    @property
    def n_samples(self) -> int:
        return int(self.t_ns.size)


def clean_stream(stream: Stream) -> Stream:
    """``stream`` sorted by stamp, one sample per stamp (the last to arrive), with the counts set.

    Raises:
        ValueError: no samples (the message names the source).
    """
    if stream.n_samples == 0:
        raise ValueError(f"{stream.name}: no messages")
    t = stream.t_ns
    out_of_order = int(np.count_nonzero(np.diff(t) < 0))
    order = np.argsort(t, kind="stable")
    t, values = t[order], stream.values[order]
    # Of equal stamps keep the last in arrival order: the stable sort keeps arrival order among them.
    keep = np.concatenate([t[1:] != t[:-1], [True]])
    values = values[keep]
    q = stream.quaternion_column
    if q is not None:  # unit length and continuous in sign in time order, before anything interpolates
        values[:, q : q + 4] = normalised_quaternions(values[:, q : q + 4], stream.name)
    return Stream(
        stream.name,
        t[keep],
        values,
        clock=stream.clock,
        interpolation=stream.interpolation,
        quaternion_column=q,
        hold_gaps=stream.hold_gaps,
        out_of_order=out_of_order,
        duplicates=int(t.size - np.count_nonzero(keep)),
    )


@dataclass(frozen=True)
class AlignmentConfig:
    """How streams are put on the detector's grid.

    Attributes:
        rate_hz: the grid's (the detector's) rate.
        max_gap_s: consecutive samples farther apart than this bound a gap; values are held
            across it and its grid samples flagged.
    """

    rate_hz: float = 100.0
    max_gap_s: float = 0.25

    def __post_init__(self) -> None:
        for name in ("rate_hz", "max_gap_s"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
                raise ValueError(f"AlignmentConfig.{name} must be a positive number, got {value!r}")
            if not math.isfinite(value):
                raise ValueError(f"AlignmentConfig.{name} must be finite, got {value!r}")

    @property
    def step_ns(self) -> int:
        return max(1, round(1e9 / self.rate_hz))


def grid_interval_s(step_ns: int) -> float:
    """The detector's update interval for a grid step: the one conversion every input path shares."""
    return step_ns / 1e9


@dataclass(frozen=True)
class AlignedStream:
    """A stream on the grid: ``values`` (T, K), ``in_gap`` (T,) and what was found on the way."""

    stream: Stream = field(repr=False)
    values: np.ndarray = field(repr=False)
    in_gap: np.ndarray = field(repr=False)
    n_gaps: int
    gap_s: float
    longest_gap_s: float

    def report(self) -> dict[str, Any]:
        """JSON-ready figures about the stream (rates, gaps, out-of-order and duplicate stamps)."""
        t = self.stream.t_ns
        steps = np.diff(t) / 1e9
        median = float(np.median(steps)) if steps.size else math.nan
        return {
            "source": self.stream.name,
            "clock": self.stream.clock,
            "n_messages": self.stream.n_samples + self.stream.duplicates,
            "first_stamp_s": t[0] / 1e9,
            "last_stamp_s": t[-1] / 1e9,
            "median_interval_s": median,
            "rate_hz": 1.0 / median if median > 0 else None,
            "out_of_order": self.stream.out_of_order,
            "duplicates": self.stream.duplicates,
            "n_gaps": self.n_gaps,
            "gap_s": self.gap_s,
            "longest_gap_s": self.longest_gap_s,
            "grid_samples_in_gaps": int(np.count_nonzero(self.in_gap)),
        }


def _grid(streams: list[Stream], config: AlignmentConfig) -> np.ndarray:
    start = max(int(s.t_ns[0]) for s in streams)
    end = min(int(s.t_ns[-1]) for s in streams)
    if end <= start:
        spans = ", ".join(f"{s.name} [{s.t_ns[0] / 1e9:.3f}, {s.t_ns[-1] / 1e9:.3f}] s" for s in streams)
        raise ValueError(
            f"the sources do not overlap in time ({spans}); on different clocks? "
            "(try clock=bag on the source whose header stamps differ)"
        )
    step = config.step_ns
    n = (end - start) // step + 1
    if n < 2:
        raise ValueError(f"the sources overlap for {(end - start) / 1e9:g} s, less than two samples")
    return start + step * np.arange(n, dtype=np.int64)


def _on_grid(stream: Stream, grid_ns: np.ndarray, max_gap_ns: int) -> AlignedStream:
    t = stream.t_ns
    # Relative to the grid's start in integers first: float64 cannot hold epoch nanoseconds exactly.
    origin = int(grid_ns[0])
    x = (t - origin).astype(float)
    g = (grid_ns - origin).astype(float)
    after = np.searchsorted(t, grid_ns, side="right")  # index of the first sample after each grid time
    before = np.clip(after - 1, 0, t.size - 1)
    if stream.interpolation == "hold":
        values = stream.values[before]
    else:
        values = np.column_stack([np.interp(g, x, column) for column in stream.values.T])
    steps = np.diff(t)
    gap_after = np.concatenate([steps > max_gap_ns, [False]])  # a gap follows sample i
    exact = t[before] == grid_ns
    in_gap = gap_after[before] & ~exact
    if stream.hold_gaps:
        values[in_gap] = stream.values[before[in_gap]]
    gaps = steps[steps > max_gap_ns] / 1e9
    return AlignedStream(
        stream,
        values,
        in_gap,
        n_gaps=int(gaps.size),
        gap_s=float(gaps.sum()),
        longest_gap_s=float(gaps.max()) if gaps.size else 0.0,
    )


def align(streams: list[Stream], config: AlignmentConfig) -> tuple[np.ndarray, list[AlignedStream]]:
    """``(grid_ns, aligned)``: the uniform grid (T,) int64 and each stream on it (see the module docstring).

    Raises:
        ValueError: no streams, an empty stream, or streams that do not overlap in time.
    """
    if not streams:
        raise ValueError("no sources to align")
    cleaned = [clean_stream(s) for s in streams]
    grid = _grid(cleaned, config)
    max_gap_ns = round(config.max_gap_s * 1e9)
    return grid, [_on_grid(s, grid, max_gap_ns) for s in cleaned]
