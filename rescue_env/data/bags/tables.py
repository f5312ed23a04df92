"""CSV logs: named columns, their units, and the streams ``detect run`` reads from them.

A CSV has one header row. A header may carry its unit in brackets, as the
project's own CSV does (``v_assumed_x [m/s]``); the unit is then converted.
Columns are found by the canonical names of :data:`CANONICAL` (the project's
CSV uses them, so it needs no options) or mapped with
``--column NAME=COLUMN[:UNIT]`` (e.g. ``--column t=time:ms``,
``--column wheel_speed_fl=enc_fl:rpm``); a unit given there overrides the
header's. Units: ``s ms us ns``, ``m cm mm``, ``rad deg``, ``m/s cm/s mm/s
km/h``, ``rad/s deg/s rpm``, ``1`` and ``bool``.

Sources are ``KIND[,KEY=VALUE...]`` (:mod:`.sources`) over these columns:

- ``twist`` (the default): ``v_ROLE_{x,y,z}`` and ``w_ROLE_{x,y,z}`` with ROLE
  ``assumed`` or ``measured``; components without a column are zero (a planar
  log has ``v_*_x`` and ``w_*_z`` only), and the summary lists them.
  ``twist,frame=world`` rotates them with the orientation columns.
- ``joints``: ``wheel_speed_{fl,fr,rl,rr}`` and, if present, ``steer_angle_{fl,fr}``.
- ``pose``: ``position_{x,y[,z]}`` and ``orientation_{x,y,z,w}`` or ``yaw``.

The label is the ``stuck_truth`` column (the physical label) when there is one,
else the ``entrapped_truth`` column (the formal criterion), 0/1; ``--label
formal`` or ``--label physical`` names one. A
``measured_valid`` column (0/1) marks the samples where the measured velocity
is current (the detector skips the others).
"""

from __future__ import annotations

import csv
import math
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from detector.truth import TRUTH_CHOICES, TRUTH_KEYS, truth_key
from rescue_env.data.bags.frames import yaw_quaternions
from rescue_env.data.bags.resample import Stream
from rescue_env.data.bags.sources import RoleSource, SourceSpec

__all__ = ["CANONICAL", "UNITS", "csv_sources", "parse_column_map"]

#: Unit name -> (dimension, factor to SI).
UNITS: Mapping[str, tuple[str, float]] = MappingProxyType(
    {
        "s": ("time", 1.0),
        "ms": ("time", 1e-3),
        "us": ("time", 1e-6),
        "ns": ("time", 1e-9),
        "m": ("length", 1.0),
        "cm": ("length", 1e-2),
        "mm": ("length", 1e-3),
        "rad": ("angle", 1.0),
        "deg": ("angle", math.pi / 180.0),
        "m/s": ("speed", 1.0),
        "cm/s": ("speed", 1e-2),
        "mm/s": ("speed", 1e-3),
        "km/h": ("speed", 1.0 / 3.6),
        "rad/s": ("angular speed", 1.0),
        "deg/s": ("angular speed", math.pi / 180.0),
        "rpm": ("angular speed", 2.0 * math.pi / 60.0),
        "1": ("number", 1.0),
        "bool": ("number", 1.0),
    }
)
_SI = {"time": "s", "length": "m", "angle": "rad", "speed": "m/s", "angular speed": "rad/s", "number": "1"}


def _canonical() -> dict[str, str]:
    names = {"t": "time", "yaw": "angle", "measured_valid": "number"}
    names.update({key: "number" for key in TRUTH_KEYS.values()})
    for role in ("assumed", "measured"):
        for axis in "xyz":
            names[f"v_{role}_{axis}"] = "speed"
            names[f"w_{role}_{axis}"] = "angular speed"
    names.update({f"wheel_speed_{w}": "angular speed" for w in ("fl", "fr", "rl", "rr")})
    names.update({f"steer_angle_{w}": "angle" for w in ("fl", "fr")})
    names.update({f"position_{a}": "length" for a in "xyz"})
    names.update({f"orientation_{a}": "number" for a in "xyzw"})
    return names


#: Canonical column name -> its dimension.
CANONICAL: Mapping[str, str] = MappingProxyType(_canonical())
_HEADER = re.compile(r"^\s*(.*?)\s*(?:\[([^\]]*)\])?\s*$")


def parse_column_map(items: Sequence[str]) -> dict[str, tuple[str, str | None]]:
    """``--column NAME=COLUMN[:UNIT]`` items as ``{NAME: (COLUMN, UNIT or None)}``."""
    out: dict[str, tuple[str, str | None]] = {}
    for item in items:
        name, eq, column = item.partition("=")
        name = name.strip()
        if not eq or not column:
            raise ValueError(f"--column {item!r}: expected NAME=COLUMN[:UNIT]")
        if name not in CANONICAL:
            raise ValueError(
                f"--column {item!r}: unknown column name {name!r} (names: {', '.join(CANONICAL)})"
            )
        head, colon, unit = column.rpartition(":")
        if colon and unit in UNITS:
            out[name] = (head, unit)
        else:
            out[name] = (column, None)
    return out


class _Table:
    """The CSV's columns by header name (without its bracketed unit), as strings until asked for."""

    def __init__(self, path: Path) -> None:
        self.path = path
        try:
            with path.open(newline="") as file:
                rows = list(csv.reader(file))
        except UnicodeDecodeError:
            raise ValueError(f"{path}: not a text CSV file") from None
        if len(rows) < 2:
            raise ValueError(f"{path}: needs a header row and at least one row of data, has {len(rows)} rows")
        self.units: dict[str, str | None] = {}
        self.index: dict[str, int] = {}
        for k, header in enumerate(rows[0]):
            match = _HEADER.match(header)
            assert match is not None
            self.index[match.group(1)] = k
            self.units[match.group(1)] = match.group(2)
        widths = {len(row) for row in rows[1:] if row}
        if widths != {len(rows[0])}:
            raise ValueError(f"{path}: rows have {sorted(widths)} cells, the header {len(rows[0])}")
        self.rows = [row for row in rows[1:] if row]

    def column(self, header: str, where: str) -> np.ndarray:
        k = self.index[header]
        try:
            values = np.array([float(row[k]) for row in self.rows])
        except ValueError as error:
            raise ValueError(f"{self.path}: column {header!r} ({where}): {error}") from None
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise ValueError(
                f"{self.path}: column {header!r} ({where}) is {float(values[bad[0]])!r} "
                f"in data row {bad[0] + 1}: values must be finite"
            )
        return values


class _Columns:
    """Canonical names resolved to the CSV's columns, converted to SI units."""

    def __init__(self, table: _Table, mapping: Mapping[str, tuple[str, str | None]]) -> None:
        self.table, self.mapping = table, mapping
        for name, (column, _) in mapping.items():
            if column not in table.index:
                raise ValueError(
                    f"{table.path}: no column {column!r} (for --column {name}=...); "
                    f"columns: {', '.join(table.index)}"
                )
        self.zero_filled: list[str] = []

    def has(self, name: str) -> bool:
        return name in self.mapping or name in self.table.index

    def get(self, name: str) -> np.ndarray:
        column, unit = self.mapping.get(name, (name, None))
        if column not in self.table.index:
            raise ValueError(
                f"{self.table.path}: no column for {name} (map one with --column {name}=COLUMN); "
                f"columns: {', '.join(self.table.index)}"
            )
        unit = unit or self.table.units.get(column) or _SI[CANONICAL[name]]
        if unit not in UNITS:
            raise ValueError(
                f"{self.table.path}: column {column!r} has unknown unit {unit!r} (units: {', '.join(UNITS)})"
            )
        dimension, factor = UNITS[unit]
        if dimension != CANONICAL[name]:
            raise ValueError(
                f"{self.table.path}: column {column!r} is in {unit} ({dimension}), "
                f"but {name} takes {CANONICAL[name]} units"
            )
        return self.table.column(column, name) * factor

    def optional(self, name: str, n: int) -> np.ndarray:
        if self.has(name):
            return self.get(name)
        self.zero_filled.append(name)
        return np.zeros(n)

    def orientation(self, n: int, where: str) -> np.ndarray:
        quaternion = [f"orientation_{a}" for a in "xyzw"]
        if all(self.has(q) for q in quaternion):
            return np.column_stack([self.get(q) for q in quaternion])
        if self.has("yaw"):
            return yaw_quaternions(self.get("yaw"))
        raise ValueError(f"{self.table.path}: {where} needs an orientation: columns orientation_x..w or yaw")


def _role_values(columns: _Columns, spec: SourceSpec, role: str, n: int) -> np.ndarray:
    where = f"--{role} {spec.text}"
    if spec.kind == "twist":
        names = [f"{p}_{role}_{a}" for p in "vw" for a in "xyz"]
        if not any(columns.has(name) for name in names):
            raise ValueError(
                f"{columns.table.path}: no column of v_{role}_* or w_{role}_* for {where} "
                f"(map them with --column v_{role}_x=COLUMN ...)"
            )
        values = np.column_stack([columns.optional(name, n) for name in names])
        if spec.frame == "world":
            values = np.hstack([values, columns.orientation(n, where)])
        return values
    if spec.kind == "joints":
        wheels = np.column_stack([columns.get(f"wheel_speed_{w}") for w in ("fl", "fr", "rl", "rr")])
        steer = np.column_stack([columns.optional(f"steer_angle_{w}", n) for w in ("fl", "fr")])
        return np.hstack([wheels, steer])
    if spec.kind == "pose":
        position = np.column_stack(
            [columns.get("position_x"), columns.get("position_y"), columns.optional("position_z", n)]
        )
        return np.hstack([position, columns.orientation(n, where)])
    raise ValueError(f"{where}: a CSV source is twist, joints or pose, got {spec.kind}")


def csv_sources(
    path: Path, assumed: str | None, measured: str | None, label: str | None, column_items: Sequence[str]
) -> tuple[list[RoleSource], Stream | None, dict[str, Any]]:
    """The sources of a CSV log and its label stream (see the module docstring)."""
    columns = _Columns(_Table(path), parse_column_map(column_items))
    t_s = columns.get("t")
    t_ns = np.round(t_s * 1e9).astype(np.int64)
    n = t_ns.size
    sources = []
    for role, text in (("assumed", assumed), ("measured", measured)):
        spec = SourceSpec.parse(text or "twist", f"--{role}", topic_required=False)
        values = _role_values(columns, spec, role, n)
        stream = Stream(
            f"csv:{spec.text}:{role}",
            t_ns,
            values,
            clock="csv t",
            quaternion_column=spec.quaternion_column,
            hold_gaps=spec.kind != "pose",
        )
        valid = None
        if role == "measured" and columns.has("measured_valid"):  # the project's CSV has it
            flags = columns.get("measured_valid")
            valid = Stream("csv:measured_valid", t_ns, flags, clock="csv t", interpolation="hold")
        sources.append(RoleSource(role, spec, stream, message_type="CSV columns", valid=valid))
    label_stream = None
    if (
        label is not None
        and label not in TRUTH_CHOICES
        and label != "none"
        and not label.startswith("ranges:")
    ):
        raise ValueError(
            f"--label {label!r}: a CSV's label is formal (its entrapped_truth column), physical (its "
            "stuck_truth column), ranges:A-B[;C-D...] or none"
        )
    present = {key: True for key in TRUTH_KEYS.values() if columns.has(key)}
    if (label is None and present) or label in TRUTH_CHOICES:
        try:
            _, key = truth_key(present, label)
        except ValueError as error:
            raise ValueError(f"{path}: {error}") from None
        truth = columns.get(key)
        if not np.isin(truth, (0.0, 1.0)).all():
            raise ValueError(f"{path}: {key} must hold 0 or 1, found {np.unique(truth)[:5].tolist()}")
        label_stream = Stream(f"csv:{key}", t_ns, truth, clock="csv t", interpolation="hold")
    report = {"n_rows": n, "zero_filled_columns": columns.zero_filled}
    return sources, label_stream, report
