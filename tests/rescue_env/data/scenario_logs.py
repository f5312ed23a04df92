"""Scenario recordings shared by the recording and fitting tests (each recorded once per process).

Durations are the shortest that show what the tests check: the ridge is
reached after about 6 s and the rover sits on it from about 8 s; the sand
trap's back wall is reached after about 11 s and the rover shuffles there.
"""

from __future__ import annotations

import functools

from rescue_env.data.logs import RoverLog
from rescue_env.data.recording import record

DURATION_S = {"flat": 20.0, "rocky": 20.0, "high_centered": 12.0, "jiggling": 20.0}
#: Seeds the tests record; the fitting test trains on the first ones and holds the rest out.
SEEDS = {"flat": (0, 3), "rocky": (0, 3), "high_centered": (0, 1, 2, 3, 4), "jiggling": (0, 1, 2, 3)}


@functools.cache
def recorded(scenario: str, seed: int) -> RoverLog:
    """The default-physics log of ``scenario`` and ``seed`` at the test duration (read-only arrays)."""
    return record(scenario, seed, DURATION_S[scenario])
