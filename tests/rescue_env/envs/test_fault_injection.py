"""A failed wheel motor in the physics: the wheel's motor applies no torque, the others drive on."""

from __future__ import annotations

import numpy as np
import pytest

import rescue_env
from rescue_env.mission.faults import WHEELS, FaultConfig


def _motor_torques(env, rover: int) -> np.ndarray:
    body = env.rovers[rover]
    states = env.sim.get_joint_states(body.body_id, list(body.wheel_joints))
    return np.array([abs(s[3]) for s in states])


def _drive(env, steps: int) -> list[np.ndarray]:
    torques = []
    for _ in range(steps):
        env.step({a: np.array([1.0, 0.0, 0.0], np.float32) for a in env.agents})
        torques.append(_motor_torques(env, 0))
    return torques


def test_a_dead_motor_applies_no_torque_after_its_start_and_nothing_changes_before():
    faults = FaultConfig(motor_rover="rover_0", motor_wheel="rl", motor_start_s=1.0, motor_strength=0.0)
    healthy = rescue_env.parallel_env(scenario="flat", fidelity="fast", settle_s=0.1)
    faulty = rescue_env.parallel_env(scenario="flat", fidelity="fast", settle_s=0.1, faults=faults)
    try:
        obs_h, _ = healthy.reset(seed=2)
        obs_f, _ = faulty.reset(seed=2)
        before_h, before_f = _drive(healthy, 9), _drive(faulty, 9)  # t < 1 s: the same physics
        assert all(np.array_equal(a, b) for a, b in zip(before_h, before_f, strict=True))
        after = np.array(_drive(faulty, 20))
        dead = WHEELS.index("rl")
        limit = faulty.config.rover_config.wheel_torque_limit_nm
        # Its motor is gone (PyBullet reports a residue of a few 1e-4 N m): the wheel only rolls.
        assert np.all(after[:, dead] < 0.01 * limit)
        others = after[:, [k for k in range(4) if k != dead]]
        assert np.all(others.max(axis=0) > 10 * after[:, dead].max())
    finally:
        healthy.close()
        faulty.close()


def test_wheel_strengths_are_checked():
    env = rescue_env.parallel_env(scenario="flat", fidelity="fast", settle_s=0.1)
    try:
        env.reset(seed=0)
        with pytest.raises(ValueError, match="wheel strength"):
            env.rovers[0].set_wheel_strengths([1.0, 1.0, 2.0, 1.0])
        with pytest.raises(ValueError, match="4 numbers"):
            env.rovers[0].set_wheel_strengths([1.0, 1.0])
    finally:
        env.close()
