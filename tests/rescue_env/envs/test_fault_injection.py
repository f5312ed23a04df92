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


# -- velocity-reference outages and noise bursts ----------------------------------------------------------

STILL_THEN_DRIVE = 20  # control steps at rest before rover_0 drives
OUTAGE = (1.0, 5.0)  # s: rover_0's tracker is out from before it starts until it has driven 3 s


def _run(faults: FaultConfig, steps: int, seed: int = 3, actions=None) -> list[dict]:
    """A flat-ground episode, fast preset: rover_0 still for 2 s then full ahead, rover_1 full ahead."""
    env = rescue_env.parallel_env(scenario="flat", fidelity="fast", settle_s=0.1, faults=faults)
    try:
        env.reset(seed=seed)
        rows = []
        for k in range(steps):
            if actions is None:
                throttle = {"rover_0": 0.0 if k < STILL_THEN_DRIVE else 1.0, "rover_1": 1.0}
                action = {a: np.array([throttle[a], 0.0, 0.0], np.float32) for a in env.agents}
            else:
                action = actions(k, env)
            obs, rewards, _, _, infos = env.step(action)
            rows.append(
                {
                    "t_s": env.sim_time_s,
                    "obs": obs,
                    "rewards": rewards,
                    "alarm": [infos[a]["alarm"] for a in env.possible_agents],
                    "p": env.p_entrapped,
                    "ref_v": np.array(env._ref.v_body_mps),
                    "ref_valid": np.array(env._ref.valid),
                    "odometry_v": np.array(env._enc.v_body_mps),
                    "roles": [infos[a]["role"] for a in env.possible_agents],
                }
            )
        return rows
    finally:
        env.close()


def test_an_outage_while_a_rover_starts_driving_raises_no_sos_and_its_detector_holds():
    outage = FaultConfig(reference_outage_rover="rover_0", reference_outage_s=(OUTAGE,))
    rows = _run(outage, 70)
    inside = [r for r in rows if OUTAGE[0] + 0.1 <= r["t_s"] < OUTAGE[1]]  # steps wholly inside
    assert inside and not any(r["ref_valid"][0] for r in inside)
    assert all(r["ref_valid"].all() for r in rows if not OUTAGE[0] <= r["t_s"] < OUTAGE[1] + 0.1)
    assert not any(any(r["alarm"]) for r in rows) and all(r["roles"] == ["explorer"] * 2 for r in rows)
    held = [r["p"][0] for r in inside]
    assert all(p == held[0] for p in held)  # the estimate holds through the outage
    # The rover drives meanwhile (its odometry says so), while the reference holds its last value at rest.
    assert rows[45]["odometry_v"][0, 0] > 0.2 and abs(rows[45]["ref_v"][0, 0]) < 0.05


def test_without_skipping_missing_samples_the_same_outage_would_raise_a_false_sos(monkeypatch):
    # What the detector's hold prevents: the held reference says "still" while the wheels turn.
    from rescue_env.envs.onboard import Onboard

    update = Onboard.update

    def unmasked(self, enc, ref):
        return update(self, enc, ref._replace(valid=np.ones_like(ref.valid)))

    monkeypatch.setattr(Onboard, "update", unmasked)
    rows = _run(FaultConfig(reference_outage_rover="rover_0", reference_outage_s=(OUTAGE,)), 50)
    assert any(r["alarm"][0] for r in rows)


def test_a_noise_burst_changes_the_readings_inside_its_window_only():
    burst = FaultConfig(
        reference_noise_burst_rover="rover_1",
        reference_noise_burst_s=((1.05, 1.95),),
        reference_noise_burst_std_mps=0.2,
    )
    plain, noisy = _run(FaultConfig(), 40), _run(burst, 40)
    differences = []
    for a, b in zip(plain, noisy, strict=True):
        np.testing.assert_array_equal(a["ref_v"][0], b["ref_v"][0])  # the other rover's never changes
        if 1.05 < a["t_s"] < 1.95:
            assert not np.array_equal(a["ref_v"][1], b["ref_v"][1])
            differences.append(b["ref_v"][1] - a["ref_v"][1])
        else:
            np.testing.assert_array_equal(a["ref_v"][1], b["ref_v"][1])
    assert len(differences) == 9 and 0.1 < np.std(differences) < 0.3


def test_the_same_seed_gives_the_same_episode_with_every_fault_and_nothing_changes_before_them():
    faults = FaultConfig(
        motor_rover="rover_0",
        motor_start_s=2.0,
        motor_strength=0.3,
        reference_outage_rover="rover_1",
        reference_outage_s=((2.0, 3.0),),
        reference_noise_burst_rover="rover_0",
        reference_noise_burst_s=((2.5, 3.5),),
        reference_noise_burst_std_mps=0.1,
        tow_slip_start_s=2.0,
        tow_slip_force_limit_n=5.0,
    )

    def actions(k, env):
        rng = np.random.default_rng(k)  # the same actions in every run
        return {a: rng.uniform(-1, 1, 3).astype(np.float32) for a in env.agents}

    first, second = _run(faults, 45, actions=actions), _run(faults, 45, actions=actions)
    clear = _run(FaultConfig(), 45, actions=actions)
    for a, b, c in zip(first, second, clear, strict=True):
        for agent in a["obs"]:
            np.testing.assert_array_equal(a["obs"][agent], b["obs"][agent])
            if a["t_s"] < 2.0:  # the control step ending at 2.0 s is the last before any fault
                np.testing.assert_array_equal(a["obs"][agent], c["obs"][agent])
        assert a["rewards"] == b["rewards"] and a["alarm"] == b["alarm"]
    assert any(
        not np.array_equal(a["obs"]["rover_0"], c["obs"]["rover_0"])
        for a, c in zip(first, clear, strict=True)
    )


# -- a tow line that slips --------------------------------------------------------------------------------


def test_a_slipping_claw_lets_go_through_the_line_force_and_the_victim_is_not_moved_by_it():
    from rescue_env.envs.fault_injection import apply_tow_faults
    from rescue_env.sim.bullet import Sim
    from rescue_env.sim.rover import Rover
    from rescue_env.sim.rover_config import RoverConfig
    from rescue_env.sim.terrain import TerrainConfig, build_terrain
    from rescue_env.sim.tow_line import TowCommand, TowConfig, TowLine
    from rescue_env.sim.tow_rig import TowRig

    sim = Sim()
    try:
        build_terrain(sim, TerrainConfig(kind="flat"))
        cfg = RoverConfig()
        gap = cfg.tow_point_front_m[0] - cfg.tow_point_rear_m[0] + 0.15
        victim = Rover(sim, "victim", cfg, (0.0, 0.0), 0.0)
        rescuer = Rover(sim, "rescuer", cfg, (gap, 0.0), 0.0)
        sim.step(100)
        line = TowLine(TowConfig())
        rig = TowRig(line, rescuer, victim, "front")
        faults = FaultConfig(tow_slip_start_s=1.0, tow_slip_force_limit_n=8.0)
        apply_tow_faults(faults, [line], 0.0)
        assert line.grip_limit_n is None  # before its start the claw holds anything
        for _ in range(10):
            rig.command(TowCommand.LATCH_OR_RETRACT, 0.1)
        assert line.latched and line.drain_events() == ["latched"]
        apply_tow_faults(faults, [line], 1.0)
        assert line.grip_limit_n == 8.0
        rescuer.command(1.0, 0.0)  # the victim's wheels hold it: the pull grows until the claw slips
        forces, victim_x, events = [], [], []
        for _ in range(400):
            forces.append(rig.apply(sim.timestep_s))
            sim.step(1)
            victim_x.append(victim.read_base()[0][0])
            events += line.drain_events()
            if "claw_slipped" in events:
                break
        assert events == ["claw_slipped"] and not line.latched and not line.exhausted
        assert 0.0 < max(forces) <= 8.0 and forces[-1] == 0.0  # never above the grip; nothing at the slip
        # The victim moved only as the bounded force moved it: no jump at the slip.
        assert np.max(np.abs(np.diff(victim_x))) < 1e-3
        after = [rig.apply(sim.timestep_s) for _ in range(5)]
        assert after == [0.0] * 5
    finally:
        sim.close()


def test_a_snapshot_taken_inside_a_burst_replays_the_same_noise():
    burst = FaultConfig(
        reference_noise_burst_rover="rover_0",
        reference_noise_burst_s=((0.5, 3.0),),
        reference_noise_burst_std_mps=0.1,
    )
    env = rescue_env.parallel_env(scenario="flat", fidelity="fast", settle_s=0.1, faults=burst)
    try:
        env.reset(seed=4)
        ahead = {a: np.array([1.0, 0.0, 0.0], np.float32) for a in env.agents}
        for _ in range(10):
            env.step(ahead)
        snapshot = env.save_state()
        first = [env.step(ahead)[0]["rover_0"] for _ in range(5)]
        env.restore_state(snapshot)
        again = [env.step(ahead)[0]["rover_0"] for _ in range(5)]
        for a, b in zip(first, again, strict=True):
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-6)  # PyBullet's restore drifts in the last bits
    finally:
        env.close()
