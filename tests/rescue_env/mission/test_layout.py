"""Seeded layouts: lanes, starts, the victim and where its hazard lies."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rescue_env.mission.layout import LayoutConfig, agent_names, lane_route, make_layout
from rescue_env.sim.scenario_kinds import HAZARD_KINDS, SCENARIO_KINDS, HazardKind, Scenario


@pytest.mark.parametrize("scenario", SCENARIO_KINDS)
def test_layout_is_seeded_and_puts_the_hazard_on_the_victims_route(scenario):
    a = make_layout(scenario, 2, None, np.random.default_rng(3))
    b = make_layout(scenario, 2, None, np.random.default_rng(3))
    np.testing.assert_array_equal(a.start_xy_m, b.start_xy_m)
    assert a.victim == b.victim
    if scenario in HAZARD_KINDS:
        v = a.agents.index(a.victim)
        hx, hy = a.hazard.position_m
        # The hazard lies across the victim's first leg, ahead of its start.
        assert abs(hy - a.routes[v][0, 1]) < 1e-9
        assert hx > a.start_xy_m[v, 0] + 1.0
        other = 1 - v
        assert abs(hy - a.routes[other][0, 1]) >= LayoutConfig().lane_spacing_m - 1e-9
    else:
        assert a.hazard is None and a.victim is None


def test_layout_victim_choice_and_errors():
    victims = {make_layout("high_centered", 3, None, np.random.default_rng(s)).victim for s in range(20)}
    assert victims == {"rover_0", "rover_1", "rover_2"}
    assert make_layout("jiggling", 2, "rover_1", np.random.default_rng(0)).victim == "rover_1"
    with pytest.raises(ValueError, match="scenario"):
        make_layout("lava", 2, None, np.random.default_rng(0))
    with pytest.raises(ValueError, match="num_rovers"):
        make_layout("flat", 1, None, np.random.default_rng(0))
    with pytest.raises(ValueError, match="victim"):
        make_layout("flat", 2, "rover_7", np.random.default_rng(0))
    with pytest.raises(ValueError, match="loop_width_m"):
        LayoutConfig(loop_width_m=6.0)


def test_layout_carries_the_scenario_and_hazard_kinds_as_enums():
    layout = make_layout("jiggling", 2, None, np.random.default_rng(0))
    assert layout.scenario is Scenario.JIGGLING and layout.scenario == "jiggling"
    assert layout.hazard.kind is HazardKind.JIGGLING
    assert make_layout(Scenario.ROCKY, 2, None, np.random.default_rng(0)).scenario is Scenario.ROCKY


def test_the_random_stream_does_not_depend_on_the_scenario():
    flat = make_layout("flat", 3, None, np.random.default_rng(9))
    ridge = make_layout("high_centered", 3, None, np.random.default_rng(9))
    np.testing.assert_array_equal(flat.start_xy_m, ridge.start_xy_m)
    np.testing.assert_array_equal(flat.start_yaw_rad, ridge.start_yaw_rad)


def test_lanes_are_spaced_and_their_loops_turn_left():
    config = LayoutConfig()
    layout = make_layout("flat", 3, None, np.random.default_rng(0), config)
    assert layout.agents == agent_names(3) == ("rover_0", "rover_1", "rover_2")
    first_legs = [route[0, 1] for route in layout.routes]
    np.testing.assert_allclose(np.diff(first_legs), config.lane_spacing_m)
    route = lane_route(0.0, config)
    assert route[:, 1].min() == 0.0 and route[:, 1].max() == config.loop_width_m
    assert config.half_extent_m(3) >= config.lane_spacing_m + config.loop_width_m


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("lane_spacing_m", 0.0),
        ("lane_length_m", math.inf),
        ("hazard_distance_m", -1.0),
        ("start_x_m", math.nan),
        ("hazard_distance_jitter_m", -0.1),
        ("start_heading_jitter_rad", math.nan),
    ],
)
def test_layout_config_errors_name_the_field(field, value):
    with pytest.raises(ValueError, match=rf"LayoutConfig\.{field}"):
        LayoutConfig(**{field: value})


def test_the_hazard_must_stay_on_the_first_leg():
    with pytest.raises(ValueError, match="lane_length_m"):
        LayoutConfig(hazard_distance_m=9.8, hazard_distance_jitter_m=0.4)
