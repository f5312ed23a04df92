"""How the physics engine integrates: rate, solver, friction model, gravity; no PyBullet import."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from detector.validation import (
    boolean,
    checked,
    non_negative_float,
    positive_float,
    positive_int,
    validate_fields,
)

EARTH_GRAVITY_MPS2 = 9.81


@dataclass(frozen=True)
class PhysicsConfig:
    """How the physics engine integrates.

    The defaults are the cheapest settings that keep the behaviour the tests
    demand (commanded speed and turning radius within 10%, both hazards
    entrapping and holding, rocky ground drivable, the tow freeing the
    victim); ``benchmarks/bench_physics.py`` times them beside costlier ones.
    On rocky ground a step is mostly wheel-versus-triangle contact queries and
    then the constraint solver, which these settings, coarse heightfield cells
    (``TerrainConfig.cell_m``) and lugged staggered wheels
    (``RoverConfig.wheel_facets``) keep small.

    Attributes:
        rate_hz: physics steps per simulated second. The sensor (100 Hz, the
            paper's 10 ms samples) and control (10 Hz) rates must divide it.
            200 Hz: 100 Hz halves the steps but its 100 Hz sensors would get
            one physics step each, and contacts at 10 ms are visibly softer.
        solver_iterations: constraint-solver iterations per step; contacts and
            motors get stiffer and costlier with more. 20: the speed, turning
            and hazard tests pass as they do with more.
        cone_friction: Bullet's implicit friction cone (True) or its friction
            pyramid (False, the default): two friction directions each limited
            to ``mu * N``, so that along a diagonal of the pair up to
            ``sqrt(2) mu N`` holds. Wheel slip is mostly along one of them
            (the rolling direction), where the two agree; the cone costs more
            per rocky step.
        gravity_mps2: magnitude of gravity along -z. Earth by default, since the
            AutoKrawler data were taken on Earth.
        deterministic_overlapping_pairs: sort broadphase pairs so that the same
            inputs give bit-identical trajectories, whatever order the pairs
            were found in.
        max_snapshots: how many saved states ``Sim`` keeps before it removes the
            oldest, so that repeated snapshots do not grow memory.
    """

    rate_hz: float = checked(200.0, positive_float)
    solver_iterations: int = checked(20, positive_int)
    cone_friction: bool = checked(False, boolean)
    gravity_mps2: float = checked(EARTH_GRAVITY_MPS2, non_negative_float)
    deterministic_overlapping_pairs: bool = checked(True, boolean)
    max_snapshots: int = checked(8, positive_int)

    def __post_init__(self) -> None:
        validate_fields(self)

    @classmethod
    def fast(cls, **overrides: object) -> PhysicsConfig:
        """A cheaper preset: 10 solver iterations instead of 20 (the rate stays 200 Hz unless given).

        With sphere wheels (``RoverConfig(wheel_shape="sphere")``), whose
        contacts with the ground's triangles are the cheapest kind, a rocky step
        costs clearly less than a default one (benchmarks/bench_physics.py), at
        the price of softer contacts and motors and of wheels that spin without
        kicking (a rover stuck in sand barely jiggles). The ``fast`` fidelity runs it at
        50 Hz (``mission_config.FAST_PHYSICS_RATE_HZ``).
        """
        return replace(cls(solver_iterations=10), **overrides)

    @property
    def timestep_s(self) -> float:
        """Length of one physics step."""
        return 1.0 / self.rate_hz

    def substeps_per(self, rate_hz: float, what: str = "rate_hz") -> int:
        """Physics steps per period of a slower clock; raises unless it divides evenly."""
        if not math.isfinite(rate_hz) or rate_hz <= 0:
            raise ValueError(f"{what} must be positive and finite, got {rate_hz!r}")
        ratio = self.rate_hz / rate_hz
        n = round(ratio)
        if n < 1 or abs(ratio - n) > 1e-9 * ratio:
            raise ValueError(
                f"{what}={rate_hz!r} Hz must divide the physics rate {self.rate_hz!r} Hz evenly "
                f"(ratio {ratio!r})"
            )
        return n
