"""Recording the paper's scenarios from physics: rovers driven through a scenario, logged at the sensor rate.

:class:`ScenarioSimulation` drives a scenario's ground, hazard and
``n_rovers`` rovers on a :class:`~rescue_env.sim.world.World` (the simulation
loop the environments use too), with the real sensors of every rover
(:class:`~rescue_env.sim.sensors.Encoders`, a velocity reference,
:class:`~rescue_env.sim.sensors.GroundTruth`), all batched over the rovers.
One :meth:`~ScenarioSimulation.step` is one control period: the commands (the
scenario's scripted profile unless given) are applied, then the world runs
the period's sensor ticks and returns their readings, which are logged.

Rates: physics 200 Hz, sensors 100 Hz (the paper's 10 ms samples), control
10 Hz by default; each divides the one above it. A log's sample ``k`` (from 1)
is taken at ``t = k / sensor_rate_hz`` after the start.

Resets. :meth:`World.reset <rescue_env.sim.world.World.reset>` rebuilds the
world only when the ground or the hazard changes and otherwise restores it,
places every rover and lets it settle, motors holding still, until it rests
(at most ``settle_s``); when the same starts come back the settled state is
restored instead. The clock then restarts at zero: the same seed gives a
bit-identical log whatever ran before.

Labels. ``entrapped_truth`` is the paper's formal criterion on ground truth
(:func:`detector.criteria.entrapment_truth`: true speed below ``eps0`` while
the odometry exceeds it by more than ``eps_ag``), computed over the whole log
at the end (it depends on each sample alone); the tolerances are stored in the
log's metadata. ``stuck_truth`` is the physical label
(:mod:`rescue_env.sim.stuck_truth`: a trap holds the body and it makes no
progress): what holds each rover is read from the contacts after every sensor
tick's physics, and the progress window runs over the logged positions at the
end; its thresholds (``RecordingConfig.stuck``) are in the metadata too.

:func:`record` is the one-call form for one rover; :func:`cli_record` serves
``rover-rescue record``; :func:`record_paper_trace` serves the paper replay's
``--source sim`` (flat driving, then high-centered).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from detector.criteria import CriterionThresholds, entrapment_truth
from detector.validation import (
    checked,
    instance_of,
    non_negative_float,
    optional,
    positive_float,
    validate_fields,
)
from rescue_env.data.bags.writer import check_output_name
from rescue_env.data.logs import LogMetadata, RoverLog
from rescue_env.data.scenarios import SCENARIO_NAMES, Drive, ScenarioInstance, make_scenario, seed_streams
from rescue_env.sim.bullet import Sim
from rescue_env.sim.physics_config import PhysicsConfig
from rescue_env.sim.rover import Rover
from rescue_env.sim.rover_config import RoverConfig, criterion_for
from rescue_env.sim.sensors import (
    EncoderConfig,
    EncoderReading,
    Encoders,
    GroundTruth,
    MeasuredVelocitySensor,
    TrackerConfig,
    TruthReading,
    VelocityMeasurement,
    VisualOdometryConfig,
    make_velocity_reference,
)
from rescue_env.sim.stuck_truth import Hold, StuckTruth, StuckTruthConfig, holds, trap_floor_ids
from rescue_env.sim.terrain import Terrain
from rescue_env.sim.world import RoverStates, Scene, World

__all__ = [
    "RecordingConfig",
    "RoverStates",
    "ScenarioSimulation",
    "cli_record",
    "log_summary",
    "record",
    "record_paper_trace",
]


@dataclass(frozen=True)
class RecordingConfig:
    """How a scenario is simulated and sensed.

    Attributes:
        physics: engine settings (200 Hz, 50 solver iterations by default).
        rover: every rover's body and drive.
        sensor_rate_hz: log rate; the encoders sample at it and the reference
            at its own rate (at most this).
        control_rate_hz: how often commands change.
        settle_s: longest time the rovers settle on the ground, motors holding
            still, before the clock starts; settling ends early once every
            rover rests (checked after every physics step).
        encoder: wheel encoder configuration (its ``rate_hz`` must equal ``sensor_rate_hz``).
        reference: the velocity reference (a tracker by default, like the paper's HTC Vive).
        criterion: tolerances of the formal criterion that labels ``entrapped_truth``.
            Default: :data:`detector.criteria.DEFAULT_THRESHOLDS` with the angular
            scale set to half the rover's length (see :func:`criterion_for`).
        stuck: thresholds of the physical label ``stuck_truth``.
    """

    physics: PhysicsConfig = checked(None, instance_of(PhysicsConfig), default_factory=PhysicsConfig)
    rover: RoverConfig = checked(None, instance_of(RoverConfig), default_factory=RoverConfig)
    sensor_rate_hz: float = checked(100.0, positive_float)
    control_rate_hz: float = checked(10.0, positive_float)
    settle_s: float = checked(0.3, non_negative_float)
    encoder: EncoderConfig = checked(None, instance_of(EncoderConfig), default_factory=EncoderConfig)
    reference: TrackerConfig | VisualOdometryConfig = checked(
        None, instance_of(TrackerConfig, VisualOdometryConfig), default_factory=TrackerConfig
    )
    criterion: CriterionThresholds | None = checked(None, optional(instance_of(CriterionThresholds)))
    stuck: StuckTruthConfig = checked(None, instance_of(StuckTruthConfig), default_factory=StuckTruthConfig)

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.criterion is None:
            object.__setattr__(self, "criterion", criterion_for(self.rover))
        self.physics.substeps_per(self.sensor_rate_hz, "RecordingConfig.sensor_rate_hz")
        self.physics.substeps_per(self.control_rate_hz, "RecordingConfig.control_rate_hz")
        ratio = self.sensor_rate_hz / self.control_rate_hz
        if ratio < 1 or abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise ValueError(
                f"RecordingConfig.control_rate_hz={self.control_rate_hz!r} must divide "
                f"sensor_rate_hz={self.sensor_rate_hz!r} evenly"
            )
        if self.encoder.rate_hz != self.sensor_rate_hz:
            raise ValueError(
                f"RecordingConfig.encoder.rate_hz={self.encoder.rate_hz!r} must equal "
                f"sensor_rate_hz={self.sensor_rate_hz!r}: the log samples at the encoders' rate"
            )
        if self.reference.rate_hz > self.sensor_rate_hz:
            raise ValueError(
                f"RecordingConfig.reference.rate_hz={self.reference.rate_hz!r} must not exceed "
                f"sensor_rate_hz={self.sensor_rate_hz!r}"
            )

    @classmethod
    def fast(cls, **overrides: Any) -> RecordingConfig:
        """The cheaper physics preset: 10 solver iterations and sphere wheels.

        A sphere's contacts with the ground's triangles are the cheapest kind of contact.
        """
        base = dict(physics=PhysicsConfig.fast(), rover=RoverConfig(wheel_shape="sphere"))
        base.update(overrides)
        return cls(**base)

    @property
    def velocity_reference_name(self) -> str:
        return "tracker" if isinstance(self.reference, TrackerConfig) else "visual_odometry"


class _Samples:
    """All rovers' sensor readings, one window (control period) at a time, joined on demand.

    Windows are kept as the sensors return them (read-only arrays with a
    leading time axis), so appending costs nothing but a list entry.
    """

    def __init__(self) -> None:
        self.clear()

    def clear(self) -> None:
        self._windows: list[tuple] = []
        self._holds: list[list[Hold]] = []  # per tick, per rover
        self._count = 0

    def __len__(self) -> int:
        return self._count

    def add_holds(self, per_rover: list[Hold]) -> None:
        """What held each rover at the tick just run (ticks in order, before their window)."""
        self._holds.append(per_rover)

    def append(
        self,
        times: list[float],
        enc: EncoderReading,
        ref: VelocityMeasurement,
        tru: TruthReading,
        throttle: np.ndarray,
        steer: np.ndarray,
    ) -> None:
        ticks = len(times)
        commands = np.stack([np.tile(throttle, (ticks, 1)), np.tile(steer, (ticks, 1))])
        self._windows.append((times, enc, ref, tru, commands))
        self._count += ticks

    def arrays(self, rover: int) -> dict[str, np.ndarray]:
        """Rover ``rover``'s samples as the log schema's arrays (all but the two labels)."""
        ticks = len(self._windows[0][0])

        def joined(pick) -> np.ndarray:
            return np.concatenate([pick(w) for w in self._windows])

        def truth(field: str, width: int) -> np.ndarray:
            # Ground truth converts a window as one (ticks * n_rovers) batch, tick-major.
            return joined(lambda w: getattr(w[3], field).reshape(ticks, -1, width)[:, rover])

        return {
            "t": joined(lambda w: np.asarray(w[0])),
            "v_assumed": joined(lambda w: w[1].v_body_mps[:, rover]),
            "w_assumed": joined(lambda w: w[1].w_body_radps[:, rover]),
            "wheel_speed": joined(lambda w: w[1].wheel_speed_radps[:, rover]),
            "steer_angle": joined(lambda w: w[1].steer_angle_rad[:, rover]),
            "v_measured": joined(lambda w: w[2].v_body_mps[:, rover]),
            "w_measured": joined(lambda w: w[2].w_body_radps[:, rover]),
            "measured_valid": joined(lambda w: w[2].valid[:, rover]),
            "v_true": truth("v_body_mps", 3),
            "w_true": truth("w_body_radps", 3),
            "position": truth("position_m", 3),
            "yaw": truth("pose_xyyaw", 3)[:, 2],
            "throttle": joined(lambda w: w[4][0, :, rover]),
            "steer": joined(lambda w: w[4][1, :, rover]),
        }

    def held(self, rover: int) -> np.ndarray:
        """(T,) bool: a trap held rover ``rover`` at each sample."""
        return np.array([tick[rover] != Hold.NONE for tick in self._holds], dtype=bool)


class ScenarioSimulation:
    """``n_rovers`` rovers in one scenario world, with all their sensors and their logs.

    Rover 0 drives the scenario's route (onto its hazard, if any); rover ``i``
    starts in lane ``i`` (:meth:`ScenarioInstance.start_pose`). Use it as a
    context manager or call :meth:`close`.

    Args:
        n_rovers: how many rovers.
        config: simulation and sensor settings.
        gui: open the PyBullet GUI (one per process at most).
    """

    def __init__(self, n_rovers: int = 1, config: RecordingConfig | None = None, gui: bool = False) -> None:
        if isinstance(n_rovers, bool) or not isinstance(n_rovers, (int, np.integer)) or n_rovers < 1:
            raise ValueError(f"n_rovers must be a positive integer, got {n_rovers!r}")
        self.n_rovers = int(n_rovers)
        self.config = config if config is not None else RecordingConfig()
        if not isinstance(self.config, RecordingConfig):
            raise ValueError(f"config must be a RecordingConfig, got {self.config!r}")
        cfg = self.config
        self.world = World([f"rover_{i}" for i in range(self.n_rovers)], cfg.physics, cfg.rover, gui=gui)
        self._substeps_per_tick = cfg.physics.substeps_per(cfg.sensor_rate_hz)
        self._ticks_per_control = round(cfg.sensor_rate_hz / cfg.control_rate_hz)
        self._settle_steps = round(cfg.settle_s * cfg.physics.rate_hz)
        self.instance: ScenarioInstance | None = None
        self._floor_ids: frozenset[int] = frozenset()
        self._samples = _Samples()
        n = self.n_rovers
        self._throttle = np.zeros(n)
        self._steer = np.zeros(n)
        self._tick = 0
        self._cycle = 0

    # -- lifecycle --------------------------------------------------------------------------------

    def close(self) -> None:
        """Disconnect the physics; calling it again does nothing."""
        self.world.close()

    def __enter__(self) -> ScenarioSimulation:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def sim(self) -> Sim:
        return self.world.sim

    @property
    def terrain(self) -> Terrain | None:
        return self.world.terrain

    @property
    def rovers(self) -> list[Rover]:
        return self.world.rovers

    @property
    def time_s(self) -> float:
        """Time since the last reset (s), counted in sensor ticks."""
        return self._tick / self.config.sensor_rate_hz

    @property
    def control_period_s(self) -> float:
        return 1.0 / self.config.control_rate_hz

    @property
    def sensors(self) -> tuple[Encoders, MeasuredVelocitySensor, GroundTruth]:
        """The batched ``(encoders, velocity reference, ground truth)`` of the current episode."""
        if self.instance is None:
            raise RuntimeError("no episode yet: call reset(instance) first")
        return self.world.sensors

    @property
    def n_samples(self) -> int:
        """Sensor samples logged since the last reset."""
        return len(self._samples)

    def reset(self, instance: ScenarioInstance) -> None:
        """Start ``instance``: build or restore its world, place and settle the rovers, reset the sensors.

        When the same world and start poses come back (the same instance
        again, or seeds whose ground and starts coincide), the settled state is
        snapshotted and later resets restore it instead of settling again. The
        log is bit-identical on every path (tests hold them equal).
        """
        if not isinstance(instance, ScenarioInstance):
            raise ValueError(f"instance must be a ScenarioInstance, got {instance!r}")
        if self.world.closed:
            raise RuntimeError("ScenarioSimulation is closed")
        cfg = self.config
        scene = Scene(instance.terrain, instance.terrain_seed, instance.hazard)
        starts = [instance.start_pose(i) for i in range(self.n_rovers)]
        self.world.reset(scene, starts, self._settle_steps, until_rest=True, keep_settled=True)
        self.instance = instance
        self._floor_ids = trap_floor_ids(self.world.hazards, self.world.hazard_body_ids)
        self._tick = 0
        self._cycle = 0
        _, _, sensor_seq = seed_streams(instance.seed)
        encoder_seq, reference_seq = sensor_seq.spawn(2)
        n = self.n_rovers
        encoders = Encoders(cfg.encoder, cfg.rover.geometry, n, np.random.default_rng(encoder_seq))
        reference = make_velocity_reference([cfg.reference] * n, np.random.default_rng(reference_seq))
        # The sensors start from the settled rover, at rest.
        self.world.start_sensors(encoders, reference, self._ticks_per_control, truth_every_tick=True)
        self._samples.clear()
        self._throttle[:] = 0.0
        self._steer[:] = 0.0

    # -- stepping ---------------------------------------------------------------------------------

    def read_state(self) -> RoverStates:
        """Every rover's joint and base state now, from the physics (one row per rover)."""
        return self.world.read_state()

    def step(self, commands: np.ndarray | Sequence[Sequence[float]] | None = None) -> None:
        """Advance one control period.

        Args:
            commands: ``(n_rovers, 2)`` normalised ``(throttle, steer)``; None
                applies the scenario's profile at the current time to every rover.
        """
        if self.instance is None:
            raise RuntimeError("call reset(instance) before step()")
        rovers = self.world.rovers
        if commands is None:
            throttle, steer = self.instance.profile.command_at(self._cycle * self.control_period_s)
            for rover in rovers:
                rover.command(throttle, steer)
        else:
            array = np.asarray(commands, dtype=float)
            if array.shape != (self.n_rovers, 2):
                raise ValueError(f"commands must have shape ({self.n_rovers}, 2), got {array.shape}")
            for rover, (throttle, steer) in zip(rovers, array.tolist(), strict=True):
                rover.command(throttle, steer)  # raises on NaN/inf, clips to [-1, 1]
        for i, rover in enumerate(rovers):
            self._throttle[i], self._steer[i] = rover.last_command
        self._cycle += 1
        rate, ticks = self.config.sensor_rate_hz, self._ticks_per_control
        times = [(self._tick + k) / rate for k in range(1, ticks + 1)]
        self._tick += ticks
        window = self.world.advance(times, self._substeps_per_tick, after_tick=self._read_holds)
        self._samples.append(
            times, window.encoders, window.reference, window.truth, self._throttle, self._steer
        )

    def _read_holds(self) -> None:
        floors, stuck = self._floor_ids, self.config.stuck
        self._samples.add_holds([holds(rover, floors, stuck) for rover in self.world.rovers])

    def run(self, duration_s: float) -> None:
        """Step until ``duration_s`` has passed since the reset (whole control periods)."""
        if not (math.isfinite(duration_s) and duration_s > 0):
            raise ValueError(f"duration_s must be positive and finite, got {duration_s!r}")
        cycles = math.ceil(duration_s / self.control_period_s - 1e-9)
        for _ in range(cycles - self._cycle):
            self.step()

    # -- logs -------------------------------------------------------------------------------------

    def _metadata(self, rover: int) -> LogMetadata:
        cfg = self.config
        instance = self.instance
        assert instance is not None
        extra = {
            "scenario": instance.to_dict(),
            "n_rovers": self.n_rovers,
            "rover_config": _fields(cfg.rover),
            "solver_iterations": cfg.physics.solver_iterations,
            "settle_s": cfg.settle_s,
            "encoder": _fields(cfg.encoder),
            "reference": _fields(cfg.reference),
        }
        return LogMetadata(
            scenario=instance.name,
            seed=instance.seed,
            physics_rate_hz=cfg.physics.rate_hz,
            sensor_rate_hz=cfg.sensor_rate_hz,
            control_rate_hz=cfg.control_rate_hz,
            criterion=dataclasses.asdict(cfg.criterion),
            stuck_criterion=cfg.stuck.to_dict(),
            rover=f"rover_{rover}",
            velocity_reference=cfg.velocity_reference_name,
            extra=extra,
        )

    def log(self, rover: int = 0) -> RoverLog:
        """Rover ``rover``'s log since the reset, with both labels (formal criterion, physical)."""
        if self.instance is None or len(self._samples) == 0:
            raise ValueError("nothing recorded yet: reset(instance) and step() first")
        if (
            isinstance(rover, bool)
            or not isinstance(rover, (int, np.integer))
            or not 0 <= rover < self.n_rovers
        ):
            raise ValueError(f"rover must be in [0, {self.n_rovers}), got {rover!r}")
        arrays = self._samples.arrays(int(rover))
        label = entrapment_truth(
            arrays["v_assumed"],
            arrays["w_assumed"],
            arrays["v_true"],
            arrays["w_true"],
            self.config.criterion,
        )
        stuck = StuckTruth.label_log(
            arrays["t"], arrays["position"], self._samples.held(int(rover)), self.config.stuck
        )
        return RoverLog(
            **arrays, entrapped_truth=label.astype(bool), stuck_truth=stuck, metadata=self._metadata(rover)
        )

    def logs(self) -> list[RoverLog]:
        """Every rover's log."""
        return [self.log(i) for i in range(self.n_rovers)]


def _fields(obj: Any) -> dict[str, Any]:
    """A frozen configuration's fields as JSON-ready values."""
    out = {}
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        out[f.name] = list(value) if isinstance(value, tuple) else value
    return out


def record(
    scenario: str,
    seed: int = 0,
    duration_s: float | None = None,
    *,
    config: RecordingConfig | None = None,
    simulation: ScenarioSimulation | None = None,
    drive: Drive | None = None,
) -> RoverLog:
    """Drive one rover through ``scenario`` with its scripted profile and return its log.

    Args:
        scenario: one of :data:`rescue_env.data.scenarios.SCENARIO_NAMES`.
        seed: scenario seed (placement, terrain, sensor noise).
        duration_s: recording length (default: the scenario's).
        config: simulation and sensor settings (ignored when ``simulation`` is given).
        simulation: reuse this one-rover simulation (its world is kept when
            the next scenario's ground and hazard are the same).
        drive: commanded speed, reversing and manoeuvres (:class:`rescue_env.data.scenarios.Drive`).
    """
    if scenario not in SCENARIO_NAMES:
        raise ValueError(f"scenario must be one of {SCENARIO_NAMES}, got {scenario!r}")
    if simulation is not None and simulation.n_rovers != 1:
        raise ValueError(f"record drives one rover; simulation has {simulation.n_rovers}")
    owned = simulation is None
    sim = ScenarioSimulation(1, config) if owned else simulation
    try:
        instance = make_scenario(scenario, seed, duration_s, rover=sim.config.rover, drive=drive)
        sim.reset(instance)
        sim.run(instance.duration_s)
        return sim.log(0)
    finally:
        if owned:
            sim.close()


def record_paper_trace(seed: int = 0) -> RoverLog:
    """The paper's experiment from physics: about 6 s of flat driving, then high-centered on a ridge."""
    return record("high_centered", seed)


def log_summary(log: Mapping[str, np.ndarray], tail_s: float = 2.0) -> dict[str, Any]:
    """A few figures that say what happened in a log (JSON-ready).

    ``tail_*`` figures are means over the last ``tail_s`` seconds: where the
    rover ended up (driving, or stuck with its wheels turning). The
    ``stuck_*`` figures (the physical label) are None for a log without it.
    """
    t = np.asarray(log["t"])
    truth = np.asarray(log["entrapped_truth"], dtype=bool)
    tail = t >= t[-1] - tail_s + 1e-9
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    xy = np.asarray(log["position"])[:, :2]
    onset = np.flatnonzero(truth)
    stuck = np.asarray(log["stuck_truth"], dtype=bool) if "stuck_truth" in log else None
    stuck_onset = np.flatnonzero(stuck) if stuck is not None else np.array([], dtype=int)
    return {
        "n_samples": int(t.size),
        "tail_s": float(tail_s),
        "duration_s": float(t[-1] - t[0] + dt),
        "entrapped_fraction": float(truth.mean()),
        "first_entrapped_s": float(t[onset[0]]) if onset.size else None,
        "path_m": float(np.sum(np.linalg.norm(np.diff(xy, axis=0), axis=1))),
        "tail_true_speed_mps": float(np.linalg.norm(np.asarray(log["v_true"])[tail], axis=1).mean()),
        "tail_assumed_speed_mps": float(np.linalg.norm(np.asarray(log["v_assumed"])[tail], axis=1).mean()),
        "tail_measured_speed_mps": float(np.linalg.norm(np.asarray(log["v_measured"])[tail], axis=1).mean()),
        "tail_entrapped_fraction": float(truth[tail].mean()),
        "stuck_fraction": float(stuck.mean()) if stuck is not None else None,
        "first_stuck_s": float(t[stuck_onset[0]]) if stuck_onset.size else None,
    }


def format_summary(name: str, summary: Mapping[str, Any]) -> str:
    """One line for a log summary."""
    first = summary["first_entrapped_s"]
    stuck_first = summary.get("first_stuck_s")
    stuck = summary.get("stuck_fraction")
    stuck_text = (
        ""
        if stuck is None
        else f"stuck {100 * stuck:5.1f}% (from {'-' if stuck_first is None else f'{stuck_first:.2f} s'})  "
    )
    return (
        f"{name:<14} {summary['n_samples']:>5} samples {summary['duration_s']:6.1f} s  "
        f"path {summary['path_m']:5.2f} m  entrapped {100 * summary['entrapped_fraction']:5.1f}% "
        f"(from {'-' if first is None else f'{first:.2f} s'})  {stuck_text}"
        f"last {summary['tail_s']:g} s: true "
        f"{summary['tail_true_speed_mps']:.3f} m/s, odometry {summary['tail_assumed_speed_mps']:.3f} m/s"
    )


def cli_record(args: argparse.Namespace) -> int:
    """``rover-rescue record --scenario NAME --seed N [--duration S] [--speed MPS] [--reverse]
    [--manoeuvres] --out FILE [--format F] [--csv F]``."""
    fmt = getattr(args, "format", "npz")
    check_output_name(args.out, fmt)  # before the physics runs
    drive = Drive(
        speed_mps=getattr(args, "speed", None),
        reverse=getattr(args, "reverse", False),
        manoeuvres=getattr(args, "manoeuvres", False),
    )
    log = record(args.scenario, args.seed, args.duration, drive=drive)
    if fmt == "npz":
        path = log.save_npz(args.out)
    else:  # a bag of standard messages, with the detector's outputs (rescue_env.data.bags.writer)
        from rescue_env.data.bags.detect import save_log_bag

        path = save_log_bag(log, args.out, fmt)
    print(format_summary(args.scenario, log_summary(log)))
    print(f"log: {path}")
    if args.csv:
        print(f"csv: {log.to_csv(args.csv)}")
    return 0
