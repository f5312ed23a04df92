"""Streams on one grid: rates, gaps, out-of-order and duplicate stamps, clocks that do not overlap."""

from __future__ import annotations

import numpy as np
import pytest

from rescue_env.data.bags.resample import AlignmentConfig, Stream, align, clean_stream

MS = 1_000_000


def test_out_of_order_and_duplicate_stamps_are_sorted_counted_and_the_last_kept():
    stream = Stream("odom:/o", np.array([0, 20, 10, 30, 30]) * MS, np.array([0.0, 2.0, 1.0, 3.0, 4.0]))
    clean = clean_stream(stream)
    assert clean.t_ns.tolist() == [0, 10 * MS, 20 * MS, 30 * MS]
    assert clean.values[:, 0].tolist() == [0.0, 1.0, 2.0, 4.0]
    assert (clean.out_of_order, clean.duplicates) == (1, 1)


def test_streams_of_different_rates_meet_on_the_detector_grid():
    fast = Stream("a", np.arange(0, 1001, 5) * MS, np.arange(0, 1001, 5) / 1000.0)  # 200 Hz ramp
    slow = Stream("b", np.arange(3, 1000, 20) * MS, np.full(50, 7.0))  # 50 Hz, starts later
    grid, (a, b) = align([fast, slow], AlignmentConfig(rate_hz=100.0))
    assert grid[0] == 3 * MS and grid[-1] <= 983 * MS and np.all(np.diff(grid) == 10 * MS)
    np.testing.assert_allclose(a.values[:, 0], grid / 1e9)  # a ramp interpolates exactly
    assert (b.values == 7.0).all()
    assert a.n_gaps == b.n_gaps == 0 and not a.in_gap.any()


def test_a_grid_on_the_stamps_reproduces_the_values_exactly():
    rng = np.random.default_rng(1)
    t = 1_700_000_000 * 10**9 + np.arange(500) * 10 * MS  # an epoch clock
    values = rng.normal(size=(500, 6))
    grid, (aligned,) = align([Stream("s", t, values)], AlignmentConfig(rate_hz=100.0))
    assert np.array_equal(grid, t) and np.array_equal(aligned.values, values)


def test_values_are_held_across_a_gap_and_the_samples_flagged():
    t = np.concatenate([np.arange(0, 500, 10), np.arange(900, 1500, 10)]) * MS
    values = t / 1e9
    grid, (aligned,) = align([Stream("odom:/o", t, values)], AlignmentConfig(rate_hz=100.0, max_gap_s=0.25))
    inside = (grid > 490 * MS) & (grid < 900 * MS)
    assert np.array_equal(aligned.in_gap, inside)
    assert (aligned.values[inside, 0] == 0.49).all()
    assert aligned.n_gaps == 1 and aligned.longest_gap_s == pytest.approx(0.41)
    report = aligned.report()
    assert report["n_gaps"] == 1 and report["grid_samples_in_gaps"] == int(inside.sum())


def test_a_pose_is_interpolated_through_a_gap_rather_than_held():
    t = np.array([0, 100, 1000, 1100]) * MS
    stream = Stream("pose:/p", t, t / 1e9, hold_gaps=False)
    grid, (aligned,) = align([stream], AlignmentConfig(rate_hz=100.0, max_gap_s=0.25))
    np.testing.assert_allclose(aligned.values[:, 0], grid / 1e9)
    assert aligned.in_gap.sum() == 89


def test_streams_on_different_clocks_are_an_error_naming_them():
    a = Stream("odom:/wheel/odom", np.arange(100) * 10 * MS, np.zeros(100))
    b = Stream("pose:/mocap/pose", 10**18 + np.arange(100) * 10 * MS, np.zeros(100))
    with pytest.raises(ValueError, match=r"do not overlap.*odom:/wheel/odom.*pose:/mocap/pose.*clock=bag"):
        align([a, b], AlignmentConfig())


def test_an_empty_stream_and_bad_settings_are_errors():
    with pytest.raises(ValueError, match="odom:/o: no messages"):
        align([Stream("odom:/o", np.zeros(0, dtype=np.int64), np.zeros((0, 6)))], AlignmentConfig())
    with pytest.raises(ValueError, match="rate_hz"):
        AlignmentConfig(rate_hz=0.0)
    with pytest.raises(ValueError, match="max_gap_s"):
        AlignmentConfig(max_gap_s=float("nan"))
