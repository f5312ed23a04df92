"""Bags in: ROS 1, ROS 2 sqlite3 and MCAP, every source kind, gaps, rate mismatches, and named errors."""

from __future__ import annotations

import numpy as np
import pytest

from rescue_env.data.bags.inputs import load_input
from rescue_env.data.bags.reader import BagFile
from tests.rescue_env.data.bags.bag_factory import (
    DURATION_S,
    RATES_HZ,
    SPEED_MPS,
    STUCK_S,
    write_rover_bag,
)

SOURCE_PAIRS = [
    ("odom:/wheel/odom", "pose:/mocap/pose"),
    ("joints:/joint_states", "twist:/vicon/twist,frame=world,orientation=/mocap/pose"),
    ("twist:/cmd_vel", "tf:/tf"),
]


def test_the_bag_lists_its_topics_with_types_and_counts(rover_bag):
    with BagFile(rover_bag) as bag:
        topics = bag.topics()
    assert topics["/wheel/odom"] == ("nav_msgs/msg/Odometry", int(DURATION_S * RATES_HZ["/wheel/odom"]))
    assert topics["/tf"][0] == "tf2_msgs/msg/TFMessage"


@pytest.mark.parametrize("assumed, measured", SOURCE_PAIRS)
def test_every_kind_gives_body_twists_on_the_detector_grid(rover_bag, assumed, measured):
    inp = load_input(rover_bag, assumed=assumed, measured=measured, label="bool:/stuck")
    assert inp.interval_s == 0.01 and np.all(np.diff(inp.elapsed_s) > 0)
    moving = (inp.elapsed_s > 1.0) & (inp.elapsed_s < STUCK_S - 0.5) & ~inp.in_gap
    stuck = inp.elapsed_s > STUCK_S + 0.5
    # The wheels say 0.3 m/s forward throughout; the reference says so until the rover sticks.
    np.testing.assert_allclose(inp.v_assumed[:, 0], SPEED_MPS, rtol=1e-9)
    np.testing.assert_allclose(inp.v_measured[moving], [[SPEED_MPS, 0, 0]] * int(moving.sum()), atol=1e-6)
    np.testing.assert_allclose(inp.v_measured[stuck], 0.0, atol=1e-6)
    assert inp.label is not None and inp.label[stuck].all() and not inp.label[moving].any()
    frames = {role: inp.report["sources"][role]["frame"] for role in ("assumed", "measured")}
    assert all(frame.startswith(("body", "world")) for frame in frames.values())


def test_gaps_and_out_of_order_stamps_are_reported(rover_bag):
    inp = load_input(rover_bag, assumed="odom:/wheel/odom", measured="pose:/mocap/pose")
    pose = next(s for s in inp.report["streams"] if s["source"] == "pose:/mocap/pose")
    assert (
        pose["n_gaps"] == 1
        and pose["out_of_order"] == 1
        and pose["longest_gap_s"] == pytest.approx(0.6 + 1 / 120)
    )
    assert pose["rate_hz"] == pytest.approx(RATES_HZ["/mocap/pose"])
    odom = next(s for s in inp.report["streams"] if s["source"] == "odom:/wheel/odom")
    assert odom["rate_hz"] == pytest.approx(50.0) and odom["n_gaps"] == 0
    assert inp.report["grid_samples_in_gaps"] == int(inp.in_gap.sum()) == 60


def test_the_bag_clock_can_replace_header_stamps(rover_bag):
    inp = load_input(rover_bag, assumed="odom:/wheel/odom,clock=bag", measured="pose:/mocap/pose,clock=bag")
    pose = next(s for s in inp.report["streams"] if s["source"].startswith("pose"))
    assert pose["clock"] == "bag" and pose["out_of_order"] == 0  # the bag's receive times are in order


def test_a_missing_topic_is_an_error_naming_the_topic_and_listing_the_others(rover_bag):
    with pytest.raises(
        ValueError, match=r"no topic '/odom' \(for --assumed\); topics: .*/wheel/odom \(nav_msgs"
    ):
        load_input(rover_bag, assumed="odom:/odom", measured="pose:/mocap/pose")


def test_a_wrong_message_type_is_an_error_naming_the_topic_and_the_types(rover_bag):
    with pytest.raises(
        ValueError, match=r"topic /mocap/pose is geometry_msgs/msg/PoseStamped, but --assumed reads"
    ):
        load_input(rover_bag, assumed="odom:/mocap/pose", measured="pose:/mocap/pose")
    with pytest.raises(ValueError, match=r"topic /stuck is std_msgs/msg/Bool, but --measured reads"):
        load_input(rover_bag, assumed="odom:/wheel/odom", measured="twist:/stuck")


def test_a_foreign_bag_needs_its_sources(rover_bag):
    with pytest.raises(ValueError, match=r"not written by rover-rescue, so --assumed is needed.*topics:"):
        load_input(rover_bag)


def test_a_joint_that_is_not_there_is_named(rover_bag):
    with pytest.raises(ValueError, match=r"/joint_states.*no joint 'left_wheel'"):
        load_input(
            rover_bag, assumed="joints:/joint_states,wheels=left_wheel|b|c|d", measured="pose:/mocap/pose"
        )


def test_a_tf_source_without_its_child_frame_is_an_error(rover_bag):
    with pytest.raises(ValueError, match=r"/tf.*no messages with child frame 'chassis'"):
        load_input(rover_bag, assumed="odom:/wheel/odom", measured="tf:/tf,child=chassis")


@pytest.mark.parametrize("fmt, name", [("bag", "n.bag"), ("mcap", "n.mcap"), ("rosbag2", "n")])
def test_a_non_finite_field_is_an_error_naming_topic_field_and_stamp(tmp_path, fmt, name):
    path = write_rover_bag(
        tmp_path / name, fmt, topics=("/wheel/odom", "/mocap/pose"), nan_at_s=1.0, duration_s=2.0
    )
    with pytest.raises(ValueError, match=r"topic /wheel/odom .*vx is nan in message 50 .*must be finite"):
        load_input(path, assumed="odom:/wheel/odom", measured="pose:/mocap/pose")


@pytest.mark.parametrize("name", ["empty.bag", "junk.bag", "junk.mcap", "junk.db3"])
def test_empty_corrupt_and_foreign_files_are_named(tmp_path, name):
    path = tmp_path / name
    path.write_bytes(b"" if name.startswith("empty") else b"this is not a bag at all\n" * 20)
    with pytest.raises(ValueError, match=rf"{name}: not a readable ROS bag or MCAP file"):
        load_input(path, assumed="odom:/o", measured="pose:/p")


def test_a_folder_that_is_not_a_bag_is_named(tmp_path):
    (tmp_path / "notes.txt").write_text("hello")
    with pytest.raises(ValueError, match="not a readable ROS bag"):
        load_input(tmp_path, assumed="odom:/o", measured="pose:/p")


def test_a_missing_file_and_an_unknown_format_are_errors(tmp_path):
    with pytest.raises(FileNotFoundError):
        load_input(tmp_path / "nope.bag")
    other = tmp_path / "log.txt"
    other.write_text("x")
    with pytest.raises(ValueError, match="unknown log format '.txt'"):
        load_input(other)


def test_a_ros2_folder_with_mcap_storage_reads_like_the_others(tmp_path):
    from rescue_env.data.bags.writer import BagSink

    folder = tmp_path / "ros2_mcap"
    sink = BagSink(folder, "mcap")  # a ROS 2 bag folder: metadata.yaml beside ros2_mcap.mcap
    sink.add("/odom", "nav_msgs/msg/Odometry")
    for k in range(300):
        t = 10**9 + k * 10**7
        sink.write(
            "/odom",
            t,
            sink.odometry(t, "odom", "base_link", sink.pose((0, 0, 0), 0.0), (0.2, 0, 0), (0, 0, 0)),
        )
    sink.close()
    assert sorted(p.name for p in folder.iterdir()) == ["metadata.yaml", "ros2_mcap.mcap"]
    inp = load_input(folder, assumed="odom:/odom", measured="odom:/odom")
    assert inp.report["format"] == "ROS 2 bag folder" and inp.t_s.size == 300
    np.testing.assert_array_equal(inp.v_measured[:, 0], 0.2)
