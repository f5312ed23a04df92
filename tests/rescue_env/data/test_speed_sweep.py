"""Speed sweeps: the faster rover, the cache, the relative labels and the fit on recordings."""

from __future__ import annotations

import numpy as np
import pytest

from rescue_env.data.speed_sweep import (
    FAST_ROVER,
    SweepCase,
    fit_speed_logs,
    record_case,
    recording_config_for,
    speed_class_labels,
    sweep_cases,
)
from rescue_env.sim.rover_config import RoverConfig


def test_only_speeds_above_the_default_rovers_top_speed_get_the_faster_rover():
    assert recording_config_for(0.3).rover == RoverConfig()
    assert recording_config_for(0.5).rover == FAST_ROVER
    assert RoverConfig().max_speed_mps == 0.30 < FAST_ROVER.max_speed_mps


@pytest.mark.parametrize("reverse", [False, True])
def test_the_faster_rover_drives_at_half_a_metre_per_second_both_ways(reverse):
    # A straight drive towards the ridge, which the rover does not reach in 2.5 s.
    log = record_case(SweepCase("high_centered", 3, 0.5, reverse, 2.5))
    window = (log.t > 1.5) & (log.t < 2.5)
    forward = float(np.median(log.v_true[window, 0]))
    assert forward == pytest.approx(-0.5 if reverse else 0.5, rel=0.1)


def test_a_cached_recording_reads_back_equal(tmp_path):
    case = SweepCase("high_centered", 1000, 0.25, True, 2.0)
    first = record_case(case, tmp_path)
    files = list(tmp_path.glob("*.npz"))
    assert len(files) == 1 and "high_centered-s1000-0.25mps-rev-2s-" in files[0].name
    assert record_case(case, tmp_path) == first


def test_sweep_cases_cover_every_scenario_speed_direction_and_seed():
    cases = sweep_cases([0, 1], (0.05, 0.5))
    assert len(cases) == 4 * 2 * 2 * 2
    assert {c.duration_s for c in cases if c.nominal} == {60.0}
    assert {c.duration_s for c in cases if not c.nominal} == {None}
    with pytest.raises(ValueError, match="scenario"):
        SweepCase("moon", 0, 0.1)


def test_relative_labels_call_a_slow_stuck_rover_diverged_and_stopped():
    # Onto the ridge at 0.05 m/s: physically stuck at the end; the paper's criterion never says so.
    log = record_case(SweepCase("high_centered", 1, 0.05, False, 60.0))
    diverged, moving = speed_class_labels(log)
    tail = log.t > log.t[-1] - 2.0
    assert (diverged[tail] == 1).mean() > 0.9 and (moving[tail] == 0).mean() > 0.9
    assert not log.entrapped_truth.any()
    report = fit_speed_logs([log, record_case(SweepCase("flat", 1, 0.05, False, 20.0))])
    assert report.n_diverged > 0 and report.model.diverged.mean_slope > 0.5
