"""Velocity references per rover: mixing sensor types behind one interface, and building the reference."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from rescue_env.sim.sensors.arrays import readonly
from rescue_env.sim.sensors.checks import check_n_rovers, check_times, rover_generators
from rescue_env.sim.sensors.config import TrackerConfig, VisualOdometryConfig
from rescue_env.sim.sensors.inputs import Inputs
from rescue_env.sim.sensors.readings import MeasuredVelocitySensor, RoverRngs, VelocityMeasurement
from rescue_env.sim.sensors.tracker import Tracker
from rescue_env.sim.sensors.visual_odometry import VisualOdometry


class PerRoverVelocitySensor:
    """Different velocity references on different rovers behind one :class:`MeasuredVelocitySensor`.

    Each member sensor is batched over its own rovers; a call slices the
    inputs by rover, runs every member, and scatters the results into full
    ``(N, ...)`` arrays. ``rate_hz`` is the fastest member's: call it at least
    that often.
    """

    def __init__(
        self, members: Sequence[tuple[MeasuredVelocitySensor, Sequence[int]]], n_rovers: int
    ) -> None:
        self._n = check_n_rovers("PerRoverVelocitySensor", n_rovers)
        seen: list[int] = []
        self._members: list[tuple[MeasuredVelocitySensor, np.ndarray]] = []
        for sensor, rovers in members:
            index = np.asarray(rovers, dtype=np.int64).reshape(-1)
            if not isinstance(sensor, MeasuredVelocitySensor) or sensor.n_rovers != index.size:
                raise ValueError(
                    f"PerRoverVelocitySensor: member {sensor!r} must be a MeasuredVelocitySensor "
                    f"for {index.size} rovers {index.tolist()}"
                )
            seen.extend(index.tolist())
            self._members.append((sensor, index))
        if sorted(seen) != list(range(self._n)):
            raise ValueError(
                f"PerRoverVelocitySensor: members must cover rovers 0..{self._n - 1} once each, got {seen}"
            )
        self._inputs = Inputs("PerRoverVelocitySensor", self._n, [("position", 3), ("quaternion", 4)])

    @property
    def n_rovers(self) -> int:
        return self._n

    @property
    def rate_hz(self) -> float:
        return max(sensor.rate_hz for sensor, _ in self._members)

    @property
    def members(self) -> tuple[tuple[MeasuredVelocitySensor, tuple[int, ...]], ...]:
        return tuple((sensor, tuple(index.tolist())) for sensor, index in self._members)

    def reset(
        self,
        t_s: float = 0.0,
        position: np.ndarray | None = None,
        quaternion: np.ndarray | None = None,
        rng: RoverRngs | None = None,
    ) -> None:
        """Reset every member on its rows; a new ``rng`` is split per rover, then handed out by rover."""
        rngs = None if rng is None else rover_generators(rng, self._n, "PerRoverVelocitySensor")
        if (position is None) != (quaternion is None):
            raise ValueError("PerRoverVelocitySensor.reset: give both position and quaternion, or neither")
        x = None if position is None else self._inputs.load(position, quaternion)
        for sensor, index in self._members:
            sensor.reset(
                t_s,
                None if x is None else x[index, :3],
                None if x is None else x[index, 3:],
                None if rngs is None else [rngs[i] for i in index],
            )

    def schedule_outages(self, windows_s: Sequence[Sequence[tuple[float, float]]]) -> None:
        """Scheduled outages per rover (see ``PoseReference.schedule_outages``), handed to each member."""
        if len(windows_s) not in (0, self._n):
            raise ValueError(
                f"PerRoverVelocitySensor.schedule_outages: windows_s must have one entry per rover "
                f"({self._n}), got {len(windows_s)}"
            )
        for sensor, index in self._members:
            sensor.schedule_outages([windows_s[i] for i in index] if windows_s else ())  # type: ignore[attr-defined]

    def measure(self, t_s: float, position: np.ndarray, quaternion: np.ndarray) -> VelocityMeasurement:
        n = self._n
        x = self._inputs.load(position, quaternion)
        v = np.empty((n, 3))
        w = np.empty((n, 3))
        pose = np.empty((n, 3))
        valid = np.empty(n, dtype=bool)
        fresh = np.empty(n, dtype=bool)
        for sensor, index in self._members:
            m = sensor.measure(t_s, x[index, :3], x[index, 3:])
            v[index] = m.v_body_mps
            w[index] = m.w_body_radps
            pose[index] = m.pose_xyyaw
            valid[index] = m.valid
            fresh[index] = m.fresh
        readonly(v, w, pose, valid, fresh)
        return VelocityMeasurement(v, w, pose, valid, fresh)

    def measure_window(
        self, t_s: np.ndarray, position: np.ndarray, quaternion: np.ndarray
    ) -> VelocityMeasurement:
        """:meth:`measure` at ``T`` consecutive ticks: every member runs its own window on its rows."""
        # Each member checks the times against its own clock.
        t = np.array(check_times("PerRoverVelocitySensor", t_s, -math.inf))
        steps, n = t.shape[0], self._n
        x = self._inputs.load_window(steps, position, quaternion)
        v = np.empty((steps, n, 3))
        w = np.empty((steps, n, 3))
        pose = np.empty((steps, n, 3))
        valid = np.empty((steps, n), dtype=bool)
        fresh = np.empty((steps, n), dtype=bool)
        for sensor, index in self._members:
            m = sensor.measure_window(t, x[:, index, :3], x[:, index, 3:])
            v[:, index] = m.v_body_mps
            w[:, index] = m.w_body_radps
            pose[:, index] = m.pose_xyyaw
            valid[:, index] = m.valid
            fresh[:, index] = m.fresh
        readonly(v, w, pose, valid, fresh)
        return VelocityMeasurement(v, w, pose, valid, fresh)


def make_velocity_reference(
    configs: Sequence[TrackerConfig | VisualOdometryConfig],
    rng: RoverRngs,
) -> MeasuredVelocitySensor:
    """The velocity reference of ``len(configs)`` rovers, rover ``i`` configured by ``configs[i]``.

    Rovers that share a configuration share one batched sensor. Rover ``i``
    always gets the ``i``-th per-rover generator, so its readings are the same
    whichever sensors the other rovers carry.
    """
    configs = list(configs)
    n = check_n_rovers("make_velocity_reference", len(configs))
    rngs = rover_generators(rng, n, "make_velocity_reference")
    groups: dict[TrackerConfig | VisualOdometryConfig, list[int]] = {}
    for i, config in enumerate(configs):
        if not isinstance(config, (TrackerConfig, VisualOdometryConfig)):
            raise ValueError(
                f"make_velocity_reference: configs[{i}] must be a TrackerConfig or VisualOdometryConfig, "
                f"got {config!r}"
            )
        groups.setdefault(config, []).append(i)

    def build(config: TrackerConfig | VisualOdometryConfig, rovers: list[int]) -> MeasuredVelocitySensor:
        kind = Tracker if isinstance(config, TrackerConfig) else VisualOdometry
        return kind(config, len(rovers), [rngs[i] for i in rovers])

    if len(groups) == 1:
        ((config, rovers),) = groups.items()
        return build(config, rovers)
    return PerRoverVelocitySensor([(build(c, r), r) for c, r in groups.items()], n)
