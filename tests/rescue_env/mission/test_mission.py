"""Mission logic on plain arrays: layout, routes, SOS over comms, phases, freed test, rewards."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from rescue_env.mission.comms import Channel, ChannelConfig
from rescue_env.mission.docking import docking_goal_pose, tow_point_xy
from rescue_env.mission.layout import LayoutConfig, lane_route, make_layout
from rescue_env.mission.mission import Mission
from rescue_env.mission.phases import PHASES
from rescue_env.mission.routes import RouteTracker, detour_route
from rescue_env.mission.rules import MissionRules, RewardConfig, moving_freely
from rescue_env.mission.step_io import MissionInputs, TowStatus
from rescue_env.sim.scenario_kinds import HAZARD_KINDS, SCENARIO_KINDS

TOW_X = {"front": 0.42, "rear": -0.42}
DT = 0.1


# -- layout ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("scenario", SCENARIO_KINDS)
def test_layout_is_seeded_and_puts_the_hazard_on_the_victims_route(scenario):
    a = make_layout(scenario, 2, None, np.random.default_rng(3))
    b = make_layout(scenario, 2, None, np.random.default_rng(3))
    np.testing.assert_array_equal(a.start_xy_m, b.start_xy_m)
    assert a.victim == b.victim
    if scenario in HAZARD_KINDS:
        v = a.agents.index(a.victim)
        hx, hy = a.hazard.position_m
        # The hazard lies across the victim's first leg, ahead of its start.
        assert abs(hy - a.routes[v][0, 1]) < 1e-9
        assert hx > a.start_xy_m[v, 0] + 1.0
        other = 1 - v
        assert abs(hy - a.routes[other][0, 1]) >= LayoutConfig().lane_spacing_m - 1e-9
    else:
        assert a.hazard is None and a.victim is None


def test_layout_victim_choice_and_errors():
    victims = {make_layout("high_centered", 3, None, np.random.default_rng(s)).victim for s in range(20)}
    assert victims == {"rover_0", "rover_1", "rover_2"}
    assert make_layout("jiggling", 2, "rover_1", np.random.default_rng(0)).victim == "rover_1"
    with pytest.raises(ValueError, match="scenario"):
        make_layout("lava", 2, None, np.random.default_rng(0))
    with pytest.raises(ValueError, match="num_rovers"):
        make_layout("flat", 1, None, np.random.default_rng(0))
    with pytest.raises(ValueError, match="victim"):
        make_layout("flat", 2, "rover_7", np.random.default_rng(0))
    with pytest.raises(ValueError, match="loop_width_m"):
        LayoutConfig(loop_width_m=6.0)


def test_detour_keeps_waypoints_clear_of_the_hazard():
    route = lane_route(0.0, LayoutConfig())
    centre = np.array([-3.5, 0.0])
    new, starts = detour_route(route, centre, 1.4)
    assert len(new) == len(route) + 2
    assert np.all(np.linalg.norm(new - centre, axis=1) >= 1.4 - 1e-9)
    # The legs around the hazard stay clear too (sampled).
    for k in range(len(new)):
        a, b = new[k], new[(k + 1) % len(new)]
        s = np.linspace(0, 1, 50)[:, None]
        assert np.min(np.linalg.norm(a + s * (b - a) - centre, axis=1)) > 0.5
    np.testing.assert_array_equal(new[starts[1]], route[1])


# -- pure helpers ------------------------------------------------------------------------------------


def test_route_progress_grows_along_the_route_and_advances_waypoints():
    tracker = RouteTracker(np.array([[1.0, 0.0], [3.0, 0.0], [3.0, 2.0]]), reached_m=0.5)
    p0 = tracker.progress(np.array([0.0, 0.0]))
    tracker.update(np.array([0.6, 0.0]))
    assert tracker.index == 1  # within 0.5 m of the first waypoint
    p1 = tracker.progress(np.array([0.6, 0.0]))
    assert p1 == pytest.approx(p0 + 0.6, abs=1e-9)
    assert tracker.progress(np.array([2.0, 0.0])) > p1


def test_docking_goal_puts_the_claw_at_the_hook_facing_it():
    for victim_yaw in (0.0, 1.0, -2.5):
        victim = np.array([1.0, 2.0, victim_yaw])
        for side in ("front", "rear"):
            goal = docking_goal_pose(victim, side, "rear", TOW_X, 0.1)
            claw = tow_point_xy(goal, TOW_X["rear"])
            hook = tow_point_xy(victim, TOW_X[side])
            assert np.linalg.norm(claw - hook) == pytest.approx(0.1)
            # Rear claw faces the hook: the rescuer's rear axis points at the victim's tow point.
            rear_axis = -np.array([math.cos(goal[2]), math.sin(goal[2])])
            assert rear_axis @ (hook - claw) / 0.1 == pytest.approx(1.0)


def test_moving_freely_needs_own_drive_and_true_motion_agreeing_with_odometry():
    rules = MissionRules()
    v_true = np.array([[0.2, 0, 0], [0.2, 0, 0], [0.0, 0, 0], [0.2, 0, 0], [-0.2, 0, 0]])
    # rover 1 is dragged with locked wheels; rover 3 is dragged with rolling wheels and no command;
    # rover 4 is pulled backwards while commanding forwards.
    v_assumed = np.array([[0.21, 0, 0], [0.0, 0, 0], [0.0, 0, 0], [0.2, 0, 0], [-0.2, 0, 0]])
    commanded = np.array([0.25, 0.25, 0.25, 0.0, 0.25])
    crit = np.zeros(5, dtype=bool)
    free = moving_freely(v_assumed, v_true, crit, rules, commanded)
    np.testing.assert_array_equal(free, [True, False, False, False, False])


def test_configs_reject_bad_values():
    with pytest.raises(ValueError, match="freed_hold_s"):
        MissionRules(freed_hold_s=0.0)
    with pytest.raises(ValueError, match="dock_bonus"):
        RewardConfig(dock_bonus=float("nan"))


# -- the mission's state machine, driven with synthetic inputs --------------------------------------------


class Scripted:
    """Two rovers on their lanes; rover_1 is the victim parked at the hazard."""

    def __init__(self, latency_s=0.0, drop=0.0, rules=None, victim_side="auto"):
        layout = make_layout("high_centered", 2, "rover_1", np.random.default_rng(0))
        self.channel = Channel(
            ChannelConfig(latency_s=latency_s, drop_probability=drop, range_m=100.0), np.random.default_rng(1)
        )
        self.mission = Mission(
            layout.agents,
            layout.routes,
            self.channel,
            rules or MissionRules(),
            RewardConfig(),
            (TOW_X["front"], TOW_X["rear"]),
            "rear",
            victim_side,
            DT,
        )
        self.pose = np.array([[-6.0, -2.5, 0.0], [-3.5, 2.5, 0.0]])
        self.t = 0.0
        self.alarm = np.array([False, False])

    def step(
        self, rose=(False, False), truth=(False, True), free=(False, False), tow=None, flipped=(False, False)
    ):
        self.t = round(self.t + DT, 9)
        self.alarm = self.alarm | np.array(rose)
        inp = MissionInputs(
            t_s=self.t,
            alarm=self.alarm.copy(),
            alarm_rose=np.array(rose),
            entrapped_truth=np.array(truth),
            moving_freely=np.array(free),
            true_pose=self.pose.copy(),
            est_pose=self.pose.copy(),
            flipped=np.array(flipped),
            collided=np.array([False, False]),
            tow=tow or {},
        )
        return self.mission.step(inp)


def test_full_rescue_sequence_of_phases_events_and_rewards():
    s = Scripted(latency_s=0.2)
    m = s.mission
    r = s.step()
    assert m.phase == ["explore", "entrapped"] and "entrapped" in r.events["rover_1"]
    r = s.step(rose=(False, True))
    assert m.phase[1] == "sos_sent" and m.role[1] == "victim" and "sos_sent" in r.events["rover_1"]
    assert m.role[0] == "explorer"  # the SOS is still in the air (0.2 s latency)
    for _ in range(3):
        r = s.step()
        if r.assignments:
            break
    assert r.assignments == [("rover_0", "rover_1", "rear")]  # rover_0 is behind the victim
    assert "sos_received" in r.events["rover_0"] and m.sos_received[0]
    assert m.role == ["rescuer", "victim"] and m.phase == ["approaching", "approaching"]
    goal = m.waypoint(0)
    expected = docking_goal_pose(s.pose[1], "rear", "rear", TOW_X, MissionRules().dock_gap_m)
    np.testing.assert_allclose(goal, expected[:2])
    # The rescuer's claw closing in earns approach reward.
    s.pose[0] = [-5.0, 2.5, math.pi]
    r = s.step()
    s.pose[0, 0] = -4.9
    r = s.step()
    assert r.rewards["rover_0"] > 0
    r = s.step(tow={"rover_0": TowStatus(True, 0.0, ("latched",), False)})
    assert m.phase == ["docked", "docked"] and "latched" in r.events["rover_1"]
    assert r.rewards["rover_0"] >= RewardConfig().dock_bonus - 1
    r = s.step(tow={"rover_0": TowStatus(True, 20.0, (), False)})
    assert m.phase == ["towing", "towing"]
    # Freed after freed_hold_s of free motion without the criterion.
    hold = int(round(MissionRules().freed_hold_s / DT))
    for k in range(hold):
        r = s.step(
            truth=(False, False), free=(False, True), tow={"rover_0": TowStatus(True, 20.0, (), False)}
        )
        if k < hold - 1:
            assert m.phase[1] == "towing"
    assert m.phase == ["freed", "freed"] and r.rewards["rover_1"] >= RewardConfig().extrication_bonus - 1
    r = s.step(truth=(False, False), tow={"rover_0": TowStatus(False, 0.0, ("released",), False)})
    assert m.phase == ["resumed", "resumed"] and m.role == ["explorer", "explorer"]
    assert "resumed" in r.events["rover_0"]
    # The freed victim's route now avoids the hazard it reported.
    hazard = np.array([-3.5, 2.5])
    assert np.all(
        np.linalg.norm(m.routes[1].waypoints - hazard, axis=1) >= MissionRules().hazard_clearance_m - 1e-9
    )
    # Both make route progress: done.
    for _ in range(60):
        for i in range(2):
            wp = m.routes[i].current
            d = wp - s.pose[i, :2]
            s.pose[i, :2] += 0.25 * DT * 2 * d / max(np.linalg.norm(d), 1e-9)
        r = s.step(truth=(False, False))
        if r.terminated:
            break
    assert r.terminated and r.failure_reason is None
    assert m.phase == ["done", "done"] and "done" in r.events["rover_0"]
    assert r.rewards["rover_0"] >= RewardConfig().success_bonus - 1


def test_sos_is_repeated_until_it_gets_through():
    s = Scripted(drop=0.7)
    s.step(rose=(False, True))
    sent = 1
    for _ in range(400):
        r = s.step()
        sent += "sos_sent" in r.events["rover_1"]
        if r.assignments:
            break
    assert r.assignments, "the SOS never got through a 70% lossy channel"
    assert sent >= 1


def test_auto_release_after_grace_and_flip_failure():
    rules = MissionRules(release_grace_s=0.5, freed_hold_s=0.2)
    s = Scripted(rules=rules)
    s.step(rose=(False, True))
    while s.mission.role[0] != "rescuer":
        s.step()
    latched = {"rover_0": TowStatus(True, 10.0, ("latched",), False)}
    s.step(tow=latched)
    latched = {"rover_0": TowStatus(True, 10.0, (), False)}
    for _ in range(2):
        r = s.step(truth=(False, False), free=(False, True), tow=latched)
    assert s.mission.phase[1] == "freed"
    releases = []
    for _ in range(10):
        r = s.step(truth=(False, False), tow=latched)
        releases += r.auto_release
    assert releases and releases[0] == "rover_0"
    r = s.step(truth=(False, False), flipped=(True, False))
    assert r.terminated and r.failure_reason.startswith("flipped: rover_0")
    assert s.mission.phase == ["failed", "failed"]


def test_last_line_broken_while_trapped_fails_with_reason():
    s = Scripted()
    s.step(rose=(False, True))
    while s.mission.role[0] != "rescuer":
        s.step()
    r = s.step(tow={"rover_0": TowStatus(False, 0.0, ("line_broken",), True)})
    assert r.terminated and "line_broken" in r.failure_reason
    assert "line_broken" in r.events["rover_0"] and "line_broken" in r.events["rover_1"]
    assert r.rewards["rover_0"] < 0


def test_nearest_free_rover_answers():
    layout = make_layout("high_centered", 3, "rover_1", np.random.default_rng(0))
    channel = Channel(
        ChannelConfig(latency_s=0.0, drop_probability=0.0, range_m=100.0), np.random.default_rng(1)
    )
    rules = MissionRules()
    m = Mission(
        layout.agents, layout.routes, channel, rules, RewardConfig(), (0.42, -0.42), "rear", "auto", DT
    )
    pose = np.array([[-6.0, -5.0, 0.0], [-3.5, 0.0, 0.0], [-4.0, 1.0, 0.0]])
    assigned = []
    for k in range(5):
        inp = MissionInputs(
            t_s=(k + 1) * DT,
            alarm=np.array([False, k >= 0, False]),
            alarm_rose=np.array([False, k == 0, False]),
            entrapped_truth=np.array([False, True, False]),
            moving_freely=np.zeros(3, dtype=bool),
            true_pose=pose,
            est_pose=pose,
            flipped=np.zeros(3, dtype=bool),
            collided=np.zeros(3, dtype=bool),
        )
        assigned += m.step(inp).assignments
    assert [a[0] for a in assigned] == ["rover_2"]
    assert m.role == ["explorer", "victim", "rescuer"]


def test_truncation_reason_names_the_unfinished_rescue():
    s = Scripted()
    s.step(rose=(False, True))
    assert "rover_1 still entrapped" in s.mission.truncation_reason()
    assert PHASES[-2:] == ("done", "failed")
    assert replace(MissionRules(), sos_repeat_s=1.0).sos_repeat_s == 1.0


# -- physics: a hard-coded latch-and-pull frees a high-centred victim ---------------------------------


def run_scripted_rescue(env):
    """Drive the rescue through the env API only; returns what happened along the way."""
    from rescue_env.mission.observation import OBS_INDEX as I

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
    import rescue_env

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
    import rescue_env
    from rescue_env.sim.tow_line import TowConfig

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


def _rescue_to_resumed(s: Scripted) -> None:
    """rover_1 entrapped, rover_0 answers, latches, tows, frees it; the line is released."""
    m = s.mission
    s.step(rose=(False, True))
    while m.role[0] != "rescuer":
        s.step()
    s.step(tow={"rover_0": TowStatus(True, 0.0, ("latched",), False)})
    s.step(tow={"rover_0": TowStatus(True, 20.0, (), False)})
    while m.phase[1] != "freed":
        s.step(truth=(False, False), free=(False, True), tow={"rover_0": TowStatus(True, 20.0, (), False)})
    s.step(truth=(False, False), tow={"rover_0": TowStatus(False, 0.0, ("released",), False)})
    assert m.phase == ["resumed", "resumed"] and m.role == ["explorer", "explorer"]


def test_the_old_victim_raising_a_new_sos_before_the_rescue_ends_unlinks_its_old_rescuer():
    # The freed victim gets stuck again before both made resume_progress_m. Its new SOS opens a
    # new rescue; the old rescuer must not stay linked to the old one (its tow and docking
    # observations would stay live on a finished rescue), and it answers the new SOS afresh.
    s = Scripted(latency_s=0.2)
    m = s.mission
    _rescue_to_resumed(s)
    old = m.rescue_for_victim(1)
    assert m.rescue_for_rescuer(0) is old
    r = s.step(rose=(False, True))
    assert "sos_sent" in r.events["rover_1"] and m.role[1] == "victim"
    new = m.rescue_for_victim(1)
    assert new is not old and new.rescuer is None
    assert m.rescue_for_rescuer(0) is None and m.role[0] == "explorer"
    while m.role[0] != "rescuer":
        s.step()
    assert m.rescue_for_rescuer(0) is new and new.rescuer == 0 and m.peer_of(0) == 1
    assert m.phase == ["approaching", "approaching"]


def test_the_old_rescuer_raising_an_sos_before_the_rescue_ends_starts_a_fresh_rescue():
    # The rescuer of a resumed rescue gets stuck before both made resume_progress_m: its SOS opens
    # a new rescue with the old victim as the nearest free rover. The old rescue must not go on
    # judging the pair (it used to "free" and resume them, then the new rescue's bookkeeping had no
    # release progress: KeyError).
    s = Scripted()
    m = s.mission
    _rescue_to_resumed(s)
    r = s.step(rose=(True, False), truth=(True, False))
    assert "sos_sent" in r.events["rover_0"] and m.role[0] == "victim"
    while m.role[1] != "rescuer":
        s.step(truth=(True, False), free=(False, True))
    # The new rescuer drives freely towards the victim: that frees nobody.
    for _ in range(30):
        r = s.step(truth=(True, False), free=(False, True))
        assert m.phase == ["approaching", "approaching"] and not r.terminated
    assert m.rescue_for_rescuer(1) is m.rescue_for_victim(0) and m.peer_of(1) == 0
    assert m.rescue_for_victim(1) is None and m.rescue_for_rescuer(0) is None
    # The second rescue runs its course: freed, released, resumed, done.
    s.step(truth=(True, False), tow={"rover_1": TowStatus(True, 0.0, ("latched",), False)})
    assert m.phase == ["docked", "docked"]
    while m.phase[0] != "freed":
        s.step(truth=(False, False), free=(True, False), tow={"rover_1": TowStatus(True, 20.0, (), False)})
    r = s.step(truth=(False, False), tow={"rover_1": TowStatus(False, 0.0, ("released",), False)})
    assert m.phase == ["resumed", "resumed"]
    for _ in range(80):
        for i in range(2):
            d = m.routes[i].current - s.pose[i, :2]
            s.pose[i, :2] += 0.25 * DT * 2 * d / max(np.linalg.norm(d), 1e-9)
        r = s.step(truth=(False, False))
        if r.terminated:
            break
    assert r.terminated and r.failure_reason is None and m.phase == ["done", "done"]
