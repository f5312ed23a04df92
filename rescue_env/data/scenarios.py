"""The paper's four data scenarios as named, seeded definitions.

The paper's AutoKrawler data came from four scenarios: flat driving, rocky
driving, strictly high-centered, and entrapped and jiggling. Here each is a
:class:`Scenario` in :data:`SCENARIOS`; :func:`make_scenario` draws a concrete
:class:`ScenarioInstance` from a seed: the ground, the hazard and where it
lies, the rover's start pose and a scripted command profile, plus a default
duration. Nothing here touches PyBullet; :mod:`rescue_env.data.recording` builds
and drives the instance.

* ``flat``: flat ground, no hazard. The rover meanders at the nominal speed
  with arcs of both signs and occasional stops (the stops give the detector's
  "stopped" class data that is not an entrapment, and command switches the
  start/stop transients the paper dropped before fitting).
* ``rocky``: the same kind of drive over seeded rocky terrain (a heightfield
  plus small rocks lower than the ground clearance, see
  :class:`rescue_env.sim.terrain.TerrainConfig`): bumps and slip, never entrapment.
* ``high_centered``: flat ground and a :class:`~rescue_env.sim.hazards.HighCenteringRidge`
  across the route about 6 s of driving ahead, as in the paper's experiment
  (600 steps of flat driving at 100 Hz, then strictly high-centered); the rover
  drives straight at the nominal speed until it sits on its belly.
* ``jiggling``: flat ground and a :class:`~rescue_env.sim.hazards.SandTrap` ahead;
  the rover drives straight in, reaches the back wall after about 11 s and
  stays there: its spinning wheels rock and shuffle the body without progress
  (bouncing hard enough to read as moving for the first few seconds, then
  mostly below the criterion's eps0).

Seeds. ``SeedSequence(seed)`` is split into independent streams
(:func:`seed_streams`): placement and profile, terrain, and sensor noise (used
by the recorder), so changing a sensor does not move the hazard and the same
seed always gives the same instance. Placement jitter (start offset and
heading, hazard position and yaw) follows the ranges the hazard tests use.

Frames (REP-103): world x is the nominal driving direction at yaw 0; other
rovers of a multi-rover run start in parallel lanes to the left of rover 0.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from detector.validation import (
    boolean,
    checked,
    finite_float,
    float_in,
    optional,
    positive_float,
    required,
    validate_fields,
)
from rescue_env.sim.hazards import Hazard, HighCenteringRidge, SandTrap
from rescue_env.sim.rover_config import RoverConfig
from rescue_env.sim.scenario_kinds import SCENARIO_KINDS as SCENARIO_NAMES
from rescue_env.sim.terrain import TerrainConfig

__all__ = [
    "SCENARIOS",
    "SCENARIO_NAMES",
    "CommandProfile",
    "CommandSegment",
    "Drive",
    "Scenario",
    "ScenarioInstance",
    "make_scenario",
    "seed_streams",
]

#: Lateral distance between the start lanes of a multi-rover run.
LANE_SPACING_M = 2.5
#: Lanes kept free of rocks on rocky ground (rovers beyond this start wherever they land).
MAX_LANES = 4
#: Radius around a start position kept free of rocks.
START_CLEAR_RADIUS_M = 0.8
#: Rocky ground extent, starting this far behind the start line: even a 30 s drive at
#: 0.25 m/s that never turned would stay on it (step cost does not grow with extent).
ROCKY_SIZE_M = (16.0, 16.0)
ROCKY_BEHIND_START_M = 2.0

# Placement jitter, the ranges of the hazard tests (tests/rescue_env/sim/hazards/).
START_LATERAL_JITTER_M = 0.08
START_HEADING_JITTER_RAD = 0.04
HAZARD_YAW_JITTER_RAD = 0.05
# The ridge's crest 2.0 m ahead: the front wheels' leading edge (0.40 m ahead of the
# centre) reaches the ridge's foot (0.12 m before the crest) after about 1.5 m, 6 s
# of flat driving at the nominal 0.25 m/s, like the paper's 600 steps at 100 Hz.
RIDGE_CREST_X_M = 2.0
RIDGE_JITTER_M = 0.1
# The trap's back wall 2.3 m ahead puts its 1.8 m channel mouth 0.5 m ahead, just beyond
# the front wheels (their contact is 0.27 m ahead of the centre): the rover drives into
# the sand at once and reaches the back wall after about 10 s.
TRAP_WALL_X_M = 2.3
TRAP_JITTER_M = 0.1

# Meandering drive of the flat and rocky scenarios.
OPENING_STRAIGHT_S = 2.0
SEGMENT_S = (2.0, 5.0)
STOP_S = (1.0, 2.0)
STOP_PROBABILITY = 0.25
STRAIGHT_PROBABILITY = 0.3
TURN_STEER = (0.2, 0.7)


@dataclass(frozen=True)
class CommandSegment:
    """Hold a normalised command (as :meth:`rescue_env.sim.rover.Rover.command` takes it) for a while."""

    duration_s: float = required(positive_float)
    throttle: float = required(float_in(-1.0, 1.0))
    steer: float = required(float_in(-1.0, 1.0))

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class CommandProfile:
    """A scripted command sequence; after its last segment the last command holds."""

    segments: tuple[CommandSegment, ...]

    def __post_init__(self) -> None:
        segments = tuple(self.segments)
        if not segments or not all(isinstance(s, CommandSegment) for s in segments):
            raise ValueError(
                f"CommandProfile.segments must be a non-empty sequence of CommandSegment, got {segments!r}"
            )
        object.__setattr__(self, "segments", segments)
        ends = np.cumsum([s.duration_s for s in segments])
        object.__setattr__(self, "_ends", tuple(float(e) for e in ends))

    @property
    def duration_s(self) -> float:
        """Time at which the last segment ends."""
        return self._ends[-1]  # type: ignore[attr-defined]

    def command_at(self, t_s: float) -> tuple[float, float]:
        """``(throttle, steer)`` in force at time ``t_s`` (s from the start; segments are half-open)."""
        t = finite_float("CommandProfile.command_at.t_s", t_s)
        if t < 0:
            raise ValueError(f"CommandProfile.command_at: t_s must be >= 0, got {t_s!r}")
        # Tiny tolerance: control times are computed as k / rate and may land a hair before an end.
        index = int(np.searchsorted(self._ends, t + 1e-9, side="right"))  # type: ignore[attr-defined]
        segment = self.segments[min(index, len(self.segments) - 1)]
        return segment.throttle, segment.steer

    def to_dict(self) -> list[list[float]]:
        return [[s.duration_s, s.throttle, s.steer] for s in self.segments]


@dataclass(frozen=True)
class Drive:
    """How the scripted rover drives its scenario.

    Attributes:
        speed_mps: the commanded speed (rear axle), in (0, the rover's ``max_speed_mps``];
            ``None`` = the rover's nominal speed (the paper's 0.25 m/s).
        reverse: drive backwards; a hazard then lies behind the start, turned to face the
            rover's rear, so the rover backs onto the ridge or into the trap.
        manoeuvres: ``flat`` and ``rocky`` only: instead of the meander, the nominal manoeuvres
            that stress a detector, in a seeded order: starts from rest and stops, arcs at full
            steering lock (the minimum turning radius), reversing straight and at full lock, and
            steps of speed between a quarter and all of ``speed_mps``.
    """

    speed_mps: float | None = checked(None, optional(positive_float))
    reverse: bool = checked(False, boolean)
    manoeuvres: bool = checked(False, boolean)

    def __post_init__(self) -> None:
        validate_fields(self)

    def throttle(self, rover: RoverConfig) -> float:
        """The signed normalised throttle of this drive for ``rover``."""
        speed = rover.nominal_speed_mps if self.speed_mps is None else self.speed_mps
        if speed > rover.max_speed_mps:
            raise ValueError(
                f"Drive.speed_mps must be at most the rover's max_speed_mps={rover.max_speed_mps!r}, "
                f"got {self.speed_mps!r}"
            )
        # The nominal throttle itself when no speed is asked for: the default drive stays bit-identical.
        throttle = rover.nominal_throttle if self.speed_mps is None else speed / rover.max_speed_mps
        return -throttle if self.reverse else throttle

    def time_scale(self, rover: RoverConfig) -> float:
        """How much longer than at the nominal speed the drive takes to cover the same ground (>= 1)."""
        speed = rover.nominal_speed_mps if self.speed_mps is None else self.speed_mps
        return max(1.0, rover.nominal_speed_mps / speed)


def seed_streams(seed: int) -> tuple[np.random.SeedSequence, np.random.SeedSequence, np.random.SeedSequence]:
    """Independent ``(placement, terrain, sensors)`` seed sequences of a scenario seed."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    placement, terrain, sensors = np.random.SeedSequence(int(seed)).spawn(3)
    return placement, terrain, sensors


@dataclass(frozen=True)
class ScenarioInstance:
    """One seed's scenario: everything needed to build and drive it.

    Attributes:
        name: scenario name (one of :data:`SCENARIO_NAMES`).
        seed: the scenario seed it was drawn from.
        terrain: the ground to build.
        terrain_seed: seed of the ground's shape (rocky terrain; 0 for flat).
        hazard: the hazard on rover 0's route, or None.
        start_xy_m, start_yaw_rad: rover 0's start (the ground point under its centre, heading).
        profile: the scripted commands.
        duration_s: how long a recording runs by default.
    """

    name: str
    seed: int
    terrain: TerrainConfig
    terrain_seed: int
    hazard: Hazard | None
    start_xy_m: tuple[float, float]
    start_yaw_rad: float
    profile: CommandProfile
    duration_s: float

    def __post_init__(self) -> None:
        if self.name not in SCENARIO_NAMES:
            raise ValueError(f"ScenarioInstance.name must be one of {SCENARIO_NAMES}, got {self.name!r}")
        if not isinstance(self.terrain, TerrainConfig):
            raise ValueError(f"ScenarioInstance.terrain must be a TerrainConfig, got {self.terrain!r}")
        if self.hazard is not None and not isinstance(self.hazard, (HighCenteringRidge, SandTrap)):
            raise ValueError(f"ScenarioInstance.hazard must be a hazard or None, got {self.hazard!r}")
        if len(self.start_xy_m) != 2:
            raise ValueError(f"ScenarioInstance.start_xy_m must be (x, y), got {self.start_xy_m!r}")
        xy = tuple(finite_float("ScenarioInstance.start_xy_m", v) for v in self.start_xy_m)
        object.__setattr__(self, "start_xy_m", xy)
        object.__setattr__(
            self, "start_yaw_rad", finite_float("ScenarioInstance.start_yaw_rad", self.start_yaw_rad)
        )
        object.__setattr__(self, "duration_s", positive_float("ScenarioInstance.duration_s", self.duration_s))

    def start_pose(self, rover_index: int = 0) -> tuple[tuple[float, float], float]:
        """Start ``((x, y), yaw)`` of a rover; lane ``i`` lies ``i * LANE_SPACING_M`` to the left."""
        if isinstance(rover_index, bool) or not isinstance(rover_index, (int, np.integer)) or rover_index < 0:
            raise ValueError(f"rover_index must be a non-negative integer, got {rover_index!r}")
        yaw = self.start_yaw_rad
        offset = rover_index * LANE_SPACING_M
        x = self.start_xy_m[0] - math.sin(yaw) * offset
        y = self.start_xy_m[1] + math.cos(yaw) * offset
        return (x, y), yaw

    @property
    def world_key(self) -> tuple[Any, ...]:
        """What the built world depends on: instances with equal keys share one world."""
        return (self.terrain, self.terrain_seed, self.hazard)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description (for a log's metadata)."""
        hazard = None
        if self.hazard is not None:
            hazard = {"kind": self.hazard.kind, **_fields(self.hazard)}
        return {
            "scenario": self.name,
            "seed": self.seed,
            "terrain": _fields(self.terrain),
            "terrain_seed": self.terrain_seed,
            "hazard": hazard,
            "start_xy_m": list(self.start_xy_m),
            "start_yaw_rad": self.start_yaw_rad,
            "profile": self.profile.to_dict(),
            "duration_s": self.duration_s,
        }


def _plain(value: Any) -> Any:
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


def _fields(obj: Any) -> dict[str, Any]:
    """A frozen dataclass's fields as JSON-ready values (tuples become lists)."""
    return {f.name: _plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}


@dataclass(frozen=True)
class Scenario:
    """A named scenario: a description, a default duration and how a seed draws an instance."""

    name: str
    description: str
    default_duration_s: float
    draw: Callable[[np.random.Generator, int, RoverConfig, float, Drive], dict[str, Any]] = field(repr=False)


def _meander(rng: np.random.Generator, throttle: float, duration_s: float) -> CommandProfile:
    """Straight, then arcs alternating left and right at ``throttle``, with occasional stops."""
    segments = [CommandSegment(OPENING_STRAIGHT_S, throttle, 0.0)]
    total = OPENING_STRAIGHT_S
    sign = 1.0 if rng.random() < 0.5 else -1.0
    while total < duration_s:
        if rng.random() < STOP_PROBABILITY and segments[-1].throttle != 0.0:
            segment = CommandSegment(float(rng.uniform(*STOP_S)), 0.0, 0.0)
        else:
            steer = 0.0 if rng.random() < STRAIGHT_PROBABILITY else sign * float(rng.uniform(*TURN_STEER))
            if steer != 0.0:
                sign = -sign  # alternating arcs keep the rover near its start
            segment = CommandSegment(float(rng.uniform(*SEGMENT_S)), throttle, steer)
        segments.append(segment)
        total += segment.duration_s
    return CommandProfile(tuple(segments))


#: The manoeuvres of ``Drive.manoeuvres``: (name, duration s, throttle share, steer), throttle as a
#: share of the drive's; shuffled per seed after the opening start from rest.
MANOEUVRES = (
    ("stop", 1.5, 0.0, 0.0),
    ("straight", 3.0, 1.0, 0.0),
    ("full lock left", 4.0, 1.0, 1.0),
    ("full lock right", 4.0, 1.0, -1.0),
    ("reverse", 3.0, -1.0, 0.0),
    ("reverse at full lock", 3.0, -1.0, 1.0),
    ("quarter speed", 3.0, 0.25, 0.0),
    ("half speed", 3.0, 0.5, 0.0),
)


def _manoeuvres(rng: np.random.Generator, throttle: float, duration_s: float) -> CommandProfile:
    """Rest, then the :data:`MANOEUVRES` in seeded orders, each followed by a stop, until ``duration_s``."""
    segments = [CommandSegment(1.0, 0.0, 0.0)]
    total = 1.0
    while total < duration_s:
        for k in rng.permutation(len(MANOEUVRES)):
            _, seconds, share, steer = MANOEUVRES[k]
            segments.append(CommandSegment(seconds, float(np.clip(share * throttle, -1.0, 1.0)), steer))
            segments.append(CommandSegment(1.0, 0.0, 0.0))  # every manoeuvre starts from rest
            total += seconds + 1.0
    return CommandProfile(tuple(segments))


def _drive_profile(
    rng: np.random.Generator, rover: RoverConfig, duration_s: float, drive: Drive
) -> CommandProfile:
    """The flat and rocky scenarios' commands: the meander, or the manoeuvres."""
    throttle = drive.throttle(rover)
    return (_manoeuvres if drive.manoeuvres else _meander)(rng, throttle, duration_s)


def _start_jitter(rng: np.random.Generator) -> tuple[tuple[float, float], float]:
    y = float(rng.uniform(-START_LATERAL_JITTER_M, START_LATERAL_JITTER_M))
    yaw = float(rng.uniform(-START_HEADING_JITTER_RAD, START_HEADING_JITTER_RAD))
    return (0.0, y), yaw


def _draw_flat(
    rng: np.random.Generator, terrain_seed: int, rover: RoverConfig, duration_s: float, drive: Drive
) -> dict:
    start, yaw = _start_jitter(rng)
    return dict(
        terrain=TerrainConfig(kind="flat"),
        terrain_seed=0,
        hazard=None,
        start_xy_m=start,
        start_yaw_rad=yaw,
        profile=_drive_profile(rng, rover, duration_s, drive),
    )


def _draw_rocky(
    rng: np.random.Generator, terrain_seed: int, rover: RoverConfig, duration_s: float, drive: Drive
) -> dict:
    start, yaw = _start_jitter(rng)
    # Every lane's start stays clear of rocks, whatever the rover count, so the ground does not
    # depend on how many rovers drive on it.
    keep = tuple((0.0, i * LANE_SPACING_M, START_CLEAR_RADIUS_M) for i in range(MAX_LANES))
    centre = (ROCKY_SIZE_M[0] / 2 - ROCKY_BEHIND_START_M, (MAX_LANES - 1) * LANE_SPACING_M / 2)
    return dict(
        terrain=TerrainConfig(kind="rocky", size_m=ROCKY_SIZE_M, center_m=centre, keep_clear=keep),
        terrain_seed=terrain_seed,
        hazard=None,
        start_xy_m=start,
        start_yaw_rad=yaw,
        profile=_drive_profile(rng, rover, duration_s, drive),
    )


def _draw_on_hazard(
    rng: np.random.Generator,
    rover: RoverConfig,
    duration_s: float,
    drive: Drive,
    hazard: type,
    x_m: float,
    jitter_m: float,
) -> dict:
    """Flat ground, ``hazard`` across the route near ``x_m`` (jittered), a straight drive onto it.

    Reversing, the hazard lies as far behind the start, turned round to meet the rover's rear.
    """
    if drive.manoeuvres:
        raise ValueError("Drive.manoeuvres applies to the flat and rocky scenarios, not to a hazard's")
    x = x_m + float(rng.uniform(-jitter_m, jitter_m))
    hazard_yaw = float(rng.uniform(-HAZARD_YAW_JITTER_RAD, HAZARD_YAW_JITTER_RAD))
    start, yaw = _start_jitter(rng)
    if drive.reverse:
        x, hazard_yaw = -x, hazard_yaw + math.pi
    profile = CommandProfile((CommandSegment(duration_s, drive.throttle(rover), 0.0),))
    return dict(
        terrain=TerrainConfig(kind="flat"),
        terrain_seed=0,
        hazard=hazard(position_m=(x, 0.0), yaw_rad=hazard_yaw),
        start_xy_m=start,
        start_yaw_rad=yaw,
        profile=profile,
    )


def _draw_high_centered(
    rng: np.random.Generator, terrain_seed: int, rover: RoverConfig, duration_s: float, drive: Drive
) -> dict:
    return _draw_on_hazard(rng, rover, duration_s, drive, HighCenteringRidge, RIDGE_CREST_X_M, RIDGE_JITTER_M)


def _draw_jiggling(
    rng: np.random.Generator, terrain_seed: int, rover: RoverConfig, duration_s: float, drive: Drive
) -> dict:
    return _draw_on_hazard(rng, rover, duration_s, drive, SandTrap, TRAP_WALL_X_M, TRAP_JITTER_M)


#: The named scenarios (read-only).
SCENARIOS: Mapping[str, Scenario] = MappingProxyType(
    {
        "flat": Scenario("flat", "flat ground, meandering drive with stops", 30.0, _draw_flat),
        "rocky": Scenario("rocky", "rocky terrain, meandering drive with stops", 30.0, _draw_rocky),
        "high_centered": Scenario(
            "high_centered",
            "flat driving for about 6 s, then high-centered on a ridge",
            15.0,
            _draw_high_centered,
        ),
        "jiggling": Scenario(
            "jiggling", "drives into a sand trap and jiggles in place, wheels spinning", 25.0, _draw_jiggling
        ),
    }
)


def make_scenario(
    name: str,
    seed: int,
    duration_s: float | None = None,
    *,
    terrain_seed: int | None = None,
    rover: RoverConfig | None = None,
    drive: Drive | None = None,
) -> ScenarioInstance:
    """Draw scenario ``name`` for ``seed``.

    Args:
        name: one of :data:`SCENARIO_NAMES`.
        seed: non-negative integer; the same seed gives the same instance.
        duration_s: recording length (default: the scenario's); the command
            profile covers at least this long.
        terrain_seed: pin the rocky ground's shape (default: drawn from ``seed``),
            e.g. to run several seeds on one ground without rebuilding it.
        rover: the rover the commands are scaled for (nominal throttle).
        drive: speed, direction and manoeuvres (default: forward at the nominal speed). A slower
            drive onto a hazard lasts proportionally longer by default, so it still gets there.
    """
    if name not in SCENARIOS:
        raise ValueError(f"scenario must be one of {SCENARIO_NAMES}, got {name!r}")
    spec = SCENARIOS[name]
    placement_seq, terrain_seq, _ = seed_streams(seed)
    rover = rover if rover is not None else RoverConfig()
    if not isinstance(rover, RoverConfig):
        raise ValueError(f"rover must be a RoverConfig, got {rover!r}")
    drive = drive if drive is not None else Drive()
    if not isinstance(drive, Drive):
        raise ValueError(f"drive must be a Drive, got {drive!r}")
    scale = drive.time_scale(rover) if name in ("high_centered", "jiggling") else 1.0
    duration = (
        spec.default_duration_s * scale
        if duration_s is None
        else positive_float("make_scenario.duration_s", duration_s)
    )
    if terrain_seed is None:
        terrain_seed = int(terrain_seq.generate_state(1)[0])
    elif (
        isinstance(terrain_seed, bool) or not isinstance(terrain_seed, (int, np.integer)) or terrain_seed < 0
    ):
        raise ValueError(f"terrain_seed must be a non-negative integer or None, got {terrain_seed!r}")
    parts = spec.draw(np.random.default_rng(placement_seq), int(terrain_seed), rover, duration, drive)
    return ScenarioInstance(name=name, seed=int(seed), duration_s=duration, **parts)
