"""Several victims in one mission: configuration, layout, and the state machine on plain arrays."""

from __future__ import annotations

import re

import numpy as np
import pytest

from rescue_env.mission.assignment import nearest_pairs
from rescue_env.mission.comms import Channel, ChannelConfig
from rescue_env.mission.config import MissionConfig
from rescue_env.mission.layout import LayoutConfig, make_layout
from rescue_env.mission.mission import Mission
from rescue_env.mission.phases import Event, Phase, Role
from rescue_env.mission.rules import MissionRules, RewardConfig
from rescue_env.mission.step_io import MissionInputs, TowStatus

DT = 0.1

# -- configuration --------------------------------------------------------------------------------


def test_the_victim_fields_default_to_one_victim_and_accept_several():
    assert MissionConfig().victim_count == 1
    assert MissionConfig(num_rovers=3, num_victims=2).victim_count == 2
    cfg = MissionConfig(
        num_rovers=3, victims=["rover_2", "rover_0"], victim_hazards=("jiggling", "high_centered")
    )
    assert cfg.victims == ("rover_2", "rover_0") and cfg.victim_count == 2
    assert MissionConfig(num_rovers=4, victim="rover_1", num_victims=3).victim_count == 3


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"num_victims": 2}, "MissionConfig.num_victims allows at most num_rovers - 1 = 1 victims"),
        ({"num_rovers": 3, "num_victims": 0}, "MissionConfig.num_victims must be"),
        ({"num_rovers": 3, "victims": ("rover_1", "rover_1")}, "MissionConfig.victims names 'rover_1' twice"),
        ({"num_rovers": 3, "victims": ("rover_1", "rover_7")}, "MissionConfig.victims must name rovers of"),
        ({"num_rovers": 3, "victims": ()}, "MissionConfig.victims must have at least 1 entries"),
        ({"num_rovers": 3, "victims": "rover_1"}, "MissionConfig.victims must be a sequence, got 'rover_1'"),
        ({"num_rovers": 3, "victims": ("rover_0", "rover_1", "rover_2")}, "at most num_rovers - 1 = 2"),
        (
            {"num_rovers": 3, "victim": "rover_0", "victims": ("rover_1",)},
            "set victim ('rover_0') or victims",
        ),
        (
            {"num_rovers": 4, "victims": ("rover_1", "rover_2"), "num_victims": 3},
            "num_victims (3) must equal",
        ),
        (
            {"num_rovers": 3, "num_victims": 2, "victim_hazards": ("jiggling",)},
            "one hazard kind per victim (2)",
        ),
        ({"victim_hazards": ("lava",)}, "MissionConfig.victim_hazards[0] must be one of"),
        ({"victim": "rover_5"}, "MissionConfig.victim must be None or one of"),
    ],
)
def test_impossible_victim_settings_name_the_field_and_value(fields, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        MissionConfig(**fields)


# -- layout ---------------------------------------------------------------------------------------


def test_one_victim_draws_the_same_layout_whatever_the_victim_settings_say():
    for seed in range(5):
        base = make_layout("jiggling", 3, None, np.random.default_rng(seed))
        one = make_layout("jiggling", 3, None, np.random.default_rng(seed), num_victims=1)
        assert one.victim == base.victim and one.hazard == base.hazard
        assert one.victims == (base.victim,) and one.hazards == (base.hazard,)
        np.testing.assert_array_equal(one.start_xy_m, base.start_xy_m)
        # A second victim adds draws after the first victim's: the first victim's layout stays.
        two = make_layout("jiggling", 3, None, np.random.default_rng(seed), num_victims=2)
        assert two.victims[0] == base.victim and two.hazards[0] == base.hazard
        np.testing.assert_array_equal(two.start_yaw_rad, base.start_yaw_rad)


@pytest.mark.parametrize("seed", range(6))
def test_each_hazard_lies_in_its_victims_lane_at_a_seeded_distance(seed):
    config = LayoutConfig()
    layout = make_layout(
        "high_centered", 4, None, np.random.default_rng(seed), num_victims=3, victim_hazards=("jiggling",) * 3
    )
    assert len(set(layout.victims)) == 3 and len(layout.hazards) == 3
    lanes = [route[0, 1] for route in layout.routes]
    for name, hazard in zip(layout.victims, layout.hazards, strict=True):
        assert hazard.kind == "jiggling"
        assert hazard.position_m[1] == pytest.approx(lanes[layout.agents.index(name)])
        ahead = hazard.position_m[0] - config.start_x_m - config.hazard_distance_m
        assert abs(ahead) <= config.hazard_distance_jitter_m
    assert len({h.position_m[0] for h in layout.hazards}) == 3  # each jittered on its own
    again = make_layout(
        "high_centered", 4, None, np.random.default_rng(seed), num_victims=3, victim_hazards=("jiggling",) * 3
    )
    assert again.victims == layout.victims and again.hazards == layout.hazards


def test_named_victims_keep_their_order_and_no_hazard_scenario_has_none():
    layout = make_layout("high_centered", 3, None, np.random.default_rng(0), victims=("rover_2", "rover_0"))
    assert layout.victims == ("rover_2", "rover_0") and layout.victim == "rover_2"
    assert [h.position_m[1] for h in layout.hazards] == [5.0, -5.0]
    first = make_layout("jiggling", 3, "rover_1", np.random.default_rng(0), num_victims=2)
    assert first.victims[0] == "rover_1" and first.victims[1] != "rover_1"
    rocky = make_layout("rocky", 3, None, np.random.default_rng(0), num_victims=2)
    assert rocky.victims == () and rocky.hazards == () and rocky.victim is None


# -- the state machine ------------------------------------------------------------------------------


class ThreeRovers:
    """rover_0 free at its lane's start; rover_1 and rover_2 parked on their hazards."""

    def __init__(self, rules: MissionRules | None = None, victims=("rover_1", "rover_2")) -> None:
        layout = make_layout("high_centered", 3, None, np.random.default_rng(0), victims=victims)
        channel = Channel(ChannelConfig(latency_s=0.0, drop_probability=0.0), np.random.default_rng(1))
        self.mission = Mission(
            layout.agents,
            layout.routes,
            channel,
            rules or MissionRules(),
            RewardConfig(),
            (0.42, -0.42),
            "rear",
            "rear",
            DT,
            victims=layout.victims,
        )
        self.pose = np.array([[-6.0, -5.0, 0.0], [-1.5, 0.0, 0.0], [-1.5, 5.0, 0.0]])
        self.t = 0.0
        self.alarm = np.zeros(3, dtype=bool)
        self.truth = np.array([f"rover_{i}" in victims for i in range(3)])

    def step(self, rose=(False, False, False), free=(False, False, False), tow=None, collided=(False,) * 3):
        self.t = round(self.t + DT, 9)
        self.alarm = self.alarm | np.array(rose)
        inp = MissionInputs(
            t_s=self.t,
            alarm=self.alarm.copy(),
            alarm_rose=np.array(rose),
            entrapped_truth=self.truth.copy(),
            moving_freely=np.array(free),
            true_pose=self.pose.copy(),
            est_pose=self.pose.copy(),
            flipped=np.zeros(3, dtype=bool),
            collided=np.array(collided),
            tow=tow or {},
        )
        return self.mission.step(inp)

    def until(self, done, **inputs):
        for _ in range(600):
            r = self.step(**inputs)
            if done():
                return r
        raise AssertionError("the mission never got there")

    def rescue(self, rescuer: int, victim: int) -> None:
        """``rescuer`` latches, tows ``victim`` free and releases it."""
        m, name = self.mission, f"rover_{rescuer}"
        self.step(tow={name: TowStatus(True, 0.0, ("latched",), False)})
        self.step(tow={name: TowStatus(True, 20.0, (), False)})
        self.truth[victim] = False
        free = tuple(i == victim for i in range(3))
        self.until(
            lambda: m.phase[victim] == Phase.FREED, free=free, tow={name: TowStatus(True, 20.0, (), False)}
        )
        self.step(tow={name: TowStatus(False, 0.0, ("released",), False)})
        assert m.phase[victim] == Phase.RESUMED

    def drive_on(self, rovers) -> None:
        """Move ``rovers`` 0.05 m along their routes."""
        for i in rovers:
            d = self.mission.routes[i].current - self.pose[i, :2]
            self.pose[i, :2] += 0.05 * d / max(float(np.linalg.norm(d)), 1e-9)


def test_one_rescuer_serves_both_victims_in_turn_and_the_mission_ends_when_both_are_done():
    s = ThreeRovers(MissionRules(sos_repeat_s=10.0))  # rover_2's SOS comes back after the first rescue
    m = s.mission
    r = s.step(rose=(False, True, True))
    assert r.assignments == [("rover_0", "rover_1", "rear")]  # both SOS arrive; one rover is free
    assert m.rescue_for_victim(2).rescuer is None and m.phase[2] == Phase.SOS_SENT
    s.pose[0] = [-2.5, 0.0, 0.0]  # docked behind rover_1
    s.rescue(0, 1)
    # The first rescue is done once its pair made resume_progress_m; the mission goes on.
    for _ in range(60):
        s.drive_on((0, 1))
        r = s.step()
        if m.rescue_for_victim(1) is None:
            break
    assert m.rescued == {1} and not r.terminated and s.t < 10.0
    assert m.phase[:2] == [Phase.EXPLORE, Phase.EXPLORE] and m.role[:2] == [Role.EXPLORER] * 2
    # rover_2 kept sending its SOS; rover_0, free again and now the nearest, answers it.
    s.pose[1] = [8.0, -8.0, 0.0]
    r = s.until(lambda: m.role[0] == Role.RESCUER)
    assert m.peer_of(0) == 2 and m.phase[2] == Phase.APPROACHING
    s.rescue(0, 2)
    for _ in range(200):
        s.drive_on((0, 2))
        r = s.step()
        if r.terminated:
            break
    assert r.terminated and r.failure_reason is None and m.phase == [Phase.DONE] * 3
    assert all(Event.DONE in r.events[a] for a in m.agents) and m.rescued == {1, 2}


def test_the_rovers_of_a_resumed_rescue_answer_the_next_sos_once_it_is_done():
    s = ThreeRovers()
    m = s.mission
    s.step(rose=(False, True, True))
    s.rescue(0, 1)
    # rover_2 keeps calling, but the pair finishes its rescue first (its way back starts beside
    # the hazard): nobody answers while it is on the books.
    for _ in range(25):
        r = s.step()
        assert not r.assignments and m.rescue_for_victim(2).rescuer is None
    assert m.rescue_for_victim(1) is not None
    while m.rescue_for_victim(1) is not None:
        s.drive_on((0, 1))
        r = s.step()
    assert m.rescued == {1} and not r.terminated
    # rover_1, still on its hazard's lane, is the nearest free rover to rover_2 when it calls again.
    s.until(lambda: m.role[1] == Role.RESCUER)
    assert m.peer_of(1) == 2 and m.role[0] == Role.EXPLORER
    s.rescue(1, 2)
    for _ in range(200):
        s.drive_on((1, 2))
        r = s.step()
        if r.terminated:
            break
    assert r.terminated and r.failure_reason is None and m.rescued == {1, 2}


def test_a_rescuer_stuck_on_its_way_hands_the_rescue_back_and_calls_for_help():
    s = ThreeRovers()
    m = s.mission
    s.truth[2] = False
    r = s.step(rose=(False, True, False))  # rover_1 is stuck; rover_2, not yet on its hazard, is nearest
    assert r.assignments == [("rover_2", "rover_1", "rear")]
    # rover_2's alarm rises on its own hazard, farther than hand_back_min_distance_m from rover_1.
    s.truth[2] = True
    r = s.step(rose=(False, False, True))
    assert m.role[2] == Role.VICTIM and Event.SOS_SENT in r.events["rover_2"]
    assert m.rescue_for_rescuer(2) is None and m.rescue_for_victim(1).rescuer is None
    assert m.phase[1] == Phase.SOS_SENT
    # rover_0, the one free rover, is nearer to rover_1 than to rover_2: it waits for rover_1's SOS,
    # sent again at the next step, and answers it; rover_2 keeps calling.
    r = s.step()
    assert Event.SOS_SENT in r.events["rover_1"] and r.assignments == [("rover_0", "rover_1", "rear")]
    assert m.rescue_for_victim(2).rescuer is None
    sent = []
    for _ in range(30):  # 3 s: rover_2 re-sends every 2 s
        sent += s.step().events["rover_2"]
    assert Event.SOS_SENT in sent and m.rescue_for_victim(2).rescuer is None


def test_a_rescue_cut_short_by_its_rescuers_own_sos_still_counts_its_victim_as_rescued():
    # rover_1, the only victim, is freed and released; rover_0 gets stuck on its way back. rover_1's
    # rescue leaves the books with rover_0's new one, and once that is done the mission is over.
    s = ThreeRovers(victims=("rover_1",))
    m = s.mission
    s.pose[2] = [-6.0, 10.0, 0.0]  # rover_0 is the nearest free rover
    r = s.step(rose=(False, True, False))
    assert r.assignments == [("rover_0", "rover_1", "rear")]
    s.pose[0] = [-2.5, 0.0, 0.0]
    s.rescue(0, 1)
    s.truth[0] = True
    s.alarm[:] = False
    r = s.step(rose=(True, False, False))
    assert m.role[0] == Role.VICTIM and m.rescue_for_victim(1) is None and m.rescued == {1}
    r = s.until(lambda: m.rescue_for_victim(0).rescuer is not None)
    rescuer = m.rescue_for_victim(0).rescuer
    s.pose[rescuer] = s.pose[0] + [-1.0, 0.0, 0.0]
    s.rescue(rescuer, 0)
    for _ in range(200):
        s.drive_on((0, rescuer))
        r = s.step()
        if r.terminated:
            break
    assert r.terminated and r.failure_reason is None and m.rescued == {0, 1}


def test_an_unfinished_mission_at_the_time_limit_names_its_stage_even_without_an_open_rescue():
    s = ThreeRovers(victims=("rover_1",))
    s.truth[1] = False  # rover_1 drove past its hazard: never entrapped, never rescued
    for _ in range(5):
        s.step()
    assert s.mission.truncation_reason() == (
        "victim_not_entrapped: max_cycles reached with rover_1 free and never rescued"
    )


def test_the_mission_rejects_victims_that_are_not_its_rovers():
    layout = make_layout("high_centered", 2, "rover_1", np.random.default_rng(0))
    channel = Channel(ChannelConfig(), np.random.default_rng(0))
    args = (
        layout.agents,
        layout.routes,
        channel,
        MissionRules(),
        RewardConfig(),
        (0.4, -0.4),
        "rear",
        "rear",
        DT,
    )
    with pytest.raises(ValueError, match="Mission victims must be among"):
        Mission(*args, victims=("rover_3",))


def test_a_rescuer_blocked_by_a_collision_keeps_its_rescue():
    s = ThreeRovers()
    m = s.mission
    s.truth[2] = False
    s.step(rose=(False, True, False))
    assert m.rescue_for_rescuer(2) is m.rescue_for_victim(1)
    s.step(collided=(False, False, True))  # rover_2 bumps into something; its alarm rises soon after
    for _ in range(int(MissionRules().hand_back_collision_s / DT) - 1):
        s.step()
    s.step(rose=(False, False, True))
    assert m.role[2] == Role.RESCUER and m.rescue_for_rescuer(2) is m.rescue_for_victim(1)


def test_nearest_pairs_first_gives_each_rover_the_victim_it_is_nearest_to():
    xy = {i: np.array([0.0, y]) for i, y in enumerate((-7.5, -2.5, 2.5, 7.5))}
    # Whatever order the SOS come in, rover_2 takes rover_1 and rover_3 the far rover_0: nobody crosses.
    assert nearest_pairs({2: xy[2], 3: xy[3]}, {0: xy[0], 1: xy[1]}) == {1: 2, 0: 3}
    assert nearest_pairs({2: xy[2], 3: xy[3]}, {0: xy[0]}) == {0: 2}  # one victim: the nearest rover
    assert nearest_pairs({3: xy[3]}, {0: xy[0], 1: xy[1]}) == {1: 3}  # the far victim waits
    assert nearest_pairs({}, {0: xy[0]}) == {}
