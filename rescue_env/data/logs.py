"""Recorded sensor logs: the schema, ``.npz`` and CSV files, and a recorder.

A :class:`RoverLog` is one rover's log at the sensor rate. Every array has the
sample axis first (``T`` samples); velocities are of the chassis centre in the
body frame (ROS REP-103: x forward, y left, z up), see :mod:`rescue_env.sim.sensors`.

==================  ========  =======  ======================================================
key                 shape     unit     meaning
==================  ========  =======  ======================================================
``t``               (T,)      s        simulation time of the sample, strictly increasing
``v_assumed``       (T, 3)    m/s      linear velocity the wheel odometry assumes (J(q) q_dot)
``w_assumed``       (T, 3)    rad/s    angular velocity the wheel odometry assumes
``v_measured``      (T, 3)    m/s      linear velocity of the velocity reference (tracker/VO)
``w_measured``      (T, 3)    rad/s    angular velocity of the velocity reference
``v_true``          (T, 3)    m/s      true linear velocity (simulator)
``w_true``          (T, 3)    rad/s    true angular velocity (simulator)
``wheel_speed``     (T, 4)    rad/s    encoder wheel speeds, FL FR RL RR, positive forward
``steer_angle``     (T, 2)    rad      measured steering angles, FL FR, positive left
``throttle``        (T,)      1        throttle command applied, in [-1, 1]
``steer``           (T,)      1        steering command applied, in [-1, 1]
``measured_valid``  (T,)      bool     the reference's estimate is current (no dropout)
``entrapped_truth`` (T,)      bool     the paper's formal criterion on ground truth
``stuck_truth``     (T,)      bool     physically stuck (optional; :mod:`rescue_env.sim.stuck_truth`)
``position``        (T, 3)    m        true world position of the chassis centre
``yaw``             (T,)      rad      true heading in the world frame
==================  ========  =======  ======================================================

Floats are float64 and flags bool. Logs are detector-free: they hold sensors,
commands and the ground-truth labels only, so any detector can be replayed on
them; the criterion's tolerances that produced ``entrapped_truth`` and the
thresholds that produced ``stuck_truth`` are in the metadata
(:class:`LogMetadata`: scenario, seed, rover, rates, velocity reference,
criterion tolerances, stuck thresholds, free-form extras), stored in the
``.npz`` as a JSON string under ``metadata`` next to the arrays. Loading and
saving are bit-exact.

Two ground-truth labels. ``entrapped_truth`` is the formal criterion (wheels
turning, body still): it is undefined once a rover stops its wheels.
``stuck_truth`` is the physical label (a trap holds the body and it makes no
progress, wheels turning or not), recorded from the simulator's contacts; a
log from elsewhere (a CSV, a bag, a version-1 file) may have none, and then
``"stuck_truth" in log`` is False and ``log.stuck_truth`` is None.

Versions. ``SCHEMA_VERSION`` 2 added ``stuck_truth`` and the metadata's
``stuck_criterion``; version-1 files still load (without them). Any other
version is refused with an error naming it.

A log reads like a mapping of its arrays (``log["v_assumed"]``), which is what
:meth:`detector.evaluate.Episode.from_trace` takes.
"""

from __future__ import annotations

import json
import math
import types
import zipfile
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from rescue_env.data.atomic import atomic_path
from rescue_env.sim.sensors import EncoderReading, TruthReading, VelocityMeasurement

__all__ = [
    "LOG_FIELDS",
    "SCHEMA_VERSION",
    "LogField",
    "LogMetadata",
    "LogRecorder",
    "RoverLog",
    "load_log",
]

SCHEMA_VERSION = 2
#: Every schema version this code reads.
READABLE_VERSIONS = (1, 2)
_METADATA_KEY = "metadata"
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)  # the earliest date a zip member can carry


class LogField(NamedTuple):
    """One array of the schema: its per-sample shape, dtype, unit and CSV column suffixes."""

    name: str
    shape: tuple[int, ...]
    dtype: type
    unit: str
    columns: tuple[str, ...] = ()  # per-component CSV suffixes; empty for a scalar per sample


_XYZ = ("x", "y", "z")
LOG_FIELDS: tuple[LogField, ...] = (
    LogField("t", (), np.float64, "s"),
    LogField("v_assumed", (3,), np.float64, "m/s", _XYZ),
    LogField("w_assumed", (3,), np.float64, "rad/s", _XYZ),
    LogField("v_measured", (3,), np.float64, "m/s", _XYZ),
    LogField("w_measured", (3,), np.float64, "rad/s", _XYZ),
    LogField("v_true", (3,), np.float64, "m/s", _XYZ),
    LogField("w_true", (3,), np.float64, "rad/s", _XYZ),
    LogField("wheel_speed", (4,), np.float64, "rad/s", ("fl", "fr", "rl", "rr")),
    LogField("steer_angle", (2,), np.float64, "rad", ("fl", "fr")),
    LogField("throttle", (), np.float64, "1"),
    LogField("steer", (), np.float64, "1"),
    LogField("measured_valid", (), np.bool_, "bool"),
    LogField("entrapped_truth", (), np.bool_, "bool"),
    LogField("stuck_truth", (), np.bool_, "bool"),
    LogField("position", (3,), np.float64, "m", _XYZ),
    LogField("yaw", (), np.float64, "rad"),
)
"""The schema, in file and CSV column order."""

#: Fields a log may lack (None on the log, no key in its file, no column in its CSV).
OPTIONAL_FIELDS = frozenset({"stuck_truth"})

_FIELDS = {f.name: f for f in LOG_FIELDS}
_PER_ROVER = tuple(f for f in LOG_FIELDS if f.name != "t")


def _json_ready(owner: str, value: Any) -> Any:
    """``value`` made of JSON types (dicts with str keys, lists, str, int, float, bool, None)."""
    try:
        text = json.dumps(value, allow_nan=False, sort_keys=True)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{owner} must be JSON-serialisable with finite numbers: {error}") from None
    return json.loads(text)


def _positive(owner: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{owner} must be a positive number, got {value!r}")
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{owner} must be positive and finite, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class LogMetadata:
    """What produced a log. ``criterion`` holds the formal criterion's tolerances by name.

    ``criterion`` takes e.g. ``dataclasses.asdict(detector.criteria.CriterionThresholds())``:
    ``{"eps0_mps": ..., "eps_ag_mps": ..., "eps_mg_mps": ..., "angular_scale_m": ...}``.
    ``stuck_criterion`` holds the thresholds of the physical label, when the log has one
    (:meth:`rescue_env.sim.stuck_truth.StuckTruthConfig.to_dict`); empty otherwise.
    ``extra`` is free-form JSON (terrain, hazard placement, sensor configurations...).
    """

    scenario: str
    seed: int
    physics_rate_hz: float
    sensor_rate_hz: float
    control_rate_hz: float
    criterion: Mapping[str, float]
    rover: str = "rover_0"
    velocity_reference: str = "tracker"
    extra: Mapping[str, Any] = field(default_factory=dict)
    stuck_criterion: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("scenario", "rover", "velocity_reference"):
            value = getattr(self, name)
            if not isinstance(value, str) or not value:
                raise ValueError(f"LogMetadata.{name} must be a non-empty string, got {value!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)):
            raise ValueError(f"LogMetadata.seed must be an integer, got {self.seed!r}")
        object.__setattr__(self, "seed", int(self.seed))
        for name in ("physics_rate_hz", "sensor_rate_hz", "control_rate_hz"):
            object.__setattr__(self, name, _positive(f"LogMetadata.{name}", getattr(self, name)))
        if not isinstance(self.criterion, Mapping) or not self.criterion:
            raise ValueError(f"LogMetadata.criterion must be a non-empty mapping, got {self.criterion!r}")
        criterion = {}
        for key, value in self.criterion.items():
            if not isinstance(key, str):
                raise ValueError(f"LogMetadata.criterion keys must be strings, got {key!r}")
            criterion[key] = _positive(f"LogMetadata.criterion[{key!r}]", value)
        if not isinstance(self.stuck_criterion, Mapping):
            raise ValueError(f"LogMetadata.stuck_criterion must be a mapping, got {self.stuck_criterion!r}")
        stuck = {}
        for key, value in self.stuck_criterion.items():
            if not isinstance(key, str):
                raise ValueError(f"LogMetadata.stuck_criterion keys must be strings, got {key!r}")
            stuck[key] = _positive(f"LogMetadata.stuck_criterion[{key!r}]", value)
        if not isinstance(self.extra, Mapping):
            raise ValueError(f"LogMetadata.extra must be a mapping, got {self.extra!r}")
        extra = _json_ready("LogMetadata.extra", dict(self.extra))
        # Read-only views keep the frozen dataclass frozen all the way down (at the top level).
        object.__setattr__(self, "criterion", types.MappingProxyType(criterion))
        object.__setattr__(self, "stuck_criterion", types.MappingProxyType(stuck))
        object.__setattr__(self, "extra", types.MappingProxyType(extra))

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready dict, with the schema version."""
        return {
            "schema_version": SCHEMA_VERSION,
            "scenario": self.scenario,
            "seed": self.seed,
            "rover": self.rover,
            "physics_rate_hz": self.physics_rate_hz,
            "sensor_rate_hz": self.sensor_rate_hz,
            "control_rate_hz": self.control_rate_hz,
            "velocity_reference": self.velocity_reference,
            "criterion": dict(self.criterion),
            "stuck_criterion": dict(self.stuck_criterion),
            "extra": dict(self.extra),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> LogMetadata:
        """The metadata of a file of any readable version (version 1 had no ``stuck_criterion``)."""
        data = dict(data)
        version = schema_version(data)
        data.pop("schema_version")
        if version == 1 and "stuck_criterion" in data:
            raise ValueError("log metadata of schema_version 1 cannot have a stuck_criterion (added in 2)")
        try:
            return cls(**data)
        except TypeError as error:
            raise ValueError(f"log metadata does not match LogMetadata: {error}") from None


def schema_version(metadata: Mapping[str, Any]) -> int:
    """The ``schema_version`` of a log's metadata dict; ``ValueError`` unless this code reads it."""
    version = metadata.get("schema_version")
    if isinstance(version, bool) or version not in READABLE_VERSIONS:
        raise ValueError(
            f"log metadata has schema_version {version!r}; this code reads versions "
            f"{', '.join(map(str, READABLE_VERSIONS))} (a newer file needs a newer rover-rescue)"
        )
    return int(version)


def _column_names(f: LogField) -> list[str]:
    return [f.name] if not f.columns else [f"{f.name}_{c}" for c in f.columns]


def _validated(name: str, value: Any, n: int | None) -> np.ndarray:
    """A read-only copy of ``value`` checked against the schema entry ``name``, with ``n`` samples.

    ``n=None`` takes the length from ``value`` itself.
    """
    spec = _FIELDS[name]
    array = np.array(value, copy=True)
    if spec.dtype is np.bool_:
        if array.dtype != np.bool_:
            if array.dtype.kind not in "iu" or not np.isin(array, (0, 1)).all():
                raise ValueError(
                    f"RoverLog.{name} must be boolean (or 0/1 integers), got dtype {array.dtype}"
                )
            array = array.astype(np.bool_)
    else:
        if array.dtype.kind not in "fiu" or array.dtype == np.bool_:
            raise ValueError(f"RoverLog.{name} must be real numbers, got dtype {array.dtype}")
        array = array.astype(np.float64, copy=False)
        bad = ~np.isfinite(array)
        if bad.any():
            first = int(np.argwhere(bad)[0][0])
            raise ValueError(f"RoverLog.{name} must be finite, found {array[bad][0]!r} at sample {first}")
    if n is None:
        if array.ndim != 1 + len(spec.shape) or array.shape[0] == 0:
            raise ValueError(
                f"RoverLog.{name} must have shape (T, *{spec.shape}) with T > 0, got {array.shape}"
            )
        n = array.shape[0]
    if array.shape != (n, *spec.shape):
        raise ValueError(f"RoverLog.{name} must have shape {(n, *spec.shape)}, got {array.shape}")
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class RoverLog(Mapping[str, np.ndarray]):
    """One rover's log: the arrays of :data:`LOG_FIELDS` and their :class:`LogMetadata`.

    Construction validates shapes, dtypes, finiteness and strictly increasing
    time, and stores read-only copies. ``log[key]`` returns an array (a
    ``KeyError`` for an optional field the log lacks, which iteration skips);
    ``==`` compares bit for bit (arrays and metadata).
    """

    t: np.ndarray
    v_assumed: np.ndarray
    w_assumed: np.ndarray
    v_measured: np.ndarray
    w_measured: np.ndarray
    v_true: np.ndarray
    w_true: np.ndarray
    wheel_speed: np.ndarray
    steer_angle: np.ndarray
    throttle: np.ndarray
    steer: np.ndarray
    measured_valid: np.ndarray
    entrapped_truth: np.ndarray
    position: np.ndarray
    yaw: np.ndarray
    metadata: LogMetadata
    stuck_truth: np.ndarray | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.metadata, LogMetadata):
            raise ValueError(f"RoverLog.metadata must be a LogMetadata, got {self.metadata!r}")
        t = _validated("t", self.t, None)
        if t.size > 1 and not (np.diff(t) > 0).all():
            first = int(np.argmin(np.diff(t) > 0)) + 1
            raise ValueError(f"RoverLog.t must be strictly increasing, it is not at sample {first}")
        object.__setattr__(self, "t", t)
        for spec in _PER_ROVER:
            value = getattr(self, spec.name)
            if value is None and spec.name in OPTIONAL_FIELDS:
                continue
            object.__setattr__(self, spec.name, _validated(spec.name, value, t.size))

    # Mapping over the arrays (not the metadata).
    def __getitem__(self, key: str) -> np.ndarray:
        value = getattr(self, key) if key in _FIELDS else None
        if value is None:
            raise KeyError(key)
        return value

    def __iter__(self) -> Iterator[str]:
        return iter(self._present())

    def __len__(self) -> int:
        return len(self._present())

    def _present(self) -> tuple[str, ...]:
        return tuple(k for k in _FIELDS if getattr(self, k) is not None)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, RoverLog):
            return NotImplemented
        keys = self._present()
        return (
            self.metadata.to_dict() == other.metadata.to_dict()
            and keys == other._present()
            and all(self[k].dtype == other[k].dtype and np.array_equal(self[k], other[k]) for k in keys)
        )

    __hash__ = None  # type: ignore[assignment]

    @property
    def n_samples(self) -> int:
        return int(self.t.size)

    def __repr__(self) -> str:
        m = self.metadata
        return (
            f"RoverLog(scenario={m.scenario!r}, seed={m.seed}, rover={m.rover!r}, "
            f"n_samples={self.n_samples}, t=[{self.t[0]:g}, {self.t[-1]:g}] s)"
        )

    def save_npz(self, path: str | Path, compress: bool = False) -> Path:
        """Write the log to ``path`` (no suffix is added) as a standard ``.npz``; returns the path.

        The file is byte-identical for equal logs: unlike ``numpy.savez``, which
        stamps each member with the current time, every member gets a fixed date.
        """
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {k: np.asarray(self[k]) for k in self._present()}
        arrays[_METADATA_KEY] = np.array(json.dumps(self.metadata.to_dict(), sort_keys=True))
        method = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
        with atomic_path(path) as tmp, zipfile.ZipFile(tmp, "w", compression=method) as archive:
            for key, array in arrays.items():
                member = zipfile.ZipInfo(f"{key}.npy", date_time=_ZIP_DATE)
                member.compress_type = method
                with archive.open(member, "w", force_zip64=True) as file:
                    np.lib.format.write_array(file, array, allow_pickle=False)
        return path

    def to_csv(self, path: str | Path) -> Path:
        """Write one row per sample; the header row names each column with its unit.

        Floats are written with 17 significant digits (they read back exactly);
        flags as 0/1; an optional field the log lacks has no column. The
        metadata is not part of the CSV: the ``.npz`` is the complete record.
        """
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        header, columns, formats = [], [], []
        for spec in LOG_FIELDS:
            if getattr(self, spec.name) is None:
                continue
            header += [f"{name} [{spec.unit}]" for name in _column_names(spec)]
            data = self[spec.name].reshape(self.n_samples, -1)
            columns.append(data.astype(np.float64))
            formats += ["%d" if spec.dtype is np.bool_ else "%.17g"] * data.shape[1]
        with atomic_path(path) as tmp:
            np.savetxt(
                tmp, np.hstack(columns), fmt=formats, delimiter=",", header=",".join(header), comments=""
            )
        return path


def load_log(path: str | Path) -> RoverLog:
    """Read a log written by :meth:`RoverLog.save_npz` (schema version 1 or 2), validating it.

    A version-1 file has no ``stuck_truth``: the log's is None.
    """
    with np.load(Path(path), allow_pickle=False) as data:
        keys = set(data.files)
        if _METADATA_KEY not in keys:
            raise ValueError(f"{path}: not a rover log: no {_METADATA_KEY!r} key (keys {sorted(keys)})")
        raw = json.loads(str(data[_METADATA_KEY]))
        try:
            version = schema_version(raw)
        except ValueError as error:
            raise ValueError(f"{path}: {error}") from None
        known = set(_FIELDS) if version >= 2 else set(_FIELDS) - OPTIONAL_FIELDS
        required = known - OPTIONAL_FIELDS
        missing = [k for k in _FIELDS if k in required and k not in keys]
        unknown = sorted(keys - known - {_METADATA_KEY})
        if missing or unknown:
            raise ValueError(
                f"{path}: not a rover log of schema_version {version}: missing keys {missing}, "
                f"unknown keys {unknown}"
            )
        metadata = LogMetadata.from_dict(raw)
        arrays = {k: data[k] for k in _FIELDS if k in keys}
    return RoverLog(**arrays, metadata=metadata)


class LogRecorder:
    """Accumulates per-sample readings of ``n_rovers`` rovers and turns them into :class:`RoverLog`.

    Every array passed to :meth:`append` has a leading rover axis, ``(n_rovers,
    ...)``, the shape the batched sensors return. Storage is preallocated and
    doubles when full, so appending costs a copy per field. The optional
    ``stuck_truth`` is given at every append or at none (the logs then lack it).
    """

    def __init__(self, n_rovers: int = 1, capacity: int = 1024) -> None:
        for name, value in (("n_rovers", n_rovers), ("capacity", capacity)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise ValueError(f"LogRecorder: {name} must be a positive integer, got {value!r}")
        self._n_rovers = int(n_rovers)
        self._shapes = {f.name: (self._n_rovers, *f.shape) for f in _PER_ROVER}
        self._capacity = int(capacity)
        self._allocate(self._capacity)
        self._size = 0
        self._with_stuck: bool | None = None  # set by the first append

    def _allocate(self, capacity: int) -> None:
        self._t = np.empty(capacity)
        self._buffers = {
            f.name: np.empty((capacity, *self._shapes[f.name]), dtype=f.dtype) for f in _PER_ROVER
        }

    @property
    def n_rovers(self) -> int:
        return self._n_rovers

    def __len__(self) -> int:
        """Number of samples recorded."""
        return self._size

    def clear(self) -> None:
        """Forget all samples, keeping the storage."""
        self._size = 0
        self._with_stuck = None

    def append(
        self,
        t_s: float,
        *,
        v_assumed: np.ndarray,
        w_assumed: np.ndarray,
        v_measured: np.ndarray,
        w_measured: np.ndarray,
        v_true: np.ndarray,
        w_true: np.ndarray,
        wheel_speed: np.ndarray,
        steer_angle: np.ndarray,
        throttle: np.ndarray,
        steer: np.ndarray,
        measured_valid: np.ndarray,
        entrapped_truth: np.ndarray,
        position: np.ndarray,
        yaw: np.ndarray,
        stuck_truth: np.ndarray | None = None,
    ) -> None:
        """Record one sample of every rover; see the module docstring for units and frames."""
        t = float(t_s)
        if not math.isfinite(t):
            raise ValueError(f"LogRecorder: t_s must be finite, got {t_s!r}")
        k = self._size
        if k and t <= self._t[k - 1]:
            raise ValueError(f"LogRecorder: t_s must increase, got {t!r} after {self._t[k - 1]!r}")
        with_stuck = stuck_truth is not None
        if k and with_stuck != self._with_stuck:
            raise ValueError(
                "LogRecorder: stuck_truth must be given at every append or at none "
                f"({'given' if with_stuck else 'missing'} at sample {k})"
            )
        if k == self._capacity:
            self._grow()
        values = {
            "v_assumed": v_assumed,
            "w_assumed": w_assumed,
            "v_measured": v_measured,
            "w_measured": w_measured,
            "v_true": v_true,
            "w_true": w_true,
            "wheel_speed": wheel_speed,
            "steer_angle": steer_angle,
            "throttle": throttle,
            "steer": steer,
            "measured_valid": measured_valid,
            "entrapped_truth": entrapped_truth,
            "position": position,
            "yaw": yaw,
        }
        if with_stuck:
            values["stuck_truth"] = stuck_truth
        shapes, buffers = self._shapes, self._buffers
        for name, value in values.items():
            array = np.asarray(value)
            # Checked before assigning: numpy would broadcast a (3,) into (N, 3) without a word,
            # and turn an "undefined" label (-1) into True.
            if array.shape != shapes[name]:
                raise ValueError(f"LogRecorder: {name} must have shape {shapes[name]}, got {array.shape}")
            buffer = buffers[name]
            if buffer.dtype == np.bool_ and array.dtype != np.bool_ and not np.isin(array, (0, 1)).all():
                raise ValueError(f"LogRecorder: {name} must be boolean (or 0/1), got {array.tolist()}")
            buffer[k] = array
        self._t[k] = t
        self._size = k + 1
        self._with_stuck = with_stuck

    def append_readings(
        self,
        t_s: float,
        encoders: EncoderReading,
        reference: VelocityMeasurement,
        truth: TruthReading,
        *,
        throttle: np.ndarray,
        steer: np.ndarray,
        entrapped_truth: np.ndarray,
        stuck_truth: np.ndarray | None = None,
    ) -> None:
        """Record one sample straight from the batched sensors' readings."""
        self.append(
            t_s,
            v_assumed=encoders.v_body_mps,
            w_assumed=encoders.w_body_radps,
            v_measured=reference.v_body_mps,
            w_measured=reference.w_body_radps,
            v_true=truth.v_body_mps,
            w_true=truth.w_body_radps,
            wheel_speed=encoders.wheel_speed_radps,
            steer_angle=encoders.steer_angle_rad,
            throttle=throttle,
            steer=steer,
            measured_valid=reference.valid,
            entrapped_truth=entrapped_truth,
            position=truth.position_m,
            yaw=truth.pose_xyyaw[:, 2],
            stuck_truth=stuck_truth,
        )

    def _grow(self) -> None:
        old_t, old = self._t, self._buffers
        self._capacity *= 2
        self._allocate(self._capacity)
        self._t[: self._size] = old_t[: self._size]
        for name, buffer in old.items():
            self._buffers[name][: self._size] = buffer[: self._size]

    def to_log(self, metadata: LogMetadata, rover: int = 0) -> RoverLog:
        """Rover ``rover``'s samples so far as a validated :class:`RoverLog` (a copy)."""
        if (
            isinstance(rover, bool)
            or not isinstance(rover, (int, np.integer))
            or not 0 <= rover < self._n_rovers
        ):
            raise ValueError(f"LogRecorder.to_log: rover must be in [0, {self._n_rovers}), got {rover!r}")
        if self._size == 0:
            raise ValueError("LogRecorder.to_log: no samples recorded")
        n = self._size
        arrays = {name: buffer[:n, rover] for name, buffer in self._buffers.items()}
        if not self._with_stuck:
            del arrays["stuck_truth"]
        return RoverLog(t=self._t[:n], **arrays, metadata=metadata)

    def to_logs(self, metadata: Sequence[LogMetadata]) -> list[RoverLog]:
        """One log per rover, ``metadata[i]`` describing rover ``i``."""
        if len(metadata) != self._n_rovers:
            raise ValueError(f"LogRecorder.to_logs: need {self._n_rovers} metadata, got {len(metadata)}")
        return [self.to_log(m, i) for i, m in enumerate(metadata)]
