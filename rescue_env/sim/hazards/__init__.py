"""Hazards a scenario places on a rover's route (being split into one module per hazard)."""

from rescue_env.sim.hazards.sand_trap import (
    ROCK_RGBA,
    SAND_REPOSE_DEG,
    SAND_RGBA,
    SINK_M,
    Hazard,
    HighCenteringRidge,
    SandTrap,
    prism_obj,
)

__all__ = [
    "ROCK_RGBA",
    "SAND_REPOSE_DEG",
    "SAND_RGBA",
    "SINK_M",
    "Hazard",
    "HighCenteringRidge",
    "SandTrap",
    "prism_obj",
]
