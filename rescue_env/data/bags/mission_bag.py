"""A whole mission as a bag: every rover's control-rate track, its detector and the mission's events.

The mission demo records, per control step and rover, the rover's own pose
estimate, its odometry and reference twists, its detector's posteriors and
alarm, the ground-truth label, its phase, and the true pose; :func:`write_mission_bag`
writes them in the messages of :mod:`.writer` (``R`` each rover's name):

- ``/R/wheel/odom``, ``/R/reference/odom`` (``nav_msgs/msg/Odometry``): the odometry
  twist with the rover's pose estimate (in ``map``), and the reference twist;
- ``/tf`` (``tf2_msgs/msg/TFMessage``): ``world`` -> ``R/base_link``, the true poses;
- ``/R/detector/posteriors`` (``std_msgs/msg/Float64MultiArray``), ``/R/detector/status``
  (``std_msgs/msg/String``), ``/R/detector/alarm`` and ``/R/truth/entrapped`` (``std_msgs/msg/Bool``);
- ``/R/truth/stuck`` (``std_msgs/msg/Bool``): the physical label, for tracks that have it
  (``detect run`` then scores against it by default);
- ``/R/mission/phase`` (``std_msgs/msg/String``): the rover's phase, when it changes;
- ``/mission/events`` (``std_msgs/msg/String``): ``R: EVENT`` (``sos_sent``, ``docked``, ``freed``...);
- ``/rover_rescue/metadata``: the mission's description and, per rover, the sources
  ``detect run`` reads by default (at the control rate).

Planar twists: the mission observes ``vx``, ``vy`` and ``wz`` (body frame); the
other components are written as zero.
"""

from __future__ import annotations

import json
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rescue_env.data.bags.writer import (
    BAG_SCHEMA,
    EVENTS_TOPIC,
    METADATA_TOPIC,
    STATUS_NAMES,
    BagSink,
    Message,
    bag_sources,
    open_bag,
    write_in_time_order,
)

__all__ = ["RoverTrack", "write_mission_bag"]
_NS = 1_000_000_000


@dataclass(frozen=True)
class RoverTrack:
    """One rover's per-step arrays: ``t_s`` (T,), poses ``(x, y, yaw)`` (T, 3), planar twists
    ``(vx, vy, wz)`` (T, 3), posteriors ``(P(D), P(M), P(E))`` (T, 3), flags (T,), phases (T,).
    ``truth`` is the formal criterion, ``stuck`` the physical label (None when not recorded).

    Steps where the rover has no observation (NaN rows, e.g. after it is done) are left out.
    """

    rover: str
    t_s: np.ndarray = field(repr=False)
    true_pose: np.ndarray = field(repr=False)
    est_pose: np.ndarray = field(repr=False)
    odom_twist: np.ndarray = field(repr=False)
    meas_twist: np.ndarray = field(repr=False)
    posteriors: np.ndarray = field(repr=False)
    alarm: np.ndarray = field(repr=False)
    truth: np.ndarray = field(repr=False)
    phase: tuple[str, ...] = ()
    stuck: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        n = np.shape(self.t_s)[0]
        for name in ("true_pose", "est_pose", "odom_twist", "meas_twist", "posteriors"):
            if np.shape(getattr(self, name)) != (n, 3):
                raise ValueError(f"RoverTrack {self.rover}: {name} must have shape ({n}, 3)")
        for name in ("alarm", "truth", "stuck"):
            if (name != "stuck" or self.stuck is not None) and np.shape(getattr(self, name)) != (n,):
                raise ValueError(f"RoverTrack {self.rover}: {name} must have shape ({n},)")
        if self.phase and len(self.phase) != n:
            raise ValueError(f"RoverTrack {self.rover}: phase must list {n} phases")


def _status(p: np.ndarray) -> str:
    d, s = float(p[0]), float(p[1])
    probabilities = (d * s, d * (1 - s), (1 - d) * (1 - s), (1 - d) * s)
    return STATUS_NAMES[int(np.argmax(probabilities))]


def _planar(twist: np.ndarray) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    return (float(twist[0]), float(twist[1]), 0.0), (0.0, 0.0, float(twist[2]))


_TRACK_TOPICS = (
    ("wheel/odom", "nav_msgs/msg/Odometry"),
    ("reference/odom", "nav_msgs/msg/Odometry"),
    ("detector/posteriors", "std_msgs/msg/Float64MultiArray"),
    ("detector/status", "std_msgs/msg/String"),
    ("detector/alarm", "std_msgs/msg/Bool"),
    ("truth/entrapped", "std_msgs/msg/Bool"),
    ("mission/phase", "std_msgs/msg/String"),
)


def _track_messages(sink: BagSink, track: RoverTrack) -> Iterator[Message]:
    ns, body = f"/{track.rover}", f"{track.rover}/base_link"
    columns = np.hstack([track.est_pose, track.odom_twist, track.meas_twist, track.posteriors])
    origin = sink.pose((0.0, 0.0, 0.0), 0.0)
    last_phase = None
    for k in np.flatnonzero(np.isfinite(columns).all(axis=1)).tolist():
        t = round(float(track.t_s[k]) * _NS)
        x, y, yaw = track.est_pose[k]
        v, w = _planar(track.odom_twist[k])
        yield t, f"{ns}/wheel/odom", sink.odometry(t, "map", body, sink.pose((x, y, 0.0), yaw), v, w)
        v, w = _planar(track.meas_twist[k])
        yield t, f"{ns}/reference/odom", sink.odometry(t, "map", body, origin, v, w)
        p = track.posteriors[k]
        yield t, f"{ns}/detector/posteriors", sink.array("p_diverged|p_stationary|p_entrapped", p)
        yield t, f"{ns}/detector/status", sink.text(_status(p))
        yield t, f"{ns}/detector/alarm", sink.flag(track.alarm[k])
        yield t, f"{ns}/truth/entrapped", sink.flag(track.truth[k])
        if track.stuck is not None:
            yield t, f"{ns}/truth/stuck", sink.flag(track.stuck[k])
        if track.phase and track.phase[k] != last_phase:
            last_phase = track.phase[k]
            yield t, f"{ns}/mission/phase", sink.text(last_phase)


def _labels(track: RoverTrack) -> dict[str, Any]:
    """A track's label topics for ``detect run`` (``--label formal|physical``) and its default one."""
    labels = {"formal": f"bool:/{track.rover}/truth/entrapped"}
    if track.stuck is not None:
        labels["physical"] = f"bool:/{track.rover}/truth/stuck"
    return {"label": labels.get("physical", labels["formal"]), "labels": labels}


def _tf_messages(sink: BagSink, tracks: Sequence[RoverTrack]) -> Iterator[Message]:
    """One TFMessage per step with every rover's true pose (the tracks share their steps)."""
    for k, t_s in enumerate(tracks[0].t_s.tolist()):
        t = round(t_s * _NS)
        transforms = []
        for track in tracks:
            x, y, yaw = track.true_pose[k]
            transforms += sink.transform(t, "world", f"{track.rover}/base_link", (x, y, 0.0), yaw).transforms
        yield t, "/tf", sink.types["tf2_msgs/msg/TFMessage"](transforms=transforms)


def write_mission_bag(
    path: str | Path,
    fmt: str,
    tracks: Sequence[RoverTrack],
    events: Sequence[tuple[float, str, str]],
    *,
    control_rate_hz: float,
    description: Mapping[str, Any] | None = None,
) -> Path:
    """Write the mission to ``path`` as format ``fmt`` (``bag``, ``rosbag2``, ``mcap``), atomically.

    Args:
        tracks: one per rover, all on the same control steps.
        events: ``(t_s, rover, event)`` in any order.
        control_rate_hz: the tracks' rate (``detect run`` resamples to it by default).
        description: JSON-ready facts about the mission (scenario, seed, victim...).
    """
    if not tracks:
        raise ValueError("write_mission_bag: no rover tracks")
    steps = tracks[0].t_s.size
    if any(track.t_s.size != steps for track in tracks):
        raise ValueError("write_mission_bag: the rover tracks must share their control steps")
    with open_bag(path, fmt) as sink:
        sink.add(METADATA_TOPIC, "std_msgs/msg/String")
        sink.add(EVENTS_TOPIC, "std_msgs/msg/String")
        # The mission's observations carry no reference validity flag: no "valid" source.
        rovers = {t.rover: {**bag_sources(t.rover), **_labels(t), "rate_hz": control_rate_hz} for t in tracks}
        for sources in rovers.values():
            sources.pop("valid")
        metadata = {"schema": BAG_SCHEMA, "rovers": rovers, "mission": dict(description or {})}
        first_ns = round(float(tracks[0].t_s[0]) * _NS)
        sink.write(METADATA_TOPIC, first_ns, sink.text(json.dumps(metadata, sort_keys=True)))
        sink.add("/tf", "tf2_msgs/msg/TFMessage")
        for track in tracks:
            for topic, msgtype in _TRACK_TOPICS:
                sink.add(f"/{track.rover}/{topic}", msgtype)
            if track.stuck is not None:
                sink.add(f"/{track.rover}/truth/stuck", "std_msgs/msg/Bool")
        events_in_order = (
            (round(t_s * _NS), EVENTS_TOPIC, sink.text(f"{r}: {e}")) for t_s, r, e in sorted(events)
        )
        streams = [
            *(_track_messages(sink, track) for track in tracks),
            _tf_messages(sink, tracks),
            events_in_order,
        ]
        write_in_time_order(sink, streams)
    return Path(path)
