"""The sensors' own copy of each call's input arrays, checked for shape and finiteness."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np


class Inputs:
    """A preallocated (N, width) float64 buffer that holds one call's input arrays side by side.

    ``fields`` names the inputs in call order with their widths, e.g.
    ``[("position", 3), ("quaternion", 4)]``: ``slices`` then picks each one's
    columns out of the buffer. Copying the inputs into one buffer costs less
    than checking each separately and leaves the sensor with its own copy,
    whatever the caller does with its arrays afterwards.
    """

    def __init__(self, owner: str, n_rovers: int, fields: Sequence[tuple[str, int]]) -> None:
        self.owner = owner
        self.names = tuple(name for name, _ in fields)
        widths = [width for _, width in fields]
        starts = np.cumsum([0, *widths])
        self.slices = tuple(slice(int(a), int(b)) for a, b in zip(starts[:-1], starts[1:], strict=True))
        self.shapes = tuple((n_rovers, width) for width in widths)
        self.buffer = np.zeros((n_rovers, int(starts[-1])))
        self._windows: dict[int, np.ndarray] = {}

    def load(self, *values: np.ndarray) -> np.ndarray:
        """Copy ``values`` in, checking shape and finiteness; a ValueError names the bad field."""
        buffer = self.buffer
        for name, part, shape, value in zip(self.names, self.slices, self.shapes, values, strict=True):
            a = np.asarray(value)
            if a.shape != shape:
                raise ValueError(f"{self.owner}: {name} must have shape {shape}, got {a.shape}")
            buffer[:, part] = a
        # One sum is NaN or infinite whenever an element is (or, harmlessly, when huge values overflow).
        if not math.isfinite(buffer.sum()):
            for name, part in zip(self.names, self.slices, strict=True):
                if not np.isfinite(buffer[:, part]).all():
                    raise ValueError(f"{self.owner}: {name} must be finite, got {buffer[:, part].tolist()}")
        return buffer

    def load_window(self, steps: int, *values: np.ndarray) -> np.ndarray:
        """As :meth:`load` for ``steps`` ticks: (T, N, width) from arrays of shape (T, N, field width).

        The buffer is this object's, reused by the next window of the same length: callers copy
        what they keep.
        """
        buffer = self._windows.get(steps)
        if buffer is None:
            buffer = self._windows[steps] = np.zeros((steps, *self.buffer.shape))
        for name, part, shape, value in zip(self.names, self.slices, self.shapes, values, strict=True):
            a = np.asarray(value)
            if a.shape != (steps, *shape):
                raise ValueError(f"{self.owner}: {name} must have shape {(steps, *shape)}, got {a.shape}")
            buffer[..., part] = a
        if not math.isfinite(buffer.sum()):
            for name, part in zip(self.names, self.slices, strict=True):
                bad = ~np.isfinite(buffer[..., part])
                if bad.any():
                    tick = int(np.argwhere(bad)[0][0])
                    raise ValueError(
                        f"{self.owner}: {name} must be finite, got {buffer[tick, :, part].tolist()} "
                        f"at tick {tick}"
                    )
        return buffer
