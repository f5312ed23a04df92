"""Small bags and CSVs for the tests: a rover drives straight, then sticks with its wheels still turning.

The rover heads ``YAW_RAD`` in the world at ``SPEED_MPS``; from ``STUCK_S`` its
true velocity is zero while its wheels keep turning (the paper's entrapment).
Each topic has its own rate, as on a real rover:

======================  =================================  =======
topic                   type                               rate
======================  =================================  =======
``/wheel/odom``         nav_msgs/msg/Odometry (body)       50 Hz
``/mocap/pose``         geometry_msgs/msg/PoseStamped      120 Hz
``/joint_states``       sensor_msgs/msg/JointState         100 Hz
``/vicon/twist``        geometry_msgs/msg/TwistStamped     100 Hz, world frame
``/cmd_vel``            geometry_msgs/msg/Twist            20 Hz (no header)
``/tf``                 tf2_msgs/msg/TFMessage             100 Hz, world -> base_link
``/stuck``              std_msgs/msg/Bool                  10 Hz, the label
======================  =================================  =======
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from detector import paper_like_trace
from rescue_env.data.bags.writer import BagSink, open_bag
from rescue_env.data.logs import LogMetadata, RoverLog
from rescue_env.sim.rover_config import RoverConfig

DURATION_S = 12.0
STUCK_S = 6.0
SPEED_MPS = 0.3
YAW_RAD = 0.6
START_NS = 1_700_000_000 * 10**9  # an epoch clock, as a real bag has
RATES_HZ = {
    "/wheel/odom": 50.0,
    "/mocap/pose": 120.0,
    "/joint_states": 100.0,
    "/vicon/twist": 100.0,
    "/cmd_vel": 20.0,
    "/tf": 100.0,
    "/stuck": 10.0,
}
TYPES = {
    "/wheel/odom": "nav_msgs/msg/Odometry",
    "/mocap/pose": "geometry_msgs/msg/PoseStamped",
    "/joint_states": "sensor_msgs/msg/JointState",
    "/vicon/twist": "geometry_msgs/msg/TwistStamped",
    "/cmd_vel": "geometry_msgs/msg/Twist",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/stuck": "std_msgs/msg/Bool",
}


def true_speed(t_s: float) -> float:
    return SPEED_MPS if t_s < STUCK_S else 0.0


def position(t_s: float) -> np.ndarray:
    travelled = SPEED_MPS * min(t_s, STUCK_S)
    return np.array([travelled * math.cos(YAW_RAD), travelled * math.sin(YAW_RAD), 0.0])


def _message(sink: BagSink, topic: str, t_ns: int, t_s: float):
    types = sink.types
    if topic == "/wheel/odom":
        return sink.odometry(
            t_ns, "odom", "base_link", sink.pose((0, 0, 0), 0.0), (SPEED_MPS, 0, 0), (0, 0, 0)
        )
    if topic == "/mocap/pose":
        return types["geometry_msgs/msg/PoseStamped"](
            header=sink.header(t_ns, "world"), pose=sink.pose(position(t_s), YAW_RAD)
        )
    if topic == "/joint_states":
        wheel = SPEED_MPS / RoverConfig().geometry.wheel_radius_m
        return types["sensor_msgs/msg/JointState"](
            header=sink.header(t_ns, "base_link"),
            name=["steer_fl", "steer_fr", "wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr"],
            position=np.zeros(6),
            velocity=np.array([0.0, 0.0, wheel, wheel, wheel, wheel]),
            effort=np.zeros(0),
        )
    if topic == "/vicon/twist":
        v = true_speed(t_s)
        twist = types["geometry_msgs/msg/Twist"](
            linear=sink.vector((v * math.cos(YAW_RAD), v * math.sin(YAW_RAD), 0.0)),
            angular=sink.vector((0, 0, 0)),
        )
        return types["geometry_msgs/msg/TwistStamped"](header=sink.header(t_ns, "world"), twist=twist)
    if topic == "/cmd_vel":
        return types["geometry_msgs/msg/Twist"](
            linear=sink.vector((SPEED_MPS, 0, 0)), angular=sink.vector((0, 0, 0))
        )
    if topic == "/tf":
        return sink.transform(t_ns, "world", "base_link", position(t_s), YAW_RAD)
    return sink.flag(t_s >= STUCK_S)


def write_rover_bag(
    path: Path,
    fmt: str,
    *,
    topics: tuple[str, ...] = tuple(TYPES),
    gap_s: tuple[float, float] | None = None,
    swapped: int | None = None,
    nan_at_s: float | None = None,
    duration_s: float = DURATION_S,
) -> Path:
    """Write the bag; ``gap_s`` drops ``/mocap/pose`` in that span, ``swapped`` exchanges the header
    stamps of that ``/mocap/pose`` message and the next (out-of-order stamps), ``nan_at_s`` puts a NaN
    into the ``/wheel/odom`` message at that time."""
    with open_bag(path, fmt) as sink:
        _write_messages(sink, topics, gap_s, swapped, nan_at_s, duration_s)
    return path


def _write_messages(sink: BagSink, topics, gap_s, swapped, nan_at_s, duration_s) -> None:
    messages = []
    for topic in topics:
        sink.add(topic, TYPES[topic])
        n = int(duration_s * RATES_HZ[topic])
        for k in range(n):
            t_s = k / RATES_HZ[topic]
            if topic == "/mocap/pose" and gap_s is not None and gap_s[0] <= t_s < gap_s[1]:
                continue
            stamp_s = t_s
            if topic == "/mocap/pose" and swapped is not None and k in (swapped, swapped + 1):
                stamp_s = (swapped + 1 - (k - swapped)) / RATES_HZ[topic]
            t_ns = START_NS + round(stamp_s * 1e9)
            msg = _message(sink, topic, t_ns, stamp_s)
            if topic == "/wheel/odom" and nan_at_s is not None and abs(t_s - nan_at_s) < 1e-9:
                msg.twist.twist.linear.x = math.nan
            messages.append((START_NS + round(t_s * 1e9), topic, msg))
    for bag_ns, topic, msg in sorted(messages, key=lambda m: m[0]):
        sink.write(topic, bag_ns, msg)


def write_rover_csv(path: Path, *, units: bool = True) -> Path:
    """The same drive as a motion-capture CSV: time in ms, position in mm, heading in degrees, wheel rpm."""
    rows = ["time,x,y,heading,fl,fr,rl,rr,stuck"]
    if units:
        rows = ["time [ms],x [mm],y [mm],heading [deg],fl [rpm],fr [rpm],rl [rpm],rr [rpm],stuck"]
    rpm = SPEED_MPS / RoverConfig().geometry.wheel_radius_m * 60.0 / (2.0 * math.pi)
    for k in range(int(DURATION_S * 100)):
        t_s = k / 100
        p = position(t_s) * 1000.0
        flag = int(t_s >= STUCK_S)
        rows.append(
            f"{t_s * 1000:.3f},{p[0]:.6f},{p[1]:.6f},{math.degrees(YAW_RAD)},{rpm},{rpm},{rpm},{rpm},{flag}"
        )
    path.write_text("\n".join(rows) + "\n")
    return path


def synthetic_rover_log():
    """A project log of the paper-like synthetic trace (no physics): driving, then entrapped."""
    trace = paper_like_trace(np.random.default_rng(0))
    n = trace["t"].size
    keys = ("v_assumed", "w_assumed", "v_measured", "w_measured", "v_true", "w_true", "entrapped_truth")
    metadata = LogMetadata(
        scenario="synthetic",
        seed=0,
        physics_rate_hz=200.0,
        sensor_rate_hz=100.0,
        control_rate_hz=10.0,
        criterion={"eps0_mps": 0.04},
    )
    return RoverLog(
        t=trace["t"] + 0.01,
        **{k: trace[k] for k in keys},
        wheel_speed=np.zeros((n, 4)),
        steer_angle=np.zeros((n, 2)),
        throttle=np.zeros(n),
        steer=np.zeros(n),
        measured_valid=np.ones(n, dtype=bool),
        position=np.zeros((n, 3)),
        yaw=np.zeros(n),
        metadata=metadata,
    )
