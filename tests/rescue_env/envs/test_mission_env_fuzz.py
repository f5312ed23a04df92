"""Property-based tests of the mission env: any action sequence, reset options or configuration at its
bounds either runs with finite outputs or raises the documented ``ValueError``, and a rejected call
leaves the episode exactly where it was (a twin env that never saw the call stays bit-identical)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import rescue_env
from rescue_env.mission.config import MissionConfig

FAST = dict(scenario="flat", fidelity="fast", settle_s=0.1, max_cycles=200)
AGENTS = ("rover_0", "rover_1")
SETTINGS = settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)

finite_component = st.one_of(
    st.sampled_from([-1.0, 1.0, 0.0, -1e30, 1e30, 1 / 3, -1 / 3, 5e-324]),
    st.floats(-10, 10, allow_nan=False, allow_infinity=False),
)
bad_component = st.sampled_from([math.nan, math.inf, -math.inf])


@pytest.fixture(scope="module")
def twins():
    envs = [rescue_env.parallel_env(**FAST) for _ in range(2)]
    yield envs
    for env in envs:
        env.close()


def _same(a: tuple, b: tuple) -> bool:
    (obs_a, rew_a, term_a, trunc_a, info_a), (obs_b, rew_b, term_b, trunc_b, info_b) = a, b
    return (
        all(obs_a[k].tobytes() == obs_b[k].tobytes() for k in obs_a)
        and obs_a.keys() == obs_b.keys()
        and (rew_a, term_a, trunc_a) == (rew_b, term_b, trunc_b)
        and repr(info_a) == repr(info_b)
    )


@SETTINGS
@given(
    steps=st.lists(st.tuples(finite_component, finite_component, finite_component), min_size=1, max_size=12),
    flip=st.booleans(),
    bad_slot=st.integers(0, 2),
    bad_agent=st.sampled_from(AGENTS),
    bad_value=bad_component,
    data=st.data(),
)
def test_actions_step_finitely_and_a_rejected_step_changes_nothing(
    twins, steps, flip, bad_slot, bad_agent, bad_value, data
):
    bad_at = data.draw(st.integers(0, len(steps) - 1), label="bad_at")
    env, twin = twins
    env.reset(seed=11)
    twin.reset(seed=11)
    for k, action in enumerate(steps):
        sign = -1.0 if flip and k % 2 else 1.0  # sign flips every step
        actions = {a: np.array(action, np.float32) * sign for a in AGENTS}
        if k == bad_at:
            broken = {a: v.copy() for a, v in actions.items()}
            broken[bad_agent][bad_slot] = bad_value
            with pytest.raises(ValueError, match=bad_agent):
                env.step(broken)
        if not env.agents:
            break
        out, twin_out = env.step(actions), twin.step(actions)
        assert _same(out, twin_out), k
        observations, rewards = out[0], out[1]
        assert all(np.all(np.isfinite(o)) for o in observations.values())
        assert all(math.isfinite(r) for r in rewards.values())


option_values = st.one_of(
    st.sampled_from(["flat", "rocky", "high_centered", "jiggling", "lanes", "behind_victim", "rover_1"]),
    st.sampled_from(["", "nowhere", None, 3, -1.5, math.nan, True]),
)
option_keys = st.sampled_from(["scenario", "victim", "start", "vicitm", "seed", "", "options"])


@SETTINGS
@given(options=st.dictionaries(option_keys, option_values, max_size=3))
def test_reset_options_reset_or_raise_and_a_rejected_reset_changes_nothing(twins, options):
    env, twin = twins
    env.reset(seed=5)
    twin.reset(seed=5)
    act = {a: np.array([0.5, 0.1, 0.0], np.float32) for a in AGENTS}
    env.step(act), twin.step(act)
    try:
        observations, _ = env.reset(seed=9, options=options)
    except ValueError:
        assert _same(env.step(act), twin.step(act))  # the rejected reset left the episode running
        return
    assert all(np.all(np.isfinite(o)) for o in observations.values())
    for _ in range(3):
        if not env.agents:
            break
        observations, rewards, _, _, _ = env.step({a: act[a] for a in env.agents})
        assert all(np.all(np.isfinite(o)) for o in observations.values())


#: Each field at and around its documented bounds, valid and not.
BOUNDS = {
    "num_rovers": [1, 2, 3, 0, -2, 2.5, "2"],
    "control_rate_hz": [10.0, 5.0, 0.0, -10.0, math.nan, math.inf, "fast"],
    "max_cycles": [1, 2, 0, -1, 1.5],
    "alarm_threshold": [0.5, 1e-9, 1 - 1e-9, 0.0, 1.0, math.nan],
    "alarm_hold_s": [0.0, 0.05, -0.1, math.inf],
    "alarm_release_hold_s": [0.0, 2.0, -1.0, math.nan],
    "height_patch_size": [1, 3, 7, 2, 0, -3],
    "height_patch_spacing_m": [1e-3, 0.3, 2.0, 0.0, -0.3, math.inf],
    "docking_sensor_range_m": [1e-3, 3.0, 50.0, 0.0, math.nan],
    "settle_s": [0.0, 0.1, -0.5, math.nan],
    "terrain_seed": [None, 0, 12345, -1, 1.5],
}


@settings(max_examples=40, deadline=None)
@given(field=st.sampled_from(sorted(BOUNDS)), data=st.data())
def test_configuration_at_its_bounds_runs_finitely_or_raises_value_error(field, data):
    value = data.draw(st.sampled_from(BOUNDS[field]))
    try:
        MissionConfig(**{**FAST, field: value})
    except ValueError as error:
        assert field in str(error)
        return
    env = rescue_env.parallel_env(**{**FAST, field: value})
    try:
        observations, _ = env.reset(seed=1)
        for _ in range(3):
            if not env.agents:
                break
            observations, rewards, _, _, _ = env.step(
                {a: np.array([0.7, -0.2, 0.0], np.float32) for a in env.agents}
            )
            assert all(math.isfinite(r) for r in rewards.values())
        assert all(np.all(np.isfinite(o)) for o in observations.values())
    finally:
        env.close()
