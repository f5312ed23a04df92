"""Where the rovers start, which routes they explore, and where the hazard lies.

Pure numpy: a :class:`MissionLayout` is drawn from a seeded
``numpy.random.Generator`` and read by the environment (to place bodies and
the hazard) and by the mission (routes, victim). Nothing here touches PyBullet.

Geometry (world frame, REP-103, metres): rover ``i`` explores its own lane, a
thin closed loop whose first leg runs along +x at ``y_i = (i - (N-1)/2) *
lane_spacing_m`` from ``x = start_x_m`` for ``lane_length_m`` metres; the loop
turns back ``loop_width_m`` to the lane's left, so neighbouring lanes never
overlap as long as ``loop_width_m < lane_spacing_m``. In a hazard scenario the
hazard sits across the victim's first leg, ``hazard_distance_m`` ahead of its
start (jittered), so the victim drives straight onto it at nominal speed.

Scenario kinds (:data:`SCENARIO_KINDS`):

* ``flat``: flat ground, no hazard; a false-alarm check.
* ``rocky``: rocky terrain, no hazard.
* ``high_centered``: a ridge that high-centres the victim (belly on the crest).
* ``jiggling``: a trap where the victim's wheels dig and the body rocks without progress.

Which hazard class a kind builds is decided by the environment from
:data:`HAZARD_KINDS`; the layout only carries the kind and the pose.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

SCENARIO_KINDS = ("flat", "rocky", "high_centered", "jiggling")
#: Scenario kinds that place a hazard on the victim's route.
HAZARD_KINDS = ("high_centered", "jiggling")


def agent_names(num_rovers: int) -> tuple[str, ...]:
    return tuple(f"rover_{i}" for i in range(num_rovers))


@dataclass(frozen=True)
class LayoutConfig:
    """Placement of lanes and the hazard (metres, radians)."""

    lane_spacing_m: float = 5.0
    lane_length_m: float = 10.0
    loop_width_m: float = 2.5
    start_x_m: float = -5.0
    # 3.5 m ahead (about 14 s at the nominal 0.25 m/s) leaves a sand trap's 1.8 m channel
    # mouth well ahead of the victim's start.
    hazard_distance_m: float = 3.5
    hazard_distance_jitter_m: float = 0.4
    start_lateral_jitter_m: float = 0.08
    start_heading_jitter_rad: float = 0.04
    hazard_yaw_jitter_rad: float = 0.05

    def __post_init__(self) -> None:
        for name in ("lane_spacing_m", "lane_length_m", "loop_width_m", "hazard_distance_m"):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0:
                raise ValueError(f"LayoutConfig.{name} must be positive and finite, got {value!r}")
        for name in (
            "hazard_distance_jitter_m",
            "start_lateral_jitter_m",
            "start_heading_jitter_rad",
            "hazard_yaw_jitter_rad",
        ):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0:
                raise ValueError(f"LayoutConfig.{name} must be >= 0 and finite, got {value!r}")
        if not math.isfinite(self.start_x_m):
            raise ValueError(f"LayoutConfig.start_x_m must be finite, got {self.start_x_m!r}")
        if self.loop_width_m >= self.lane_spacing_m:
            raise ValueError(
                f"LayoutConfig.loop_width_m ({self.loop_width_m!r}) must be below lane_spacing_m "
                f"({self.lane_spacing_m!r}) or neighbouring lanes overlap"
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
    kind: str
    position_m: tuple[float, float]
    yaw_rad: float


@dataclass(frozen=True)
class MissionLayout:
    """Everything the seed decides about an episode's geometry."""

    agents: tuple[str, ...]
    start_xy_m: np.ndarray  # (N, 2)
    start_yaw_rad: np.ndarray  # (N,)
    routes: tuple[np.ndarray, ...]  # per rover, (M, 2) closed loop of waypoints
    scenario: str
    victim: str | None
    hazard: HazardPlacement | None
    extra: dict = field(default_factory=dict)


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
) -> MissionLayout:
    """Draw a layout. ``victim=None`` picks the victim from ``rng`` (hazard scenarios only)."""
    config = config if config is not None else LayoutConfig()
    if scenario not in SCENARIO_KINDS:
        raise ValueError(f"scenario must be one of {SCENARIO_KINDS}, got {scenario!r}")
    if not isinstance(num_rovers, int) or num_rovers < 2:
        raise ValueError(f"num_rovers must be an int >= 2, got {num_rovers!r}")
    agents = agent_names(num_rovers)
    if victim is not None and victim not in agents:
        raise ValueError(f"victim must be one of {agents} or None, got {victim!r}")
    # Always draw the same number of values, so the stream does not depend on the scenario.
    victim_draw = int(rng.integers(num_rovers))
    lateral = rng.uniform(-1.0, 1.0, num_rovers) * config.start_lateral_jitter_m
    heading = rng.uniform(-1.0, 1.0, num_rovers) * config.start_heading_jitter_rad
    hazard_jitter = rng.uniform(-1.0, 1.0) * config.hazard_distance_jitter_m
    hazard_yaw = rng.uniform(-1.0, 1.0) * config.hazard_yaw_jitter_rad

    lanes = (np.arange(num_rovers) - (num_rovers - 1) / 2) * config.lane_spacing_m
    start_xy = np.stack([np.full(num_rovers, config.start_x_m), lanes + lateral], axis=1)
    routes = tuple(lane_route(float(y), config) for y in lanes)

    hazard = None
    chosen = None
    if scenario in HAZARD_KINDS:
        chosen = victim if victim is not None else agents[victim_draw]
        i = agents.index(chosen)
        x = config.start_x_m + config.hazard_distance_m + hazard_jitter
        # The hazard lies on the lane's centre line; the start jitter gives the approach its offset.
        hazard = HazardPlacement(
            kind=scenario, position_m=(float(x), float(lanes[i])), yaw_rad=float(hazard_yaw)
        )
    return MissionLayout(
        agents=agents,
        start_xy_m=start_xy,
        start_yaw_rad=heading,
        routes=routes,
        scenario=scenario,
        victim=chosen,
        hazard=hazard,
    )


def detour_route(
    route: np.ndarray, centre_xy: np.ndarray, clearance_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """The route with every waypoint inside ``clearance_m`` of a hazard pushed out of it.

    Used after a rescue so the freed victim does not drive back onto the hazard
    it was pulled off: waypoints near the reported hazard move radially (or to
    the route's left when a waypoint sits on the centre) to the clearance
    circle, and two side-step waypoints are inserted on every leg that crosses it.

    Returns:
        ``(new_route, starts)``: the new (M', 2) loop, and for each original
        waypoint ``k`` the index of its (pushed) copy in ``new_route``; the
        side-steps of leg ``k`` follow it.
    """
    route = np.asarray(route, dtype=float)
    centre = np.asarray(centre_xy, dtype=float)
    if not np.isfinite(clearance_m) or clearance_m <= 0:
        raise ValueError(f"clearance_m must be positive and finite, got {clearance_m!r}")
    out: list[np.ndarray] = []
    starts = np.zeros(len(route), dtype=int)
    m = len(route)
    for k in range(m):
        a, b = route[k], route[(k + 1) % m]
        starts[k] = len(out)
        out.append(_push_out(a, centre, clearance_m, b - a))
        seg = b - a
        length2 = float(seg @ seg)
        if length2 <= 0:
            continue
        s = float(np.clip((centre - a) @ seg / length2, 0.0, 1.0))
        closest = a + s * seg
        if 0.0 < s < 1.0 and np.linalg.norm(closest - centre) < clearance_m:
            # Step around on the leg's left, the side every lane loop turns to.
            normal = np.array([-seg[1], seg[0]]) / math.sqrt(length2)
            tangent = seg / math.sqrt(length2)
            out.append(centre - tangent * clearance_m * 0.7 + normal * clearance_m)
            out.append(centre + tangent * clearance_m * 0.7 + normal * clearance_m)
    return np.array(out), starts


def _push_out(p: np.ndarray, centre: np.ndarray, clearance_m: float, direction: np.ndarray) -> np.ndarray:
    d = p - centre
    dist = float(np.linalg.norm(d))
    if dist >= clearance_m:
        return p
    if dist < 1e-9:
        n = float(np.linalg.norm(direction))
        d = np.array([-direction[1], direction[0]]) / n if n > 0 else np.array([0.0, 1.0])
        dist = 1.0
    return centre + d / dist * clearance_m
