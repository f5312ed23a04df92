"""The README's tour runs as written and prints the timeline it shows."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def _tour() -> tuple[str, str]:
    """The tour's Python block and the output block after it."""
    start = README.index("## A five-minute tour")
    code = re.search(r"```python\n(.*?)```", README[start:], re.S)
    assert code is not None
    shown = re.search(r"```text\n(.*?)```", README[start + code.end() :], re.S)
    assert shown is not None
    return code.group(1), shown.group(1)


@pytest.mark.slow
def test_the_tour_prints_the_timeline_the_readme_shows(tmp_path):
    code, shown = _tour()
    result = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=600
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert result.stdout == shown


def test_every_file_the_readme_shows_exists():
    for path in re.findall(r"\]\(((?:docs|benchmarks)/[^)#]+)\)", README):
        assert (ROOT / path).exists(), path
