"""Which ground-truth label a trace is scored against: the formal criterion or the physical label.

A log of the project carries up to two labels (:mod:`rescue_env.data.logs`):

* ``formal``: ``entrapped_truth``, the formal criterion on ground truth
  (:func:`detector.criteria.entrapment_truth`: the wheels turn, the body is
  still); every log has it;
* ``physical``: ``stuck_truth``, a trap holds the body and it makes no
  progress, wheels turning or stopped (recorded from the simulator's contacts;
  logs from elsewhere may lack it).

:func:`truth_key` resolves a user's choice; with none it takes the physical
label where the trace has it, else the formal one.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

#: ``--truth`` values and the trace key each reads.
TRUTH_KEYS: Mapping[str, str] = MappingProxyType({"formal": "entrapped_truth", "physical": "stuck_truth"})
TRUTH_CHOICES = tuple(TRUTH_KEYS)
#: One line per label, for tables, legends and summaries.
TRUTH_DESCRIPTIONS: Mapping[str, str] = MappingProxyType(
    {
        "formal": "formal criterion (entrapped_truth: wheels turn, body still)",
        "physical": "physical label (stuck_truth: a trap holds the body, no progress)",
    }
)


def truth_key(trace: Mapping[str, Any], truth: str | None = None) -> tuple[str, str]:
    """``(choice, key)`` of the label to score ``trace`` against.

    Args:
        trace: a mapping of arrays (a log, a synthetic trace).
        truth: ``"formal"``, ``"physical"`` or None (physical where the trace has it).

    Raises:
        ValueError: an unknown choice, or a label the trace does not carry.
    """
    if truth is None:
        choice = "physical" if TRUTH_KEYS["physical"] in trace else "formal"
    elif truth in TRUTH_KEYS:
        choice = truth
    else:
        raise ValueError(f"truth must be one of {list(TRUTH_CHOICES)} or None, got {truth!r}")
    key = TRUTH_KEYS[choice]
    if key not in trace:
        raise ValueError(
            f"truth={choice!r} needs a {key!r} label, which this trace lacks "
            f"(it has {', '.join(k for k in TRUTH_KEYS.values() if k in trace) or 'no label'})"
        )
    return choice, key
