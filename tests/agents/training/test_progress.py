"""Progress lines for runs whose stderr is not a terminal: one per tenth, counting resumed steps."""

from __future__ import annotations

import io
from types import SimpleNamespace

from agents.training.progress import ProgressLines


def _run(callback: ProgressLines, steps: range) -> list[str]:
    model = SimpleNamespace(num_timesteps=0)
    callback.init_callback(model)
    callback.on_training_start({}, {})
    for n in steps:
        model.num_timesteps = n
        callback.on_step()
    return callback.stream.getvalue().splitlines()


def test_one_line_per_tenth():
    lines = _run(ProgressLines(1000, stream=io.StringIO()), range(1, 1001))
    assert len(lines) == 10 and lines[0].startswith("steps 100/1000 (10%)")
    assert lines[-1].startswith("steps 1000/1000 (100%)")


def test_a_resumed_run_starts_at_its_own_tenth():
    lines = _run(ProgressLines(1000, start=450, stream=io.StringIO()), range(451, 1001))
    assert lines[0].startswith("steps 500/1000 (50%)") and len(lines) == 6
