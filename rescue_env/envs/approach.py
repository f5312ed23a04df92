"""The rescue mission seen by the rescuer: the single-agent Gymnasium task ``RoverRescue/Approach-v0``.

## Description

One episode is the rescuer's part of a rescue mission (:mod:`rescue_env.envs.mission_env`),
from the moment it receives the SOS to the moment its claw latches on the
victim's tow point. Everything before that runs through the mission's own
machinery at every reset, with real physics and the real detector: the victim,
driven by the environment's own traffic drivers
(:class:`rescue_env.mission.drivers.TrafficDrivers`), explores its lane at the
nominal speed, drives onto the hazard and gets stuck through contacts and
friction; its onboard detector raises the alarm; the SOS crosses the lossy,
delayed radio channel; the nearest free rover receives it and becomes the
rescuer. That rover is the agent. Every other rover is driven by the
environment for the whole episode (the victim stops, rocks briefly, then
waits).

## Action and Observation Spaces

Exactly the multi-agent env's (same ``Box`` bounds, same
:data:`rescue_env.mission.observation.OBS_LAYOUT`), so a policy trained here drives a
rescuer in ``RoverRescue/Mission-v0`` unchanged: action ``Box(-1, 1, (3,),
float32)`` = throttle, steer, tow command (release below -1/3, hold, latch
above +1/3); observation ``Box(float32)`` of ``OBS_SIZE`` (97) components, see
:mod:`rescue_env.mission.observation` for every component with its units. A NaN,
infinite or wrongly shaped action raises ``ValueError``.

## Starting State

Drawn from the seed (``reset(seed=s)``; unseeded resets continue the stream):

* hazard kind: ``high_centered`` (a ridge) or ``jiggling`` (a sand trap), from
  :attr:`ApproachConfig.hazard_kinds`;
* terrain: ``flat`` or ``rocky`` (a new rocky ground per seed), from
  :attr:`ApproachConfig.terrains`;
* which rover is the victim, the layout's jitter (start offsets, hazard
  position and yaw) and the sensor and radio noise;
* distance and heading of the rescuer when the SOS arrives: while the victim
  drives onto the hazard, every other rover runs a seeded random drive
  (piecewise-constant throttle and steering, :attr:`ApproachConfig.start_drive_segment_s`)
  from its lane start (about ``lane_spacing_m`` = 5 m from the victim's lane),
  so it receives the SOS about 5 to 6 m from the victim (4.97 to 6.0 m over seeds 0-11), facing any way and
  possibly moving. With probability :attr:`ApproachConfig.near_start_probability`
  (0 by default; a training curriculum) it starts instead 1 m behind the
  victim facing away from it (the mission's ``start="behind_victim"`` reset
  option) and its random drive is gentler (throttle scaled by
  :attr:`ApproachConfig.near_start_throttle_scale`), so it receives the SOS
  3 to 5 m behind the victim, roughly lined up for a reverse into the hook.

The victim's approach to the hazard is shortened (hazard 2.5 m ahead of its
start instead of the mission's 3.5 m, :func:`approach_mission_config`); this
changes only how long the pre-SOS phase lasts. If the pre-SOS phase goes wrong
(a collision or flip of another rover, or no SOS within ``sos_timeout_s``),
the start is redrawn from the same stream, so a seed always gives the same
episode.

## Rewards

Per step, as a Python float: the mission's own rescuer reward
(:mod:`rescue_env.mission.rules`: +1 per metre the claw gets closer to the victim's
tow point, -0.05 per second, +5 at the latch, -0.2 per step in a collision,
-20 for a flip), plus

* a docking shaping term ``Phi(s') - Phi(s)`` with the potential
  ``Phi = -min(L_dubins, d + heading_weight_m_per_rad * dpsi + lateral_weight * e)``,
  where for the
  rescuer's centre and the docking pose (:func:`rescue_env.mission.docking.docking_goal_pose`
  on the victim's true pose: claw ``dock_gap_m`` from the hook, facing it)
  ``L_dubins`` is the length of the shortest path at the rover's minimum
  turning radius that ends there backing in (a reversed Dubins path), ``d`` the
  straight distance, ``dpsi`` the heading error and ``e`` the offset from the
  docking axis. The claw distance alone
  pays for backing straight at the hook from wherever the rescuer is, which
  mostly ends beside the victim, misaligned, where every way on first costs
  distance: a learned rescuer stalls there. The path length falls by one per
  metre along a feasible approach, U-turn included; it is the shorter of the
  path backing straight in and the one-cusp paths that first drive out (in
  the other gear) to a pre-dock pose on the axis (:data:`PRE_DOCK_M`), as the
  scripted rescuer does, then back in: a stand-in for the Reeds-Shepp length. Near the pose the
  shortest path jumps (a few centimetres off the axis needs a full loop), so
  there the simpler distance-heading-offset sum takes over through the
  ``min``; its offset term pays for pulling forward onto the axis, the
  multi-point turn a rescuer beside a sand trap's mouth needs. Being a
  potential difference, the term changes no optimal policy (Ng et al., 1999);
* ``success_bonus`` (+10) at the latch and ``-failure_penalty`` (-10) when
  the episode ends in a collision or a flip.

The success criterion is the mission's latch rule, untouched: the claw
closes only after the tow command stayed in the latch band for the claw's
0.5 s closing time with the hook within the capture distance (0.3 m) and
angle (45 deg) (:class:`rescue_env.sim.tow_line.TowLine`).

## Episode End

Terminated: success (the line latched, ``info["is_success"]``), or failure:
the rescuer collided (chassis or wheel contact with the other rover, chassis
hitting an obstacle) or flipped, or the mission failed. Truncated: after
``max_steps`` control steps (120 s by default), if the mission hit its
``max_cycles``, or if the victim freed itself before the latch (nothing left
to rescue; ``info["victim_self_freed"]``).

## Info

``is_success``, ``collision``, ``flipped``, ``time_since_sos_s``,
``time_to_dock_s`` (infinite until success), ``claw_distance_m``,
``misalignment_rad``, ``start_distance_m`` (rescuer centre to victim centre at
SOS reception), ``hazard``, ``terrain``, ``victim``, ``rescuer``, ``phase``,
``events`` (the rescuer's mission events this step), ``failure_reason``,
``victim_self_freed``: the same keys at reset and at every step.

## Arguments

``gymnasium.make("RoverRescue/Approach-v0", render_mode=None, config=None, **overrides)``
with ``overrides`` any :class:`ApproachConfig` field, e.g.
``gymnasium.make("RoverRescue/Approach-v0", terrains=("flat",), max_steps=300)``.
``ApproachEnv(env_config)`` takes the fields as one mapping (RLlib's ``EnvContext``);
``render_mode`` and ``config`` are keyword-only.
``reset(options={"hazard": ..., "terrain": ..., "near_start": bool})`` forces
one episode's hazard kind, terrain or start.

## Version History

* v0: initial release. The observation gained the mission's ``dock`` block.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, fields, replace
from typing import Any

import gymnasium
import numpy as np

from detector.validation import (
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
from rescue_env import APPROACH_ENV_ID
from rescue_env.envs.actions import check_action
from rescue_env.envs.run_up import run_up_to_sos
from rescue_env.mission.config import MissionConfig
from rescue_env.mission.docking import docking_goal_pose
from rescue_env.mission.drivers import TrafficDrivers
from rescue_env.mission.dubins import dubins_length_m
from rescue_env.mission.layout import LayoutConfig
from rescue_env.mission.observation import obs_bounds
from rescue_env.sim.physics_config import PhysicsConfig
from rescue_env.sim.rotations import quat_to_matrix
from rescue_env.sim.scenario_kinds import HAZARD_KINDS
from rescue_env.sim.tow_line import capture_geometry

TERRAINS = ("flat", "rocky")
RESET_OPTIONS = ("hazard", "terrain", "near_start")
#: Where the victim's hazard lies ahead of its start in the approach task (the mission's is 3.5 m).
APPROACH_HAZARD_DISTANCE_M = 2.5
APPROACH_HAZARD_JITTER_M = 0.3
#: The physics rate of the task: the shipped policy (agents/policies) was trained and evaluated at
#: 100 Hz, before the ``fast`` preset went to 50 Hz; a new rate is a new task version.
APPROACH_PHYSICS_RATE_HZ = 100.0
#: Distances (m) out along the docking axis of the pre-dock poses the shaping's one-cusp paths pass.
PRE_DOCK_M = np.array([1.0, 1.75, 2.5, 3.5])


def _planar_pose(rover) -> np.ndarray:
    """(x, y, yaw) of a rover's chassis from the simulator (ground truth)."""
    position, quaternion, _, _ = rover.read_base()
    rotation = quat_to_matrix(quaternion)
    return np.array([position[0], position[1], math.atan2(rotation[1, 0], rotation[0, 0])])


def approach_mission_config(**overrides: Any) -> MissionConfig:
    """The mission configuration Approach-v0 runs by default: the ``fast`` fidelity preset with its
    physics at :data:`APPROACH_PHYSICS_RATE_HZ` (100 Hz) instead of the preset's 50 Hz, the
    simulator-fitted detector model (``detector_model="sim"``), and the hazard 2.5 m (+-0.3 m)
    ahead of the victim's start so the pre-SOS phase is short.

    ``max_cycles`` is set by :class:`ApproachConfig` to cover the pre-SOS phase and the approach.
    """
    base = MissionConfig(
        fidelity="fast",
        physics=PhysicsConfig.fast(rate_hz=APPROACH_PHYSICS_RATE_HZ),
        # The model fitted on this simulator's rovers: the scripted victim drives at the nominal
        # 0.25 m/s, where the paper's model (fitted on AutoKrawler data) seldom flags a PyBullet
        # high-centring, and every Approach-v0 episode needs an SOS to start.
        detector_model="sim",
        layout=LayoutConfig(
            hazard_distance_m=APPROACH_HAZARD_DISTANCE_M, hazard_distance_jitter_m=APPROACH_HAZARD_JITTER_M
        ),
    )
    return base.with_overrides(**overrides) if overrides else base


@dataclass(frozen=True)
class ApproachConfig:
    """Configuration of ``RoverRescue/Approach-v0`` (see the module docstring).

    Attributes:
        mission: the mission underneath; ``None`` = :func:`approach_mission_config`.
            Its ``max_cycles`` is raised if needed to cover ``sos_timeout_s`` plus
            ``max_steps``; its ``scenario`` and ``terrain`` are set per episode.
        hazard_kinds: hazard kinds drawn from the seed (subset of ``high_centered``, ``jiggling``).
        terrains: terrain kinds drawn from the seed (subset of ``flat``, ``rocky``).
        max_steps: control steps after the SOS before truncation (1200 = 120 s at 10 Hz: the
            scripted rescuer needs up to about 80 s to back into a sand trap).
        sos_timeout_s: simulated time the pre-SOS phase may take before the start is redrawn.
        max_redraws: how many failed pre-SOS phases in a row are redrawn before reset raises.
        near_start_probability: chance that the rescuer starts 1 m behind the victim instead
            of on its own lane (a curriculum for training; 0 for the task itself).
        near_start_throttle_scale: throttle scale of the random drive after a near start.
        start_drive_segment_s: (min, max) duration of one random-drive segment of the
            pre-SOS phase.
        success_bonus: reward at the latch, on top of the mission's dock bonus.
        failure_penalty: subtracted when the episode ends in a collision or flip.
        heading_weight_m_per_rad: weight of the heading error in the near-pose potential
            (metres of path per radian).
        lateral_weight: weight of the offset from the docking axis in the near-pose potential
            (metres of path per metre of offset).
    """

    mission: MissionConfig | None = checked(None, optional(instance_of(MissionConfig)))
    hazard_kinds: tuple[str, ...] = checked(HAZARD_KINDS, tuple_of(one_of(*HAZARD_KINDS), min_length=1))
    terrains: tuple[str, ...] = checked(TERRAINS, tuple_of(one_of(*TERRAINS), min_length=1))
    max_steps: int = checked(1200, positive_int)
    sos_timeout_s: float = checked(40.0, positive_float)
    max_redraws: int = checked(8, positive_int)
    near_start_probability: float = checked(0.0, unit_float)
    near_start_throttle_scale: float = checked(0.3, unit_float)
    start_drive_segment_s: tuple[float, float] = checked((1.0, 3.0), tuple_of(positive_float, length=2))
    success_bonus: float = checked(10.0, non_negative_float)
    failure_penalty: float = checked(10.0, non_negative_float)
    heading_weight_m_per_rad: float = checked(2.0, non_negative_float)
    lateral_weight: float = checked(2.0, non_negative_float)
    _mission_config: MissionConfig = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        validate_fields(self)
        lo, hi = self.start_drive_segment_s
        if lo > hi:
            raise ValueError(
                f"ApproachConfig.start_drive_segment_s must be (min, max) with min <= max, "
                f"got {self.start_drive_segment_s!r}"
            )
        mission = self.mission if self.mission is not None else approach_mission_config()
        needed = int(math.ceil(self.sos_timeout_s * mission.control_rate_hz)) + int(self.max_steps) + 1
        if mission.max_cycles < needed:
            mission = replace(mission, max_cycles=needed)
        object.__setattr__(self, "_mission_config", mission)

    @classmethod
    def quick(cls, **overrides: Any) -> ApproachConfig:
        """A cheap variant for tests, examples and smoke runs: flat ground, the ridge only, 1.5 m
        ahead of the victim (the SOS comes after about 5 s simulated instead of 10-15 s), 25 s limit."""
        mission = approach_mission_config(
            layout=LayoutConfig(hazard_distance_m=1.5, hazard_distance_jitter_m=0.1)
        )
        base = {
            "mission": mission,
            "terrains": ("flat",),
            "hazard_kinds": ("high_centered",),
            "max_steps": 250,
        }
        return cls(**{**base, **overrides})

    @property
    def mission_config(self) -> MissionConfig:
        """The mission configuration in force (``mission`` with ``max_cycles`` raised if needed)."""
        return self._mission_config

    def with_overrides(self, **overrides: Any) -> ApproachConfig:
        """A copy with some fields replaced (validated again)."""
        check_known_fields("ApproachConfig", overrides, (f.name for f in fields(self) if f.init))
        return replace(self, **overrides)


class ApproachEnv(gymnasium.Env):
    __doc__ = __doc__

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10}

    def __init__(
        self,
        env_config: Any = None,
        *,
        render_mode: str | None = None,
        config: ApproachConfig | None = None,
        **overrides: Any,
    ):
        # RLlib passes its config mapping (an EnvContext) as the first positional argument.
        overrides = {**dict(env_config or {}), **overrides}
        if render_mode not in (None, "human", "rgb_array"):
            raise ValueError(f"render_mode must be None, 'human' or 'rgb_array', got {render_mode!r}")
        if config is not None and not isinstance(config, ApproachConfig):
            raise ValueError(f"config must be an ApproachConfig or None, got {config!r}")
        base = config if config is not None else ApproachConfig()
        self.config = base.with_overrides(**overrides) if overrides else base
        self.render_mode = render_mode
        mission = self.config.mission_config
        low, high = obs_bounds(mission.height_patch_size)
        self.observation_space = gymnasium.spaces.Box(low, high, dtype=np.float32)
        self.action_space = gymnasium.spaces.Box(-1.0, 1.0, (3,), dtype=np.float32)
        self._missions: dict[str, Any] = {}  # terrain kind -> RoverRescueEnv, built lazily
        self._env = None
        self._drivers: dict[str, TrafficDrivers] = {}  # per mission env, like _missions
        self._traffic: TrafficDrivers | None = None
        self._rescuer: str | None = None
        self._closed = False
        self._ready = False

    # -- the mission underneath -------------------------------------------------------------------

    def _mission_env(self, terrain: str):
        if self._closed:
            raise RuntimeError("the environment is closed")
        env = self._missions.get(terrain)
        if env is None:
            from rescue_env.envs.mission_env import RoverRescueEnv

            cfg = self.config.mission_config.with_overrides(terrain=terrain)
            env = RoverRescueEnv(render_mode=self.render_mode, config=cfg)
            self._missions[terrain] = env
        return env

    @property
    def mission_env(self):
        """The running mission env (``rescue_env.envs.mission_env.RoverRescueEnv``) of this episode."""
        if self._env is None:
            raise RuntimeError("mission_env needs a reset() first")
        return self._env

    @property
    def rescuer(self) -> str:
        """The agent this env controls in the current episode."""
        if self._rescuer is None:
            raise RuntimeError("rescuer needs a reset() first")
        return self._rescuer

    # -- reset ------------------------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = sorted(set(options) - set(RESET_OPTIONS))
        if unknown:
            raise ValueError(f"unknown reset option(s) {unknown}; known: {list(RESET_OPTIONS)}")
        cfg = self.config
        for name, allowed in (("hazard", HAZARD_KINDS), ("terrain", TERRAINS)):
            if name in options and options[name] not in allowed:
                raise ValueError(f"reset option {name!r} must be one of {allowed}, got {options[name]!r}")
        if "near_start" in options and not isinstance(options["near_start"], (bool, np.bool_)):
            raise ValueError(f"reset option 'near_start' must be a bool, got {options['near_start']!r}")
        rng = self.np_random
        for _ in range(cfg.max_redraws):
            # Every draw happens whatever the options say, so forcing one leaves the rest unchanged.
            hazard = cfg.hazard_kinds[int(rng.integers(len(cfg.hazard_kinds)))]
            terrain = cfg.terrains[int(rng.integers(len(cfg.terrains)))]
            near = bool(rng.random() < cfg.near_start_probability)
            mission_seed = int(rng.integers(2**31 - 1))
            drive_seed = int(rng.integers(2**31 - 1))
            hazard = options.get("hazard", hazard)
            terrain = options.get("terrain", terrain)
            near = bool(options.get("near_start", near))
            started = self._run_to_sos(hazard, terrain, near, mission_seed, np.random.default_rng(drive_seed))
            if started is not None:
                break
        else:
            raise RuntimeError(
                f"no usable start in {cfg.max_redraws} draws (no SOS received within "
                f"{cfg.sos_timeout_s} s or a rover crashed before it); raise sos_timeout_s or max_redraws"
            )
        obs, infos = started
        self._hazard, self._terrain = hazard, terrain
        self._steps = 0
        self._sos_t_s = float(infos[self._rescuer]["t_s"])
        distance, misalignment = self._claw_geometry()
        self._potential = self.docking_potential()
        self._start_distance_m = self._centre_distance()
        self._obs, self._infos = obs, infos
        self._ready = True
        info = self._info(infos, distance, misalignment, success=False, collision=False, flipped=False)
        return obs[self._rescuer].astype(np.float32, copy=True), info

    def _run_to_sos(self, hazard: str, terrain: str, near: bool, mission_seed: int, drive_rng):
        """Run the mission from its start until an SOS is received; None if that failed."""
        cfg = self.config
        env = self._mission_env(terrain)
        self._env = env
        obs, infos = env.reset(
            seed=mission_seed,
            options={"scenario": hazard, "start": "behind_victim" if near else "lanes"},
        )
        traffic = self._drivers.get(terrain)
        if traffic is None:
            traffic = self._drivers[terrain] = TrafficDrivers.for_config(env.config)
        self._traffic = traffic
        traffic.reset()
        scale = cfg.near_start_throttle_scale if near else 1.0
        arrival = run_up_to_sos(
            env, obs, traffic, drive_rng, cfg.start_drive_segment_s, scale, cfg.sos_timeout_s
        )
        if arrival is None:
            return None
        self._rescuer, self._victim = arrival.rescuer, arrival.victim
        return arrival.obs, arrival.infos

    # -- step -------------------------------------------------------------------------------------

    def step(self, action):
        if not self._ready:
            raise RuntimeError("step() needs a reset() first (or the episode has ended)")
        command = check_action(self._rescuer, action)
        env = self._env
        actions = self._traffic.act(self._obs)
        actions[self._rescuer] = np.array(command, dtype=np.float32)
        obs, rewards, terms, truncs, infos = env.step(actions)
        self._steps += 1
        me = infos[self._rescuer]
        events = me["events"]
        success = "latched" in events
        collision = "collision" in events
        flipped = "flipped" in events
        distance, misalignment = self._claw_geometry()
        potential = self.docking_potential()
        cfg = self.config
        reward = float(rewards[self._rescuer]) + (potential - self._potential)
        self._potential = potential
        failed = collision or flipped or (terms[self._rescuer] and not success)
        if success:
            reward += cfg.success_bonus
        elif collision or flipped:
            reward -= cfg.failure_penalty
        terminated = bool(success or failed)
        self_freed = infos[self._victim]["phase"] in ("freed", "resumed", "done") and not success
        truncated = bool(
            not terminated and (self._steps >= cfg.max_steps or truncs[self._rescuer] or self_freed)
        )
        self._obs, self._infos = obs, infos
        if terminated or truncated:
            self._ready = False
        info = self._info(infos, distance, misalignment, success, collision, flipped)
        info["victim_self_freed"] = bool(self_freed)
        if self.render_mode == "human":
            self.render()
        return obs[self._rescuer].astype(np.float32, copy=True), float(reward), terminated, truncated, info

    # -- geometry and infos -----------------------------------------------------------------------

    def _claw_geometry(self) -> tuple[float, float]:
        """(distance m, misalignment rad) of the rescuer's claw to the victim's hook, ground truth."""
        env = self._env
        r = env.possible_agents.index(self._rescuer)
        v = env.possible_agents.index(self._victim)
        rescue = env.mission.rescue_for_rescuer(r)
        victim_side = rescue.side if rescue is not None else "rear"
        rescuer_side = env.config.tow.rescuer_side
        rovers = env.rovers
        points, outward = [], []
        for rover, side in ((rovers[r], rescuer_side), (rovers[v], victim_side)):
            _, quat, _, _ = rover.read_base()
            x_axis = quat_to_matrix(quat)[:, 0]
            points.append(rover.tow_point_world(side))
            outward.append(x_axis if side == "front" else -x_axis)
        return capture_geometry(points[0], outward[0], points[1], outward[1])

    def _centre_distance(self) -> float:
        env = self._env
        r = env.possible_agents.index(self._rescuer)
        v = env.possible_agents.index(self._victim)
        a, b = env.rovers[r].read_base()[0], env.rovers[v].read_base()[0]
        return float(math.hypot(a[0] - b[0], a[1] - b[1]))

    def docking_potential(self) -> float:
        """The shaping potential (see the module docstring), from ground-truth poses."""

        env = self._env
        mission = env.config
        r = env.possible_agents.index(self._rescuer)
        v = env.possible_agents.index(self._victim)
        rescue = env.mission.rescue_for_rescuer(r)
        victim_side = rescue.side if rescue is not None else "rear"
        rc = mission.rover_config
        tow_x = {"front": rc.tow_point_front_m[0], "rear": rc.tow_point_rear_m[0]}
        rescuer_side = mission.tow.rescuer_side
        pose = _planar_pose(env.rovers[r])
        goal = docking_goal_pose(
            _planar_pose(env.rovers[v]), victim_side, rescuer_side, tow_x, mission.rules.dock_gap_m
        )
        dx, dy = pose[0] - goal[0], pose[1] - goal[1]
        dpsi = math.atan2(math.sin(pose[2] - goal[2]), math.cos(pose[2] - goal[2]))
        # The claw's side goes first into the dock: a rear claw backs in, and a reversing car is a
        # forward one with both headings turned round, so in the turned goal frame the start pose
        # only changes by the frame's turn; x then points into the dock along the docking axis.
        yaw = goal[2] + (math.pi if rescuer_side == "rear" else 0.0)
        c, s = math.cos(yaw), math.sin(yaw)
        start = np.array([c * dx + s * dy, -s * dx + c * dy, dpsi])
        radius = rc.min_turn_radius_m
        direct = float(dubins_length_m(start, radius))
        # Or a one-cusp path: in the other gear out to a pose on the axis PRE_DOCK_M out from the
        # dock (the scripted rescuer's U-turn to its pre-dock pose is one), then straight in. Seen
        # from the other gear's frame (turned by pi) the dock lies at the origin and "out" is +x.
        other = np.array([-start[0], -start[1], dpsi])
        outs = other[None, :] - np.stack(
            [PRE_DOCK_M, np.zeros_like(PRE_DOCK_M), np.zeros_like(PRE_DOCK_M)], 1
        )
        via = float(np.min(dubins_length_m(outs, radius) + PRE_DOCK_M))
        cfg = self.config
        # start[1] is the centre's offset from the docking axis.
        near = (
            math.hypot(dx, dy) + cfg.heading_weight_m_per_rad * abs(dpsi) + cfg.lateral_weight * abs(start[1])
        )
        return -min(direct, via, near)

    def _info(self, infos, distance, misalignment, success, collision, flipped) -> dict:
        me = infos[self._rescuer]
        t = float(me["t_s"]) - self._sos_t_s
        return {
            "is_success": bool(success),
            "collision": bool(collision),
            "flipped": bool(flipped),
            "time_since_sos_s": round(t, 9),
            "time_to_dock_s": round(t, 9) if success else math.inf,
            "claw_distance_m": float(distance),
            "misalignment_rad": float(misalignment),
            "start_distance_m": float(self._start_distance_m),
            "hazard": self._hazard,
            "terrain": self._terrain,
            "victim": self._victim,
            "rescuer": self._rescuer,
            "phase": me["phase"],
            "events": list(me["events"]),
            "failure_reason": me["failure_reason"],
            "victim_self_freed": False,
        }

    # -- rendering and closing --------------------------------------------------------------------

    def render(self):
        if self.render_mode is None:
            warnings.warn("render() called without a render_mode; pass render_mode='rgb_array'", stacklevel=2)
            return None
        if self._env is None:
            raise RuntimeError("render() needs a reset() first")
        return self._env.render()

    def close(self) -> None:
        for env in self._missions.values():
            env.close()
        self._missions = {}
        self._drivers = {}
        self._env = None
        self._ready = False
        self._closed = True


__all__ = [
    "APPROACH_ENV_ID",
    "ApproachConfig",
    "ApproachEnv",
    "approach_mission_config",
]
