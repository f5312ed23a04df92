"""The documentation site builds, strictly: every page, reference and included example resolves."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_docs_build_strictly(tmp_path):
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    result = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    assert result.returncode == 0, result.stderr[-4000:]
    html = (tmp_path / "site" / "envs" / "mission" / "index.html").read_text()
    # The env page carries the Gymnasium template of the module docstring and the class reference.
    for heading in ("Action Space", "Observation Space", "Rewards", "Episode End", "RoverRescueEnv"):
        assert heading in html, heading
    # A tutorial's snippet is the example's code itself (highlighted: one span per token).
    demo = (tmp_path / "site" / "tutorials" / "demo" / "index.html").read_text()
    assert "ScriptedTeam" in demo and "SHOWN" in demo
