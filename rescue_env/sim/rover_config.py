"""The rover's configuration: an AutoKrawler-like body, drive and steering, and what follows from it.

The AutoKrawler of the paper's team: body about 0.80 x 0.50 x 0.30 m, four
wheels of radius 0.13 m, Ackermann steering with a minimum turning radius of
about 1 m, no turning in place, nominal speed about 0.25 m/s.

Body frame (REP-103, as in :mod:`rescue_env.sim.kinematics`): x forward, y
left, z up. This module imports no PyBullet, so configurations can be built
and checked anywhere (the mission's configuration, planners).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from detector.criteria import DEFAULT_THRESHOLDS, CriterionThresholds
from detector.validation import (
    at_least,
    checked,
    finite_float,
    non_negative_float,
    one_of,
    positive_float,
    tuple_of,
    unit_float,
    validate_fields,
)
from rescue_env.sim.kinematics import AckermannGeometry, ackermann_steer_angles

WheelShape = Literal["cylinder", "sphere"]
TowPoint = Literal["front", "rear"]

# Tilt of the body z axis from vertical beyond which a rover counts as flipped:
# past 60 degrees a car-like rover of these proportions cannot right itself.
FLIP_TILT_RAD = math.radians(60.0)
# The knuckles only carry the steering joints; their mass is kept small but
# not negligible so the joint chain stays well conditioned.
KNUCKLE_MASS_KG = 0.05


#: A point in the body frame: three finite coordinates (m).
_point = tuple_of(finite_float, length=3)


@dataclass(frozen=True)
class RoverConfig:
    """Everything that defines one rover's body, drive and steering.

    Lengths are in metres, masses in kilograms. Defaults give an AutoKrawler-
    like 5 kg rover with 0.05 m ground clearance: low enough that a ledge a
    few centimetres taller strands it on its belly with every wheel in the air.

    Attributes:
        wheel_radius_m, wheel_width_m: wheel size.
        wheelbase_m: front-to-rear axle distance.
        track_m: left-to-right wheel centre distance.
        ground_clearance_m: belly bottom height above flat ground.
        belly_length_m, belly_width_m, belly_height_m: the rigid bottom box.
        body_length_m, body_width_m, body_height_m: overall chassis length,
            width of the deck between the wheels, and top height above ground.
        chassis_mass_kg, wheel_mass_kg: masses (the knuckles add 0.1 kg).
        max_speed_mps: rear-axle speed at throttle 1.
        nominal_speed_mps: the speed the paper's rovers drove (about 0.25 m/s).
        min_turn_radius_m: rear-axle turning radius at steer +-1.
        wheel_torque_limit_nm: per-wheel motor torque limit.
        steer_torque_limit_nm, steer_rate_limit_radps: steering servo limits.
        wheel_friction, body_friction: Coulomb coefficients of the tyres and the
            chassis; PyBullet multiplies them with the other surface's.
        wheel_shape: "cylinder" (default) or "sphere". A cylinder is a
            convex hull with ``wheel_facets`` lugs on each shoulder, loaded
            from a generated ``.obj`` (never from ``vertices=``, which leaks
            memory on every reset). The lugs kick the body when a wheel spins under
            load: the jiggle of a rover stuck on its wheels. Spheres are
            smooth and cheapest per contact (the fast preset), but spin
            without kicking.
        wheel_facets: lugs per shoulder of a cylinder wheel. The right
            shoulder's lugs sit half a pitch behind the left's, as staggered
            tyre treads do, so the wheel rolls like a ``2 * wheel_facets``-gon
            (lugs a millimetre or two deep) while its hull has only ``2 *
            wheel_facets`` vertices. The lug count sets the jiggle of a rover
            stuck on its wheels: at nominal speed 10 lugs kick slowly enough
            for the shuffle to show through the tracker's filter and gently
            enough for the formal criterion (``criterion_for``) to hold on most
            samples; more lugs shake it no more than the tracker's noise, fewer
            too hard for the criterion, and unstaggered prisms shake it in
            pitch. It also sets the cost: each wheel-triangle contact on rocky
            ground is a GJK query whose cost grows with the hull's vertices, and
            those queries are most of a physics step
            (benchmarks/bench_physics.py ``--all`` times other lug counts). The
            vertices sit slightly outside
            ``wheel_radius_m`` so that one turn still rolls ``2 pi
            wheel_radius_m``.
        tow_point_front_m, tow_point_rear_m: claw/winch attachment points in the
            body frame.
        color_rgba: chassis colour for rendering.
    """

    wheel_radius_m: float = checked(0.13, positive_float)
    wheel_width_m: float = checked(0.08, positive_float)
    wheelbase_m: float = checked(0.54, positive_float)
    track_m: float = checked(0.42, positive_float)
    ground_clearance_m: float = checked(0.05, positive_float)
    belly_length_m: float = checked(0.60, positive_float)
    belly_width_m: float = checked(0.30, positive_float)
    belly_height_m: float = checked(0.08, positive_float)
    body_length_m: float = checked(0.80, positive_float)
    body_width_m: float = checked(0.30, positive_float)
    body_height_m: float = checked(0.30, positive_float)
    chassis_mass_kg: float = checked(4.0, positive_float)
    wheel_mass_kg: float = checked(0.25, positive_float)
    max_speed_mps: float = checked(0.30, positive_float)
    nominal_speed_mps: float = checked(0.25, positive_float)
    min_turn_radius_m: float = checked(1.0, positive_float)
    wheel_torque_limit_nm: float = checked(2.0, positive_float)
    steer_torque_limit_nm: float = checked(5.0, positive_float)
    steer_rate_limit_radps: float = checked(2.0, positive_float)
    wheel_friction: float = checked(1.0, non_negative_float)
    body_friction: float = checked(0.5, non_negative_float)
    wheel_shape: WheelShape = checked("cylinder", one_of("cylinder", "sphere"))
    wheel_facets: int = checked(10, at_least(8))
    tow_point_front_m: tuple[float, float, float] = checked((0.42, 0.0, 0.05), _point)
    tow_point_rear_m: tuple[float, float, float] = checked((-0.42, 0.0, 0.05), _point)
    color_rgba: tuple[float, float, float, float] = checked(
        (0.85, 0.55, 0.15, 1.0), tuple_of(unit_float, length=4)
    )

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.nominal_speed_mps > self.max_speed_mps:
            raise ValueError(
                f"RoverConfig.nominal_speed_mps={self.nominal_speed_mps!r} exceeds "
                f"max_speed_mps={self.max_speed_mps!r}"
            )
        # Below half the track the inner wheel's centre of rotation falls
        # between the wheels and the Ackermann angles pass 90 degrees.
        if self.min_turn_radius_m <= self.track_m / 2:
            raise ValueError(
                f"RoverConfig.min_turn_radius_m={self.min_turn_radius_m!r} must exceed half the "
                f"track ({self.track_m / 2!r} m)"
            )
        self._check_chassis_fits()
        if self.tow_point_front_m[0] <= 0 or self.tow_point_rear_m[0] >= 0:
            raise ValueError(
                "RoverConfig: tow_point_front_m must lie ahead of the centre (x > 0) and tow_point_rear_m "
                f"behind it (x < 0), got {self.tow_point_front_m!r} and {self.tow_point_rear_m!r}"
            )

    def _check_chassis_fits(self) -> None:
        """The belly hangs between the axles and the chassis between the wheels, the deck on the belly."""
        if self.ground_clearance_m >= self.wheel_radius_m:
            raise ValueError(
                f"RoverConfig.ground_clearance_m={self.ground_clearance_m!r} must be below the wheel "
                f"radius {self.wheel_radius_m!r} (the belly hangs between the axles)"
            )
        between_wheels = self.track_m - self.wheel_width_m
        for name in ("belly_width_m", "body_width_m"):
            if getattr(self, name) >= between_wheels:
                raise ValueError(
                    f"RoverConfig.{name}={getattr(self, name)!r} must fit between the wheels "
                    f"(track - wheel width = {between_wheels!r} m)"
                )
        if self.body_height_m <= self.ground_clearance_m + self.belly_height_m:
            raise ValueError(
                f"RoverConfig.body_height_m={self.body_height_m!r} must exceed the belly top "
                f"({self.ground_clearance_m + self.belly_height_m!r} m = ground_clearance_m + "
                "belly_height_m): the deck sits on the belly"
            )
        if self.belly_length_m > self.body_length_m:
            raise ValueError(
                f"RoverConfig.belly_length_m={self.belly_length_m!r} exceeds "
                f"body_length_m={self.body_length_m!r}"
            )

    @property
    def geometry(self) -> AckermannGeometry:
        """The geometry the Ackermann kinematics needs."""
        return AckermannGeometry(
            wheelbase_m=self.wheelbase_m, track_m=self.track_m, wheel_radius_m=self.wheel_radius_m
        )

    @property
    def max_curvature_1pm(self) -> float:
        return 1.0 / self.min_turn_radius_m

    @property
    def max_steer_angle_rad(self) -> float:
        """Inner-wheel angle at the minimum turning radius."""
        return float(ackermann_steer_angles(self.max_curvature_1pm, self.geometry)[0])

    @property
    def nominal_throttle(self) -> float:
        """Throttle that drives at ``nominal_speed_mps``."""
        return self.nominal_speed_mps / self.max_speed_mps

    @property
    def total_mass_kg(self) -> float:
        return self.chassis_mass_kg + 4 * self.wheel_mass_kg + 2 * KNUCKLE_MASS_KG

    def tow_point_m(self, which: TowPoint) -> np.ndarray:
        """A tow point in the body frame."""
        if which == "front":
            return np.array(self.tow_point_front_m, dtype=float)
        if which == "rear":
            return np.array(self.tow_point_rear_m, dtype=float)
        raise ValueError(f"tow point must be 'front' or 'rear', got {which!r}")


def tilt_from_quaternion(qx: float, qy: float) -> float:
    """Angle (rad) between a body's z axis and world up, from the x and y of its unit quaternion."""
    return math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (qx * qx + qy * qy))))


def criterion_for(rover: RoverConfig) -> CriterionThresholds:
    """The formal criterion's tolerances for a rover: the defaults, with rotation scaled by its half-length.

    The criterion's twist norm ``|[v; L w]|`` needs a length ``L`` to weigh
    rotation against translation. Half the body length makes ``L |w|`` the
    fastest any point of the chassis moves because of the rotation. With the
    default 1 m, a high-centred rover whose body pitches back and forth (its
    spinning wheels shake it while the belly stays put) would often read as
    moving; weighed by its half-length it reads as still.
    """
    return dataclasses.replace(DEFAULT_THRESHOLDS, angular_scale_m=rover.body_length_m / 2)
