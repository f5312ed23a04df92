"""``rover-rescue demo``: every output written, ``--json`` prints JSON only, the ``--rescuer`` seam."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from agents.app.cli import main
from agents.app.demo import rescuer_factory, run_demo

ROOT = Path(__file__).resolve().parents[3]
SUMMARY_KEYS = {"success", "detection_delay_s", "time_to_free_s", "events", "detector", "scenario"}


def test_demo_with_tiny_settings_writes_every_output(tmp_path, capsys):
    code = main(
        ["demo", "--seed", "1", "--scenario", "jiggling", "--max-cycles", "30", "--out", str(tmp_path)]
    )
    printed = capsys.readouterr().out
    assert code == 1  # 3 s of mission: nothing was rescued
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert SUMMARY_KEYS <= set(summary)
    assert summary["success"] is False and summary["sim_time_s"] == 3.0
    # The victim has not reached its hazard yet: the time limit names that stage.
    assert summary["failure_reason"].startswith("victim_not_entrapped: max_cycles reached with rover_1")
    assert summary["scenario"]["kind"] == "jiggling" and summary["scenario"]["seed"] == 1
    assert summary["detector"]["name"] and summary["rescuer_policy"] == "scripted"
    video = tmp_path / summary["outputs"]["video"]
    assert video.stat().st_size > 1000 and summary["outputs"]["video_frames"] == 31  # steps 0, 1, ..., 30
    assert summary["outputs"]["video_size_px"] == [1280, 720] and summary["outputs"]["video_fps"] == 20.0
    assert (tmp_path / summary["outputs"]["video_preview"]).read_bytes()[:6] == b"GIF89a"
    for name in ("detector.png", "trajectories.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    assert summary["outputs"]["detector_alarm_figure"] is None  # no alarm in 3 s
    assert "timeline" in printed and "FAILURE" in printed and "summary.json" in printed
    assert "_wall_s" not in summary


def test_demo_json_prints_the_summary_and_nothing_else(tmp_path):
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "agents.app.cli",
            "demo",
            "--json",
            "--no-video",
            "--max-cycles",
            "10",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        timeout=180,
        check=False,
        cwd=ROOT,
    )
    assert result.returncode == 1, result.stderr
    summary = json.loads(result.stdout)  # PyBullet's own prints went to stderr
    assert summary == json.loads((tmp_path / "summary.json").read_text())
    assert summary["outputs"]["video"] is None and not list(tmp_path.glob("rescue.*"))


def test_rescuer_seam(monkeypatch):
    assert rescuer_factory("scripted") is None
    with pytest.raises(ValueError, match="--rescuer"):
        rescuer_factory("")
    # Without agents/learned.py, learned and path values say what is missing.
    monkeypatch.setitem(sys.modules, "agents.learned", None)
    with pytest.raises(ValueError, match="agents/learned.py"):
        rescuer_factory("learned")
    with pytest.raises(ValueError, match="seed"):
        run_demo(seed=-1)


@pytest.mark.slow
def test_demo_shows_a_whole_rescue(tmp_path):
    summary = run_demo(seed=0, out=tmp_path, progress=False, fidelity="fast")
    assert summary["success"], summary["failure_reason"]
    kinds = [e["event"] for e in summary["events"]]
    for event in (
        "sos_sent",
        "sos_received",
        "docked",
        "latched",
        "towing",
        "freed",
        "released",
        "resumed",
        "done",
    ):
        assert event in kinds, event
    assert summary["detection_delay_s"] is not None and summary["time_to_free_s"] > 0
    assert summary["outputs"]["video_frames"] > 100
    assert (tmp_path / summary["outputs"]["detector_alarm_figure"]).stat().st_size > 1000
