"""Saving a running mission episode and coming back to it: physics snapshots plus deep copies."""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import Any

from rescue_env.sim.world import Scene

#: The env's attributes that make up a running episode (see :meth:`RoverRescueEnv.save_state`).
_EPISODE_STATE = (
    "_layout",
    "_onboard",
    "_docking_rng",
    "_mission",
    "_tow",
    "_cycle",
    "_t_s",
    "_window_path",
    "_state",
    "_enc",
    "_ref",
    "_tru",
    "_alarm_state",
    "_p",
    "_labels",
    "_last_outputs",
    "agents",
)


@dataclass(frozen=True)
class EnvSnapshot:
    """A running episode saved by :meth:`RoverRescueEnv.save_state`.

    Attributes:
        physics_id: the world's PyBullet snapshot.
        commands: every rover's last ``(throttle, steer)`` (motor targets are not in a PyBullet snapshot).
        scene: the scene the world was built from.
        episode: deep copies of the episode's state.
    """

    physics_id: int
    commands: tuple[tuple[float, float], ...]
    scene: Scene | None
    episode: dict = field(repr=False)


class EpisodeSnapshots:
    """``save_state`` / ``restore_state`` for :class:`rescue_env.envs.mission_env.RoverRescueEnv`.

    A mixin: it reads the env's world and the attributes named in ``_EPISODE_STATE``.
    """

    _world: Any
    _episode_ready: bool
    agents: list[str]

    def save_state(self) -> EnvSnapshot:
        """The running episode, to come back to with :meth:`restore_state` (the env keeps its world).

        The physics is a PyBullet snapshot of the world (bodies, velocities, contacts); everything
        else (mission, radio, sensors and their noise generators, detector, alarm, tow lines, clock)
        is deep-copied. The snapshot holds the observations and infos the env last returned.
        """
        if not self._episode_ready or not self.agents or self._world is None:
            raise RuntimeError("save_state() needs a running episode: call reset() first")
        world = self._world
        state = {name: getattr(self, name) for name in _EPISODE_STATE}
        state["sensors"] = world.sensors
        episode = copy.deepcopy(state, self._physical_memo())
        commands = tuple(rover.last_command for rover in world.rovers)
        return EnvSnapshot(world.sim.save_snapshot(), commands, world.scene, episode)

    def restore_state(self, snapshot: EnvSnapshot) -> tuple[dict, dict]:
        """Go back to ``snapshot``; returns the observations and infos the env returned there.

        The snapshot must come from this env, on the world it has built now (the same scene). The
        physics restored by PyBullet continues as the saved run would, within the tolerance of its
        ``restoreState`` (contact caches are restored; the tests measure the drift).
        """
        world = self._world
        if not isinstance(snapshot, EnvSnapshot):
            raise ValueError(f"snapshot must be an EnvSnapshot, got {type(snapshot).__name__}")
        if world is None or snapshot.scene != world.scene:
            raise ValueError("snapshot belongs to another world than the one this env has built")
        world.sim.restore_snapshot(snapshot.physics_id)  # raises for a snapshot already dropped
        for rover, (throttle, steer) in zip(world.rovers, snapshot.commands, strict=True):
            rover.command(throttle, steer)  # motor targets are not part of a PyBullet snapshot
        state = copy.deepcopy(snapshot.episode, self._physical_memo())
        world.use_sensors(*state.pop("sensors"))
        for name, value in state.items():
            setattr(self, name, value)
        self._episode_ready = True
        observations, infos = self._last_outputs
        return observations, infos

    def drop_state(self, snapshot: EnvSnapshot) -> None:
        """Free the physics snapshot of ``snapshot`` (it cannot be restored afterwards)."""
        if self._world is not None and snapshot.physics_id in self._world.sim.snapshots:
            self._world.sim.remove_snapshot(snapshot.physics_id)

    def _physical_memo(self) -> dict[int, Any]:
        """Objects a deep copy of the episode must share, not copy: the world and what it holds."""
        world = self._world
        shared: list[Any] = [world, world.sim, world.terrain, *world.hazards, *world.rovers]
        return {id(obj): obj for obj in shared if obj is not None}
