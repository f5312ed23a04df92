"""Scripted policies for the rescue mission: navigation (planner, pure pursuit, docking) and the team.

The entry point is :class:`ScriptedTeam` (every rover's observation to its
action); the behaviours it switches between are :class:`ExplorerPolicy`,
:class:`VictimPolicy` and :class:`RescuerPolicy`; :func:`run_episode` and
:func:`summarize` run and score one mission the way the demo and the
benchmark do.
"""

from agents.scripted.behaviours.explorer import ExplorerConfig, ExplorerPolicy
from agents.scripted.behaviours.rescuer import RescuerConfig, RescuerPolicy
from agents.scripted.behaviours.team import RolePolicy, ScriptedTeam, TeamConfig
from agents.scripted.control.team_map import MapConfig, TeamMap
from agents.scripted.episode import EpisodeRecord, run_episode, summarize
from rescue_env.mission.drivers import VictimConfig, VictimPolicy
from rescue_env.mission.rover_view import RoverView

__all__ = [
    "EpisodeRecord",
    "ExplorerConfig",
    "ExplorerPolicy",
    "MapConfig",
    "RescuerConfig",
    "RescuerPolicy",
    "RolePolicy",
    "RoverView",
    "ScriptedTeam",
    "TeamConfig",
    "TeamMap",
    "VictimConfig",
    "VictimPolicy",
    "run_episode",
    "summarize",
]
