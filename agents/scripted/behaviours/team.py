"""``ScriptedTeam``: every rover's observation to its action, for any number of rovers.

Each rover gets a :class:`RoverController` that reads its role and phase from
its own observation and runs the matching behaviour: the explorer
(:mod:`.explorer`) while it explores, the victim (:mod:`.victim`) once its
alarm raised the SOS, the rescuer (:mod:`.rescuer`) once it answered one. When
a rescue ends (phase ``resumed``, role explorer again) the explorer first runs
its post-rescue choreography. The controllers share nothing but the read-only
prior map, so rovers decide independently, as they would on board.

Usage with the mission environment::

    env = rescue_env.parallel_env(scenario="high_centered")
    team = ScriptedTeam.for_env(env)
    observations, infos = env.reset(seed=0)
    team.reset(env.known_map())
    while env.agents:
        observations, rewards, terminations, truncations, infos = env.step(team.act(observations))

The prior map (``RoverRescueEnv.known_map()``: terrain heights and blocking
obstacles, what orbital imagery would give a mission planner) is handed over
at every reset; it is the only thing besides the observations the team reads.
Without one the team plans on flat ground around the rovers.

A rescuer behaviour other than the scripted one (a learned approach policy)
plugs in through ``rescuer_factory``: a callable ``agent -> RolePolicy`` whose
``act(observation)`` returns the rover's action while it approaches and docks;
once the claw latches the scripted rescuer tows and releases (the approach
task, :mod:`rescue_env.envs.approach`, ends at the latch).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import MISSING, dataclass
from typing import Protocol

import numpy as np

from agents.scripted.behaviours.explorer import ExplorerConfig, ExplorerPolicy
from agents.scripted.behaviours.rescuer import RescuerConfig, RescuerPolicy
from agents.scripted.control.docking import DockingConfig
from agents.scripted.control.planner import PlannerConfig
from agents.scripted.control.team_map import MapConfig, TeamMap
from detector.validation import checked, instance_of, positive_float, validate_fields
from rescue_env.mission.drivers import VictimConfig, VictimPolicy
from rescue_env.mission.geometry import RoverSpec
from rescue_env.mission.rover_view import RoverView, hold_action, observation_size


class RolePolicy(Protocol):
    """A behaviour for one rover in one role (e.g. a learned rescuer)."""

    def reset(self) -> None:
        """Called when the rover takes the role on."""

    def act(self, observation: np.ndarray) -> np.ndarray:
        """The (3,) float32 action for one observation."""


@dataclass(frozen=True)
class TeamConfig:
    """Configuration of every behaviour in the scripted team."""

    explorer: ExplorerConfig = checked(MISSING, instance_of(ExplorerConfig), default_factory=ExplorerConfig)
    victim: VictimConfig = checked(MISSING, instance_of(VictimConfig), default_factory=VictimConfig)
    rescuer: RescuerConfig = checked(MISSING, instance_of(RescuerConfig), default_factory=RescuerConfig)
    planner: PlannerConfig = checked(MISSING, instance_of(PlannerConfig), default_factory=PlannerConfig)
    map: MapConfig = checked(MISSING, instance_of(MapConfig), default_factory=MapConfig)

    def __post_init__(self) -> None:
        validate_fields(self)


class RoverController:
    """One rover's behaviours and the switch between them, driven by its observed role and phase."""

    def __init__(
        self,
        agent: str,
        spec: RoverSpec,
        docking: dict[str, DockingConfig],
        config: TeamConfig,
        rescuer: RolePolicy | None = None,
    ) -> None:
        self.agent = agent
        self.spec = spec
        self.docking = docking
        self.config = config
        tow_offsets = {side: dc.victim_tow_offset_m for side, dc in docking.items()}
        self.explorer = ExplorerPolicy(spec, config.explorer)
        self.victim = VictimPolicy(spec, tow_offsets, config.victim)
        self.custom_rescuer = rescuer
        self.rescuer: RescuerPolicy | None = None
        self.role = "explorer"
        self.events: list[str] = []

    def reset(self, team_map: TeamMap) -> None:
        self.team_map = team_map
        self.explorer.reset(team_map)
        self.victim.reset()
        self.rescuer = RescuerPolicy(self.spec, self.docking, team_map, self.config.rescuer)
        self.role = "explorer"
        self.events = []

    @property
    def behaviour(self) -> str:
        """What the rover is doing, for displays: ``role/stage``."""
        if self.role == "victim":
            return f"victim/{self.victim.stage}"
        if self.role == "rescuer":
            stage = self.rescuer.stage if self.custom_rescuer is None else "learned"
            return f"rescuer/{stage}"
        return f"explorer/{self.explorer.stage}"

    def act(self, view: RoverView, observation: np.ndarray, dt_s: float) -> np.ndarray:
        if view.phase in ("done", "failed"):
            self.events = []
            return hold_action()
        if view.role != self.role:
            self._switch(view)
        else:
            self.events = []
        if view.role == "victim":
            out = self.victim.act(view, dt_s)
            self.events += self.victim.events
        elif view.role == "rescuer":
            # A custom rescuer (an approach policy) drives until the claw latches; the scripted
            # rescuer then tows and releases, as the approach task ends at the latch.
            if self.custom_rescuer is not None and view.phase == "approaching" and not view.tow_latched:
                out = np.asarray(self.custom_rescuer.act(observation), dtype=np.float32)
            else:
                out = self.rescuer.act(view, dt_s)
                self.events += self.rescuer.events
        else:
            out = self.explorer.act(view, dt_s)
            self.events += self.explorer.events
        return out

    def _switch(self, view: RoverView) -> None:
        previous, self.role = self.role, view.role
        self.events = [f"role:{view.role}"]
        if view.role == "victim":
            self.victim.reset()
        elif view.role == "rescuer":
            if self.custom_rescuer is not None:
                self.custom_rescuer.reset()
            self.rescuer.reset()
        elif previous == "victim":
            self.explorer.resume("victim", self.victim.tow_gear)
        elif previous == "rescuer":
            # Away from the victim: the opposite way to the claw's side.
            gear = -self.docking["rear"].approach_gear
            self.explorer.resume("rescuer", gear)


class ScriptedTeam:
    """Maps every agent's observation to its action (see the module docstring).

    Args:
        agents: agent names (``env.possible_agents``).
        spec: the rovers' geometry and limits (:meth:`RoverSpec.from_rover_config`).
        docking: per victim tow side (``front`` / ``rear``), the docking geometry.
        control_dt_s: the env's control period (s).
        height_patch_size: the observation's height patch size (sets the vector length).
        config: behaviour parameters.
        rescuer_factory: optional ``agent -> RolePolicy`` used instead of the scripted rescuer.
    """

    def __init__(
        self,
        agents: Sequence[str],
        spec: RoverSpec,
        docking: dict[str, DockingConfig],
        control_dt_s: float,
        height_patch_size: int = 7,
        config: TeamConfig | None = None,
        rescuer_factory: Callable[[str], RolePolicy] | None = None,
    ) -> None:
        agents = list(agents)
        if not agents or len(set(agents)) != len(agents):
            raise ValueError(f"agents must be distinct names, got {agents!r}")
        control_dt_s = positive_float("control_dt_s", control_dt_s)
        self.agents = agents
        self.spec = spec
        self.control_dt_s = control_dt_s
        self.config = config or TeamConfig()
        self._size = observation_size(height_patch_size)
        self.controllers = {
            a: RoverController(
                a, spec, docking, self.config, rescuer_factory(a) if rescuer_factory is not None else None
            )
            for a in agents
        }
        self._known_map: Mapping | None = None
        self._reset_called = False
        self._ready = False
        self.team_map: TeamMap | None = None
        self.events: list[tuple[str, str]] = []

    @classmethod
    def for_env(
        cls,
        env,
        config: TeamConfig | None = None,
        rescuer_factory: Callable[[str], RolePolicy] | None = None,
    ) -> ScriptedTeam:
        """A team for a :class:`rescue_env.envs.mission_env.RoverRescueEnv`, from its configuration."""
        cfg = env.unwrapped.config
        rover, tow = cfg.rover_config, cfg.tow
        docking = {side: DockingConfig.from_configs(rover, tow, side) for side in ("front", "rear")}
        return cls(
            env.unwrapped.possible_agents,
            RoverSpec.from_rover_config(rover),
            docking,
            1.0 / cfg.control_rate_hz,
            cfg.height_patch_size,
            config,
            rescuer_factory,
        )

    def reset(self, known_map: Mapping | None = None) -> None:
        """Start a new episode with its prior map (``env.known_map()``), or None for flat ground."""
        self._known_map = known_map
        self._reset_called = True
        self._ready = False
        self.events: list[tuple[str, str]] = []

    def act(self, observations: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Actions for every agent in ``observations``."""
        if not isinstance(observations, Mapping):
            raise ValueError(
                f"observations must be a mapping agent -> vector, got {type(observations).__name__}"
            )
        unknown = [a for a in observations if a not in self.controllers]
        if unknown:
            raise ValueError(f"unknown agent(s) {unknown}; the team has {self.agents}")
        if not self._reset_called:
            raise RuntimeError(
                "ScriptedTeam.act() before reset(): call team.reset(env.known_map()) after env.reset()"
            )
        views = {a: RoverView.from_observation(o, self._size, a) for a, o in observations.items()}
        if not self._ready:
            self._start(views)
        actions, self.events = {}, []
        for agent, view in views.items():
            ctrl = self.controllers[agent]
            actions[agent] = ctrl.act(view, observations[agent], self.control_dt_s)
            self.events += [(agent, e) for e in ctrl.events]
        return actions

    __call__ = act

    def behaviour(self, agent: str) -> str:
        """What ``agent`` is doing now (``role/stage``)."""
        if agent not in self.controllers:
            raise ValueError(f"unknown agent {agent!r}; the team has {self.agents}")
        return self.controllers[agent].behaviour

    def _start(self, views: Mapping[str, RoverView]) -> None:
        around = np.array([v.pose[:2] for v in views.values()] + [v.waypoint for v in views.values()])
        known = self._known_map
        if known is None:
            known = {"heights_m": np.zeros((1, 1)), "origin_m": (0.0, 0.0), "cell_m": 1.0, "obstacles": ()}
        self.team_map = TeamMap.from_known_map(known, around, self.spec, self.config.planner, self.config.map)
        for ctrl in self.controllers.values():
            ctrl.reset(self.team_map)
        self._ready = True
