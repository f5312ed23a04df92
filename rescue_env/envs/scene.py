"""The physical scene of a mission episode: its ground and hazards, from the mission's layout."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from rescue_env.mission.config import MissionConfig
from rescue_env.mission.layout import HazardPlacement, MissionLayout
from rescue_env.mission.world_config import WorldConfig
from rescue_env.sim.hazards import HighCenteringRidge, SandTrap
from rescue_env.sim.height_patch import HeightPatch
from rescue_env.sim.terrain import TerrainConfig
from rescue_env.sim.world import Scene, Start, World

#: Hazard class of each hazard kind a layout can place.
HAZARDS = {"high_centered": HighCenteringRidge, "jiggling": SandTrap}
#: Where ``start="behind_victim"`` puts the helper: this far behind the victim's centre on its lane, m
#: (1 m of gap plus the two half-lengths' difference of centre to tow point).
BEHIND_VICTIM_M = 1.0 + 0.84


def make_hazard(placement: HazardPlacement, world: WorldConfig | None = None):
    """The hazard object a layout's placement names, shaped by ``world`` (default: the hazards' own)."""
    if placement.kind not in HAZARDS:
        raise ValueError(f"hazard kind must be one of {tuple(HAZARDS)}, got {placement.kind!r}")
    world = world if world is not None else WorldConfig()
    return world.hazard(placement.kind, placement.position_m, placement.yaw_rad)


def mission_terrain_config(
    cfg: MissionConfig, layout: MissionLayout, terrain_kind: str, hazard, more_hazards: tuple = ()
) -> TerrainConfig:
    """The ground of a mission: flat, or rocky over the lanes with starts, routes and hazards kept clear.

    Only un-jittered lane geometry enters (nominal starts, routes), so the same
    ``terrain_seed`` gives the same ground whatever the episode seed.
    """
    ground = cfg.world.ground()
    if terrain_kind == "flat":
        return TerrainConfig(kind="flat", friction=ground["friction"])
    lc = cfg.layout
    points = np.concatenate([np.asarray(r) for r in layout.routes])
    lo, hi = points.min(axis=0) - 2.0, points.max(axis=0) + 2.0
    keep = [(float(lc.start_x_m), float(r[0, 1]), 1.2) for r in layout.routes]
    for h in (hazard, *more_hazards) if hazard is not None else ():
        keep.append((float(h.position_m[0]), float(h.position_m[1]), float(h.clear_radius_m)))
    segments = []
    for r in layout.routes:
        for k in range(len(r)):
            a, b = r[k], r[(k + 1) % len(r)]
            segments.append((float(a[0]), float(a[1]), float(b[0]), float(b[1]), 1.0))
    size = float(max(hi - lo))
    return TerrainConfig(
        kind="rocky",
        size_m=(size, size),
        center_m=(float((lo[0] + hi[0]) / 2), float((lo[1] + hi[1]) / 2)),
        keep_clear=tuple(keep),
        clear_segments=tuple(segments),
        **ground,
    )


def mission_scene(cfg: MissionConfig, layout: MissionLayout, terrain_kind: str, terrain_seed: int) -> Scene:
    """The world a mission episode runs in: one hazard per victim of the layout."""
    hazards = tuple(make_hazard(placement, cfg.world) for placement in layout.hazards)
    hazard, more = (hazards[0], hazards[1:]) if hazards else (None, ())
    return Scene(mission_terrain_config(cfg, layout, terrain_kind, hazard, more), terrain_seed, hazard, more)


def layout_starts(layout: MissionLayout) -> list[Start]:
    """Every rover's start ``((x, y), yaw)`` of a layout."""
    return [
        ((float(xy[0]), float(xy[1])), float(yaw))
        for xy, yaw in zip(layout.start_xy_m, layout.start_yaw_rad, strict=True)
    ]


def behind_victim(layout: MissionLayout) -> MissionLayout:
    """Start the nearest rover that is no victim behind the (first) victim on its lane, facing away."""
    if layout.victim is None:
        raise ValueError("reset option start='behind_victim' needs a hazard scenario (a victim)")
    v = layout.agents.index(layout.victim)
    others = [i for i, a in enumerate(layout.agents) if a not in layout.victims]
    r = min(others, key=lambda i: (abs(layout.start_xy_m[i, 1] - layout.start_xy_m[v, 1]), i))
    xy = layout.start_xy_m.copy()
    yaw = layout.start_yaw_rad.copy()
    xy[r] = xy[v] - np.array([BEHIND_VICTIM_M, 0.0])
    yaw[r] = math.pi
    return replace(layout, start_xy_m=xy, start_yaw_rad=yaw)


def height_patch(world: World, size: int, spacing_m: float) -> HeightPatch:
    """The height-patch sampler of a built world; a hazard with a shaped top counts by its profile."""
    profiles, skip = [], set()
    for hazard, body_id in zip(world.hazards, world.hazard_body_ids, strict=True):
        if hazard.has_profile:
            profiles.append(hazard.profile_at)
            skip.add(body_id)
    assert world.terrain is not None
    return HeightPatch(world.terrain, size, spacing_m, profiles, skip)
