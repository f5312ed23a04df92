"""Route progress along a closed loop and the detour a freed victim takes around its hazard."""

from __future__ import annotations

import numpy as np
import pytest

from rescue_env.mission.layout import LayoutConfig, lane_route
from rescue_env.mission.routes import RouteTracker, detour_route, detour_with_index


def test_detour_keeps_waypoints_clear_of_the_hazard():
    route = lane_route(0.0, LayoutConfig())
    centre = np.array([-3.5, 0.0])
    new, starts = detour_route(route, centre, 1.4)
    assert len(new) == len(route) + 2
    assert np.all(np.linalg.norm(new - centre, axis=1) >= 1.4 - 1e-9)
    # The legs around the hazard stay clear too (sampled).
    for k in range(len(new)):
        a, b = new[k], new[(k + 1) % len(new)]
        s = np.linspace(0, 1, 50)[:, None]
        assert np.min(np.linalg.norm(a + s * (b - a) - centre, axis=1)) > 0.5
    np.testing.assert_array_equal(new[starts[1]], route[1])


def test_detour_far_from_the_route_changes_nothing_and_bad_clearance_raises():
    route = lane_route(0.0, LayoutConfig())
    new, starts = detour_route(route, np.array([50.0, 50.0]), 1.4)
    np.testing.assert_array_equal(new, route)
    np.testing.assert_array_equal(starts, np.arange(len(route)))
    with pytest.raises(ValueError, match="clearance_m"):
        detour_route(route, np.array([0.0, 0.0]), 0.0)


def test_detour_with_index_heads_for_the_side_step_of_the_current_leg():
    route = lane_route(0.0, LayoutConfig())
    hazard = np.array([-3.5, 0.0])  # on leg 0 -> 1
    new, index = detour_with_index(route, 1, hazard, 1.4)
    # The rover was on leg 0 heading for waypoint 1: next is the first side-step after waypoint 0.
    assert index == 1 and np.linalg.norm(new[index] - hazard) == pytest.approx(np.hypot(0.98, 1.4))
    same, same_index = detour_with_index(route, 3, None, 1.4)
    assert same is route and same_index == 3


def test_route_progress_grows_along_the_route_and_advances_waypoints():
    tracker = RouteTracker(np.array([[1.0, 0.0], [3.0, 0.0], [3.0, 2.0]]), reached_m=0.5)
    p0 = tracker.progress(np.array([0.0, 0.0]))
    tracker.update(np.array([0.6, 0.0]))
    assert tracker.index == 1  # within 0.5 m of the first waypoint
    p1 = tracker.progress(np.array([0.6, 0.0]))
    assert p1 == pytest.approx(p0 + 0.6, abs=1e-9)
    assert tracker.progress(np.array([2.0, 0.0])) > p1


def test_a_new_route_keeps_the_progress_made_and_bad_routes_raise():
    tracker = RouteTracker(np.array([[1.0, 0.0], [3.0, 0.0], [3.0, 2.0]]), reached_m=0.5)
    tracker.update(np.array([1.0, 0.0]))
    done = tracker.progress(np.array([3.0, 0.0]))
    tracker.set_route(np.array([[3.0, 0.0], [5.0, 0.0]]), 0)
    assert tracker.progress(np.array([3.0, 0.0])) == pytest.approx(done)
    with pytest.raises(ValueError, match="waypoints"):
        tracker.set_route(np.array([[1.0, 0.0]]), 0)
    with pytest.raises(ValueError, match="waypoints"):
        RouteTracker(np.array([[0.0, 0.0], [np.nan, 1.0]]), 0.5)


def test_route_tracker_distances_are_the_array_form_bit_for_bit():
    rng = np.random.default_rng(5)
    for _ in range(20):
        waypoints = rng.uniform(-10, 10, (int(rng.integers(2, 8)), 2))
        tracker = RouteTracker(waypoints, 0.6)
        xy = rng.uniform(-10, 10, 2)
        for _ in range(200):
            xy = xy + rng.normal(0, 0.3, 2) + 0.05 * (tracker.current - xy)
            index, done = tracker.index, tracker._done_m
            tracker.update(xy)
            # The reference: the loop as first written, on array differences.
            while float(np.hypot(*(waypoints[index] - xy))) < 0.6:
                done += float(np.linalg.norm(np.roll(waypoints, -1, axis=0) - waypoints, axis=1)[index])
                index = (index + 1) % len(waypoints)
            assert (tracker.index, tracker._done_m) == (index, done)
            expected = done - float(np.hypot(*(waypoints[index] - xy)))
            assert tracker.progress(xy).hex() == expected.hex()


def test_advance_is_update_then_progress_bit_for_bit():
    rng = np.random.default_rng(6)
    for _ in range(20):
        waypoints = rng.uniform(-10, 10, (int(rng.integers(2, 8)), 2))
        a, b = RouteTracker(waypoints, 0.6), RouteTracker(waypoints, 0.6)
        xy = rng.uniform(-10, 10, 2)
        for _ in range(200):
            xy = xy + rng.normal(0, 0.3, 2) + 0.05 * (a.current - xy)
            b.update(xy)
            expected = b.progress(xy)
            got = a.advance(xy) if rng.random() < 0.5 else a.advance(tuple(xy.tolist()))
            assert got.hex() == expected.hex() and (a.index, a._done_m) == (b.index, b._done_m)
