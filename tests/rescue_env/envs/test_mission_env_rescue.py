"""The mission in PyBullet: a hard-coded latch-and-pull through the env API frees a high-centred victim."""

from __future__ import annotations

import numpy as np

import rescue_env
from rescue_env.mission.observation import OBS_INDEX as I
from rescue_env.sim.tow_line import TowConfig


def run_scripted_rescue(env):
    """Drive the rescue through the env API only; returns what happened along the way."""
    obs, infos = env.reset(seed=0, options={"start": "behind_victim"})
    rescuer, victim = "rover_0", "rover_1"
    out = {"events": {rescuer: [], victim: []}, "peak_n": 0.0, "idle_shift": None, "drag_shift": None}
    stage, t_mark, x_mark = "drive", 0.0, 0.0

    def victim_x() -> float:
        return float(env.rovers[1].read_base()[0][0])

    t_resumed = 0.0
    while env.agents:
        o = obs[rescuer]
        a_r, a_v = np.zeros(3, np.float32), np.zeros(3, np.float32)
        t = infos[rescuer]["t_s"]
        if stage == "drive":  # the victim drives onto the ridge at full speed until its SOS is answered
            a_v[0] = 1.0
            if infos[rescuer]["role"] == "rescuer":
                stage = "approach"
        if stage == "approach":  # back the claw onto the victim's rear hook: docking sensor, else waypoint
            key = "target" if o[I["target_valid"]] > 0 else "waypoint"
            dx, dy = o[I[f"{key}_dx_m"]], o[I[f"{key}_dy_m"]]
            a_r[0] = -float(np.clip(0.3 + abs(dx), 0.2, 0.7))
            a_r[1] = float(np.clip(3.0 * dy, -1.0, 1.0))  # reversing with left steer moves the tail left
            if o[I["tow_in_capture"]] > 0:
                a_r[:] = (0.0, 0.0, 1.0)
            if o[I["tow_latched"]] > 0:
                stage, t_mark, x_mark = "idle", t, victim_x()
        if stage == "idle":  # latched but nobody pulls: the victim stays on the ridge
            if t - t_mark >= 1.0:
                out["idle_shift"] = victim_x() - x_mark
                stage, t_mark, x_mark = "drag", t, victim_x()
        if stage in ("drag", "drive_out"):  # drive away and retract the winch
            a_r[0], a_r[2] = 1.0, 1.0
        if stage == "drag" and t - t_mark >= 2.0:  # the victim's wheels idle: only the line moves it
            out["drag_shift"] = victim_x() - x_mark
            stage = "drive_out"
        if stage == "drive_out":  # now it backs out under its own wheels, behind the rescuer
            a_v[0] = -1.0
            if infos[victim]["phase"] == "freed":
                stage = "release"
        if stage == "release":
            a_r[2] = -1.0
            if infos[victim]["phase"] == "resumed":
                stage, t_resumed = "resumed", t
                out["victim_x_at_release"] = victim_x()
        if stage == "resumed":  # back on the routes: clear the hazard first, then head for the waypoints
            for agent, a in ((rescuer, a_r), (victim, a_v)):
                heading = np.arctan2(obs[agent][I["waypoint_dy_m"]], obs[agent][I["waypoint_dx_m"]])
                a[:] = (0.8, float(np.clip(2.0 * heading, -1.0, 1.0)), 0.0)
            if t - t_resumed < 6.0:
                a_r[:2], a_v[:2] = (0.8, 0.0), (-0.8, 0.0)
        obs, rewards, terms, truncs, infos = env.step({rescuer: a_r, victim: a_v})
        for agent, o in obs.items():  # docking, towing and tension readings stay inside the space
            assert env.observation_space(agent).contains(o), (agent, infos[agent]["phase"])
        out["peak_n"] = max(out["peak_n"], infos[rescuer]["tow_force_n"])
        for agent in out["events"]:
            out["events"][agent] += infos[agent]["events"]
        out["last_rewards"] = rewards
    out.update(stage=stage, infos=infos, terminated=all(terms.values()))
    return out


def test_scripted_latch_and_pull_frees_a_high_centered_victim():
    env = rescue_env.parallel_env(
        scenario="high_centered", victim="rover_1", terrain="flat", fidelity="fast", max_cycles=900
    )
    out = run_scripted_rescue(env)
    events = out["events"]
    assert out["stage"] == "resumed", f"rescue stopped at stage {out['stage']!r}"
    assert out["victim_x_at_release"] < env.layout.hazard.position_m[0] - 0.5  # off the ridge, behind it
    for event in ("sos_sent", "latched", "towing", "freed", "released", "resumed", "done"):
        assert event in events["rover_1"], event
    assert "sos_received" in events["rover_0"]
    assert abs(out["idle_shift"]) < 0.02
    assert out["drag_shift"] < -0.1, f"the line moved the victim only {out['drag_shift']:.3f} m"
    assert 0.0 < out["peak_n"] <= env.config.tow.winch_force_limit_n + 1e-6
    assert not out["infos"]["rover_1"]["entrapped_truth"]
    # Both made route progress after the release: success, and every agent terminates.
    assert out["terminated"] and out["infos"]["rover_1"]["failure_reason"] is None
    assert out["infos"]["rover_0"]["phase"] == "done"
    assert min(out["last_rewards"].values()) >= env.config.rewards.success_bonus - 1.0
    env.close()


def test_a_line_too_weak_ends_the_mission_as_a_failure():
    env = rescue_env.parallel_env(
        scenario="high_centered",
        victim="rover_1",
        terrain="flat",
        fidelity="fast",
        max_cycles=900,
        tow=TowConfig(breaking_force_n=8.0, spare_lines=0),
    )
    out = run_scripted_rescue(env)
    assert out["terminated"] and out["stage"] in ("drag", "drive_out")
    assert "line_broken" in out["events"]["rover_0"] and "failed" in out["events"]["rover_1"]
    reason = out["infos"]["rover_1"]["failure_reason"]
    assert reason.startswith("line_broken") and "rover_1" in reason
    assert out["infos"]["rover_1"]["phase"] == "failed"
    env.close()
