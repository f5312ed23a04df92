"""The rover's sensors, batched over rovers: wheel encoders, a velocity reference, ground truth.

Every sensor takes arrays with a leading rover axis of length ``n_rovers`` and
returns one reading for all rovers per call, because the environment samples
them at every sensor tick and per-rover Python calls would dominate its cost.

Frames and units (ROS REP-103, as in :mod:`rescue_env.sim.kinematics`): the body
frame has x forward, y left, z up, with its origin at the chassis centre. All
linear velocities are of that origin, in m/s, and all angular velocities are in
rad/s. "Body frame" velocities are world velocities expressed in the body axes.
Quaternions are ``(x, y, z, w)`` as PyBullet returns them. Wheel order is FL FR
RL RR; steering angles are FL FR, positive to the left. Positions given to the
sensors must be those of the body origin: a caller whose simulator reports the
centre of mass elsewhere converts first.

Rates. Each sensor has its own ``rate_hz`` and its own sample clock: sample
``k`` is due at ``t = k / rate_hz``. ``measure(t_s, ...)`` may be called at any
rate (typically every tick of the fastest sensor); a sensor samples when its
next sample is due and otherwise returns its previous reading unchanged (the
same objects), with the freshness flag down. Readings are read-only arrays and
are never modified later, so a caller may keep them.

Windows. ``measure_window(t_s, ...)`` takes ``T`` consecutive ticks at once
(times ``(T,)``, inputs with a leading time axis ``(T, N, ...)``) and returns
the same reading type with a leading time axis: entry ``k`` is what
``measure`` would have returned at tick ``k``, and the sensor ends in the same
state. A caller that steps physics several times per control step records the
raw state at each tick and converts it in one call; when every tick is a
sample (the sensor runs at the tick rate, no outages) the work is one
vectorised pass over the window, otherwise the window is processed tick by
tick. The two agree to rounding (the tests hold them equal).

Randomness. Every rover has its own ``numpy.random.Generator``: a sensor given
one generator spawns ``n_rovers`` children from it (``Generator.spawn``), or it
can be given one generator per rover. Rover ``i``'s noise therefore depends
only on its own stream, so a batch of two rovers equals two single-rover
sensors fed the same children, and per-rover mixing of sensor types (see
:func:`make_velocity_reference`) does not change any rover's readings.

The velocity reference. :class:`Tracker` (an HTC Vive-like pose tracker, the
paper's reference) and :class:`VisualOdometry` (the alternative the paper
proposes for real missions) both implement :class:`MeasuredVelocitySensor`:
the same ``measure(t_s, position, quaternion) -> VelocityMeasurement`` and
``reset(...)``. :func:`make_velocity_reference` takes one configuration per
rover and returns a single such sensor: a plain :class:`Tracker` or
:class:`VisualOdometry` when all rovers share a configuration, otherwise a
:class:`PerRoverVelocitySensor` that runs one batched sensor per distinct
configuration on its rows and scatters the results into full ``(N, ...)``
arrays.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np

from rescue_env.sim.kinematics import AckermannGeometry, forward_kinematics
from rescue_env.sim.rotations import (
    CONJUGATE,
    exp_rotations,
    quat_multiply,
    rotation_matrices,
    rotation_matrices_and_norms,
    rotation_vectors,
    yaw_from_matrices,
)

__all__ = [
    "EncoderConfig",
    "EncoderReading",
    "Encoders",
    "GroundTruth",
    "MeasuredVelocitySensor",
    "PerRoverVelocitySensor",
    "Tracker",
    "TrackerConfig",
    "TruthReading",
    "VelocityMeasurement",
    "VisualOdometry",
    "VisualOdometryConfig",
    "make_velocity_reference",
]

# Tolerance, in sample periods, for deciding that a sample is due: callers compute
# times like k * 0.01, which can land a hair before k / rate_hz.
_CLOCK_TOLERANCE_TICKS = 1e-6
# Quaternions from a simulator are unit to float precision; anything further off is a caller bug.
_QUATERNION_NORM_TOLERANCE = 1e-3
_MIN_SQUARED_NORM = (1.0 - _QUATERNION_NORM_TOLERANCE) ** 2
_MAX_SQUARED_NORM = (1.0 + _QUATERNION_NORM_TOLERANCE) ** 2


# --------------------------------------------------------------------------- readings


class EncoderReading(NamedTuple):
    """What the wheel encoders report for all rovers at one sample.

    ``v_body_mps`` / ``w_body_radps`` are the velocities the wheels *assume*
    (the paper's ``x_a = J(q) q_dot``), in the body frame.
    """

    ticks: np.ndarray  # (N, 4) int64, counts since reset
    wheel_speed_radps: np.ndarray  # (N, 4) differenced over the last sample period
    steer_angle_rad: np.ndarray  # (N, 2) measured steering angles
    v_body_mps: np.ndarray  # (N, 3) assumed linear velocity
    w_body_radps: np.ndarray  # (N, 3) assumed angular velocity
    fresh: bool  # a new sample was taken at this call


class VelocityMeasurement(NamedTuple):
    """What a velocity reference reports for all rovers (the paper's ``x_m``)."""

    v_body_mps: np.ndarray  # (N, 3) measured linear velocity, body frame
    w_body_radps: np.ndarray  # (N, 3) measured angular velocity, body frame
    pose_xyyaw: np.ndarray  # (N, 3) estimated x (m), y (m), yaw (rad) in the world frame
    valid: np.ndarray  # (N,) bool: the estimate is current (initialised, not in a dropout/failure)
    fresh: np.ndarray  # (N,) bool: a new estimate was produced at this call


class TruthReading(NamedTuple):
    """The simulator's true state of all rovers."""

    v_body_mps: np.ndarray  # (N, 3) true linear velocity, body frame
    w_body_radps: np.ndarray  # (N, 3) true angular velocity, body frame
    pose_xyyaw: np.ndarray  # (N, 3) true x (m), y (m), yaw (rad)
    position_m: np.ndarray  # (N, 3) world position of the body origin


@runtime_checkable
class MeasuredVelocitySensor(Protocol):
    """The interface the environment uses for a rover's velocity reference."""

    @property
    def n_rovers(self) -> int: ...

    @property
    def rate_hz(self) -> float: ...

    def reset(
        self,
        t_s: float = 0.0,
        position: np.ndarray | None = None,
        quaternion: np.ndarray | None = None,
        rng: np.random.Generator | Sequence[np.random.Generator] | None = None,
    ) -> None: ...

    def measure(self, t_s: float, position: np.ndarray, quaternion: np.ndarray) -> VelocityMeasurement: ...

    def measure_window(
        self, t_s: np.ndarray, position: np.ndarray, quaternion: np.ndarray
    ) -> VelocityMeasurement: ...


# --------------------------------------------------------------------------- configurations


def _is_real(value: object) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)


def _check_positive(owner: str, name: str, value: float) -> None:
    if not (_is_real(value) and math.isfinite(value) and value > 0):
        raise ValueError(f"{owner}.{name} must be positive and finite, got {value!r}")


def _check_non_negative(owner: str, name: str, value: float) -> None:
    if not (_is_real(value) and math.isfinite(value) and value >= 0):
        raise ValueError(f"{owner}.{name} must be non-negative and finite, got {value!r}")


def _check_probability(owner: str, name: str, value: float) -> None:
    if not (_is_real(value) and 0.0 <= value < 1.0):
        raise ValueError(f"{owner}.{name} must be in [0, 1), got {value!r}")


def _check_outage(owner: str, prob_name: str, prob: float, dur_name: str, dur: float, rate_hz: float) -> None:
    """Validate a (long-run outage probability, mean outage duration) pair; see :class:`_Outages`."""
    _check_probability(owner, prob_name, prob)
    _check_positive(owner, dur_name, dur)
    if dur * rate_hz < 1.0 - _CLOCK_TOLERANCE_TICKS:
        raise ValueError(
            f"{owner}.{dur_name} must be at least one sample period (1 / rate_hz = {1.0 / rate_hz:g} s), "
            f"got {dur!r}"
        )
    # Outages are separated by at least one good sample, which bounds the missing fraction.
    p_end = min(1.0, 1.0 / (dur * rate_hz))
    if prob > 1.0 / (1.0 + p_end):
        raise ValueError(
            f"{owner}.{prob_name} must be at most {1.0 / (1.0 + p_end):g} when outages last "
            f"{dur:g} s on average at {rate_hz:g} Hz, got {prob!r}"
        )


@dataclass(frozen=True)
class EncoderConfig:
    """Incremental wheel encoders and steering-angle sensors.

    The defaults model a drive motor encoder seen through its gearbox at 4096
    counts per wheel revolution: at the nominal 0.25 m/s on 0.13 m wheels a
    wheel turns about 12 counts per 10 ms, so one count of quantization is
    about 0.02 m/s of one wheel's rolling speed.
    """

    rate_hz: float = 100.0
    ticks_per_rev: int = 4096
    # Gaussian noise on each wheel angle before quantization (encoder eccentricity, backlash).
    wheel_angle_noise_std_rad: float = 0.0
    # Gaussian noise on each measured steering angle (a potentiometer or servo feedback).
    steer_noise_std_rad: float = 0.002

    def __post_init__(self) -> None:
        _check_positive("EncoderConfig", "rate_hz", self.rate_hz)
        if isinstance(self.ticks_per_rev, bool) or not isinstance(self.ticks_per_rev, (int, np.integer)):
            raise ValueError(f"EncoderConfig.ticks_per_rev must be an integer, got {self.ticks_per_rev!r}")
        if self.ticks_per_rev < 1:
            raise ValueError(f"EncoderConfig.ticks_per_rev must be at least 1, got {self.ticks_per_rev!r}")
        _check_non_negative("EncoderConfig", "wheel_angle_noise_std_rad", self.wheel_angle_noise_std_rad)
        _check_non_negative("EncoderConfig", "steer_noise_std_rad", self.steer_noise_std_rad)

    @property
    def tick_rad(self) -> float:
        """Wheel angle of one count (rad)."""
        return 2.0 * math.pi / self.ticks_per_rev


@dataclass(frozen=True)
class TrackerConfig:
    """An external pose tracker like the HTC Vive the paper used.

    The defaults give sub-millimetre position jitter and a 50 ms first-order
    low-pass on the differenced velocity; together they leave about 9 mm/s of
    velocity noise per axis on a still rover (see
    :meth:`velocity_noise_std_mps`), close to the spread of the paper's
    "stopped" model (variance 0.000137 of the speed, 6.8 mm/s per axis).

    Dropouts follow a two-state (Gilbert) process: ``dropout_probability`` is
    the long-run fraction of samples that are missing and
    ``dropout_mean_duration_s`` the mean length of one outage.
    """

    rate_hz: float = 100.0
    position_noise_std_m: float = 0.0005
    # Small-angle rotation noise per body axis of the measured orientation.
    orientation_noise_std_rad: float = 0.001
    # Time constant of the first-order low-pass on the differenced velocities; 0 disables it.
    velocity_filter_time_constant_s: float = 0.05
    dropout_probability: float = 0.0
    dropout_mean_duration_s: float = 0.1

    def __post_init__(self) -> None:
        _check_positive("TrackerConfig", "rate_hz", self.rate_hz)
        _check_non_negative("TrackerConfig", "position_noise_std_m", self.position_noise_std_m)
        _check_non_negative("TrackerConfig", "orientation_noise_std_rad", self.orientation_noise_std_rad)
        _check_non_negative(
            "TrackerConfig", "velocity_filter_time_constant_s", self.velocity_filter_time_constant_s
        )
        _check_outage(
            "TrackerConfig",
            "dropout_probability",
            self.dropout_probability,
            "dropout_mean_duration_s",
            self.dropout_mean_duration_s,
            self.rate_hz,
        )

    @property
    def filter_gain(self) -> float:
        """Low-pass gain per sample at the nominal period: ``dt / (tau + dt)``."""
        dt = 1.0 / self.rate_hz
        return dt / (self.velocity_filter_time_constant_s + dt)

    def _differenced_noise_std(self, per_sample_std: float) -> float:
        # White noise of std s, differenced over dt and passed through y += a (x - y), has the
        # stationary variance 2 s^2 a^2 / (dt^2 (2 - a)) (sum of the squared impulse response).
        a = self.filter_gain
        return per_sample_std * self.rate_hz * math.sqrt(2.0 * a * a / (2.0 - a))

    def velocity_noise_std_mps(self) -> float:
        """Stationary std (m/s, per axis) of the linear velocity estimate of a still rover."""
        return self._differenced_noise_std(self.position_noise_std_m)

    def angular_velocity_noise_std_radps(self) -> float:
        """Stationary std (rad/s, per axis) of the angular velocity estimate of a still rover."""
        return self._differenced_noise_std(self.orientation_noise_std_rad)


@dataclass(frozen=True)
class VisualOdometryConfig:
    """Frame-to-frame visual odometry, the reference the paper proposes for real missions.

    At each frame the relative motion since the last good frame is measured
    with Gaussian noise whose std per axis grows with speed:
    ``floor + fraction * |true velocity|`` (linear and angular separately).
    A failed frame (texture loss, blur) yields no estimate; the next good frame
    is matched against the last good one. Failures follow the same two-state
    process as the tracker's dropouts.
    """

    rate_hz: float = 20.0
    linear_noise_fraction: float = 0.03
    linear_noise_floor_mps: float = 0.003
    angular_noise_fraction: float = 0.03
    angular_noise_floor_radps: float = 0.003
    failure_probability: float = 0.02
    failure_mean_duration_s: float = 0.1

    def __post_init__(self) -> None:
        _check_positive("VisualOdometryConfig", "rate_hz", self.rate_hz)
        for name in (
            "linear_noise_fraction",
            "linear_noise_floor_mps",
            "angular_noise_fraction",
            "angular_noise_floor_radps",
        ):
            _check_non_negative("VisualOdometryConfig", name, getattr(self, name))
        _check_outage(
            "VisualOdometryConfig",
            "failure_probability",
            self.failure_probability,
            "failure_mean_duration_s",
            self.failure_mean_duration_s,
            self.rate_hz,
        )

    def linear_noise_std_mps(self, speed_mps: float | np.ndarray) -> float | np.ndarray:
        """Per-axis std (m/s) of the linear velocity estimate at a true speed."""
        return self.linear_noise_floor_mps + self.linear_noise_fraction * np.abs(speed_mps)

    def angular_noise_std_radps(self, rate_radps: float | np.ndarray) -> float | np.ndarray:
        """Per-axis std (rad/s) of the angular velocity estimate at a true angular speed."""
        return self.angular_noise_floor_radps + self.angular_noise_fraction * np.abs(rate_radps)


# --------------------------------------------------------------------------- helpers


def _rover_generators(
    rng: np.random.Generator | Sequence[np.random.Generator], n_rovers: int, owner: str
) -> list[np.random.Generator]:
    """One generator per rover: children spawned from one, or a sequence taken as given."""
    if isinstance(rng, np.random.Generator):
        return rng.spawn(n_rovers)
    rngs = list(rng) if isinstance(rng, Sequence) else []
    if len(rngs) != n_rovers or not all(isinstance(g, np.random.Generator) for g in rngs):
        raise ValueError(
            f"{owner}: rng must be a numpy.random.Generator or a sequence of {n_rovers} of them, got {rng!r}"
        )
    return rngs


def _check_n_rovers(owner: str, n_rovers: int) -> int:
    if isinstance(n_rovers, bool) or not isinstance(n_rovers, (int, np.integer)) or n_rovers < 1:
        raise ValueError(f"{owner}: n_rovers must be a positive integer, got {n_rovers!r}")
    return int(n_rovers)


def _check_time(owner: str, t_s: float, last_t_s: float) -> float:
    t = float(t_s)
    if not math.isfinite(t):
        raise ValueError(f"{owner}: t_s must be finite, got {t_s!r}")
    if t < last_t_s:
        raise ValueError(f"{owner}: t_s must not decrease, got {t!r} after {last_t_s!r}")
    return t


def _check_times(owner: str, t_s: np.ndarray | Sequence[float], last_t_s: float) -> list[float]:
    """A window's tick times as a list of floats: finite, non-decreasing, not before ``last_t_s``."""
    if isinstance(t_s, list) and t_s and all(type(x) is float for x in t_s):
        times = t_s  # the env's own list: no array round trip
    else:
        t = np.asarray(t_s, dtype=float)
        if t.ndim != 1 or t.size < 1:
            raise ValueError(
                f"{owner}: t_s must be a 1-d array of at least one tick time, got shape {t.shape}"
            )
        times = t.tolist()
    previous = last_t_s
    for x in times:
        if not math.isfinite(x):
            raise ValueError(f"{owner}: t_s must be finite, got {times}")
        if x < previous:
            raise ValueError(f"{owner}: t_s must not decrease, got {x!r} after {previous!r}")
        previous = x
    return times


def _stack(readings: Sequence[tuple]) -> tuple:
    """Readings of consecutive ticks stacked into one reading with a leading time axis."""
    kind = type(readings[0])
    fields = [np.stack([np.asarray(r[i]) for r in readings]) for i in range(len(kind._fields))]
    _readonly(*fields)
    return kind._make(fields)


class _Inputs:
    """A preallocated (N, width) float64 buffer that holds one call's input arrays side by side.

    Copying the inputs into one buffer costs less than checking each separately
    and leaves the sensor with its own copy, whatever the caller does with its
    arrays afterwards.
    """

    def __init__(self, owner: str, n_rovers: int, fields: Sequence[tuple[str, int]]) -> None:
        self.owner = owner
        self.names = tuple(name for name, _ in fields)
        widths = [width for _, width in fields]
        starts = np.cumsum([0, *widths])
        self.slices = tuple(slice(int(a), int(b)) for a, b in zip(starts[:-1], starts[1:], strict=True))
        self.shapes = tuple((n_rovers, width) for width in widths)
        self.buffer = np.zeros((n_rovers, int(starts[-1])))
        self._windows: dict[int, np.ndarray] = {}

    def load(self, *values: np.ndarray) -> np.ndarray:
        """Copy ``values`` in, checking shape and finiteness; a ValueError names the bad field."""
        buffer = self.buffer
        for name, part, shape, value in zip(self.names, self.slices, self.shapes, values, strict=True):
            a = np.asarray(value)
            if a.shape != shape:
                raise ValueError(f"{self.owner}: {name} must have shape {shape}, got {a.shape}")
            buffer[:, part] = a
        # One sum is NaN or infinite whenever an element is (or, harmlessly, when huge values overflow).
        if not math.isfinite(buffer.sum()):
            for name, part in zip(self.names, self.slices, strict=True):
                if not np.isfinite(buffer[:, part]).all():
                    raise ValueError(f"{self.owner}: {name} must be finite, got {buffer[:, part].tolist()}")
        return buffer

    def load_window(self, steps: int, *values: np.ndarray) -> np.ndarray:
        """As :meth:`load` for ``steps`` ticks: (T, N, width) from arrays of shape (T, N, field width).

        The buffer is this object's, reused by the next window of the same length: callers copy
        what they keep.
        """
        buffer = self._windows.get(steps)
        if buffer is None:
            buffer = self._windows[steps] = np.zeros((steps, *self.buffer.shape))
        for name, part, shape, value in zip(self.names, self.slices, self.shapes, values, strict=True):
            a = np.asarray(value)
            if a.shape != (steps, *shape):
                raise ValueError(f"{self.owner}: {name} must have shape {(steps, *shape)}, got {a.shape}")
            buffer[..., part] = a
        if not math.isfinite(buffer.sum()):
            for name, part in zip(self.names, self.slices, strict=True):
                bad = ~np.isfinite(buffer[..., part])
                if bad.any():
                    tick = int(np.argwhere(bad)[0][0])
                    raise ValueError(
                        f"{self.owner}: {name} must be finite, got {buffer[tick, :, part].tolist()} "
                        f"at tick {tick}"
                    )
        return buffer


def _check_unit(owner: str, name: str, squared_norms: np.ndarray) -> None:
    """A ValueError unless every quaternion is unit (beyond float noise)."""
    # A handful of rovers: Python's min/max on a list beat numpy's reductions here.
    values = squared_norms.tolist()
    if min(values) < _MIN_SQUARED_NORM or max(values) > _MAX_SQUARED_NORM:
        norms = np.sqrt(squared_norms).tolist()
        raise ValueError(f"{owner}: {name} must be unit quaternions (x, y, z, w), got norms {norms}")


def _readonly(*arrays: np.ndarray) -> None:
    for a in arrays:
        a.setflags(write=False)


def _pose(position: np.ndarray, matrices: np.ndarray) -> np.ndarray:
    """(N, 3) x, y, yaw from positions (N, >=2) and rotation matrices."""
    pose = np.empty((position.shape[0], 3))
    pose[:, :2] = position[:, :2]
    pose[:, 2] = yaw_from_matrices(matrices)
    return pose


def _draw_normals(rngs: Sequence[np.random.Generator], out: np.ndarray) -> None:
    """Fill row ``i`` of ``out`` from rover ``i``'s own stream."""
    for row, g in zip(out, rngs, strict=True):
        g.standard_normal(out=row)


class _SampleClock:
    """Sample ``k`` of a sensor is due at ``k / rate_hz``."""

    def __init__(self, rate_hz: float) -> None:
        self.rate_hz = float(rate_hz)
        self.next_index = 0

    def reset(self, t_s: float, sampled: bool) -> None:
        """Restart at ``t_s``; ``sampled`` means a sample was taken at ``t_s`` itself."""
        if sampled:
            self.advance(t_s)
        else:
            self.next_index = math.ceil(t_s * self.rate_hz - _CLOCK_TOLERANCE_TICKS)

    def due(self, t_s: float) -> bool:
        return t_s * self.rate_hz >= self.next_index - _CLOCK_TOLERANCE_TICKS

    def advance(self, t_s: float) -> None:
        self.next_index = math.floor(t_s * self.rate_hz + _CLOCK_TOLERANCE_TICKS) + 1

    def all_due(self, times: Sequence[float]) -> bool:
        """Whether every one of these ticks would take a sample (the clock is not moved)."""
        rate, tolerance, next_index = self.rate_hz, _CLOCK_TOLERANCE_TICKS, self.next_index
        for t in times:
            if t * rate < next_index - tolerance:
                return False
            next_index = math.floor(t * rate + tolerance) + 1
        return True


class _Outages:
    """A two-state (Gilbert) outage process per rover, stepped once per sample.

    An up sensor goes down with probability ``p_start``; a down one comes back
    with probability ``p_end = period / mean_duration``. The long-run down
    fraction is ``p_start / (p_start + p_end)``, so ``p_start`` is chosen to make
    it the configured probability. Sensors start up after a reset.
    """

    def __init__(self, probability: float, mean_duration_s: float, rate_hz: float, n_rovers: int) -> None:
        self.enabled = probability > 0.0
        self.p_end = min(1.0, 1.0 / (mean_duration_s * rate_hz))
        self.p_start = self.p_end * probability / (1.0 - probability)
        self.down = np.zeros(n_rovers, dtype=bool)
        self._uniform = np.empty(n_rovers)

    def reset(self) -> None:
        self.down = np.zeros_like(self.down)

    def step(self, rngs: Sequence[np.random.Generator]) -> np.ndarray:
        """Advance one sample; returns the (N,) up mask (a new array)."""
        u = self._uniform
        for i, g in enumerate(rngs):
            u[i] = g.random()
        self.down = np.where(self.down, u >= self.p_end, u < self.p_start)
        return ~self.down


# --------------------------------------------------------------------------- encoders


class Encoders:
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

    def __init__(
        self,
        config: EncoderConfig,
        geometry: AckermannGeometry,
        n_rovers: int,
        rng: np.random.Generator | Sequence[np.random.Generator],
    ) -> None:
        if not isinstance(config, EncoderConfig):
            raise ValueError(f"Encoders: config must be an EncoderConfig, got {config!r}")
        if not isinstance(geometry, AckermannGeometry):
            raise ValueError(f"Encoders: geometry must be an AckermannGeometry, got {geometry!r}")
        self.config = config
        self.geometry = geometry
        self._n = _check_n_rovers("Encoders", n_rovers)
        self._rngs = _rover_generators(rng, self._n, "Encoders")
        self._clock = _SampleClock(config.rate_hz)
        self._inputs = _Inputs("Encoders", self._n, [("wheel_angle_rad", 4), ("steer_angle_rad", 2)])
        self._inv_tick = config.ticks_per_rev / (2.0 * math.pi)
        self._noisy = config.wheel_angle_noise_std_rad > 0 or config.steer_noise_std_rad > 0
        self._noise_scale = np.array(
            [config.wheel_angle_noise_std_rad] * 4 + [config.steer_noise_std_rad] * 2
        )
        self._noise = np.zeros((self._n, 6))
        self._all_fresh: dict[int, np.ndarray] = {}  # read-only "every tick fresh" flags per window length
        self.reset()

    @property
    def n_rovers(self) -> int:
        return self._n

    @property
    def rate_hz(self) -> float:
        return self.config.rate_hz

    def reset(
        self,
        t_s: float = 0.0,
        wheel_angle_rad: np.ndarray | None = None,
        steer_angle_rad: np.ndarray | None = None,
        rng: np.random.Generator | Sequence[np.random.Generator] | None = None,
    ) -> None:
        """Zero the counts at ``t_s``.

        With ``wheel_angle_rad`` (N, 4) the counts start from those angles and
        the first sample differences against them (a sample at ``t_s``); without
        it the first sample only sets the reference and reports zero speeds.
        ``steer_angle_rad`` (N, 2) is the steering reported until the first
        sample (default zero). ``rng`` replaces the noise streams.
        """
        t = _check_time("Encoders", t_s, -math.inf)
        if rng is not None:
            self._rngs = _rover_generators(rng, self._n, "Encoders")
        n = self._n
        x = self._inputs.load(
            np.zeros((n, 4)) if wheel_angle_rad is None else wheel_angle_rad,
            np.zeros((n, 2)) if steer_angle_rad is None else steer_angle_rad,
        )
        self._angle0: np.ndarray | None = None if wheel_angle_rad is None else x[:, :4].copy()
        self._clock.reset(t, sampled=wheel_angle_rad is not None)
        self._last_t = t
        ticks = np.zeros((n, 4), dtype=np.int64)
        speed = np.zeros((n, 4))
        steer = x[:, 4:].copy()
        v = np.zeros((n, 3))
        w = np.zeros((n, 3))
        _readonly(ticks, speed, steer, v, w)
        self._last = EncoderReading(ticks, speed, steer, v, w, False)

    def measure(self, t_s: float, wheel_angle_rad: np.ndarray, steer_angle_rad: np.ndarray) -> EncoderReading:
        """Sample all rovers' encoders if a sample is due, else return the previous reading.

        Args:
            t_s: simulation time (s), non-decreasing.
            wheel_angle_rad: (N, 4) cumulative true wheel angles, FL FR RL RR.
            steer_angle_rad: (N, 2) true steering angles, FL FR, positive left.
        """
        t = _check_time("Encoders", t_s, self._last_t)
        x = self._inputs.load(wheel_angle_rad, steer_angle_rad)
        if not self._clock.due(t):
            if self._last.fresh:
                self._last = self._last._replace(fresh=False)
            return self._last
        self._clock.advance(t)
        if self._noisy:
            noise = self._noise
            _draw_normals(self._rngs, noise)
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
        _readonly(ticks, speed, steer, v, w)
        self._last_t = t
        self._last = EncoderReading(ticks, speed, steer, v, w, True)
        return self._last

    def measure_window(
        self, t_s: np.ndarray, wheel_angle_rad: np.ndarray, steer_angle_rad: np.ndarray
    ) -> EncoderReading:
        """:meth:`measure` at ``T`` consecutive ticks in one call (see "Windows" in the module docstring).

        Args:
            t_s: (T,) tick times (s), non-decreasing (an array or a list of floats).
            wheel_angle_rad: (T, N, 4) cumulative true wheel angles at each tick.
            steer_angle_rad: (T, N, 2) true steering angles at each tick.

        Returns:
            An :class:`EncoderReading` whose arrays have the leading time axis
            ``T``; its ``fresh`` is then a (T,) bool array.
        """
        times = _check_times("Encoders", t_s, self._last_t)
        steps = len(times)
        x = self._inputs.load_window(steps, wheel_angle_rad, steer_angle_rad)
        if self._angle0 is None or not self._clock.all_due(times):
            readings = [self.measure(times[k], x[k, :, :4], x[k, :, 4:]) for k in range(steps)]
            return _stack(readings)
        self._clock.advance(times[-1])
        if self._noisy:
            # Rover i's stream gives its T samples in tick order, as T calls of measure() would.
            noise = np.empty((self._n, steps, 6))
            _draw_normals(self._rngs, noise)
            noise *= self._noise_scale
            x += noise.transpose(1, 0, 2)
        steer = x[..., 4:].copy()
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
        ticks = ticks[1:]
        v, w = forward_kinematics(speed, steer, self.geometry)
        _readonly(ticks, speed, steer, v, w)
        fresh = self._all_fresh.get(steps)
        if fresh is None:
            fresh = self._all_fresh[steps] = np.ones(steps, dtype=bool)
            _readonly(fresh)
        self._last_t = times[-1]
        self._last = EncoderReading(ticks[-1], speed[-1], steer[-1], v[-1], w[-1], True)
        return EncoderReading(ticks, speed, steer, v, w, fresh)


# --------------------------------------------------------------------------- ground truth


class GroundTruth:
    """The true twist in the body frame and the true pose of ``n_rovers`` rovers.

    Stateless and rate-free: it converts the simulator's world-frame state
    whenever it is called.
    """

    def __init__(self, n_rovers: int) -> None:
        self._n = _check_n_rovers("GroundTruth", n_rovers)
        self._inputs = _Inputs(
            "GroundTruth",
            self._n,
            [("position", 3), ("quaternion", 4), ("linear_velocity", 3), ("angular_velocity", 3)],
        )

    @property
    def n_rovers(self) -> int:
        return self._n

    def reset(self) -> None:
        """Nothing to forget; present so that every sensor can be reset alike."""

    def measure(
        self,
        position: np.ndarray,
        quaternion: np.ndarray,
        linear_velocity: np.ndarray,
        angular_velocity: np.ndarray,
    ) -> TruthReading:
        """Convert world-frame state to body-frame twists.

        Args:
            position: (N, 3) world position of the body origin (m).
            quaternion: (N, 4) world orientation (x, y, z, w).
            linear_velocity: (N, 3) world velocity of the body origin (m/s).
            angular_velocity: (N, 3) world angular velocity (rad/s).
        """
        x = self._inputs.load(position, quaternion, linear_velocity, angular_velocity)
        matrices, squared_norms = rotation_matrices_and_norms(x[:, 3:7])
        _check_unit("GroundTruth", "quaternion", squared_norms)
        # Row vectors times R give R^T v: world to body, linear and angular in one product.
        body = x[:, 7:].reshape(self._n, 2, 3) @ matrices
        pose = _pose(x, matrices)
        p = x[:, :3].copy()
        _readonly(body, pose, p)
        return TruthReading(body[:, 0], body[:, 1], pose, p)


# --------------------------------------------------------------------------- tracker


class Tracker:
    """An HTC Vive-like pose tracker on ``n_rovers`` rovers.

    At each sample it reads the true pose with Gaussian position noise and a
    small random rotation of the orientation (per body axis), and estimates the
    world velocities by differencing consecutive measured poses (linear: the
    positions; angular: the rotation vector of ``q_k q_{k-1}^-1``) over the
    time between them, then a first-order low-pass ``y += a (x - y)`` with
    ``a = dt / (tau + dt)``. The filtered world velocities are rotated into the
    body frame with the *measured* orientation. During a dropout the sample is
    missing: the reading holds the last estimate and is marked invalid; the
    next good sample differences against the last good one.

    After a reset with a pose the rover is taken to be at rest there; without
    one the first sample only initialises the tracker and is invalid.
    """

    def __init__(
        self,
        config: TrackerConfig,
        n_rovers: int,
        rng: np.random.Generator | Sequence[np.random.Generator],
    ) -> None:
        if not isinstance(config, TrackerConfig):
            raise ValueError(f"Tracker: config must be a TrackerConfig, got {config!r}")
        self.config = config
        self._n = _check_n_rovers("Tracker", n_rovers)
        self._rngs = _rover_generators(rng, self._n, "Tracker")
        self._clock = _SampleClock(config.rate_hz)
        self._inputs = _Inputs("Tracker", self._n, [("position", 3), ("quaternion", 4)])
        self._outages = _Outages(
            config.dropout_probability, config.dropout_mean_duration_s, config.rate_hz, self._n
        )
        # The half angle of the rotation noise goes straight into a quaternion's vector part.
        self._noise_scale = np.array(
            [config.position_noise_std_m] * 3 + [0.5 * config.orientation_noise_std_rad] * 3
        )
        self._noise = np.zeros((self._n, 6))
        self._rotation_noise = np.zeros((self._n, 4))
        self._rotation_noise[:, 3] = 1.0
        self._tau = config.velocity_filter_time_constant_s
        self._not_fresh = np.zeros(self._n, dtype=bool)
        self._all_valid = np.ones(self._n, dtype=bool)
        _readonly(self._not_fresh, self._all_valid)
        self._windows: dict[int, dict[str, np.ndarray]] = {}
        self.reset()

    @property
    def n_rovers(self) -> int:
        return self._n

    @property
    def rate_hz(self) -> float:
        return self.config.rate_hz

    def reset(
        self,
        t_s: float = 0.0,
        position: np.ndarray | None = None,
        quaternion: np.ndarray | None = None,
        rng: np.random.Generator | Sequence[np.random.Generator] | None = None,
    ) -> None:
        """Forget the history at ``t_s``; with a pose (both arrays) take a sample of a rover at rest there.

        ``rng`` replaces the noise streams (one generator spawned per rover, or a sequence of them).
        """
        t = _check_time("Tracker", t_s, -math.inf)
        if (position is None) != (quaternion is None):
            raise ValueError("Tracker.reset: give both position and quaternion, or neither")
        if rng is not None:
            self._rngs = _rover_generators(rng, self._n, "Tracker")
        n = self._n
        self._outages.reset()
        self._last_t = t
        self._sample_t: float | np.ndarray = t
        self._velocity_world = np.zeros((n, 2, 3))  # filtered linear and angular velocity
        self._initialised = position is not None
        self._clock.reset(t, sampled=self._initialised)
        if self._initialised:
            self._position, self._quaternion, matrices = self._sample_pose(position, quaternion)
            pose = _pose(self._position, matrices)
        else:
            self._position = np.zeros((n, 3))
            self._quaternion = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
            pose = np.zeros((n, 3))
        v = np.zeros((n, 3))
        w = np.zeros((n, 3))
        valid = np.full(n, self._initialised)
        _readonly(v, w, pose, valid)
        self._last = VelocityMeasurement(v, w, pose, valid, self._not_fresh)

    def _sample_pose(self, position: np.ndarray, quaternion: np.ndarray) -> tuple[np.ndarray, ...]:
        """Measured positions, unit quaternions and rotation matrices, with this sample's noise."""
        x = self._inputs.load(position, quaternion)
        q = x[:, 3:]
        _check_unit("Tracker", "quaternion", (q * q).sum(axis=1))
        noise = self._noise
        _draw_normals(self._rngs, noise)
        noise *= self._noise_scale
        p = x[:, :3] + noise[:, :3]
        # Rotation noise about the body axes: q * dq with dq = (theta / 2, 1), a rotation by theta to
        # third order. The product is left unnormalised: rotation matrices normalise as they are
        # built and rotation vectors do not depend on the norm.
        dq = self._rotation_noise
        dq[:, :3] = noise[:, 3:]
        q = quat_multiply(q, dq)
        return p, q, rotation_matrices(q)

    def measure(self, t_s: float, position: np.ndarray, quaternion: np.ndarray) -> VelocityMeasurement:
        """Sample all rovers if a sample is due, else return the previous reading (not fresh).

        Args:
            t_s: simulation time (s), non-decreasing.
            position: (N, 3) true world position of the body origin (m).
            quaternion: (N, 4) true world orientation (x, y, z, w).
        """
        t = _check_time("Tracker", t_s, self._last_t)
        if not self._clock.due(t):
            self._inputs.load(position, quaternion)
            if self._last.fresh is not self._not_fresh:
                self._last = self._last._replace(fresh=self._not_fresh)
            return self._last
        self._clock.advance(t)
        self._last_t = t
        up = self._outages.step(self._rngs) if self._outages.enabled else None
        p, q, matrices = self._sample_pose(position, quaternion)
        pose = _pose(p, matrices)
        if not self._initialised:
            self._initialised = True
            self._position, self._quaternion = p, q
            self._sample_t = t
            _readonly(pose)
            self._last = self._last._replace(pose_xyyaw=pose, fresh=self._not_fresh)
            return self._last

        # The last good sample's time: one float while all rovers share it, else one per rover.
        sample_t = self._sample_t
        if isinstance(sample_t, float):
            inv_dt = 1.0 / (t - sample_t)
            gain = 1.0 / (1.0 + self._tau * inv_dt)
        else:
            inv_dt = (1.0 / (t - sample_t))[:, None]
            gain = (1.0 / (1.0 + self._tau * inv_dt))[:, :, None]
        raw = np.empty((self._n, 2, 3))
        raw[:, 0] = (p - self._position) * inv_dt
        raw[:, 1] = rotation_vectors(quat_multiply(q, self._quaternion * CONJUGATE)) * inv_dt
        if self._tau > 0.0:
            raw -= self._velocity_world
            raw *= gain
            raw += self._velocity_world
        velocity = raw
        body = velocity @ matrices
        if up is None or up.all():
            valid = self._all_valid
            self._position, self._quaternion, self._velocity_world = p, q, velocity
            self._sample_t = t
        else:
            # Rovers in a dropout keep their previous state and report their last estimate.
            last = self._last
            valid = up
            rows = up[:, None]
            self._position = np.where(rows, p, self._position)
            self._quaternion = np.where(rows, q, self._quaternion)
            self._velocity_world = np.where(rows[:, :, None], velocity, self._velocity_world)
            self._sample_t = np.where(up, t, sample_t)
            body = np.where(rows[:, :, None], body, np.stack([last.v_body_mps, last.w_body_radps], axis=1))
            pose = np.where(rows, pose, last.pose_xyyaw)
        _readonly(body, pose)
        valid.setflags(write=False)
        self._last = VelocityMeasurement(body[:, 0], body[:, 1], pose, valid, valid)
        return self._last

    def measure_window(
        self, t_s: np.ndarray, position: np.ndarray, quaternion: np.ndarray
    ) -> VelocityMeasurement:
        """:meth:`measure` at ``T`` consecutive ticks in one call (see "Windows" in the module docstring).

        Args:
            t_s: (T,) tick times (s), non-decreasing (an array or a list of floats).
            position: (T, N, 3) true world positions of the body origin (m).
            quaternion: (T, N, 4) true world orientations (x, y, z, w).

        Returns:
            A :class:`VelocityMeasurement` whose arrays have the leading time axis ``T``.
        """
        times = _check_times("Tracker", t_s, self._last_t)
        steps, n = len(times), self._n
        x = self._inputs.load_window(steps, position, quaternion)
        if (
            not self._initialised
            or self._outages.enabled
            or not isinstance(self._sample_t, float)
            or not self._clock.all_due(times)
        ):
            readings = [self.measure(times[k], x[k, :, :3], x[k, :, 3:]) for k in range(steps)]
            return _stack(readings)
        m = steps * n
        flat = x.reshape(m, 7)
        _check_unit("Tracker", "quaternion", np.einsum("ij,ij->i", flat[:, 3:], flat[:, 3:]))
        self._clock.advance(times[-1])
        w = self._window(steps)
        # The same draws, in the same order per rover, as T calls of _sample_pose.
        noise = w["noise"]
        _draw_normals(self._rngs, noise)
        noise *= self._noise_scale
        noise = noise.transpose(1, 0, 2)
        # Row 0 of these buffers holds the last sample, rows 1..T this window's: each sample
        # differences against the row before it.
        p_rows, q_rows = w["p"], w["q"]
        p_rows[0] = self._position
        q_rows[0] = self._quaternion
        np.add(x[..., :3], noise[..., :3], out=p_rows[1:])
        dq = w["dq"]
        dq[..., :3] = noise[..., 3:]
        q = q_rows[1:].reshape(m, 4)
        quat_multiply(flat[:, 3:], dq.reshape(m, 4), out=q)
        matrices = rotation_matrices(q)
        pose = np.empty((steps, n, 3))
        pose[..., :2] = p_rows[1:, :, :2]
        pose[..., 2] = yaw_from_matrices(matrices).reshape(steps, n)
        inverse = q_rows[:-1] * CONJUGATE
        raw = np.empty((steps, n, 2, 3))
        np.subtract(p_rows[1:], p_rows[:-1], out=raw[:, :, 0])
        raw[:, :, 1] = rotation_vectors(quat_multiply(q, inverse.reshape(m, 4))).reshape(steps, n, 3)
        inv_dt = [1.0 / (b - a) for a, b in zip([self._sample_t, *times[:-1]], times, strict=True)]
        raw *= np.array(inv_dt)[:, None, None, None]
        if self._tau > 0.0:
            # The low-pass is the only recursion: the same three operations per tick as measure().
            # (A closed form y = L x + d y_0 would need L rebuilt for every window: float tick
            # times make the periods differ in their last bits.)
            tau = self._tau
            previous = self._velocity_world
            for k in range(steps):
                row = raw[k]
                row -= previous
                row *= 1.0 / (1.0 + tau * inv_dt[k])
                row += previous
                previous = row
        body = (raw.reshape(m, 2, 3) @ matrices).reshape(steps, n, 2, 3)
        self._position, self._quaternion = p_rows[-1].copy(), q_rows[-1].copy()
        self._velocity_world = raw[-1].copy()
        self._sample_t = self._last_t = times[-1]
        _readonly(body, pose)
        v, w_body = body[:, :, 0], body[:, :, 1]
        valid = w["valid"]
        self._last = VelocityMeasurement(v[-1], w_body[-1], pose[-1], self._all_valid, self._all_valid)
        return VelocityMeasurement(v, w_body, pose, valid, valid)

    def _window(self, steps: int) -> dict[str, np.ndarray]:
        """Scratch buffers for windows of ``steps`` ticks (never returned), and the all-valid flags."""
        buffers = self._windows.get(steps)
        if buffers is None:
            n = self._n
            dq = np.zeros((steps, n, 4))
            dq[..., 3] = 1.0  # rotation noise q * (theta / 2, 1), as in _sample_pose
            valid = np.ones((steps, n), dtype=bool)
            _readonly(valid)
            buffers = self._windows[steps] = {
                "noise": np.empty((n, steps, 6)),
                "p": np.empty((steps + 1, n, 3)),
                "q": np.empty((steps + 1, n, 4)),
                "dq": dq,
                "valid": valid,
            }
        return buffers


# --------------------------------------------------------------------------- visual odometry


class VisualOdometry:
    """Frame-to-frame visual odometry on ``n_rovers`` rovers, with a drifting dead-reckoned pose.

    At each frame it takes the true relative motion since the last good frame,
    expressed in the body frame of that frame (what VO measures: the
    translation ``R_{k-1}^T (p_k - p_{k-1})`` and the rotation vector of
    ``q_{k-1}^-1 q_k``), divides it by the time between the frames and adds
    Gaussian noise with a per-axis std of ``floor + fraction * |true velocity|``.
    The velocities are therefore the mean over the last frame interval, in the
    body axes at its start (they lag by half an interval). The pose estimate
    integrates the noisy motion in 3-D (reported as x, y, yaw) and so drifts.
    Between frames the reading is held (not fresh). A failed frame yields an
    invalid reading that holds the last estimate; the next good frame is
    matched against the last good one.

    After a reset with a pose the estimate starts there (a rover knows where it
    starts its mission); without one the first frame initialises it at the true
    pose and is invalid.
    """

    def __init__(
        self,
        config: VisualOdometryConfig,
        n_rovers: int,
        rng: np.random.Generator | Sequence[np.random.Generator],
    ) -> None:
        if not isinstance(config, VisualOdometryConfig):
            raise ValueError(f"VisualOdometry: config must be a VisualOdometryConfig, got {config!r}")
        self.config = config
        self._n = _check_n_rovers("VisualOdometry", n_rovers)
        self._rngs = _rover_generators(rng, self._n, "VisualOdometry")
        self._clock = _SampleClock(config.rate_hz)
        self._inputs = _Inputs("VisualOdometry", self._n, [("position", 3), ("quaternion", 4)])
        self._outages = _Outages(
            config.failure_probability, config.failure_mean_duration_s, config.rate_hz, self._n
        )
        self._noise = np.zeros((self._n, 6))
        self._not_fresh = np.zeros(self._n, dtype=bool)
        self._all_valid = np.ones(self._n, dtype=bool)
        _readonly(self._not_fresh, self._all_valid)
        self.reset()

    @property
    def n_rovers(self) -> int:
        return self._n

    @property
    def rate_hz(self) -> float:
        return self.config.rate_hz

    def _squared_norms(self, q: np.ndarray) -> np.ndarray:
        squared_norms = (q * q).sum(axis=1)
        _check_unit("VisualOdometry", "quaternion", squared_norms)
        return squared_norms

    def reset(
        self,
        t_s: float = 0.0,
        position: np.ndarray | None = None,
        quaternion: np.ndarray | None = None,
        rng: np.random.Generator | Sequence[np.random.Generator] | None = None,
    ) -> None:
        """Forget the history at ``t_s``; with a pose (both arrays) start the estimate there, at rest.

        ``rng`` replaces the noise streams (one generator spawned per rover, or a sequence of them).
        """
        t = _check_time("VisualOdometry", t_s, -math.inf)
        if (position is None) != (quaternion is None):
            raise ValueError("VisualOdometry.reset: give both position and quaternion, or neither")
        if rng is not None:
            self._rngs = _rover_generators(rng, self._n, "VisualOdometry")
        n = self._n
        self._outages.reset()
        self._last_t = t
        self._frame_t = np.full(n, t)
        self._initialised = position is not None
        self._clock.reset(t, sampled=self._initialised)
        if self._initialised:
            x = self._inputs.load(position, quaternion)
            q = x[:, 3:]
            q = q / np.sqrt(self._squared_norms(q))[:, None]
            self._true_position = x[:, :3].copy()
        else:
            q = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
            self._true_position = np.zeros((n, 3))
        self._true_quaternion = q
        self._est_position = self._true_position.copy()
        self._est_quaternion = q.copy()
        pose = _pose(self._est_position, rotation_matrices(q))
        v = np.zeros((n, 3))
        w = np.zeros((n, 3))
        valid = np.full(n, self._initialised)
        _readonly(v, w, pose, valid)
        self._last = VelocityMeasurement(v, w, pose, valid, self._not_fresh)

    def measure(self, t_s: float, position: np.ndarray, quaternion: np.ndarray) -> VelocityMeasurement:
        """Process a frame for all rovers if one is due, else return the previous reading (not fresh).

        Args:
            t_s: simulation time (s), non-decreasing.
            position: (N, 3) true world position of the body origin (m).
            quaternion: (N, 4) true world orientation (x, y, z, w).
        """
        t = _check_time("VisualOdometry", t_s, self._last_t)
        x = self._inputs.load(position, quaternion)
        if not self._clock.due(t):
            if self._last.fresh is not self._not_fresh:
                self._last = self._last._replace(fresh=self._not_fresh)
            return self._last
        if not self._initialised:
            self.reset(t, x[:, :3], x[:, 3:])
            self._last = self._last._replace(valid=self._not_fresh)
            return self._last
        self._clock.advance(t)
        self._last_t = t
        n = self._n
        q = x[:, 3:]
        # Left unnormalised: rotation matrices and vectors do not depend on the norm.
        self._squared_norms(q)
        q = q.copy()
        p = x[:, :3].copy()
        up = self._outages.step(self._rngs) if self._outages.enabled else None
        noise = self._noise
        _draw_normals(self._rngs, noise)
        dt = (t - self._frame_t)[:, None]
        # The true motion since the last good frame, in that frame's body axes, as mean velocities.
        v = ((p - self._true_position)[:, None, :] @ rotation_matrices(self._true_quaternion))[:, 0] / dt
        w = rotation_vectors(quat_multiply(self._true_quaternion * CONJUGATE, q)) / dt
        cfg = self.config
        v_std = cfg.linear_noise_floor_mps + cfg.linear_noise_fraction * np.sqrt(np.einsum("ij,ij->i", v, v))
        w_std = cfg.angular_noise_floor_radps + cfg.angular_noise_fraction * np.sqrt(
            np.einsum("ij,ij->i", w, w)
        )
        v += noise[:, :3] * v_std[:, None]
        w += noise[:, 3:] * w_std[:, None]
        # Dead reckoning with the noisy motion: p += R_est (v dt), q_est = q_est * exp(w dt).
        est_position = (
            self._est_position + (rotation_matrices(self._est_quaternion) @ (v * dt)[:, :, None])[:, :, 0]
        )
        est_quaternion = quat_multiply(self._est_quaternion, exp_rotations(w * dt))
        est_quaternion /= np.sqrt(np.einsum("ij,ij->i", est_quaternion, est_quaternion))[:, None]
        if up is None or up.all():
            valid = self._all_valid
            self._frame_t = np.full(n, t)
        else:
            last = self._last
            valid = up
            rows = up[:, None]
            v = np.where(rows, v, last.v_body_mps)
            w = np.where(rows, w, last.w_body_radps)
            est_position = np.where(rows, est_position, self._est_position)
            est_quaternion = np.where(rows, est_quaternion, self._est_quaternion)
            p = np.where(rows, p, self._true_position)
            q = np.where(rows, q, self._true_quaternion)
            self._frame_t = np.where(up, t, self._frame_t)
        self._true_position, self._true_quaternion = p, q
        self._est_position, self._est_quaternion = est_position, est_quaternion
        pose = _pose(est_position, rotation_matrices(est_quaternion))
        _readonly(v, w, pose)
        valid.setflags(write=False)
        self._last = VelocityMeasurement(v, w, pose, valid, valid)
        return self._last

    def measure_window(
        self, t_s: np.ndarray, position: np.ndarray, quaternion: np.ndarray
    ) -> VelocityMeasurement:
        """:meth:`measure` at ``T`` consecutive ticks, with a leading time axis on inputs and outputs.

        Frames are rarer than ticks (VO runs slower than the other sensors), so
        the window is processed tick by tick.
        """
        times = _check_times("VisualOdometry", t_s, self._last_t)
        steps = len(times)
        x = self._inputs.load_window(steps, position, quaternion)
        return _stack([self.measure(times[k], x[k, :, :3], x[k, :, 3:]) for k in range(steps)])


# --------------------------------------------------------------------------- mixing per rover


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
        self._n = _check_n_rovers("PerRoverVelocitySensor", n_rovers)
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
        self._inputs = _Inputs("PerRoverVelocitySensor", self._n, [("position", 3), ("quaternion", 4)])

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
        rng: np.random.Generator | Sequence[np.random.Generator] | None = None,
    ) -> None:
        """Reset every member on its rows; a new ``rng`` is split per rover, then handed out by rover."""
        rngs = None if rng is None else _rover_generators(rng, self._n, "PerRoverVelocitySensor")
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
        _readonly(v, w, pose, valid, fresh)
        return VelocityMeasurement(v, w, pose, valid, fresh)

    def measure_window(
        self, t_s: np.ndarray, position: np.ndarray, quaternion: np.ndarray
    ) -> VelocityMeasurement:
        """:meth:`measure` at ``T`` consecutive ticks: every member runs its own window on its rows."""
        # Each member checks the times against its own clock.
        t = np.array(_check_times("PerRoverVelocitySensor", t_s, -math.inf))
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
        _readonly(v, w, pose, valid, fresh)
        return VelocityMeasurement(v, w, pose, valid, fresh)


def make_velocity_reference(
    configs: Sequence[TrackerConfig | VisualOdometryConfig],
    rng: np.random.Generator | Sequence[np.random.Generator],
) -> MeasuredVelocitySensor:
    """The velocity reference of ``len(configs)`` rovers, rover ``i`` configured by ``configs[i]``.

    Rovers that share a configuration share one batched sensor. Rover ``i``
    always gets the ``i``-th per-rover generator, so its readings are the same
    whichever sensors the other rovers carry.
    """
    configs = list(configs)
    n = _check_n_rovers("make_velocity_reference", len(configs))
    rngs = _rover_generators(rng, n, "make_velocity_reference")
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
