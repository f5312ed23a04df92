"""The world's knobs: defaults that change nothing, checked shapes, and what each does to the built world."""

from __future__ import annotations

import numpy as np
import pytest

import rescue_env
from rescue_env.envs.scene import mission_scene
from rescue_env.mission.config import MissionConfig
from rescue_env.mission.layout import LayoutConfig, make_layout
from rescue_env.mission.world_config import WorldConfig
from rescue_env.sim.hazards import HighCenteringRidge, SandTrap


def test_the_default_world_builds_the_hazards_own_shapes():
    world = WorldConfig()
    assert world.hazard("high_centered", (1.0, 2.0), 0.1) == HighCenteringRidge(
        position_m=(1.0, 2.0), yaw_rad=0.1
    )
    assert world.hazard("jiggling", (1.0, 2.0), 0.1) == SandTrap(position_m=(1.0, 2.0), yaw_rad=0.1)


def test_each_knob_reaches_the_scene():
    world = WorldConfig(
        ground_friction=0.4,
        rock_density_per_m2=1.5,
        ridge_height_m=0.1,
        trap_depth_m=0.09,
        trap_bank_height_m=0.3,
        sand_friction=0.2,
    )
    cfg = MissionConfig(world=world)
    for scenario, check in (
        ("high_centered", lambda h: h.height_m == 0.1),
        (
            "jiggling",
            lambda h: (
                (h.wall_height_m, h.back_wall_height_m, h.friction, h.rim_friction)
                == pytest.approx((0.12, 0.3, 0.2, 0.4))
            ),
        ),
    ):
        layout = make_layout(scenario, 2, "rover_1", np.random.default_rng(0), cfg.layout)
        rocky = mission_scene(cfg, layout, "rocky", 3)
        assert rocky.terrain.friction == 0.4 and rocky.terrain.rock_density_per_m2 == 1.5
        assert mission_scene(cfg, layout, "flat", 3).terrain.friction == 0.4
        assert check(rocky.hazard)


@pytest.mark.parametrize(
    "knobs, field",
    [
        ({"sand_friction": 2.0}, "sand_friction=2.0"),  # the walls could be climbed
        ({"trap_bank_height_m": 0.01}, "trap_bank_height_m=0.01"),  # a bank below the sand floor
        ({"ridge_height_m": -0.1}, "WorldConfig.ridge_height_m"),
        ({"rock_radius_m": (0.2, 0.1)}, "WorldConfig.rock_radius_m"),
    ],
)
def test_an_impossible_world_is_refused_naming_the_knob(knobs, field):
    with pytest.raises(ValueError, match=field.replace("(", r"\(")):
        WorldConfig(**knobs)


def test_the_hazard_offset_moves_the_hazard_off_the_lane_and_is_bounded():
    rng = lambda: np.random.default_rng(5)  # noqa: E731 - the same draws for both layouts
    centred = make_layout("high_centered", 2, "rover_1", rng(), LayoutConfig())
    offset = make_layout("high_centered", 2, "rover_1", rng(), LayoutConfig(hazard_lateral_offset_m=-0.4))
    assert offset.hazard.position_m[1] == pytest.approx(centred.hazard.position_m[1] - 0.4)
    assert offset.hazard.position_m[0] == centred.hazard.position_m[0]
    with pytest.raises(ValueError, match="hazard_lateral_offset_m"):
        LayoutConfig(hazard_lateral_offset_m=2.5)


def _victim_progress_m(world: WorldConfig, seconds: float = 24.0) -> float:
    """How far the victim gets driving straight at full throttle through the ridge scenario."""
    env = rescue_env.parallel_env(
        scenario="high_centered",
        terrain="flat",
        victim="rover_1",
        fidelity="fast",
        world=world,
        layout=LayoutConfig(hazard_distance_jitter_m=0.0, hazard_yaw_jitter_rad=0.0),
    )
    try:
        env.reset(seed=3)
        victim = env.possible_agents.index("rover_1")
        start = float(env.rovers[victim].read_base()[0][0])
        for _ in range(int(seconds * env.config.control_rate_hz)):
            actions = {a: np.zeros(3, np.float32) for a in env.agents}
            actions["rover_1"] = np.array([1.0, 0.0, 0.0], np.float32)
            env.step(actions)
        return float(env.rovers[victim].read_base()[0][0]) - start
    finally:
        env.close()


def test_a_taller_ridge_high_centres_a_rover_that_a_lower_one_lets_pass():
    hazard_m = LayoutConfig().hazard_distance_m
    stuck = _victim_progress_m(WorldConfig())
    passed = _victim_progress_m(WorldConfig(ridge_height_m=0.03))
    # The victim's centre ends on the ledge (its top is 0.21 m long) when hung, metres past it when not.
    assert stuck < hazard_m + 0.5, stuck
    assert passed > hazard_m + 2.0, passed
