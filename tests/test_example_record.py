"""The scenario-recording example runs end to end with a tiny budget."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from rescue_env.data.logs import load_log
from rescue_env.data.scenarios import SCENARIO_NAMES

ROOT = Path(__file__).resolve().parents[1]


def test_record_scenarios_example_prints_one_line_per_scenario(tmp_path):
    result = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "record_scenarios.py"), "--seed", "2", "--duration", "1.0"]
        + ["--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    # pybullet prints its build time on import; the summaries are the lines naming a scenario.
    lines = [
        line for line in result.stdout.splitlines() if line.split()[:1] and line.split()[0] in SCENARIO_NAMES
    ]
    assert [line.split()[0] for line in lines] == list(SCENARIO_NAMES)
    assert all("100 samples" in line for line in lines)
    for name in SCENARIO_NAMES:
        log = load_log(tmp_path / f"{name}.npz")
        assert (log.metadata.scenario, log.metadata.seed, log.n_samples) == (name, 2, 100)
