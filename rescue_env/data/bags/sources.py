"""Where a velocity comes from: the SOURCE syntax of ``rover-rescue detect run`` and its conversions.

A SOURCE is ``KIND:TOPIC[,KEY=VALUE...]`` in a bag, ``KIND[,KEY=VALUE...]`` in a
CSV (whose columns are named with ``--column``). Kinds:

=========  ==============================================================  ===================
kind       message types (bags)                                            gives
=========  ==============================================================  ===================
``odom``   ``nav_msgs/msg/Odometry``                                       its twist
``twist``  ``geometry_msgs/msg/TwistStamped``, ``Twist``,                  the twist
           ``TwistWithCovarianceStamped``
``joints`` ``sensor_msgs/msg/JointState``                                  wheel speeds and steering
                                                                           angles through the rover's
                                                                           forward kinematics
``pose``   ``geometry_msgs/msg/PoseStamped``, ``PoseWithCovarianceStamped``,  the pose, differentiated
           ``TransformStamped``, ``nav_msgs/msg/Odometry`` (its pose)           and low-passed
``tf``     ``tf2_msgs/msg/TFMessage`` (the transforms to ``child``)        as ``pose``
``bool``   ``std_msgs/msg/Bool`` (``--label`` only)                        a flag, held
=========  ==============================================================  ===================

Keys (all optional):

- ``clock=header|bag``: stamps from the message header (default; messages
  without one use the bag's receive time) or the bag's receive time.
- ``frame=body|world`` (odom, twist): the twist's frame. An Odometry twist is
  in its ``child_frame_id``, the body (REP-105), by default. A world-frame
  twist is rotated into the body frame with the odometry's own orientation,
  or for ``twist`` with the orientation of ``orientation=TOPIC`` (a pose kind's
  topic).
- ``wheels=FL|FR|RL|RR`` and ``steer=FL|FR`` or ``steer=none`` (joints): joint names
  (default the simulated rover's ``wheel_fl..wheel_rr`` and ``steer_fl,steer_fr``;
  ``none`` for a rover without steering joints); ``radius_m``, ``wheelbase_m``,
  ``track_m``: its geometry (default the simulated rover's).
- ``cutoff_hz`` (pose, tf): cutoff of the first-order low-pass on the
  differentiated velocity (default 5 Hz).
- ``child=FRAME`` (tf): the body frame (default ``base_link``).

Every kind's values are a fixed set of columns (:data:`COLUMNS`), whatever the
file, so bags and CSVs meet in the same :class:`~rescue_env.data.bags.resample.Stream`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from rescue_env.data.bags.frames import body_twist_from_pose, normalised_quaternions, rotate_to_body
from rescue_env.data.bags.resample import Stream
from rescue_env.sim.kinematics import AckermannGeometry, forward_kinematics
from rescue_env.sim.rover_config import RoverConfig

__all__ = ["COLUMNS", "KINDS", "RoleSource", "SourceSpec", "to_body_twist"]

TWIST_COLUMNS = ("vx", "vy", "vz", "wx", "wy", "wz")
POSE_COLUMNS = ("x", "y", "z", "qx", "qy", "qz", "qw")
#: The value columns a kind yields (``odom``/``twist`` in the world frame add the orientation's four).
COLUMNS: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {
        "odom": TWIST_COLUMNS,
        "twist": TWIST_COLUMNS,
        "joints": ("wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr", "steer_fl", "steer_fr"),
        "pose": POSE_COLUMNS,
        "tf": POSE_COLUMNS,
        "bool": ("flag",),
    }
)

#: Message types each kind reads.
KINDS: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {
        "odom": ("nav_msgs/msg/Odometry",),
        "twist": (
            "geometry_msgs/msg/TwistStamped",
            "geometry_msgs/msg/Twist",
            "geometry_msgs/msg/TwistWithCovarianceStamped",
        ),
        "joints": ("sensor_msgs/msg/JointState",),
        "pose": (
            "geometry_msgs/msg/PoseStamped",
            "geometry_msgs/msg/PoseWithCovarianceStamped",
            "geometry_msgs/msg/TransformStamped",
            "nav_msgs/msg/Odometry",
        ),
        "tf": ("tf2_msgs/msg/TFMessage",),
        "bool": ("std_msgs/msg/Bool",),
    }
)

_KEYS = {
    "odom": {"clock", "frame"},
    "twist": {"clock", "frame", "orientation"},
    "joints": {"clock", "wheels", "steer", "radius_m", "wheelbase_m", "track_m"},
    "pose": {"clock", "cutoff_hz"},
    "tf": {"clock", "cutoff_hz", "child"},
    "bool": {"clock"},
}
DEFAULT_WHEELS = ("wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr")
DEFAULT_STEER = ("steer_fl", "steer_fr")
DEFAULT_CUTOFF_HZ = 5.0


def _number(text: str, key: str, where: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{where}: {key} must be a positive number, got {text!r}")
    return value


def _names(text: str, count: int, key: str, where: str) -> tuple[str, ...]:
    names = tuple(name.strip() for name in text.split("|"))
    if len(names) != count or not all(names):
        raise ValueError(f"{where}: {key} needs {count} joint names separated by '|', got {text!r}")
    return names


@dataclass(frozen=True)
class SourceSpec:
    """A parsed SOURCE (see the module docstring); :meth:`parse` is the way to build one.

    Attributes:
        text: the SOURCE as written (every message about it quotes it).
        kind, topic: what to read (``topic`` None for a CSV).
        clock: ``header`` or ``bag``.
        frame: ``body`` or ``world`` (odom, twist).
        orientation: the pose topic that rotates a world-frame ``twist``.
        wheels, steer: joint names, FL FR RL RR and FL FR (``steer`` empty: none).
        geometry: the kinematics of ``joints``.
        cutoff_hz: low-pass cutoff of differentiated poses.
        child: the body frame of ``tf``.
    """

    text: str
    kind: str
    topic: str | None
    clock: str = "header"
    frame: str = "body"
    orientation: str | None = None
    wheels: tuple[str, ...] = DEFAULT_WHEELS
    steer: tuple[str, ...] = DEFAULT_STEER
    geometry: AckermannGeometry | None = None
    cutoff_hz: float = DEFAULT_CUTOFF_HZ
    child: str = "base_link"

    @classmethod
    def parse(cls, text: str, option: str, *, topic_required: bool = True) -> SourceSpec:
        """Parse ``text`` given to ``option`` (named in errors); CSV sources take no topic.

        Raises:
            ValueError: unknown kind or key, bad value, a missing or unexpected topic.
        """
        where = f"{option} {text!r}"
        head, *pairs = [part.strip() for part in text.split(",")]
        kind, _, topic = head.partition(":")
        if kind not in KINDS:
            raise ValueError(f"{where}: unknown kind {kind!r}, expected one of {', '.join(KINDS)}")
        if topic_required and not topic:
            raise ValueError(f"{where}: name the topic, e.g. {kind}:/my/topic")
        if not topic_required and topic:
            raise ValueError(f"{where}: a CSV source takes no topic (name its columns with --column)")
        options = {}
        for pair in pairs:
            key, eq, value = pair.partition("=")
            if not eq or key not in _KEYS[kind]:
                allowed = ", ".join(sorted(_KEYS[kind]))
                raise ValueError(f"{where}: unknown key {pair!r} for kind {kind} (keys: {allowed})")
            options[key] = value
        return cls._from_options(text, kind, topic or None, options, where)

    @classmethod
    def _from_options(
        cls, text: str, kind: str, topic: str | None, options: dict[str, str], where: str
    ) -> SourceSpec:
        fields: dict = {}
        for key, choices in (("clock", ("header", "bag")), ("frame", ("body", "world"))):
            if key in options:
                if options[key] not in choices:
                    raise ValueError(
                        f"{where}: {key} must be one of {'|'.join(choices)}, got {options[key]!r}"
                    )
                fields[key] = options[key]
        if "orientation" in options:
            fields["orientation"] = options["orientation"]
        if kind == "twist" and fields.get("frame") == "world" and "orientation" not in fields and topic:
            raise ValueError(f"{where}: a world-frame twist needs orientation=TOPIC (a pose topic)")
        if "wheels" in options:
            fields["wheels"] = _names(options["wheels"], 4, "wheels", where)
        if "steer" in options:
            fields["steer"] = (
                () if options["steer"] == "none" else _names(options["steer"], 2, "steer", where)
            )
        if kind == "joints":
            base = RoverConfig().geometry
            fields["geometry"] = AckermannGeometry(
                wheelbase_m=_number(options["wheelbase_m"], "wheelbase_m", where)
                if "wheelbase_m" in options
                else base.wheelbase_m,
                track_m=_number(options["track_m"], "track_m", where)
                if "track_m" in options
                else base.track_m,
                wheel_radius_m=_number(options["radius_m"], "radius_m", where)
                if "radius_m" in options
                else base.wheel_radius_m,
            )
        if "cutoff_hz" in options:
            fields["cutoff_hz"] = _number(options["cutoff_hz"], "cutoff_hz", where)
        if "child" in options:
            fields["child"] = options["child"]
        return cls(text=text, kind=kind, topic=topic, **fields)

    @property
    def has_own_orientation(self) -> bool:
        """A world-frame odometry (or CSV twist) carries its orientation in columns 6..9."""
        return self.kind in ("odom", "twist") and self.frame == "world" and self.orientation is None

    @property
    def n_columns(self) -> int:
        return len(COLUMNS[self.kind]) + (4 if self.has_own_orientation else 0)

    @property
    def quaternion_column(self) -> int | None:
        """First column of the orientation quaternion in this source's values, if any."""
        if self.kind in ("pose", "tf"):
            return 3
        return 6 if self.has_own_orientation else None


def to_body_twist(
    spec: SourceSpec, values: np.ndarray, interval_s: float, orientation: np.ndarray | None = None
) -> np.ndarray:
    """The body-frame twists (T, 6) of a source's values on the grid (T, :attr:`SourceSpec.n_columns`).

    Args:
        spec: the source.
        values: its aligned values.
        interval_s: the grid interval (differentiated poses).
        orientation: (T, 4) the aligned quaternions of ``spec.orientation`` (world-frame ``twist``).
    """
    if spec.kind == "bool":
        raise ValueError(f"{spec.text}: a bool source is a label, not a velocity")
    if spec.kind in ("pose", "tf"):
        q = normalised_quaternions(values[:, 3:7], spec.text)
        return body_twist_from_pose(values[:, :3], q, interval_s, spec.cutoff_hz)
    if spec.kind == "joints":
        assert spec.geometry is not None
        v, w = forward_kinematics(values[:, :4], values[:, 4:6], spec.geometry)
        return np.hstack([v, w])
    if spec.frame == "body":
        return values[:, :6].copy()
    q = orientation if orientation is not None else values[:, 6:10]
    return rotate_to_body(values[:, :6], normalised_quaternions(q, spec.text))


@dataclass(frozen=True)
class RoleSource:
    """One velocity's source (``role`` ``assumed`` or ``measured``), its stream, the orientation
    stream that rotates a world-frame twist (None otherwise), and a flag stream saying when the
    velocity is current (a reference's own validity; None: always)."""

    role: str
    spec: SourceSpec
    stream: Stream
    orientation: Stream | None = None
    message_type: str = ""
    valid: Stream | None = None
