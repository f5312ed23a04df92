"""Configuration of ``RoverRescue/ApproachGoal-v0``: :class:`ApproachGoalConfig` and the mission under it.

The task itself (spaces, rewards, episode ends) is :mod:`rescue_env.envs.approach_goal`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Any

from detector.validation import (
    at_least,
    check_known_fields,
    checked,
    instance_of,
    non_negative_float,
    one_of,
    optional,
    positive_float,
    positive_int,
    tuple_of,
    unit_float,
    validate_fields,
)
from rescue_env.mission.config import MissionConfig
from rescue_env.mission.docking_goal import GOAL_SIZE
from rescue_env.mission.layout import LayoutConfig
from rescue_env.sim.scenario_kinds import HAZARD_KINDS, TERRAIN_KINDS

VICTIMS = ("rover_0", "rover_1")
REWARD_KINDS = ("path", "distance")
RESET_OPTIONS = ("fresh",)
#: The latch command the armed claw holds (the tow band above +1/3).
ARMED_TOW = 1.0
#: The site's hazard lies this far ahead of the victim's start: a short run-up.
SITE_HAZARD_DISTANCE_M = 2.5


def goal_mission_config(**overrides: Any) -> MissionConfig:
    """The mission under ApproachGoal-v0: the ``fast`` preset, the sim-fitted detector, fixed hazards.

    Hazards sit ``SITE_HAZARD_DISTANCE_M`` ahead of the victim without jitter, so a site's world
    is the same for every start.
    """
    base = MissionConfig(
        fidelity="fast",
        detector_model="sim",
        layout=LayoutConfig(
            hazard_distance_m=SITE_HAZARD_DISTANCE_M, hazard_distance_jitter_m=0.0, hazard_yaw_jitter_rad=0.0
        ),
    )
    return base.with_overrides(**overrides) if overrides else base


@dataclass(frozen=True)
class ApproachGoalConfig:
    """Configuration of ``RoverRescue/ApproachGoal-v0`` (see :mod:`rescue_env.envs.approach_goal`).

    Attributes:
        mission: the mission underneath; ``None`` = :func:`goal_mission_config`. Its scenario,
            terrain, victim and ``max_cycles`` are set per site.
        hazard_kinds, terrains, victims: the sites are every combination of these.
        terrain_seed: the shape of the rocky ground of the rocky sites.
        max_steps: actions after the SOS before truncation.
        action_repeat: mission control steps (0.1 s) each action holds for.
        pool_size: pooled starts kept per site.
        refresh_probability: chance that an unseeded reset simulates a new start although the
            site's pool is full.
        sos_timeout_s: simulated run-up time before a start is redrawn.
        max_redraws: failed run-ups in a row before reset raises.
        near_start_probability: chance that the rescuer starts behind the victim on its lane.
        near_start_throttle_scale: throttle scale of the run-up's random drive after a near start.
        start_drive_segment_s: (min, max) duration of one random-drive segment of the run-up.
        reward_kind: ``"path"``: the drive the claw still needs to the goal, backing in, at the
            turning radius (:func:`rescue_env.mission.docking_goal.docking_path_m`);
            ``"distance"``: the weighted p-norm of the goal difference (HighwayEnv's parking).
        reward_weights: weights of ``|x|, |y|, |cos a|, |sin a|`` differences (``"distance"``).
        reward_power: exponent of the distance (0.5: sharper near the goal).
        collision_penalty: subtracted for a step that ended in a collision or a flip.
    """

    mission: MissionConfig | None = checked(None, optional(instance_of(MissionConfig)))
    hazard_kinds: tuple[str, ...] = checked(HAZARD_KINDS, tuple_of(one_of(*HAZARD_KINDS), min_length=1))
    terrains: tuple[str, ...] = checked(TERRAIN_KINDS, tuple_of(one_of(*TERRAIN_KINDS), min_length=1))
    victims: tuple[str, ...] = checked(VICTIMS, tuple_of(one_of(*VICTIMS), min_length=1))
    terrain_seed: int = checked(7, at_least(0))
    max_steps: int = checked(150, positive_int)
    # 0.4 s a decision: the rover moves at most 12 cm per action, well inside the 0.3 m capture
    # region, and an episode needs half the decisions (and gradient steps) of 0.2 s ones.
    action_repeat: int = checked(4, positive_int)
    pool_size: int = checked(16, positive_int)
    refresh_probability: float = checked(0.05, unit_float)
    sos_timeout_s: float = checked(40.0, positive_float)
    max_redraws: int = checked(8, positive_int)
    near_start_probability: float = checked(0.0, unit_float)
    near_start_throttle_scale: float = checked(0.3, unit_float)
    start_drive_segment_s: tuple[float, float] = checked((1.0, 3.0), tuple_of(positive_float, length=2))
    reward_weights: tuple[float, ...] = checked(
        (1.0, 1.0, 0.25, 0.25), tuple_of(non_negative_float, length=GOAL_SIZE)
    )
    reward_kind: str = checked("path", one_of(*REWARD_KINDS))
    reward_power: float = checked(0.5, positive_float)
    # Must exceed what the rest of an episode can cost (about sqrt(10 m) per action over a
    # discounted horizon of 20-50 actions), or crashing becomes the cheapest way to end it.
    collision_penalty: float = checked(100.0, non_negative_float)
    _mission_config: MissionConfig = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        validate_fields(self)
        lo, hi = self.start_drive_segment_s
        if lo > hi:
            raise ValueError(f"ApproachGoalConfig.start_drive_segment_s must be (min, max), got {(lo, hi)!r}")
        mission = self.mission if self.mission is not None else goal_mission_config()
        needed = int(math.ceil(self.sos_timeout_s * mission.control_rate_hz))
        needed += self.max_steps * self.action_repeat + 1
        physics = mission.physics_config
        # Every pooled start holds a PyBullet snapshot; the world keeps its own as well.
        snapshots = max(physics.max_snapshots, self.pool_size + 4)
        mission = replace(
            mission,
            max_cycles=max(mission.max_cycles, needed),
            physics=replace(physics, max_snapshots=snapshots),
        )
        object.__setattr__(self, "_mission_config", mission)

    @property
    def mission_config(self) -> MissionConfig:
        """The mission in force (``mission`` with room for the run-up, the episode and the pool)."""
        return self._mission_config

    @property
    def sites(self) -> tuple[tuple[str, str, str], ...]:
        """Every ``(hazard kind, terrain, victim)`` site, in a fixed order."""
        return tuple((h, t, v) for h in self.hazard_kinds for t in self.terrains for v in self.victims)

    @classmethod
    def quick(cls, **overrides: Any) -> ApproachGoalConfig:
        """A cheap variant for tests and examples: one flat ridge site, the hazard 1.5 m ahead."""
        mission = goal_mission_config(
            layout=LayoutConfig(
                hazard_distance_m=1.5, hazard_distance_jitter_m=0.0, hazard_yaw_jitter_rad=0.0
            )
        )
        base = {
            "mission": mission,
            "terrains": ("flat",),
            "hazard_kinds": ("high_centered",),
            "victims": ("rover_1",),
            "max_steps": 60,
            "pool_size": 4,
        }
        return cls(**{**base, **overrides})

    def with_overrides(self, **overrides: Any) -> ApproachGoalConfig:
        """A copy with some fields replaced; an unknown field is a ``TypeError``, as for a keyword."""
        check_known_fields("ApproachGoalConfig", overrides, (f.name for f in fields(self) if f.init))
        return replace(self, **overrides)
