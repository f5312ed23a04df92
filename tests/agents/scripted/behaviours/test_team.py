"""The scripted rescue team: its inputs, the switch between behaviours, then whole missions in PyBullet."""

from __future__ import annotations

import numpy as np
import pytest

from agents.scripted.behaviours.team import ScriptedTeam, TeamConfig
from agents.scripted.control.docking import DockingConfig
from agents.scripted.episode import run_episode, summarize
from rescue_env.mission.geometry import RoverSpec
from rescue_env.mission.observation import OBS_SIZE
from rescue_env.mission.rover_view import observation_size
from tests.rescue_env.mission.test_rover_view import observation

SPEC = RoverSpec()
DOCKING = {
    "front": DockingConfig(rescuer_tow_offset_m=-0.42, victim_tow_offset_m=0.42),
    "rear": DockingConfig(rescuer_tow_offset_m=-0.42, victim_tow_offset_m=-0.42),
}
DT = 0.1


# -- the team's input checks -------------------------------------------------------------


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
    with pytest.raises(ValueError, match="mapping"):
        team.act([observation()])
    with pytest.raises(ValueError, match=r"TeamConfig\.planner"):
        TeamConfig(planner=None)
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


# -- switching behaviours ----------------------------------------------------------------------------


def test_a_controller_switches_behaviour_with_the_role_its_observation_shows():
    team = ScriptedTeam(["rover_0", "rover_1"], SPEC, DOCKING, DT)
    team.reset(None)
    lanes = {"rover_0": observation(), "rover_1": observation(pose=(0.0, 5.0, 0.0), waypoint=(5.0, 5.0))}
    team.act(lanes)
    assert team.behaviour("rover_0") == "explorer/legs" and team.events == []
    sos = {
        "rover_0": observation(
            role="rescuer", phase="approaching", peer=(3.0, 5.0, 0.0), waypoint=(2.0, 5.0)
        ),
        "rover_1": observation(pose=(3.0, 5.0, 0.0), role="victim", phase="sos_sent", alarm=True),
    }
    actions = team.act(sos)
    assert ("rover_0", "role:rescuer") in team.events and ("rover_1", "role:victim") in team.events
    assert team.behaviour("rover_0").startswith("rescuer/") and team.behaviour("rover_1") == "victim/stop"
    assert not actions["rover_1"].any()
    # The rescue is over: the victim moves on in the direction it was towed (back, by default).
    after = {
        "rover_0": observation(phase="resumed", peer=(3.0, 5.0, 0.0)),
        "rover_1": observation(
            pose=(3.0, 5.0, 0.0), phase="resumed", peer=(0.0, 0.0, 0.0), waypoint=(9.0, 5.0)
        ),
    }
    actions = team.act(after)
    assert team.behaviour("rover_1") == "explorer/exit" and actions["rover_1"][0] < 0
    assert team.behaviour("rover_0") == "explorer/separate"
    done = {a: observation(phase="done") for a in after}
    assert not np.any(np.stack(list(team.act(done).values())))
    with pytest.raises(ValueError, match="rover_5"):
        team.behaviour("rover_5")


def test_a_custom_rescuer_drives_until_the_latch_then_the_scripted_one_tows():
    calls = []

    class Learned:
        def reset(self) -> None:
            calls.append("reset")

        def act(self, obs: np.ndarray) -> np.ndarray:
            calls.append("act")
            return np.array([0.5, -0.5, 0.0])

    team = ScriptedTeam(["rover_0", "rover_1"], SPEC, DOCKING, DT, rescuer_factory=lambda agent: Learned())
    team.reset(None)
    rescuer = dict(role="rescuer", peer=(3.0, 0.0, 0.0), waypoint=(2.0, 0.0))
    victim = observation(pose=(3.0, 0.0, 0.0), role="victim", phase="sos_sent")
    out = team.act({"rover_0": observation(phase="approaching", **rescuer), "rover_1": victim})
    assert calls == ["reset", "act"] and out["rover_0"].tolist() == [0.5, -0.5, 0.0]
    assert out["rover_0"].dtype == np.float32 and team.behaviour("rover_0") == "rescuer/learned"
    out = team.act({"rover_0": observation(phase="towing", latched=True, **rescuer), "rover_1": victim})
    assert calls == ["reset", "act"] and team.controllers["rover_0"].rescuer.stage == "tow"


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
