"""The mission as a bag: every rover's track, the true poses, the events, read back by ``detect run``."""

from __future__ import annotations

import json

import numpy as np
import pytest

from agents.app.cli import main
from agents.app.demo_bag import bag_format, write_demo_bag
from agents.scripted.episode import EpisodeRecord
from rescue_env.data.bags.detect import detect_run
from rescue_env.data.bags.reader import BagFile


def _record(steps: int = 200) -> EpisodeRecord:
    """Two rovers at 10 Hz: rover_1 drives, then sticks at 10 s, its wheels turning; rover_0 is done early."""
    record = EpisodeRecord(agents=("rover_0", "rover_1"), seed=0, scenario="high_centered", victim="rover_1")
    for k in range(steps):
        t = 0.1 * (k + 1)
        stuck = t >= 10.0
        record.t_s.append(t)
        x = 0.3 * min(t, 10.0)
        record.true_pose.append(np.array([[0.0, 1.0, 0.0], [x, 0.0, 0.0]]))
        est = np.array([[0.0, 1.0, 0.0], [x, 0.0, 0.0]])
        if k >= 150:
            est[0] = np.nan  # rover_0 no longer observed
        record.est_pose.append(est)
        record.odom_twist.append(np.array([[0.0, 0.0, 0.0], [0.3, 0.0, 0.0]]))
        record.meas_twist.append(np.array([[0.0, 0.0, 0.0], [0.0 if stuck else 0.3, 0.0, 0.0]]))
        p = 0.9 if t >= 11.0 else 0.01
        record.p.append(np.array([[0.01, 0.99, 0.01], [p, p, p * p]]))
        record.alarm.append(np.array([False, t >= 11.5]))
        record.truth.append(np.array([False, stuck]))
        record.phase.append(("exploring", "stuck" if stuck else "exploring"))
    record.events.append({"t": 10.0, "agent": "rover_1", "event": "entrapped", "source": "env"})
    record.events.append({"t": 11.5, "agent": "rover_1", "event": "sos_sent", "source": "team"})
    return record


def test_bag_format_follows_the_name():
    assert [bag_format(p) for p in ("a.mcap", "a.bag", "a", "out/run_ros2")] == [
        "mcap",
        "bag",
        "rosbag2",
        "rosbag2",
    ]


@pytest.mark.parametrize("name", ["mission.mcap", "mission.bag", "mission"])
def test_the_mission_bag_holds_every_rover_and_reads_back(tmp_path, name):
    path = write_demo_bag(_record(), tmp_path / name, 10.0, {"scenario": "high_centered", "seed": 0})
    with BagFile(path) as bag:
        topics = bag.topics()
        events = bag.strings("/mission/events")
        phases = bag.strings("/rover_1/mission/phase")
    assert topics["/rover_1/wheel/odom"] == ("nav_msgs/msg/Odometry", 200)
    assert topics["/rover_0/wheel/odom"][1] == 150  # steps without an observation are left out
    assert topics["/tf"] == ("tf2_msgs/msg/TFMessage", 200)
    assert events == ["rover_1: entrapped", "rover_1: sos_sent"] and phases == ["exploring", "stuck"]
    summary, inp, det = detect_run(path, tmp_path / "out", figure=False)
    assert summary["rover"] == "rover_0" and summary["rate_hz"] == 10.0  # no victim named: the first
    victim = detect_run(
        path,
        tmp_path / "victim",
        assumed="odom:/rover_1/wheel/odom",
        measured="tf:/tf,child=rover_1/base_link",
        label="bool:/rover_1/truth/entrapped",
        figure=False,
    )[0]
    assert victim["evaluation"]["n_detected"] == 1 and victim["metadata"]["scenario"] == "high_centered"


def test_demo_bag_writes_the_mission_and_detect_run_reads_it(tmp_path, capsys):
    bag = tmp_path / "mission.mcap"
    argv = ["demo", "--no-video", "--max-cycles", "30", "--out", str(tmp_path / "demo"), "--bag", str(bag)]
    assert main(argv) == 1  # 3 s of mission: nothing was rescued
    summary = json.loads((tmp_path / "demo" / "summary.json").read_text())
    assert summary["outputs"]["bag"] == str(bag)
    with BagFile(bag) as bag_file:
        topics = bag_file.topics()
    for rover in ("rover_0", "rover_1"):
        assert topics[f"/{rover}/detector/posteriors"][1] == 31  # steps 0, 1, ..., 30
    capsys.readouterr()
    assert main(["detect", "run", "--input", str(bag), "--out", str(tmp_path / "out"), "--no-figure"]) == 0
    assert "at 10 Hz" in capsys.readouterr().out


def test_detect_run_picks_the_victim_of_a_mission_bag_or_the_rover_asked_for(tmp_path):
    description = {"scenario": "high_centered", "victim": "rover_1"}
    path = write_demo_bag(_record(), tmp_path / "mission.mcap", 10.0, description)
    summary = detect_run(path, tmp_path / "victim", figure=False)[0]
    assert (
        summary["rover"] == "rover_1"
        and summary["sources"]["assumed"]["source"] == "odom:/rover_1/wheel/odom"
    )
    assert summary["evaluation"]["n_events"] == 1
    assert detect_run(path, tmp_path / "other", rover="rover_0", figure=False)[0]["rover"] == "rover_0"
    with pytest.raises(ValueError, match=r"no rover 'rover_9' \(rovers: rover_0, rover_1\)"):
        detect_run(path, tmp_path / "x", rover="rover_9", figure=False)


def test_a_mission_bag_carries_the_physical_label_and_detect_run_scores_against_it(tmp_path):
    record = _record()
    # The physical label holds from 10.3 s (the body has stopped for the window) to the end.
    record.stuck = [np.array([False, t >= 10.3]) for t in record.t_s]
    path = write_demo_bag(record, tmp_path / "mission.mcap", 10.0, {"victim": "rover_1"})
    with BagFile(path) as bag:
        assert bag.topics()["/rover_1/truth/stuck"] == ("std_msgs/msg/Bool", 200)
    physical = detect_run(path, tmp_path / "physical", figure=False)
    assert physical[0]["label"] == "bool:/rover_1/truth/stuck"
    np.testing.assert_array_equal(physical[1].label == 1, np.asarray(record.t_s) >= 10.3)
    formal = detect_run(path, tmp_path / "formal", label="formal", figure=False)[0]
    assert formal["label"] == "bool:/rover_1/truth/entrapped"
    # A record without the physical label writes no such topic, and the formal label is the default.
    plain = write_demo_bag(_record(), tmp_path / "plain.mcap", 10.0, {"victim": "rover_1"})
    with BagFile(plain) as bag:
        assert "/rover_1/truth/stuck" not in bag.topics()
    assert detect_run(plain, tmp_path / "plain", figure=False)[0]["label"] == "bool:/rover_1/truth/entrapped"
    with pytest.raises(ValueError, match="no physical label topic"):
        detect_run(plain, tmp_path / "none", label="physical", figure=False)
