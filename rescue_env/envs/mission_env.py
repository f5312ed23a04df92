"""The rescue mission as a PettingZoo parallel environment: ``RoverRescue/Mission-v0``.

## Description

Two (or more) AutoKrawler-like rovers explore their routes on flat or rocky
ground. In a hazard scenario one of them, the victim, drives onto a ridge that
high-centres it or into a trap where its wheels dig, and gets stuck through
contacts and friction alone. Its onboard Naive Bayes detector notices that its
wheel odometry and its reference sensor disagree while it is not moving; the
alarm raises an SOS that travels through a lossy, delayed, range-limited radio
channel with its estimated position. The nearest free rover receives it and
becomes the rescuer: it must drive to the victim, bring the claw on its rear
tow point to the victim's tow point, latch, and pull the victim free with the
winch or by driving away. Once the victim moves again under its own wheels,
the line is released and both resume exploring. The mission logic lives in
:mod:`rescue_env.mission.mission`, the tow line in :mod:`rescue_env.sim.tow_line`, the layout
in :mod:`rescue_env.mission.layout`; this module is the thin PettingZoo layer.

Rates: physics 200 Hz, sensors and detector 100 Hz, control 10 Hz by default
(20 physics substeps and 10 sensor/detector ticks per ``step``); the ``fast``
fidelity preset runs physics at 50 Hz with 10 solver iterations and sphere
wheels, and sensors/detector at 50 Hz (5 substeps and 5 ticks per ``step``; see
:mod:`rescue_env.mission.config`).

## Agents

``rover_0`` ... ``rover_{N-1}`` (``num_rovers``, default 2). Roles: explorer,
victim, rescuer. All agents share one observation and one action space.

## Action Space

``Box(-1, 1, (3,), float32)``:

0. throttle: fraction of the maximum speed (0.30 m/s), negative reverses;
1. steer: fraction of the maximum curvature (1 / 1.0 m), positive turns left
   (Ackermann: no turning in place);
2. tow command, in three bands: below -1/3 release (open the claw, drop the
   line); between -1/3 and +1/3 hold; above +1/3 latch (when not latched and the
   claw is within the capture distance, 0.3 m, and angle, 45 deg, of the target
   tow point; the claw takes 0.5 s to close) or retract the winch (when
   latched; at most 0.1 m/s). The tow command acts only for a rescuer.

Out-of-range values are clipped to [-1, 1]. A NaN or infinite component, a
wrong shape, a missing live agent or an unknown agent name raises
``ValueError`` naming the agent and the problem.

## Observation Space

``Box(float32)`` of :data:`rescue_env.mission.observation.OBS_SIZE` (92 with the
default 7 x 7 height patch); the layout, units and bounds are documented in
:mod:`rescue_env.mission.observation` and exported as ``OBS_LAYOUT`` (block name ->
slice) and ``OBS_INDEX`` (component name -> index): own odometry twist and
measured twist (body frame), estimated pose, detector posteriors
P(diverged), P(stationary), P(entrapped) and the alarm flag, role and phase
one-hots, the peer's relative pose from its last comms report with the
message age, tow state (latched, in capture, line length, tension), the
docking sensor's target tow point, the current waypoint and a local height
patch.

## Rewards

Per role, see :mod:`rescue_env.mission.mission`: explorers earn route progress
(1 per metre); the rescuer earns approach progress of its claw towards the
victim's tow point (1 per metre), +5 at the latch and +10 when the victim is
freed, minus 0.05 per second of rescue; the victim earns +10 when freed;
everyone +20 at mission success; penalties -0.2 per step in a collision, -20
for a flip, -5 to the rescuer for a broken line. Rewards are Python floats.

## Starting State

A layout drawn from the seed (:func:`rescue_env.mission.layout.make_layout`):
rovers at the start of their lanes, the hazard across the victim's route
about 2.5 m ahead. The rovers settle on the ground for ``settle_s`` before
the first observation.

## Episode End

Termination (every agent at once): mission success (phase ``done``: both
rovers made 1 m of route progress after the line's release) or an
unrecoverable failure (a flip, the last tow line broken while the victim is
still trapped); ``infos[agent]["failure_reason"]`` says which. Truncation at
``max_cycles`` control steps (default 1800 = 180 s); ``failure_reason`` then
tells whether a rescue was left unfinished.

## Infos

Per agent, always: ``phase``, ``role``, ``p_entrapped``, ``alarm``,
``entrapped_truth`` (the formal criterion on ground truth), ``sos_received``,
``tow_force_n``, ``events`` (this step's list), ``failure_reason`` (None or a
string) and ``t_s`` (simulated time). No wall-clock values.

## Arguments

``rescue_env.parallel_env(render_mode=None, **config)`` with any field of
:class:`rescue_env.mission.config.MissionConfig`, e.g.
``parallel_env(scenario="jiggling", num_rovers=3, fidelity="fast")``.
``reset(seed=..., options={"scenario": ..., "victim": ..., "start": "lanes" |
"behind_victim"})`` overrides the scenario, victim and start layout for one
episode ("behind_victim" starts the nearest other rover 1 m behind the victim
on its lane, facing away from it, ready to back in and dock).

## Version History

* v0: initial release. The ``fast`` preset's physics went from 100 Hz to 50 Hz
  (the default fidelity is unchanged; ``RoverRescue/Approach-v0`` keeps 100 Hz).
"""

from __future__ import annotations

import dataclasses
import math
import os
import sys
from typing import Any

import gymnasium
import numpy as np
from pettingzoo import ParallelEnv
from pettingzoo.utils.conversions import parallel_to_aec

from detector import criteria as _criteria
from detector.alarm import EntrapmentAlarm
from detector.baselines import AuthorsClampedDetector
from detector.naive_bayes import NaiveBayesEntrapmentDetector, StatusEstimate
from rescue_env.mission.comms import Channel
from rescue_env.mission.config import MissionConfig
from rescue_env.mission.docking import tow_point_xy
from rescue_env.mission.layout import HazardPlacement, MissionLayout, make_layout
from rescue_env.mission.mission import Mission
from rescue_env.mission.observation import OBS_INDEX, obs_bounds, obs_layout
from rescue_env.mission.phases import PHASE_INDEX, PHASES, ROLE_INDEX
from rescue_env.mission.rules import moving_freely
from rescue_env.mission.step_io import MissionInputs, TowStatus
from rescue_env.sim.bullet import Sim
from rescue_env.sim.height_patch import HeightPatch
from rescue_env.sim.render import MissionRenderer, RenderConfig
from rescue_env.sim.rover import Rover
from rescue_env.sim.rover_config import FLIP_TILT_RAD, criterion_for, tilt_from_quaternion
from rescue_env.sim.sensors import Encoders, GroundTruth, make_velocity_reference
from rescue_env.sim.terrain import TerrainConfig, build_terrain
from rescue_env.sim.tow_line import TowCommand, TowLine, tow_band
from rescue_env.sim.tow_rig import TowRig

ENV_ID = "RoverRescue/Mission-v0"
RESET_OPTIONS = ("scenario", "victim", "start")
STARTS = ("lanes", "behind_victim")
#: Chassis contacts whose normal is steeper than this count as resting on, not hitting, an obstacle.
_RESTING_NORMAL_Z = 0.5
#: Noise (std, m) of the short-range docking sensor.
DOCKING_SENSOR_NOISE_M = 0.01


def display_available() -> bool:
    """Whether a PyBullet GUI can open (it kills the process when no display is reachable)."""
    if sys.platform.startswith("linux"):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


class RoverRescueEnv(ParallelEnv):
    __doc__ = __doc__

    metadata = {
        "name": "rover_rescue_mission_v0",
        "render_modes": ["human", "rgb_array"],
        "render_fps": 10,
        "is_parallelizable": True,
    }

    def __init__(
        self,
        render_mode: str | None = None,
        config: MissionConfig | None = None,
        render_config: RenderConfig | None = None,
        **overrides: Any,
    ):
        if render_mode not in (None, "human", "rgb_array"):
            raise ValueError(f"render_mode must be None, 'human' or 'rgb_array', got {render_mode!r}")
        base = config if config is not None else MissionConfig()
        self.config = base.with_overrides(**overrides) if overrides else base
        self.render_mode = render_mode
        cfg = self.config
        self.possible_agents = list(cfg.agents)
        self.agents: list[str] = []
        self._n = cfg.num_rovers
        low, high = obs_bounds(cfg.height_patch_size)
        self._obs_low, self._obs_high = low, high
        self._layout_slices = obs_layout(cfg.height_patch_size)
        obs_space = gymnasium.spaces.Box(low, high, dtype=np.float32)
        act_space = gymnasium.spaces.Box(-1.0, 1.0, (3,), dtype=np.float32)
        # One object per agent, returned every call (PettingZoo's API test checks identity).
        self.observation_spaces = {a: obs_space for a in self.possible_agents}
        self.action_spaces = {a: act_space for a in self.possible_agents}
        physics = cfg.physics_config
        self._rover_cfg = cfg.rover_config
        # The same tolerances the recordings are labelled with, so infos and logs agree.
        self._criterion_thresholds = criterion_for(self._rover_cfg)
        self._truth_criterion = _criteria.TruthCriterion(self._criterion_thresholds)
        rc = self._rover_cfg
        self._tow_x = {"front": rc.tow_point_front_m[0], "rear": rc.tow_point_rear_m[0]}
        self._substeps = physics.substeps_per(cfg.control_rate_hz, "control_rate_hz")
        self._tick_substeps = physics.substeps_per(cfg.sensor_rate, "sensor_rate_hz")
        self._ticks = self._substeps // self._tick_substeps
        self._dt_physics = physics.timestep_s
        self._dt_control = 1.0 / cfg.control_rate_hz
        self._sim: Sim | None = None
        self._world_key: tuple | None = None
        self._terrain = None
        self._rovers: list[Rover] = []
        self._root_seed: np.random.SeedSequence | None = None
        self._closed = False
        self._render_config = render_config
        self._renderer = None
        self._episode_ready = False

    # -- spaces -----------------------------------------------------------------------------------

    def observation_space(self, agent: str) -> gymnasium.spaces.Box:
        return self.observation_spaces[self._check_agent(agent)]

    def action_space(self, agent: str) -> gymnasium.spaces.Box:
        return self.action_spaces[self._check_agent(agent)]

    def _check_agent(self, agent: str) -> str:
        if agent not in self.observation_spaces:
            raise ValueError(f"unknown agent {agent!r}; agents are {self.possible_agents}")
        return agent

    @property
    def unwrapped(self) -> RoverRescueEnv:
        return self

    # -- world ------------------------------------------------------------------------------------

    def _ensure_sim(self) -> Sim:
        if self._closed:
            raise RuntimeError("the environment is closed")
        if self._sim is None:
            gui = self.render_mode == "human"
            if gui and not display_available():
                raise RuntimeError(
                    "render_mode='human' opens the PyBullet GUI, which needs a display (DISPLAY is unset); "
                    "use render_mode='rgb_array' on a headless machine"
                )
            try:
                self._sim = Sim(self.config.physics_config, gui=gui)
            except Exception as error:  # pybullet.error: e.g. a second GUI in one process
                raise RuntimeError(f"could not open the physics connection (gui={gui}): {error}") from error
        return self._sim

    def _build_world(self, layout: MissionLayout, terrain_kind: str, terrain_seed: int) -> None:
        """Rebuild only when the ground or the hazard changes; otherwise restore the built world."""
        sim = self._ensure_sim()
        hazard = make_hazard(layout.hazard) if layout.hazard is not None else None
        terrain_config = mission_terrain_config(self.config, layout, terrain_kind, hazard)
        key = (terrain_config, terrain_seed, hazard)
        if key != self._world_key:
            sim.reset()
            self._terrain = build_terrain(sim, terrain_config, seed=terrain_seed)
            profiles, skip = [], set()
            if hazard is not None:
                obstacle = hazard.build(sim, self._terrain)
                profile = hazard_profile(hazard)
                if profile is not None:
                    profiles.append(profile)
                    skip.add(obstacle.body_id)
            self._hazard = hazard
            self._rovers = []
            for i, agent in enumerate(self.possible_agents):
                xy = layout.start_xy_m[i]
                z = self._terrain.max_height_near(float(xy[0]), float(xy[1]), 0.5)
                pose = (float(xy[0]), float(xy[1]), z)
                self._rovers.append(Rover(sim, agent, self._rover_cfg, pose, float(layout.start_yaw_rad[i])))
            self._world_key = key
            cfg = self.config
            self._patch = HeightPatch(
                self._terrain, cfg.height_patch_size, cfg.height_patch_spacing_m, profiles, skip
            )
            self._obstacle_ids = {ob.body_id for ob in self._terrain.obstacles if ob.body_id >= 0}
            self._rover_ids = {r.body_id: i for i, r in enumerate(self._rovers)}
            # A snapshot of the freshly built world (no contacts yet): later episodes on the same
            # ground restore it instead of rebuilding.
            self._built_snapshot = sim.save_snapshot()
        else:
            sim.restore_snapshot(self._built_snapshot)
        # Every episode, fresh world or not, places the rovers the same way: a body spawned by
        # loadURDF and one moved by resetBasePositionAndOrientation differ in the last bits.
        for i, rover in enumerate(self._rovers):
            xy = layout.start_xy_m[i]
            z = self._terrain.max_height_near(float(xy[0]), float(xy[1]), 0.5)
            rover.reset_pose((float(xy[0]), float(xy[1]), z), float(layout.start_yaw_rad[i]))
        # Settling is not part of the episode: the clock restarts at zero afterwards.
        sim.step(int(round(self.config.settle_s / self._dt_physics)))

    # -- reset ------------------------------------------------------------------------------------

    def reset(self, seed: int | None = None, options: dict | None = None):
        cfg = self.config
        options = dict(options or {})
        unknown = sorted(set(options) - set(RESET_OPTIONS))
        if unknown:
            # PettingZoo's API test passes an arbitrary option, so unknown keys are ignored, loudly.
            gymnasium.logger.warn(f"ignoring unknown reset option(s) {unknown}; known: {list(RESET_OPTIONS)}")
        scenario = options.get("scenario", cfg.scenario)
        victim = options.get("victim", cfg.victim)
        start = options.get("start", "lanes")
        if start not in STARTS:
            raise ValueError(f"reset option 'start' must be one of {STARTS}, got {start!r}")
        if seed is not None:
            if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
                raise ValueError(f"seed must be a non-negative int or None, got {seed!r}")
            self._root_seed = np.random.SeedSequence(int(seed))
            episode_seq = self._root_seed
        elif self._root_seed is None:
            self._root_seed = np.random.SeedSequence()
            episode_seq = self._root_seed
        else:
            # An unseeded reset continues the stream of the last seed, so a run stays reproducible.
            episode_seq = self._root_seed.spawn(1)[0]
        terrain_seq, layout_seq, encoder_seq, reference_seq, channel_seq, docking_seq = episode_seq.spawn(6)
        terrain_kind = "flat" if scenario == "flat" else (cfg.terrain or "rocky")
        if scenario == "rocky":
            terrain_kind = "rocky"
        terrain_seed = (
            cfg.terrain_seed if cfg.terrain_seed is not None else int(terrain_seq.generate_state(1)[0])
        )
        if terrain_kind == "flat":
            terrain_seed = 0  # flat ground has no shape to draw: keep the world across seeds
        layout = make_layout(scenario, self._n, victim, np.random.default_rng(layout_seq), cfg.layout)
        if start == "behind_victim":
            layout = _behind_victim(layout)
        self._layout = layout
        self._build_world(layout, terrain_kind, terrain_seed)
        sim = self._sim
        self._t0_steps = sim.step_count

        geometry = self._rover_cfg.geometry
        self._encoders = Encoders(cfg.encoder_config, geometry, self._n, np.random.default_rng(encoder_seq))
        ref_configs = [
            cfg.tracker_config if r == "tracker" else cfg.visual_odometry
            for r in cfg.reference_sensors_per_rover
        ]
        self._reference = make_velocity_reference(ref_configs, np.random.default_rng(reference_seq))
        self._truth = GroundTruth(self._n)
        self._detector = make_detector(cfg)
        self._alarm = EntrapmentAlarm(
            threshold=cfg.alarm_threshold,
            hold_s=cfg.alarm_hold_s,
            release_hold_s=cfg.alarm_release_hold_s,
            update_interval_s=1.0 / cfg.sensor_rate,
        )
        self._docking_rng = np.random.default_rng(docking_seq)
        channel = Channel(cfg.channel, np.random.default_rng(channel_seq))
        rc = self._rover_cfg
        self._mission = Mission(
            tuple(self.possible_agents),
            layout.routes,
            channel,
            cfg.rules,
            cfg.rewards,
            (rc.tow_point_front_m[0], rc.tow_point_rear_m[0]),
            cfg.tow.rescuer_side,
            cfg.tow.victim_side,
            self._dt_control,
        )
        self._lines = [TowLine(cfg.tow) for _ in range(self._n)]
        self._rigs: dict[int, TowRig] = {}
        self._peak_force: dict[int, float] = {}
        n = self._n
        self._wheel_angle = np.zeros((n, 4))
        self._steer_angle = np.zeros((n, 2))
        self._position = np.zeros((n, 3))
        self._quaternion = np.zeros((n, 4))
        self._lin_vel = np.zeros((n, 3))
        self._ang_vel = np.zeros((n, 3))
        self._collided_prev = np.zeros(n, dtype=bool)
        self._cycle = 0
        self._t_s = 0.0
        # Sensors start from the settled state, at rest.
        self._read_state()
        self._encoders.reset(0.0, self._wheel_angle, self._steer_angle)
        self._reference.reset(0.0, self._position, self._quaternion)
        self._enc = self._encoders.measure(0.0, self._wheel_angle, self._steer_angle)
        self._ref = self._reference.measure(0.0, self._position, self._quaternion)
        self._tru = self._truth.measure(self._position, self._quaternion, self._lin_vel, self._ang_vel)
        self._estimate = None
        self._alarm_state = np.zeros(n, dtype=bool)
        self._p = np.zeros((n, 3))
        self._p[:, 1] = 1.0  # a rover at rest is stationary
        self._criterion = np.zeros(n, dtype=bool)
        self.agents = list(self.possible_agents)
        self._episode_ready = True
        observations = self._observations()
        infos = self._infos({a: [] for a in self.agents}, None)
        if self.render_mode == "human":
            self.render()
        return observations, infos

    # -- step -------------------------------------------------------------------------------------

    def step(self, actions: dict[str, Any]):
        if not self._episode_ready or not self.agents:
            raise RuntimeError("step() called with no live agents: call reset() first")
        if not isinstance(actions, dict):
            raise ValueError(f"actions must be a dict agent -> action, got {type(actions).__name__}")
        commands = self._validate_actions(actions)
        for i, rover in enumerate(self._rovers):
            throttle, steer, tow = commands[i]
            rover.command(throttle, steer)
            rig = self._rigs.get(i)
            if rig is not None:
                rig.command(tow_band(tow), self._dt_control)
        inputs = self._advance()
        result = self._mission.step(inputs)
        for name in result.auto_release:
            r = self.possible_agents.index(name)
            rig = self._rigs.get(r)
            if rig is not None:
                rig.line.command(TowCommand.RELEASE, 0.0, 0.0, self._dt_control)
        for rescuer, victim, side in result.assignments:
            r, v = self.possible_agents.index(rescuer), self.possible_agents.index(victim)
            self._lines[r].reset()
            self._rigs[r] = TowRig(self._lines[r], self._rovers[r], self._rovers[v], side)
        for r in list(self._rigs):
            if self._mission.rescue_for_rescuer(r) is None and not self._rigs[r].line.latched:
                del self._rigs[r]
        self._cycle += 1
        terminated = result.terminated
        truncated = not terminated and self._cycle >= self.config.max_cycles
        failure = result.failure_reason
        if truncated and failure is None:
            failure = self._mission.truncation_reason()
        observations = self._observations()
        rewards = {a: result.rewards[a] for a in self.agents}
        terminations = {a: bool(terminated) for a in self.agents}
        truncations = {a: bool(truncated) for a in self.agents}
        infos = self._infos(result.events, failure)
        if terminated or truncated:
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return observations, rewards, terminations, truncations, infos

    def _validate_actions(self, actions: dict[str, Any]) -> list[tuple[float, float, float]]:
        for agent in actions:
            if agent not in self.observation_spaces:
                raise ValueError(f"unknown agent {agent!r} in actions; agents are {self.possible_agents}")
            if agent not in self.agents:
                raise ValueError(f"agent {agent!r} is not live (finished agents take no action)")
        commands = []
        for agent in self.possible_agents:
            if agent not in actions:
                raise ValueError(f"missing action for live agent {agent!r}")
            try:
                a = np.asarray(actions[agent], dtype=np.float64)
            except (TypeError, ValueError):
                raise ValueError(f"action for {agent!r} must be 3 numbers, got {actions[agent]!r}") from None
            if a.shape != (3,):
                raise ValueError(f"action for {agent!r} must have shape (3,), got shape {a.shape}")
            # On Python floats: for finite values min/max clip exactly as np.clip does.
            x0, x1, x2 = values = a.tolist()
            if not (math.isfinite(x0) and math.isfinite(x1) and math.isfinite(x2)):
                raise ValueError(f"action for {agent!r} must be finite, got {values}")
            commands.append((min(1.0, max(-1.0, x0)), min(1.0, max(-1.0, x1)), min(1.0, max(-1.0, x2))))
        return commands

    def _read_state(self, velocities: bool = True) -> None:
        """The rovers' current joint and base state into the (N, ...) state buffers."""
        joints, base = self._raw_state()
        self._wheel_angle[:] = joints[:, :4]
        self._steer_angle[:] = joints[:, 4:]
        self._position[:] = base[:, :3]
        self._quaternion[:] = base[:, 3:]
        if velocities:
            self._read_velocities()

    def _raw_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(N, 6) joint angles (wheels FL FR RL RR, then steering FL FR) and (N, 7) base poses."""
        joint_rows: list = []
        base_rows: list = []
        self._record_state(self._state_reads(), joint_rows, base_rows)
        return self._stack_state(joint_rows, base_rows, 1)

    def _state_reads(self) -> list[tuple[int, list[int]]]:
        """Per rover, the body and the joints to read: what ``Rover.read_joints`` and ``read_base`` read."""
        return [(r.body_id, list(r.wheel_joints + r.steer_joints)) for r in self._rovers]

    def _record_state(self, reads: list[tuple[int, list[int]]], joint_rows: list, base_rows: list) -> None:
        # Only raw PyBullet tuples here: this runs at every sensor tick, between physics steps,
        # and the conversion to arrays happens once per control step.
        joint_states, base_pose = self._sim.get_joint_states, self._sim.get_base_pose
        for body, joints in reads:
            joint_rows.append(joint_states(body, joints))
            position, orientation = base_pose(body)
            base_rows.append(position + orientation)

    def _stack_state(self, joint_rows: list, base_rows: list, ticks: int) -> tuple[np.ndarray, np.ndarray]:
        """Recorded ticks as (T, N, 6) joint angles and (T, N, 7) base poses (squeezed for one tick)."""
        n = self._n
        joints = np.array([[state[0] for state in row] for row in joint_rows]).reshape(ticks, n, 6)
        base = np.array(base_rows).reshape(ticks, n, 7)
        return (joints[0], base[0]) if ticks == 1 else (joints, base)

    def _read_velocities(self) -> None:
        velocity = self._sim.get_base_velocity
        for i, rover in enumerate(self._rovers):
            lin, ang = velocity(rover.body_id)
            self._lin_vel[i] = lin
            self._ang_vel[i] = ang

    def _advance(self) -> MissionInputs:
        """Physics substeps with sensor, detector and alarm ticks; returns the mission's inputs.

        The encoders, reference sensor, detector and alarm run at every sensor
        tick, in tick order, with the sensor-rate semantics of their per-tick
        methods (the SOS goes out at the tick the alarm rises). Only the raw
        joint and base state is read between the physics substeps; the sensor
        models, the detector and the alarm then process the control step's
        ticks as one window each (``measure_window`` / ``update_window``),
        which gives the same readings as tick-by-tick calls at a fraction of
        the Python cost. Nothing inside the step depends on their outputs:
        the policy acts at the control rate and the tow line on physics.

        Ground truth (the formal criterion and the freed test's "moving under
        its own wheels") is only read at the end of the control step: it feeds
        the mission's phases, infos and rewards, which live at the control rate.
        """
        sim = self._sim
        cfg = self.config
        rigs = [(r, rig) for r, rig in self._rigs.items() if rig.line.latched]
        peak = dict.fromkeys(self._rigs, 0.0)
        dt_physics = self._dt_physics
        ticks, tick_substeps = self._ticks, self._tick_substeps
        reads = self._state_reads()
        joint_rows: list = []
        base_rows: list = []
        for _ in range(ticks):
            if rigs:
                for _ in range(tick_substeps):
                    for r, rig in rigs:
                        force = rig.apply(dt_physics)
                        if force > peak[r]:
                            peak[r] = force
                    sim.step(1)
            else:
                sim.step(tick_substeps)
            self._record_state(reads, joint_rows, base_rows)
        joints, base = self._stack_state(joint_rows, base_rows, ticks)
        # Tick k ends after (k + 1) * tick_substeps physics steps. (The period comes from the physics
        # step rather than cfg.sensor_rate, a property that rebuilds the fidelity preset.)
        period, t0 = tick_substeps * dt_physics, self._t_s
        times = [t0 + k * period for k in range(1, ticks + 1)]
        enc = self._encoders.measure_window(times, joints[..., :4], joints[..., 4:])
        ref = self._reference.measure_window(times, base[..., :3], base[..., 3:])
        estimate, trace = self._detect_window(enc, ref)
        rose = trace.rising_edge.any(axis=0)
        self._wheel_angle[:] = joints[-1, :, :4]
        self._steer_angle[:] = joints[-1, :, 4:]
        self._position[:] = base[-1, :, :3]
        self._quaternion[:] = base[-1, :, 3:]
        self._read_velocities()
        enc, ref = _last_tick(enc), _last_tick(ref)
        tru = self._truth.measure(self._position, self._quaternion, self._lin_vel, self._ang_vel)
        crit = self._truth_criterion.holds(enc.v_body_mps, enc.w_body_radps, tru.v_body_mps, tru.w_body_radps)
        max_speed = self._rover_cfg.max_speed_mps
        commanded = np.array([rover.last_command[0] * max_speed for rover in self._rovers])
        free = moving_freely(enc.v_body_mps, tru.v_body_mps, crit, cfg.rules, commanded)
        self._t_s = round(self._t_s + self._dt_control, 9)
        self._enc, self._ref, self._tru, self._estimate = enc, ref, tru, estimate
        self._alarm_state = trace.raised[-1].copy()
        self._p = np.array([estimate.p_diverged[-1], estimate.p_stationary[-1], estimate.p_entrapped[-1]]).T
        self._criterion = crit
        self._peak_force = peak
        collided = self._collisions()
        flipped = self._flipped()
        tow = {}
        for r, rig in self._rigs.items():
            line = rig.line
            tow[self.possible_agents[r]] = TowStatus(
                latched=line.latched,
                tension_n=peak[r],
                events=tuple(line.drain_events()),
                exhausted=line.exhausted,
            )
        return MissionInputs(
            t_s=self._t_s,
            alarm=self._alarm_state,
            alarm_rose=rose,
            entrapped_truth=crit,
            moving_freely=free,
            true_pose=np.asarray(tru.pose_xyyaw),
            est_pose=np.asarray(ref.pose_xyyaw),
            flipped=flipped,
            collided=collided,
            tow=tow,
        )

    def _detect_window(self, enc, ref):
        """The detector and alarm over one control step's ticks: the estimates (T, N) and the alarm trace.

        Detectors without a window method (e.g. the authors' node baseline) are stepped tick by tick.
        """
        detector, alarm = self._detector, self._alarm
        twists = (enc.v_body_mps, enc.w_body_radps, ref.v_body_mps, ref.w_body_radps)
        if hasattr(detector, "update_window"):
            window = detector.update_window(*twists)
            return window, alarm.update_window(window)
        estimates = [detector.update(*(x[k] for x in twists)) for k in range(twists[0].shape[0])]
        window = StatusEstimate(
            **{
                f.name: np.stack([getattr(e, f.name) for e in estimates])
                for f in dataclasses.fields(StatusEstimate)
            }
        )
        return window, alarm.update_window(window)

    def _flipped(self) -> np.ndarray:
        """``Rover.is_flipped()`` of every rover, from the orientations just read (no new reads).

        The same function on the same floats as ``Rover.tilt_rad``: nothing moved since the read.
        """
        tilts = [tilt_from_quaternion(x, y) for x, y in self._quaternion[:, :2].tolist()]
        return np.array(tilts) > FLIP_TILT_RAD

    def _collisions(self) -> np.ndarray:
        """Chassis or wheel contact with another rover, or a chassis hitting (not resting on) an obstacle."""
        sim = self._sim
        out = np.zeros(self._n, dtype=bool)
        for i, rover in enumerate(self._rovers):
            for cp in sim.get_contact_points(bodyA=rover.body_id):
                other = cp[2]
                if other == rover.body_id:
                    continue
                if other in self._rover_ids:
                    out[i] = True
                    break
                if other in self._obstacle_ids and cp[3] == -1 and abs(cp[7][2]) < _RESTING_NORMAL_Z:
                    out[i] = True
                    break
        return out

    # -- observations and infos -------------------------------------------------------------------

    def _observations(self) -> dict[str, np.ndarray]:
        # Built row by row in Python floats, then one array: for a few rovers, per-component array
        # assignments would cost more than the values themselves.
        cfg = self.config
        m = self._mission
        idx = OBS_INDEX
        patch = self._layout_slices["height_patch"]
        enc, ref = self._enc, self._ref
        odom_v, odom_w = enc.v_body_mps.tolist(), enc.w_body_radps.tolist()
        meas_v, meas_w = ref.v_body_mps.tolist(), ref.w_body_radps.tolist()
        estimated = np.asarray(ref.pose_xyyaw, dtype=float).tolist()
        true_pose = np.asarray(self._tru.pose_xyyaw, dtype=float)
        poses = true_pose.tolist()
        posteriors = self._p.tolist()
        alarms = self._alarm_state.tolist()
        role0, phase0 = idx["role_explorer"], idx["phase_explore"]
        tow_x = self._tow_x
        geometry: dict[int, tuple[float, float]] = {}
        rows = []
        for i in range(self._n):
            row = [0.0] * patch.start
            row[idx["odom_vx_mps"]], row[idx["odom_vy_mps"]] = odom_v[i][0], odom_v[i][1]
            row[idx["odom_wz_radps"]] = odom_w[i][2]
            row[idx["meas_vx_mps"]], row[idx["meas_vy_mps"]] = meas_v[i][0], meas_v[i][1]
            row[idx["meas_wz_radps"]] = meas_w[i][2]
            x, y, yaw = estimated[i]
            row[idx["x_m"]], row[idx["y_m"]] = x, y
            row[idx["cos_yaw"]], row[idx["sin_yaw"]] = math.cos(yaw), math.sin(yaw)
            row[idx["p_diverged"]], row[idx["p_stationary"]], row[idx["p_entrapped"]] = posteriors[i]
            row[idx["alarm"]] = float(alarms[i])
            row[role0 + ROLE_INDEX[m.role[i]]] = 1.0
            row[phase0 + PHASE_INDEX[m.phase[i]]] = 1.0
            peer = m.peer_of(i)
            heard = m.heard[i].get(peer) if peer is not None else None
            if heard is not None:
                sent_t, pose = heard
                dx, dy = _rotate_into(yaw, pose[0] - x, pose[1] - y)
                row[idx["peer_dx_m"]], row[idx["peer_dy_m"]] = dx, dy
                row[idx["peer_cos_dyaw"]] = math.cos(pose[2] - yaw)
                row[idx["peer_sin_dyaw"]] = math.sin(pose[2] - yaw)
                row[idx["peer_age_s"]] = self._t_s - sent_t
                row[idx["peer_valid"]] = 1.0
            # Tow state and the docking sensor: for a rescuer its own rig, for a victim its rescuer's.
            rescue = m.rescue_for_rescuer(i)
            own_side, other, other_side, owner = None, None, None, None
            if rescue is not None:
                own_side, other, other_side, owner = cfg.tow.rescuer_side, rescue.victim, rescue.side, i
            else:
                rescue = m.rescue_for_victim(i)
                if rescue is not None and rescue.rescuer is not None:
                    own_side, other, other_side = rescue.side, rescue.rescuer, cfg.tow.rescuer_side
                    owner = rescue.rescuer
            rig = self._rigs.get(owner) if owner is not None else None
            if rig is not None:
                line = rig.line
                row[idx["tow_latched"]] = float(line.latched)
                row[idx["tow_line_length_m"]] = line.length_m
                row[idx["tow_tension"]] = self._peak_force.get(owner, 0.0) / line.config.winch_force_limit_n
                if owner not in geometry:
                    geometry[owner] = rig.geometry()
                distance, misalignment = geometry[owner]
                row[idx["tow_in_capture"]] = float(line.in_capture(distance, misalignment))
            if other is not None:
                own_pt = tow_point_xy(true_pose[i], tow_x[own_side])
                other_pt = tow_point_xy(true_pose[other], tow_x[other_side])
                d = (other_pt - own_pt).tolist()
                if math.hypot(d[0], d[1]) <= cfg.docking_sensor_range_m:
                    noise = self._docking_rng.normal(0.0, DOCKING_SENSOR_NOISE_M, 2)
                    dx, dy = _rotate_into(poses[i][2], d[0], d[1])
                    row[idx["target_dx_m"]] = dx + noise[0]
                    row[idx["target_dy_m"]] = dy + noise[1]
                    row[idx["target_valid"]] = 1.0
            goal = m.waypoint(i).tolist()
            dx, dy = _rotate_into(yaw, goal[0] - x, goal[1] - y)
            row[idx["waypoint_dx_m"]], row[idx["waypoint_dy_m"]] = dx, dy
            row[idx["waypoint_distance_m"]] = math.hypot(dx, dy)
            rows.append(row)
        obs = np.empty((self._n, len(self._obs_low)))
        obs[:, : patch.start] = rows
        obs[:, patch] = self._patch.sample_many(true_pose)
        np.minimum(obs, self._obs_high, out=obs)
        np.maximum(obs, self._obs_low, out=obs)
        obs32 = obs.astype(np.float32)
        return {a: obs32[i].copy() for i, a in enumerate(self.possible_agents) if a in self.agents}

    def _infos(self, events: dict[str, list[str]], failure: str | None) -> dict[str, dict]:
        m = self._mission
        infos = {}
        for i, a in enumerate(self.possible_agents):
            if a not in self.agents:
                continue
            force = 0.0
            rescue = m.rescue_for_rescuer(i)
            owner = i if rescue is not None else None
            if owner is None:
                rescue = m.rescue_for_victim(i)
                owner = rescue.rescuer if rescue is not None else None
            if owner is not None:
                force = float(self._peak_force.get(owner, 0.0))
            infos[a] = {
                "phase": m.phase[i],
                "role": m.role[i],
                "p_entrapped": float(self._p[i, 2]),
                "alarm": bool(self._alarm_state[i]),
                "entrapped_truth": bool(self._criterion[i]),
                "sos_received": bool(m.sos_received[i]),
                "tow_force_n": force,
                "events": list(events.get(a, [])),
                "failure_reason": failure,
                "t_s": float(self._t_s),
            }
        return infos

    # -- extras for scripted policies, rendering and tests -----------------------------------------

    @property
    def sim(self) -> Sim | None:
        return self._sim

    @property
    def rovers(self) -> tuple[Rover, ...]:
        return tuple(self._rovers)

    @property
    def mission(self) -> Mission:
        return self._mission

    @property
    def layout(self) -> MissionLayout:
        return self._layout

    @property
    def terrain(self):
        return self._terrain

    @property
    def sim_time_s(self) -> float:
        """Simulated time since the episode started (s)."""
        return float(self._t_s)

    @property
    def p_entrapped(self) -> np.ndarray:
        """Each rover's current P(entrapped) (a copy)."""
        return self._p[:, 2].copy()

    def known_map(self) -> dict:
        """The map a mission planner would have from orbit: the terrain's height grid and obstacles.

        Not part of the observation (it is the same for the whole episode): scripted planners take it
        once per episode. Keys: ``heights_m`` (nx, ny), ``origin_m``, ``cell_m`` and ``obstacles`` (a
        tuple of :class:`rescue_env.sim.terrain.Obstacle`).
        """
        t = self._terrain
        return {
            "heights_m": t.heights_m,
            "origin_m": t.origin_m,
            "cell_m": t.cell_m,
            "obstacles": t.obstacles,
        }

    def tow_segments(self) -> list[tuple[np.ndarray, np.ndarray, float]]:
        """World endpoints and tension of every latched line (for rendering)."""
        out = []
        for rig in self._rigs.values():
            if rig.line.latched:
                a = rig.rescuer.tow_point_world(rig.rescuer_side)
                b = rig.victim.tow_point_world(rig.victim_side)
                out.append((a, b, rig.line.tension_n))
        return out

    def render(self):
        if self.render_mode is None:
            gymnasium.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        if self._sim is None or not self._episode_ready:
            raise RuntimeError("render() needs a reset() first")
        if self.render_mode == "human":
            return None  # the GUI shows the world live
        if self._renderer is None:
            self._renderer = MissionRenderer(self._render_config)
        return self._renderer.render(self)

    def close(self) -> None:
        if self._sim is not None:
            self._sim.close()
            self._sim = None
        self._world_key = None
        self._rovers = []
        self._episode_ready = False
        self.agents = []
        self._closed = True


def _rotate_into(yaw: float, dx: float, dy: float) -> tuple[float, float]:
    """:func:`rescue_env.mission.observation.rotate_into` for one offset, on Python floats."""
    c, s = math.cos(yaw), math.sin(yaw)
    return c * dx + s * dy, -s * dx + c * dy


def _last_tick(window: tuple) -> tuple:
    """The last tick of a sensor's window reading (its arrays' last entry on the time axis)."""
    return window._make(x[-1] for x in window)


def make_detector(cfg: MissionConfig):
    """The onboard detector named by ``cfg.detector``, batched over the rovers.

    ``hmm``: the Naive Bayes detector with a sticky two-state transition;
    ``paper``: the paper's recursion with the authors' clamp (the literal rule
    saturates in double precision, REFERENCE.md §1); ``authors``: the authors'
    ROS node (smoothed velocities, re-tuned model, clamped recursion).
    """
    interval = 1.0 / cfg.sensor_rate
    if cfg.detector == "hmm":
        return NaiveBayesEntrapmentDetector(
            model=cfg.detector_model, recursion="hmm", update_interval_s=interval
        )
    if cfg.detector == "paper":
        return NaiveBayesEntrapmentDetector(
            model=cfg.detector_model, recursion="paper", probability_floor=1e-4, update_interval_s=interval
        )
    return AuthorsClampedDetector(update_interval_s=interval)


def make_hazard(placement: HazardPlacement):
    """The hazard object a scenario kind names, at its placement (see :mod:`rescue_env.sim.hazards`)."""
    from rescue_env.sim.hazards import HighCenteringRidge, SandTrap

    kinds = {"high_centered": HighCenteringRidge, "jiggling": SandTrap}
    if placement.kind not in kinds:
        raise ValueError(f"hazard kind must be one of {tuple(kinds)}, got {placement.kind!r}")
    return kinds[placement.kind](position_m=placement.position_m, yaw_rad=placement.yaw_rad)


def hazard_profile(hazard):
    """Height above the ground (m) of a hazard whose footprint is not flat-topped, for the height patch."""
    if not hasattr(hazard, "local_profile_m"):
        return None
    c, s = math.cos(hazard.yaw_rad), math.sin(hazard.yaw_rad)
    x0, y0 = hazard.position_m
    u0, u1, vh = hazard._extent_local

    def profile(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        u = c * (x - x0) + s * (y - y0)
        v = -s * (x - x0) + c * (y - y0)
        inside = (u >= u0) & (u <= u1) & (np.abs(v) <= vh)
        out = np.zeros(inside.shape)
        # The profile is pointwise: evaluated only where it is not 0 (most steps, nowhere).
        if inside.any():
            out[inside] = hazard.local_profile_m(u[inside], v[inside])
        return out

    return profile


def mission_terrain_config(
    cfg: MissionConfig, layout: MissionLayout, terrain_kind: str, hazard
) -> TerrainConfig:
    """The ground of a mission: flat, or rocky over the lanes with starts, routes and hazard kept clear.

    Only un-jittered lane geometry enters (nominal starts, routes), so the same
    ``terrain_seed`` gives the same ground whatever the episode seed.
    """
    if terrain_kind == "flat":
        return TerrainConfig(kind="flat")
    lc = cfg.layout
    points = np.concatenate([np.asarray(r) for r in layout.routes])
    lo, hi = points.min(axis=0) - 2.0, points.max(axis=0) + 2.0
    keep = [(float(lc.start_x_m), float(r[0, 1]), 1.2) for r in layout.routes]
    if hazard is not None:
        keep.append((float(hazard.position_m[0]), float(hazard.position_m[1]), float(hazard.clear_radius_m)))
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
    )


def _behind_victim(layout: MissionLayout) -> MissionLayout:
    """Start the nearest other rover 1 m behind the victim on its lane, facing away from it."""
    from dataclasses import replace

    if layout.victim is None:
        raise ValueError("reset option start='behind_victim' needs a hazard scenario (a victim)")
    v = layout.agents.index(layout.victim)
    others = [i for i in range(len(layout.agents)) if i != v]
    r = min(others, key=lambda i: (abs(layout.start_xy_m[i, 1] - layout.start_xy_m[v, 1]), i))
    xy = layout.start_xy_m.copy()
    yaw = layout.start_yaw_rad.copy()
    xy[r] = xy[v] - np.array([1.0 + 0.84, 0.0])
    yaw[r] = math.pi
    return replace(layout, start_xy_m=xy, start_yaw_rad=yaw)


def parallel_env(render_mode: str | None = None, **config: Any) -> RoverRescueEnv:
    """The mission as a PettingZoo ``ParallelEnv``; keyword arguments are MissionConfig fields."""
    return RoverRescueEnv(render_mode=render_mode, **config)


def env(render_mode: str | None = None, **config: Any):
    """The AEC form of :func:`parallel_env`."""
    return parallel_to_aec(parallel_env(render_mode=render_mode, **config))


__all__ = ["ENV_ID", "PHASES", "RoverRescueEnv", "env", "parallel_env"]
