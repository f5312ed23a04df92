"""What every clocked sensor shares: its rovers and noise streams, sample clock, outages, checks and reset.

:class:`ClockedSensor` is the base of the sensors that sample on their own
clock (:class:`~rescue_env.sim.sensors.encoders.Encoders`,
:class:`~rescue_env.sim.sensors.tracker.Tracker`,
:class:`~rescue_env.sim.sensors.visual_odometry.VisualOdometry`);
:class:`PoseReference` adds what the two velocity references share: pose
inputs, per-rover valid and fresh flags, and a reset that may start at a pose.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, ClassVar, Generic, TypeVar

import numpy as np

from rescue_env.sim.sensors.arrays import readonly, stack
from rescue_env.sim.sensors.checks import check_n_rovers, check_time, check_times, rover_generators
from rescue_env.sim.sensors.clock import Outages, SampleClock
from rescue_env.sim.sensors.inputs import Inputs
from rescue_env.sim.sensors.readings import RoverRngs, VelocityMeasurement

ConfigT = TypeVar("ConfigT")
ReadingT = TypeVar("ReadingT", bound=tuple)


class ClockedSensor(Generic[ConfigT, ReadingT]):
    """A sensor of ``n_rovers`` rovers that samples at ``config.rate_hz`` and holds its reading in between.

    A subclass declares:

    * ``config_type``: its configuration's class (which has a ``rate_hz`` in Hz);
    * ``input_fields``: name and width of each (N, width) array its
      ``measure(t_s, ...)`` takes after the time, in call order;
    * ``outage_fields``: the names of the configuration's long-run outage
      probability and mean outage duration (s), or None for a sensor that
      never fails;

    and implements ``measure`` as :meth:`_measure` (time and input checks, the
    clock, the held reading) around its own ``_sample``, ``reset`` starting
    with :meth:`_restart`, and ``measure_window``, whose general path is
    :meth:`_measure_ticks`. Its ``__init__`` ends by calling its ``reset``.
    """

    config_type: ClassVar[type]
    input_fields: ClassVar[tuple[tuple[str, int], ...]]
    outage_fields: ClassVar[tuple[str, str] | None] = None

    def __init__(self, config: ConfigT, n_rovers: int, rng: RoverRngs) -> None:
        owner = type(self).__name__
        kind = self.config_type.__name__
        if not isinstance(config, self.config_type):
            article = "an" if kind[0] in "AEIOU" else "a"
            raise ValueError(f"{owner}: config must be {article} {kind}, got {config!r}")
        self._owner = owner
        self.config = config
        rate_hz: float = config.rate_hz  # type: ignore[attr-defined]
        self._n = check_n_rovers(owner, n_rovers)
        self._rngs = rover_generators(rng, self._n, owner)
        self._clock = SampleClock(rate_hz)
        self._inputs = Inputs(owner, self._n, self.input_fields)
        if self.outage_fields is None:
            probability, mean_duration_s = 0.0, 1.0 / rate_hz
        else:
            probability, mean_duration_s = (getattr(config, name) for name in self.outage_fields)
        self._outages = Outages(probability, mean_duration_s, rate_hz, self._n)
        # Scheduled outages (an injected fault): per rover, [start, end) windows of sample time.
        self._scheduled: tuple[tuple[tuple[float, float], ...], ...] = ()
        # What a held reading's ``fresh`` is: a subclass with per-rover flags replaces it.
        self._stale: Any = False
        self._last_t = -math.inf
        self._last: ReadingT

    @property
    def n_rovers(self) -> int:
        return self._n

    @property
    def rate_hz(self) -> float:
        """Samples per second (Hz)."""
        return self.config.rate_hz  # type: ignore[attr-defined]

    def measure(self, t_s: float, *inputs: np.ndarray) -> ReadingT:
        raise NotImplementedError

    def _sample(self, t: float, x: np.ndarray) -> ReadingT:
        """Take the sample due at ``t`` (s; the clock has moved past it) and store it in ``self._last``.

        ``x`` is the (N, width) buffer of this call's inputs, the sensor's own and reused by the
        next call: copy what is kept.
        """
        raise NotImplementedError

    def _measure(self, t_s: float, *inputs: np.ndarray) -> ReadingT:
        """The body of every ``measure``: check the time and inputs, then sample if one is due, else hold."""
        t = check_time(self._owner, t_s, self._last_t)
        x = self._inputs.load(*inputs)
        if not self._clock.due(t):
            return self._held()
        self._clock.advance(t)
        return self._sample(t, x)

    def _restart(self, t_s: float, rng: RoverRngs | None, sampled: bool) -> float:
        """The start of every ``reset``; returns ``t_s`` checked.

        New noise streams from ``rng`` (if given), every rover up, the clock restarted at ``t_s``
        (``sampled``: a sample is taken at ``t_s`` itself).
        """
        t = check_time(self._owner, t_s, -math.inf)
        if rng is not None:
            self._rngs = rover_generators(rng, self._n, self._owner)
        self._outages.reset()
        self._clock.reset(t, sampled=sampled)
        self._last_t = t
        return t

    def _window_times(self, t_s: np.ndarray | Sequence[float]) -> list[float]:
        """A window's tick times (s) as a list of floats, checked against each other and the last call."""
        return check_times(self._owner, t_s, self._last_t)

    def _held(self) -> ReadingT:
        """The previous reading again, its arrays the same objects, marked not fresh."""
        if self._last.fresh is not self._stale:  # type: ignore[attr-defined]
            self._last = self._last._replace(fresh=self._stale)  # type: ignore[attr-defined]
        return self._last

    def schedule_outages(self, windows_s: Sequence[Sequence[tuple[float, float]]]) -> None:
        """Make rover ``i``'s samples taken inside ``windows_s[i]``'s ``[start, end)`` windows missing.

        A scheduled outage is handled as one of the sensor's own dropouts (the
        reading is invalid and holds the last estimate), on top of the random
        outage process, which draws its numbers all the same, so nothing
        changes outside the windows. An empty window list per rover (or
        ``windows_s=()``) clears the schedule. It survives :meth:`reset`.
        """
        if len(windows_s) not in (0, self._n):
            raise ValueError(
                f"{self._owner}.schedule_outages: windows_s must have one entry per rover ({self._n}), "
                f"got {len(windows_s)}"
            )
        windows = tuple(tuple((float(a), float(b)) for a, b in rover) for rover in windows_s)
        for i, rover in enumerate(windows):
            for a, b in rover:
                if not (0.0 <= a < b < math.inf):
                    raise ValueError(
                        f"{self._owner}.schedule_outages: windows_s[{i}] must hold (start_s, end_s) with "
                        f"0 <= start_s < end_s < inf, got {(a, b)!r}"
                    )
        self._scheduled = windows if any(windows) else ()

    def _scheduled_out(self, t_s: float) -> np.ndarray | None:
        """(N,) rovers in a scheduled outage at ``t_s``, or None when none is."""
        if not self._scheduled:
            return None
        out = np.array([any(a <= t_s < b for a, b in rover) for rover in self._scheduled])
        return out if out.any() else None

    def _schedule_touches(self, times: Sequence[float]) -> bool:
        """Whether any of these sample times falls in a scheduled outage."""
        return bool(self._scheduled) and any(self._scheduled_out(t) is not None for t in times)

    def _step_outages(self, t_s: float | None = None) -> np.ndarray | None:
        """The (N,) up mask of the sample at ``t_s``, or None when every rover is up for certain.

        The random process is stepped (and draws) only when enabled; a scheduled outage takes its
        rovers down on top of it (a sensor that passes no time has none).
        """
        up = self._outages.step(self._rngs) if self._outages.enabled else None
        scheduled = None if t_s is None else self._scheduled_out(t_s)
        if scheduled is None:
            return up
        return ~scheduled if up is None else up & ~scheduled

    def _measure_ticks(self, times: Sequence[float], x: np.ndarray) -> ReadingT:
        """``measure`` at each tick of a loaded (T, N, width) window, stacked: the general window path."""
        slices = self._inputs.slices
        return stack([self.measure(t, *(x[k, :, part] for part in slices)) for k, t in enumerate(times)])


class PoseReference(ClockedSensor[ConfigT, VelocityMeasurement]):
    """A velocity reference that reads the true pose: ``measure(t_s, position, quaternion)``.

    Its reading's ``valid`` and ``fresh`` are (N,) flags. ``self._initialised``
    tells whether the estimate has a starting point: a reset with a pose gives
    it one, otherwise the first sample does (and is invalid). A subclass
    implements ``_start_estimate`` (for :meth:`reset`) and ``_sample``.
    """

    input_fields = (("position", 3), ("quaternion", 4))

    def __init__(self, config: ConfigT, n_rovers: int, rng: RoverRngs) -> None:
        super().__init__(config, n_rovers, rng)
        self._not_fresh = np.zeros(self._n, dtype=bool)
        self._all_valid = np.ones(self._n, dtype=bool)
        readonly(self._not_fresh, self._all_valid)
        self._stale = self._not_fresh
        self._initialised = False

    def reset(
        self,
        t_s: float = 0.0,
        position: np.ndarray | None = None,
        quaternion: np.ndarray | None = None,
        rng: RoverRngs | None = None,
    ) -> None:
        """Forget the history at ``t_s``; with a pose (both arrays) the rover is taken to be at rest there.

        With a pose the estimate starts from it (a sample at ``t_s``) and the reading is valid;
        without one the first sample initialises the estimate and is invalid.

        Args:
            t_s: simulation time (s).
            position: (N, 3) true world position of the body origin (m), or None.
            quaternion: (N, 4) true world orientation (x, y, z, w), or None.
            rng: new noise streams (one generator spawned per rover, or a sequence of them), or
                None to keep drawing from the current ones.
        """
        if (position is None) != (quaternion is None):
            raise ValueError(f"{self._owner}.reset: give both position and quaternion, or neither")
        self._initialised = position is not None
        t = self._restart(t_s, rng, sampled=self._initialised)
        self._last = self._at_rest(self._start_estimate(t, position, quaternion))

    def measure(self, t_s: float, position: np.ndarray, quaternion: np.ndarray) -> VelocityMeasurement:
        """Sample all rovers if a sample is due, else return the previous reading (not fresh).

        Args:
            t_s: simulation time (s), non-decreasing.
            position: (N, 3) true world position of the body origin (m).
            quaternion: (N, 4) true world orientation (x, y, z, w).
        """
        return self._measure(t_s, position, quaternion)

    def _start_estimate(
        self, t_s: float, position: np.ndarray | None, quaternion: np.ndarray | None
    ) -> np.ndarray:
        """Restart the estimate at ``t_s``, at this pose or (both None) nowhere yet.

        Returns the (N, 3) pose (x, y, yaw) to report until the next sample.
        """
        raise NotImplementedError

    def _at_rest(self, pose: np.ndarray) -> VelocityMeasurement:
        """The reading after a reset: at rest at ``pose`` (N, 3), valid if initialised, not fresh."""
        n = self._n
        v = np.zeros((n, 3))
        w = np.zeros((n, 3))
        valid = np.full(n, self._initialised)
        readonly(v, w, pose, valid)
        return VelocityMeasurement(v, w, pose, valid, self._not_fresh)
