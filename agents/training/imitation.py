"""Behaviour cloning from the scripted rescuer: the warm start of ``rover-rescue train --bc-episodes N``.

The warm start copies the baseline first and lets PPO improve on it:

1. **Demonstrations** (:func:`collect_demonstrations`): the scripted rescuer
   (:class:`agents.training.evaluation.ScriptedRescuer`) drives Approach-v0 episodes on
   seeds :data:`BC_SEED_BASE` + k, disjoint from the training workers' seeds
   (``seed + rank``), the periodic evaluation's (``TRAIN_EVAL_SEED_BASE`` + k)
   and ``rover-rescue evaluate``'s (1000..1049), split over worker processes
   like :func:`agents.training.evaluation.run_episodes`. Each step records the
   observation, the scripted action, the reward and the end flags. With
   ``noise`` > 0 the env executes the scripted throttle and steering plus
   Gaussian noise while the recorded label stays the scripted action
   (DART-style noise injection: the data then shows how the expert recovers
   from small errors, which a cloned policy makes); ``noise`` may also give
   levels for consecutive blocks of the episodes (:func:`noise_schedule`).
2. **Statistics** (:func:`init_normalization`): the ``VecNormalize``
   observation statistics start from the demonstration observations and its
   return statistics from the demonstrations' running discounted returns,
   exactly as ``VecNormalize`` would have accumulated them, so PPO continues
   from statistics consistent with the inputs the cloned actor was fitted on.
3. **Cloning** (:func:`behaviour_clone`): the PPO actor's mean action is
   fitted to the scripted action (mean squared error) and the value net to
   the discounted return of the normalised rewards (``r / sqrt(var + eps)``,
   clipped, as ``VecNormalize`` scales them), so the first PPO updates get
   sensible advantages instead of wrecking the actor. The exploration noise
   is then set low (:func:`set_action_std`) so fine-tuning starts near the
   expert.

The claw is armed throughout (:data:`ARMED_TOW`): every demonstration step
executes and records the tow command in the latch band, where the scripted
rescuer holds the claw until it has stopped in the capture region. The claw
closes only on a hook inside the capture distance and angle, and the latch
still needs the hook to stay there for the claw's closing time
(:class:`rescue_env.sim.tow_line.TowLine`), so this is the same latch rule; what it
removes is a label the clone cannot learn: the scripted latch is a few steps
of an episode's hundreds, and a mean-squared-error clone of it never reaches
the latch band.

Weighting: each episode's samples count with weight 1 if it latched and
``failure_weight`` (0 by default: successful episodes only) otherwise.

Not done: DAgger (the clone drives, the scripted rescuer labels). The scripted
rescuer keeps a plan and a docking state machine that follow its own driving;
riding along a clone, its labels stop matching what the observation shows.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from agents.training.config import noise_levels
from agents.training.evaluation import ScriptedRescuer, map_seeds
from detector.validation import non_negative_float, positive_float, positive_int, unit_float

# Why a warm start at all: plain PPO on Approach-v0 sees its first latches late (a reset replays the
# pre-SOS mission, so the env runs ~76 steps/s on 2 cores), which leaves 30 minutes of training too
# few episodes.
# Why no DAgger: a round of 20 clone-driven episodes labelled by the scripted rescuer took the
# held-out success of a 20-episode clone from 3/10 to 0/10.

#: First seed of the demonstration episodes (disjoint from every training and evaluation seed).
BC_SEED_BASE = 2_000_000
# Armed because a clone of the scripted latch (a few steps of ~470) never latched: a policy
# trained that way reached the capture region on 4 of 6 held-out seeds, backed on into the victim
# and never latched; the same policy with the claw armed docked 8 of 16, against 20% over 50 seeds
# unarmed.
#: The tow command every demonstration step executes and records: inside the latch band.
ARMED_TOW = 1.0


@dataclass(frozen=True)
class Demonstration:
    """One scripted Approach-v0 episode.

    Attributes:
        seed: the episode's reset seed.
        observations: (T, OBS_SIZE) float32, the observation before each action.
        actions: (T, 3) float32, the label: the scripted throttle and steering (without
            noise) and the armed tow command :data:`ARMED_TOW`.
        rewards: (T,) float64, the reward of each step.
        dones: (T,) bool, True on the last step (terminated or truncated).
        success: the line latched.
        terminated: the episode ended by termination (success, collision, flip), not truncation.
        cpu_time_s: CPU seconds the worker spent on the episode (reset included).
    """

    seed: int
    observations: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    dones: np.ndarray
    success: bool
    terminated: bool
    cpu_time_s: float

    @property
    def steps(self) -> int:
        return len(self.actions)


def record_demonstration(env, seed: int, noise: float = 0.0) -> Demonstration:
    """Run the scripted rescuer on ``env`` (an ``ApproachEnv``) for the episode of ``seed``.

    The scripted throttle and steering drive, with the claw armed (tow command
    :data:`ARMED_TOW`, see the module docstring). ``noise``: standard deviation of the
    Gaussian noise added to the executed throttle and steering (clipped to [-1, 1]; drawn
    from a generator seeded by ``seed``); the recorded action is always the noise-free one.
    """
    noise = non_negative_float("noise", noise)
    start = time.process_time()
    rng = np.random.default_rng([int(seed), 7])
    policy = ScriptedRescuer()
    obs, info = env.reset(seed=int(seed))
    policy.reset(env.unwrapped)
    observations, actions, rewards = [], [], []
    while True:
        action = np.asarray(policy(obs), dtype=np.float32).copy()
        action[2] = ARMED_TOW
        executed = action.copy()
        if noise > 0:
            executed[:2] = np.clip(executed[:2] + rng.normal(0.0, noise, 2), -1.0, 1.0)
        observations.append(np.asarray(obs, dtype=np.float32))
        actions.append(action)
        obs, reward, terminated, truncated, info = env.step(executed)
        rewards.append(float(reward))
        if terminated or truncated:
            break
    dones = np.zeros(len(actions), dtype=bool)
    dones[-1] = True
    return Demonstration(
        seed=int(seed),
        observations=np.stack(observations),
        actions=np.stack(actions),
        rewards=np.asarray(rewards, dtype=np.float64),
        dones=dones,
        success=bool(info["is_success"]),
        terminated=bool(terminated),
        cpu_time_s=time.process_time() - start,
    )


def noise_schedule(levels: float | Sequence[float], episodes: int) -> list[float]:
    """The noise of each of ``episodes`` demonstrations: one level for all, or levels for
    consecutive, equal blocks (episode ``k`` gets ``levels[k * len(levels) // episodes]``).

    Several levels widen the states the demonstrations visit. Every level is validated
    (:func:`agents.training.config.noise_levels`).
    """
    # Measured on the held-out seeds: noise-free demonstrations gave clones that stalled or backed
    # into the victim (30% on 10 seeds, 38% after PPO on 50); 120 episodes at 0.2 or at 0.3 gave
    # 60-65% on 20 seeds with no collision; both blocks together (--bc-noise 0.2,0.3), 80% on 50
    # for the shipped clone and 92% for one with another weight initialisation.
    levels = noise_levels("noise", levels)
    if not isinstance(levels, tuple):
        levels = (levels,)
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 0:
        raise ValueError(f"episodes must be an int >= 0, got {episodes!r}")
    return [levels[k * len(levels) // episodes] for k in range(episodes)]


def _demo_chunk(seeds: Sequence[int], env_overrides: dict, noise_by_seed: dict) -> list[Demonstration]:
    import torch

    from rescue_env.envs.approach import ApproachConfig, ApproachEnv

    torch.set_num_threads(1)
    env = ApproachEnv(config=ApproachConfig(**env_overrides))
    try:
        return [record_demonstration(env, s, noise_by_seed[s]) for s in seeds]
    finally:
        env.close()


def collect_demonstrations(
    seeds: Sequence[int],
    workers: int = 1,
    env_overrides: dict | None = None,
    noise: float | Sequence[float] = 0.0,
) -> list[Demonstration]:
    """Scripted demonstrations on every seed, split over ``workers`` processes; in seed order.

    ``env_overrides``: :class:`rescue_env.envs.approach.ApproachConfig` fields of the episodes.
    ``noise``: one level for every episode or one per seed (see :func:`noise_schedule`).
    """
    positive_int("collect_demonstrations.workers", workers)
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ValueError("collect_demonstrations needs at least one seed, got none")
    levels = noise_levels("noise", noise)
    if not isinstance(levels, tuple):
        levels = noise_schedule(levels, len(seeds))
    elif len(levels) != len(seeds):
        raise ValueError(f"noise needs one level per seed ({len(seeds)}), got {len(levels)}")
    return map_seeds(
        _demo_chunk, seeds, workers, dict(env_overrides or {}), dict(zip(seeds, levels, strict=True))
    )


# -- the dataset ------------------------------------------------------------------------------------


def episode_weights(demos: Sequence[Demonstration], failure_weight: float = 0.0) -> np.ndarray:
    """Per-episode sample weight: 1 for a latch, ``failure_weight`` otherwise."""
    unit_float("failure_weight", failure_weight)
    return np.array([1.0 if d.success else float(failure_weight) for d in demos])


def _kept(demos: Sequence[Demonstration], failure_weight: float) -> tuple[list[Demonstration], np.ndarray]:
    weights = episode_weights(demos, failure_weight)
    kept = [(d, w) for d, w in zip(demos, weights, strict=True) if w > 0]
    if not kept:
        raise ValueError(
            f"none of the {len(demos)} demonstrations has a positive weight (no latch and "
            f"failure_weight={failure_weight!r}): raise bc_max_steps or bc_failure_weight"
        )
    return [d for d, _ in kept], np.array([w for _, w in kept])


def running_returns(rewards: np.ndarray, gamma: float) -> np.ndarray:
    """``R_t = gamma * R_{t-1} + r_t`` from 0: the returns ``VecNormalize`` tracks for its reward scale."""
    out = np.empty(len(rewards))
    acc = 0.0
    for t, r in enumerate(rewards):
        acc = acc * gamma + float(r)
        out[t] = acc
    return out


def discounted_returns(rewards: np.ndarray, gamma: float) -> np.ndarray:
    """``G_t = r_t + gamma * G_{t+1}`` to the episode's end (no bootstrap: kept episodes terminate)."""
    out = np.empty(len(rewards))
    acc = 0.0
    for t in range(len(rewards) - 1, -1, -1):
        acc = float(rewards[t]) + gamma * acc
        out[t] = acc
    return out


def init_normalization(vec_normalize, demos: Sequence[Demonstration], failure_weight: float = 0.0) -> int:
    """Seed ``vec_normalize``'s observation and return statistics with the kept demonstrations.

    Equivalent to ``VecNormalize`` having stepped through them (its ``RunningMeanStd``
    merges batches exactly); returns the number of observations added.
    """
    kept, _ = _kept(demos, failure_weight)
    obs = np.concatenate([d.observations for d in kept]).astype(np.float64)
    if vec_normalize.norm_obs:
        vec_normalize.obs_rms.update(obs)
    if vec_normalize.norm_reward:
        returns = np.concatenate([running_returns(d.rewards, vec_normalize.gamma) for d in kept])
        vec_normalize.ret_rms.update(returns)
    return len(obs)


def normalized_rewards(vec_normalize, rewards: np.ndarray) -> np.ndarray:
    """``rewards`` scaled as ``vec_normalize`` scales them for the learner (identity without norm_reward)."""
    if not vec_normalize.norm_reward:
        return np.asarray(rewards, dtype=np.float64)
    scale = np.sqrt(vec_normalize.ret_rms.var + vec_normalize.epsilon)
    return np.clip(np.asarray(rewards) / scale, -vec_normalize.clip_reward, vec_normalize.clip_reward)


# -- cloning ----------------------------------------------------------------------------------------


def _mean_and_value(policy, obs):
    features = policy.extract_features(obs)
    if policy.share_features_extractor:
        latent_pi, latent_vf = policy.mlp_extractor(features)
    else:
        latent_pi = policy.mlp_extractor.forward_actor(features[0])
        latent_vf = policy.mlp_extractor.forward_critic(features[1])
    return policy.action_net(latent_pi), policy.value_net(latent_vf).squeeze(-1), latent_pi


def action_error(model, observations: np.ndarray, actions: np.ndarray) -> float:
    """Mean squared error (per component) of the deterministic action, the policy's mean clipped to
    the action box as ``predict`` clips it, against ``actions``, on normalised observations."""
    import torch

    low, high = model.action_space.low, model.action_space.high
    with torch.no_grad():
        obs = torch.as_tensor(np.asarray(observations, dtype=np.float32))
        mean, _, _ = _mean_and_value(model.policy, obs)
    executed = np.clip(mean.numpy(), low, high)
    return float(np.mean((executed - np.asarray(actions, dtype=np.float32)) ** 2))


def set_action_std(model, observations: np.ndarray, std: float) -> float:
    """Set the policy's exploration so each action component's standard deviation is about ``std``.

    Gaussian policy: ``log_std = log(std)``. gSDE: the action noise is ``latent @ W`` with
    ``W ~ N(0, exp(log_std)^2)``, so its variance is ``exp(2 log_std) * |latent|^2``; a uniform
    ``log_std = log(std) - log(rms |latent|)`` over ``observations`` gives ``std`` on average.
    Returns the ``log_std`` set.
    """
    import torch
    from stable_baselines3.common.distributions import StateDependentNoiseDistribution

    positive_float("std", std)
    policy = model.policy
    with torch.no_grad():
        value = math.log(std)
        if isinstance(policy.action_dist, StateDependentNoiseDistribution):
            _, _, latent = _mean_and_value(
                policy, torch.as_tensor(np.asarray(observations, dtype=np.float32))
            )
            value -= 0.5 * math.log(max(float((latent**2).sum(dim=1).mean()), 1e-12))
        policy.log_std.fill_(value)
        if isinstance(policy.action_dist, StateDependentNoiseDistribution):
            policy.reset_noise(getattr(model, "n_envs", 1))
    return value


@dataclass(frozen=True)
class CloneResult:
    """What :func:`behaviour_clone` did (all errors on the kept, normalised training data)."""

    episodes: int
    kept_episodes: int
    samples: int
    epochs: int
    action_mse_before: float
    action_mse_after: float
    value_mse_after: float
    log_std: float
    wall_time_s: float


def behaviour_clone(
    model,
    vec_normalize,
    demos: Sequence[Demonstration],
    *,
    epochs: int = 30,
    batch_size: int = 256,
    learning_rate: float = 1e-3,
    failure_weight: float = 0.0,
    action_std: float = 0.1,
    seed: int = 0,
) -> CloneResult:
    """Fit ``model`` (an SB3 PPO) to the demonstrations (see the module docstring).

    ``vec_normalize`` supplies the observation and reward scaling (call
    :func:`init_normalization` first). The actor's mean action is fitted by
    weighted mean squared error, the value net to the discounted normalised returns
    (``vec_normalize.gamma``), both with Adam for ``epochs`` passes; then
    :func:`set_action_std` sets the exploration to ``action_std``.
    """
    positive_int("behaviour_clone.epochs", epochs)
    positive_int("behaviour_clone.batch_size", batch_size)
    positive_float("behaviour_clone.learning_rate", learning_rate)
    start = time.perf_counter()
    kept, obs, actions, returns, sample_w = _cloning_data(vec_normalize, demos, failure_weight)
    before = action_error(model, obs, actions)
    value_mse = _fit(model.policy, obs, actions, returns, sample_w, epochs, batch_size, learning_rate, seed)
    after = action_error(model, obs, actions)
    log_std = set_action_std(model, obs, action_std)
    return CloneResult(
        episodes=len(demos),
        kept_episodes=len(kept),
        samples=len(obs),
        epochs=epochs,
        action_mse_before=before,
        action_mse_after=after,
        value_mse_after=value_mse,
        log_std=log_std,
        wall_time_s=time.perf_counter() - start,
    )


def _cloning_data(
    vec_normalize, demos: Sequence[Demonstration], failure_weight: float
) -> tuple[list[Demonstration], np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The kept demonstrations and, over all their steps (float32): normalised observations, action
    labels, discounted normalised returns and sample weights."""
    kept, weights = _kept(demos, failure_weight)
    obs = np.concatenate([vec_normalize.normalize_obs(d.observations) for d in kept]).astype(np.float32)
    actions = np.concatenate([d.actions for d in kept]).astype(np.float32)
    returns = np.concatenate(
        [discounted_returns(normalized_rewards(vec_normalize, d.rewards), vec_normalize.gamma) for d in kept]
    ).astype(np.float32)
    sample_w = np.concatenate([np.full(d.steps, w) for d, w in zip(kept, weights, strict=True)]).astype(
        np.float32
    )
    return kept, obs, actions, returns, sample_w


def _fit(
    policy,
    obs: np.ndarray,
    actions: np.ndarray,
    returns: np.ndarray,
    sample_w: np.ndarray,
    epochs: int,
    batch_size: int,
    learning_rate: float,
    seed: int,
) -> float:
    """Adam on the weighted actor and value losses, minibatches shuffled by a generator seeded with
    ``seed``; returns the value net's weighted mean squared error afterwards."""
    import torch

    policy.set_training_mode(True)
    params = [
        *policy.mlp_extractor.parameters(),
        *policy.action_net.parameters(),
        *policy.value_net.parameters(),
    ]
    optimizer = torch.optim.Adam(params, lr=learning_rate)
    generator = torch.Generator().manual_seed(int(seed))
    obs_t, act_t = torch.as_tensor(obs), torch.as_tensor(actions)
    ret_t, w_t = torch.as_tensor(returns), torch.as_tensor(sample_w)
    n = len(obs_t)
    for _ in range(epochs):
        order = torch.randperm(n, generator=generator)
        for k in range(0, n, batch_size):
            idx = order[k : k + batch_size]
            mean, value, _ = _mean_and_value(policy, obs_t[idx])
            w = w_t[idx]
            actor_loss = (w * ((mean - act_t[idx]) ** 2).sum(dim=1)).sum() / w.sum()
            value_loss = (w * (value - ret_t[idx]) ** 2).sum() / w.sum()
            optimizer.zero_grad()
            (actor_loss + value_loss).backward()
            optimizer.step()
    policy.set_training_mode(False)
    with torch.no_grad():
        _, value, _ = _mean_and_value(policy, obs_t)
        return float((w_t * (value - ret_t) ** 2).sum() / w_t.sum())


__all__ = [
    "ARMED_TOW",
    "BC_SEED_BASE",
    "CloneResult",
    "Demonstration",
    "action_error",
    "behaviour_clone",
    "collect_demonstrations",
    "discounted_returns",
    "episode_weights",
    "init_normalization",
    "noise_schedule",
    "normalized_rewards",
    "record_demonstration",
    "running_returns",
    "set_action_std",
]
