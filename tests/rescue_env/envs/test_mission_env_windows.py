"""The env's per-control-step windows give what tick-by-tick sensors, detector and alarm would give."""

from __future__ import annotations

import numpy as np
import pytest

import rescue_env


def _run(env, tick_by_tick: bool, steps: int):
    env.use_tick_by_tick(tick_by_tick)
    env.reset(seed=5)
    out = []
    for _ in range(steps):
        # The victim drives onto the ridge at full speed; the other rover waits.
        actions = {"rover_0": np.zeros(3, np.float32), "rover_1": np.array([1.0, 0.0, 0.0], np.float32)}
        obs, rewards, _, _, infos = env.step(actions)
        out.append((obs, rewards, infos))
    return out


@pytest.mark.parametrize("fidelity", ["fast", "default"])
def test_windowed_step_equals_tick_by_tick_through_the_sos(fidelity):
    config = dict(scenario="high_centered", victim="rover_1", terrain="flat", fidelity=fidelity)
    steps = 150 if fidelity == "fast" else 205
    windowed = _run(rescue_env.parallel_env(**config), False, steps)
    reference = _run(rescue_env.parallel_env(**config), True, steps)
    sos = [k for k, (_, _, infos) in enumerate(windowed) if "sos_sent" in infos["rover_1"]["events"]]
    assert len(sos) == 1, "the victim's alarm must rise once within the run"
    for (obs_w, rew_w, info_w), (obs_r, rew_r, info_r) in zip(windowed, reference, strict=True):
        for agent, info in info_w.items():
            p_w, p_r = info.pop("p_entrapped"), info_r[agent].pop("p_entrapped")
            assert p_w == pytest.approx(p_r, rel=1e-9, abs=1e-12)
            assert info == info_r[agent]  # phases, events (the SOS at the same step), alarm
        assert rew_w == rew_r
        for agent in obs_w:
            np.testing.assert_allclose(obs_w[agent], obs_r[agent], rtol=1e-6, atol=1e-7)
