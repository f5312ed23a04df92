"""Tests of rescue_env.sim.sensors, one module per module of the package."""
