"""The check of the CLI's error contract, shared by the command tests: one line on stderr, named parts."""

from __future__ import annotations


def one_line_error(capsys, *fragments: str) -> str:
    """The single ``rover-rescue: error: ...`` line on stderr, holding every fragment."""
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if not line.startswith("pybullet build time")]
    assert len(lines) == 1 and lines[0].startswith("rover-rescue: error: "), err
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])
    return lines[0]
