"""The streaming interface every detector in this package implements.

``evaluate`` and the alarm rely only on this: ``update`` takes one sample per
rover and returns an estimate with a per-rover ``score`` (higher means more
likely entrapped) and ``moving`` flags (rover seen moving or slipping, which
releases a latched alarm). ``default_threshold`` is the alarm threshold the
score was designed for; ``score_is_probability`` (optional) says whether the
score is a calibrated probability.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, TypeAlias, runtime_checkable

import numpy as np

#: Which rovers of a batch ``reset`` restarts, as a numpy index over the batch
#: shape: an index, a slice, a list of indices, an index array or a boolean mask
#: (a tuple indexes one batch axis per entry).
RoverSelection: TypeAlias = int | np.integer | slice | Sequence[int] | np.ndarray


class Estimate(Protocol):
    @property
    def score(self) -> np.ndarray: ...

    @property
    def moving(self) -> np.ndarray: ...


@runtime_checkable
class StreamingDetector(Protocol):
    update_interval_s: float
    default_threshold: float

    def update(
        self, v_assumed: object, w_assumed: object, v_measured: object, w_measured: object
    ) -> Estimate: ...

    def reset(self, rovers: RoverSelection | None = None) -> None: ...
