"""Learned rescuer policies: loading and running Stable-Baselines3 models as mission rescuers.

Two kinds of model drive a rescuer:

* **goal policies**, trained on ``RoverRescue/ApproachGoal-v0``
  (:mod:`rescue_env.envs.approach_goal`): a Dict observation space
  (``observation``, ``achieved_goal``, ``desired_goal``) and a 2-D action
  (throttle, steer). :class:`LearnedRescuer` turns one mission observation into
  the task's observation (:func:`rescue_env.envs.approach_goal.goal_observation_at`),
  asks the model, and returns ``[throttle, steer, +1]`` (the claw armed, as in the
  task), holding each action for the task's ``action_repeat`` mission steps.
  What it needs of the task (:class:`GoalTaskSpec`: the claw's body-frame x, the
  dock gap, the height patch size, the action repeat) is read from the
  ``"goal_task"`` entry of ``NAME.json`` beside the model ``NAME.zip``, else of
  the ``training.json`` of its ``rover-rescue train`` folder (the model's folder,
  or for a model in ``checkpoints/`` the folder above), else taken from the task's defaults
  (:class:`rescue_env.envs.approach_goal.ApproachGoalConfig`,
  :func:`rescue_env.envs.approach_goal_config.goal_mission_config`). Goal policies
  train on raw observations: no statistics file.
* **flat policies**, trained on ``RoverRescue/Approach-v0`` (the shipped
  behaviour clone): described below.

A trained flat approach policy is two files side by side: the SB3 model
``NAME.zip`` and the observation-normalisation statistics it was trained with,
``NAME_vecnormalize.pkl`` (a pickled :class:`stable_baselines3.common.vec_env.VecNormalize`
without its environment). The policy is useless without the statistics: it
was trained on normalised observations. :class:`LearnedRescuer` bundles both
and maps one raw mission observation to one action, with the same call
signature as the scripted rescuer (observation -> action), so the demo, the
evaluator and Mission-v0 users can swap one for the other::

    from agents.learned import LearnedRescuer
    rescuer = LearnedRescuer.load("learned")  # the shipped SAC + HER goal policy
    action = rescuer(obs["rover_0"])           # float32 (3,): throttle, steer, tow

    # or as the rescuer behaviour of the scripted team in Mission-v0:
    team = ScriptedTeam.for_env(env, rescuer_factory=learned_rescuer_factory("learned"))

The policy was trained for the approach only (an Approach-v0 episode ends when
the claw latches): in the full mission the scripted team runs it as its
rescuer behaviour until the latch and then tows and releases with the scripted
rescuer (:class:`agents.scripted.behaviours.team.ScriptedTeam`, ``rescuer_factory``).

The shipped policies live in ``agents/policies/`` (package data): the
behaviour clone (``"clone"``) is ``approach_ppo.zip``,
``approach_ppo_vecnormalize.pkl`` and ``approach_ppo.json`` (how it was
trained, with the command that reproduces it); ``"learned"`` names
:data:`SHIPPED_POLICY`, a goal policy (``approach_goal_sac.zip`` and ``.json``).
"""

from __future__ import annotations

import json
import pickle
import re
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from detector.validation import finite_float, non_negative_float, positive_int, required, validate_fields
from rescue_env.mission.docking_goal import policy_indices
from rescue_env.mission.observation import LEGACY_OBS_SIZE, OBS_SIZE, without_dock

#: Folder of the shipped policies (package data).
POLICY_DIR = Path(__file__).resolve().parent / "policies"
#: Base name of the shipped behaviour clone (PPO on Approach-v0) inside :data:`POLICY_DIR`.
CLONE_POLICY = "approach_ppo"
#: Base name inside :data:`POLICY_DIR` of the policy ``"learned"`` names: SAC + HER on the goal task,
#: trained from reward alone (its JSON records the command, the wall time and the evaluation).
SHIPPED_POLICY = "approach_goal_sac"
#: Suffix that names a model's VecNormalize statistics: ``NAME.zip`` -> ``NAME_vecnormalize.pkl``.
VECNORMALIZE_SUFFIX = "_vecnormalize.pkl"
ALGORITHMS = ("ppo", "sac", "tqc")
#: The keys of a goal policy's observation.
GOAL_KEYS = ("observation", "achieved_goal", "desired_goal")
#: The key of the goal task's numbers in a model's JSON or its run's training.json.
GOAL_TASK_KEY = "goal_task"
#: The tow command of a goal policy's actions: the claw armed, as in the goal task.
ARMED_TOW = 1.0


@dataclass(frozen=True)
class GoalTaskSpec:
    """What a goal policy needs of its task to drive from mission observations.

    Attributes:
        claw_x_m: body-frame x (m, forward positive) of the rescuer's claw (its rear tow point).
        dock_gap_m: distance (m) of the docked claw out from the hook.
        height_patch_size: cells per side of the observation's height patch.
        action_repeat: mission control steps each action holds for.
    """

    claw_x_m: float = required(finite_float)
    dock_gap_m: float = required(non_negative_float)
    height_patch_size: int = required(positive_int)
    action_repeat: int = required(positive_int)

    def __post_init__(self) -> None:
        validate_fields(self)

    @classmethod
    def from_config(cls, config: Any = None) -> GoalTaskSpec:
        """The numbers of an :class:`~rescue_env.envs.approach_goal.ApproachGoalConfig`
        (``None``: the task's defaults)."""
        from rescue_env.envs.approach_goal import ApproachGoalConfig, rescuer_claw_x_m

        config = ApproachGoalConfig() if config is None else config
        mission = config.mission_config
        return cls(
            claw_x_m=rescuer_claw_x_m(mission),
            dock_gap_m=mission.rules.dock_gap_m,
            height_patch_size=mission.height_patch_size,
            action_repeat=config.action_repeat,
        )

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> GoalTaskSpec:
        if not isinstance(data, Mapping):
            raise ValueError(f"a goal task entry must be a mapping, got {data!r}")
        return cls(**{k: data[k] for k in ("claw_x_m", "dock_gap_m", "height_patch_size", "action_repeat")})

    def to_dict(self) -> dict:
        return asdict(self)


def goal_task_spec_for(model_path: str | Path) -> GoalTaskSpec:
    """The :class:`GoalTaskSpec` of the goal policy at ``model_path`` (see the module docstring):
    ``NAME.json``'s, else the run folder's ``training.json``'s, else the task's defaults."""
    model_path = Path(model_path)
    candidates = [model_path.with_suffix(".json"), model_path.parent / "training.json"]
    if model_path.parent.name == "checkpoints":
        candidates.append(model_path.parent.parent / "training.json")
    for path in candidates:
        if path.is_file():
            entry = json.loads(path.read_text()).get(GOAL_TASK_KEY)
            if entry is not None:
                return GoalTaskSpec.from_dict(entry)
    return GoalTaskSpec.from_config()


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

    ``"learned"`` is the shipped policy (:data:`SHIPPED_POLICY`), ``"clone"`` the shipped
    behaviour clone (:data:`CLONE_POLICY`); a ``.zip`` path is taken as is; a folder
    (a ``rover-rescue train`` output) means its ``best_model.zip``, else its
    ``final_model.zip``. Raises ``ValueError`` when nothing is there.
    """
    shipped = {"learned": SHIPPED_POLICY, "clone": CLONE_POLICY}
    if str(policy) in shipped:
        path = POLICY_DIR / f"{shipped[str(policy)]}.zip"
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
        if path.suffix == ".zip" or len(path.parts) > 1:
            raise ValueError(f"policy file {str(policy)!r} does not exist")
        raise ValueError(
            f"policy {str(policy)!r} is not 'learned', 'clone', 'scripted', a model .zip or a train folder"
        )
    return path


def _algorithm_class(model_path: Path, algo: str | None):
    from sb3_contrib import TQC
    from stable_baselines3 import PPO, SAC

    classes = {"ppo": PPO, "sac": SAC, "tqc": TQC}
    if algo is not None:
        if algo not in classes:
            raise ValueError(f"algo must be one of {ALGORITHMS} or None, got {algo!r}")
        return classes[algo]
    meta = model_path.with_suffix(".json")
    if meta.is_file():
        name = json.loads(meta.read_text()).get("algo")
        if name in classes:
            return classes[name]
    # SB3 stores the policy class's module in the zip's "data" JSON: SAC's and TQC's policies live
    # in their algorithm's module, PPO's in stable_baselines3.common.policies.
    import zipfile

    try:
        with zipfile.ZipFile(model_path) as archive:
            data = json.loads(archive.read("data").decode("utf-8"))
        module = str(data["policy_class"]["__module__"])
    except (zipfile.BadZipFile, KeyError, ValueError, TypeError) as exc:
        raise ValueError(f"{model_path}: not a Stable-Baselines3 model ({exc})") from None
    if module.startswith("sb3_contrib.tqc"):
        return TQC
    return SAC if module.startswith("stable_baselines3.sac") else PPO


def load_model(path: Path, algo: str | None = None):
    """The SB3 model at ``path`` on the CPU, for acting only.

    An off-policy model is loaded with a one-transition replay buffer in place of its own
    (which may be a ``HerReplayBuffer``, which cannot be built without the training env).
    """
    cls = _algorithm_class(path, algo)
    from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

    kwargs: dict[str, Any] = {"device": "cpu"}
    if issubclass(cls, OffPolicyAlgorithm):
        kwargs["custom_objects"] = {"replay_buffer_class": None, "replay_buffer_kwargs": {}, "buffer_size": 1}
    try:
        return cls.load(str(path), **kwargs)
    except Exception as exc:  # a truncated or foreign zip fails anywhere inside SB3's loader
        raise ValueError(
            f"{path}: cannot load the {cls.__name__} model ({type(exc).__name__}: {exc})"
        ) from exc


def is_goal_model(model: Any) -> bool:
    """The model was trained on the goal task: a Dict observation with the goal keys."""
    spaces = getattr(getattr(model, "observation_space", None), "spaces", None)
    return isinstance(spaces, Mapping) and set(spaces) == set(GOAL_KEYS)


class LearnedRescuer:
    """An SB3 policy as a mission rescuer, ``mission observation -> action`` (see the module docstring).

    Args:
        model: a loaded SB3 model (``PPO``, ``SAC`` or ``TQC``). A goal policy: a Dict
            observation space with the keys :data:`GOAL_KEYS` and a (2,) action. A flat
            policy: the mission's observation (``OBS_SIZE`` float32 components), or the layout
            before the ``dock`` block (``LEGACY_OBS_SIZE``: the mission observation is then
            passed through :func:`rescue_env.mission.observation.without_dock`).
        normalizer: the ``VecNormalize`` a flat policy was trained with (only its observation
            statistics are used), or ``None`` for a model trained on raw observations.
        deterministic: use the policy's mean action (True) or sample from it.
        task: a goal policy's :class:`GoalTaskSpec` (``None``: the task's defaults).

    Attributes:
        goal: the model is a goal policy.
        legacy: a flat policy reading the layout before the ``dock`` block.
    """

    def __init__(
        self,
        model: Any,
        normalizer: Any | None = None,
        deterministic: bool = True,
        task: GoalTaskSpec | None = None,
    ) -> None:
        self.model = model
        self.deterministic = bool(deterministic)
        self.goal = is_goal_model(model)
        self.legacy = False
        self.task: GoalTaskSpec | None = None
        if self.goal:
            self._init_goal(model, normalizer, task)
        else:
            shape = getattr(getattr(model, "observation_space", None), "shape", None)
            if shape not in ((OBS_SIZE,), (LEGACY_OBS_SIZE,)):
                raise ValueError(
                    f"model observation shape must be ({OBS_SIZE},) or the older "
                    f"({LEGACY_OBS_SIZE},), or a Dict with keys {GOAL_KEYS}, got {shape}"
                )
            self.legacy = shape == (LEGACY_OBS_SIZE,)
        self.normalizer = normalizer
        if normalizer is not None:
            normalizer.training = False  # frozen statistics: evaluation never updates them
        self._held: np.ndarray | None = None
        self._hold_left = 0

    def _init_goal(self, model: Any, normalizer: Any | None, task: GoalTaskSpec | None) -> None:
        action_shape = getattr(getattr(model, "action_space", None), "shape", None)
        if action_shape != (2,):
            raise ValueError(
                f"a goal policy's action must have shape (2,) (throttle, steer), got {action_shape}"
            )
        if normalizer is not None:
            raise ValueError("a goal policy takes raw observations: pass no normalizer")
        if task is not None and not isinstance(task, GoalTaskSpec):
            raise ValueError(f"task must be a GoalTaskSpec or None, got {task!r}")
        self.task = task if task is not None else GoalTaskSpec.from_config()
        self._index = policy_indices(self.task.height_patch_size)
        shape = model.observation_space.spaces["observation"].shape
        if shape != (len(self._index),):
            raise ValueError(
                f"the model's observation has shape {shape}, the task's with a {self.task.height_patch_size}"
                f"-cell height patch ({len(self._index)},): its GoalTaskSpec does not match it"
            )

    @classmethod
    def load(cls, policy: str | Path = "learned", algo: str | None = None, deterministic: bool = True):
        """Load ``"learned"``, ``"clone"`` (the shipped policies), a model ``.zip`` or a train folder.

        A flat policy's VecNormalize statistics are read from ``NAME_vecnormalize.pkl`` beside
        the model when present; a goal policy's task numbers as :func:`goal_task_spec_for` finds them.
        """
        path = resolve_policy_path(policy)
        model = load_model(path, algo)
        goal = is_goal_model(model)
        normalizer = None if goal else load_normalizer(stats_path_for(path))  # names its own file
        try:
            if goal:
                return cls(model, deterministic=deterministic, task=goal_task_spec_for(path))
            return cls(model, normalizer, deterministic=deterministic)
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from exc  # name the file whose model does not fit

    def reset(self, env: Any = None) -> None:
        """Start of an episode (or of a rescue): a goal policy drops the action it was holding."""
        self._held = None
        self._hold_left = 0

    def normalize(self, observation: np.ndarray) -> np.ndarray:
        """A flat policy's input: the observation as the network sees it (VecNormalize's transform)."""
        if self.goal:
            raise ValueError("a goal policy sees goal_observation(...) of the mission observation")
        obs = _check_observations(observation)
        if self.legacy:
            obs = without_dock(obs)
        if self.normalizer is None:
            return obs
        return self.normalizer.normalize_obs(obs).astype(np.float32)

    def goal_observation(self, observation: np.ndarray) -> dict:
        """A goal policy's input: the task's observation dict of mission observation(s)."""
        from rescue_env.envs.approach_goal import goal_observation_at

        task = self.task
        if task is None:
            raise ValueError("a flat policy has no goal observation; see normalize()")
        return goal_observation_at(
            _check_observations(observation), task.claw_x_m, task.dock_gap_m, self._index
        )

    def drive(self, goal_observation: Mapping[str, np.ndarray]) -> np.ndarray:
        """A goal policy's (throttle, steer), float32 in [-1, 1], for the task's observation(s)."""
        if not self.goal:
            raise ValueError("drive() needs a goal policy; a flat policy maps mission observations")
        action, _ = self.model.predict(dict(goal_observation), deterministic=self.deterministic)
        return np.clip(np.asarray(action, dtype=np.float32), -1.0, 1.0)

    def act_batch(self, observations: np.ndarray) -> np.ndarray:
        """Actions (N, 3) float32 in [-1, 1] for mission observations (N, OBS_SIZE), each decided
        afresh (a goal policy's hold is :meth:`__call__`'s)."""
        obs = _check_observations(observations)
        if obs.ndim != 2:
            raise ValueError(f"observations must have shape (N, {OBS_SIZE}), got {obs.shape}")
        if self.goal:
            drive = self.drive(self.goal_observation(obs))
            return np.concatenate([drive, np.full((len(drive), 1), ARMED_TOW, np.float32)], axis=1)
        action, _ = self.model.predict(self.normalize(obs), deterministic=self.deterministic)
        return np.clip(np.asarray(action, dtype=np.float32), -1.0, 1.0)

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        """The action (3,) float32 in [-1, 1] for one mission observation (OBS_SIZE,).

        A goal policy decides every ``action_repeat`` calls (counted from :meth:`reset`) and
        repeats its action in between, as the goal task holds it.
        """
        obs = _check_observations(observation)
        if obs.ndim != 1:
            raise ValueError(f"observation must have shape ({OBS_SIZE},), got {obs.shape}")
        if not self.goal:
            return self.act_batch(obs[None])[0]
        assert self.task is not None
        if self._held is None or self._hold_left == 0:
            throttle, steer = self.drive(self.goal_observation(obs))
            self._held = np.array([throttle, steer, ARMED_TOW], dtype=np.float32)
            self._hold_left = self.task.action_repeat
        self._hold_left -= 1
        return self._held.copy()

    #: ``agents.scripted.behaviours.team.RolePolicy``'s name for the same call.
    act = __call__


def learned_rescuer_factory(policy: str | Path = "learned", deterministic: bool = True):
    """``agent -> LearnedRescuer`` for ``ScriptedTeam(..., rescuer_factory=...)``: the model is loaded
    once and shared; each rover gets its own rescuer (a goal policy's held action is per rover)."""
    loaded = LearnedRescuer.load(policy, deterministic=deterministic)

    def factory(agent: str) -> LearnedRescuer:
        return LearnedRescuer(loaded.model, loaded.normalizer, loaded.deterministic, loaded.task)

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

    try:
        with path.open("rb") as handle:
            normalizer = pickle.load(handle)
    except (pickle.UnpicklingError, EOFError, AttributeError, ImportError, ValueError, TypeError) as exc:
        raise ValueError(
            f"{path}: not readable VecNormalize statistics ({type(exc).__name__}: {exc})"
        ) from None
    if not isinstance(normalizer, VecNormalize):
        raise ValueError(f"{path} does not hold VecNormalize statistics (got {type(normalizer).__name__})")
    normalizer.training = False
    return normalizer


def shipped_metadata() -> dict:
    """The shipped policy's training metadata (``NAME.json`` of :data:`SHIPPED_POLICY`)."""
    path = POLICY_DIR / f"{SHIPPED_POLICY}.json"
    if not path.is_file():
        raise ValueError(f"the shipped policy's metadata is missing: {path}")
    return json.loads(path.read_text())


__all__ = [
    "ALGORITHMS",
    "ARMED_TOW",
    "CLONE_POLICY",
    "GOAL_KEYS",
    "GOAL_TASK_KEY",
    "POLICY_DIR",
    "SHIPPED_POLICY",
    "GoalTaskSpec",
    "LearnedRescuer",
    "goal_task_spec_for",
    "is_goal_model",
    "load_model",
    "learned_rescuer_factory",
    "load_normalizer",
    "resolve_policy_path",
    "shipped_metadata",
    "stats_path_for",
]
