"""Raw physics cost per step: flat and rocky ground, default and fast fidelity, and the candidates between.

Scene: the mission's two rovers on the ground ``rescue_env.parallel_env`` builds
for the ``rocky`` scenario (same layout, same terrain config; only the
candidate's heightfield cell size differs), or on the flat plane. Both rovers
drive circles at the nominal speed, alternating left and right every few
blocks so they stay on the ground and cross rocks. Only ``stepSimulation`` is
timed: this is the physics floor every loop over the scene pays.

Every candidate world is built once; then the candidates take turns, one
block of ``--seconds`` simulated time each, for ``--repeats`` rounds, so that
machine load hits them alike. Printed per candidate: median and minimum cost
per physics step over the rounds, and the real-time factor of the minimum
(simulated seconds per wall-clock second, physics alone).

Targets (issues 3 and 4): rocky default floor <= ~350 us per 200 Hz step
(10x real time with the env's overhead), fast preset floor <= ~250 us per
step at its 50 Hz (40x real time with the env's ~1.2 ms overhead per 0.1 s
control step). ``rocky fast, Approach-v0 rate`` is the physics of RoverRescue/Approach-v0 (100 Hz).

    .venv/bin/python benchmarks/bench_physics.py [--repeats 15] [--seconds 0.5] [--all]
"""

from __future__ import annotations

import argparse
import contextlib
import math
import re
import statistics
import time
from collections.abc import Iterator
from dataclasses import dataclass, replace

import numpy as np

from rescue_env.envs.approach import APPROACH_PHYSICS_RATE_HZ
from rescue_env.envs.scene import mission_terrain_config
from rescue_env.mission.config import MissionConfig, fidelity_preset
from rescue_env.mission.layout import make_layout
from rescue_env.sim import rover as rover_module
from rescue_env.sim.bullet import Sim
from rescue_env.sim.physics_config import PhysicsConfig
from rescue_env.sim.rover import Rover
from rescue_env.sim.rover_config import RoverConfig
from rescue_env.sim.terrain import TerrainConfig, build_terrain

TERRAIN_SEED = 3
STEER = 0.35  # circles of about 3 m radius: the rovers stay on their lanes' ground


@dataclass(frozen=True)
class Candidate:
    name: str
    physics: PhysicsConfig
    rover: RoverConfig
    cell_m: float | None  # None: the TerrainConfig default
    ground: str = "rocky"
    pybullet_cylinder: bool = False  # the wheels the presets used before: PyBullet's 32-facet hull


def candidates(show_all: bool) -> list[Candidate]:
    default_physics, default_rover, _ = fidelity_preset("default")
    fast_physics, fast_rover, _ = fidelity_preset("fast")
    cell = TerrainConfig().cell_m
    # What the presets were before this benchmark: 50 iterations with cone friction, PyBullet's
    # 32-facet cylinder hull, 0.1 m cells; fast: 10 iterations, spheres, 100 Hz, cone friction.
    old_physics = PhysicsConfig(solver_iterations=50, cone_friction=True)
    old_fast = PhysicsConfig(solver_iterations=10, cone_friction=True, rate_hz=100.0)
    out = [
        Candidate("flat  default (now)", default_physics, default_rover, None, "flat"),
        Candidate("flat  fast (now)", fast_physics, fast_rover, None, "flat"),
        Candidate("rocky default (before)", old_physics, default_rover, 0.1, pybullet_cylinder=True),
        Candidate("rocky default (now)", default_physics, default_rover, None),
        Candidate("rocky fast (before)", old_fast, fast_rover, 0.1),
        Candidate("rocky fast (now)", fast_physics, fast_rover, None),
        Candidate(
            "rocky fast, Approach-v0 rate",
            replace(fast_physics, rate_hz=APPROACH_PHYSICS_RATE_HZ),
            fast_rover,
            None,
        ),
    ]
    if show_all:
        it = default_physics.solver_iterations
        out += [
            Candidate("rocky now, 0.1 m cells", default_physics, default_rover, 0.1),
            Candidate(
                "rocky now, 50 iterations",
                replace(default_physics, solver_iterations=50),
                default_rover,
                None,
            ),
            Candidate(
                "rocky now, cone friction", replace(default_physics, cone_friction=True), default_rover, None
            ),
            Candidate("rocky now, 16 lugs", default_physics, replace(default_rover, wheel_facets=16), None),
            Candidate("rocky now, 32 lugs", default_physics, replace(default_rover, wheel_facets=32), None),
            Candidate("rocky now, 24 lugs", default_physics, replace(default_rover, wheel_facets=24), None),
            Candidate("rocky now, sphere wheels", default_physics, fast_rover, None),
            Candidate(
                f"rocky now, {it} it at 100 Hz", replace(default_physics, rate_hz=100.0), default_rover, None
            ),
            Candidate("rocky fast, 0.1 m cells", fast_physics, fast_rover, 0.1),
        ]
    del cell
    return out


@contextlib.contextmanager
def pybullet_cylinder_wheels() -> Iterator[None]:
    """While active, rovers get the URDF the presets used before: ``<cylinder>`` wheels, which
    PyBullet turns into a 32-facet hull (no implicit-cylinder flag). Benchmark-only: it swaps the
    module's URDF generator for the old text."""
    original = rover_module.rover_urdf

    def old_urdf(config: RoverConfig) -> str:
        cylinder = f'<cylinder radius="{config.wheel_radius_m!r}" length="{config.wheel_width_m!r}"/>'
        rpy = " ".join(repr(float(v)) for v in (math.pi / 2, 0, 0))
        return re.sub(
            r'<origin rpy="[^"]*"/><geometry><mesh [^>]*/></geometry>',
            f'<origin rpy="{rpy}"/><geometry>{cylinder}</geometry>',
            original(config),
        )

    rover_module.rover_urdf = old_urdf
    try:
        yield
    finally:
        rover_module.rover_urdf = original


class World:
    """One candidate's scene: its own Sim, ground and two driving rovers."""

    def __init__(self, cand: Candidate) -> None:
        self.cand = cand
        mission = MissionConfig(scenario="rocky")
        layout = make_layout("rocky", 2, None, np.random.default_rng(0), mission.layout)
        ground = mission_terrain_config(mission, layout, cand.ground, None)
        if cand.ground == "rocky" and cand.cell_m is not None:
            ground = replace(ground, cell_m=cand.cell_m)
        self.sim = Sim(cand.physics)
        terrain = build_terrain(self.sim, ground, seed=TERRAIN_SEED)
        self.rovers = []
        wheels = pybullet_cylinder_wheels() if cand.pybullet_cylinder else contextlib.nullcontext()
        with wheels:
            for i, agent in enumerate(layout.agents):
                x, y = (float(v) for v in layout.start_xy_m[i])
                z = terrain.max_height_near(x, y, 0.5)
                self.rovers.append(Rover(self.sim, agent, cand.rover, (x, y, z), 0.0))
        self.drive(0)
        self.sim.step(round(cand.physics.rate_hz))  # settle and get going
        self.step = self.sim.step_simulation  # the raw step, bound once
        self.per_step_s: list[float] = []

    def drive(self, block: int) -> None:
        steer = STEER if (block // 4) % 2 == 0 else -STEER
        for rover in self.rovers:
            rover.command(rover.config.nominal_throttle, steer)

    def block(self, block: int, seconds: float) -> None:
        self.drive(block)
        n = max(1, round(seconds * self.cand.physics.rate_hz))
        step = self.step
        t0 = time.perf_counter()
        for _ in range(n):
            step()
        self.per_step_s.append((time.perf_counter() - t0) / n)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15, help="interleaved rounds")
    parser.add_argument("--seconds", type=float, default=0.5, help="simulated seconds per block")
    parser.add_argument("--all", action="store_true", help="also the one-change-at-a-time variants")
    args = parser.parse_args()
    worlds = [World(c) for c in candidates(args.all)]
    for k in range(args.repeats):
        for w in worlds:
            w.block(k, args.seconds)
    header = ("candidate", "Hz", "iters", "wheel", "cell", "median us", "min us", "RTF(min)")
    print("{:<30} {:>4} {:>5} {:>9} {:>5} {:>10} {:>8} {:>9}".format(*header))
    for w in worlds:
        c = w.cand
        wheel = "sphere" if c.rover.wheel_shape == "sphere" else f"{c.rover.wheel_facets}-lug"
        if c.pybullet_cylinder:
            wheel = "pb-cyl32"
        cell = "-" if c.ground == "flat" else f"{c.cell_m or TerrainConfig().cell_m:.1f}"
        med = statistics.median(w.per_step_s) * 1e6
        low = min(w.per_step_s) * 1e6
        rtf = 1.0 / (c.physics.rate_hz * min(w.per_step_s))
        print(
            f"{c.name:<30} {c.physics.rate_hz:4.0f} {c.physics.solver_iterations:5d} {wheel:>9} {cell:>5} "
            f"{med:10.1f} {low:8.1f} {rtf:9.1f}"
        )
        w.sim.close()


if __name__ == "__main__":
    main()
