"""Running one episode and scoring it: the record, the SOS bookkeeping and the summary's definitions."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from agents.scripted.episode import EpisodeRecord, first_event, run_episode, summarize, victim_episodes
from tests.rescue_env.mission.test_rover_view import observation

AGENTS = ("rover_0", "rover_1")


def record(steps, hazard_xy=(5.0, 0.0), **kwargs) -> EpisodeRecord:
    """A record of ``steps``: (t, roles, truth, victim x, events as (agent, event)) per control step."""
    rec = EpisodeRecord(AGENTS, 0, "high_centered", "rover_1", hazard_xy, 0.6, **kwargs)
    for t, roles, truth, x, events in steps:
        rec.t_s.append(t)
        rec.role.append(roles)
        rec.phase.append(tuple("explore" if r == "explorer" else "sos_sent" for r in roles))
        rec.truth.append(np.array(truth))
        rec.true_pose.append(np.array([[0.0, 5.0, 0.0], [x, 0.0, 0.0]]))
        rec.events += [{"t": t, "agent": a, "event": e, "source": "env"} for a, e in events]
    return rec


E, V, R = "explorer", "victim", "rescuer"


def test_a_real_rescue_is_timed_from_the_entrapment_onset():
    rec = record(
        [
            (1.0, (E, E), (False, False), 4.0, []),
            (2.0, (E, E), (False, True), 5.0, [("rover_1", "entrapped")]),
            (3.0, (E, V), (False, True), 5.0, [("rover_1", "sos_sent"), ("rover_0", "sos_received")]),
            (9.0, (R, V), (False, False), 5.0, [("rover_1", "latched"), ("rover_1", "collision")]),
            (12.0, (E, E), (False, False), 6.0, [("rover_1", "freed"), ("rover_1", "done")]),
        ],
        terminated=True,
    )
    rec.phase[-1] = ("done", "done")
    summary = summarize(rec)
    assert summary["success"] and summary["rescuer"] == "rover_0" and summary["towed"]
    assert (summary["entrapped_t_s"], summary["alarm_t_s"]) == (2.0, 3.0)
    assert summary["detection_delay_s"] == pytest.approx(1.0)
    assert summary["time_to_free_s"] == pytest.approx(10.0) and summary["sos_to_free_s"] == pytest.approx(9.0)
    assert summary["false_sos"] == 0 and not summary["alarm_before_criterion"]
    assert "collision" not in [e["event"] for e in summary["events"]], "collisions are left off the timeline"
    assert first_event(rec, "rover_1", "freed") == 12.0 and first_event(rec, "rover_1", "freed", 13.0) is None


def test_an_sos_away_from_the_hazard_without_the_criterion_is_false():
    rec = record(
        [
            (1.0, (E, E), (False, False), 1.0, []),
            (2.0, (E, V), (False, False), 1.0, [("rover_1", "sos_sent")]),
            (3.0, (E, E), (False, False), 1.0, []),
        ],
        truncated=True,
    )
    (episode,) = victim_episodes(rec)
    assert not episode["real"] and episode["onset_t_s"] is None
    summary = summarize(rec)
    assert summary["false_sos"] == 1 and not summary["success"] and summary["detection_delay_s"] is None


def test_an_alarm_on_the_hazard_before_the_criterion_counts_from_the_alarm():
    rec = record([(1.0, (E, E), (False, False), 4.9, []), (2.0, (E, V), (False, False), 5.2, [])])
    (episode,) = victim_episodes(rec)
    assert episode["real"] and episode["alarm_before_criterion"] and episode["onset_t_s"] == 2.0
    summary = summarize(rec)
    assert summary["alarm_before_criterion"] and summary["detection_delay_s"] == 0.0


def test_the_criterion_within_the_window_sets_the_onset_without_an_entrapped_event():
    steps = [(t, (E, E), (False, t >= 7.0), 2.0, []) for t in range(1, 10)]
    steps.append((10.0, (E, V), (False, True), 2.0, []))
    (episode,) = victim_episodes(record(steps, hazard_xy=None))
    assert episode["real"] and episode["onset_t_s"] == 7.0
    (late,) = victim_episodes(record(steps, hazard_xy=None), truth_window_s=1.0)
    assert late["onset_t_s"] == 9.0


class FakeEnv:
    """The parts of a mission env that :func:`run_episode` reads, for a mission that lasts ``steps``."""

    def __init__(self, steps: int) -> None:
        self.unwrapped = self
        self.possible_agents = list(AGENTS)
        self.agents: list[str] = []
        self.steps = steps
        self.layout = SimpleNamespace(
            scenario="high_centered", victim="rover_1", hazard=None, victims=("rover_1",), hazards=()
        )
        self.rovers = [SimpleNamespace(read_base=lambda: ((1.0, 2.0, 0.1), (0.0, 0.0, 0.0, 1.0)))] * 2
        self.actions: list[dict] = []

    def known_map(self) -> dict:
        return {"obstacles": ()}

    def tow_segments(self) -> list:
        return [((0.0, 0.0, 0.1), (1.0, 0.0, 0.1), 0.0)]

    def _answer(self, t: float, done: bool):
        obs = {a: observation(pose=(t, 0.0, 0.0)) for a in AGENTS}
        info = {"t_s": t, "alarm": False, "entrapped_truth": False, "tow_force_n": 0.0}
        info |= {"phase": "done" if done else "explore", "role": "explorer", "failure_reason": None}
        infos = {a: dict(info, events=["done"] if done and a == "rover_1" else []) for a in AGENTS}
        return obs, infos

    def reset(self, seed=None, options=None):
        self.agents = list(AGENTS)
        return self._answer(0.0, False)

    def step(self, actions):
        self.actions.append(actions)
        t = 0.1 * len(self.actions)
        done = len(self.actions) == self.steps
        obs, infos = self._answer(t, done)
        if done:
            self.agents = []
        return obs, {a: 0.0 for a in AGENTS}, {a: done for a in AGENTS}, {a: False for a in AGENTS}, infos


class FakeTeam:
    def __init__(self) -> None:
        self.events: list[tuple[str, str]] = []
        self.known_map = None

    def reset(self, known_map) -> None:
        self.known_map = known_map

    def act(self, observations):
        self.events = [("rover_0", "docked"), ("rover_0", "planned")]
        return {a: np.zeros(3, dtype=np.float32) for a in observations}


def test_run_episode_records_every_step_and_the_team_s_docking_reports():
    env, team, frames = FakeEnv(steps=4), FakeTeam(), []
    rec = run_episode(env, team, seed=3, on_step=lambda _env, step: frames.append(step))
    assert frames == [0, 1, 2, 3, 4] and team.known_map == {"obstacles": ()}
    assert rec.terminated and not rec.truncated and rec.failure_reason is None
    assert rec.t_s == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4])
    assert rec.series("est_pose").shape == (5, 2, 3) and rec.series("true_pose")[0, 0, 2] == 0.0
    np.testing.assert_allclose(rec.series("est_pose")[-1, :, 0], 0.4, atol=1e-6)
    sources = {(e["event"], e["source"]) for e in rec.events}
    assert ("docked", "team") in sources and ("done", "env") in sources and ("planned", "team") not in sources
    assert len(rec.tow_segments) == 4
    summary = summarize(rec)
    assert summary["success"] and summary["sim_time_s"] == pytest.approx(0.4)


def test_run_episode_stops_early_at_max_steps():
    env = FakeEnv(steps=10)
    rec = run_episode(env, FakeTeam(), seed=None, max_steps=2, record_truth=False)
    assert len(env.actions) == 2 and len(rec.t_s) == 3
    assert not rec.terminated and not rec.truncated and rec.tow_segments == []
    assert not math.isnan(rec.series("p")[0, 0, 0])
