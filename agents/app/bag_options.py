"""The options of ``rover-rescue detect run`` and of the bag output of ``record``.

Kept out of :mod:`agents.app.cli` so the SOURCE syntax's help text lives next
to the options that take it; :mod:`agents.app.cli` calls these builders.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

DETECT_RUN_DESCRIPTION = """\
Run the entrapment detector on a rover log and write DIR/detections.csv, DIR/summary.json and
DIR/detections.png (the paper-style figure), with the detector's metrics when the log has a label.

inputs: a ROS 1 bag (.bag), a ROS 2 bag folder (sqlite3 or MCAP storage) or its .db3/.mcap file,
an .mcap file, a CSV, or the project's .npz log. A log rover-rescue wrote (record, --format ...)
needs no source options.

SOURCE (--assumed, --measured), in a bag KIND:TOPIC[,KEY=VALUE...]:
  odom:TOPIC      nav_msgs/msg/Odometry, its twist (body frame: child_frame_id)
  twist:TOPIC     geometry_msgs/msg/TwistStamped, Twist or TwistWithCovarianceStamped
  joints:TOPIC    sensor_msgs/msg/JointState wheel speeds through the rover's forward kinematics
  pose:TOPIC      geometry_msgs/msg/PoseStamped, PoseWithCovarianceStamped, TransformStamped or
                  nav_msgs/msg/Odometry's pose (motion capture), differentiated and low-passed
  tf:TOPIC        tf2_msgs/msg/TFMessage, the transforms to child=FRAME (default base_link)
keys: clock=header|bag (stamps: header, the default, or bag receive time);
  frame=body|world (odom, twist; world is rotated into the body frame with the odometry's own
  orientation, or for twist with orientation=TOPIC); wheels=FL|FR|RL|RR, steer=FL|FR or
  steer=none, radius_m=, wheelbase_m=, track_m= (joints; default the simulated rover's);
  cutoff_hz= (pose, tf; default 5).
In a CSV a SOURCE is KIND[,KEY=VALUE...] with KIND twist (default; columns v_assumed_x..w_assumed_z
or v_measured_*), joints (wheel_speed_fl..rr, steer_angle_fl, _fr) or pose (position_x, _y[, _z],
orientation_x.._w or yaw); --column maps them to the file's columns and units.

examples:
  rover-rescue detect run --input run.mcap --out out/run
  rover-rescue detect run --input rover.bag --out out/rover --assumed odom:/wheel/odom \\
      --measured pose:/vicon/rover/pose,cutoff_hz=4 --label ranges:12-30
  rover-rescue detect run --input trial.csv --out out/trial --assumed joints --measured pose \\
      --column t=time:ms --column wheel_speed_fl=fl_rpm:rpm ... --column yaw=heading:deg"""


def add_detect_run_parser(detect, lazy: Callable[[str], Callable[[argparse.Namespace], int | None]]) -> None:
    """``detect run`` on the ``detect`` subparsers; ``lazy`` turns ``module:function`` into the handler."""
    run = detect.add_parser(
        "run",
        help="run the detector on a rover log (ROS bag, MCAP, CSV, npz)",
        description=DETECT_RUN_DESCRIPTION,
    )
    run.add_argument("--input", required=True, metavar="FILE", help="the log (file or ROS 2 bag folder)")
    run.add_argument("--out", required=True, metavar="DIR", help="output folder")
    run.add_argument(
        "--assumed", default=None, metavar="SOURCE", help="the wheel odometry's velocity (see above)"
    )
    run.add_argument(
        "--measured", default=None, metavar="SOURCE", help="the independent velocity (see above)"
    )
    run.add_argument(
        "--label",
        default=None,
        metavar="LABEL",
        help="ground truth: bool:TOPIC (std_msgs/msg/Bool), ranges:A-B[;C-D...] (seconds after the first "
        "sample), none, or for logs rover-rescue wrote formal (entrapped_truth, the formal criterion) or "
        "physical (stuck_truth, from the contacts) (default: the log's own: physical where it has it, "
        "else formal; a CSV's stuck_truth, else entrapped_truth column)",
    )
    run.add_argument(
        "--rover",
        default=None,
        help="the rover of a bag rover-rescue wrote (default: the mission's victim, else the first)",
    )
    run.add_argument(
        "--column",
        action="append",
        default=[],
        metavar="NAME=COL[:UNIT]",
        help="CSV: read NAME (t, v_assumed_x, wheel_speed_fl, position_x, yaw, entrapped_truth, ...) "
        "from column COL, in UNIT (s ms us ns, m cm mm, rad deg, m/s cm/s mm/s km/h, rad/s deg/s rpm); "
        "repeatable (default: none, the canonical names)",
    )
    run.add_argument(
        "--rate-hz",
        type=_positive,
        default=None,
        help="the detector's rate, every source resampled to it (default: the log's, else 100)",
    )
    run.add_argument(
        "--max-gap",
        type=_positive,
        default=0.25,
        help="seconds between samples beyond which a source has a gap: the detector skips it, flagged in_gap",
    )
    run.add_argument(
        "--model", choices=["sim", "paper", "authors"], default="sim", help="the detector's model"
    )
    run.add_argument("--recursion", choices=["hmm", "paper"], default="hmm", help="the detector's recursion")
    run.add_argument("--threshold", type=_positive, default=0.5, help="P(entrapped) the alarm needs")
    run.add_argument("--hold", type=_non_negative, default=0.5, help="seconds above the threshold to raise")
    run.add_argument("--release-hold", type=_non_negative, default=0.5, help="seconds moving to release")
    run.add_argument("--no-figure", action="store_true", help="skip the figure")
    run.set_defaults(func=lazy("rescue_env.data.bags.detect:cli_detect_run"))


def add_record_format_option(record) -> None:
    """``record --format npz|mcap|rosbag2|bag``."""
    record.add_argument(
        "--format",
        choices=["npz", "mcap", "rosbag2", "bag"],
        default="npz",
        help="npz: the project's log; mcap: one .mcap file (Foxglove); rosbag2: a ROS 2 bag folder "
        "(sqlite3); bag: a ROS 1 bag. Bags hold standard messages (topics: the README's Your own logs, "
        "rescue_env.data.bags.writer) with the detector's posteriors and alarm",
    )


def add_demo_bag_option(demo) -> None:
    """``demo --bag FILE``."""
    demo.add_argument(
        "--bag",
        default=None,
        metavar="FILE",
        help="also write the mission as a ROS bag: FILE.mcap (MCAP), FILE.bag (ROS 1) or a folder (ROS 2); "
        "every rover's odometry, detector and phase, the true poses on /tf, the mission's events",
    )


def _number(text: str, low_open: bool) -> float:
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not (value == value and abs(value) != float("inf")) or value < 0 or (low_open and value == 0):
        raise argparse.ArgumentTypeError(
            f"must be a {'positive' if low_open else 'non-negative'} number, got {text!r}"
        )
    return value


def _positive(text: str) -> float:
    return _number(text, low_open=True)


def _non_negative(text: str) -> float:
    return _number(text, low_open=False)
