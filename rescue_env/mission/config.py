"""The mission environment's configuration: one frozen dataclass with documented defaults.

``rescue_env.parallel_env(**overrides)`` builds a :class:`MissionConfig` from
keyword overrides; ``reset(options={"scenario": ..., "victim": ..., "victims": ...})``
overrides the scenario and victims per episode. Sub-configurations left as ``None`` are
taken from the fidelity preset (:func:`fidelity_preset`).

Fidelity presets:

* ``"default"``: :class:`~rescue_env.sim.physics_config.PhysicsConfig`
  defaults (200 Hz, 20 solver iterations, friction pyramid), lugged cylinder
  wheels, and sensors and detector at 100 Hz (the paper's 10 ms samples).
* ``"fast"``: ``PhysicsConfig.fast()`` (10 solver iterations) at
  :data:`FAST_PHYSICS_RATE_HZ` instead of 200 Hz, sphere wheels, and sensors
  and detector at 50 Hz: a quarter as many physics steps, each cheaper, for
  training. Contacts and motors are softer, a rover stuck in sand barely
  jiggles, and the detector sees half the samples (its switching rates are
  per second, so its timing is unchanged), so detector statistics shift a
  little. ``RoverRescue/Approach-v0`` runs this preset with 100 Hz physics.
"""

from __future__ import annotations

from dataclasses import MISSING, dataclass, replace
from functools import cached_property
from typing import Any

from detector.validation import (
    at_least,
    check_known_fields,
    checked,
    instance_of,
    non_negative_float,
    non_negative_int,
    one_of,
    open_unit_float,
    optional,
    positive_float,
    positive_int,
    tuple_of,
    validate_fields,
)
from rescue_env.mission.comms import ChannelConfig
from rescue_env.mission.faults import FaultConfig
from rescue_env.mission.layout import HAZARD_KINDS, LayoutConfig, agent_names, check_victims, victim_count
from rescue_env.mission.rules import MissionRules, RewardConfig
from rescue_env.mission.world_config import WorldConfig
from rescue_env.sim.physics_config import PhysicsConfig
from rescue_env.sim.rover_config import RoverConfig
from rescue_env.sim.scenario_kinds import (
    SCENARIO_KINDS,
    TERRAIN_KINDS,
    StrEnum,
    TerrainKind,
    mission_terrain_kind,
)
from rescue_env.sim.sensors import EncoderConfig, TrackerConfig, VisualOdometryConfig
from rescue_env.sim.tow_line import TowConfig


class Fidelity(StrEnum):
    """A preset of physics, rover and sensor rate (see the module docstring)."""

    DEFAULT = "default"
    FAST = "fast"


class DetectorKind(StrEnum):
    """The onboard entrapment detector (see :attr:`MissionConfig.detector`)."""

    HMM = "hmm"
    PAPER = "paper"
    AUTHORS = "authors"


class ReferenceSensor(StrEnum):
    """A rover's velocity reference: the external tracker or visual odometry."""

    TRACKER = "tracker"
    VO = "vo"


FIDELITIES: tuple[str, ...] = tuple(f.value for f in Fidelity)
#: Physics rate of the ``fast`` preset: one physics step per 50 Hz sensor tick.
FAST_PHYSICS_RATE_HZ = 50.0
DETECTORS: tuple[str, ...] = tuple(d.value for d in DetectorKind)
REFERENCE_SENSORS: tuple[str, ...] = tuple(r.value for r in ReferenceSensor)


def fidelity_preset(fidelity: str) -> tuple[PhysicsConfig, RoverConfig, float]:
    """Physics, rover configuration and sensor rate (Hz) of a fidelity preset."""
    if fidelity == Fidelity.DEFAULT:
        return PhysicsConfig(), RoverConfig(), 100.0
    if fidelity == Fidelity.FAST:
        return PhysicsConfig.fast(rate_hz=FAST_PHYSICS_RATE_HZ), RoverConfig(wheel_shape="sphere"), 50.0
    raise ValueError(f"fidelity must be one of {FIDELITIES}, got {fidelity!r}")


def _nested(config_class: type) -> Any:
    """A field holding a sub-configuration: a ``config_class`` instance, by default ``config_class()``."""
    return checked(MISSING, instance_of(config_class), default_factory=config_class)


def _odd_size(name: str, value: object) -> int:
    """An odd number of cells >= 1, so the patch has a centre cell under the rover."""
    size = positive_int(name, value)
    if size % 2 == 0:
        raise ValueError(f"{name} must be an odd int >= 1, got {value!r}")
    return size


@dataclass(frozen=True)
class MissionConfig:
    """Everything that defines a rescue mission episode.

    Attributes:
        num_rovers: number of rovers (agents ``rover_0`` ...), at least 2.
        scenario: ``flat``, ``rocky``, ``high_centered`` or ``jiggling``
            (see :mod:`rescue_env.sim.scenario_kinds`).
        terrain: ``"flat"`` or ``"rocky"`` ground under a hazard scenario
            (``None`` = rocky); the ``flat`` and ``rocky`` scenarios are their
            own ground whatever it says (see :attr:`terrain_kind`).
        terrain_seed: fixes the terrain across episodes (fast resets: the
            world is rebuilt only when the terrain or hazard changes); ``None``
            draws it from each reset's seed.
        victim: the rover that meets the (first) hazard; ``None`` = chosen from the seed.
        victims: every rover that meets a hazard, in order, each on its own lane (the first is
            the one ``victim`` would name); ``None`` = ``victim`` and the rest chosen from the
            seed. Set ``victim`` or ``victims``, not both.
        num_victims: rovers that meet a hazard, each its own, in one episode; ``None`` =
            ``len(victims)``, else 1. At most ``num_rovers - 1``, so a rover is free to rescue;
            one rescuer can serve several victims in turn (see ``max_cycles``).
        victim_hazards: per victim, the hazard kind it meets (``"high_centered"`` or
            ``"jiggling"``); ``None`` = the scenario's hazard for every victim. The flat and
            rocky scenarios place no hazard and no victim whatever the victim fields say.
        control_rate_hz: policy steps per simulated second (10 Hz).
        sensor_rate_hz: encoder / reference sensor / detector rate; ``None``
            = the preset's (100 Hz, the paper's 10 ms samples; 50 Hz fast);
            must divide the physics rate, and the control rate must divide it.
        max_cycles: control steps before truncation; the default (1800 = 180 s)
            leaves room for entrapment, detection, approach, tow and resume of one
            victim; a rescuer serving two victims in turn needs about twice as long.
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
        faults: injected faults (:mod:`rescue_env.mission.faults`, which says
            what each does and how the mission copes): a wheel motor that
            fails or weakens, velocity-reference outages (missing samples the
            detector skips, so no false SOS) and noise bursts, a tow claw that
            slips off above a tension (the rescuer re-latches; too many slips
            fail the rescue with ``claw_slipped``). Radio blackouts are
            ``channel.blackouts_s`` (the SOS is re-sent until answered).
        world: the ground, rocks and hazard shapes a researcher varies
            (:mod:`rescue_env.mission.world_config`; the defaults change nothing).
        height_patch_size: cells per side of the local height patch (odd).
        height_patch_spacing_m: spacing of the patch's samples.
        docking_sensor_range_m: range of the short-range sensor that sees the
            target tow point.
        settle_s: simulated time the rovers settle on the ground at reset
            before the episode starts (not part of the episode).
    """

    num_rovers: int = checked(2, at_least(2))
    scenario: str = checked("high_centered", one_of(*SCENARIO_KINDS))
    terrain: str | None = checked(None, optional(one_of(*TERRAIN_KINDS)))
    terrain_seed: int | None = checked(None, optional(non_negative_int))
    victim: str | None = None
    victims: tuple[str, ...] | None = checked(None, optional(tuple_of(instance_of(str), min_length=1)))
    num_victims: int | None = checked(None, optional(positive_int))
    victim_hazards: tuple[str, ...] | None = checked(
        None, optional(tuple_of(one_of(*HAZARD_KINDS), min_length=1))
    )
    control_rate_hz: float = checked(10.0, positive_float)
    sensor_rate_hz: float | None = checked(None, optional(positive_float))
    max_cycles: int = checked(1800, positive_int)
    fidelity: str = checked("default", one_of(*FIDELITIES))
    physics: PhysicsConfig | None = checked(None, optional(instance_of(PhysicsConfig)))
    rover: RoverConfig | None = checked(None, optional(instance_of(RoverConfig)))
    encoder: EncoderConfig | None = checked(None, optional(instance_of(EncoderConfig)))
    tracker: TrackerConfig | None = checked(None, optional(instance_of(TrackerConfig)))
    visual_odometry: VisualOdometryConfig = _nested(VisualOdometryConfig)
    reference_sensors: str | tuple[str, ...] = "tracker"
    channel: ChannelConfig = _nested(ChannelConfig)
    tow: TowConfig = _nested(TowConfig)
    detector: str = checked("hmm", one_of(*DETECTORS))
    detector_model: str = "sim"
    alarm_threshold: float = checked(0.9, open_unit_float)
    alarm_hold_s: float = checked(0.3, non_negative_float)
    alarm_release_hold_s: float = checked(0.5, non_negative_float)
    rules: MissionRules = _nested(MissionRules)
    rewards: RewardConfig = _nested(RewardConfig)
    layout: LayoutConfig = _nested(LayoutConfig)
    faults: FaultConfig = _nested(FaultConfig)
    world: WorldConfig = _nested(WorldConfig)
    height_patch_size: int = checked(7, _odd_size)
    height_patch_spacing_m: float = checked(0.3, positive_float)
    docking_sensor_range_m: float = checked(3.0, positive_float)
    settle_s: float = checked(0.5, non_negative_float)

    def __post_init__(self) -> None:
        validate_fields(self)
        owner = "MissionConfig"
        check_victims(owner, self.agents, self.victim, self.victims, self.num_victims, self.victim_hazards)
        refs = self.reference_sensors_per_rover
        if len(refs) != self.num_rovers or any(r not in REFERENCE_SENSORS for r in refs):
            raise ValueError(
                f"{owner}.reference_sensors must be one of {REFERENCE_SENSORS} or one per rover "
                f"({self.num_rovers}), got {self.reference_sensors!r}"
            )
        # The rates must nest: physics / sensor / control.
        self.physics_config.substeps_per(self.sensor_rate, f"{owner}.sensor_rate_hz")
        ratio = self.sensor_rate / self.control_rate_hz
        if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
            raise ValueError(
                f"{owner}.control_rate_hz={self.control_rate_hz!r} must divide sensor_rate_hz="
                f"{self.sensor_rate!r} evenly"
            )
        designated = self.rules.designated_rescuer
        if designated is not None and designated not in self.agents:
            raise ValueError(
                f"{owner}.rules.designated_rescuer must be one of {self.agents}, got {designated!r}"
            )
        for field, rover in self.faults.rovers.items():
            if rover not in self.agents:
                raise ValueError(f"{owner}.faults.{field} must be one of {self.agents}, got {rover!r}")
        if self.tow.rescuer_side not in ("front", "rear"):
            raise ValueError(
                f"{owner}.tow.rescuer_side must be 'front' or 'rear', got {self.tow.rescuer_side!r}"
            )

    # The configurations in force are resolved once per instance (frozen, so sharing them is safe)
    # instead of being rebuilt at every access.

    @cached_property
    def _preset(self) -> tuple[PhysicsConfig, RoverConfig, float]:
        return fidelity_preset(self.fidelity)

    @cached_property
    def physics_config(self) -> PhysicsConfig:
        """The physics in force: ``physics``, or the fidelity preset's."""
        return self.physics if self.physics is not None else self._preset[0]

    @cached_property
    def rover_config(self) -> RoverConfig:
        """The rover in force: ``rover``, or the fidelity preset's."""
        return self.rover if self.rover is not None else self._preset[1]

    @cached_property
    def sensor_rate(self) -> float:
        """Sensor and detector rate in force (Hz)."""
        return self.sensor_rate_hz if self.sensor_rate_hz is not None else self._preset[2]

    @cached_property
    def encoder_config(self) -> EncoderConfig:
        """``encoder``, or the default encoders at ``sensor_rate``."""
        return self.encoder if self.encoder is not None else EncoderConfig(rate_hz=self.sensor_rate)

    @cached_property
    def tracker_config(self) -> TrackerConfig:
        """``tracker``, or the default tracker at ``sensor_rate``."""
        return self.tracker if self.tracker is not None else TrackerConfig(rate_hz=self.sensor_rate)

    @property
    def reference_sensors_per_rover(self) -> tuple[str, ...]:
        refs = self.reference_sensors
        return (refs,) * self.num_rovers if isinstance(refs, str) else tuple(refs)

    @property
    def terrain_kind(self) -> TerrainKind:
        """The ground the mission builds (see :func:`rescue_env.sim.scenario_kinds.mission_terrain_kind`)."""
        return mission_terrain_kind(self.scenario, self.terrain)

    @property
    def agents(self) -> tuple[str, ...]:
        return agent_names(self.num_rovers)

    @property
    def victim_count(self) -> int:
        """How many rovers meet a hazard in a hazard scenario (``num_victims`` resolved)."""
        return victim_count(self.victims, self.num_victims)

    def with_overrides(self, **overrides: Any) -> MissionConfig:
        """A copy with some fields replaced (validated again)."""
        check_known_fields("MissionConfig", overrides, self.__dataclass_fields__)
        return replace(self, **overrides)
