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
            "200",
            "--fidelity",
            "fast",
        ],
        capture_output=True,
        text=True,
        timeout=180,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    # Start at the report, whatever a library may print before it.
    lines = result.stdout.splitlines()
    lines = lines[next(i for i, line in enumerate(lines) if line.startswith("high_centered, seed 0")) :]
    assert lines[0].startswith("high_centered, seed 0: victim rover_1, hazard at (-1.28, 2.50) m")
    # The victim gets stuck on the ridge after about 15 s, its SOS is answered; the run stops at 20 s.
    assert any(line.endswith("rover_1  victim    sos_sent") for line in lines)
    assert any(line.endswith("rover_0  rescuer   sos_received") for line in lines)
    assert lines[-1].startswith(
        "no success at t = 20.0 s: docking_failed: max_cycles reached with rover_1 still entrapped"
    )
