"""The world: a scene of ground, hazard and rovers in one Sim, and the loop that advances it.

:class:`World` is the simulation loop every runner uses, the recorder
(:mod:`rescue_env.data.recording`) and the environments (:mod:`rescue_env.envs`)
alike:

* :meth:`World.reset` builds a :class:`Scene` (ground, then hazards, then
  rovers) only when it differs from the one built last; otherwise it restores
  the snapshot saved right after the build. Either way it then places every
  rover with :meth:`~rescue_env.sim.rover.Rover.reset_pose` at the ground
  height under its start and lets them settle, so an episode is the same
  whatever ran before (a body spawned by ``loadURDF`` and one moved by
  ``resetBasePositionAndOrientation`` differ in the last bits, so every
  episode places its rovers the same way).
* :meth:`World.start_sensors` hands the world the episode's onboard sensors
  (encoders, a velocity reference, ground truth) and starts them from the
  settled state.
* :meth:`World.advance` runs whole sensor periods of physics. Between the
  physics steps it only reads every rover's raw joint and base state; the
  sensors then convert the period's ticks in one windowed call each
  (``measure_window``: the same readings and random draws as one call per
  tick, a fraction of the numpy call overhead). It returns the
  :class:`SensorWindow`.

State rows. A rover's raw state is 19 numbers, in the order of
:class:`RoverStates`: 4 wheel angles (FL FR RL RR, cumulative), 2 steering
angles (FL FR), base position (3, m; its centre of mass), orientation (x, y,
z, w), linear (3, m/s) and angular (3, rad/s) velocity, all world frame.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from rescue_env.sim.bullet import Sim
from rescue_env.sim.physics_config import PhysicsConfig
from rescue_env.sim.rover import Rover
from rescue_env.sim.rover_config import FLIP_TILT_RAD, RoverConfig, tilt_from_quaternion
from rescue_env.sim.sensors import EncoderReading, GroundTruth, TruthReading, VelocityMeasurement
from rescue_env.sim.terrain import Terrain, TerrainConfig, build_terrain

#: A rover counts as settled below these speeds; they are far below any sensor's noise floor.
REST_SPEED_MPS = 1e-3
REST_RATE_RADPS = 1e-2
#: Chassis contacts whose normal is steeper than this count as resting on, not hitting, an obstacle.
RESTING_NORMAL_Z = 0.5
#: Radius (m) around a start in which the highest ground sets the height a rover is placed at.
PLACEMENT_RADIUS_M = 0.5

#: Columns of one rover's raw state row, in the order of RoverStates' fields.
STATE_PARTS = (slice(0, 4), slice(4, 6), slice(6, 9), slice(9, 13), slice(13, 16), slice(16, 19))
STATE_WIDTH = 19
#: The velocity columns of a row read without velocities.
_NO_VELOCITIES = (math.nan,) * 6

#: A start: the ground point ``(x, y)`` (m) under the chassis centre and the heading (rad).
Start = tuple[tuple[float, float], float]


def display_available() -> bool:
    """Whether a PyBullet GUI can open (it kills the process when no display is reachable)."""
    if sys.platform.startswith("linux"):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


class RoverStates(NamedTuple):
    """All rovers' state at one instant, a row per rover (world frame; joints as ``Rover.read_joints``)."""

    wheel_angle_rad: np.ndarray  # (N, 4) cumulative, FL FR RL RR
    steer_angle_rad: np.ndarray  # (N, 2) FL FR
    position_m: np.ndarray  # (N, 3) base origin (its centre of mass)
    quaternion: np.ndarray  # (N, 4) x y z w
    linear_velocity_mps: np.ndarray  # (N, 3)
    angular_velocity_radps: np.ndarray  # (N, 3)

    @classmethod
    def from_rows(cls, rows: np.ndarray) -> RoverStates:
        """Split raw state rows (..., 19) into the named parts (views, no copies)."""
        return cls(*(rows[..., part] for part in STATE_PARTS))


@dataclass(frozen=True)
class Scene:
    """What a world is built from. Equal scenes share one build.

    Attributes:
        terrain: the ground.
        terrain_seed: seed of the ground's shape.
        hazard: a hazard (:mod:`rescue_env.sim.hazards`) or None; it must be a frozen, hashable
            description, since scenes are compared to decide whether to rebuild.
        more_hazards: further hazards, built after ``hazard`` in order (several victims, each
            with its own hazard); they need ``hazard``.
    """

    terrain: TerrainConfig
    terrain_seed: int
    hazard: Any = None
    more_hazards: tuple[Any, ...] = ()

    def __post_init__(self) -> None:
        if self.more_hazards and self.hazard is None:
            raise ValueError(
                f"Scene.more_hazards needs a first hazard, got hazard=None and {self.more_hazards!r}"
            )

    @property
    def hazards(self) -> tuple[Any, ...]:
        """Every hazard of the scene, ``hazard`` first (empty without one)."""
        return () if self.hazard is None else (self.hazard, *self.more_hazards)


class SensorWindow(NamedTuple):
    """One advance's sensor readings, each with a leading time axis of the period's ticks.

    Attributes:
        times_s: the ticks' times since the episode start.
        states: raw rover states at every tick (T, N, 19). Without truth at every tick (see below)
            the base velocities (the last six columns) are read at the last tick only: NaN before it.
        encoders, reference: the encoders' and the velocity reference's readings (T, N, ...).
        truth: ground truth of every tick as one (T * N) batch, tick-major, or ``None`` when the
            world was started with ``truth_every_tick=False`` (then read :meth:`World.truth_now`).
    """

    times_s: list[float]
    states: np.ndarray
    encoders: EncoderReading
    reference: VelocityMeasurement
    truth: TruthReading | None


class World:
    """``len(names)`` rovers in one scene of one :class:`~rescue_env.sim.bullet.Sim`.

    Use it as a context manager or call :meth:`close` (idempotent).

    Args:
        names: the rovers' body names, in index order.
        physics: engine settings.
        rover: every rover's body and drive.
        gui: open the PyBullet GUI (one per process at most).
    """

    def __init__(
        self,
        names: Sequence[str],
        physics: PhysicsConfig | None = None,
        rover: RoverConfig | None = None,
        gui: bool = False,
    ) -> None:
        self.names = tuple(names)
        if not self.names or len(set(self.names)) != len(self.names):
            raise ValueError(f"names must be distinct rover names, got {names!r}")
        self.rover_config = rover if rover is not None else RoverConfig()
        self.sim = Sim(physics, gui=gui)
        self.terrain: Terrain | None = None
        self.hazard: Any = None
        self.hazard_body_id: int | None = None
        self.hazards: tuple[Any, ...] = ()
        self.hazard_body_ids: tuple[int, ...] = ()
        self.rovers: list[Rover] = []
        self._scene: Scene | None = None
        self._built_snapshot: int | None = None
        self._settled_snapshot: int | None = None
        self._settled_key: tuple | None = None
        self._last_start_key: tuple | None = None
        self._reads: list[tuple[int, list[int]]] = []
        self._rover_ids: dict[int, int] = {}
        self._obstacle_ids: set[int] = set()
        self._sensors: tuple[Any, Any, GroundTruth] | None = None
        self._window_truth: GroundTruth | None = None

    @property
    def n(self) -> int:
        return len(self.names)

    # -- lifecycle --------------------------------------------------------------------------------

    def close(self) -> None:
        """Disconnect the physics; calling it again does nothing."""
        self.sim.close()
        self.rovers = []
        self._scene = None

    @property
    def closed(self) -> bool:
        return self.sim.closed

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- scenes -----------------------------------------------------------------------------------

    def reset(
        self,
        scene: Scene,
        starts: Sequence[Start],
        settle_steps: int,
        *,
        until_rest: bool = True,
        keep_settled: bool = False,
    ) -> bool:
        """Build or restore ``scene``, place the rovers at ``starts`` and let them settle.

        Args:
            scene: the ground and hazard.
            starts: per rover, its start.
            settle_steps: physics steps the rovers settle with their motors holding still.
            until_rest: end the settling early, after the first step at which every rover rests.
            keep_settled: when the same scene and starts come back, restore the settled state saved
                the second time they came instead of settling again (``saveState`` costs about as
                much as settling on rocky ground, so a settled state is kept only for starts that
                repeat).

        Returns:
            Whether the scene was built anew (the ground's bodies changed).
        """
        if self.sim.closed:
            raise RuntimeError("the world is closed")
        if len(starts) != self.n:
            raise ValueError(f"need one start per rover ({self.n}), got {len(starts)}")
        starts = tuple(((float(x), float(y)), float(yaw)) for (x, y), yaw in starts)
        rebuilt = scene != self._scene
        if rebuilt:
            self._build(scene, starts)
        start_key = (scene, starts)
        if keep_settled and start_key == self._settled_key:
            self.sim.restore_snapshot(self._settled_snapshot)  # type: ignore[arg-type]
        else:
            self.sim.restore_snapshot(self._built_snapshot)  # type: ignore[arg-type]
            self.place(starts)
            self.settle(settle_steps, until_rest=until_rest)
            if keep_settled and start_key == self._last_start_key:
                if self._settled_snapshot is not None:
                    self.sim.remove_snapshot(self._settled_snapshot)
                self._settled_snapshot = self.sim.save_snapshot()
                self._settled_key = start_key
                self.sim.restore_snapshot(self._settled_snapshot)
        self._last_start_key = start_key
        for rover in self.rovers:
            rover.command(0.0, 0.0)  # motor targets are not part of a snapshot
        return rebuilt

    def _build(self, scene: Scene, starts: Sequence[Start]) -> None:
        sim = self.sim
        sim.reset()
        self.terrain = terrain = build_terrain(sim, scene.terrain, seed=scene.terrain_seed)
        self.hazard = scene.hazard
        self.hazards = scene.hazards
        # The first hazard keeps the plain name every one-hazard scene gives it.
        self.hazard_body_ids = tuple(
            hazard.build(sim, terrain, "hazard" if k == 0 else f"hazard_{k}").body_id
            for k, hazard in enumerate(scene.hazards)
        )
        self.hazard_body_id = self.hazard_body_ids[0] if self.hazard_body_ids else None
        self.rovers = []
        for name, ((x, y), yaw) in zip(self.names, starts, strict=True):
            ground = terrain.max_height_near(x, y, PLACEMENT_RADIUS_M)
            self.rovers.append(Rover(sim, name, self.rover_config, (x, y, ground), yaw))
        self._reads = [(r.body_id, list(r.wheel_joints + r.steer_joints)) for r in self.rovers]
        self._rover_ids = {r.body_id: i for i, r in enumerate(self.rovers)}
        self._obstacle_ids = {ob.body_id for ob in terrain.obstacles if ob.body_id >= 0}
        self._scene = scene
        self._built_snapshot = sim.save_snapshot()
        self._settled_snapshot = None
        self._settled_key = None
        self._last_start_key = None

    def place(self, starts: Sequence[Start]) -> None:
        """Put every rover at rest at its start, on the highest ground within ``PLACEMENT_RADIUS_M``."""
        terrain = self.terrain
        assert terrain is not None
        for rover, ((x, y), yaw) in zip(self.rovers, starts, strict=True):
            rover.reset_pose((x, y, terrain.max_height_near(x, y, PLACEMENT_RADIUS_M)), yaw)

    def settle(self, steps: int, *, until_rest: bool = True) -> int:
        """Step with the motors holding; with ``until_rest``, stop once every rover rests. Returns steps."""
        if not until_rest:
            self.sim.step(steps)
            return steps
        for k in range(steps):
            self.sim.step(1)
            x = self.read_state()
            speed = np.sqrt((x.linear_velocity_mps**2).sum(axis=1)).max()
            spin = np.sqrt((x.angular_velocity_radps**2).sum(axis=1)).max()
            if speed < REST_SPEED_MPS and spin < REST_RATE_RADPS:
                return k + 1
        return steps

    def known_map(self) -> dict:
        """The map a mission planner would have from orbit: the terrain's height grid and obstacles.

        Keys: ``heights_m`` (nx, ny), ``origin_m``, ``cell_m`` and ``obstacles`` (a tuple of
        :class:`rescue_env.sim.terrain.Obstacle`).
        """
        t = self.terrain
        assert t is not None
        return {
            "heights_m": t.heights_m,
            "origin_m": t.origin_m,
            "cell_m": t.cell_m,
            "obstacles": t.obstacles,
        }

    def collisions(self) -> np.ndarray:
        """Per rover: its chassis or a wheel touches another rover, or its chassis hits an obstacle.

        A chassis contact whose normal is steeper than ``RESTING_NORMAL_Z`` rests on the obstacle
        (a belly on a ridge) rather than hitting it.
        """
        # Filtered queries: PyBullet then builds Python tuples only for the contacts that can count,
        # not for every wheel on the ground. A contact of two rovers is reported for both.
        contacts = self.sim.get_contact_points
        obstacle_ids = self._obstacle_ids
        ids = [rover.body_id for rover in self.rovers]
        out = [False] * len(ids)
        for i, body in enumerate(ids):
            for j in range(i + 1, len(ids)):
                if contacts(bodyA=body, bodyB=ids[j]):
                    out[i] = out[j] = True
            if not out[i]:
                for cp in contacts(bodyA=body, linkIndexA=-1):
                    if cp[2] in obstacle_ids and abs(cp[7][2]) < RESTING_NORMAL_Z:
                        out[i] = True
                        break
        return np.array(out, dtype=bool)

    # -- state ------------------------------------------------------------------------------------

    def read_into(self, out: np.ndarray) -> None:
        """Every rover's raw state into ``out`` (n, 19): the layout of :class:`RoverStates`."""
        out[:] = np.reshape(self.read_values(), (self.n, STATE_WIDTH))

    def read_values(self, velocities: bool = True) -> list[float]:
        """Every rover's raw state row, concatenated (n * 19 floats in the layout of :class:`RoverStates`).

        Without ``velocities`` the base velocities are not read (one PyBullet call less per rover)
        and their six columns are NaN.
        """
        sim = self.sim
        joint_states, base_pose, base_velocity = (
            sim.get_joint_states,
            sim.get_base_pose,
            sim.get_base_velocity,
        )
        values: list[float] = []
        for body, joints in self._reads:
            s = joint_states(body, joints)
            (px, py, pz), (qx, qy, qz, qw) = base_pose(body)
            values += (s[0][0], s[1][0], s[2][0], s[3][0], s[4][0], s[5][0], px, py, pz, qx, qy, qz, qw)
            if velocities:
                linear, angular = base_velocity(body)
                values += linear
                values += angular
            else:
                values += _NO_VELOCITIES
        return values

    def read_state(self) -> RoverStates:
        """Every rover's joint and base state now, from the physics (one row per rover)."""
        rows = np.empty((self.n, STATE_WIDTH))
        self.read_into(rows)
        return RoverStates.from_rows(rows)

    # -- sensors and stepping ---------------------------------------------------------------------

    def start_sensors(
        self, encoders: Any, reference: Any, ticks_per_window: int, *, truth_every_tick: bool = True
    ) -> RoverStates:
        """Start the episode's sensors at ``t = 0`` from the current (settled) state; returns that state.

        ``encoders`` and ``reference`` are batched over the rovers
        (:class:`~rescue_env.sim.sensors.Encoders`, a velocity reference). Ground truth
        is measured at every tick of a window as one batch when ``truth_every_tick``;
        otherwise :meth:`truth_now` measures it on demand.
        """
        self._sensors = (encoders, reference, GroundTruth(self.n))
        self._window_truth = GroundTruth(ticks_per_window * self.n) if truth_every_tick else None
        state = self.read_state()
        encoders.reset(0.0, state.wheel_angle_rad, state.steer_angle_rad)
        reference.reset(0.0, state.position_m, state.quaternion)
        return state

    @property
    def sensors(self) -> tuple[Any, Any, GroundTruth]:
        """The episode's ``(encoders, velocity reference, ground truth)``."""
        if self._sensors is None:
            raise RuntimeError("no sensors yet: call start_sensors() first")
        return self._sensors

    def use_sensors(self, encoders: Any, reference: Any, truth: GroundTruth | None = None) -> None:
        """Swap in other objects for the running sensors (their per-tick forms, or restored copies)."""
        self._sensors = (encoders, reference, truth if truth is not None else self.sensors[2])

    @property
    def scene(self) -> Scene | None:
        """The scene built last (``None`` before the first reset)."""
        return self._scene

    def truth_now(self, state: RoverStates) -> TruthReading:
        """Ground truth of one state (N rovers)."""
        return self.sensors[2].measure(
            state.position_m, state.quaternion, state.linear_velocity_mps, state.angular_velocity_radps
        )

    def advance(
        self,
        times_s: Sequence[float],
        substeps_per_tick: int,
        before_substep: Callable[[], None] | None = None,
        after_tick: Callable[[], None] | None = None,
    ) -> SensorWindow:
        """Run one sensor period of ``substeps_per_tick`` physics steps per tick time, then sense them.

        Args:
            times_s: the episode times of the ticks (the caller's clock: tick ``k`` ends after
                ``(k + 1) * substeps_per_tick`` physics steps).
            substeps_per_tick: physics steps per sensor tick.
            before_substep: called before every physics step (e.g. to apply tow-line forces, which
                PyBullet clears after each step); without it each tick's steps run as one call.
            after_tick: called after every tick's physics steps, while the contacts are that
                tick's (e.g. to read a ground-truth label); it must only read the physics.
        """
        sim, n, ticks = self.sim, self.n, len(times_s)
        encoders, reference, _ = self.sensors
        # Velocities feed ground truth only: without truth at every tick, the last tick's will do.
        every_tick = self._window_truth is not None
        values: list[float] = []
        for k in range(ticks):
            if before_substep is None:
                sim.step(substeps_per_tick)
            else:
                for _ in range(substeps_per_tick):
                    before_substep()
                    sim.step(1)
            values += self.read_values(every_tick or k == ticks - 1)
            if after_tick is not None:
                after_tick()
        raw = np.array(values).reshape(ticks, n, STATE_WIDTH)
        states = RoverStates.from_rows(raw)
        enc = encoders.measure_window(times_s, states.wheel_angle_rad, states.steer_angle_rad)
        ref = reference.measure_window(times_s, states.position_m, states.quaternion)
        tru = None
        if self._window_truth is not None:
            flat = RoverStates.from_rows(raw.reshape(ticks * n, STATE_WIDTH))
            tru = self._window_truth.measure(*flat[2:])
        return SensorWindow(list(times_s), raw, enc, ref, tru)


def flipped(state: RoverStates) -> np.ndarray:
    """Per rover: turned over (tilted beyond ``FLIP_TILT_RAD``), the test of ``Rover.is_flipped``."""
    tilts = [tilt_from_quaternion(x, y) for x, y in state.quaternion[:, :2].tolist()]
    return np.array(tilts) > FLIP_TILT_RAD
