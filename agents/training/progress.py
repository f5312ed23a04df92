"""Training progress where no terminal shows a bar: one line per tenth of the run, on stderr.

SB3's progress bar (tqdm with rich) redraws itself in place; written to a file
or a pipe it becomes one long line of hundreds of updates. When stderr is not
a terminal, :class:`ProgressLines` prints ``steps N/M (P%), S steps/s, T s``
at every tenth of the requested steps instead.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

from stable_baselines3.common.callbacks import BaseCallback


def stderr_is_terminal() -> bool:
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False


class ProgressLines(BaseCallback):
    """Prints a progress line at each tenth of ``total`` env steps (``start``: steps already done)."""

    def __init__(self, total: int, start: int = 0, stream: TextIO | None = None, parts: int = 10) -> None:
        super().__init__(verbose=0)
        self.total, self.start, self.parts = int(total), int(start), int(parts)
        self.stream = stream
        self._next = 1
        self._t0 = time.perf_counter()

    def _on_training_start(self) -> None:
        self._t0 = time.perf_counter()
        done = self.start / max(self.total, 1)
        self._next = int(done * self.parts) + 1

    def _on_step(self) -> bool:
        steps = self.num_timesteps
        if steps >= self._next * self.total / self.parts:
            while steps >= self._next * self.total / self.parts:
                self._next += 1
            elapsed = time.perf_counter() - self._t0
            rate = (steps - self.start) / elapsed if elapsed > 0 else 0.0
            stream = self.stream if self.stream is not None else sys.stderr
            stream.write(
                f"steps {steps}/{self.total} ({100 * steps / self.total:.0f}%), {rate:.1f} steps/s, "
                f"{elapsed:.0f} s\n"
            )
            stream.flush()
        return True
