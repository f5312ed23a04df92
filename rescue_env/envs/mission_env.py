"""The rescue mission as a PettingZoo parallel environment: ``RoverRescue/Mission-v0``.

## Description

Two (or more) AutoKrawler-like rovers explore their routes on flat or rocky ground. In a hazard
scenario one of them (or ``num_victims``, each on its own hazard), the victim, drives onto a ridge
that high-centres it or into a trap where its wheels dig, and gets stuck through contacts and
friction alone. Its onboard Naive Bayes detector notices that its wheel odometry and its reference
sensor disagree while it is not moving; the alarm raises an SOS that travels through a lossy,
delayed, range-limited radio channel with its estimated position. The nearest free rover receives it
and becomes the rescuer: it must drive to the victim, bring the claw on its rear tow point to the
victim's tow point, latch, and pull the victim free with the winch or by driving away. Once the
victim moves again under its own wheels, the line is released and both resume exploring.

This module is the PettingZoo layer. The physics runs on a :class:`~rescue_env.sim.world.World`, the
mission logic in :mod:`rescue_env.mission.mission`, the layout in :mod:`rescue_env.mission.layout`, the
observation in :mod:`rescue_env.mission.observation_builder`, each rover's detector and alarm in
:mod:`rescue_env.envs.onboard` and the tow lines in :mod:`rescue_env.envs.towing`.

Rates: physics 200 Hz, sensors and detector 100 Hz, control 10 Hz by default (20 physics substeps and
10 sensor/detector ticks per ``step``); the ``fast`` fidelity preset runs physics at 50 Hz with 10 solver
iterations and sphere wheels, and sensors/detector at 50 Hz (5 substeps and 5 ticks per ``step``; see
:mod:`rescue_env.mission.config`). ``MissionConfig.faults`` and ``channel.blackouts_s`` inject faults.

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

``Box(float32)`` of :data:`rescue_env.mission.observation.OBS_SIZE` (97 with the
default 7 x 7 height patch); the layout, units and bounds are documented in
:mod:`rescue_env.mission.observation` and exported as ``OBS_LAYOUT`` (block name ->
slice) and ``OBS_INDEX`` (component name -> index): own odometry twist and
measured twist (body frame), estimated pose, detector posteriors
P(diverged), P(stationary), P(entrapped) and the alarm flag, role and phase
one-hots, the peer's relative pose from its last comms report with the
message age, tow state (latched, in capture, line length, tension), the
docking sensor's target tow point, the rescuer's target hook from the victim's
report (the ``dock`` block), the current waypoint and a local height patch.

## Rewards

Per role, see :mod:`rescue_env.mission.rules`: explorers earn route progress (1 per metre); the
rescuer earns approach progress of its claw towards the victim's tow point (1 per metre), +5 at the
latch and +10 when the victim is freed, minus 0.05 per second of rescue; the victim earns +10 when
freed; everyone +20 at mission success; penalties -0.2 per step in a collision, -20 for a flip, -5
to the rescuer for a broken line. Rewards are Python floats.

## Starting State

A layout drawn from the seed (:func:`rescue_env.mission.layout.make_layout`): rovers at the start of
their lanes, the hazard across the victim's route about 2.5 m ahead. The rovers settle on the ground
for ``settle_s`` before the first observation.

## Episode End

Termination (every agent at once): mission success (phase ``done``: for every victim, both rovers of
its rescue made 1 m of route progress after the line's release) or an unrecoverable failure (a flip,
the last tow line broken, or, while a victim is still trapped, the claw slipping, docking missing or
the tow stalling too often: :mod:`rescue_env.mission.recovery`); ``infos[agent]["failure_reason"]``
says which, led by the stage (``docking_failed: ...``, ``tow_stalled: ...``). Truncation at
``max_cycles`` control steps (default 1800 = 180 s); ``failure_reason`` then names the stage a rescue
was stuck in.

## Infos

Per agent, always: ``phase``, ``role``, ``p_entrapped``, ``alarm``, ``entrapped_truth`` (the formal
criterion on ground truth), ``stuck_truth`` (physically stuck, wheels turning or not: from the
contacts, reported only; :mod:`rescue_env.envs.truth_labels`), ``sos_received``, ``tow_force_n``,
``events`` (this step's list),
``failure_reason`` (None or a string) and ``t_s`` (simulated time). No wall-clock values. With
``numeric_infos=True`` every value is a number, a bool or a fixed-shape array (phase and role as
indices, events as counts, ``failed`` for the reason; :mod:`rescue_env.envs.numeric_infos`).

## Arguments

``rescue_env.parallel_env(render_mode=None, **config)`` with any field of
:class:`rescue_env.mission.config.MissionConfig`, e.g. ``parallel_env(scenario="jiggling", num_rovers=3,
fidelity="fast")``. ``RoverRescueEnv(env_config)`` takes the fields as one mapping (RLlib's
``EnvContext``); ``render_mode``, ``config``, ``render_config`` and ``numeric_infos`` are keyword-only
(``numeric_infos`` may also come in the mapping).
``reset(seed=..., options={"scenario": ..., "victim": ..., "victims": ..., "start": ...})`` overrides
the scenario, victims and start layout for one episode (:mod:`rescue_env.envs.reset_options`).

## Version History

* v0: initial release. The ``fast`` preset's physics went from 100 Hz to 50 Hz
  (the default fidelity is unchanged; ``RoverRescue/Approach-v0`` keeps 100 Hz).
  The observation gained the ``dock`` block (5 components, after ``target``):
  policies trained on the older layout read it through
  :func:`rescue_env.mission.observation.without_dock`.
"""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium
import numpy as np
from pettingzoo import ParallelEnv
from pettingzoo.utils.conversions import parallel_to_aec

from detector.criteria import TruthCriterion
from detector.validation import boolean
from rescue_env.envs.actions import validate_actions
from rescue_env.envs.agent_infos import agent_infos
from rescue_env.envs.fault_injection import apply_faults, episode_reference
from rescue_env.envs.onboard import Onboard
from rescue_env.envs.reset_options import EpisodeOptions
from rescue_env.envs.scene import height_patch, layout_starts, mission_scene
from rescue_env.envs.seeding import EpisodeSeeds
from rescue_env.envs.snapshots import EpisodeSnapshots
from rescue_env.envs.tick_by_tick import tick_by_tick
from rescue_env.envs.towing import TowRigs
from rescue_env.envs.truth_labels import TruthLabels
from rescue_env.mission.comms import Channel
from rescue_env.mission.config import MissionConfig
from rescue_env.mission.layout import MissionLayout
from rescue_env.mission.mission import Mission
from rescue_env.mission.observation_builder import (
    ObservationBuilder,
    ObservationInputs,
    read_docking_sensor,
)
from rescue_env.mission.rules import moving_freely
from rescue_env.mission.step_io import MissionInputs, MissionStep
from rescue_env.sim.height_patch import HeightPatch
from rescue_env.sim.render import MissionRenderer, RenderConfig
from rescue_env.sim.rover import Rover
from rescue_env.sim.rover_config import criterion_for
from rescue_env.sim.scenario_kinds import mission_terrain_kind
from rescue_env.sim.sensors import Encoders
from rescue_env.sim.stuck_truth import StuckTruthConfig
from rescue_env.sim.world import RoverStates, World, display_available, flipped

ENV_ID = "RoverRescue/Mission-v0"


class RoverRescueEnv(EpisodeSnapshots, ParallelEnv):
    __doc__ = __doc__

    metadata = {
        "name": "rover_rescue_mission_v0",
        "render_modes": ["human", "rgb_array"],
        "render_fps": 10,
        "is_parallelizable": True,
    }

    def __init__(
        self,
        env_config: Any = None,
        *,
        render_mode: str | None = None,
        config: MissionConfig | None = None,
        render_config: RenderConfig | None = None,
        numeric_infos: bool = False,
        **overrides: Any,
    ):
        overrides = {**dict(env_config or {}), **overrides}  # RLlib passes its EnvContext first
        # An API-layer switch, not a mission field: it may also come in RLlib's env_config mapping.
        self.numeric_infos = boolean("numeric_infos", overrides.pop("numeric_infos", numeric_infos))
        if render_mode not in (None, "human", "rgb_array"):
            raise ValueError(f"render_mode must be None, 'human' or 'rgb_array', got {render_mode!r}")
        base = config if config is not None else MissionConfig()
        self.config = cfg = base.with_overrides(**overrides) if overrides else base
        self.render_mode = render_mode
        self.possible_agents = list(cfg.agents)
        self.agents: list[str] = []
        self._n = cfg.num_rovers
        rover = cfg.rover_config
        self._tow_x = {"front": rover.tow_point_front_m[0], "rear": rover.tow_point_rear_m[0]}
        self._builder = ObservationBuilder(self._n, cfg.height_patch_size, cfg.tow.rescuer_side, self._tow_x)
        obs_space = gymnasium.spaces.Box(self._builder.low, self._builder.high, dtype=np.float32)
        act_space = gymnasium.spaces.Box(-1.0, 1.0, (3,), dtype=np.float32)
        # One object per agent, returned every call (PettingZoo's API test checks identity).
        self.observation_spaces = {a: obs_space for a in self.possible_agents}
        self.action_spaces = {a: act_space for a in self.possible_agents}
        # The same tolerances the recordings are labelled with, so infos and logs agree.
        self.truth_criterion = TruthCriterion(criterion_for(rover))
        physics = cfg.physics_config
        self.substeps_per_control = physics.substeps_per(cfg.control_rate_hz, "control_rate_hz")
        self._tick_substeps = physics.substeps_per(cfg.sensor_rate, "sensor_rate_hz")
        self._ticks = self.substeps_per_control // self._tick_substeps
        self._dt_physics = physics.timestep_s
        self.control_period_s = 1.0 / cfg.control_rate_hz
        self._world: World | None = None
        self._seeds = EpisodeSeeds()
        self._closed = False
        self._render_config = render_config
        self._renderer: MissionRenderer | None = None
        self._episode_ready = False
        self._tick_by_tick = False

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

    # -- reset ------------------------------------------------------------------------------------

    def reset(self, seed: int | None = None, options: dict | None = None):
        cfg = self.config
        episode = EpisodeOptions.parse(cfg, dict(options or {}))
        streams = self._seeds.episode(seed, 6)
        terrain_seq, layout_seq, encoder_seq, reference_seq, channel_seq, docking_seq = streams
        terrain_kind = str(mission_terrain_kind(episode.scenario, cfg.terrain))
        terrain_seed = (
            cfg.terrain_seed if cfg.terrain_seed is not None else int(terrain_seq.generate_state(1)[0])
        )
        if terrain_kind == "flat":
            terrain_seed = 0  # flat ground has no shape to draw: keep the world across seeds
        layout = episode.layout(cfg, np.random.default_rng(layout_seq))
        self._layout = layout
        self._load_world(layout, terrain_kind, terrain_seed)
        self._start_episode(layout, encoder_seq, reference_seq, channel_seq, docking_seq)
        self.agents = list(self.possible_agents)
        self._episode_ready = True
        observations = self._observations()
        infos = self._infos({a: [] for a in self.agents}, None)
        self._last_outputs = (observations, infos)
        if self.render_mode == "human":
            self.render()
        return observations, infos

    def _ensure_world(self) -> World:
        if self._closed:
            raise RuntimeError("the environment is closed")
        if self._world is None:
            gui = self.render_mode == "human"
            if gui and not display_available():
                raise RuntimeError(
                    "render_mode='human' opens the PyBullet GUI, which needs a display (DISPLAY is unset); "
                    "use render_mode='rgb_array' on a headless machine"
                )
            cfg = self.config
            try:
                self._world = World(self.possible_agents, cfg.physics_config, cfg.rover_config, gui=gui)
            except Exception as error:  # pybullet.error: e.g. a second GUI in one process
                raise RuntimeError(f"could not open the physics connection (gui={gui}): {error}") from error
        return self._world

    def _load_world(self, layout: MissionLayout, terrain_kind: str, terrain_seed: int) -> None:
        """Build or restore the episode's scene, place and settle the rovers; settling is not part of it."""
        world = self._ensure_world()
        cfg = self.config
        scene = mission_scene(cfg, layout, terrain_kind, terrain_seed)
        settle_steps = int(round(cfg.settle_s / self._dt_physics))
        if world.reset(scene, layout_starts(layout), settle_steps, until_rest=False):
            self._patch = height_patch(world, cfg.height_patch_size, cfg.height_patch_spacing_m)

    def _start_episode(self, layout: MissionLayout, encoder_seq, reference_seq, channel_seq, docking_seq):
        """The episode's sensors, detector, radio, mission and tow lines, all from their seed streams."""
        cfg, n, world = self.config, self._n, self._world
        assert world is not None
        encoders = Encoders(
            cfg.encoder_config, cfg.rover_config.geometry, n, np.random.default_rng(encoder_seq)
        )
        refs = [
            cfg.tracker_config if r == "tracker" else cfg.visual_odometry
            for r in cfg.reference_sensors_per_rover
        ]
        reference = episode_reference(cfg.faults, self.possible_agents, refs, reference_seq)
        self._onboard = Onboard.for_config(cfg)
        self._docking_rng = np.random.default_rng(docking_seq)
        channel = Channel(cfg.channel, np.random.default_rng(channel_seq))
        rc = cfg.rover_config
        self._mission = Mission(
            tuple(self.possible_agents),
            layout.routes,
            channel,
            cfg.rules,
            cfg.rewards,
            (rc.tow_point_front_m[0], rc.tow_point_rear_m[0]),
            cfg.tow.rescuer_side,
            cfg.tow.victim_side,
            self.control_period_s,
            victims=layout.victims,
        )
        self._tow = TowRigs(world.rovers, cfg.tow)
        self._cycle = 0
        self._t_s = 0.0
        # Sensors start from the settled state, at rest.
        state = world.start_sensors(encoders, reference, self._ticks, truth_every_tick=False)
        self._window_path = (encoders, reference, self._onboard.detector, self._onboard.alarm)
        if self._tick_by_tick:
            self._use_hot_path(True)
        self._enc = encoders.measure(0.0, state.wheel_angle_rad, state.steer_angle_rad)
        self._ref = reference.measure(0.0, state.position_m, state.quaternion)
        self._state = state
        self._tru = world.truth_now(state)
        self._alarm_state = np.zeros(n, dtype=bool)
        self._p = np.zeros((n, 3))
        self._p[:, 1] = 1.0  # a rover at rest is stationary
        self._labels = TruthLabels(self.truth_criterion, world, state, StuckTruthConfig())

    # -- step -------------------------------------------------------------------------------------

    def step(self, actions: dict[str, Any]):
        if not self._episode_ready or not self.agents:
            raise RuntimeError("step() called with no live agents: call reset() first")
        if not isinstance(actions, dict):
            raise ValueError(f"actions must be a dict agent -> action, got {type(actions).__name__}")
        commands = validate_actions(actions, self.possible_agents, self.agents)
        apply_faults(self.config.faults, self.possible_agents, self._world.rovers, self._tow.lines, self._t_s)
        for rover, (throttle, steer, _) in zip(self._world.rovers, commands, strict=True):
            rover.command(throttle, steer)
        self._tow.command([c[2] for c in commands], self.control_period_s)
        result = self._mission.step(self._simulate())
        self._carry_out(result)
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
        self._last_outputs = (observations, infos)
        if terminated or truncated:
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return observations, rewards, terminations, truncations, infos

    def _simulate(self) -> MissionInputs:
        """One control step of physics with its sensor ticks; returns the mission's inputs.

        The world runs the step's sensor ticks (tow forces applied before every
        physics substep while a line is latched) and returns the sensors'
        windows; the detector and alarm then process the window in tick order,
        with the sensor-rate semantics of their per-tick methods (the SOS goes
        out at the tick the alarm rises). Ground truth (the formal criterion, the
        physical label and the freed test) is read at the end of the step only: it
        feeds the mission's phases, infos and rewards, which live at the control rate.
        """
        world, cfg = self._world, self.config
        tow = self._tow
        before = tow.apply if tow.start_step(self._dt_physics) else None
        # Tick k ends after (k + 1) tick periods (the period comes from the physics step rather than
        # cfg.sensor_rate, a property that rebuilds the fidelity preset).
        period, t0 = self._tick_substeps * self._dt_physics, self._t_s
        window = world.advance(
            [t0 + k * period for k in range(1, self._ticks + 1)], self._tick_substeps, before
        )
        estimate, trace = self._onboard.update(window.encoders, window.reference)
        state = RoverStates.from_rows(window.states[-1])
        enc, ref = _last_tick(window.encoders), _last_tick(window.reference)
        tru = world.truth_now(state)
        self._t_s = round(self._t_s + self.control_period_s, 9)
        crit = self._labels.update(world, self._t_s, enc, tru)
        max_speed = cfg.rover_config.max_speed_mps
        commanded = [rover.last_command[0] * max_speed for rover in world.rovers]
        free = moving_freely(enc.v_body_mps, tru.v_body_mps, crit, cfg.rules, commanded)
        self._state, self._enc, self._ref, self._tru = state, enc, ref, tru
        self._alarm_state = trace.raised[-1].copy()
        self._p = np.array([estimate.p_diverged[-1], estimate.p_stationary[-1], estimate.p_entrapped[-1]]).T
        return MissionInputs(
            t_s=self._t_s,
            alarm=self._alarm_state,
            alarm_rose=trace.rising_edge.any(axis=0),
            entrapped_truth=crit,
            moving_freely=free,
            true_pose=np.asarray(tru.pose_xyyaw),
            est_pose=np.asarray(ref.pose_xyyaw),
            flipped=flipped(state),
            collided=world.collisions(),
            tow=tow.statuses(self.possible_agents),
        )

    def _carry_out(self, result: MissionStep) -> None:
        """The mission's decisions on the tow lines (see :meth:`TowRigs.carry_out`)."""
        in_rescue = [self._mission.rescue_for_rescuer(i) is not None for i in range(self._n)]
        self._tow.carry_out(result, self.possible_agents, in_rescue, self.control_period_s)

    # -- observations and infos -------------------------------------------------------------------

    def _observations(self) -> dict[str, np.ndarray]:
        cfg = self.config
        true_pose = np.asarray(self._tru.pose_xyyaw, dtype=float)
        tow = self._tow.readings()
        docking = read_docking_sensor(
            self._mission,
            true_pose,
            tow,
            cfg.tow.rescuer_side,
            cfg.docking_sensor_range_m,
            self._docking_rng,
        )
        inputs = ObservationInputs(
            t_s=self._t_s,
            odom_v_mps=self._enc.v_body_mps,
            odom_w_radps=self._enc.w_body_radps,
            meas_v_mps=self._ref.v_body_mps,
            meas_w_radps=self._ref.w_body_radps,
            est_pose=self._ref.pose_xyyaw,
            posteriors=self._p,
            alarms=self._alarm_state,
            height_patch=self._patch.sample_many(true_pose),
            tow=tow,
            docking=docking,
        )
        obs32 = self._builder.build(self._mission, inputs)
        return {a: obs32[i].copy() for i, a in enumerate(self.possible_agents) if a in self.agents}

    def _infos(self, events: dict[str, list[str]], failure: str | None) -> dict[str, dict]:
        return agent_infos(
            self.possible_agents,
            self.agents,
            self._mission,
            self._tow,
            self.config.tow.rescuer_side,
            self._p,
            self._alarm_state,
            self._labels,
            events,
            failure,
            self._t_s,
            self.numeric_infos,
        )

    # -- the reference hot path, for tests and benchmarks --------------------------------------------

    def use_tick_by_tick(self, enabled: bool = True) -> None:
        """Sensors, detector and alarm once per sensor tick (the reference the windows reproduce)."""
        self._tick_by_tick = bool(enabled)
        if self._episode_ready:
            self._use_hot_path(self._tick_by_tick)

    def _use_hot_path(self, per_tick: bool) -> None:
        window = self._window_path
        objects = tick_by_tick(*window) if per_tick else window
        self._world.use_sensors(objects[0], objects[1])
        self._onboard.detector, self._onboard.alarm = objects[2], objects[3]

    # -- extras for scripted policies, rendering, tests and benchmarks ------------------------------

    @property
    def world(self) -> World | None:
        """The simulation (``None`` before the first reset)."""
        return self._world

    @property
    def sim(self):
        """The physics client wrapper of :attr:`world`."""
        return self._world.sim if self._world is not None else None

    @property
    def rovers(self) -> tuple[Rover, ...]:
        return tuple(self._world.rovers) if self._world is not None else ()

    @property
    def mission(self) -> Mission:
        return self._mission

    @property
    def onboard(self) -> Onboard:
        """Every rover's detector and alarm in the current episode."""
        return self._onboard

    @property
    def observation_builder(self) -> ObservationBuilder:
        return self._builder

    @property
    def layout(self) -> MissionLayout:
        return self._layout

    @property
    def terrain(self):
        return self._world.terrain if self._world is not None else None

    @property
    def hazard(self):
        """The hazard of the current episode's scene, or None."""
        return self._world.hazard if self._world is not None else None

    @property
    def height_patch(self) -> HeightPatch:
        """The sampler of the observation's local height patch for the current scene."""
        return self._patch

    @property
    def sim_time_s(self) -> float:
        """Simulated time since the episode started (s)."""
        return float(self._t_s)

    @property
    def p_entrapped(self) -> np.ndarray:
        """Each rover's current P(entrapped) (a copy)."""
        return self._p[:, 2].copy()

    def known_map(self) -> dict:
        """The map a mission planner would have from orbit (see :meth:`World.known_map`)."""
        return self._world.known_map()

    def claw_geometry(self, agent: str) -> tuple[float, float]:
        """(distance m, misalignment rad) of a rescuer's claw to its hook, ground truth (NaN off a rescue)."""
        return self._tow.claw_geometry(self.possible_agents.index(self._check_agent(agent)))

    def tow_segments(self) -> list[tuple[np.ndarray, np.ndarray, float]]:
        """World endpoints and tension of every latched line (for rendering)."""
        return self._tow.segments()

    def render(self):
        if self.render_mode is None:
            warnings.warn("render() called without a render_mode; pass render_mode='rgb_array'", stacklevel=2)
            return None
        if self._world is None or not self._episode_ready:
            raise RuntimeError("render() needs a reset() first")
        if self.render_mode == "human":
            return None  # the GUI shows the world live
        if self._renderer is None:
            self._renderer = MissionRenderer(self._render_config)
        return self._renderer.render(self)

    @property
    def renderer(self) -> MissionRenderer | None:
        """The camera of ``render()`` (created at its first call)."""
        return self._renderer

    def close(self) -> None:
        if self._world is not None:
            self._world.close()
            self._world = None
        self._episode_ready = False
        self.agents = []
        self._closed = True


def _last_tick(window: tuple) -> tuple:
    """The last tick of a sensor's window reading (its arrays' last entry on the time axis)."""
    return window._make(x[-1] for x in window)


def parallel_env(render_mode: str | None = None, **config: Any) -> RoverRescueEnv:
    """The mission as a PettingZoo ``ParallelEnv``; keyword arguments are MissionConfig fields
    (and ``numeric_infos``)."""
    return RoverRescueEnv(render_mode=render_mode, **config)


def env(render_mode: str | None = None, **config: Any):
    """The AEC form of :func:`parallel_env`."""
    return parallel_to_aec(parallel_env(render_mode=render_mode, **config))


__all__ = ["ENV_ID", "RoverRescueEnv", "env", "parallel_env"]
