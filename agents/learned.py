"""Learned rescuer policies: loading and running Stable-Baselines3 models with their VecNormalize statistics.

A trained approach policy is two files side by side: the SB3 model
``NAME.zip`` and the observation-normalisation statistics it was trained with,
``NAME_vecnormalize.pkl`` (a pickled :class:`stable_baselines3.common.vec_env.VecNormalize`
without its environment). The policy is useless without the statistics: it
was trained on normalised observations. :class:`LearnedRescuer` bundles both
and maps one raw mission observation to one action, with the same call
signature as the scripted rescuer (observation -> action), so the demo, the
evaluator and Mission-v0 users can swap one for the other::

    from agents.learned import LearnedRescuer
    rescuer = LearnedRescuer.load("learned")  # the shipped PPO policy
    action = rescuer(obs["rover_0"])           # float32 (3,): throttle, steer, tow

    # or as the rescuer behaviour of the scripted team in Mission-v0:
    team = ScriptedTeam.for_env(env, rescuer_factory=learned_rescuer_factory("learned"))

The policy was trained for the approach only (an Approach-v0 episode ends when
the claw latches): in the full mission the scripted team runs it as its
rescuer behaviour until the latch and then tows and releases with the scripted
rescuer (:class:`agents.scripted.behaviours.team.ScriptedTeam`, ``rescuer_factory``).

The shipped policy lives in ``agents/policies/`` (package data):
``approach_ppo.zip``, ``approach_ppo_vecnormalize.pkl`` and
``approach_ppo.json`` (how it was trained, with the command that reproduces it).
"""

from __future__ import annotations

import json
import pickle
import re
from pathlib import Path
from typing import Any

import numpy as np

from rescue_env.mission.observation import LEGACY_OBS_SIZE, OBS_SIZE, without_dock

#: Folder of the shipped policies (package data).
POLICY_DIR = Path(__file__).resolve().parent / "policies"
#: Base name of the shipped PPO approach policy inside :data:`POLICY_DIR`.
SHIPPED_POLICY = "approach_ppo"
#: Suffix that names a model's VecNormalize statistics: ``NAME.zip`` -> ``NAME_vecnormalize.pkl``.
VECNORMALIZE_SUFFIX = "_vecnormalize.pkl"
ALGORITHMS = ("ppo", "sac")


def stats_path_for(model_path: str | Path) -> Path:
    """Where the VecNormalize statistics of the model at ``model_path`` (``NAME.zip``) live:
    ``NAME_vecnormalize.pkl``, or for an SB3 checkpoint ``P_<N>_steps.zip`` its
    ``P_vecnormalize_<N>_steps.pkl``."""
    model_path = Path(model_path)
    default = model_path.with_name(model_path.stem + VECNORMALIZE_SUFFIX)
    checkpoint = re.fullmatch(r"(.+)_(\d+)_steps", model_path.stem)
    if checkpoint is not None and not default.is_file():
        return model_path.with_name(f"{checkpoint[1]}_vecnormalize_{checkpoint[2]}_steps.pkl")
    return default


def resolve_policy_path(policy: str | Path) -> Path:
    """The model file a policy spec names.

    ``"learned"`` is the shipped policy; a ``.zip`` path is taken as is; a folder
    (a ``rover-rescue train`` output) means its ``best_model.zip``, else its
    ``final_model.zip``. Raises ``ValueError`` when nothing is there.
    """
    if str(policy) == "learned":
        path = POLICY_DIR / f"{SHIPPED_POLICY}.zip"
        if not path.is_file():
            raise ValueError(f"the shipped policy is missing: {path} (reinstall the package)")
        return path
    path = Path(policy)
    if path.is_dir():
        for name in ("best_model.zip", "final_model.zip"):
            if (path / name).is_file():
                return path / name
        raise ValueError(f"policy folder {str(path)!r} holds neither best_model.zip nor final_model.zip")
    if path.suffix != ".zip" and path.with_suffix(".zip").is_file():
        path = path.with_suffix(".zip")
    if not path.is_file():
        raise ValueError(
            f"policy {str(policy)!r} is not 'learned', 'scripted', a model .zip or a train folder"
        )
    return path


def _algorithm_class(model_path: Path, algo: str | None):
    from stable_baselines3 import PPO, SAC

    classes = {"ppo": PPO, "sac": SAC}
    if algo is not None:
        if algo not in classes:
            raise ValueError(f"algo must be one of {ALGORITHMS} or None, got {algo!r}")
        return classes[algo]
    meta = model_path.with_suffix(".json")
    if meta.is_file():
        name = json.loads(meta.read_text()).get("algo")
        if name in classes:
            return classes[name]
    # SB3 stores the policy class in the zip; PPO's policies have a value net, SAC's have critics.
    import zipfile

    with zipfile.ZipFile(model_path) as archive:
        data = archive.read("data").decode("utf-8", errors="replace")
    return SAC if '"critic' in data or "SACPolicy" in data else PPO


class LearnedRescuer:
    """An SB3 policy plus its observation normalisation, as ``observation -> action``.

    Args:
        model: a loaded SB3 model (``PPO`` or ``SAC``) whose observation space is the
            mission's (``OBS_SIZE`` float32 components), or the layout before the ``dock``
            block (``LEGACY_OBS_SIZE``: the mission observation is then passed through
            :func:`rescue_env.mission.observation.without_dock`).
        normalizer: the ``VecNormalize`` it was trained with (only its observation
            statistics are used), or ``None`` for a model trained on raw observations.
        deterministic: use the policy's mean action (True) or sample from it.
    """

    def __init__(self, model: Any, normalizer: Any | None = None, deterministic: bool = True) -> None:
        shape = getattr(getattr(model, "observation_space", None), "shape", None)
        if shape not in ((OBS_SIZE,), (LEGACY_OBS_SIZE,)):
            raise ValueError(
                f"model observation shape must be ({OBS_SIZE},) or the older "
                f"({LEGACY_OBS_SIZE},), got {shape}"
            )
        self.legacy = shape == (LEGACY_OBS_SIZE,)
        self.model = model
        self.normalizer = normalizer
        self.deterministic = bool(deterministic)
        if normalizer is not None:
            normalizer.training = False  # frozen statistics: evaluation never updates them

    @classmethod
    def load(cls, policy: str | Path = "learned", algo: str | None = None, deterministic: bool = True):
        """Load ``"learned"`` (the shipped policy), a model ``.zip`` or a train output folder.

        The VecNormalize statistics are read from ``NAME_vecnormalize.pkl`` beside the
        model when present.
        """
        path = resolve_policy_path(policy)
        model = _algorithm_class(path, algo).load(str(path), device="cpu")
        normalizer = load_normalizer(stats_path_for(path))
        return cls(model, normalizer, deterministic=deterministic)

    def reset(self, env: Any = None) -> None:
        """Start of an episode; a feed-forward policy keeps no state (same interface as scripted ones)."""

    def normalize(self, observation: np.ndarray) -> np.ndarray:
        """The observation as the network sees it (VecNormalize's transform, or unchanged)."""
        obs = _check_observations(observation)
        if self.legacy:
            obs = without_dock(obs)
        if self.normalizer is None:
            return obs
        return self.normalizer.normalize_obs(obs).astype(np.float32)

    def act_batch(self, observations: np.ndarray) -> np.ndarray:
        """Actions (N, 3) float32 in [-1, 1] for observations (N, OBS_SIZE)."""
        obs = _check_observations(observations)
        if obs.ndim != 2:
            raise ValueError(f"observations must have shape (N, {OBS_SIZE}), got {obs.shape}")
        action, _ = self.model.predict(self.normalize(obs), deterministic=self.deterministic)
        return np.clip(np.asarray(action, dtype=np.float32), -1.0, 1.0)

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        """The action (3,) float32 in [-1, 1] for one mission observation (OBS_SIZE,)."""
        obs = _check_observations(observation)
        if obs.ndim != 1:
            raise ValueError(f"observation must have shape ({OBS_SIZE},), got {obs.shape}")
        return self.act_batch(obs[None])[0]

    #: ``agents.scripted.behaviours.team.RolePolicy``'s name for the same call.
    act = __call__


def learned_rescuer_factory(policy: str | Path = "learned", deterministic: bool = True):
    """``agent -> LearnedRescuer`` for ``ScriptedTeam(..., rescuer_factory=...)``: the model is loaded
    once and shared (a feed-forward policy keeps no per-rover state)."""
    rescuer = LearnedRescuer.load(policy, deterministic=deterministic)

    def factory(agent: str) -> LearnedRescuer:
        return rescuer

    return factory


def _check_observations(observation: Any) -> np.ndarray:
    try:
        obs = np.asarray(observation, dtype=np.float32)
    except (TypeError, ValueError):
        raise ValueError(f"observation must be numbers, got {type(observation).__name__}") from None
    if obs.ndim not in (1, 2) or obs.shape[-1] != OBS_SIZE:
        raise ValueError(f"observation must have shape ({OBS_SIZE},) or (N, {OBS_SIZE}), got {obs.shape}")
    if not np.all(np.isfinite(obs)):
        raise ValueError("observation must be finite (found NaN or inf)")
    return obs


def load_normalizer(path: str | Path):
    """The VecNormalize pickled at ``path`` (without an environment), or None if there is none."""
    path = Path(path)
    if not path.is_file():
        return None
    from stable_baselines3.common.vec_env import VecNormalize

    with path.open("rb") as handle:
        normalizer = pickle.load(handle)
    if not isinstance(normalizer, VecNormalize):
        raise ValueError(f"{path} does not hold VecNormalize statistics (got {type(normalizer).__name__})")
    normalizer.training = False
    return normalizer


def shipped_metadata() -> dict:
    """The shipped policy's training metadata (``approach_ppo.json``)."""
    path = POLICY_DIR / f"{SHIPPED_POLICY}.json"
    if not path.is_file():
        raise ValueError(f"the shipped policy's metadata is missing: {path}")
    return json.loads(path.read_text())


__all__ = [
    "POLICY_DIR",
    "SHIPPED_POLICY",
    "LearnedRescuer",
    "learned_rescuer_factory",
    "load_normalizer",
    "resolve_policy_path",
    "shipped_metadata",
    "stats_path_for",
]
