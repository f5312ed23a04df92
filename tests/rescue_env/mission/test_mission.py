"""The mission's state machine on plain arrays: SOS over comms, phases, tow line, freed test, rewards."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from rescue_env.mission.comms import Channel, ChannelConfig
from rescue_env.mission.docking import docking_goal_pose
from rescue_env.mission.layout import make_layout
from rescue_env.mission.mission import Mission
from rescue_env.mission.phases import PHASES, Event, Phase, Role
from rescue_env.mission.rules import MissionRules, RewardConfig
from rescue_env.mission.step_io import MissionInputs, TowStatus

TOW_X = {"front": 0.42, "rear": -0.42}
DT = 0.1


# -- the mission's state machine, driven with synthetic inputs --------------------------------------------


class Scripted:
    """Two rovers on their lanes; rover_1 is the victim parked at the hazard."""

    def __init__(self, latency_s=0.0, drop=0.0, rules=None, victim_side="auto", range_m=100.0):
        layout = make_layout("high_centered", 2, "rover_1", np.random.default_rng(0))
        self.channel = Channel(
            ChannelConfig(latency_s=latency_s, drop_probability=drop, range_m=range_m),
            np.random.default_rng(1),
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
        self,
        rose=(False, False),
        truth=(False, True),
        free=(False, False),
        tow=None,
        flipped=(False, False),
        collided=(False, False),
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
            collided=np.array(collided),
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


@pytest.mark.parametrize(
    "designated, victim, answers",
    [
        (None, "rover_1", "rover_2"),  # the nearest
        ("rover_0", "rover_1", "rover_0"),  # the designated one, though farther
        ("rover_1", "rover_1", "rover_2"),  # the designated rover's own SOS goes to the nearest
    ],
)
def test_the_nearest_or_the_designated_free_rover_answers(designated, victim, answers):
    layout = make_layout("high_centered", 3, victim, np.random.default_rng(0))
    channel = Channel(
        ChannelConfig(latency_s=0.0, drop_probability=0.0, range_m=100.0), np.random.default_rng(1)
    )
    rules = MissionRules(designated_rescuer=designated)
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
    assert [a[0] for a in assigned] == [answers]
    assert m.role[int(answers[-1])] == "rescuer" and m.role[1] == "victim"


def test_a_designated_rescuer_must_be_a_rover_of_the_mission():
    with pytest.raises(ValueError, match="designated_rescuer"):
        MissionRules(designated_rescuer="rescuer")
    layout = make_layout("high_centered", 2, "rover_1", np.random.default_rng(0))
    channel = Channel(ChannelConfig(), np.random.default_rng(1))
    with pytest.raises(ValueError, match="designated_rescuer must be one of"):
        Mission(
            layout.agents,
            layout.routes,
            channel,
            MissionRules(designated_rescuer="rover_5"),
            RewardConfig(),
            (0.42, -0.42),
            "rear",
            "auto",
            DT,
        )


def test_truncation_reason_names_the_unfinished_rescue():
    s = Scripted()
    s.step(rose=(False, True))
    assert "rover_1 still entrapped" in s.mission.truncation_reason()
    assert PHASES[-2:] == ("done", "failed")
    assert replace(MissionRules(), sos_repeat_s=1.0).sos_repeat_s == 1.0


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


# -- one test per stage of Mission.step ------------------------------------------------------------


def _answered(s: Scripted) -> None:
    """rover_1 raises its SOS and rover_0 answers it."""
    s.step(rose=(False, True))
    while s.mission.role[0] != Role.RESCUER:
        s.step()


def test_phases_roles_and_events_are_enum_members():
    s = Scripted()
    m = s.mission
    r = s.step()
    assert all(type(p) is Phase for p in m.phase) and all(type(role) is Role for role in m.role)
    assert r.events["rover_1"] == [Event.ENTRAPPED] and type(r.events["rover_1"][0]) is Event
    assert set(r.events) == set(r.rewards) == {"rover_0", "rover_1"}
    assert all(type(v) is float for v in r.rewards.values())
    _answered(s)
    r = s.step(tow={"rover_0": TowStatus(True, 0.0, ("latched",), False)})
    assert all(type(e) is Event for events in r.events.values() for e in events)
    assert f"{m.phase[0]}/{m.role[0]}" == "docked/rescuer"


def test_broadcast_reports_positions_at_the_broadcast_rate():
    s = Scripted()
    m = s.mission
    for _ in range(10):  # t = 0.1 ... 1.0 s: reports at 0.1 and 0.6 s (2 Hz)
        s.step(truth=(False, False))
    assert s.channel.stats.sent == 4
    assert m.heard[0][1][0] == pytest.approx(0.6) and m.heard[1][0][0] == pytest.approx(0.6)
    np.testing.assert_array_equal(m.heard[0][1][1], s.pose[1])
    assert m.peer_of(0) == 1 and m.peer_of(1) == 0


def test_broadcast_stops_the_sos_once_answered_and_a_rover_in_a_rescue_raises_none():
    s = Scripted()
    m = s.mission
    _answered(s)
    # Docking, within hand_back_min_distance_m of the victim: its alarm keeps the rescue.
    s.pose[0] = s.pose[1] - [MissionRules().hand_back_min_distance_m - 0.5, 0.0, 0.0]
    sent = []
    for _ in range(50):  # 5 s: the SOS would go out every 2 s unanswered
        r = s.step(rose=(True, False))
        sent += r.events["rover_1"] + r.events["rover_0"]
    assert Event.SOS_SENT not in sent
    assert m.rescue_for_victim(0) is None and m.role == [Role.RESCUER, Role.VICTIM]


def test_deliver_keeps_the_latest_report_and_assigns_on_the_sos_only():
    s = Scripted(latency_s=0.2)
    m = s.mission
    s.step(truth=(False, False))
    assert m.heard == [{}, {}]  # still in the air
    s.step(truth=(False, False))
    s.step(truth=(False, False))
    assert set(m.heard[0]) == {1} and m.role == [Role.EXPLORER, Role.EXPLORER]
    r = s.step(rose=(False, True))
    assert r.events["rover_1"] == [Event.SOS_SENT] and not r.assignments
    while not r.assignments:
        r = s.step()
    assert r.assignments == [("rover_0", "rover_1", "rear")] and r.events["rover_0"] == [Event.SOS_RECEIVED]


def test_an_undetected_entrapment_clears_only_after_entrapped_clear_s():
    s = Scripted()
    m = s.mission
    s.step()
    assert m.phase[1] == Phase.ENTRAPPED
    for _ in range(5):
        s.step(truth=(False, False))
    s.step()  # the criterion flickers back: the clear time starts again
    for _ in range(9):
        s.step(truth=(False, False))
        assert m.phase[1] == Phase.ENTRAPPED
    assert (
        m.truncation_reason()
        == "detection_missed: max_cycles reached with rover_1 entrapped and never detected"
    )
    s.step(truth=(False, False))  # 1.0 s clear
    assert m.phase[1] == Phase.EXPLORE and m.truncation_reason() is None


def test_a_rover_whose_alarm_is_up_is_not_entrapped_but_a_victim():
    s = Scripted(latency_s=0.2)
    r = s.step(rose=(False, True))
    assert s.mission.phase[1] == Phase.SOS_SENT and Event.ENTRAPPED not in r.events["rover_1"]


def test_tow_line_events_and_phases():
    s = Scripted()
    m = s.mission
    _answered(s)
    r = s.step(tow={"rover_0": TowStatus(False, 0.0, ("latch_missed",), False)})
    assert r.events["rover_0"] == [Event.LATCH_MISSED] and r.events["rover_1"] == []
    assert m.phase == [Phase.APPROACHING, Phase.APPROACHING]
    r = s.step(tow={"rover_0": TowStatus(True, 5.0, ("latched",), False)})
    assert m.phase == [Phase.DOCKED, Phase.DOCKED] and r.events["rover_1"] == [Event.LATCHED]
    s.step(tow={"rover_0": TowStatus(True, 5.0, (), False)})  # at the threshold: not yet towing
    assert m.phase == [Phase.DOCKED, Phase.DOCKED]
    r = s.step(tow={"rover_0": TowStatus(True, 5.01, (), False)})
    assert m.phase == [Phase.TOWING, Phase.TOWING]
    assert r.events == {"rover_0": [Event.TOWING], "rover_1": [Event.TOWING]}
    r = s.step(tow={"rover_0": TowStatus(False, 0.0, ("released",), False)})  # off before the victim is free
    assert m.phase == [Phase.APPROACHING, Phase.APPROACHING] and Event.RELEASED in r.events["rover_1"]


def test_a_broken_line_with_a_spare_costs_the_rescuer_but_goes_on():
    s = Scripted()
    _answered(s)
    r = s.step(tow={"rover_0": TowStatus(False, 0.0, ("line_broken",), False)})
    assert not r.terminated and r.failure_reason is None
    rw = RewardConfig()
    assert r.rewards["rover_0"] == pytest.approx(-rw.line_broken_penalty - rw.rescue_time_penalty_per_s * DT)
    assert r.rewards["rover_1"] == 0.0


def test_freed_test_needs_an_unbroken_hold_and_self_rescue_counts():
    s = Scripted(range_m=1.0)  # the SOS never reaches rover_0
    m = s.mission
    s.step(rose=(False, True))
    for _ in range(9):
        s.step(truth=(False, False), free=(False, True))
    s.step(truth=(False, False))  # one tick stuck: the hold starts again
    for _ in range(9):
        r = s.step(truth=(False, False), free=(False, True))
        assert m.phase[1] == Phase.SOS_SENT
    r = s.step(truth=(False, False), free=(False, True))
    # No line to release: freed and resumed in the same step, with the victim's bonus.
    assert r.events["rover_1"][-2:] == [Event.FREED, Event.RESUMED] and r.events["rover_0"] == []
    assert m.phase[1] == Phase.RESUMED and m.role[1] == Role.EXPLORER
    assert r.rewards["rover_1"] == pytest.approx(RewardConfig().extrication_bonus)
    assert m.rescue_for_victim(1).released_t_s == pytest.approx(s.t)


def test_the_criterion_holding_blocks_the_freed_test():
    s = Scripted(range_m=1.0)
    s.step(rose=(False, True))
    for _ in range(20):
        s.step(truth=(False, True), free=(False, True))
    assert s.mission.phase[1] == Phase.SOS_SENT


def test_rewards_route_progress_for_explorers_and_time_for_the_rescuer():
    s = Scripted(latency_s=0.2)
    m = s.mission
    s.step(rose=(False, True))
    s.pose[0, 0] += 0.1  # towards rover_0's first waypoint
    s.pose[1, 0] += 0.1  # a victim earns no route progress
    r = s.step()
    assert r.rewards["rover_0"] == pytest.approx(0.1) and r.rewards["rover_1"] == 0.0
    while m.role[0] != Role.RESCUER:
        s.step()
    r = s.step()
    assert r.rewards["rover_0"] == pytest.approx(-RewardConfig().rescue_time_penalty_per_s * DT)


def test_mishaps_collision_costs_and_the_first_failure_reason_wins():
    s = Scripted()
    r = s.step(truth=(False, False), collided=(True, False))
    assert r.events["rover_0"] == [Event.COLLISION] and not r.terminated
    assert r.rewards["rover_0"] == pytest.approx(-RewardConfig().collision_penalty)
    r = s.step(truth=(False, False), flipped=(True, True))
    assert r.terminated and r.failure_reason == "flipped: rover_0 turned over"
    assert r.events["rover_1"] == [Event.FLIPPED, Event.FAILED]
    assert s.mission.phase == [Phase.FAILED, Phase.FAILED]
