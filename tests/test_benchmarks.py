"""Every benchmark script still starts: its imports resolve and it parses ``--help`` (its figures are
measured by running it, never asserted here)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCHMARKS = sorted((ROOT / "benchmarks").glob("bench_*.py"))


@pytest.mark.parametrize("script", BENCHMARKS, ids=lambda p: p.stem)
def test_the_benchmark_starts(script):
    result = subprocess.run(
        [sys.executable, str(script), "--help"], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert "usage:" in result.stdout


def test_the_detector_speed_benchmark_runs_one_speed_and_writes_its_figure(tmp_path):
    figure = tmp_path / "speeds.png"
    command = [sys.executable, str(ROOT / "benchmarks" / "bench_detector_speeds.py"), "--speeds", "0.25"]
    command += ["--seeds", "1", "--nominal-s", "4", "--hazard-s", "11", "--cache", str(tmp_path / "cache")]
    command += ["--out", str(tmp_path / "speeds.json"), "--figure", str(figure)]
    result = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    data = json.loads((tmp_path / "speeds.json").read_text())
    assert set(data["results"]) == {"0.25 forward", "0.25 reverse"}
    rows = data["results"]["0.25 forward"]
    assert {"speed-aware hmm", "sim hmm", "paper hmm", "authors' node", "MER slip", "CUSUM"} <= set(rows)
    assert rows["speed-aware hmm"]["high_centered"]["events"] == 1
    assert figure.stat().st_size > 10_000
    assert "speed-aware hmm" in result.stdout
