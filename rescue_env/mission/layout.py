"""Where the rovers start, which routes they explore, and where the hazards lie.

Pure numpy: a :class:`MissionLayout` is drawn from a seeded
``numpy.random.Generator`` and read by the environment (to place bodies and
the hazard) and by the mission (routes, victim). Nothing here touches PyBullet.

Geometry (world frame, REP-103, metres): rover ``i`` explores its own lane, a
thin closed loop whose first leg runs along +x at ``y_i = (i - (N-1)/2) *
lane_spacing_m`` from ``x = start_x_m`` for ``lane_length_m`` metres; the loop
turns back ``loop_width_m`` to the lane's left, so neighbouring lanes never
overlap as long as ``loop_width_m < lane_spacing_m``. In a hazard scenario each
victim (one by default, see :func:`check_victims`) has its own hazard across its
first leg, ``hazard_distance_m`` ahead of its start (each jittered on its own),
so every victim drives straight onto its hazard at nominal speed.

Scenarios are the :class:`~rescue_env.sim.scenario_kinds.Scenario` kinds
(``flat``, ``rocky``, ``high_centered``, ``jiggling``). Which hazard class a
:class:`~rescue_env.sim.scenario_kinds.HazardKind` builds is decided by the
environment; the layout only carries the kind and the pose.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from detector.validation import (
    checked,
    finite_float,
    non_negative_float,
    positive_float,
    validate_fields,
)
from rescue_env.sim.scenario_kinds import HazardKind, Scenario, parse_scenario

#: The hazard kinds a victim can meet (``MissionConfig.victim_hazards``).
HAZARD_KINDS: tuple[str, ...] = tuple(k.value for k in HazardKind)


def agent_names(num_rovers: int) -> tuple[str, ...]:
    """The agents' names in index order: ``rover_0``, ``rover_1`` and so on."""
    return tuple(f"rover_{i}" for i in range(num_rovers))


def victim_count(victims: Sequence[str] | None, num_victims: int | None) -> int:
    """How many victims an episode has: ``num_victims``, else ``len(victims)``, else 1."""
    if num_victims is not None:
        return num_victims
    return len(victims) if victims is not None else 1


def check_victims(
    owner: str,
    agents: tuple[str, ...],
    victim: str | None,
    victims: Sequence[str] | None,
    num_victims: int | None,
    victim_hazards: Sequence[str] | None = None,
) -> None:
    """Raise ``ValueError`` naming ``owner``'s field and value unless the victim settings fit ``agents``.

    ``victim`` names the first victim, ``victims`` every victim (not both); ``num_victims`` is at
    most one less than the rovers, so one is free to rescue; ``victim_hazards`` has one kind per
    victim.
    """
    if victim is not None and victim not in agents:
        raise ValueError(f"{owner}.victim must be None or one of {agents}, got {victim!r}")
    if victim is not None and victims is not None:
        raise ValueError(f"{owner}: set victim ({victim!r}) or victims ({tuple(victims)!r}), not both")
    if victims is not None:
        for name in victims:
            if name not in agents:
                raise ValueError(f"{owner}.victims must name rovers of {agents}, got {tuple(victims)!r}")
        twice = sorted({name for name in victims if list(victims).count(name) > 1})
        if twice:
            raise ValueError(f"{owner}.victims names {twice[0]!r} twice: {tuple(victims)!r}")
        if num_victims is not None and num_victims != len(victims):
            raise ValueError(
                f"{owner}.num_victims ({num_victims!r}) must equal the number of victims "
                f"({len(victims)}), got victims={tuple(victims)!r}"
            )
    count = victim_count(victims, num_victims)
    if count > len(agents) - 1:
        field_name = "num_victims" if num_victims is not None else "victims"
        value = num_victims if num_victims is not None else tuple(victims or ())
        raise ValueError(
            f"{owner}.{field_name} allows at most num_rovers - 1 = {len(agents) - 1} victims, "
            f"so a rover is free to rescue, got {value!r}"
        )
    if victim_hazards is not None and len(victim_hazards) != count:
        raise ValueError(
            f"{owner}.victim_hazards must give one hazard kind per victim ({count}), "
            f"got {tuple(victim_hazards)!r}"
        )


@dataclass(frozen=True)
class LayoutConfig:
    """Placement of lanes and the hazard (metres, radians; world frame).

    Attributes:
        lane_spacing_m: distance between neighbouring lanes' first legs (along y).
        lane_length_m: length of a lane's first leg (along +x).
        loop_width_m: how far a lane's loop turns back to its left; below ``lane_spacing_m``.
        start_x_m: x of every rover's start and of each lane's first leg.
        hazard_distance_m: the hazard's distance ahead of the victim's start along its first leg.
        hazard_distance_jitter_m: half-width of the uniform jitter on that distance.
        start_lateral_jitter_m, start_heading_jitter_rad: half-widths of the
            uniform jitter on each rover's start y and heading.
        hazard_yaw_jitter_rad: half-width of the uniform jitter on the hazard's yaw.
        hazard_lateral_offset_m: the hazard's offset from the victim's lane centre line, to its
            left (positive) or right; at a few tenths of a metre the victim meets it with one side
            only. Below half ``lane_spacing_m``.
    """

    lane_spacing_m: float = checked(5.0, positive_float)
    lane_length_m: float = checked(10.0, positive_float)
    loop_width_m: float = checked(2.5, positive_float)
    start_x_m: float = checked(-5.0, finite_float)
    # 3.5 m ahead (about 14 s at the nominal 0.25 m/s) leaves a sand trap's 1.8 m channel
    # mouth well ahead of the victim's start.
    hazard_distance_m: float = checked(3.5, positive_float)
    hazard_distance_jitter_m: float = checked(0.4, non_negative_float)
    start_lateral_jitter_m: float = checked(0.08, non_negative_float)
    start_heading_jitter_rad: float = checked(0.04, non_negative_float)
    hazard_yaw_jitter_rad: float = checked(0.05, non_negative_float)
    hazard_lateral_offset_m: float = checked(0.0, finite_float)

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.loop_width_m >= self.lane_spacing_m:
            raise ValueError(
                f"LayoutConfig.loop_width_m ({self.loop_width_m!r}) must be below lane_spacing_m "
                f"({self.lane_spacing_m!r}) or neighbouring lanes overlap"
            )
        if abs(self.hazard_lateral_offset_m) >= self.lane_spacing_m / 2:
            raise ValueError(
                f"LayoutConfig.hazard_lateral_offset_m must be within half lane_spacing_m "
                f"({self.lane_spacing_m / 2!r}) of the lane, got {self.hazard_lateral_offset_m!r}"
            )
        if self.hazard_distance_m + self.hazard_distance_jitter_m >= self.lane_length_m:
            raise ValueError(
                f"LayoutConfig.hazard_distance_m + hazard_distance_jitter_m must stay within lane_length_m "
                f"({self.lane_length_m!r}), got {self.hazard_distance_m!r} + "
                f"{self.hazard_distance_jitter_m!r}"
            )

    def half_extent_m(self, num_rovers: int) -> float:
        """Half side of a square centred on the origin that holds every lane with a margin."""
        ys = (num_rovers - 1) / 2 * self.lane_spacing_m + self.loop_width_m
        xs = max(abs(self.start_x_m), abs(self.start_x_m + self.lane_length_m))
        return float(max(xs, ys) + 3.0)


@dataclass(frozen=True)
class HazardPlacement:
    """Which hazard goes where: world (x, y) of its centre in m, yaw in rad."""

    kind: HazardKind
    position_m: tuple[float, float]
    yaw_rad: float


@dataclass(frozen=True)
class MissionLayout:
    """Everything the seed decides about an episode's geometry.

    ``victims`` and ``hazards`` pair up: ``hazards[k]`` lies on the lane of ``victims[k]``;
    ``victim`` and ``hazard`` are the first of each (``None`` without a hazard). Left empty,
    they are ``victim`` and ``hazard`` alone.
    """

    agents: tuple[str, ...]
    start_xy_m: np.ndarray  # (N, 2)
    start_yaw_rad: np.ndarray  # (N,)
    routes: tuple[np.ndarray, ...]  # per rover, (M, 2) closed loop of waypoints
    scenario: Scenario
    victim: str | None
    hazard: HazardPlacement | None
    extra: dict = field(default_factory=dict)
    victims: tuple[str, ...] = ()
    hazards: tuple[HazardPlacement, ...] = ()

    def __post_init__(self) -> None:
        if not self.victims and self.victim is not None:
            object.__setattr__(self, "victims", (self.victim,))
        if not self.hazards and self.hazard is not None:
            object.__setattr__(self, "hazards", (self.hazard,))


def lane_route(y_m: float, config: LayoutConfig) -> np.ndarray:
    """The closed loop of one lane: first leg along +x, return leg on its left."""
    x0, x1 = config.start_x_m, config.start_x_m + config.lane_length_m
    w = config.loop_width_m
    # Corners are cut so each turn needs a radius well above the rover's 1 m minimum.
    return np.array(
        [
            [x0 + 1.0, y_m],
            [x1 - w / 2, y_m],
            [x1, y_m + w / 2],
            [x1 - w / 2, y_m + w],
            [x0 + w / 2, y_m + w],
            [x0 - w / 2 + 0.5, y_m + w / 2],
        ],
        dtype=float,
    )


def make_layout(
    scenario: str,
    num_rovers: int,
    victim: str | None,
    rng: np.random.Generator,
    config: LayoutConfig | None = None,
    *,
    victims: Sequence[str] | None = None,
    num_victims: int | None = None,
    victim_hazards: Sequence[str] | None = None,
) -> MissionLayout:
    """Draw a layout (see :func:`check_victims` for the victim arguments).

    Victims not named are picked from ``rng`` among the other rovers (hazard scenarios only);
    ``victim_hazards`` gives each victim its hazard kind, by default the scenario's.
    """
    config = config if config is not None else LayoutConfig()
    kind = parse_scenario(scenario)
    if isinstance(num_rovers, bool) or not isinstance(num_rovers, int) or num_rovers < 2:
        raise ValueError(f"num_rovers must be an int >= 2, got {num_rovers!r}")
    agents = agent_names(num_rovers)
    if victim is not None and victim not in agents:
        raise ValueError(f"victim must be one of {agents} or None, got {victim!r}")
    check_victims("make_layout", agents, victim, victims, num_victims, victim_hazards)
    count = victim_count(victims, num_victims)
    # Always draw the same number of values, so the stream does not depend on the scenario. The
    # first victim's draws come first, as with one victim, so a one-victim layout is the same
    # whatever the victim settings.
    victim_draw = int(rng.integers(num_rovers))
    lateral = rng.uniform(-1.0, 1.0, num_rovers) * config.start_lateral_jitter_m
    heading = rng.uniform(-1.0, 1.0, num_rovers) * config.start_heading_jitter_rad
    hazard_jitter = [rng.uniform(-1.0, 1.0) * config.hazard_distance_jitter_m]
    hazard_yaw = [rng.uniform(-1.0, 1.0) * config.hazard_yaw_jitter_rad]
    more_draws = []
    for _ in range(count - 1):
        more_draws.append(float(rng.uniform()))
        hazard_jitter.append(rng.uniform(-1.0, 1.0) * config.hazard_distance_jitter_m)
        hazard_yaw.append(rng.uniform(-1.0, 1.0) * config.hazard_yaw_jitter_rad)

    lanes = (np.arange(num_rovers) - (num_rovers - 1) / 2) * config.lane_spacing_m
    start_xy = np.stack([np.full(num_rovers, config.start_x_m), lanes + lateral], axis=1)
    routes = tuple(lane_route(float(y), config) for y in lanes)

    chosen: list[str] = []
    hazards: list[HazardPlacement] = []
    if kind.hazard_kind is not None:
        if victims is not None:
            chosen = list(victims)
        else:
            chosen = [victim if victim is not None else agents[victim_draw]]
            for u in more_draws:
                others = [a for a in agents if a not in chosen]
                chosen.append(others[min(int(u * len(others)), len(others) - 1)])
        kinds = list(victim_hazards) if victim_hazards is not None else [kind.hazard_kind] * count
        for k, name in enumerate(chosen):
            i = agents.index(name)
            x = config.start_x_m + config.hazard_distance_m + hazard_jitter[k]
            # The hazard lies on the lane's centre line (plus the configured offset); the start
            # jitter gives the approach its offset.
            y = lanes[i] + config.hazard_lateral_offset_m
            hazards.append(
                HazardPlacement(
                    kind=HazardKind(kinds[k]), position_m=(float(x), float(y)), yaw_rad=float(hazard_yaw[k])
                )
            )
    return MissionLayout(
        agents=agents,
        start_xy_m=start_xy,
        start_yaw_rad=heading,
        routes=routes,
        scenario=kind,
        victim=chosen[0] if chosen else None,
        hazard=hazards[0] if hazards else None,
        victims=tuple(chosen),
        hazards=tuple(hazards),
    )
