"""Shared helpers for the physics tests: small worlds built fresh per test."""

from __future__ import annotations

from collections.abc import Callable, Iterator

import numpy as np
import pytest

from rescue_env.sim.bullet import Sim
from rescue_env.sim.rover import Rover
from rescue_env.sim.rover_config import RoverConfig
from rescue_env.sim.terrain import TerrainConfig, build_terrain


@pytest.fixture
def sim() -> Iterator[Sim]:
    with Sim() as s:
        yield s


@pytest.fixture
def flat_rover(sim: Sim) -> Rover:
    """One default rover at rest on a flat plane."""
    build_terrain(sim, TerrainConfig(kind="flat"))
    rover = Rover(sim, "rover_0", RoverConfig())
    sim.step(40)
    return rover


def _drive(sim: Sim, rover: Rover, throttle: float, steer: float, seconds: float) -> None:
    rover.command(throttle, steer)
    sim.step(round(seconds * sim.physics.rate_hz))


@pytest.fixture
def drive() -> Callable[[Sim, Rover, float, float, float], None]:
    """``drive(sim, rover, throttle, steer, seconds)``: hold a command for simulated seconds."""
    return _drive


def _rear_axle_velocity(rover: Rover) -> tuple[np.ndarray, float]:
    v, w = rover.read_twist_body()
    x_rear = -rover.config.wheelbase_m / 2
    return np.array([v[0], v[1] + w[2] * x_rear]), float(w[2])


@pytest.fixture
def rear_axle_velocity() -> Callable[[Rover], tuple[np.ndarray, float]]:
    """``rear_axle_velocity(rover)``: planar body-frame velocity of the rear-axle centre, and yaw rate."""
    return _rear_axle_velocity
