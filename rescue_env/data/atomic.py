"""Outputs written whole or not at all: write beside the target under a temporary name, then rename.

A process killed while writing leaves at most a hidden ``.NAME.<id>.partial.EXT``
file, never a truncated file under the final name; ``os.replace`` is atomic
within one filesystem. The temporary name keeps the target's extension, so
writers that choose a format by extension (matplotlib, imageio, numpy, SB3's
``.zip``) write the same bytes they would write to the target.
"""

from __future__ import annotations

import json
import os
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any


def partial_path(path: str | Path) -> Path:
    """A fresh temporary name beside ``path`` with the same extension."""
    path = Path(path)
    return path.with_name(f".{path.stem}.{os.getpid()}-{uuid.uuid4().hex[:8]}.partial{path.suffix}")


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path to write; on success it replaces ``path``, on error it is removed.

    The parent folder is created when missing (an ``OSError`` names it when it cannot be).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = partial_path(path)
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically; returns the path."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def write_json_atomic(path: str | Path, data: Any, **dumps: Any) -> Path:
    """Write ``data`` as indented JSON (and a final newline) to ``path`` atomically; returns the path."""
    return write_text_atomic(path, json.dumps(data, indent=2, **dumps) + "\n")
