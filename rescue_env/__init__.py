"""rover-rescue: planetary rovers in PyBullet that detect entrapment and rescue each other.

``rescue_env.parallel_env(...)`` is the rescue mission as a PettingZoo
``ParallelEnv`` and ``rescue_env.env(...)`` its AEC form; both are registered
at import time as ``RoverRescue/Mission-v0``::

    import pettingzoo, rescue_env
    env = pettingzoo.make("parallel", "RoverRescue/Mission-v0")

The environment module (:mod:`rescue_env.envs.mission_env`) is imported only when
an environment is built, so importing the package (and the detector-only CLI
commands) never loads PyBullet. It is not called ``rescue_env/env.py`` because
importing such a submodule would replace the ``rescue_env.env`` function with
the module.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import pettingzoo

__version__ = "0.1.0"

MISSION_ENV_ID = "RoverRescue/Mission-v0"
#: The rescuer's single-agent view, see :mod:`rescue_env.envs.approach`.
APPROACH_ENV_ID = "RoverRescue/Approach-v0"
#: The rescuer's docking as a goal-conditioned task, see :mod:`rescue_env.envs.approach_goal`.
APPROACH_GOAL_ENV_ID = "RoverRescue/ApproachGoal-v0"


def parallel_env(render_mode: str | None = None, **config: Any):
    """The rescue mission as a PettingZoo ``ParallelEnv``; keywords are ``MissionConfig`` fields."""
    from rescue_env.envs.mission_env import parallel_env as make

    return make(render_mode=render_mode, **config)


def env(render_mode: str | None = None, **config: Any):
    """The AEC form of :func:`parallel_env`."""
    from rescue_env.envs.mission_env import env as make

    return make(render_mode=render_mode, **config)


def register_envs() -> None:
    """Register the envs with Gymnasium and PettingZoo (importing the package already does).

    For worker processes that build envs by plain id without importing the package, e.g. RLlib's
    env runners: ``ray.init(runtime_env={"worker_process_setup_hook": "rescue_env.register_envs"})``.
    Calling it again changes nothing.
    """
    # Importing the package twice (e.g. a spawned SubprocVecEnv worker) must not warn about overrides.
    if MISSION_ENV_ID not in pettingzoo.parallel_registry:
        pettingzoo.register(
            "parallel", MISSION_ENV_ID, entry_point="rescue_env.envs.mission_env:parallel_env"
        )
    if MISSION_ENV_ID not in pettingzoo.aec_registry:
        pettingzoo.register("aec", MISSION_ENV_ID, entry_point="rescue_env.envs.mission_env:env")
    if APPROACH_GOAL_ENV_ID not in gymnasium.registry:
        gymnasium.register(
            id=APPROACH_GOAL_ENV_ID, entry_point="rescue_env.envs.approach_goal:ApproachGoalEnv"
        )
    if APPROACH_ENV_ID not in gymnasium.registry:
        gymnasium.register(id=APPROACH_ENV_ID, entry_point="rescue_env.envs.approach:ApproachEnv")


register_envs()
