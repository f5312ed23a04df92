"""The scripted rescue team: each behaviour on hand-made observations, then whole missions in PyBullet."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.scripted.behaviours.explorer import ExplorerConfig, ExplorerPolicy
from agents.scripted.behaviours.rescuer import TOW_RELEASE, RescuerPolicy
from agents.scripted.behaviours.team import ScriptedTeam
from agents.scripted.control.docking import DockingConfig
from agents.scripted.control.pure_pursuit import StallRecoveryConfig
from agents.scripted.control.team_map import TeamMap, polygon_mask
from agents.scripted.episode import run_episode, summarize
from rescue_env.mission.drivers import VictimConfig, VictimPolicy
from rescue_env.mission.geometry import RoverSpec
from rescue_env.mission.observation import OBS_INDEX, OBS_SIZE
from rescue_env.mission.phases import PHASES, ROLES
from rescue_env.mission.rover_view import RoverView, observation_size
from rescue_env.sim.tow_line import LATCH_ABOVE, RELEASE_BELOW

SPEC = RoverSpec()
DOCKING = {
    "front": DockingConfig(rescuer_tow_offset_m=-0.42, victim_tow_offset_m=0.42),
    "rear": DockingConfig(rescuer_tow_offset_m=-0.42, victim_tow_offset_m=-0.42),
}
DT = 0.1


def observation(
    pose=(0.0, 0.0, 0.0),
    role="explorer",
    phase="explore",
    waypoint=(5.0, 0.0),
    peer=None,
    target=None,
    meas_vx=0.0,
    latched=False,
    capture=False,
    tension=0.0,
    alarm=False,
) -> np.ndarray:
    """A mission observation with the given components (world-frame pose, peer and waypoint)."""
    o = np.zeros(OBS_SIZE, dtype=np.float32)
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    o[OBS_INDEX["x_m"]], o[OBS_INDEX["y_m"]] = x, y
    o[OBS_INDEX["cos_yaw"]], o[OBS_INDEX["sin_yaw"]] = c, s
    o[OBS_INDEX[f"role_{role}"]] = 1.0
    o[OBS_INDEX[f"phase_{phase}"]] = 1.0
    o[OBS_INDEX["meas_vx_mps"]] = meas_vx
    o[OBS_INDEX["alarm"]] = float(alarm)
    dx, dy = waypoint[0] - x, waypoint[1] - y
    o[OBS_INDEX["waypoint_dx_m"]], o[OBS_INDEX["waypoint_dy_m"]] = c * dx + s * dy, -s * dx + c * dy
    o[OBS_INDEX["waypoint_distance_m"]] = math.hypot(dx, dy)
    if peer is not None:
        px, py, pyaw = peer
        ddx, ddy = px - x, py - y
        o[OBS_INDEX["peer_dx_m"]], o[OBS_INDEX["peer_dy_m"]] = c * ddx + s * ddy, -s * ddx + c * ddy
        o[OBS_INDEX["peer_cos_dyaw"]], o[OBS_INDEX["peer_sin_dyaw"]] = (
            math.cos(pyaw - yaw),
            math.sin(pyaw - yaw),
        )
        o[OBS_INDEX["peer_valid"]] = 1.0
    if target is not None:
        o[OBS_INDEX["target_dx_m"]], o[OBS_INDEX["target_dy_m"]] = target
        o[OBS_INDEX["target_valid"]] = 1.0
    o[OBS_INDEX["tow_latched"]] = float(latched)
    o[OBS_INDEX["tow_in_capture"]] = float(capture)
    o[OBS_INDEX["tow_tension"]] = tension
    return o


def view(**kwargs) -> RoverView:
    return RoverView.from_observation(observation(**kwargs), OBS_SIZE)


def flat_map(around=((0.0, 0.0),), obstacles=()) -> TeamMap:
    known = {"heights_m": np.zeros((1, 1)), "origin_m": (0.0, 0.0), "cell_m": 1.0, "obstacles": obstacles}
    return TeamMap.from_known_map(known, np.asarray(around), SPEC)


# -- decoding and the team's input checks -------------------------------------------------------------


def test_view_decodes_world_frame_peer_and_waypoint():
    v = view(pose=(1.0, 2.0, math.pi / 2), peer=(3.0, 2.0, 0.0), waypoint=(1.0, 5.0), role="rescuer")
    np.testing.assert_allclose(v.peer_pose, [3.0, 2.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(v.waypoint, [1.0, 5.0], atol=1e-5)
    assert v.role == "rescuer" and v.phase == "explore" and v.target is None
    assert set(ROLES) >= {v.role} and set(PHASES) >= {v.phase}


def test_team_rejects_bad_observations_naming_the_agent():
    team = ScriptedTeam(["rover_0", "rover_1"], SPEC, DOCKING, DT)
    good = {"rover_0": observation(), "rover_1": observation(pose=(0.0, 5.0, 0.0))}
    with pytest.raises(RuntimeError, match="reset"):
        team.act(good)
    team.reset(None)
    with pytest.raises(ValueError, match="rover_7"):
        team.act({"rover_7": observation()})
    with pytest.raises(ValueError, match=r"rover_1.*shape"):
        team.act({"rover_0": observation(), "rover_1": np.zeros(5)})
    bad = observation()
    bad[0] = np.nan
    with pytest.raises(ValueError, match=r"rover_0.*finite"):
        team.act({"rover_0": bad})
    with pytest.raises(ValueError, match="control_dt_s"):
        ScriptedTeam(["rover_0"], SPEC, DOCKING, 0.0)
    with pytest.raises(ValueError, match="distinct"):
        ScriptedTeam(["rover_0", "rover_0"], SPEC, DOCKING, DT)
    assert observation_size(5) == OBS_SIZE - 49 + 25


def test_team_acts_for_any_number_of_rovers_and_is_deterministic():
    agents = [f"rover_{i}" for i in range(4)]
    obs = {
        a: observation(pose=(0.0, 5.0 * i, -0.1 * i), waypoint=(4.0, 5.0 * i + 1.0))
        for i, a in enumerate(agents)
    }

    def run() -> list[np.ndarray]:
        team = ScriptedTeam(agents, SPEC, DOCKING, DT)
        team.reset(None)
        return [np.stack([team.act(obs)[a] for a in agents]) for _ in range(5)]

    first, second = run(), run()
    for a, b in zip(first, second, strict=True):
        np.testing.assert_array_equal(a, b)
        assert a.dtype == np.float32 and a.shape == (4, 3) and np.all(np.abs(a) <= 1.0)
    # Every rover drives towards its waypoint, which lies ahead and to its left.
    assert np.all(first[-1][:, 0] > 0) and np.all(first[-1][:, 1] > 0)


# -- behaviours on hand-made observations ----------------------------------------------------------------


def test_explorer_follows_the_leg_then_backs_off_when_stalled():
    recovery = StallRecoveryConfig(stall_time_s=1.0, backoff_time_s=0.5)
    explorer = ExplorerPolicy(SPEC, ExplorerConfig(recovery=recovery))
    moving = explorer.act(view(waypoint=(5.0, -1.0), meas_vx=0.25), DT)
    assert moving[0] > 0.5 and moving[1] < 0  # forward, turning right towards the waypoint
    actions = [explorer.act(view(waypoint=(5.0, -1.0), meas_vx=0.0), DT) for _ in range(12)]
    assert any(a[0] < 0 for a in actions), "a stalled explorer never backed off"
    assert "stall" in explorer.events or any(a[0] < 0 for a in actions[-3:])


def test_victim_stops_waits_and_drives_with_the_line():
    victim = VictimPolicy(SPEC, {"front": 0.42, "rear": -0.42}, VictimConfig(rock_cycles=1, rock_pulse_s=0.3))
    first = victim.act(view(role="victim", phase="sos_sent", alarm=True), DT)
    assert first[0] == 0.0 and victim.stage == "stop"
    rocked = [victim.act(view(role="victim", phase="sos_sent"), DT)[0] for _ in range(20)]
    assert min(rocked) < 0 < max(rocked) and rocked[-1] == 0.0 and victim.stage == "wait"
    # Latched with the claw 15 cm behind the rear hook: no pull yet, then the line takes the load.
    slack = victim.act(view(role="victim", phase="docked", latched=True, target=(-0.15, 0.0)), DT)
    assert slack[0] == 0.0
    pulled = victim.act(
        view(role="victim", phase="towing", latched=True, target=(-0.15, 0.0), tension=0.3), DT
    )
    assert pulled[0] < 0 and victim.tow_gear == -1
    assert abs(pulled[0]) * SPEC.max_speed_mps < 0.2  # slower than the rescuer tows
    freed_latched = victim.act(view(role="victim", phase="freed", latched=True, target=(-0.2, 0.0)), DT)
    assert freed_latched[0] < 0  # still driving with the line until the rescuer lets go
    freed = victim.act(view(role="victim", phase="freed"), DT)
    assert freed[0] == 0.0 and victim.stage == "freed"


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


def test_team_map_blocks_polygon_footprints_not_their_circles():
    class Trap:
        kind, blocking, center_m, radius_m = "sand_trap", True, (0.0, 0.0), 2.0
        footprint_m = ((-1.0, -0.5), (1.0, -0.5), (1.0, 0.5), (-1.0, 0.5))

    team_map = flat_map(around=((0.0, 0.0),), obstacles=(Trap(),))
    assert team_map.blocked_at(np.array([0.9, 0.4])) and not team_map.blocked_at(np.array([0.0, 1.2]))
    assert team_map.blocked_at(np.array([100.0, 0.0]))  # off the map
    mask = polygon_mask(team_map.grid, Trap.footprint_m)
    assert mask.sum() * team_map.grid.cell_m**2 == pytest.approx(2.0, rel=0.15)
    with pytest.raises(ValueError, match="polygon"):
        polygon_mask(team_map.grid, [(0, 0), (1, 1)])


# -- whole missions -------------------------------------------------------------------------------------


def mission(**overrides):
    """A mission env for the team tests: the defaults on the fast preset, rover_1 the victim."""
    import rescue_env

    config = {"fidelity": "fast", "victim": "rover_1"}
    config.update(overrides)
    return rescue_env.parallel_env(**config)


@pytest.mark.parametrize("seed", [0, pytest.param(1, marks=pytest.mark.slow)])
@pytest.mark.parametrize("scenario", ["high_centered", "jiggling"])
def test_scripted_team_rescues_the_victim(scenario, seed):
    env = mission(scenario=scenario)
    team = ScriptedTeam.for_env(env)
    record = run_episode(env, team, seed, record_truth=False)
    env.close()
    summary = summarize(record)
    events = {(e["agent"], e["event"]) for e in summary["events"]}
    assert summary["success"], (summary["failure_reason"], summary["events"])
    for event in ("sos_sent", "latched", "towing", "freed", "released", "resumed", "done"):
        assert ("rover_1", event) in events, event
    assert ("rover_0", "sos_received") in events and summary["towed"]
    assert summary["false_sos"] == 0
    assert 0.0 <= summary["detection_delay_s"] < 10.0
    assert (
        summary["entrapped_t_s"]
        < summary["alarm_t_s"] + 1e-9
        < summary["entrapped_t_s"] + summary["time_to_free_s"]
    )


def test_a_line_too_weak_to_pull_ends_in_failure_with_its_reason():
    from rescue_env.sim.tow_line import TowConfig

    env = mission(scenario="high_centered", tow=TowConfig(breaking_force_n=8.0, spare_lines=0))
    team = ScriptedTeam.for_env(env)
    record = run_episode(env, team, 0, record_truth=False)
    env.close()
    summary = summarize(record)
    assert not summary["success"] and record.terminated
    assert summary["failure_reason"].startswith("line_broken") and "rover_1" in summary["failure_reason"]
    kinds = [e["event"] for e in summary["events"]]
    assert kinds.index("latched") < kinds.index("line_broken") < kinds.index("failed")
    assert "freed" not in kinds


def test_with_three_rovers_the_nearest_answers_and_the_third_explores_on():
    env = mission(scenario="high_centered", num_rovers=3, victim="rover_2")
    team = ScriptedTeam.for_env(env)
    record = run_episode(env, team, 2, record_truth=False)
    env.close()
    summary = summarize(record)
    assert summary["success"], summary["failure_reason"]
    # Lanes are 5 m apart: rover_1 is next to the victim's lane, rover_0 two lanes away.
    assert summary["rescuer"] == "rover_1"
    roles_of_rover_0 = {roles[0] for roles in record.role}
    assert roles_of_rover_0 == {"explorer"}
