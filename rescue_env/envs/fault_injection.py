"""Carrying out ``MissionConfig.faults`` in a running episode (see :mod:`rescue_env.mission.faults`).

Two hooks of the mission env call in here:

* :func:`episode_reference`, once per episode, builds the episode's velocity
  reference with its faults: scheduled outages go into the sensor itself
  (they are its own dropouts, so its state after one is what a real dropout
  leaves), and noise bursts wrap it (:class:`NoiseBurstReference`);
* :func:`apply_faults`, before each control step, sets the wheel motors'
  strengths and the claws' grip for that step. Both are functions of the
  schedule and the time, so a restored snapshot needs nothing more.

Nothing is touched, wrapped or drawn when no fault is configured.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rescue_env.mission.faults import WHEELS, FaultConfig, Windows, inside
from rescue_env.sim.rover import Rover
from rescue_env.sim.sensors import (
    MeasuredVelocitySensor,
    TrackerConfig,
    VelocityMeasurement,
    VisualOdometryConfig,
    make_velocity_reference,
)
from rescue_env.sim.sensors.readings import RoverRngs
from rescue_env.sim.tow_line import TowLine

HEALTHY = (1.0,) * len(WHEELS)

#: The spawn-key entry of the noise bursts' stream under the reference sensor's seed sequence.
#: ``spawn`` hands out keys 0, 1, ... (one per rover), which never reach it, so the stream is
#: independent of the sensor's noise and leaves every other draw of the episode where it was.
BURST_STREAM_KEY = 0x62757273


def apply_motor_faults(
    faults: FaultConfig, agents: Sequence[str], rovers: Sequence[Rover], t_s: float
) -> None:
    """Set the faulty rover's wheel strengths for the control step starting at ``t_s``.

    Stateless (a function of the schedule and the time), so a restored snapshot needs nothing more;
    nothing is touched when no motor fault is configured.
    """
    if faults.motor_rover is None:
        return
    strengths = faults.wheel_strengths(faults.motor_rover, t_s)
    rovers[list(agents).index(faults.motor_rover)].set_wheel_strengths(strengths or HEALTHY)


def apply_tow_faults(faults: FaultConfig, lines: Sequence[TowLine], t_s: float) -> None:
    """Set every claw's grip for the control step starting at ``t_s`` (the slipping tow line).

    The grip acts in :meth:`TowLine.tension`: a pull above it opens the claw, so the line stops
    pulling in the physics. Nothing is touched when no slip is configured.
    """
    if faults.tow_slip_start_s is None:
        return
    grip = faults.tow_grip_limit_n(t_s)
    for line in lines:
        line.grip_limit_n = grip


def apply_faults(
    faults: FaultConfig, agents: Sequence[str], rovers: Sequence[Rover], lines: Sequence[TowLine], t_s: float
) -> None:
    """The faults in force for the control step starting at ``t_s``: wheel motors and claws."""
    apply_motor_faults(faults, agents, rovers, t_s)
    apply_tow_faults(faults, lines, t_s)


def episode_reference(
    faults: FaultConfig,
    agents: Sequence[str],
    configs: Sequence[TrackerConfig | VisualOdometryConfig],
    seed: np.random.SeedSequence,
) -> MeasuredVelocitySensor:
    """The episode's velocity reference (:func:`make_velocity_reference`) with its outages and bursts.

    Args:
        faults: the schedule.
        agents: agent names, in rover order.
        configs: each rover's reference configuration.
        seed: the reference's seed sequence: the sensor's noise streams are spawned from it, and
            the bursts draw from a stream derived from it (:data:`BURST_STREAM_KEY`), so the same
            seed gives the same noise. Without outages or bursts the sensor is the plain one.
    """
    reference = make_velocity_reference(configs, np.random.default_rng(seed))
    outages = faults.reference_outages(agents)
    if any(outages):
        # Every sensor make_velocity_reference builds takes a schedule (the protocol does not ask it).
        reference.schedule_outages(outages)  # type: ignore[attr-defined]
    bursts = faults.noise_bursts(agents)
    if not any(bursts):
        return reference
    stream = np.random.SeedSequence(seed.entropy, spawn_key=(*seed.spawn_key, BURST_STREAM_KEY))
    return NoiseBurstReference(
        reference, bursts, faults.reference_noise_burst_std_mps, np.random.default_rng(stream)
    )


class NoiseBurstReference:
    """A velocity reference whose samples taken inside burst windows carry extra Gaussian noise.

    Rover ``i``'s fresh sample at a time inside one of ``bursts[i]`` gets
    ``std_mps`` times three standard normals (one draw of ``rng`` per burst
    sample, in rover order) added to its body-frame linear velocity; a held
    reading repeats its sample's noise; a fresh sample outside every window is
    the sensor's own. Poses, angular velocities and flags pass through.

    Args:
        sensor: the wrapped :class:`MeasuredVelocitySensor`.
        bursts: per rover, its ``(start_s, end_s)`` windows.
        std_mps: noise std per axis (m/s).
        rng: the bursts' own generator.
    """

    def __init__(
        self,
        sensor: MeasuredVelocitySensor,
        bursts: Sequence[Windows],
        std_mps: float,
        rng: np.random.Generator,
    ) -> None:
        if len(bursts) != sensor.n_rovers:
            raise ValueError(
                f"NoiseBurstReference: bursts must have one entry per rover ({sensor.n_rovers}), "
                f"got {len(bursts)}"
            )
        self.sensor = sensor
        self.bursts = tuple(tuple(b) for b in bursts)
        self.std_mps = float(std_mps)
        self.rng = rng
        self._rovers = [i for i, windows in enumerate(self.bursts) if windows]
        self._offset = np.zeros((sensor.n_rovers, 3))

    @property
    def n_rovers(self) -> int:
        return self.sensor.n_rovers

    @property
    def rate_hz(self) -> float:
        return self.sensor.rate_hz

    def schedule_outages(self, windows_s: Sequence[Sequence[tuple[float, float]]]) -> None:
        self.sensor.schedule_outages(windows_s)  # type: ignore[attr-defined]

    def reset(
        self,
        t_s: float = 0.0,
        position: np.ndarray | None = None,
        quaternion: np.ndarray | None = None,
        rng: RoverRngs | None = None,
    ) -> None:
        """Reset the sensor (see its ``reset``); the reading after it carries no burst noise."""
        self.sensor.reset(t_s, position, quaternion, rng)
        self._offset = np.zeros_like(self._offset)

    def _step(self, t_s: float, fresh: np.ndarray) -> None:
        """Update the burst rovers' offsets for the reading at ``t_s`` (``fresh``: (N,) new samples)."""
        for i in self._rovers:
            if fresh[i]:
                if inside(self.bursts[i], t_s):
                    self._offset[i] = self.std_mps * self.rng.standard_normal(3)
                else:
                    self._offset[i] = 0.0

    def _may_touch(self, times: Sequence[float]) -> bool:
        """Whether a reading at these times may differ from the sensor's."""
        if self._offset.any():
            return True
        return any(inside(self.bursts[i], float(t)) for i in self._rovers for t in times)

    def measure(self, t_s: float, position: np.ndarray, quaternion: np.ndarray) -> VelocityMeasurement:
        m = self.sensor.measure(t_s, position, quaternion)
        if not self._may_touch((t_s,)):
            return m
        self._step(float(t_s), np.asarray(m.fresh))
        v = m.v_body_mps + self._offset
        v.setflags(write=False)
        return m._replace(v_body_mps=v)

    def measure_window(
        self, t_s: np.ndarray, position: np.ndarray, quaternion: np.ndarray
    ) -> VelocityMeasurement:
        m = self.sensor.measure_window(t_s, position, quaternion)
        times = [float(t) for t in t_s]
        if not self._may_touch(times):
            return m
        offsets = np.empty((len(times), self.n_rovers, 3))
        fresh = np.asarray(m.fresh)
        for k, t in enumerate(times):
            self._step(t, fresh[k])
            offsets[k] = self._offset
        v = m.v_body_mps + offsets
        v.setflags(write=False)
        return m._replace(v_body_mps=v)
