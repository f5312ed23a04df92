"""The physical stuck label: its progress window, and its verdict on real rovers in PyBullet."""

from __future__ import annotations

import numpy as np
import pytest

from rescue_env.data.recording import RecordingConfig, ScenarioSimulation
from rescue_env.data.scenarios import make_scenario
from rescue_env.sim.stuck_truth import Hold, StuckTruth, StuckTruthConfig, holds, trap_floor_ids
from tests.rescue_env.data.scenario_logs import recorded

CONFIG = StuckTruthConfig()


# --------------------------------------------------------------------------- the rule alone


def test_a_held_rover_is_stuck_only_while_its_body_makes_no_progress():
    truth = StuckTruth(2, CONFIG)
    held = np.array([True, True])
    # Rover 0 stays put; rover 1 creeps at 0.03 m/s, above the default 0.004 m per 0.2 s.
    for k in range(20):
        t = 0.1 * k
        label = truth.update(t, [[1.0, 2.0], [0.03 * t, 0.0]], held)
        assert label[0]
        # Young episodes measure from the first sample, which is less than a window back.
        assert label[1] == (0.03 * t < CONFIG.min_progress_m)
    # Dragged by a tow at 0.15 m/s, rover 0 is free from the second sample on.
    assert truth.update(2.0, [[1.015, 2.0], [0.06, 0.0]], held).tolist() == [False, False]


def test_the_window_reaches_back_a_whole_window_and_no_further():
    truth = StuckTruth(1, StuckTruthConfig(progress_window_s=0.5, min_progress_m=0.01))
    # 0.0021 m per 0.1 s: 0.0105 m over 0.5 s, and 0.0084 m over 0.4 s.
    labels = [bool(truth.update(0.1 * k, [[0.0021 * k, 0.0]], [True])[0]) for k in range(12)]
    assert all(labels[:5]) and not any(labels[5:])


def test_nothing_holding_means_not_stuck_even_at_rest():
    truth = StuckTruth(1)
    for k in range(10):
        assert not truth.update(0.1 * k, [[0.0, 0.0, 0.1]], [Hold.NONE])[0]
    assert truth.update(1.0, [[0.0, 0.0, 0.1]], [Hold.HIGH_CENTRED])[0]


def test_bad_inputs_are_refused_naming_them():
    truth = StuckTruth(2)
    with pytest.raises(ValueError, match="position_m must have shape \\(2, 2 or 3\\)"):
        truth.update(0.0, [[0.0, 0.0]], [True, True])
    with pytest.raises(ValueError, match="held must have shape"):
        truth.update(0.0, [[0.0, 0.0], [1.0, 1.0]], [True])
    truth.update(0.0, [[0.0, 0.0], [1.0, 1.0]], [True, False])
    with pytest.raises(ValueError, match="t_s must increase"):
        truth.update(0.0, [[0.0, 0.0], [1.0, 1.0]], [True, False])
    with pytest.raises(ValueError, match="position_m must be finite"):
        truth.update(0.1, [[np.nan, 0.0], [1.0, 1.0]], [True, False])
    with pytest.raises(ValueError, match="min_belly_load_fraction"):
        StuckTruthConfig(min_belly_load_fraction=1.5)
    with pytest.raises(ValueError, match="progress_window_s"):
        StuckTruthConfig(progress_window_s=0.0)
    with pytest.raises(ValueError, match="n_rovers"):
        StuckTruth(0)


def test_only_a_sand_trap_has_a_floor_that_holds():
    sand = make_scenario("jiggling", 0).hazard
    ridge = make_scenario("high_centered", 0).hazard
    assert trap_floor_ids((sand,), (7,)) == {7} and trap_floor_ids((ridge, sand), (3, 8)) == {8}
    assert trap_floor_ids((ridge,), (7,)) == frozenset() and trap_floor_ids((), ()) == frozenset()
    with pytest.raises(ValueError, match="1 hazards but 2 body ids"):
        trap_floor_ids((sand,), (7, 8))


# --------------------------------------------------------------------------- rovers in PyBullet


def test_a_rover_driving_on_flat_ground_is_never_stuck():
    log = recorded("flat", 0)
    assert not log.stuck_truth.any()


def test_a_high_centred_rover_is_stuck_with_its_wheels_spinning():
    log = recorded("high_centered", 0)
    end = log.t > log.t[-1] - 2.0
    assert log.stuck_truth[end].all() and log.entrapped_truth[end].mean() > 0.9
    onset = log.t[np.argmax(log.stuck_truth)]
    # The label starts once the body has stood still for the window, and does not flicker.
    assert np.flatnonzero(np.diff(log.stuck_truth.astype(int))).size == 1
    assert onset - log.t[np.argmax(log.entrapped_truth)] < CONFIG.progress_window_s + 0.1


def test_a_rover_in_the_sand_hollow_is_stuck_while_it_jiggles():
    log = recorded("jiggling", 0)
    end = log.t > log.t[-1] - 5.0
    assert log.stuck_truth[end].all()
    assert np.linalg.norm(log.v_true[end], axis=1).max() > 0.02  # the jiggle the window ignores


def waiting_run(scenario: str, drive_s: float, wait_s: float):
    """Drive ``scenario``'s profile for ``drive_s``, then stop the wheels for ``wait_s``."""
    with ScenarioSimulation(1, RecordingConfig()) as sim:
        sim.reset(make_scenario(scenario, 0))
        sim.run(drive_s)
        for _ in range(round(wait_s * sim.config.control_rate_hz)):
            sim.step([[0.0, 0.0]])
        floors = trap_floor_ids(sim.world.hazards, sim.world.hazard_body_ids)
        return sim.log(0), holds(sim.rovers[0], floors, sim.config.stuck)


@pytest.mark.parametrize(
    ("scenario", "drive_s", "hold"),
    [("high_centered", 10.0, Hold.HIGH_CENTRED), ("jiggling", 14.0, Hold.SAND_HOLLOW)],
)
def test_a_trapped_rover_that_stops_its_wheels_to_wait_stays_stuck(scenario, drive_s, hold):
    log, last_hold = waiting_run(scenario, drive_s, wait_s=3.0)
    waiting = log.t > drive_s + 0.5
    assert last_hold == hold
    stopped = log.t > drive_s + 1.0
    assert not log.throttle[stopped].any() and np.abs(log.wheel_speed[stopped]).mean() < 0.05
    assert log.stuck_truth[waiting].all()
    assert not log.entrapped_truth[log.t > drive_s + 1.0].any()  # the formal criterion is blind there


def test_a_rover_stopped_on_open_ground_is_not_stuck():
    log, last_hold = waiting_run("flat", 3.0, wait_s=2.0)
    assert last_hold == Hold.NONE and not log.stuck_truth.any()
