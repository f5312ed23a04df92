"""The rescuer: plan to the victim, dock, latch, tow and release, on hand-made observations."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from agents.scripted.behaviours.rescuer import TOW_LATCH, TOW_RELEASE, RescuerConfig, RescuerPolicy
from agents.scripted.control.docking import DockingConfig, docking_pose, is_captured, tow_point_world
from agents.scripted.control.pure_pursuit import PursuitConfig
from rescue_env.mission.geometry import chassis_to_reference, reference_to_chassis, world_to_body
from rescue_env.sim.tow_line import LATCH_ABOVE, RELEASE_BELOW
from tests.agents.scripted.scene import DT, SPEC, Rover, flat_map
from tests.rescue_env.mission.test_rover_view import view

DOCKING = {
    "front": DockingConfig(rescuer_tow_offset_m=-0.42, victim_tow_offset_m=0.42),
    "rear": DockingConfig(rescuer_tow_offset_m=-0.42, victim_tow_offset_m=-0.42),
}
SENSOR_RANGE_M = 3.0


def test_rescuer_hooks_the_side_the_mission_chose_and_follows_the_tow_bands():
    victim_pose = (0.0, 0.0, 0.0)
    team_map = flat_map(around=((0.0, 0.0), (0.0, -5.0)))
    for side, sign in (("rear", -1.0), ("front", 1.0)):
        rescuer = RescuerPolicy(SPEC, DOCKING, team_map)
        # The mission's docking goal: rescuer centre 0.96 m out from the victim's hook side.
        goal = (sign * (0.42 + 0.12 + 0.42), 0.0)
        out = rescuer.act(
            view(pose=(0.0, -5.0, 0.0), role="rescuer", phase="approaching", peer=victim_pose, waypoint=goal),
            DT,
        )
        assert rescuer.side == side and rescuer.stage == "approach", rescuer.events
        assert np.all(np.isfinite(out)) and RELEASE_BELOW <= out[2] <= LATCH_ABOVE
    towing = rescuer.act(
        view(
            pose=(2.0, 0.0, 0.0), role="rescuer", phase="towing", peer=victim_pose, latched=True, tension=0.5
        ),
        DT,
    )
    assert rescuer.stage == "tow" and towing[0] > 0 and RELEASE_BELOW <= towing[2] <= LATCH_ABOVE
    # Freed: it tows on for release_after_freed_m, then releases.
    still = rescuer.act(view(pose=(2.2, 0.0, 0.0), role="rescuer", phase="freed", latched=True), DT)
    assert still[0] > 0 and still[2] > RELEASE_BELOW
    released = rescuer.act(view(pose=(3.2, 0.0, 0.0), role="rescuer", phase="freed", latched=True), DT)
    assert released[2] == TOW_RELEASE < RELEASE_BELOW


class MockMission:
    """The mission around one rescuer and a victim stuck at ``victim``: phases, latch and docking sensor.

    The claw latches after ``latch_steps`` steps of a latch command inside the capture region; the
    victim counts as freed once the rescuer has towed 0.5 m, and the rescue ends when the claw opens.
    """

    def __init__(self, victim_chassis, side: str, latch_steps: int = 3) -> None:
        self.latch_steps = latch_steps
        self.victim = np.array(victim_chassis, dtype=float)
        self.victim_ref = chassis_to_reference(self.victim, SPEC)
        self.config = DOCKING[side]
        dock = docking_pose(self.victim_ref, SPEC, self.config)
        self.waypoint = reference_to_chassis(dock, SPEC)[:2]
        self.phase, self.latched, self.latching, self.latch_xy = "approaching", False, 0, None

    def view(self, rover: Rover):
        ref = rover.model.pose
        claw = tow_point_world(ref, self.config.rescuer_tow_offset_m, SPEC)
        hook = tow_point_world(self.victim_ref, self.config.victim_tow_offset_m, SPEC)
        target = None
        if math.hypot(*(hook - claw)) <= SENSOR_RANGE_M:
            target = tuple(world_to_body(np.array([*claw, ref[2]]), hook))
        capture = is_captured(ref, self.victim_ref, SPEC, self.config)
        return rover.view(
            role="rescuer",
            phase=self.phase,
            waypoint=tuple(self.waypoint),
            peer=tuple(self.victim),
            target=target,
            latched=self.latched,
            capture=capture,
        )

    def answer(self, rover: Rover, action: np.ndarray, capture: bool) -> None:
        tow = float(action[2])
        if not self.latched:
            self.latching = self.latching + 1 if capture and tow > LATCH_ABOVE else 0
            if self.latching >= self.latch_steps:
                self.latched, self.phase, self.latch_xy = True, "towing", rover.chassis[:2].copy()
        elif tow < RELEASE_BELOW:
            self.latched, self.phase = False, "resumed"
        elif math.hypot(*(rover.chassis[:2] - self.latch_xy)) > 0.5:
            self.phase = "freed"


@pytest.mark.parametrize("side", ["rear", "front"])
def test_a_rescue_runs_through_every_stage_on_a_kinematic_rover(side):
    mission = MockMission((0.0, 0.0, 0.4), side)
    rover = Rover((-4.0, -4.5, 1.0))
    rescuer = RescuerPolicy(SPEC, DOCKING, flat_map(around=((0.0, 0.0), (-4.0, -4.5))))
    stages, events = [], []
    for _ in range(3000):
        v = mission.view(rover)
        out = rescuer.act(v, DT)
        events += rescuer.events
        if not stages or stages[-1] != rescuer.stage:
            stages.append(rescuer.stage)
        if mission.phase == "resumed":
            break
        rover.apply(out)
        mission.answer(rover, out, v.tow_in_capture)
    assert stages == ["approach", "dock", "latch", "tow", "release"], (stages, events)
    assert rescuer.side == side and "planned" in events and "docked" in events
    assert rescuer.tow_gear == 1, "a rear claw tows forward"


def test_the_claw_closes_only_while_the_hook_is_in_its_jaws():
    mission = MockMission((0.0, 0.0, 0.0), "rear", latch_steps=10**6)  # the claw never catches
    rover = Rover((-4.0, 0.0, math.pi))
    rescuer = RescuerPolicy(SPEC, DOCKING, flat_map(around=((0.0, 0.0), (-4.0, 0.0))))
    for _ in range(1500):
        out = rescuer.act(mission.view(rover), DT)
        if rescuer.stage == "latch":
            break
        rover.apply(out)
    assert rescuer.stage == "latch" and out[2] == TOW_LATCH and out[0] == 0.0
    # The hook slips out of the jaws: after a moment it docks again rather than closing on nothing.
    pushed = Rover(rover.chassis + np.array([-0.5, 0.1, 0.0]))
    events = []
    for _ in range(5):
        out = rescuer.act(mission.view(pushed), DT)
        events += rescuer.events
    assert "latch_retry" in events and rescuer.stage == "dock" and out[2] != TOW_LATCH


def test_a_start_too_close_to_plan_from_is_left_by_driving_away_from_the_victim():
    rescuer = RescuerPolicy(SPEC, DOCKING, flat_map(around=((0.0, 0.0), (3.0, 0.0))))
    # Beside the victim, inside its keep-out disc: escape away from it (it is ahead, so reverse).
    out = rescuer.act(
        view(pose=(-0.9, 0.0, 0.0), role="rescuer", phase="approaching", peer=(0.0, 0.0, 0.0)), DT
    )
    assert rescuer.stage == "escape" and "escape" in rescuer.events
    out = rescuer.act(
        view(pose=(-0.9, 0.0, 0.0), role="rescuer", phase="approaching", peer=(0.0, 0.0, 0.0)), DT
    )
    assert out[0] < 0


def test_nothing_heard_means_standing_still_and_the_config_checks_its_fields():
    rescuer = RescuerPolicy(SPEC, DOCKING, flat_map())
    assert not rescuer.act(view(role="rescuer", phase="approaching"), DT).any()
    with pytest.raises(ValueError, match="'front'"):
        RescuerPolicy(SPEC, {"rear": DOCKING["rear"]}, flat_map())
    with pytest.raises(ValueError, match=r"RescuerConfig\.target_smoothing.*0\.0"):
        RescuerConfig(target_smoothing=0.0)
    with pytest.raises(ValueError, match=r"RescuerConfig\.pre_dock_distances_m"):
        RescuerConfig(pre_dock_distances_m=())
    with pytest.raises(ValueError, match=r"RescuerConfig\.pre_dock_distances_m\[1\].*-1"):
        RescuerConfig(pre_dock_distances_m=(1.0, -1.0))
    with pytest.raises(ValueError, match=r"RescuerConfig\.approach"):
        RescuerConfig(approach=None)
    assert RescuerConfig(approach=PursuitConfig()).target_smoothing == 0.3


class OutOfReachMission(MockMission):
    """The claw never reaches the hook (as over a bank: in plan view it is there, in 3-D it is not)."""

    def view(self, rover: Rover):
        v = super().view(rover)
        return replace(v, tow_in_capture=False)


def test_docking_attempts_are_counted_across_re_docks_and_re_plans():
    docking = {side: replace(dc, max_attempts=2) for side, dc in DOCKING.items()}
    mission = OutOfReachMission((0.0, 0.0, 0.0), "rear")
    rover = Rover((-4.0, 0.0, math.pi))
    rescuer = RescuerPolicy(SPEC, docking, flat_map(around=((0.0, 0.0), (-4.0, 0.0))))
    events, attempts, pre_dock = [], [], []
    for _ in range(4000):
        out = rescuer.act(mission.view(rover), DT)
        events += rescuer.events
        attempts.append(rescuer.dock_attempts)
        if "planned" in rescuer.events or "dock" in rescuer.events:
            pre_dock.append(rescuer._dock_config.pre_dock_distance_m)
        if events.count("dock_failed") >= 2:
            break
        rover.apply(out)
        mission.answer(rover, out, False)
    # It never claims a capture the claw does not confirm, never closes the claw on nothing...
    assert "docked" not in events and rescuer.stage != "latch"
    # ...and counts on: two approaches, the bound, a re-plan from another pre-dock distance, one more.
    assert events.count("dock_failed") == 2 and attempts == sorted(attempts) and attempts[-1] == 3
    assert len(set(pre_dock)) >= 2, pre_dock


def test_a_fresh_docking_controller_continues_the_attempt_count():
    from agents.scripted.control.docking import DockingController

    ctrl = DockingController((0.0, 0.0, 0.0), SPEC, DOCKING["rear"], first_attempt=3)
    assert ctrl.attempts == 3
    with pytest.raises(ValueError, match="first_attempt must be an int >= 1, got 0"):
        DockingController((0.0, 0.0, 0.0), SPEC, DOCKING["rear"], first_attempt=0)


def test_a_stalled_tow_is_released_and_the_rescuer_plans_for_the_hook_the_mission_names():
    victim = (0.0, 0.0, 0.0)
    rescuer = RescuerPolicy(SPEC, DOCKING, flat_map(around=((0.0, 0.0), (-4.0, 0.0))))
    goal = (-(0.42 + 0.12 + 0.42), 0.0)
    rescuer.act(
        view(pose=(-4.0, 0.0, math.pi), role="rescuer", phase="approaching", peer=victim, waypoint=goal), DT
    )
    assert rescuer.side == "rear"
    pulling = dict(role="rescuer", phase="towing", peer=victim, latched=True, tension=0.95, waypoint=goal)
    out = [rescuer.act(view(pose=(-1.0 - 0.001 * k, 0.0, math.pi), **pulling), DT) for k in range(80)]
    released = [k for k, a in enumerate(out) if a[2] == TOW_RELEASE]
    # 6 s (stall_s) of a full pull with the victim's report still: the claw opens.
    assert released and 59 <= released[0] <= 62 and rescuer.stage == "release_stalled"
    assert all(a[2] != TOW_RELEASE for a in out[: released[0]])
    # Open now, and the mission has moved the rescue to the victim's front hook.
    front_goal = (0.42 + 0.12 + 0.42, 0.0)
    rescuer.act(
        view(
            pose=(-1.1, 0.0, math.pi), role="rescuer", phase="approaching", peer=victim, waypoint=front_goal
        ),
        DT,
    )
    assert (
        rescuer.side == "front"
        and rescuer.dock_attempts == 0
        and rescuer.stage in ("approach", "escape", "plan")
    )


def _mission(scenario: str, seed: int, **config) -> tuple[dict, list[dict], list[str]]:
    """One scripted mission at the fast preset (victim rover_1): summary, events, the hooks used."""
    import rescue_env
    from agents.scripted.behaviours.team import ScriptedTeam
    from agents.scripted.episode import run_episode, summarize

    env = rescue_env.parallel_env(scenario=scenario, fidelity="fast", **config)
    sides: list[str] = []

    def note_side(e, _step):
        rescue = e.unwrapped.mission.rescue_for_victim(1)
        if rescue is not None and rescue.rescuer is not None and (not sides or sides[-1] != rescue.side):
            sides.append(rescue.side)

    try:
        record = run_episode(
            env, ScriptedTeam.for_env(env), seed, {"victim": "rover_1"}, note_side, record_truth=False
        )
    finally:
        env.close()
    return summarize(record), record.events, sides


@pytest.mark.slow
def test_a_tow_stalled_on_slippery_ground_is_released_and_re_docked_on_the_other_hook():
    from rescue_env.mission.world_config import WorldConfig

    # On ground this slippery (friction 0.25) the rescuer's tyres slip at about 12 N while the
    # victim's belly holds it on the ridge: the line pulls, nothing moves.
    summary, events, sides = _mission("high_centered", 0, world=WorldConfig(ground_friction=0.25))
    rescuer = [e["event"] for e in events if e["agent"] == "rover_0"]
    stalled = rescuer.index("tow_stalled")
    assert rescuer[stalled:].index("released") < rescuer[stalled:].index("hook_switched")
    assert rescuer.count("latched") == 2 and sides == ["rear", "front"]  # re-docked, other hook
    # Pulled over the ridge from the front, it comes free, and the mission is done.
    assert rescuer.index("hook_switched") < rescuer.index("freed") and summary["success"]


@pytest.mark.slow
def test_a_winch_that_slips_is_no_stall_while_it_pays_out_line():
    from rescue_env.sim.tow_line import TowConfig

    # An 8 N winch, below the ridge's 15 N, pays its 3 m out; then the line holds and the tyres pull
    # the victim free. No stall meanwhile: the line moved.
    summary, events, _ = _mission("high_centered", 0, tow=TowConfig(winch_force_limit_n=8.0))
    rescuer = [e["event"] for e in events if e["agent"] == "rover_0"]
    assert "tow_stalled" not in rescuer[: rescuer.index("freed")]
    assert summary["time_to_free_s"] is not None


@pytest.mark.slow
def test_the_stall_bound_ends_the_rescue_with_a_stage_named_reason_before_the_time_limit():
    from rescue_env.mission.rules import MissionRules
    from rescue_env.mission.world_config import WorldConfig

    world, rules = WorldConfig(ground_friction=0.25), MissionRules(max_tow_stalls=1)
    summary, _, _ = _mission("high_centered", 0, world=world, rules=rules)
    assert not summary["success"] and not summary["truncated"]
    assert summary["failure_reason"].startswith("tow_stalled: the tow of rover_1 by rover_0 stalled 1 times")


@pytest.mark.slow
def test_a_docking_stuck_on_the_sand_hollows_bank_moves_to_the_other_hook_and_frees_the_victim():
    from rescue_env.mission.comms import ChannelConfig
    from rescue_env.sim.tow_line import TowConfig

    # The "auto" hook of a rescuer that answers late, from past the victim, is the front one, facing
    # the hollow's back bank: backing up its outer face the claw stops just out of reach.
    summary, events, sides = _mission(
        "jiggling", 6101, tow=TowConfig(victim_side="auto"), channel=ChannelConfig(drop_probability=0.6)
    )
    rescuer = [e["event"] for e in events if e["agent"] == "rover_0"]
    assert sides == ["front", "rear"]
    assert rescuer.index("docking_missed") < rescuer.index("hook_switched") < rescuer.index("latched")
    assert "freed" in rescuer and summary["time_to_free_s"] is not None
