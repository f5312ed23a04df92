"""Parameter-shared PPO over every rover of ``RoverRescue/Mission-v0`` through SuperSuit.

All rovers share one observation and one action space (the mission's
``Box`` of ``OBS_SIZE`` and ``Box(-1, 1, (3,))``), so one policy can drive them
all: SuperSuit turns the PettingZoo parallel env into a vector env with one
slot per agent (``pettingzoo_env_to_vec_env_v1``) and stacks copies of it into
an SB3 ``VecEnv`` (``concat_vec_envs_v1(..., base_class="stable_baselines3")``).
Agents that finish before the others would leave holes in that vector, so the
env is wrapped in a black-death wrapper (SuperSuit's ``black_death_v3``), which
keeps a finished agent in place with zero observations and rewards until the
episode ends. (The mission ends
every agent at once, but the wrapper keeps the route correct for envs that do
not.) Each rover then learns from its own role's rewards (explorer, victim,
rescuer; see :mod:`rescue_env.mission.rules`) with shared weights; the role and
phase one-hots in the observation tell the policy which one it plays.

Two gaps of SuperSuit 3.11 are bridged here:

* its ``black_death_v3`` ends an episode only when every agent is terminated
  AND truncated in the same step, so a ``max_cycles`` truncation never ends it
  and the next step hits a finished env (fixed upstream in SuperSuit PR #265,
  not released in 3.11): :class:`BlackDeath` is the same wrapper with the OR;
* its SB3 wrapper has no ``seed()`` (SB3 2.x calls it when the model gets a
  seed): :class:`SeededVecEnv` adds it and passes the seed to the next reset,
  so a run is reproducible.

Run (a tiny budget; real training needs far more)::

    python examples/multiagent_supersuit.py --timesteps 2048 --out out/supersuit
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import supersuit as ss
from stable_baselines3 import PPO
from supersuit.multiagent_wrappers.black_death import black_death_par
from supersuit.vector.sb3_vector_wrapper import SB3VecEnvWrapper

import rescue_env


class BlackDeath(black_death_par):
    """``supersuit.black_death_v3`` with the episode-end test of SuperSuit PR #265 (terminated OR
    truncated), keeping termination and truncation apart so truncated episodes bootstrap."""

    def step(self, actions):
        live = list(self.env.agents)
        obs, rewards, terms, truncs, infos = self.env.step({a: actions[a] for a in live})
        done = all(terms.get(a, True) or truncs.get(a, True) for a in live)
        zeros = {a: np.zeros_like(self.observation_space(a).low) for a in self.agents if a not in obs}
        terminations = {a: done and bool(terms.get(a, True)) for a in self.agents}
        truncations = {a: done and not terminations[a] for a in self.agents}
        rewards = {**{a: 0.0 for a in zeros}, **rewards}
        infos = {**{a: {} for a in zeros}, **infos}
        if done:
            self.agents.clear()
        return {**zeros, **obs}, rewards, terminations, truncations, infos


class SeededVecEnv(SB3VecEnvWrapper):
    """SuperSuit's SB3 wrapper plus the ``seed()`` SB3 calls; the seed goes to the next reset."""

    def __init__(self, venv) -> None:
        super().__init__(venv)
        self._pending_seed: int | None = None

    def seed(self, seed: int | None = None) -> list[int | None]:
        self._pending_seed = seed
        return [seed] * self.num_envs

    def reset(self, seed: int | None = None, options: dict | None = None):
        seed = seed if seed is not None else self._pending_seed
        self._pending_seed = None
        observations, self.reset_infos = self.venv.reset(seed=seed, options=options)
        return observations


def make_shared_vec_env(num_vec_envs: int = 1, **mission_config) -> SeededVecEnv:
    """Mission-v0 as an SB3 VecEnv with one slot per rover per copy (``num_vec_envs`` copies)."""
    env = rescue_env.parallel_env(**mission_config)
    env = BlackDeath(env)
    vec = ss.pettingzoo_env_to_vec_env_v1(env)
    vec = ss.concat_vec_envs_v1(vec, num_vec_envs, num_cpus=0, base_class="stable_baselines3")
    return SeededVecEnv(vec.venv)


def train_shared(
    timesteps: int = 2048,
    seed: int = 0,
    out: str | Path = "out/supersuit",
    n_steps: int = 256,
    **mission_config,
) -> dict:
    """Train one PPO policy shared by all rovers; saves ``shared_ppo.zip`` and returns a summary."""
    config = {"fidelity": "fast", **mission_config}
    vec = make_shared_vec_env(**config)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    model = PPO(
        "MlpPolicy",
        vec,
        n_steps=n_steps,
        batch_size=min(64, n_steps * vec.num_envs),
        n_epochs=4,
        seed=seed,
        device="cpu",
        verbose=0,
    )
    start = time.perf_counter()
    model.learn(total_timesteps=timesteps)
    wall = time.perf_counter() - start
    path = out / "shared_ppo.zip"
    model.save(str(path))
    # The same weights act for every rover: one batch of observations, one action each.
    obs = vec.reset(seed=seed)
    actions, _ = model.predict(obs, deterministic=True)
    vec.close()
    return {
        "agents_per_copy": vec.num_envs,
        "timesteps": int(model.num_timesteps),
        "wall_time_s": round(wall, 2),
        "model": str(path),
        "action_shape": list(np.shape(actions)),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timesteps", type=int, default=2048, help="agent steps in total")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--max-cycles", type=int, default=300, help="control steps per mission episode")
    parser.add_argument("--out", default="out/supersuit")
    args = parser.parse_args(argv)
    summary = train_shared(args.timesteps, args.seed, args.out, max_cycles=args.max_cycles)
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
