"""Any rover log as the detector's input: four body-frame twists on one uniform grid, and a label.

:func:`load_input` reads a ROS 1 bag (``.bag``), a ROS 2 bag folder (sqlite3
or MCAP storage) or its ``.db3``/``.mcap`` file, a CSV (:mod:`.tables`) or the
project's ``.npz`` log. Every format becomes the same thing first, one
:class:`~.resample.Stream` per source (the assumed and the measured velocity,
an orientation for a world-frame twist, a label), and then one path puts them
on the grid (:func:`~.resample.align`) and into the body frame
(:func:`~.sources.to_body_twist`): a project log read from its ``.npz``, its
CSV or a bag written by :mod:`.writer` gives the detector the same numbers.

Labels (``--label``): ``bool:TOPIC`` (a ``std_msgs/msg/Bool`` topic), a CSV's
``entrapped_truth`` or ``stuck_truth`` column, ``ranges:A-B[;C-D...]``
(entrapped from ``A`` to ``B`` seconds after the log's first grid sample), or
``none``. Logs the project wrote carry theirs and need no option: the physical
label (``stuck_truth``) where they have it, else the formal criterion
(``entrapped_truth``); ``--label formal`` or ``--label physical`` names one
(:mod:`detector.truth`) in an ``.npz``, a CSV or a bag the project wrote.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from detector.truth import TRUTH_CHOICES, truth_key
from rescue_env.data.bags.resample import AlignedStream, AlignmentConfig, Stream, align, grid_interval_s
from rescue_env.data.bags.sources import RoleSource, SourceSpec, to_body_twist
from rescue_env.data.logs import RoverLog, load_log

__all__ = ["DetectorInput", "input_from_log", "load_input", "log_sources", "parse_ranges"]

_NS = 1_000_000_000
#: The detector's rate when the log does not say (the paper's 10 ms samples).
DEFAULT_RATE_HZ = 100.0


@dataclass(frozen=True)
class DetectorInput:
    """The detector's input: (T,) times, (T, 3) twists, labels and what produced them.

    Attributes:
        t_s: grid times on the log's clock (s; an epoch clock's are good to about 0.2 us).
        elapsed_s: grid times since the first, exact to the nanosecond (what durations use).
        v_assumed, w_assumed, v_measured, w_measured: body-frame twists (m/s, rad/s).
        label: (T,) int8 1 entrapped, 0 not, -1 undefined, or None without a label.
        in_gap: (T,) samples where some source was held across a gap.
        valid: (T,) samples the detector folds in: not in a gap, and the reference current where
            the log says (a project log's ``measured_valid``); the others it skips, holding its posteriors.
        interval_s: the grid interval, the detector's update interval.
        report: JSON-ready description (format, sources, frames, clocks, stream figures).
    """

    t_s: np.ndarray = field(repr=False)
    elapsed_s: np.ndarray = field(repr=False)
    v_assumed: np.ndarray = field(repr=False)
    w_assumed: np.ndarray = field(repr=False)
    v_measured: np.ndarray = field(repr=False)
    w_measured: np.ndarray = field(repr=False)
    label: np.ndarray | None = field(repr=False)
    in_gap: np.ndarray = field(repr=False)
    valid: np.ndarray = field(repr=False)
    interval_s: float
    report: dict[str, Any] = field(repr=False)


def parse_ranges(text: str) -> list[tuple[float, float]]:
    """``A-B;C-D`` (seconds) as pairs; raises ValueError naming the bad part."""
    ranges = []
    for part in text.split(";"):
        a, dash, b = part.strip().partition("-")
        try:
            start, end = float(a), float(b)
        except ValueError:
            start = end = math.nan
        if not dash or not (math.isfinite(start) and math.isfinite(end) and 0 <= start < end):
            raise ValueError(f"--label ranges: {part!r} is not START-END in seconds with 0 <= START < END")
        ranges.append((start, end))
    return ranges


def _frame(spec: SourceSpec) -> str:
    if spec.kind in ("pose", "tf"):
        return (
            f"body: the pose differentiated, rotated into the body frame, low-passed at {spec.cutoff_hz:g} Hz"
        )
    if spec.kind == "joints":
        g = spec.geometry
        assert g is not None
        return (
            f"body: wheel speeds through the Ackermann forward kinematics (wheelbase {g.wheelbase_m:g} m, "
            f"track {g.track_m:g} m, wheel radius {g.wheel_radius_m:g} m)"
        )
    if spec.frame == "world":
        via = spec.orientation or "the message's own orientation"
        return f"world, rotated into the body frame with the orientation of {via}"
    return "body (as given)"


def _label(
    label: str | None, label_stream: AlignedStream | None, elapsed_s: np.ndarray
) -> tuple[np.ndarray | None, str | None]:
    if label_stream is not None:
        return (label_stream.values[:, 0] > 0.5).astype(np.int8), label or label_stream.stream.name
    if label is not None and label.startswith("ranges:"):
        elapsed = elapsed_s
        out = np.zeros(elapsed_s.size, dtype=np.int8)
        for start, end in parse_ranges(label.removeprefix("ranges:")):
            out[(elapsed >= start) & (elapsed < end)] = 1
        return out, label
    return None, None


def assemble(
    sources: Sequence[RoleSource],
    label_stream: Stream | None,
    label: str | None,
    rate_hz: float,
    max_gap_s: float,
    report: dict[str, Any],
) -> DetectorInput:
    """Align the sources, put them in the body frame and attach the label (see the module docstring)."""
    streams: list[Stream] = []
    for source in sources:
        streams.append(source.stream)
        streams += [s for s in (source.orientation, source.valid) if s is not None]
    if label_stream is not None:
        streams.append(label_stream)
    config = AlignmentConfig(rate_hz=rate_hz, max_gap_s=max_gap_s)
    grid_ns, aligned = align(streams, config)
    dt = grid_interval_s(config.step_ns)
    by_stream = dict(zip((id(s) for s in streams), aligned, strict=True))
    twists, roles = {}, {}
    in_gap = np.zeros(grid_ns.size, dtype=bool)
    current = np.ones(grid_ns.size, dtype=bool)
    for source in sources:
        values = by_stream[id(source.stream)]
        orientation = None
        if source.orientation is not None:
            turned = by_stream[id(source.orientation)]
            orientation, in_gap = turned.values[:, 3:7], in_gap | turned.in_gap
        twists[source.role] = to_body_twist(source.spec, values.values, dt, orientation)
        in_gap |= values.in_gap
        if source.valid is not None:
            current &= by_stream[id(source.valid)].values[:, 0] > 0.5
        roles[source.role] = {
            "source": source.spec.text,
            "message_type": source.message_type,
            "frame": _frame(source.spec),
        }
    t_s = grid_ns / _NS
    elapsed_s = (grid_ns - grid_ns[0]) / _NS
    aligned_label = by_stream[id(label_stream)] if label_stream is not None else None
    labels, label_text = _label(label, aligned_label, elapsed_s)
    report = {
        **report,
        "sources": roles,
        "label": label_text,
        "rate_hz": 1.0 / dt,
        "max_gap_s": max_gap_s,
        "streams": [a.report() for a in aligned],
        "grid_samples_in_gaps": int(np.count_nonzero(in_gap)),
        "samples_skipped": int(np.count_nonzero(in_gap | ~current)),
    }
    return DetectorInput(
        t_s=t_s,
        elapsed_s=elapsed_s,
        v_assumed=twists["assumed"][:, :3],
        w_assumed=twists["assumed"][:, 3:],
        v_measured=twists["measured"][:, :3],
        w_measured=twists["measured"][:, 3:],
        label=labels,
        in_gap=in_gap,
        valid=~in_gap & current,
        interval_s=dt,
        report=report,
    )


def log_sources(log: RoverLog, truth: str | None = None) -> tuple[list[RoleSource], Stream, dict[str, Any]]:
    """A project log's two twists and its label as streams (its own times, in nanoseconds).

    ``truth`` picks the label (:func:`detector.truth.truth_key`; None: physical where the log has it).
    """
    _, key = truth_key(log, truth)
    t_ns = np.round(log.t * _NS).astype(np.int64)
    sources = []
    for role in ("assumed", "measured"):
        spec = SourceSpec.parse("twist", f"the log's {role} twist", topic_required=False)
        values = np.hstack([log[f"v_{role}"], log[f"w_{role}"]])
        stream = Stream(f"npz:v_{role}/w_{role}", t_ns, values, clock="log t")
        valid = None
        if role == "measured":
            flags = log.measured_valid.astype(float)
            valid = Stream("npz:measured_valid", t_ns, flags, clock="log t", interpolation="hold")
        sources.append(RoleSource(role, spec, stream, message_type="RoverLog arrays", valid=valid))
    label = Stream(f"npz:{key}", t_ns, log[key].astype(float), clock="log t", interpolation="hold")
    report = {
        "metadata": log.metadata.to_dict(),
        "reference_invalid_samples": int(np.count_nonzero(~log.measured_valid)),
    }
    return sources, label, report


def input_from_log(log: RoverLog, max_gap_s: float = 0.25) -> DetectorInput:
    """A project log as the detector's input at its own sensor rate, labelled with its ground truth."""
    sources, label, report = log_sources(log)
    report = {"input": "(log)", "format": "rover-rescue log", **report}
    return assemble(sources, label, None, log.metadata.sensor_rate_hz, max_gap_s, report)


def _project_defaults(path: Path, strings: list[str], rover: str | None) -> dict[str, Any]:
    """The default sources and rate of ``rover`` in a rover-rescue bag's metadata message (empty if
    the bag has none). ``rover`` None picks the mission's victim, else the first rover."""
    from rescue_env.data.bags.writer import BAG_SCHEMA

    for text in strings:
        try:
            data = json.loads(text)
        except json.JSONDecodeError:
            continue
        if not (isinstance(data, dict) and data.get("schema") == BAG_SCHEMA and data.get("rovers")):
            continue
        rovers, described = data["rovers"], data.get("log_metadata") or data.get("mission") or {}
        if rover is None:
            victim = described.get("victim") if isinstance(described, dict) else None
            rover = victim if victim in rovers else next(iter(rovers))
        if rover not in rovers:
            raise ValueError(f"{path}: no rover {rover!r} (rovers: {', '.join(rovers)})")
        return {**rovers[rover], "rover": rover, "log_metadata": described}
    if rover is not None:
        raise ValueError(
            f"{path}: --rover picks a rover of a bag rover-rescue wrote; this one names its topics"
        )
    return {}


def _bag_sources(
    path: Path, assumed: str | None, measured: str | None, label: str | None, rover: str | None
) -> tuple[list[RoleSource], Stream | None, str | None, float | None, dict[str, Any]]:
    from rescue_env.data.bags.reader import BagFile
    from rescue_env.data.bags.writer import METADATA_TOPIC

    with BagFile(path) as bag:
        defaults = _project_defaults(path, bag.strings(METADATA_TOPIC), rover)
        wanted: list[tuple[SourceSpec, str]] = []
        roles = []
        for role, given in (("assumed", assumed), ("measured", measured)):
            text = given or defaults.get(role)
            if text is None:
                raise ValueError(
                    f"{path}: not written by rover-rescue, so --{role} is needed "
                    f"(e.g. --{role} odom:/wheel/odom); {bag.listing()}"
                )
            spec = SourceSpec.parse(text, f"--{role}")
            wanted.append((spec, f"--{role}"))
            roles.append(role)
            if spec.kind == "twist" and spec.frame == "world":
                assert spec.orientation is not None
                kind = "tf" if bag.topics().get(spec.orientation, ("",))[0].endswith("TFMessage") else "pose"
                wanted.append(
                    (
                        SourceSpec.parse(f"{kind}:{spec.orientation}", f"--{role} orientation"),
                        f"--{role} orientation",
                    )
                )
                roles.append(f"{role} orientation")
        if measured is None and "valid" in defaults:  # the project's reference says when it is current
            wanted.append((SourceSpec.parse(defaults["valid"], "measured valid"), "measured valid"))
            roles.append("measured valid")
        label = label if label is not None else defaults.get("label")
        if label in TRUTH_CHOICES:
            topic = (defaults.get("labels") or {}).get(label)
            if topic is None:
                raise ValueError(
                    f"--label {label}: this bag has no {label} label topic (bags rover-rescue wrote "
                    f"carry theirs; name it with --label bool:TOPIC)"
                )
            label = topic
        if label is not None and label.startswith("bool:"):
            wanted.append((SourceSpec.parse(label, "--label"), "--label"))
            roles.append("label")
        elif label is not None and label != "none" and not label.startswith("ranges:"):
            raise ValueError(f"--label {label!r}: expected bool:TOPIC, ranges:A-B[;C-D...] or none")
        streams = dict(zip(roles, bag.read(wanted), strict=True))
        types = bag.topics()
        report = {"n_messages": bag.message_count}
    if defaults:
        report["rover"] = defaults["rover"]
        report["metadata"] = defaults["log_metadata"]
    sources = [
        RoleSource(
            role,
            spec,
            streams[role],
            streams.get(f"{role} orientation"),
            types[spec.topic or ""][0],
            streams.get(f"{role} valid"),
        )
        for role, (spec, _) in zip(roles, wanted, strict=False)
        if role in ("assumed", "measured")
    ]
    return sources, streams.get("label"), label, defaults.get("rate_hz"), report


def load_input(
    path: str | Path,
    *,
    assumed: str | None = None,
    measured: str | None = None,
    label: str | None = None,
    columns: Sequence[str] = (),
    rate_hz: float | None = None,
    max_gap_s: float = 0.25,
    rover: str | None = None,
) -> DetectorInput:
    """Read any supported log (see the module docstring) into a :class:`DetectorInput`.

    Args:
        path: the log.
        assumed, measured: SOURCE strings (:mod:`.sources`); a log the project wrote needs none.
        label: see the module docstring; None takes the log's own label if it has one.
        columns: ``NAME=COLUMN[:UNIT]`` maps for a CSV (:mod:`.tables`).
        rate_hz: the detector's rate (default the log's sensor rate, else 100 Hz).
        max_gap_s: longer intervals between samples are gaps (values held, samples flagged).
        rover: which rover of a bag rover-rescue wrote (default the mission's victim, else the first).

    Raises:
        ValueError: the file's format is unknown, or anything the readers reject (named).
        FileNotFoundError: no such file.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(2, "No such file or folder", str(path))
    from rescue_env.data.bags.reader import is_bag_path

    label_stream: Stream | None
    if rover is not None and not is_bag_path(path):
        raise ValueError(
            f"{path}: --rover picks a rover of a bag rover-rescue wrote, not of a {path.suffix} log"
        )
    if path.suffix == ".npz":
        if assumed or measured or columns:
            raise ValueError(f"{path}: a rover-rescue .npz log takes no --assumed, --measured or --column")
        log = load_log(path)
        sources, label_stream, report = log_sources(log, label if label in TRUTH_CHOICES else None)
        if label in TRUTH_CHOICES:
            label = None  # the stream names the label it read
        own_rate = log.metadata.sensor_rate_hz
        report["format"] = "rover-rescue npz"
        if label is not None and label != "none" and not label.startswith("ranges:"):
            raise ValueError(
                f"--label {label!r}: an npz log's label is formal (its entrapped_truth), physical (its "
                "stuck_truth), ranges:A-B or none"
            )
        if label is not None:
            label_stream = None
    elif path.suffix == ".csv":
        from rescue_env.data.bags.tables import csv_sources

        sources, label_stream, report = csv_sources(path, assumed, measured, label, columns)
        if label in TRUTH_CHOICES:
            label = None  # the stream names the column it read
        own_rate = None
        report["format"] = "csv"
    elif is_bag_path(path):
        if columns:
            raise ValueError(
                f"{path}: --column is for CSV files; a bag's sources are topics (--assumed, --measured)"
            )
        sources, label_stream, label, own_rate, report = _bag_sources(path, assumed, measured, label, rover)
        report["format"] = (
            "ROS 2 bag folder"
            if path.is_dir()
            else {".bag": "ROS 1 bag", ".mcap": "MCAP", ".db3": "ROS 2 sqlite3"}[path.suffix]
        )
    else:
        raise ValueError(
            f"{path}: unknown log format {path.suffix!r} "
            "(expected .bag, .mcap, .db3, a ROS 2 bag folder, .csv or .npz)"
        )
    report = {"input": str(path), **report}
    rate = rate_hz if rate_hz is not None else own_rate or DEFAULT_RATE_HZ
    return assemble(sources, label_stream, label if label != "none" else None, rate, max_gap_s, report)
