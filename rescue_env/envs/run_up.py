"""The run-up of an approach episode: a reset mission driven until a rover receives the SOS.

Both approach tasks (:mod:`rescue_env.envs.approach`, :mod:`rescue_env.envs.approach_goal`) start
where the SOS reaches a rover: the victim drives onto its hazard under the env's own traffic
drivers and gets stuck through physics, the other rovers drive at random, and the detector and
the radio do the rest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from rescue_env.mission.drivers import RandomDrive, TrafficDrivers


@dataclass(frozen=True)
class SosArrival:
    """The mission at the step the SOS arrived: its observations and infos, the rescuer, the victim."""

    obs: dict
    infos: dict
    rescuer: str
    victim: str


def run_up_to_sos(
    env: Any,
    obs: dict,
    traffic: TrafficDrivers,
    drive_rng: np.random.Generator,
    segment_s: tuple[float, float],
    throttle_scale: float,
    timeout_s: float,
) -> SosArrival | None:
    """Step the reset mission ``env`` from ``obs`` until a non-victim rover receives the SOS.

    The victim is driven by ``traffic``, every other rover by a :class:`RandomDrive` of
    ``drive_rng`` (segments of ``segment_s`` (min, max) seconds at ``throttle_scale``). Returns
    ``None`` when the mission ends, a driven rover collides or flips, or ``timeout_s`` passes first.
    """
    victim = env.layout.victim
    drivers = [a for a in env.possible_agents if a != victim]
    dt = env.control_period_s
    drive = RandomDrive(drivers, drive_rng, segment_s, dt, throttle_scale)
    for _ in range(int(math.ceil(timeout_s / dt))):
        actions = traffic.act(obs)
        actions.update(drive.act())
        obs, _, terms, truncs, infos = env.step(actions)
        if any(terms.values()) or any(truncs.values()):
            return None
        if any(("collision" in infos[a]["events"] or "flipped" in infos[a]["events"]) for a in drivers):
            return None
        received = [a for a in drivers if "sos_received" in infos[a]["events"]]
        if received:
            return SosArrival(obs, infos, received[0], victim)
    return None


__all__ = ["SosArrival", "run_up_to_sos"]
