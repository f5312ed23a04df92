"""Dubins paths: the shortest forward paths between poses at a bounded curvature, and their lengths."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rescue_env.mission.dubins import dubins_length_m, dubins_paths
from rescue_env.mission.geometry import integrate_arc, world_to_body


def drive(start: np.ndarray, segments) -> np.ndarray:
    pose = np.asarray(start, dtype=float)
    for k, length in segments:
        pose = integrate_arc(pose, k, length)
    return pose


poses = st.tuples(
    st.floats(-6, 6, allow_nan=False), st.floats(-6, 6, allow_nan=False), st.floats(-math.pi, math.pi)
)


@settings(max_examples=150, deadline=None)
@given(start=poses, goal=poses, radius=st.floats(0.5, 2.0))
def test_dubins_paths_end_on_the_goal_and_lengths_agree(start, goal, radius):
    start, goal = np.array(start), np.array(goal)
    paths = dubins_paths(start, goal, radius)
    assert paths, "a Dubins path always exists"
    lengths = [length for length, _ in paths]
    assert lengths == sorted(lengths)
    length, segments = paths[0]
    pose = start
    for k, seg in segments:
        assert abs(k) <= 1 / radius + 1e-12 and seg > 0
        pose = integrate_arc(pose, k, seg)
    assert np.hypot(*(pose[:2] - goal[:2])) < 1e-6
    assert abs(math.remainder(pose[2] - goal[2], 2 * math.pi)) < 1e-6
    # A Dubins path is never shorter than the straight line between the poses.
    assert length >= np.hypot(*(goal[:2] - start[:2])) - 1e-9
    rel = np.array([*world_to_body(goal, start[:2]), start[2] - goal[2]])
    # The vectorised closed forms and the verified paths take different float routes (a frame change,
    # acos near +-1 in the CCC words): equal to a relative 1e-9 of lengths up to ~30 m.
    assert dubins_length_m(rel, radius) == pytest.approx(length, rel=1e-9, abs=1e-9)


def test_a_goal_straight_ahead_is_one_straight_segment():
    (length, segments), *_ = dubins_paths(
        np.array([0.0, 0.0, 0.5]), np.array([3 * math.cos(0.5), 3 * math.sin(0.5), 0.5]), 1.0
    )
    assert length == pytest.approx(3.0)
    assert segments == [(0.0, pytest.approx(3.0))]


def test_turning_round_onto_the_parallel_lane_is_a_half_circle():
    radius = 1.5
    (length, segments), *_ = dubins_paths(np.zeros(3), np.array([0.0, 2 * radius, math.pi]), radius)
    assert length == pytest.approx(math.pi * radius)
    assert [k for k, _ in segments] == [pytest.approx(1 / radius)]
    rel = np.array([*world_to_body(np.array([0.0, 2 * radius, math.pi]), np.zeros(2)), -math.pi])
    assert dubins_length_m(rel, radius) == pytest.approx(math.pi * radius)


def test_paths_are_forward_sorted_and_limited():
    start, goal = np.array([0.0, 0.0, 0.0]), np.array([1.0, -0.5, 2.0])
    every = dubins_paths(start, goal, 1.0)
    assert 1 <= len(every) <= 6
    assert [length for length, _ in every] == sorted(length for length, _ in every)
    assert all(seg > 0 for _, segments in every for _, seg in segments)
    for _, segments in every:
        end = drive(start, segments)
        assert end[:2] == pytest.approx(goal[:2], abs=1e-6)
    assert dubins_paths(start, goal, 1.0, max_paths=1) == every[:1]
    with pytest.raises(ValueError, match="turn_radius_m"):
        dubins_paths(start, goal, 0.0)


def test_lengths_are_vectorised_over_start_poses():
    starts = np.array([[[-2.0, 0.0, 0.0], [-2.0, 1.0, 0.5]], [[0.0, 0.0, 0.0], [3.0, -1.0, -2.0]]])
    lengths = dubins_length_m(starts, 1.2)
    assert lengths.shape == (2, 2)
    assert lengths[0, 0] == pytest.approx(2.0) and lengths[1, 0] == 0.0
    for index in np.ndindex(2, 2):
        goal_frame_start = starts[index]
        (expected, _), *_ = dubins_paths(goal_frame_start, np.zeros(3), 1.2)
        assert lengths[index] == pytest.approx(expected, abs=1e-9)
