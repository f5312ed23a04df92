"""The rover's configuration: field checks naming the field, cross-field rules, derived quantities."""

from __future__ import annotations

import math

import pytest

from rescue_env.sim.kinematics import AckermannGeometry, ackermann_steer_angles
from rescue_env.sim.rover_config import (
    FLIP_TILT_RAD,
    KNUCKLE_MASS_KG,
    RoverConfig,
    criterion_for,
    tilt_from_quaternion,
)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"wheel_radius_m": 0.0}, "wheel_radius_m"),
        ({"wheel_radius_m": -0.13}, "wheel_radius_m"),
        ({"wheel_radius_m": math.nan}, "wheel_radius_m"),
        ({"wheelbase_m": math.inf}, "wheelbase_m"),
        ({"chassis_mass_kg": 0.0}, "chassis_mass_kg"),
        ({"wheel_torque_limit_nm": -1.0}, "wheel_torque_limit_nm"),
        ({"min_turn_radius_m": 0.2}, "min_turn_radius_m"),
        ({"nominal_speed_mps": 0.5}, "nominal_speed_mps"),
        ({"ground_clearance_m": 0.2}, "ground_clearance_m"),
        ({"belly_width_m": 0.4}, "belly_width_m"),
        ({"body_height_m": 0.1}, "body_height_m"),
        ({"wheel_friction": -0.1}, "wheel_friction"),
        ({"wheel_shape": "square"}, "wheel_shape"),
        ({"wheel_facets": 4}, "wheel_facets"),
        ({"wheel_facets": 24.0}, "wheel_facets"),
        ({"tow_point_front_m": (-0.4, 0.0, 0.0)}, "tow_point_front_m"),
        ({"tow_point_rear_m": (math.nan, 0.0, 0.0)}, "tow_point_rear_m"),
        ({"color_rgba": (1.0, 0.0, 0.0)}, "color_rgba"),
    ],
)
def test_bad_config_is_rejected_naming_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        RoverConfig(**kwargs)


def test_default_config_is_autokrawler_like():
    cfg = RoverConfig()
    overall_length = max(cfg.body_length_m, cfg.wheelbase_m + 2 * cfg.wheel_radius_m)
    overall_width = cfg.track_m + cfg.wheel_width_m
    assert overall_length == pytest.approx(0.80, abs=0.05)
    assert overall_width == pytest.approx(0.50, abs=0.05)
    assert cfg.body_height_m == pytest.approx(0.30, abs=0.05)
    assert cfg.geometry == AckermannGeometry(cfg.wheelbase_m, cfg.track_m, cfg.wheel_radius_m)
    assert cfg.nominal_throttle * cfg.max_speed_mps == pytest.approx(0.25)


def test_fields_are_normalised_and_every_error_names_owner_and_value():
    cfg = RoverConfig(chassis_mass_kg=4, tow_point_front_m=[0.4, 0, 0.05], color_rgba=[1, 0, 0, 1])
    assert cfg.chassis_mass_kg == 4.0 and isinstance(cfg.chassis_mass_kg, float)
    assert cfg.tow_point_front_m == (0.4, 0.0, 0.05) and cfg.color_rgba == (1.0, 0.0, 0.0, 1.0)
    with pytest.raises(ValueError, match=r"RoverConfig\.wheel_mass_kg must be positive, got -0\.1"):
        RoverConfig(wheel_mass_kg=-0.1)
    with pytest.raises(ValueError, match=r"RoverConfig\.body_width_m=0\.34 must fit between the wheels"):
        RoverConfig(body_width_m=0.34)
    with pytest.raises(ValueError, match="belly_length_m"):
        RoverConfig(belly_length_m=0.9)
    with pytest.raises(ValueError, match="wheel_torque_limit_nm"):
        RoverConfig(wheel_torque_limit_nm=True)


def test_derived_quantities_follow_the_fields():
    cfg = RoverConfig()
    assert cfg.max_curvature_1pm == pytest.approx(1.0 / cfg.min_turn_radius_m)
    assert cfg.max_steer_angle_rad == pytest.approx(
        float(ackermann_steer_angles(cfg.max_curvature_1pm, cfg.geometry)[0])
    )
    assert cfg.total_mass_kg == pytest.approx(
        cfg.chassis_mass_kg + 4 * cfg.wheel_mass_kg + 2 * KNUCKLE_MASS_KG
    )
    assert list(cfg.tow_point_m("rear")) == list(cfg.tow_point_rear_m)
    with pytest.raises(ValueError, match="side"):
        cfg.tow_point_m("side")
    # The criterion weighs rotation by the half-length: the fastest a chassis point moves from it.
    assert criterion_for(cfg).angular_scale_m == pytest.approx(cfg.body_length_m / 2)


def test_tilt_is_the_angle_of_the_body_z_axis_from_up():
    assert tilt_from_quaternion(0.0, 0.0) == 0.0
    half = math.radians(30.0) / 2
    assert tilt_from_quaternion(math.sin(half), 0.0) == pytest.approx(math.radians(30.0))
    assert tilt_from_quaternion(0.0, 1.0) == pytest.approx(math.pi)  # upside down
    assert 0 < FLIP_TILT_RAD < math.pi / 2
