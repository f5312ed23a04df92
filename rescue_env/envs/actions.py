"""Checking the actions an env is stepped with: every live agent's, finite, of the right shape."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np


def check_action(agent: str, value: Any) -> tuple[float, float, float]:
    """One agent's ``(throttle, steer, tow)``, each clipped to [-1, 1].

    Raises ``ValueError`` naming the agent for anything but three finite numbers.
    """
    if type(value) is np.ndarray and value.shape == (3,) and value.dtype.char in "fd":
        values = value.tolist()  # float32 or float64 to Python floats: the values float64 holds
    else:
        try:
            a = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"action for {agent!r} must be 3 numbers, got {value!r}") from None
        if a.shape != (3,):
            raise ValueError(f"action for {agent!r} must have shape (3,), got shape {a.shape}")
        values = a.tolist()
    # On Python floats: for finite values min/max clip exactly as np.clip does.
    x0, x1, x2 = values
    if not (math.isfinite(x0) and math.isfinite(x1) and math.isfinite(x2)):
        raise ValueError(f"action for {agent!r} must be finite, got {values}")
    return min(1.0, max(-1.0, x0)), min(1.0, max(-1.0, x1)), min(1.0, max(-1.0, x2))


def validate_actions(
    actions: Mapping[str, Any], possible_agents: Sequence[str], live_agents: Sequence[str]
) -> list[tuple[float, float, float]]:
    """Every agent's checked action, in ``possible_agents`` order.

    Unknown agents, finished agents and missing live agents raise ``ValueError`` naming them.
    """
    for agent in actions:
        if agent not in possible_agents:
            raise ValueError(f"unknown agent {agent!r} in actions; agents are {list(possible_agents)}")
        if agent not in live_agents:
            raise ValueError(f"agent {agent!r} is not live (finished agents take no action)")
    commands = []
    for agent in possible_agents:
        if agent not in actions:
            raise ValueError(f"missing action for live agent {agent!r}")
        commands.append(check_action(agent, actions[agent]))
    return commands
