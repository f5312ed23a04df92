"""Docking as a goal-conditioned task: ``RoverRescue/ApproachGoal-v0``.

## Description

The rescuer's part of a rescue mission (:mod:`rescue_env.envs.mission_env`),
from the moment the SOS reaches it to the moment its claw latches on the
victim's hook, as a goal-conditioned Gymnasium task that standard RL with
hindsight relabelling (SB3's ``HerReplayBuffer``) can learn from reward alone.
Everything before the start is simulated with real physics and the real
detector: the victim, driven by the environment's own traffic drivers
(:class:`rescue_env.mission.drivers.TrafficDrivers`), drives onto the hazard
and gets stuck through contacts and friction, its detector raises the alarm,
the SOS crosses the lossy radio, and the rover that receives it becomes the
rescuer: the agent. The victim and any other rover stay driven by the
environment for the whole episode.

## Sites and pooled starts

A *site* is one built world: a hazard kind (ridge or sand trap) at a fixed
place on flat or on one rocky ground, with a fixed victim
(:attr:`ApproachGoalConfig.hazard_kinds` x ``terrains`` x ``victims``; each
site keeps its own physics world). A start is simulated once (the run-up to
the SOS: the victim's lane start jitter, the other rovers' seeded random drive,
sensor and radio noise all come from the start's seed), saved as a snapshot and
kept in a pool of ``pool_size`` starts per site; later resets restore a pooled
start in about a millisecond instead of re-simulating 10-15 s of run-up. An
unseeded reset draws a site, then with probability ``refresh_probability`` (or
while the site's pool is not full) simulates a new start, which replaces the
site's oldest, and otherwise restores a pooled one. ``reset(seed=s)`` fixes the
episode: the site and the start seed come from ``s``, and the start is
restored if pooled, simulated otherwise (``options={"fresh": True}``
always simulates it). A restored start gives exactly the observation of the
simulated one it was saved from.

## Action Space

``Box(-1, 1, (2,), float32)``: throttle (fraction of 0.30 m/s, negative
reverses) and steer (fraction of the maximum curvature, 1 / 1.0 m). The claw is
armed for the whole approach (tow command +1, in the latch band): it closes
only on a hook inside the capture region (0.3 m, 45 deg) after its 0.5 s
closing time, so the latch rule is the mission's. One action holds for
``action_repeat`` control steps of the mission (0.1 s each). A NaN, infinite or
wrongly shaped action raises ``ValueError``.

## Observation Space

``Dict``:

* ``observation``: the components of the rescuer's own mission observation
  listed in :data:`rescue_env.mission.docking_goal.POLICY_COMPONENTS` (odometry
  and measured twist, detector posterior and alarm, the victim's reported pose
  and the message age, tow state, the docking sensor, the hook from the victim's
  report, the docking waypoint) and the local height patch; no absolute pose,
  nothing from ground truth;
* ``achieved_goal``: the claw in the hook frame, ``(x, y, cos a, sin a)``
  (:func:`rescue_env.mission.docking_goal.achieved_goal`);
* ``desired_goal``: the docked claw, ``(dock_gap_m, 0, -1, 0)``.

A policy trained here drives a rescuer in ``RoverRescue/Mission-v0`` from the
mission observation alone (:func:`goal_observation`).

## Rewards

``compute_reward(achieved_goal, desired_goal, info)`` (vectorised, for
hindsight relabelling): ``-D ** p`` with ``p = reward_power`` (0.5: sharper
near the goal), minus ``collision_penalty`` when the step ended in a collision
or a flip (``info["collision"]``, ``info["flipped"]``). ``D`` is, by
``reward_kind``, the drive the claw still needs to reach the goal backing in at
the turning radius (``"path"``, the default: a car-like rover beside the hook is
far from docked however close its claw is), or the weighted p-norm of the goal
difference (``"distance"``, HighwayEnv's parking reward). The step's reward is
exactly that function of the next observation's achieved goal.

## Starting State

See *Sites and pooled starts*. The rescuer receives the SOS 4-7 m from the
victim, facing any way and possibly moving (its random run-up drive); with
probability ``near_start_probability`` it starts instead behind the victim on
its lane.

## Episode End

Terminated: the claw latched (``info["is_success"]``), or the rescuer collided
(chassis or wheel contact with another rover, chassis hitting an obstacle) or
flipped, or the mission failed. Truncated: after ``max_steps`` actions, at the
mission's ``max_cycles``, or when the victim freed itself.

## Info

Every step and reset: ``is_success``, ``collision``, ``flipped``,
``time_since_sos_s``, ``claw_distance_m`` and ``misalignment_rad`` (ground
truth, for evaluation only), ``start_distance_m``, ``pooled`` (the start was
restored), ``site``, ``rescuer``.

## Arguments

``gymnasium.make("RoverRescue/ApproachGoal-v0", render_mode=None, config=None,
**overrides)`` with any :class:`ApproachGoalConfig` field.

## Version History

* v0: initial release.
"""

from __future__ import annotations

import copy
import math
import warnings
from typing import Any

import gymnasium
import numpy as np

from rescue_env.envs.actions import check_action
from rescue_env.envs.approach_goal_config import (
    ARMED_TOW,
    RESET_OPTIONS,
    ApproachGoalConfig,
    goal_mission_config,
)
from rescue_env.envs.run_up import run_up_to_sos
from rescue_env.envs.start_pool import PooledStart, StartPool
from rescue_env.mission.config import MissionConfig
from rescue_env.mission.docking_goal import (
    GOAL_SIZE,
    achieved_goal,
    desired_goal,
    docking_path_m,
    goal_bounds,
    goal_reward,
    policy_bounds,
    policy_indices,
)
from rescue_env.mission.drivers import TrafficDrivers


def goal_observation(mission_obs: np.ndarray, config: MissionConfig, index: np.ndarray) -> dict:
    """The task's observation dict from a rescuer's mission observation (``index``: policy_indices)."""
    return goal_observation_at(mission_obs, rescuer_claw_x_m(config), config.rules.dock_gap_m, index)


def rescuer_claw_x_m(config: MissionConfig) -> float:
    """Body-frame x (m) of the rescuer's claw, its tow point on the mission's rescuer side."""
    return float(config.rover_config.tow_point_m(config.tow.rescuer_side)[0])


def goal_observation_at(mission_obs: np.ndarray, claw_x_m: float, dock_gap_m: float, index: Any) -> dict:
    """:func:`goal_observation` from the claw's body-frame x (m) and the dock gap (m), for policies
    run without the mission's configuration at hand (a learned rescuer in Mission-v0)."""
    obs = np.asarray(mission_obs, dtype=np.float32)
    return {
        "observation": obs[..., index].astype(np.float32),
        "achieved_goal": achieved_goal(obs, float(claw_x_m)),
        "desired_goal": np.broadcast_to(desired_goal(dock_gap_m), obs.shape[:-1] + (GOAL_SIZE,))
        .astype(np.float32)
        .copy(),
    }


class ApproachGoalEnv(gymnasium.Env):
    __doc__ = __doc__

    metadata = {"render_modes": ["rgb_array"], "render_fps": 5}

    def __init__(
        self,
        env_config: Any = None,
        *,
        render_mode: str | None = None,
        config: ApproachGoalConfig | None = None,
        **overrides: Any,
    ) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        # RLlib passes its config mapping as the first positional argument.
        overrides = {**dict(env_config or {}), **overrides}
        if config is not None and not isinstance(config, ApproachGoalConfig):
            raise ValueError(f"config must be an ApproachGoalConfig or None, got {config!r}")
        base = config if config is not None else ApproachGoalConfig()
        self.config = base.with_overrides(**overrides) if overrides else base
        self.render_mode = render_mode
        mission = self.config.mission_config
        self._index = policy_indices(mission.height_patch_size)
        self._claw_x_m = float(mission.rover_config.tow_point_m(mission.tow.rescuer_side)[0])
        low, high = policy_bounds(mission.height_patch_size)
        glow, ghigh = goal_bounds()
        self.observation_space = gymnasium.spaces.Dict(
            {
                "observation": gymnasium.spaces.Box(low, high, dtype=np.float32),
                "achieved_goal": gymnasium.spaces.Box(glow, ghigh, dtype=np.float32),
                "desired_goal": gymnasium.spaces.Box(glow, ghigh, dtype=np.float32),
            }
        )
        self.action_space = gymnasium.spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
        self._sites: dict[tuple[str, str, str], Any] = {}  # site -> RoverRescueEnv, built lazily
        self._drivers: dict[tuple[str, str, str], TrafficDrivers] = {}
        self._pool = StartPool(self.config.pool_size, self._drop_start)
        self._episode: dict[str, Any] | None = None
        self._ended: dict[str, Any] | None = None  # the last finished episode, for its last observation
        self._closed = False

    # -- sites and starts -------------------------------------------------------------------------

    def _site_env(self, site: tuple[str, str, str]):
        if self._closed:
            raise RuntimeError("the environment is closed")
        env = self._sites.get(site)
        if env is None:
            from rescue_env.envs.mission_env import RoverRescueEnv

            hazard, terrain, victim = site
            cfg = self.config.mission_config.with_overrides(
                scenario=hazard, terrain=terrain, victim=victim, terrain_seed=self.config.terrain_seed
            )
            env = self._sites[site] = RoverRescueEnv(render_mode=self.render_mode, config=cfg)
            self._drivers[site] = TrafficDrivers.for_config(cfg)
        return env

    def _drop_start(self, site: tuple[str, str, str], start: PooledStart) -> None:
        self._sites[site].drop_state(start.snapshot)

    def _simulate_start(self, site: tuple[str, str, str], start_seed: int) -> PooledStart:
        """Run the mission from its start until the SOS reaches a rover; saved for later resets."""
        cfg = self.config
        rng = np.random.default_rng(start_seed)
        for _ in range(cfg.max_redraws):
            # Every draw happens whatever the outcome, so a start seed always gives the same start.
            near = bool(rng.random() < cfg.near_start_probability)
            mission_seed = int(rng.integers(2**31 - 1))
            drive_seed = int(rng.integers(2**31 - 1))
            started = self._run_up(site, near, mission_seed, np.random.default_rng(drive_seed))
            if started is not None:
                return started
        raise RuntimeError(
            f"no usable start in {cfg.max_redraws} draws at site {site} (no SOS received within "
            f"{cfg.sos_timeout_s} s or a rover crashed before it); raise sos_timeout_s or max_redraws"
        )

    def _run_up(self, site, near: bool, mission_seed: int, drive_rng: np.random.Generator):
        cfg = self.config
        env = self._site_env(site)
        traffic = self._drivers[site]
        obs, _ = env.reset(seed=mission_seed, options={"start": "behind_victim" if near else "lanes"})
        traffic.reset()
        scale = cfg.near_start_throttle_scale if near else 1.0
        arrival = run_up_to_sos(
            env, obs, traffic, drive_rng, cfg.start_drive_segment_s, scale, cfg.sos_timeout_s
        )
        if arrival is None:
            return None
        rescuer, victim = arrival.rescuer, arrival.victim
        extra = {
            "rescuer": rescuer,
            "victim": victim,
            "sos_t_s": float(arrival.infos[rescuer]["t_s"]),
            "traffic": copy.deepcopy(traffic),
            "start_distance_m": self._centre_distance(env, rescuer, victim),
        }
        return PooledStart(env.save_state(), extra)

    @staticmethod
    def _centre_distance(env, a: str, b: str) -> float:
        """Distance (m) between two rovers' centres, ground truth (for infos)."""
        index = env.possible_agents.index
        p = env.rovers[index(a)].read_base()[0]
        q = env.rovers[index(b)].read_base()[0]
        return float(math.hypot(p[0] - q[0], p[1] - q[1]))

    # -- reset ------------------------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = sorted(set(options) - set(RESET_OPTIONS))
        if unknown:
            raise ValueError(f"unknown reset option(s) {unknown}; known: {list(RESET_OPTIONS)}")
        fresh = options.get("fresh", False)
        if not isinstance(fresh, (bool, np.bool_)):
            raise ValueError(f"reset option 'fresh' must be a bool, got {fresh!r}")
        cfg, rng = self.config, self.np_random
        sites = cfg.sites
        site = sites[int(rng.integers(len(sites)))]
        kept = self._pool.seeds(site)
        new_seed = int(rng.integers(2**31 - 1))
        refresh = bool(rng.random() < cfg.refresh_probability)
        if seed is not None or fresh or len(kept) < cfg.pool_size or refresh:
            start_seed = new_seed
        else:
            start_seed = kept[int(rng.integers(len(kept)))]
        start = None if fresh else self._pool.get(site, start_seed)
        pooled = start is not None
        if start is None:
            start = self._simulate_start(site, start_seed)
            self._pool.put(site, start_seed, start)
        env = self._site_env(site)
        obs, infos = env.restore_state(start.snapshot)
        extra = start.extra
        self._episode = {
            "site": site,
            "env": env,
            "traffic": copy.deepcopy(extra["traffic"]),
            "rescuer": extra["rescuer"],
            "victim": extra["victim"],
            "sos_t_s": extra["sos_t_s"],
            "start_distance_m": extra["start_distance_m"],
            "pooled": pooled,
            "mission_steps": 0,
            "obs": obs,
            "infos": infos,
        }
        return self._goal_obs(obs), self._info(infos, collision=False, flipped=False, success=False)

    # -- step -------------------------------------------------------------------------------------

    def step(self, action):
        episode = self._running()
        throttle, steer = _check_drive(episode["rescuer"], action)
        command = np.array([throttle, steer, ARMED_TOW], dtype=np.float32)
        info, terminated, truncated = self._advance(command, self.config.action_repeat)
        goal_obs = self._goal_obs(episode["obs"])
        reward = float(self.compute_reward(goal_obs["achieved_goal"], goal_obs["desired_goal"], info))
        return goal_obs, reward, terminated, truncated, info

    def step_rescuer(self, action) -> tuple[np.ndarray, bool, bool, dict]:
        """One mission control step with a full mission action ``(throttle, steer, tow)`` for the rescuer.

        For rescuer policies of the mission (the scripted rescuer, older approach policies) run on
        this task's starts: returns the rescuer's next mission observation, ``terminated``,
        ``truncated`` and the info, with the same ends as :meth:`step`.
        """
        episode = self._running()
        throttle, steer, tow = check_action(episode["rescuer"], action)
        info, terminated, truncated = self._advance(np.array([throttle, steer, tow], dtype=np.float32), 1)
        return episode["obs"][episode["rescuer"]].copy(), terminated, truncated, info

    @property
    def rescuer(self) -> str:
        """The agent name of the current (or last) episode's rescuer, the rover the policy drives."""
        if (episode := self._episode or self._ended) is None:
            raise RuntimeError("rescuer needs a reset() first")
        return episode["rescuer"]

    def rescuer_observation(self) -> np.ndarray:
        """The rescuer's current mission observation."""
        episode = self._running()
        return episode["obs"][episode["rescuer"]].copy()

    def _running(self) -> dict:
        if self._episode is None:
            raise RuntimeError("step() needs a reset() first (or the episode has ended)")
        return self._episode

    def _advance(self, command: np.ndarray, repeat: int) -> tuple[dict, bool, bool]:
        """Up to ``repeat`` mission control steps; returns the info and the episode's ends."""
        episode = self._episode
        assert episode is not None
        rescuer, env, traffic = episode["rescuer"], episode["env"], episode["traffic"]
        obs, infos = episode["obs"], episode["infos"]
        success = collision = flipped = ended = mission_truncated = False
        for _ in range(repeat):
            actions = traffic.act(obs)
            actions[rescuer] = command
            obs, _, terms, truncs, infos = env.step(actions)
            episode["mission_steps"] += 1
            events = infos[rescuer]["events"]
            success = success or "latched" in events
            collision = collision or "collision" in events
            flipped = flipped or "flipped" in events
            mission_truncated = bool(truncs[rescuer])
            ended = success or collision or flipped or bool(terms[rescuer]) or mission_truncated
            if ended:
                break
        episode["obs"], episode["infos"] = obs, infos
        info = self._info(infos, collision=collision, flipped=flipped, success=success)
        terminated = bool(success or collision or flipped or (ended and not mission_truncated))
        self_freed = infos[episode["victim"]]["phase"] in ("freed", "resumed", "done") and not success
        out_of_time = episode["mission_steps"] >= self.config.max_steps * self.config.action_repeat
        truncated = bool(not terminated and (out_of_time or mission_truncated or self_freed))
        if terminated or truncated:
            self._ended, self._episode = episode, None
        return info, terminated, truncated

    def compute_reward(self, achieved_goal, desired_goal, info) -> np.ndarray:
        """The reward of reaching ``achieved_goal`` for ``desired_goal`` (batched; see the docstring).

        ``info`` is one info dict or, for a batch, a sequence of them (as SB3's HER passes it).
        """
        cfg = self.config
        if isinstance(info, dict):
            penalised: np.ndarray | bool = bool(info.get("collision") or info.get("flipped"))
        else:
            penalised = np.array([bool(i.get("collision") or i.get("flipped")) for i in info])
        if cfg.reward_kind == "path":
            rover = cfg.mission_config.rover_config
            distance = docking_path_m(achieved_goal, desired_goal, self._claw_x_m, rover.min_turn_radius_m)
            return -np.power(distance, cfg.reward_power) - cfg.collision_penalty * np.asarray(
                penalised, float
            )
        weights, power, penalty = cfg.reward_weights, cfg.reward_power, cfg.collision_penalty
        return goal_reward(achieved_goal, desired_goal, penalised, weights, power, penalty)

    # -- observations and infos -------------------------------------------------------------------

    def _goal_obs(self, obs: dict) -> dict:
        episode = self._episode if self._episode is not None else self._ended
        return goal_observation(obs[episode["rescuer"]], episode["env"].config, self._index)

    def _info(self, infos: dict, *, collision: bool, flipped: bool, success: bool) -> dict:
        episode = self._episode
        assert episode is not None
        env, rescuer = episode["env"], episode["rescuer"]
        distance, misalignment = env.claw_geometry(rescuer)
        return {
            "is_success": bool(success),
            "collision": bool(collision),
            "flipped": bool(flipped),
            "time_since_sos_s": round(float(infos[rescuer]["t_s"]) - episode["sos_t_s"], 9),
            "claw_distance_m": distance,
            "misalignment_rad": misalignment,
            "start_distance_m": episode["start_distance_m"],
            "pooled": bool(episode["pooled"]),
            "site": "/".join(episode["site"]),
            "rescuer": rescuer,
        }

    # -- rendering and closing --------------------------------------------------------------------

    @property
    def mission_env(self):
        """The mission env (``RoverRescueEnv``) of the current or last episode."""
        episode = self._episode if self._episode is not None else self._ended
        if episode is None:
            raise RuntimeError("mission_env needs a reset() first")
        return episode["env"]

    def render(self):
        if self.render_mode is None:
            warnings.warn("render() called without a render_mode; pass render_mode='rgb_array'", stacklevel=2)
            return None
        return self.mission_env.render()

    def close(self) -> None:
        if not self._closed:
            self._pool.clear()
            for env in self._sites.values():
                env.close()
            self._sites = {}
            self._episode = None
            self._closed = True


def _check_drive(agent: str, action: Any) -> tuple[float, float]:
    """A ``(throttle, steer)`` action, checked and clipped to [-1, 1]."""
    try:
        a = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"action must be 2 numbers (throttle, steer), got {action!r}") from None
    if a.shape != (2,):
        raise ValueError(f"action must have shape (2,) (throttle, steer), got shape {a.shape}")
    throttle, steer, _ = check_action(agent, (a[0], a[1], 0.0))
    return throttle, steer


__all__ = [
    "ApproachGoalConfig",
    "ApproachGoalEnv",
    "goal_mission_config",
    "goal_observation",
    "goal_observation_at",
    "rescuer_claw_x_m",
]
