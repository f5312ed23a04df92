"""Wheel encoders and steering sensors, and the body velocity the wheels assume."""

from __future__ import annotations

import math

import numpy as np

from rescue_env.sim.kinematics import AckermannGeometry, forward_kinematics, forward_kinematics_floats
from rescue_env.sim.sensors.arrays import draw_normals, readonly
from rescue_env.sim.sensors.base import ClockedSensor
from rescue_env.sim.sensors.config import EncoderConfig
from rescue_env.sim.sensors.readings import EncoderReading, RoverRngs

#: Windows of at most this many rover-samples (ticks times rovers) run on Python floats, where numpy's
#: fixed cost per call would dominate; larger ones on arrays. Both give the same bits.
FLOAT_PATH_MAX_SAMPLES = 16


class Encoders(ClockedSensor[EncoderConfig, EncoderReading]):
    """Wheel encoders and steering sensors of ``n_rovers`` rovers, and the velocity they assume.

    At each sample the cumulative wheel angles (rad, positive rolling forward,
    optionally with Gaussian noise) become integer counts since the last reset,
    ``floor((angle - angle_at_reset) * ticks_per_rev / 2 pi)``. The wheel speed
    is the difference of counts over the time since the previous sample (the
    sensor period), ``delta_ticks * tick_rad / dt``: the mean speed over that
    period, so it lags the true speed by half a period and is quantized to
    ``tick_rad / dt``. The assumed twist is the Ackermann forward kinematics
    (:func:`rescue_env.sim.kinematics.forward_kinematics`, the paper's
    ``J(q) q_dot``) of those speeds and the measured steering angles: the
    velocity of the chassis centre in the body frame (REP-103).
    """

    config_type = EncoderConfig
    input_fields = (("wheel_angle_rad", 4), ("steer_angle_rad", 2))

    def __init__(
        self,
        config: EncoderConfig,
        geometry: AckermannGeometry,
        n_rovers: int,
        rng: RoverRngs,
    ) -> None:
        super().__init__(config, n_rovers, rng)
        if not isinstance(geometry, AckermannGeometry):
            raise ValueError(f"Encoders: geometry must be an AckermannGeometry, got {geometry!r}")
        self.geometry = geometry
        self._inv_tick = config.ticks_per_rev / (2.0 * math.pi)
        self._noisy = config.wheel_angle_noise_std_rad > 0 or config.steer_noise_std_rad > 0
        self._noise_scale = np.array(
            [config.wheel_angle_noise_std_rad] * 4 + [config.steer_noise_std_rad] * 2
        )
        self._noise = np.zeros((self._n, 6))
        self._all_fresh: dict[int, np.ndarray] = {}  # read-only "every tick fresh" flags per window length
        self.reset()

    def reset(
        self,
        t_s: float = 0.0,
        wheel_angle_rad: np.ndarray | None = None,
        steer_angle_rad: np.ndarray | None = None,
        rng: RoverRngs | None = None,
    ) -> None:
        """Zero the counts at ``t_s``.

        With ``wheel_angle_rad`` (N, 4) the counts start from those angles and
        the first sample differences against them (a sample at ``t_s``); without
        it the first sample only sets the reference and reports zero speeds.
        ``steer_angle_rad`` (N, 2) is the steering reported until the first
        sample (default zero). ``rng`` replaces the noise streams.
        """
        self._restart(t_s, rng, sampled=wheel_angle_rad is not None)
        n = self._n
        x = self._inputs.load(
            np.zeros((n, 4)) if wheel_angle_rad is None else wheel_angle_rad,
            np.zeros((n, 2)) if steer_angle_rad is None else steer_angle_rad,
        )
        self._angle0: np.ndarray | None = None if wheel_angle_rad is None else x[:, :4].copy()
        ticks = np.zeros((n, 4), dtype=np.int64)
        speed = np.zeros((n, 4))
        steer = x[:, 4:].copy()
        v = np.zeros((n, 3))
        w = np.zeros((n, 3))
        readonly(ticks, speed, steer, v, w)
        self._last = EncoderReading(ticks, speed, steer, v, w, False)

    def measure(self, t_s: float, wheel_angle_rad: np.ndarray, steer_angle_rad: np.ndarray) -> EncoderReading:
        """Sample all rovers' encoders if a sample is due, else return the previous reading.

        Args:
            t_s: simulation time (s), non-decreasing.
            wheel_angle_rad: (N, 4) cumulative true wheel angles, FL FR RL RR.
            steer_angle_rad: (N, 2) true steering angles, FL FR, positive left.
        """
        return self._measure(t_s, wheel_angle_rad, steer_angle_rad)

    def _sample(self, t: float, x: np.ndarray) -> EncoderReading:
        if self._noisy:
            noise = self._noise
            draw_normals(self._rngs, noise)
            noise *= self._noise_scale
            x += noise
        steer = x[:, 4:].copy()
        if self._angle0 is None:
            # A first sample without a reference defines zero; no speed can be known yet.
            self._angle0 = x[:, :4].copy()
            ticks = np.zeros((self._n, 4), dtype=np.int64)
            speed = np.zeros((self._n, 4))
        else:
            counts = x[:, :4] - self._angle0
            counts *= self._inv_tick
            ticks = np.floor(counts, out=counts).astype(np.int64)
            speed = (ticks - self._last.ticks) * (self.config.tick_rad / (t - self._last_t))
        v, w = forward_kinematics(speed, steer, self.geometry)
        readonly(ticks, speed, steer, v, w)
        self._last_t = t
        self._last = EncoderReading(ticks, speed, steer, v, w, True)
        return self._last

    def measure_window(
        self, t_s: np.ndarray, wheel_angle_rad: np.ndarray, steer_angle_rad: np.ndarray
    ) -> EncoderReading:
        """:meth:`measure` at ``T`` consecutive ticks in one call (see "Windows" in the package docstring).

        Args:
            t_s: (T,) tick times (s), non-decreasing (an array or a list of floats).
            wheel_angle_rad: (T, N, 4) cumulative true wheel angles at each tick.
            steer_angle_rad: (T, N, 2) true steering angles at each tick.

        Returns:
            An :class:`EncoderReading` whose arrays have the leading time axis
            ``T``; its ``fresh`` is then a (T,) bool array.
        """
        times = self._window_times(t_s)
        steps = len(times)
        x = self._inputs.load_window(steps, wheel_angle_rad, steer_angle_rad)
        if self._angle0 is None or not self._clock.all_due(times):
            return self._measure_ticks(times, x)
        self._clock.advance(times[-1])
        if self._noisy:
            # Rover i's stream gives its T samples in tick order, as T calls of measure() would.
            noise = np.empty((self._n, steps, 6))
            draw_normals(self._rngs, noise)
            noise *= self._noise_scale
            x += noise.transpose(1, 0, 2)
        steer = x[..., 4:].copy()
        if steps * self._n <= FLOAT_PATH_MAX_SAMPLES:
            ticks, speed, v, w = self._samples_floats(times, x, steer)
        else:
            ticks, speed, v, w = self._samples_arrays(times, x, steer)
        readonly(ticks, speed, steer, v, w)
        fresh = self._all_fresh.get(steps)
        if fresh is None:
            fresh = self._all_fresh[steps] = np.ones(steps, dtype=bool)
            readonly(fresh)
        self._last_t = times[-1]
        self._last = EncoderReading(ticks[-1], speed[-1], steer[-1], v[-1], w[-1], True)
        return EncoderReading(ticks, speed, steer, v, w, fresh)

    def _samples_arrays(self, times: list[float], x: np.ndarray, steer: np.ndarray) -> tuple[np.ndarray, ...]:
        """A window's ``(ticks, wheel speeds, v, w)`` from the loaded, noisy (T, N, 6) inputs ``x``.

        ``steer`` is the (T, N, 2) steering part of ``x``, copied.
        """
        steps = len(times)
        # Row 0 holds the last sample's counts: each sample differences against the row before it.
        counts = np.empty((steps + 1, self._n, 4))
        np.subtract(x[..., :4], self._angle0, out=counts[1:])
        counts[1:] *= self._inv_tick
        np.floor(counts[1:], out=counts[1:])
        counts[0] = self._last.ticks
        ticks = counts.astype(np.int64)
        tick_rad = self.config.tick_rad
        scale = [tick_rad / (b - a) for a, b in zip([self._last_t, *times[:-1]], times, strict=True)]
        speed = (ticks[1:] - ticks[:-1]) * np.array(scale)[:, None, None]
        v, w = forward_kinematics(speed, steer, self.geometry)
        return ticks[1:], speed, v, w

    def _samples_floats(self, times: list[float], x: np.ndarray, steer: np.ndarray) -> tuple[np.ndarray, ...]:
        """:meth:`_samples_arrays` on Python floats, bit for bit (a few rovers and ticks)."""
        steps, n = len(times), self._n
        inv_tick, tick_rad, last_t = self._inv_tick, self.config.tick_rad, self._last_t
        angle0 = self._angle0.tolist()  # type: ignore[union-attr]
        previous = self._last.ticks.tolist()
        ticks: list[int] = []
        speeds: list[list[float]] = []
        for t, row in zip(times, x.tolist(), strict=True):
            scale = tick_rad / (t - last_t)
            last_t = t
            for i, (x0, x1, x2, x3, _, _) in enumerate(row):
                z0, z1, z2, z3 = angle0[i]
                p0, p1, p2, p3 = previous[i]
                k0 = math.floor((x0 - z0) * inv_tick)
                k1 = math.floor((x1 - z1) * inv_tick)
                k2 = math.floor((x2 - z2) * inv_tick)
                k3 = math.floor((x3 - z3) * inv_tick)
                previous[i] = (k0, k1, k2, k3)
                ticks += previous[i]
                speeds.append([(k0 - p0) * scale, (k1 - p1) * scale, (k2 - p2) * scale, (k3 - p3) * scale])
        twist = np.array(forward_kinematics_floats(speeds, steer, self.geometry)).reshape(steps, n, 2, 3)
        return (
            np.array(ticks, dtype=np.int64).reshape(steps, n, 4),
            np.array(speeds).reshape(steps, n, 4),
            twist[:, :, 0],
            twist[:, :, 1],
        )
