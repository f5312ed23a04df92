"""The engine settings: field checks, the fast preset, clocks that must divide the physics rate."""

from __future__ import annotations

import math

import pytest

from rescue_env.sim.physics_config import EARTH_GRAVITY_MPS2, PhysicsConfig


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"rate_hz": 0.0}, "rate_hz"),
        ({"rate_hz": math.nan}, "rate_hz"),
        ({"rate_hz": math.inf}, "rate_hz"),
        ({"solver_iterations": 0}, "solver_iterations"),
        ({"solver_iterations": 2.5}, "solver_iterations"),
        ({"gravity_mps2": -1.0}, "gravity_mps2"),
        ({"gravity_mps2": math.nan}, "gravity_mps2"),
        ({"max_snapshots": 0}, "max_snapshots"),
    ],
)
def test_physics_config_rejects_bad_values(kwargs, field):
    with pytest.raises(ValueError, match=field):
        PhysicsConfig(**kwargs)


def test_fast_preset_uses_fewer_iterations_and_keeps_overrides():
    fast = PhysicsConfig.fast(rate_hz=100.0)
    assert fast.solver_iterations < PhysicsConfig().solver_iterations
    assert fast.rate_hz == 100.0


def test_substeps_must_divide_evenly():
    physics = PhysicsConfig(rate_hz=200.0)
    assert physics.substeps_per(100.0) == 2
    assert physics.substeps_per(10.0) == 20
    with pytest.raises(ValueError, match="sensor_rate_hz=30"):
        physics.substeps_per(30.0, "sensor_rate_hz")
    with pytest.raises(ValueError, match="control"):
        physics.substeps_per(0.0, "control")


def test_physics_config_flags_must_be_bools():
    with pytest.raises(ValueError, match="cone_friction"):
        PhysicsConfig(cone_friction=1)


def test_timestep_is_the_inverse_rate_and_defaults_are_deterministic():
    physics = PhysicsConfig()
    assert physics.timestep_s == 1.0 / physics.rate_hz
    assert physics.gravity_mps2 == EARTH_GRAVITY_MPS2
    assert physics.deterministic_overlapping_pairs and not physics.cone_friction
