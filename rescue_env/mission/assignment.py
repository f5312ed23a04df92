"""Which free rover answers which waiting victim: nearest pairs first.

With one victim waiting this is the nearest free rover to it. With several
waiting at once, answering each SOS with the rover nearest to its sender, in
the order the messages arrive, can send two rescuers across each other's ways
(the far victim's SOS first takes the rover nearest to both). Pairing nearest
first instead gives each rover the victim it is nearest to among those left.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np


def nearest_pairs(
    rovers_xy: Mapping[int, np.ndarray], victims_xy: Mapping[int, np.ndarray]
) -> dict[int, int]:
    """Victim -> rover: the (rover, victim) pairs in order of distance (m), ties by rover then
    victim index, each taken while both are still unpaired. A victim left over gets no rover."""
    pairs = sorted(
        (float(np.hypot(*(rovers_xy[i] - victims_xy[v]))), i, v)
        for i in rovers_xy
        for v in victims_xy
        if i != v
    )
    out: dict[int, int] = {}
    taken: set[int] = set()
    for _, i, v in pairs:
        if i not in taken and v not in out:
            out[v] = i
            taken.add(i)
    return out
