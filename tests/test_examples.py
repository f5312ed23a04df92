"""Each example runs end to end with a tiny budget."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_detector_replay_example_runs(tmp_path):
    result = subprocess.run(
        [
            sys.executable,
            str(ROOT / "examples" / "detector_replay.py"),
            "--out",
            str(tmp_path),
            "--seed",
            "1",
        ],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    lines = {line.split()[0]: line for line in result.stdout.splitlines() if line.strip()}
    assert "never" in lines["literal"]
    assert "never" not in lines["HMM"]
    figure = tmp_path / "detector_replay.png"
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
