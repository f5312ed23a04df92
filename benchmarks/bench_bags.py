"""Read throughput of ``rover-rescue detect run`` on a 100k-message bag, in each format.

The bag holds two topics of 50,000 messages each, 1000 s of a rover at 50 Hz:
``/wheel/odom`` (``nav_msgs/msg/Odometry``) and ``/mocap/pose``
(``geometry_msgs/msg/PoseStamped``). For each format (ROS 1 ``.bag``, ROS 2
sqlite3 folder, ``.mcap``) it times, best of ``--repeats``:

- *read*: :meth:`rescue_env.data.bags.reader.BagFile.read` of both sources (open, decode
  every message, extract the fields), in messages per second;
- *detect run*: the whole :func:`rescue_env.data.bags.detect.detect_run` without the figure
  (read, align to 100 Hz, differentiate and low-pass the pose, the detector, the CSV and JSON).

    python benchmarks/bench_bags.py [--messages 100000] [--repeats 3]
"""

from __future__ import annotations

import argparse
import math
import platform
import tempfile
import time
from pathlib import Path

from rescue_env.data.bags.detect import detect_run
from rescue_env.data.bags.reader import BagFile
from rescue_env.data.bags.sources import SourceSpec
from rescue_env.data.bags.writer import BagSink, open_bag

FORMATS = {"bag": "bench.bag", "rosbag2": "bench_ros2", "mcap": "bench.mcap"}
RATE_HZ = 50.0
START_NS = 1_700_000_000 * 10**9


def write_bench_bag(path: Path, fmt: str, messages: int) -> None:
    """``messages`` messages, half on each topic, a rover driving a 20 m circle at 0.3 m/s."""
    with open_bag(path, fmt) as sink:
        sink.add("/wheel/odom", "nav_msgs/msg/Odometry")
        sink.add("/mocap/pose", "geometry_msgs/msg/PoseStamped")
        _write(sink, messages // 2)


def _write(sink: BagSink, n: int) -> None:
    pose_type = sink.types["geometry_msgs/msg/PoseStamped"]
    rate = 0.3 / 20.0
    for k in range(n):
        t_ns = START_NS + round(k / RATE_HZ * 1e9)
        heading = rate * k / RATE_HZ
        xyz = (20.0 * math.sin(heading), 20.0 * (1 - math.cos(heading)), 0.0)
        origin = sink.pose((0.0, 0.0, 0.0), 0.0)
        sink.write(
            "/wheel/odom", t_ns, sink.odometry(t_ns, "odom", "base_link", origin, (0.3, 0, 0), (0, 0, rate))
        )
        sink.write(
            "/mocap/pose", t_ns, pose_type(header=sink.header(t_ns, "world"), pose=sink.pose(xyz, heading))
        )


def _best(repeats: int, run) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--messages", type=int, default=100_000)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    specs = [
        (SourceSpec.parse("odom:/wheel/odom", "--assumed"), "--assumed"),
        (SourceSpec.parse("pose:/mocap/pose", "--measured"), "--measured"),
    ]
    print(f"{platform.processor() or platform.machine()}, Python {platform.python_version()}")
    print(f"{'format':<9}{'messages':>10}{'write s':>9}{'read s':>8}{'read msg/s':>12}{'detect run s':>14}")
    with tempfile.TemporaryDirectory() as folder:
        for fmt, name in FORMATS.items():
            path = Path(folder) / name
            start = time.perf_counter()
            write_bench_bag(path, fmt, args.messages)
            written = time.perf_counter() - start
            with BagFile(path) as bag:
                count = bag.message_count

            def read(path: Path = path) -> None:
                with BagFile(path) as bag:
                    bag.read(specs)

            def run(path: Path = path) -> None:
                detect_run(
                    path,
                    Path(folder) / "out",
                    assumed="odom:/wheel/odom",
                    measured="pose:/mocap/pose",
                    figure=False,
                )

            read_s = _best(args.repeats, read)
            run_s = _best(args.repeats, run)
            print(f"{fmt:<9}{count:>10,}{written:>9.1f}{read_s:>8.2f}{count / read_s:>12,.0f}{run_s:>14.2f}")


if __name__ == "__main__":
    main()
