"""Episode seeds: the same seed gives the same episode, and unseeded resets continue its stream."""

from __future__ import annotations

import numpy as np


class EpisodeSeeds:
    """The seed streams of an env's episodes.

    ``episode(seed, k)`` returns ``k`` independent seed sequences for one
    episode (one per random component: terrain, layout, each sensor, ...).
    A seed restarts the streams; ``None`` continues from the last seed (or
    draws fresh entropy before the first), so a run stays reproducible.
    """

    def __init__(self) -> None:
        self._root: np.random.SeedSequence | None = None

    def episode(self, seed: int | None, k: int) -> list[np.random.SeedSequence]:
        if seed is not None:
            if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
                raise ValueError(f"seed must be a non-negative int or None, got {seed!r}")
            self._root = episode = np.random.SeedSequence(int(seed))
        elif self._root is None:
            self._root = episode = np.random.SeedSequence()
        else:
            episode = self._root.spawn(1)[0]
        return episode.spawn(k)
