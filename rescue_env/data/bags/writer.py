"""Simulated runs as ROS bags: a :class:`~rescue_env.data.logs.RoverLog` in standard messages.

Formats (:data:`BAG_FORMATS`): ``bag`` (a ROS 1 bag, Noetic types), ``rosbag2``
(a ROS 2 bag folder, sqlite3 storage, Humble types) and ``mcap`` (one
``.mcap`` file, ROS 2 CDR, what Foxglove opens directly). Every message is
stamped, in its header and in the bag, with the log's time ``t`` (the
simulation clock, from the first sample). The topics, ``R`` the rover's name
(``rover_0``):

- ``/R/wheel/odom`` (``nav_msgs/msg/Odometry``): the wheel odometry, twist
  ``v_assumed``/``w_assumed`` in ``R/base_link``, pose dead-reckoned in ``odom``;
- ``/R/reference/odom`` (``nav_msgs/msg/Odometry``): the velocity reference
  (tracker or visual odometry), twist ``v_measured``/``w_measured``; its pose
  is unset (the reference measures velocity only);
- ``/R/reference/valid`` (``std_msgs/msg/Bool``): the reference's estimate is current;
- ``/R/ground_truth/odom`` (``nav_msgs/msg/Odometry``): the simulator's true
  pose (in ``world``) and twist;
- ``/R/joint_states`` (``sensor_msgs/msg/JointState``): ``wheel_fl..wheel_rr``
  (angle integrated from the encoder speed, speed) and ``steer_fl``,
  ``steer_fr`` (angle, rate);
- ``/tf`` (``tf2_msgs/msg/TFMessage``): ``world`` -> ``R/base_link``, the true pose;
- ``/R/command`` (``std_msgs/msg/Float64MultiArray``): ``[throttle, steer]`` applied, in [-1, 1];
- ``/R/truth/entrapped`` (``std_msgs/msg/Bool``): the formal criterion on ground truth (the label);
- ``/R/truth/stuck`` (``std_msgs/msg/Bool``): the physical label, when the log has one
  (``detect run --label bool:/R/truth/stuck`` scores against it);
- ``/R/detector/posteriors`` (``std_msgs/msg/Float64MultiArray``):
  ``[P(diverged), P(stopped), P(entrapped)]``;
- ``/R/detector/status`` (``std_msgs/msg/String``): the most probable status (``moving``...);
- ``/R/detector/alarm`` (``std_msgs/msg/Bool``): the latched alarm (its rising edge is the SOS);
- ``/mission/events`` (``std_msgs/msg/String``): ``R: EVENT`` (``sos``, ``released``, ...);
- ``/rover_rescue/metadata`` (``std_msgs/msg/String``): one JSON message, the
  log's metadata and the sources ``detect run`` reads by default.

The detector topics are written when detections are given (``record`` gives them).
"""

from __future__ import annotations

import heapq
import json
import os
import shutil
from collections.abc import Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from rescue_env.data.atomic import atomic_path, partial_path
from rescue_env.data.logs import RoverLog

__all__ = [
    "BAG_FORMATS",
    "EVENTS_TOPIC",
    "METADATA_TOPIC",
    "BagSink",
    "bag_sources",
    "open_bag",
    "write_log_bag",
]

#: ``--format`` values and the suffix each gives (a ROS 2 bag is a folder).
BAG_FORMATS: Mapping[str, str] = {"bag": ".bag", "rosbag2": "", "mcap": ".mcap"}
METADATA_TOPIC = "/rover_rescue/metadata"
EVENTS_TOPIC = "/mission/events"
BAG_SCHEMA = "rover-rescue bag 1"
_NS = 1_000_000_000
_TFMESSAGE_ROS1 = "geometry_msgs/TransformStamped[] transforms\n"
STATUS_NAMES = ("entrapped", "slipping", "moving", "stopped")  # detector.RoverStatus order


def bag_sources(rover: str) -> dict[str, str]:
    """The SOURCE strings ``detect run`` uses by default on a bag this module wrote."""
    return {
        "assumed": f"odom:/{rover}/wheel/odom",
        "measured": f"odom:/{rover}/reference/odom",
        "label": f"bool:/{rover}/truth/entrapped",
        "valid": f"bool:/{rover}/reference/valid",
    }


class BagSink:
    """One open bag of format ``fmt`` at ``path`` (which must not exist): connections by topic,
    messages built with the format's types and serialised with its type store.

    :func:`write_log_bag` writes through it; tools and tests can write any bag with it
    (``add`` a topic, ``write`` messages made by the builders, ``close``).
    """

    def __init__(self, path: Path, fmt: str) -> None:
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore

        self.ros1 = fmt == "bag"
        if self.ros1:
            from rosbags.rosbag1 import Writer as Writer1

            self.store = get_typestore(Stores.ROS1_NOETIC)
            # Noetic's store lacks tf2_msgs; its definition is the one line of tf2_msgs/TFMessage.msg.
            self.store.register(get_types_from_msg(_TFMESSAGE_ROS1, "tf2_msgs/msg/TFMessage"))
            self.writer: Any = Writer1(path)
        else:
            from rosbags.rosbag2 import StoragePlugin, Writer

            self.store = get_typestore(Stores.ROS2_HUMBLE)
            plugin = StoragePlugin.MCAP if fmt == "mcap" else StoragePlugin.SQLITE3
            self.writer = Writer(path, version=9, storage_plugin=plugin)
        self.types = self.store.types
        self.connections: dict[str, Any] = {}
        self.writer.open()

    def add(self, topic: str, msgtype: str) -> None:
        self.connections[topic] = (self.writer.add_connection(topic, msgtype, typestore=self.store), msgtype)

    def write(self, topic: str, t_ns: int, msg: Any) -> None:
        connection, msgtype = self.connections[topic]
        serialize = self.store.serialize_ros1 if self.ros1 else self.store.serialize_cdr
        self.writer.write(connection, t_ns, serialize(msg, msgtype))

    def close(self) -> None:
        self.writer.close()

    # -- message builders -------------------------------------------------------------------------

    def header(self, t_ns: int, frame: str) -> Any:
        stamp = self.types["builtin_interfaces/msg/Time"](sec=t_ns // _NS, nanosec=t_ns % _NS)
        extra = {"seq": 0} if self.ros1 else {}
        return self.types["std_msgs/msg/Header"](**extra, stamp=stamp, frame_id=frame)

    def vector(self, v: Sequence[float]) -> Any:
        return self.types["geometry_msgs/msg/Vector3"](x=v[0], y=v[1], z=v[2])

    def pose(self, p: Sequence[float], yaw: float) -> Any:
        t = self.types
        q = t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=np.sin(yaw / 2), w=np.cos(yaw / 2))
        return t["geometry_msgs/msg/Pose"](
            position=t["geometry_msgs/msg/Point"](x=p[0], y=p[1], z=p[2]), orientation=q
        )

    def odometry(
        self, t_ns: int, frame: str, child: str, pose: Any, v: Sequence[float], w: Sequence[float]
    ) -> Any:
        t = self.types
        twist = t["geometry_msgs/msg/Twist"](linear=self.vector(v), angular=self.vector(w))
        return t["nav_msgs/msg/Odometry"](
            header=self.header(t_ns, frame),
            child_frame_id=child,
            pose=t["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
            twist=t["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)),
        )

    def transform(self, t_ns: int, parent: str, child: str, p: Sequence[float], yaw: float) -> Any:
        t = self.types
        q = t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=np.sin(yaw / 2), w=np.cos(yaw / 2))
        stamped = t["geometry_msgs/msg/TransformStamped"](
            header=self.header(t_ns, parent),
            child_frame_id=child,
            transform=t["geometry_msgs/msg/Transform"](translation=self.vector(p), rotation=q),
        )
        return t["tf2_msgs/msg/TFMessage"](transforms=[stamped])

    def array(self, label: str, values: Sequence[float]) -> Any:
        t = self.types
        dim = t["std_msgs/msg/MultiArrayDimension"](label=label, size=len(values), stride=len(values))
        layout = t["std_msgs/msg/MultiArrayLayout"](dim=[dim], data_offset=0)
        return t["std_msgs/msg/Float64MultiArray"](layout=layout, data=np.asarray(values, dtype=np.float64))

    def flag(self, value: bool) -> Any:
        return self.types["std_msgs/msg/Bool"](data=bool(value))

    def text(self, value: str) -> Any:
        return self.types["std_msgs/msg/String"](data=value)


def _dead_reckoning(log: RoverLog) -> tuple[np.ndarray, np.ndarray]:
    """Positions (T, 3) and headings (T,) integrated from the wheel odometry, from the origin."""
    dt = np.diff(log.t, prepend=log.t[0] - (log.t[1] - log.t[0] if log.n_samples > 1 else 0.0))
    yaw = np.cumsum(log.w_assumed[:, 2] * dt)
    c, s = np.cos(yaw), np.sin(yaw)
    v = log.v_assumed
    world = np.column_stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1], v[:, 2]])
    return np.cumsum(world * dt[:, None], axis=0), yaw


def _write_topics(
    sink: BagSink,
    log: RoverLog,
    detections: Mapping[str, np.ndarray] | None,
    events: Sequence[tuple[float, str]],
) -> None:
    rover = log.metadata.rover
    ns, body = f"/{rover}", f"{rover}/base_link"
    labels = {"formal": f"bool:{ns}/truth/entrapped"}
    if log.stuck_truth is not None:
        labels["physical"] = f"bool:{ns}/truth/stuck"
    topics = {
        f"{ns}/wheel/odom": "nav_msgs/msg/Odometry",
        f"{ns}/reference/odom": "nav_msgs/msg/Odometry",
        f"{ns}/reference/valid": "std_msgs/msg/Bool",
        f"{ns}/ground_truth/odom": "nav_msgs/msg/Odometry",
        f"{ns}/joint_states": "sensor_msgs/msg/JointState",
        "/tf": "tf2_msgs/msg/TFMessage",
        f"{ns}/command": "std_msgs/msg/Float64MultiArray",
        f"{ns}/truth/entrapped": "std_msgs/msg/Bool",
        **({f"{ns}/truth/stuck": "std_msgs/msg/Bool"} if log.stuck_truth is not None else {}),
        EVENTS_TOPIC: "std_msgs/msg/String",
        METADATA_TOPIC: "std_msgs/msg/String",
    }
    if detections is not None:
        topics[f"{ns}/detector/posteriors"] = "std_msgs/msg/Float64MultiArray"
        topics[f"{ns}/detector/status"] = "std_msgs/msg/String"
        topics[f"{ns}/detector/alarm"] = "std_msgs/msg/Bool"
    for topic, msgtype in topics.items():
        sink.add(topic, msgtype)
    stamps = [round(t * _NS) for t in log.t.tolist()]
    metadata = {
        "schema": BAG_SCHEMA,
        "rovers": {
            rover: {
                **bag_sources(rover),
                # detect run's default label, and what --label formal|physical read.
                "label": labels.get("physical", labels["formal"]),
                "labels": labels,
                "rate_hz": log.metadata.sensor_rate_hz,
            }
        },
        "log_metadata": log.metadata.to_dict(),
    }
    sink.write(METADATA_TOPIC, stamps[0], sink.text(json.dumps(metadata, sort_keys=True)))
    streams = [_sample_messages(sink, log, stamps, ns, body)]
    if detections is not None:
        streams.append(_detection_messages(sink, detections, stamps, ns))
    streams.append((round(t_s * _NS), EVENTS_TOPIC, sink.text(text)) for t_s, text in sorted(events))
    write_in_time_order(sink, streams)


#: One message to write: (stamp in ns, topic, message).
Message = tuple[int, str, Any]


def write_in_time_order(sink: BagSink, streams: Sequence[Iterable[Message]]) -> None:
    """Write the messages of ``streams`` (each in time order) merged in time order.

    Readers and players replay a bag in the order of its time index; writing
    in that order keeps every chunk's time range tight and playback faithful,
    without holding a long log's messages in memory.
    """
    for t_ns, topic, msg in heapq.merge(*streams, key=lambda message: message[0]):
        sink.write(topic, t_ns, msg)


def _sample_messages(
    sink: BagSink, log: RoverLog, stamps: list[int], ns: str, body: str
) -> Iterator[Message]:
    types = sink.types
    odom_xyz, odom_yaw = _dead_reckoning(log)
    dt = np.diff(log.t, prepend=log.t[0])
    wheel_angle = np.cumsum(log.wheel_speed * dt[:, None], axis=0)
    steer_rate = np.gradient(log.steer_angle, log.t, axis=0) if log.n_samples > 1 else np.zeros((1, 2))
    names = ["wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr", "steer_fl", "steer_fr"]
    zero_pose = sink.pose((0.0, 0.0, 0.0), 0.0)
    for k, t in enumerate(stamps):
        odom_pose = sink.pose(odom_xyz[k], odom_yaw[k])
        yield (
            t,
            f"{ns}/wheel/odom",
            sink.odometry(t, "odom", body, odom_pose, log.v_assumed[k], log.w_assumed[k]),
        )
        reference = sink.odometry(t, "odom", body, zero_pose, log.v_measured[k], log.w_measured[k])
        yield t, f"{ns}/reference/odom", reference
        yield t, f"{ns}/reference/valid", sink.flag(log.measured_valid[k])
        true_pose = sink.pose(log.position[k], log.yaw[k])
        yield (
            t,
            f"{ns}/ground_truth/odom",
            sink.odometry(t, "world", body, true_pose, log.v_true[k], log.w_true[k]),
        )
        joints = types["sensor_msgs/msg/JointState"](
            header=sink.header(t, body),
            name=names,
            position=np.concatenate([wheel_angle[k], log.steer_angle[k]]),
            velocity=np.concatenate([log.wheel_speed[k], steer_rate[k]]),
            effort=np.zeros(0),
        )
        yield t, f"{ns}/joint_states", joints
        yield t, "/tf", sink.transform(t, "world", body, log.position[k], log.yaw[k])
        yield t, f"{ns}/command", sink.array("throttle|steer", (log.throttle[k], log.steer[k]))
        yield t, f"{ns}/truth/entrapped", sink.flag(log.entrapped_truth[k])
        if log.stuck_truth is not None:
            yield t, f"{ns}/truth/stuck", sink.flag(log.stuck_truth[k])


def _detection_messages(
    sink: BagSink, detections: Mapping[str, np.ndarray], stamps: list[int], ns: str
) -> Iterator[Message]:
    posteriors = np.column_stack([detections[k] for k in ("p_diverged", "p_stationary", "p_entrapped")])
    status, alarm = detections["status"], detections["alarm"]
    for k, t in enumerate(stamps):
        yield t, f"{ns}/detector/posteriors", sink.array("p_diverged|p_stationary|p_entrapped", posteriors[k])
        yield t, f"{ns}/detector/status", sink.text(STATUS_NAMES[int(status[k])])
        yield t, f"{ns}/detector/alarm", sink.flag(alarm[k])


def _alarm_events(log: RoverLog, detections: Mapping[str, np.ndarray] | None) -> list[tuple[float, str]]:
    if detections is None:
        return []
    raised = np.asarray(detections["alarm"], dtype=bool)
    edges = np.diff(np.concatenate([[False], raised]).astype(np.int8))
    rover = log.metadata.rover
    return [
        (float(log.t[k]), f"{rover}: {'sos' if edges[k] > 0 else 'released'}") for k in np.flatnonzero(edges)
    ]


@contextmanager
def open_bag(path: str | Path, fmt: str) -> Iterator[BagSink]:
    """A :class:`BagSink` whose bag replaces ``path`` when the block ends without an error.

    Nothing is left under ``path`` by a failed write (:mod:`rescue_env.data.atomic`):
    the bag is written under a temporary name beside it and moved into place.
    """
    path = Path(path)
    check_output_name(path, fmt)
    if fmt == "bag":
        with atomic_path(path) as tmp:
            sink = BagSink(tmp, fmt)
            try:
                yield sink
            finally:
                sink.close()
        return
    # The writer names its storage file after its folder, so it writes a folder of the final name
    # inside a temporary one, which is moved (or whose .mcap file is moved) into place when complete.
    scratch = partial_path(path.with_suffix(""))
    folder = scratch / path.with_suffix("").name
    scratch.mkdir(parents=True)
    try:
        sink = BagSink(folder, fmt)
        try:
            yield sink
        finally:
            sink.close()
        if fmt == "mcap":
            os.replace(folder / f"{folder.name}.mcap", path)
        else:
            _replace_folder(folder, path)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def check_output_name(path: str | Path, fmt: str) -> None:
    """Refuse a name that says another format: tools open files by their names.

    ``fmt`` is one of :data:`BAG_FORMATS` or ``npz`` (any name but a bag's).
    """
    path = Path(path)
    if fmt == "npz":
        if path.suffix in (".mcap", ".bag", ".db3"):
            raise ValueError(f"--out {path}: names a bag, but --format is npz (give --format mcap or bag)")
        return
    if fmt not in BAG_FORMATS:
        raise ValueError(f"bag format must be one of {', '.join(BAG_FORMATS)}, got {fmt!r}")
    suffix = BAG_FORMATS[fmt]
    if suffix and path.suffix != suffix:
        raise ValueError(f"{path}: a {fmt} file is named *{suffix}")
    if not suffix and path.suffix in (".bag", ".mcap", ".db3", ".npz", ".csv"):
        raise ValueError(f"{path}: a rosbag2 bag is a folder; name it without the {path.suffix} suffix")


def write_log_bag(
    log: RoverLog,
    path: str | Path,
    fmt: str,
    *,
    detections: Mapping[str, np.ndarray] | None = None,
    events: Sequence[tuple[float, str]] = (),
) -> Path:
    """Write ``log`` to ``path`` in format ``fmt`` (:data:`BAG_FORMATS`) atomically; returns the path.

    Args:
        log: the rover's log.
        path: the file (``bag``, ``mcap``) or folder (``rosbag2``) to write; an existing one is replaced.
        fmt: ``bag``, ``rosbag2`` or ``mcap``.
        detections: the detector's outputs on the log's samples, (T,) each: ``p_diverged``,
            ``p_stationary``, ``p_entrapped``, ``status`` (:class:`detector.RoverStatus` codes) and
            ``alarm``; its rising and falling edges are also written as ``sos``/``released`` events.
        events: extra ``(t_s, text)`` mission events.
    """
    with open_bag(path, fmt) as sink:
        _write_topics(sink, log, detections, [*events, *_alarm_events(log, detections)])
    return Path(path)


def _replace_folder(new: Path, path: Path) -> None:
    """Move the folder ``new`` to ``path``; an existing ``path`` is moved aside first, then deleted."""
    if path.exists() and not path.is_dir():
        raise FileExistsError(17, "exists and is not a folder", str(path))
    old = partial_path(path) if path.exists() else None
    if old is not None:
        os.replace(path, old)
    os.replace(new, path)
    if old is not None:
        shutil.rmtree(old)
