"""Interrupted training and ``rover-rescue train --resume DIR``.

SIGINT (Ctrl-C) or SIGTERM (a scheduler's preemption) during ``model.learn``
stops the loop at the next env step (:class:`StopOnSignal`); the run then
saves ``DIR/resume/``: the model, the replay buffer of an off-policy
algorithm (HER's included), the VecNormalize statistics, the RNG states of
Python, numpy and torch, and ``state.json`` (schema version, the step count,
the run's configuration, the best evaluation score, the wall time so far),
written last, so a ``resume/`` folder with a ``state.json`` is complete. The
command then exits with status 128 + the signal number.

``--resume DIR`` rebuilds the run from ``state.json``: the same settings, the
model and buffer restored, the evaluation history (``eval/evaluations.npz``)
and best score carried on, the Monitor logs appended to, and trains to the
requested total of env steps. The resumed workers are seeded with
``seed + steps done`` (the interrupted episodes are not replayed), so a
resumed run follows the uninterrupted one up to that noise.
"""

from __future__ import annotations

import json
import pickle
import random
import shutil
import signal
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.vec_env import VecNormalize

from agents.training.callbacks import load_evaluations, save_atomic
from agents.training.config import TrainConfig
from agents.training.run_record import jsonable
from rescue_env.data.atomic import atomic_path, write_json_atomic

RESUME_DIR = "resume"
SCHEMA_VERSION = 1
_STATE_KEYS = ("schema_version", "num_timesteps", "signal", "config", "best_score", "wall_time_s")


class StopOnSignal(BaseCallback):
    """Ends the learning loop at the next step after SIGINT or SIGTERM (``signal_received``).

    The handlers are installed for the loop only and the previous ones restored after it, so a
    second Ctrl-C outside the loop behaves as usual.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        super().__init__(verbose=0)
        self.signal_received: int | None = None
        self._previous: dict[int, Any] = {}

    def _on_training_start(self) -> None:
        for signum in self.SIGNALS:
            self._previous[signum] = signal.signal(signum, self._handle)

    def _handle(self, signum: int, frame: Any) -> None:
        self.signal_received = signum

    def _on_step(self) -> bool:
        return self.signal_received is None

    def _on_training_end(self) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        self._previous = {}


def save_resume_state(
    run_dir: Path,
    model: BaseAlgorithm,
    train_env: Any,
    config: TrainConfig,
    signum: int,
    best_score: Any,
    wall_time_s: float,
) -> Path:
    """Write ``run_dir/resume/`` (see the module docstring); returns the folder."""
    folder = Path(run_dir) / RESUME_DIR
    save_atomic(model, folder / "model.zip")  # SB3 leaves the replay buffer out of it
    if isinstance(model, OffPolicyAlgorithm) and model.replay_buffer is not None:
        with atomic_path(folder / "replay_buffer.pkl") as tmp:
            model.save_replay_buffer(tmp)
    if isinstance(train_env, VecNormalize):
        save_atomic(train_env, folder / "vecnormalize.pkl")
    # SB3 seeds and draws from the legacy global numpy RNG (set_random_seed), so that is the state.
    numpy_state = np.random.get_state()  # noqa: NPY002
    rng = {"python": random.getstate(), "numpy": numpy_state, "torch": torch.get_rng_state()}
    with atomic_path(folder / "rng.pkl") as tmp:
        tmp.write_bytes(pickle.dumps(rng))
    state = {
        "schema_version": SCHEMA_VERSION,
        "num_timesteps": int(model.num_timesteps),
        "signal": signal.Signals(signum).name,
        "config": jsonable(asdict(config)),
        "best_score": best_score,
        "wall_time_s": round(float(wall_time_s), 3),
    }
    write_json_atomic(folder / "state.json", state)  # last: its presence marks a complete folder
    return folder


def load_resume_state(run_dir: str | Path) -> dict:
    """``run_dir/resume/state.json``, validated; raises ``ValueError`` naming the file and the field."""
    path = Path(run_dir) / RESUME_DIR / "state.json"
    if not path.is_file():
        raise ValueError(f"--resume {run_dir}: no {RESUME_DIR}/state.json (not an interrupted run folder)")
    try:
        state = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: not readable JSON ({exc})") from None
    missing = [key for key in _STATE_KEYS if not isinstance(state, dict) or key not in state]
    if missing:
        raise ValueError(f"{path}: missing field(s) {missing}")
    if state["schema_version"] != SCHEMA_VERSION:
        raise ValueError(
            f"{path}: schema_version {state['schema_version']!r}, this version reads {SCHEMA_VERSION}"
        )
    if not isinstance(state["num_timesteps"], int) or state["num_timesteps"] < 0:
        raise ValueError(
            f"{path}: num_timesteps must be a non-negative integer, got {state['num_timesteps']!r}"
        )
    return state


def resumed_config(
    run_dir: str | Path, state: dict, timesteps: int | None, max_wall_minutes: float | None
) -> TrainConfig:
    """The interrupted run's configuration, with the requested total ``timesteps`` (and time budget)."""
    config = dict(state["config"], out=str(run_dir))
    if timesteps is not None:
        config["timesteps"] = timesteps
    if max_wall_minutes is not None:
        config["max_wall_minutes"] = max_wall_minutes
    resumed = TrainConfig(**config)
    if resumed.timesteps <= state["num_timesteps"]:
        raise ValueError(
            f"--timesteps {resumed.timesteps}: the run already has {state['num_timesteps']} steps; "
            "ask for a larger total"
        )
    return resumed


def restore_statistics(run_dir: Path, train_env: Any) -> Any:
    """``train_env`` with the interrupted run's VecNormalize statistics (unchanged without them)."""
    path = Path(run_dir) / RESUME_DIR / "vecnormalize.pkl"
    if isinstance(train_env, VecNormalize) and path.is_file():
        return VecNormalize.load(str(path), train_env.venv)
    return train_env


def restore_model(run_dir: Path, model_class: type, train_env: Any) -> BaseAlgorithm:
    """The interrupted model on ``train_env``, with its replay buffer and the RNG states restored."""
    folder = Path(run_dir) / RESUME_DIR
    model = model_class.load(str(folder / "model.zip"), env=train_env, device="cpu")
    buffer = folder / "replay_buffer.pkl"
    if isinstance(model, OffPolicyAlgorithm) and buffer.is_file():
        model.load_replay_buffer(buffer)
    rng = pickle.loads((folder / "rng.pkl").read_bytes())
    random.setstate(rng["python"])
    np.random.set_state(rng["numpy"])  # noqa: NPY002 (see save_resume_state)
    torch.set_rng_state(rng["torch"])
    return model


def restore_evaluations(callback: Any, run_dir: Path, state: dict, n_envs: int) -> None:
    """Carry the evaluation history, the best score and the step count of the interrupted run into
    ``callback`` (its evaluations then fall on the same steps as in an uninterrupted run)."""
    path = Path(run_dir) / "eval" / "evaluations.npz"
    if path.is_file():
        load_evaluations(callback, path)
    best = state["best_score"]
    if best is not None and hasattr(callback, "best_score"):
        callback.best_score = tuple(best)
    elif best is not None and hasattr(callback, "best_mean_reward"):
        callback.best_mean_reward = float(best)
    callback.wall_offset_s = float(state["wall_time_s"])
    callback.n_calls = state["num_timesteps"] // n_envs


def finish_resumed(run_dir: Path) -> None:
    """Remove ``run_dir/resume/`` once the resumed run has finished (its state is spent)."""
    shutil.rmtree(Path(run_dir) / RESUME_DIR, ignore_errors=True)


def best_score_of(callback: Any) -> Any:
    """What :func:`restore_evaluations` restores: the goal task's (success, return) or SB3's best
    mean reward; None before the first evaluation."""
    if callback is None:
        return None
    score = list(callback.best_score) if hasattr(callback, "best_score") else [callback.best_mean_reward]
    if not all(np.isfinite(score)):
        return None  # no evaluation yet
    return [float(v) for v in score] if hasattr(callback, "best_score") else float(score[0])
