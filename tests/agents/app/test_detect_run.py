"""``detect run`` and ``record --format``: a simulated run as a bag, read back; user errors in one line."""

from __future__ import annotations

import json

import pytest

from agents.app.cli import main
from tests.agents.app.cli_errors import one_line_error
from tests.rescue_env.data.bags.bag_factory import synthetic_rover_log, write_rover_bag, write_rover_csv


@pytest.fixture(scope="module")
def foreign_bag(tmp_path_factory):
    return write_rover_bag(tmp_path_factory.mktemp("bags") / "rover.bag", "bag", duration_s=8.0)


@pytest.mark.parametrize("fmt, name", [("mcap", "run.mcap"), ("bag", "run.bag"), ("rosbag2", "run")])
def test_a_recorded_bag_runs_through_detect_run_with_no_source_options(tmp_path, capsys, fmt, name):
    bag = tmp_path / name
    argv = ["record", "--scenario", "flat", "--duration", "2", "--out", str(bag), "--format", fmt]
    assert main(argv) == 0
    assert f"log: {bag}" in capsys.readouterr().out
    assert main(["detect", "run", "--input", str(bag), "--out", str(tmp_path / "out"), "--no-figure"]) == 0
    out = capsys.readouterr().out
    assert "200 samples at 100 Hz" in out and "odom:/rover_0/wheel/odom" in out
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    # A recorded log carries the physical label, which detect run scores against by default.
    assert summary["metadata"]["scenario"] == "flat" and summary["label"] == "bool:/rover_0/truth/stuck"
    out_formal = tmp_path / "formal"
    assert (
        main(
            [
                "detect",
                "run",
                "--input",
                str(bag),
                "--out",
                str(out_formal),
                "--no-figure",
                "--label",
                "formal",
            ]
        )
        == 0
    )
    assert "label bool:/rover_0/truth/entrapped" in capsys.readouterr().out
    assert (tmp_path / "out" / "detections.csv").exists()


def test_a_foreign_bag_with_sources_and_a_label(tmp_path, capsys, foreign_bag):
    argv = ["detect", "run", "--input", str(foreign_bag), "--out", str(tmp_path / "out")]
    argv += ["--assumed", "joints:/joint_states", "--measured", "pose:/mocap/pose,cutoff_hz=4"]
    assert main([*argv, "--label", "bool:/stuck"]) == 0
    out = capsys.readouterr().out
    assert "1/1 events detected" in out and "figure:" in out


def test_a_csv_with_a_column_map(tmp_path, capsys):
    csv = write_rover_csv(tmp_path / "trial.csv", units=True)
    argv = ["detect", "run", "--input", str(csv), "--out", str(tmp_path / "out"), "--no-figure"]
    argv += ["--assumed", "joints", "--measured", "pose", "--column", "t=time", "--column", "yaw=heading"]
    argv += ["--column", "position_x=x", "--column", "position_y=y", "--column", "entrapped_truth=stuck"]
    argv += [f"--column=wheel_speed_{w}={w}" for w in ("fl", "fr", "rl", "rr")]
    assert main(argv) == 0
    assert "1/1 events detected" in capsys.readouterr().out


@pytest.mark.parametrize(
    "options, fragments",
    [
        (["--assumed", "odom:/odom", "--measured", "pose:/mocap/pose"], ["no topic '/odom'", "rover.bag"]),
        (
            ["--assumed", "odom:/stuck", "--measured", "pose:/mocap/pose"],
            ["topic /stuck is std_msgs/msg/Bool"],
        ),
        (["--assumed", "wheels:/joint_states", "--measured", "pose:/mocap/pose"], ["unknown kind 'wheels'"]),
        (["--assumed", "odom:/wheel/odom"], ["--measured is needed"]),
        (
            ["--assumed", "odom:/wheel/odom", "--measured", "tf:/tf", "--column", "t=x"],
            ["--column is for CSV"],
        ),
    ],
)
def test_source_mistakes_are_one_line_naming_the_topic(tmp_path, capsys, foreign_bag, options, fragments):
    argv = ["detect", "run", "--input", str(foreign_bag), "--out", str(tmp_path / "out"), *options]
    assert main(argv) == 2
    one_line_error(capsys, *fragments)
    assert not (tmp_path / "out" / "summary.json").exists()


def test_file_mistakes_are_one_line_naming_the_file(tmp_path, capsys):
    corrupt = tmp_path / "corrupt.mcap"
    corrupt.write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 64)
    assert main(["detect", "run", "--input", str(corrupt), "--out", str(tmp_path / "o")]) == 2
    one_line_error(capsys, str(corrupt), "not a readable ROS bag")
    missing = tmp_path / "missing.bag"
    assert main(["detect", "run", "--input", str(missing), "--out", str(tmp_path / "o")]) == 2
    one_line_error(capsys, str(missing))
    csv = write_rover_csv(tmp_path / "trial.csv", units=True)
    argv = ["detect", "run", "--input", str(csv), "--out", str(tmp_path / "o"), "--column", "speed=x"]
    assert main(argv) == 2
    one_line_error(capsys, "unknown column name 'speed'")
    text = csv.read_text().replace("0.000000,0.000000", "inf,0.000000", 1)
    csv.write_text(text)
    argv = ["detect", "run", "--input", str(csv), "--out", str(tmp_path / "o"), "--assumed", "joints"]
    argv += [
        "--measured",
        "pose",
        "--column",
        "position_x=x",
        "--column",
        "position_y=y",
        "--column",
        "t=time",
    ]
    argv += ["--column", "yaw=heading"] + [f"--column=wheel_speed_{w}={w}" for w in ("fl", "fr", "rl", "rr")]
    assert main(argv) == 2
    one_line_error(capsys, "column 'x' (position_x) is inf in data row 1", "finite")


@pytest.mark.parametrize(
    "out, fmt, fragment",
    [
        ("run.mcap", "npz", "names a bag, but --format is npz"),
        ("run.npz", "mcap", "a mcap file is named *.mcap"),
        ("run.mcap", "bag", "a bag file is named *.bag"),
        ("run.bag", "rosbag2", "a rosbag2 bag is a folder"),
    ],
)
def test_record_refuses_a_name_of_another_format(tmp_path, capsys, out, fmt, fragment):
    argv = [
        "record",
        "--scenario",
        "flat",
        "--duration",
        "0.5",
        "--out",
        str(tmp_path / out),
        "--format",
        fmt,
    ]
    assert main(argv) == 2
    one_line_error(capsys, fragment)
    assert not list(tmp_path.iterdir())


def test_an_npz_log_takes_its_own_label_only(tmp_path, capsys):
    npz = synthetic_rover_log().save_npz(tmp_path / "log.npz")
    argv = ["detect", "run", "--input", str(npz), "--out", str(tmp_path / "out"), "--label", "bool:/x"]
    assert main(argv) == 2
    one_line_error(capsys, "an npz log's label is formal (its entrapped_truth), physical (its stuck_truth)")
    assert main([*argv[:-1], "ranges:1-2", "--no-figure"]) == 0
    assert "label ranges:1-2" in capsys.readouterr().out
    # The synthetic log has the formal label only: it is the default, and physical is a clear error.
    assert main([*argv[:-1], "formal", "--no-figure"]) == 0
    assert "label npz:entrapped_truth" in capsys.readouterr().out
    assert main([*argv[:-1], "physical", "--no-figure"]) == 2
    one_line_error(capsys, "truth='physical' needs a 'stuck_truth' label")
