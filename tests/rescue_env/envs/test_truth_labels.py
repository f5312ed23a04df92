"""The mission's two labels on a whole rescue: the physical one covers the wait, the tow clears it."""

from __future__ import annotations

import numpy as np
import pytest

import rescue_env
from agents.scripted.behaviours.team import ScriptedTeam
from agents.scripted.episode import run_episode


@pytest.fixture(scope="module")
def rescue():
    """The scripted rescue of a high-centred victim, with both labels of every agent at every step."""
    env = rescue_env.parallel_env(scenario="high_centered", fidelity="fast")
    team = ScriptedTeam.for_env(env)
    labels = []
    original = env.step

    def step(actions):
        out = original(actions)
        labels.append(
            {a: (info["t_s"], info["entrapped_truth"], info["stuck_truth"]) for a, info in out[4].items()}
        )
        return out

    env.step = step
    record = run_episode(env, team, seed=0, record_truth=False)
    env.close()
    return record, labels


def _series(labels, agent):
    rows = np.array([row[agent] for row in labels if agent in row], dtype=float)
    return rows[:, 0], rows[:, 1].astype(bool), rows[:, 2].astype(bool)


def _event(record, agent, name):
    return min(e["t"] for e in record.events if e["agent"] == agent and e["event"] == name)


@pytest.mark.slow
def test_the_victim_is_stuck_from_its_entrapment_until_the_tow_moves_it(rescue):
    record, labels = rescue
    victim = record.victim
    t, formal, stuck = _series(labels, victim)
    entrapped, latched, freed = (_event(record, victim, e) for e in ("entrapped", "latched", "freed"))
    # Stuck throughout the wait, wheels stopped, where the formal criterion is False.
    waiting = (t > entrapped + 1.0) & (t <= latched)
    assert stuck[waiting].all() and not formal[waiting].any()
    # Once the tow drags it, the label clears within a second and stays clear.
    assert not stuck[t >= freed].any()
    onset = t[stuck][0]
    first_free = t[(t > onset) & ~stuck][0]
    assert latched < first_free <= freed
    # The label starts within a window of the mission's entrapment (a formal-criterion event).
    assert abs(onset - entrapped) <= 1.0
    assert stuck.sum() > 5 * formal.sum()


@pytest.mark.slow
def test_the_rescuer_is_never_stuck(rescue):
    record, labels = rescue
    rescuer = next(a for a in record.agents if a != record.victim)
    assert not _series(labels, rescuer)[2].any()
