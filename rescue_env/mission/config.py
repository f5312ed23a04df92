"""The mission environment's configuration: one frozen dataclass with documented defaults.

``rescue_env.parallel_env(**overrides)`` builds a :class:`MissionConfig` from
keyword overrides; ``reset(options={"scenario": ..., "victim": ...})`` overrides
the scenario and victim per episode. Sub-configurations left as ``None`` are
taken from the fidelity preset (:func:`fidelity_preset`).

Fidelity presets:

* ``"default"``: :class:`~rescue_env.sim.bullet.PhysicsConfig` defaults (200 Hz, 20
  solver iterations, friction pyramid) and 10-lug cylinder wheels on 0.2 m
  terrain cells: a raw rocky step of two rovers costs about 260 us, 19x real
  time for physics (benchmarks/bench_physics.py, quiet machine).
* ``"fast"``: ``PhysicsConfig.fast()`` (10 solver iterations) at 50 Hz
  (:data:`FAST_PHYSICS_RATE_HZ`) instead of 200 Hz, sphere wheels, and
  sensors/detector at 50 Hz: a rocky physics step costs about 0.7x a default
  one (187 against 260 us) and there are a quarter as many, for training
  (bench_env: 43-46x real time against 13x for the default on a quiet
  machine). Contacts and motors are softer, a rover stuck in sand barely
  jiggles, and the detector sees half the samples (its switching rates are
  per second, so its timing is unchanged), so detector statistics shift a
  little. The scripted team frees 49/50 high-centred and 50/50 sand-trapped
  victims with no false SOS (``bench_mission.py --fidelity fast``; 50/50 and
  50/50 at the default). ``RoverRescue/Approach-v0`` runs this preset at
  100 Hz, the rate its shipped policy was trained at.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from rescue_env.mission.comms import ChannelConfig
from rescue_env.mission.layout import SCENARIO_KINDS, LayoutConfig
from rescue_env.mission.mission import MissionRules, RewardConfig
from rescue_env.sim.physics_config import PhysicsConfig
from rescue_env.sim.rover_config import RoverConfig
from rescue_env.sim.sensors import EncoderConfig, TrackerConfig, VisualOdometryConfig
from rescue_env.sim.tow_line import TowConfig

FIDELITIES = ("default", "fast")
#: Physics rate of the ``fast`` preset: one physics step per 50 Hz sensor tick.
FAST_PHYSICS_RATE_HZ = 50.0
DETECTORS = ("hmm", "paper", "authors")
REFERENCE_SENSORS = ("tracker", "vo")


def fidelity_preset(fidelity: str) -> tuple[PhysicsConfig, RoverConfig, float]:
    """Physics, rover configuration and sensor rate (Hz) of a fidelity preset."""
    if fidelity == "default":
        return PhysicsConfig(), RoverConfig(), 100.0
    if fidelity == "fast":
        return PhysicsConfig.fast(rate_hz=FAST_PHYSICS_RATE_HZ), RoverConfig(wheel_shape="sphere"), 50.0
    raise ValueError(f"fidelity must be one of {FIDELITIES}, got {fidelity!r}")


def _positive(owner: str, name: str, value: float) -> None:
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float))
        or not math.isfinite(value)
        or value <= 0
    ):
        raise ValueError(f"{owner}.{name} must be positive and finite, got {value!r}")


@dataclass(frozen=True)
class MissionConfig:
    """Everything that defines a rescue mission episode.

    Attributes:
        num_rovers: number of rovers (agents ``rover_0`` ...), at least 2.
        scenario: ``flat``, ``rocky``, ``high_centered`` or ``jiggling``
            (see :mod:`rescue_env.mission.layout`).
        terrain: ``"flat"`` or ``"rocky"`` ground under a hazard scenario;
            ``None`` = flat for the ``flat`` scenario, rocky otherwise.
        terrain_seed: fixes the terrain across episodes (fast resets: the
            world is rebuilt only when the terrain or hazard changes); ``None``
            draws it from each reset's seed.
        victim: the rover that meets the hazard; ``None`` = chosen from the seed.
        control_rate_hz: policy steps per simulated second (10 Hz).
        sensor_rate_hz: encoder / reference sensor / detector rate; ``None``
            = the preset's (100 Hz, the paper's 10 ms samples; 50 Hz fast);
            must divide the physics rate, and the control rate must divide it.
        max_cycles: control steps before truncation; the default (1800 = 180 s)
            leaves room for entrapment, detection, approach, tow and resume.
        fidelity: ``"default"`` or ``"fast"`` (see the module docstring).
        physics, rover: override the preset's physics / rover configuration.
        encoder, tracker, visual_odometry: sensor configurations; ``None``
            encoder / tracker = the defaults at ``sensor_rate_hz``.
        reference_sensors: the velocity reference per rover, ``"tracker"`` or
            ``"vo"``; one name applies to every rover.
        channel: comms latency, drop probability and range.
        tow: claw, winch and line.
        detector: ``"hmm"`` (the Naive Bayes detector with an HMM transition,
            default), ``"paper"`` (the literal recursion with the authors'
            probability clamp) or ``"authors"`` (the authors' ROS node:
            smoothed velocities, re-tuned model, clamped recursion).
        detector_model: model preset name for ``hmm`` / ``paper`` (see
            ``detector.get_model``). Default ``"sim"``, the model fitted on
            simulated recordings by ``rover-rescue detect fit``: the paper's
            model flags no PyBullet entrapment, because a speed-controlled
            rover stuck at 0.25 m/s gives Q of about 0.24, under its 0.28
            crossover.
        alarm_threshold, alarm_hold_s, alarm_release_hold_s: the
            ``EntrapmentAlarm`` that raises the SOS.
        rules: mission timing and thresholds; rewards: reward weights.
        layout: where lanes, starts and hazards go.
        height_patch_size: cells per side of the local height patch (odd).
        height_patch_spacing_m: spacing of the patch's samples.
        docking_sensor_range_m: range of the short-range sensor that sees the
            target tow point.
        settle_s: simulated time the rovers settle on the ground at reset
            before the episode starts (not part of the episode).
    """

    num_rovers: int = 2
    scenario: str = "high_centered"
    terrain: str | None = None
    terrain_seed: int | None = None
    victim: str | None = None
    control_rate_hz: float = 10.0
    sensor_rate_hz: float | None = None
    max_cycles: int = 1800
    fidelity: str = "default"
    physics: PhysicsConfig | None = None
    rover: RoverConfig | None = None
    encoder: EncoderConfig | None = None
    tracker: TrackerConfig | None = None
    visual_odometry: VisualOdometryConfig = field(default_factory=VisualOdometryConfig)
    reference_sensors: str | tuple[str, ...] = "tracker"
    channel: ChannelConfig = field(default_factory=ChannelConfig)
    tow: TowConfig = field(default_factory=TowConfig)
    detector: str = "hmm"
    detector_model: str = "sim"
    alarm_threshold: float = 0.9
    alarm_hold_s: float = 0.3
    alarm_release_hold_s: float = 0.5
    rules: MissionRules = field(default_factory=MissionRules)
    rewards: RewardConfig = field(default_factory=RewardConfig)
    layout: LayoutConfig = field(default_factory=LayoutConfig)
    height_patch_size: int = 7
    height_patch_spacing_m: float = 0.3
    docking_sensor_range_m: float = 3.0
    settle_s: float = 0.5

    def __post_init__(self) -> None:
        owner = "MissionConfig"
        if isinstance(self.num_rovers, bool) or not isinstance(self.num_rovers, int) or self.num_rovers < 2:
            raise ValueError(f"{owner}.num_rovers must be an int >= 2, got {self.num_rovers!r}")
        if self.scenario not in SCENARIO_KINDS:
            raise ValueError(f"{owner}.scenario must be one of {SCENARIO_KINDS}, got {self.scenario!r}")
        if self.terrain not in (None, "flat", "rocky"):
            raise ValueError(f"{owner}.terrain must be None, 'flat' or 'rocky', got {self.terrain!r}")
        if self.terrain_seed is not None and (
            isinstance(self.terrain_seed, bool)
            or not isinstance(self.terrain_seed, int)
            or self.terrain_seed < 0
        ):
            raise ValueError(f"{owner}.terrain_seed must be None or an int >= 0, got {self.terrain_seed!r}")
        agents = tuple(f"rover_{i}" for i in range(self.num_rovers))
        if self.victim is not None and self.victim not in agents:
            raise ValueError(f"{owner}.victim must be None or one of {agents}, got {self.victim!r}")
        _positive(owner, "control_rate_hz", self.control_rate_hz)
        if self.sensor_rate_hz is not None:
            _positive(owner, "sensor_rate_hz", self.sensor_rate_hz)
        if isinstance(self.max_cycles, bool) or not isinstance(self.max_cycles, int) or self.max_cycles < 1:
            raise ValueError(f"{owner}.max_cycles must be an int >= 1, got {self.max_cycles!r}")
        if self.fidelity not in FIDELITIES:
            raise ValueError(f"{owner}.fidelity must be one of {FIDELITIES}, got {self.fidelity!r}")
        refs = self.reference_sensors_per_rover
        if len(refs) != self.num_rovers or any(r not in REFERENCE_SENSORS for r in refs):
            raise ValueError(
                f"{owner}.reference_sensors must be one of {REFERENCE_SENSORS} or one per rover "
                f"({self.num_rovers}), got {self.reference_sensors!r}"
            )
        if self.detector not in DETECTORS:
            raise ValueError(f"{owner}.detector must be one of {DETECTORS}, got {self.detector!r}")
        if not (0.0 < self.alarm_threshold < 1.0):
            raise ValueError(f"{owner}.alarm_threshold must be in (0, 1), got {self.alarm_threshold!r}")
        for name in ("alarm_hold_s", "alarm_release_hold_s", "settle_s"):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0:
                raise ValueError(f"{owner}.{name} must be finite and >= 0, got {value!r}")
        size = self.height_patch_size
        if isinstance(size, bool) or not isinstance(size, int) or size < 1 or size % 2 == 0:
            raise ValueError(f"{owner}.height_patch_size must be an odd int >= 1, got {size!r}")
        _positive(owner, "height_patch_spacing_m", self.height_patch_spacing_m)
        _positive(owner, "docking_sensor_range_m", self.docking_sensor_range_m)
        # The preset's configurations, resolved once: the properties below return these objects
        # (frozen, so sharing them is safe) instead of rebuilding them at every access.
        preset_physics, preset_rover, preset_rate = fidelity_preset(self.fidelity)
        physics = self.physics if self.physics is not None else preset_physics
        sensor_rate = self.sensor_rate_hz if self.sensor_rate_hz is not None else preset_rate
        object.__setattr__(self, "_physics_config", physics)
        object.__setattr__(self, "_rover_config", self.rover if self.rover is not None else preset_rover)
        object.__setattr__(self, "_sensor_rate", sensor_rate)
        # The rates must nest: physics / sensor / control.
        physics.substeps_per(sensor_rate, f"{owner}.sensor_rate_hz")
        ratio = sensor_rate / self.control_rate_hz
        if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
            raise ValueError(
                f"{owner}.control_rate_hz={self.control_rate_hz!r} must divide sensor_rate_hz="
                f"{sensor_rate!r} evenly"
            )
        if self.tow.rescuer_side not in ("front", "rear"):
            raise ValueError(
                f"{owner}.tow.rescuer_side must be 'front' or 'rear', got {self.tow.rescuer_side!r}"
            )
        encoder = self.encoder if self.encoder is not None else EncoderConfig(rate_hz=sensor_rate)
        tracker = self.tracker if self.tracker is not None else TrackerConfig(rate_hz=sensor_rate)
        object.__setattr__(self, "_encoder_config", encoder)
        object.__setattr__(self, "_tracker_config", tracker)

    @property
    def physics_config(self) -> PhysicsConfig:
        """The physics in force: ``physics``, or the fidelity preset's."""
        return self._physics_config

    @property
    def rover_config(self) -> RoverConfig:
        """The rover in force: ``rover``, or the fidelity preset's."""
        return self._rover_config

    @property
    def sensor_rate(self) -> float:
        """Sensor and detector rate in force (Hz)."""
        return self._sensor_rate

    @property
    def encoder_config(self) -> EncoderConfig:
        """``encoder``, or the default encoders at ``sensor_rate``."""
        return self._encoder_config

    @property
    def tracker_config(self) -> TrackerConfig:
        """``tracker``, or the default tracker at ``sensor_rate``."""
        return self._tracker_config

    @property
    def reference_sensors_per_rover(self) -> tuple[str, ...]:
        refs = self.reference_sensors
        return (refs,) * self.num_rovers if isinstance(refs, str) else tuple(refs)

    @property
    def terrain_kind(self) -> str:
        if self.terrain is not None:
            return self.terrain
        return "flat" if self.scenario == "flat" else "rocky"

    @property
    def agents(self) -> tuple[str, ...]:
        return tuple(f"rover_{i}" for i in range(self.num_rovers))

    def with_overrides(self, **overrides: object) -> MissionConfig:
        """A copy with some fields replaced (validated again)."""
        unknown = sorted(set(overrides) - set(self.__dataclass_fields__))
        if unknown:
            raise ValueError(
                f"unknown MissionConfig field(s) {unknown}; known: {sorted(self.__dataclass_fields__)}"
            )
        return replace(self, **overrides)
