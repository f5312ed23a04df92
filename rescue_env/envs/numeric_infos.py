"""The mission's infos as numbers only, for libraries that turn every info value into a tensor.

``rescue_env.parallel_env(numeric_infos=True)`` returns, for every agent, at
reset and at every step, the same keys with values of one fixed type and
shape. TorchRL's ``PettingZooWrapper`` builds a tensor spec for each info
key from the first reset, so strings, lists and ``None`` cannot be given to
it. The keys:

==================  =========  =================================================================
``phase``           int        index in :data:`rescue_env.mission.phases.PHASES`
``role``            int        index in :data:`rescue_env.mission.phases.ROLES`
``p_entrapped``     float      the rover's own detector posterior
``alarm``           bool       its alarm flag
``entrapped_truth`` bool       the formal criterion on ground truth
``stuck_truth``     bool       physically stuck (:mod:`rescue_env.envs.truth_labels`)
``sos_received``    bool       it has heard an SOS
``tow_force_n``     float      tension of the line it is on (0 without one)
``events``          int64 (E)  this step's count of each event of
                               :data:`rescue_env.mission.phases.EVENTS` (E = 18), in that order
``failed``          bool       the episode carries a failure reason
``t_s``             float      simulated time
==================  =========  =================================================================

The string infos of the default mode say the same in words; the failure
reason's text exists only there.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rescue_env.mission.phases import EVENTS, PHASE_INDEX, ROLE_INDEX

EVENT_INDEX: dict[str, int] = {name: i for i, name in enumerate(EVENTS)}
#: The keys of a numeric info, in order.
NUMERIC_INFO_KEYS: tuple[str, ...] = (
    "phase",
    "role",
    "p_entrapped",
    "alarm",
    "entrapped_truth",
    "stuck_truth",
    "sos_received",
    "tow_force_n",
    "events",
    "failed",
    "t_s",
)


def event_counts(events: list[str]) -> np.ndarray:
    """Counts (len(EVENTS),) int64 of ``events``, one per event name, in :data:`EVENTS` order."""
    counts = np.zeros(len(EVENTS), dtype=np.int64)
    for name in events:
        index = EVENT_INDEX.get(name)
        if index is None:
            raise ValueError(f"unknown mission event {name!r}; events are {list(EVENTS)}")
        counts[index] += 1
    return counts


def numeric_info(info: dict[str, Any]) -> dict[str, Any]:
    """The numeric form of one agent's mission info (see the module docstring)."""
    return {
        "phase": PHASE_INDEX[info["phase"]],
        "role": ROLE_INDEX[info["role"]],
        "p_entrapped": float(info["p_entrapped"]),
        "alarm": bool(info["alarm"]),
        "entrapped_truth": bool(info["entrapped_truth"]),
        "stuck_truth": bool(info["stuck_truth"]),
        "sos_received": bool(info["sos_received"]),
        "tow_force_n": float(info["tow_force_n"]),
        "events": event_counts(info["events"]),
        "failed": info["failure_reason"] is not None,
        "t_s": float(info["t_s"]),
    }
