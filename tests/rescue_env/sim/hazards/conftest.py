"""The approaches onto the hazards, each run once per test session and on first use."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from tests.rescue_env.sim.hazards.harness import Approach, approach


class Approaches(dict):
    """``runs[(kind, seed)]``: the approach of that hazard and seed, run when first asked for."""

    def __missing__(self, key: tuple[str, int]) -> Approach:
        run = self[key] = approach(*key)
        return run


@pytest.fixture(scope="session")
def approaches() -> Iterator[Approaches]:
    runs = Approaches()
    yield runs
    for run in runs.values():
        run.sim.close()
