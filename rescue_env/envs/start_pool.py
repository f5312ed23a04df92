"""Pooled episode starts: a start simulated once, saved, and restored by later resets.

A start is the moment an SOS reaches the rescuer, after the whole run-up
(the victim driven onto the hazard by physics, its detector firing, the SOS
crossing the radio). :class:`StartPool` keeps, per site (one built world),
the starts simulated there as :class:`~rescue_env.envs.snapshots.EnvSnapshot`
plus whatever the task keeps beside them, keyed by the seed they were drawn
from, and forgets the oldest once a site holds ``capacity`` of them.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Hashable
from dataclasses import dataclass, field
from typing import Any

from rescue_env.envs.snapshots import EnvSnapshot


@dataclass
class PooledStart:
    """One saved start: the mission env's snapshot and the task's own state at that moment."""

    snapshot: EnvSnapshot
    extra: dict[str, Any] = field(default_factory=dict)


class StartPool:
    """Saved starts per site, at most ``capacity`` each, the oldest forgotten first.

    Args:
        capacity: starts kept per site.
        drop: called with a start as it is forgotten (to free its physics snapshot).
    """

    def __init__(self, capacity: int, drop: Callable[[Hashable, PooledStart], None]) -> None:
        if capacity < 1:
            raise ValueError(f"capacity must be >= 1, got {capacity!r}")
        self.capacity = capacity
        self._drop = drop
        self._sites: dict[Hashable, OrderedDict[int, PooledStart]] = {}

    def __len__(self) -> int:
        return sum(len(starts) for starts in self._sites.values())

    def size(self, site: Hashable) -> int:
        return len(self._sites.get(site, ()))

    def seeds(self, site: Hashable) -> list[int]:
        """The start seeds kept for ``site``, oldest first."""
        return list(self._sites.get(site, ()))

    def get(self, site: Hashable, seed: int) -> PooledStart | None:
        return self._sites.get(site, {}).get(seed)

    def put(self, site: Hashable, seed: int, start: PooledStart) -> None:
        """Keep ``start``; a start already kept under ``seed`` is replaced, the oldest dropped when full."""
        starts = self._sites.setdefault(site, OrderedDict())
        if seed in starts:
            self._drop(site, starts.pop(seed))
        while len(starts) >= self.capacity:
            _, oldest = starts.popitem(last=False)
            self._drop(site, oldest)
        starts[seed] = start

    def clear(self) -> None:
        for site, starts in self._sites.items():
            for start in starts.values():
                self._drop(site, start)
        self._sites = {}
