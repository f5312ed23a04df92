"""The mission environment's per-agent infos (the keys are listed in its docstring, section Infos)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rescue_env.envs.numeric_infos import numeric_info
from rescue_env.envs.towing import TowRigs
from rescue_env.envs.truth_labels import TruthLabels
from rescue_env.mission.mission import Mission
from rescue_env.mission.observation_builder import tow_link


def agent_infos(
    agents: Sequence[str],
    live: Sequence[str],
    mission: Mission,
    tow: TowRigs,
    rescuer_side: str,
    p: np.ndarray,
    alarm: np.ndarray,
    labels: TruthLabels,
    events: dict[str, list[str]],
    failure: str | None,
    t_s: float,
    numeric: bool,
) -> dict[str, dict]:
    """One info dict per live agent (``agents`` in index order; ``p`` the (N, 3) posteriors).

    With ``numeric`` every value is a number, a bool or a fixed-shape array
    (:func:`rescue_env.envs.numeric_infos.numeric_info`).
    """
    infos = {}
    for i, a in enumerate(agents):
        if a not in live:
            continue
        link = tow_link(mission, i, rescuer_side)
        infos[a] = {
            "phase": str(mission.phase[i]),
            "role": str(mission.role[i]),
            "p_entrapped": float(p[i, 2]),
            "alarm": bool(alarm[i]),
            "entrapped_truth": bool(labels.entrapped[i]),
            "stuck_truth": bool(labels.stuck[i]),
            "sos_received": bool(mission.sos_received[i]),
            "tow_force_n": tow.force_on(i, link[0] if link is not None else None),
            "events": [str(e) for e in events.get(a, [])],
            "failure_reason": failure,
            "t_s": float(t_s),
        }
    if numeric:
        return {a: numeric_info(info) for a, info in infos.items()}
    return infos
