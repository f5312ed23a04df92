"""The rescue example runs end to end with a tiny budget."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_rescue_demo_example_runs():
    result = subprocess.run(
        [
            sys.executable,
            str(ROOT / "examples" / "rescue_demo.py"),
            "--max-cycles",
            "160",
            "--fidelity",
            "fast",
        ],
        capture_output=True,
        text=True,
        timeout=180,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    # PyBullet prints its build time and argv[0] on stdout first.
    lines = result.stdout.splitlines()
    lines = lines[next(i for i, line in enumerate(lines) if line.startswith("high_centered, seed 0")) :]
    assert lines[0].startswith("high_centered, seed 0: victim rover_1, hazard at (-1.28, 2.50) m")
    # The victim reaches the ridge in 16 s and gets stuck on it; the run stops at 16 s.
    assert any("rover_1  entrapped" in line for line in lines)
    assert lines[-1].startswith("no success at t = 16.0 s")
