"""The env's action checks: every live agent's three finite numbers, clipped, whatever their array type."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rescue_env.envs.actions import check_action, validate_actions


def _general(agent, value):
    """check_action's general path: any array-like through a float64 array."""
    x0, x1, x2 = np.asarray(value, dtype=np.float64).tolist()
    return min(1.0, max(-1.0, x0)), min(1.0, max(-1.0, x1)), min(1.0, max(-1.0, x2))


@pytest.mark.parametrize("dtype", [np.float32, np.float64, np.float16, np.int64])
def test_every_array_type_gives_the_float64_values_clipped(dtype):
    rng = np.random.default_rng(0)
    for _ in range(200):
        value = (rng.uniform(-1.5, 1.5, 3) * rng.integers(0, 2, 3)).astype(dtype)
        got = check_action("rover_0", value)
        assert [x.hex() for x in got] == [x.hex() for x in _general("rover_0", value)]
        assert all(type(x) is float for x in got)
    assert check_action("rover_0", np.array([-0.0, 2.0, -3.0], np.float32)) == (-0.0, 1.0, -1.0)
    assert math.copysign(1.0, check_action("rover_0", np.array([-0.0, 0, 0], np.float32))[0]) == -1.0


def test_bad_actions_name_the_agent():
    with pytest.raises(ValueError, match="rover_1.*finite"):
        check_action("rover_1", np.array([0.0, np.inf, 0.0], np.float32))
    with pytest.raises(ValueError, match="rover_1.*shape"):
        check_action("rover_1", np.zeros(4, np.float32))
    with pytest.raises(ValueError, match="rover_1.*3 numbers"):
        check_action("rover_1", ["a", 0, 0])
    with pytest.raises(ValueError, match="missing action for live agent 'rover_1'"):
        validate_actions({"rover_0": np.zeros(3)}, ["rover_0", "rover_1"], ["rover_0", "rover_1"])
    assert validate_actions({"rover_0": [1, 0, 0]}, ["rover_0"], ["rover_0"]) == [(1.0, 0.0, 0.0)]
