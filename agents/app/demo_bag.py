"""``rover-rescue demo --bag FILE``: the mission as a ROS bag (MCAP, ROS 2 folder or ROS 1 bag).

The demo's :class:`~agents.scripted.episode.EpisodeRecord` (every rover's
observations at the control rate) becomes one
:class:`~rescue_env.data.bags.mission_bag.RoverTrack` per rover and its events
the ``/mission/events`` topic; the topics are listed in
:mod:`rescue_env.data.bags.mission_bag`.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from rescue_env.data.bags.mission_bag import RoverTrack, write_mission_bag

__all__ = ["bag_format", "demo_tracks", "write_demo_bag"]


def bag_format(path: str | Path) -> str:
    """The format of ``--bag PATH``: ``.mcap`` an MCAP file, ``.bag`` a ROS 1 bag, else a ROS 2 folder."""
    suffix = Path(path).suffix
    return {".mcap": "mcap", ".bag": "bag"}.get(suffix, "rosbag2")


def demo_tracks(record: Any) -> list[RoverTrack]:
    """One track per rover of an episode record (arrays over steps, then agents)."""
    t_s = np.asarray(record.t_s, dtype=float)
    stuck = record.series("stuck") if len(record.stuck) == len(record.t_s) else None
    series = {
        name: record.series(name)
        for name in ("true_pose", "est_pose", "odom_twist", "meas_twist", "p", "alarm", "truth")
    }
    return [
        RoverTrack(
            rover=agent,
            t_s=t_s,
            true_pose=series["true_pose"][:, i],
            est_pose=series["est_pose"][:, i],
            odom_twist=series["odom_twist"][:, i],
            meas_twist=series["meas_twist"][:, i],
            posteriors=series["p"][:, i],
            alarm=series["alarm"][:, i].astype(bool),
            truth=series["truth"][:, i].astype(bool),
            phase=tuple(step[i] for step in record.phase),
            stuck=stuck[:, i].astype(bool) if stuck is not None else None,
        )
        for i, agent in enumerate(record.agents)
    ]


def write_demo_bag(
    record: Any, path: str | Path, control_rate_hz: float, description: Mapping[str, Any]
) -> Path:
    """Write the episode to ``path`` in the format its name asks for (:func:`bag_format`)."""
    events = [(float(e["t"]), str(e["agent"]), str(e["event"])) for e in record.events]
    return write_mission_bag(
        path,
        bag_format(path),
        demo_tracks(record),
        events,
        control_rate_hz=control_rate_hz,
        description=description,
    )
