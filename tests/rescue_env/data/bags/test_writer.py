"""Simulated runs as bags: the topics and types, atomic replacement, and the round trip through detect run."""

from __future__ import annotations

import json

import numpy as np
import pytest

from rescue_env.data.bags.detect import detect_run, log_detections, save_log_bag
from rescue_env.data.bags.reader import BagFile
from rescue_env.data.bags.writer import METADATA_TOPIC, write_log_bag
from rescue_env.data.recording import RecordingConfig, record

FORMATS = {"bag": "run.bag", "rosbag2": "run_ros2", "mcap": "run.mcap"}
EXPECTED_TYPES = {
    "/rover_0/wheel/odom": "nav_msgs/msg/Odometry",
    "/rover_0/reference/odom": "nav_msgs/msg/Odometry",
    "/rover_0/ground_truth/odom": "nav_msgs/msg/Odometry",
    "/rover_0/joint_states": "sensor_msgs/msg/JointState",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/rover_0/truth/entrapped": "std_msgs/msg/Bool",
    "/rover_0/detector/posteriors": "std_msgs/msg/Float64MultiArray",
    "/rover_0/detector/alarm": "std_msgs/msg/Bool",
    "/rover_0/detector/status": "std_msgs/msg/String",
    "/mission/events": "std_msgs/msg/String",
    METADATA_TOPIC: "std_msgs/msg/String",
}


@pytest.fixture(scope="module")
def physics_log():
    """Ten seconds of the high-centred scenario from physics (fast preset): it drives, then sticks."""
    return record("high_centered", 0, 10.0, config=RecordingConfig.fast())


@pytest.mark.parametrize("fmt", list(FORMATS))
def test_a_simulated_run_reads_back_with_the_same_posteriors_as_its_npz(tmp_path, physics_log, fmt):
    npz = physics_log.save_npz(tmp_path / "run.npz")
    bag = save_log_bag(physics_log, tmp_path / FORMATS[fmt], fmt)
    _, npz_input, from_npz = detect_run(npz, tmp_path / "npz", figure=False)
    summary, bag_input, from_bag = detect_run(bag, tmp_path / "bag", figure=False)
    np.testing.assert_allclose(bag_input.t_s, physics_log.t, rtol=0, atol=1e-9)
    for key in ("p_diverged", "p_stationary", "p_entrapped"):
        np.testing.assert_allclose(getattr(from_bag, key), getattr(from_npz, key), rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(from_bag.alarm, from_npz.alarm)
    np.testing.assert_array_equal(bag_input.label, npz_input.label)
    assert summary["sources"]["assumed"]["source"] == "odom:/rover_0/wheel/odom"
    assert summary["metadata"]["scenario"] == "high_centered" and summary["rate_hz"] == 100.0
    assert from_npz.alarm.any() and summary["evaluation"]["n_events"] >= 1


@pytest.mark.parametrize("fmt", list(FORMATS))
def test_the_bag_holds_standard_messages_on_the_documented_topics(tmp_path, synthetic_log, fmt):
    path = save_log_bag(synthetic_log, tmp_path / FORMATS[fmt], fmt)
    assert path.is_dir() == (fmt == "rosbag2")
    with BagFile(path) as bag:
        topics = bag.topics()
        (metadata,) = bag.strings(METADATA_TOPIC)
        events = bag.strings("/mission/events")
    assert {name: kind for name, (kind, _) in topics.items() if name in EXPECTED_TYPES} == EXPECTED_TYPES
    n = synthetic_log.n_samples
    assert topics["/rover_0/wheel/odom"][1] == topics["/tf"][1] == topics["/rover_0/detector/alarm"][1] == n
    data = json.loads(metadata)
    assert data["rovers"]["rover_0"]["measured"] == "odom:/rover_0/reference/odom"
    assert data["log_metadata"]["scenario"] == "synthetic"
    assert events[0] == "rover_0: sos"
    raised = log_detections(synthetic_log).alarm
    assert len(events) == int(np.count_nonzero(np.diff(np.concatenate([[False], raised]).astype(int))))


def test_the_written_posteriors_are_the_detectors(tmp_path, synthetic_log):
    path = save_log_bag(synthetic_log, tmp_path / "run.mcap", "mcap")
    inp = detect_run(path, tmp_path / "out", measured="tf:/tf,child=rover_0/base_link", figure=False)[1]
    assert inp.report["sources"]["measured"]["message_type"] == "tf2_msgs/msg/TFMessage"
    with BagFile(path) as bag:
        posteriors = [m for m in bag.messages(["/rover_0/detector/posteriors"])]
    written = np.array([msg.data for _, _, msg in posteriors])
    expected = log_detections(synthetic_log)
    np.testing.assert_array_equal(written[:, 2], expected.p_entrapped)
    np.testing.assert_array_equal(written[:, 0], expected.p_diverged)


def test_an_existing_bag_is_replaced_whole_and_a_bad_format_is_refused(tmp_path, synthetic_log):
    folder = tmp_path / "run_ros2"
    write_log_bag(synthetic_log, folder, "rosbag2")
    (folder / "stale.txt").write_text("from before")
    write_log_bag(synthetic_log, folder, "rosbag2")
    assert sorted(p.name for p in folder.iterdir()) == ["metadata.yaml", "run_ros2.db3"]
    write_log_bag(synthetic_log, tmp_path / "run.bag", "bag")
    write_log_bag(synthetic_log, tmp_path / "run.bag", "bag")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.bag", "run_ros2"]  # no partial files left
    with pytest.raises(ValueError, match="bag format must be one of bag, rosbag2, mcap"):
        write_log_bag(synthetic_log, tmp_path / "run.x", "x")


def test_the_physical_label_has_its_own_topic_and_scores_a_run(tmp_path, physics_log):
    assert physics_log.stuck_truth is not None and physics_log.stuck_truth.any()
    path = save_log_bag(physics_log, tmp_path / "run.mcap", "mcap")
    with BagFile(path) as bag:
        assert bag.topics()["/rover_0/truth/stuck"] == ("std_msgs/msg/Bool", physics_log.n_samples)
        stuck = np.array([msg.data for _, _, msg in bag.messages(["/rover_0/truth/stuck"])])
    np.testing.assert_array_equal(stuck, physics_log.stuck_truth)
    inp = detect_run(path, tmp_path / "out", label="bool:/rover_0/truth/stuck", figure=False)[1]
    np.testing.assert_array_equal(inp.label == 1, physics_log.stuck_truth)
