"""Paths: poses sampled exactly on constant-curvature segments, with their gears, cusps and lengths."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.scripted.control.path import Path


def test_segments_are_sampled_on_the_arcs_with_their_gear_and_curvature():
    path = Path.from_segments([0.0, 0.0, 0.0], [(0.0, 1.0), (0.5, math.pi), (0.0, -0.55)], spacing_m=0.1)
    steps = np.hypot(*np.diff(path.poses[:, :2], axis=0).T)
    assert steps.max() <= 0.1 + 1e-9
    # The straight, then a quarter circle of radius 2 to the left, then 0.55 m back.
    corner = path.poses[np.flatnonzero(path.directions == 1)[-1]]
    assert corner == pytest.approx([1.0 + 2.0, 2.0, math.pi / 2])
    assert path.goal == pytest.approx([3.0, 2.0 - 0.55, math.pi / 2])
    # Lengths are summed over the chords between poses: a little under the arc length.
    assert 0.0 < 1.0 + math.pi + 0.55 - path.length_m < 1e-3
    assert path.s_m[0] == 0.0 and np.all(np.diff(path.s_m) > 0)
    assert set(path.curvatures_1pm[path.directions == 1]) == {0.0, 0.5}
    assert path.directions[0] == 1 and path.directions[-1] == -1


def test_runs_split_at_cusps_and_share_the_cusp_pose():
    path = Path.from_segments([0.0, 0.0, 0.0], [(0.0, 1.0), (0.0, -0.5), (1.0, 0.3)], spacing_m=0.1)
    runs = path.runs()
    assert [gear for *_, gear in runs] == [1, -1, 1]
    for (_, last, _), (first, _, _) in zip(runs[:-1], runs[1:], strict=True):
        assert last == first
    assert runs[0][0] == 0 and runs[-1][1] == len(path.poses) - 1
    assert path.poses[runs[0][1]] == pytest.approx([1.0, 0.0, 0.0])
    single = Path.from_segments([1.0, 2.0, 0.5], [])
    assert len(single.poses) == 1 and single.runs() == [(0, 0, 1)] and single.length_m == 0.0


def test_headings_are_wrapped_and_tiny_segments_dropped():
    path = Path.from_segments([0.0, 0.0, 3.0], [(1.0, 1.0), (0.0, 1e-12)])
    assert np.all((-math.pi <= path.poses[:, 2]) & (path.poses[:, 2] < math.pi))
    assert path.goal[2] == pytest.approx(4.0 - 2 * math.pi)
    assert len(path.poses) == 11


def test_from_poses_estimates_the_curvature_of_the_headings():
    radius = 2.0
    angles = np.linspace(0.0, 1.5, 16)
    poses = np.stack([radius * np.sin(angles), radius * (1 - np.cos(angles)), angles], axis=1)
    path = Path.from_poses(poses)
    assert path.curvatures_1pm == pytest.approx(np.full(16, 1 / radius), rel=1e-2)
    backward = Path.from_poses(poses[::-1], direction=-1)
    assert np.all(backward.directions == -1)
    assert backward.curvatures_1pm == pytest.approx(np.full(16, 1 / radius), rel=1e-2)


def test_bad_input_is_rejected_and_paths_are_read_only():
    with pytest.raises(ValueError, match="Path.poses"):
        Path(np.zeros((3, 2)), np.ones(3), np.zeros(3))
    with pytest.raises(ValueError, match="Path.directions"):
        Path(np.zeros((2, 3)), np.array([1, 0]), np.zeros(2))
    with pytest.raises(ValueError, match="Path.curvatures_1pm"):
        Path(np.zeros((2, 3)), np.ones(2), np.array([0.0, np.nan]))
    with pytest.raises(ValueError, match="spacing_m"):
        Path.from_segments([0.0, 0.0, 0.0], [(0.0, 1.0)], spacing_m=0.0)
    with pytest.raises(ValueError, match="segment"):
        Path.from_segments([0.0, 0.0, 0.0], [(math.inf, 1.0)])
    with pytest.raises(ValueError, match="repeat"):
        Path.from_poses(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="direction"):
        Path.from_poses(np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]), direction=0)
    path = Path.from_segments([0.0, 0.0, 0.0], [(0.0, 1.0)])
    with pytest.raises(ValueError):
        path.poses[0, 0] = 5.0
    goal = path.goal
    goal[0] = 5.0
    assert path.goal[0] == pytest.approx(1.0), "goal is a copy"
