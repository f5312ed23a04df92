"""Reading ROS 1 bags, ROS 2 bags (sqlite3 or MCAP folders, or a bare ``.db3``) and ``.mcap`` files.

:class:`BagFile` wraps ``rosbags.highlevel.AnyReader`` (pure Python, no ROS
install) and turns what a user can get wrong into a ``ValueError`` that names
the file and the topic: a file that is not a bag, a missing topic, a topic of
another message type, a field that is not finite. :meth:`BagFile.read` reads
every requested source in one pass over the file and returns one
:class:`~rescue_env.data.bags.resample.Stream` per source, with the columns of
:data:`rescue_env.data.bags.sources.COLUMNS`.

Bags that carry no message definitions (ROS 2 bags recorded before Iron) are
decoded with the ROS 2 Humble type store.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rescue_env.data.bags.resample import Stream
from rescue_env.data.bags.sources import COLUMNS, KINDS, SourceSpec

__all__ = ["BAG_SUFFIXES", "BagFile", "is_bag_path"]

#: File suffixes read as bags; a folder is a ROS 2 bag.
BAG_SUFFIXES = (".bag", ".mcap", ".db3")
_NS = 1_000_000_000


def is_bag_path(path: Path) -> bool:
    """Whether ``path`` is read as a bag: a ``.bag``/``.mcap``/``.db3`` file or a folder."""
    return path.is_dir() or path.suffix in BAG_SUFFIXES


def _from_rosbags(error: BaseException) -> bool:
    return type(error).__module__.startswith("rosbags")


def _vector3(v: Any) -> list[float]:
    return [v.x, v.y, v.z]


def _quaternion(q: Any) -> list[float]:
    return [q.x, q.y, q.z, q.w]


def _pose(msgtype: str, msg: Any) -> list[float]:
    if msgtype == "geometry_msgs/msg/TransformStamped":
        return _vector3(msg.transform.translation) + _quaternion(msg.transform.rotation)
    pose = msg.pose.pose if msgtype.endswith(("PoseWithCovarianceStamped", "Odometry")) else msg.pose
    return _vector3(pose.position) + _quaternion(pose.orientation)


def _twist(msgtype: str, msg: Any) -> Any:
    if msgtype == "geometry_msgs/msg/Twist":
        return msg
    if msgtype == "geometry_msgs/msg/TwistStamped":
        return msg.twist
    return msg.twist.twist  # Odometry, TwistWithCovarianceStamped


def _stamp(header: Any) -> int:
    return int(header.stamp.sec) * _NS + int(header.stamp.nanosec)


#: One message's samples: (header stamp or None, values), several for a TFMessage.
Extractor = Callable[[Any], list[tuple[int | None, list[float]]]]


def _joint_extractor(spec: SourceSpec, where: str) -> Extractor:
    cache: dict[tuple[str, ...], tuple[list[int], list[int]]] = {}

    def indices(names: tuple[str, ...]) -> tuple[list[int], list[int]]:
        if names not in cache:
            missing = [n for n in (*spec.wheels, *spec.steer) if n not in names]
            if missing:
                raise ValueError(
                    f"{where}: no joint {missing[0]!r} (joints: {', '.join(names)}); "
                    "name them with wheels=FL|FR|RL|RR and steer=FL|FR (or steer=none)"
                )
            cache[names] = ([names.index(n) for n in spec.wheels], [names.index(n) for n in spec.steer])
        return cache[names]

    def extract(msg: Any) -> list[tuple[int | None, list[float]]]:
        wheels, steer = indices(tuple(msg.name))
        velocity, position = msg.velocity, msg.position
        if len(velocity) <= max(wheels) or (steer and len(position) <= max(steer)):
            raise ValueError(
                f"{where}: a message has {len(velocity)} velocities and {len(position)} positions "
                f"for {len(msg.name)} joints"
            )
        angles = [position[i] for i in steer] if steer else [0.0, 0.0]
        return [(_stamp(msg.header), [velocity[i] for i in wheels] + angles)]

    return extract


def _extractor(spec: SourceSpec, msgtype: str, where: str) -> Extractor:
    """How to turn one message of ``msgtype`` into samples of ``spec`` (columns of its kind)."""
    # Types without a header are stamped by the bag (a TFMessage's transforms carry their own).
    headed = msgtype not in ("geometry_msgs/msg/Twist", "tf2_msgs/msg/TFMessage", "std_msgs/msg/Bool")
    if spec.kind in ("odom", "twist"):
        own = spec.has_own_orientation

        def twist(msg: Any) -> list[tuple[int | None, list[float]]]:
            t = _twist(msgtype, msg)
            values = _vector3(t.linear) + _vector3(t.angular)
            if own:
                values += _quaternion(msg.pose.pose.orientation)
            return [(_stamp(msg.header) if headed else None, values)]

        return twist
    if spec.kind == "joints":
        return _joint_extractor(spec, where)
    if spec.kind == "pose":
        return lambda msg: [(_stamp(msg.header), _pose(msgtype, msg))]
    if spec.kind == "tf":
        child = spec.child.lstrip("/")

        def transforms(msg: Any) -> list[tuple[int | None, list[float]]]:
            return [
                (_stamp(tr.header), _vector3(tr.transform.translation) + _quaternion(tr.transform.rotation))
                for tr in msg.transforms
                if tr.child_frame_id.lstrip("/") == child
            ]

        return transforms
    return lambda msg: [(_stamp(msg.header) if headed else None, [float(msg.data)])]


class _Collector:
    """The samples of one source as they are read."""

    def __init__(self, spec: SourceSpec, msgtype: str, where: str) -> None:
        self.spec, self.where = spec, where
        self.extract = _extractor(spec, msgtype, where)
        self.header_ns: list[int | None] = []
        self.bag_ns: list[int] = []
        self.values: list[list[float]] = []

    def add(self, bag_ns: int, msg: Any) -> None:
        for stamp, values in self.extract(msg):
            self.header_ns.append(stamp)
            self.bag_ns.append(bag_ns)
            self.values.append(values)

    def stream(self) -> Stream:
        spec = self.spec
        if not self.values:
            what = f" with child frame {spec.child!r}" if spec.kind == "tf" else ""
            raise ValueError(f"{self.where}: no messages{what}")
        values = np.array(self.values, dtype=float)
        clock = spec.clock
        if clock == "header" and (self.header_ns[0] is None or not any(self.header_ns)):
            # Headerless types, or drivers that never fill the stamp: the receive time is all there is.
            clock = "bag (no header stamps)"
        t = np.array(self.bag_ns if clock != "header" else self.header_ns, dtype=np.int64)
        bad = ~np.isfinite(values)
        if bad.any():
            row, col = (int(i) for i in np.argwhere(bad)[0])
            names = COLUMNS[spec.kind] + ("qx", "qy", "qz", "qw")
            raise ValueError(
                f"{self.where}: {names[col]} is {float(values[row, col])!r} in message {row} "
                f"(stamp {t[row] / _NS:.9f} s): values must be finite"
            )
        return Stream(
            spec.text,
            t,
            values,
            clock=clock,
            interpolation="hold" if spec.kind == "bool" else "linear",
            quaternion_column=spec.quaternion_column,
            hold_gaps=spec.kind not in ("pose", "tf"),
        )


class BagFile:
    """A bag opened for reading (a context manager); see the module docstring."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if not self.path.exists():
            raise FileNotFoundError(2, "No such file or folder", str(self.path))
        if self.path.is_dir() and not (self.path / "metadata.yaml").exists():
            raise ValueError(
                f"{self.path}: not a readable ROS bag or MCAP file (a folder without metadata.yaml)"
            )
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore

        try:
            self._reader = AnyReader([self.path], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
            self._reader.open()
        except Exception as error:
            if not _from_rosbags(error):
                raise
            raise ValueError(f"{self.path}: not a readable ROS bag or MCAP file ({error})") from None

    def __enter__(self) -> BagFile:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        if self._reader.stack is not None:
            self._reader.close()

    @property
    def message_count(self) -> int:
        return int(self._reader.message_count)

    def topics(self) -> dict[str, tuple[str, int]]:
        """``{topic: (message type, message count)}``."""
        return {name: (info.msgtype or "?", info.msgcount) for name, info in self._reader.topics.items()}

    def listing(self) -> str:
        """The topics and their types, for messages that must say what the file holds."""
        topics = self.topics()
        if not topics:
            return "the file holds no topics"
        return "topics: " + ", ".join(f"{name} ({kind})" for name, (kind, _) in sorted(topics.items()))

    def _checked_type(self, topic: str, kinds: Sequence[str], option: str) -> str:
        topics = self.topics()
        if topic not in topics:
            raise ValueError(f"{self.path}: no topic {topic!r} (for {option}); {self.listing()}")
        msgtype = topics[topic][0]
        accepted = {t for kind in kinds for t in KINDS[kind]}
        if msgtype not in accepted:
            raise ValueError(
                f"{self.path}: topic {topic} is {msgtype}, but {option} reads {' or '.join(sorted(accepted))}"
            )
        return msgtype

    def messages(self, topics: Sequence[str]) -> Iterator[tuple[str, int, Any]]:
        """``(topic, bag time in ns, decoded message)`` of ``topics``, in bag time order."""
        connections = [c for c in self._reader.connections if c.topic in topics]
        try:
            for connection, bag_ns, raw in self._reader.messages(connections=connections):
                yield connection.topic, bag_ns, self._reader.deserialize(raw, connection.msgtype)
        except Exception as error:
            if not _from_rosbags(error):
                raise
            raise ValueError(f"{self.path}: cannot read its messages ({error})") from None

    def read(self, sources: Sequence[tuple[SourceSpec, str]]) -> list[Stream]:
        """One :class:`Stream` per ``(spec, option)`` (``option`` names the source in errors), in order.

        A world-frame ``twist`` also needs its ``orientation`` topic: pass it as
        a ``pose`` spec of its own.
        """
        collectors: dict[str, list[_Collector]] = {}
        ordered = []
        for spec, option in sources:
            assert spec.topic is not None
            msgtype = self._checked_type(spec.topic, (spec.kind,), option)
            collector = _Collector(spec, msgtype, f"{self.path}: topic {spec.topic} ({option} {spec.text})")
            collectors.setdefault(spec.topic, []).append(collector)
            ordered.append(collector)
        for topic, bag_ns, msg in self.messages(list(collectors)):
            for collector in collectors[topic]:
                collector.add(bag_ns, msg)
        return [collector.stream() for collector in ordered]

    def strings(self, topic: str) -> list[str]:
        """The ``data`` of every ``std_msgs/msg/String`` on ``topic`` (none if the topic is absent)."""
        kind = self.topics().get(topic, ("", 0))[0]
        if kind != "std_msgs/msg/String":
            return []
        return [str(msg.data) for _, _, msg in self.messages([topic])]
