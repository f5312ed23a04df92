"""TorchRL: ``PettingZooWrapper`` on the mission (numeric infos) and ``GymEnv`` by id: ``check_env_specs``."""

from __future__ import annotations

import pytest

pytest.importorskip("torchrl")

from torchrl.envs import GymEnv  # noqa: E402
from torchrl.envs.libs.pettingzoo import PettingZooWrapper  # noqa: E402
from torchrl.envs.utils import check_env_specs  # noqa: E402

import rescue_env  # noqa: E402
from rescue_env.envs.numeric_infos import NUMERIC_INFO_KEYS  # noqa: E402


def test_pettingzoo_wrapper_on_the_mission():
    env = PettingZooWrapper(env=rescue_env.parallel_env(fidelity="fast", numeric_infos=True), use_mask=True)
    check_env_specs(env)
    rollout = env.rollout(50)
    assert rollout.batch_size[0] == 50
    group = rollout["next"][env.group_map and next(iter(env.group_map))]
    assert group["observation"].shape[-1] == 97
    assert set(NUMERIC_INFO_KEYS) <= set(group["info"].keys())
    env.close()


@pytest.mark.parametrize("env_id", ["rescue_env:RoverRescue/Approach-v0", "RoverRescue/Approach-v0"])
def test_gym_env_by_id(env_id):
    env = GymEnv(env_id)  # the plain id: registered by the import of rescue_env above
    check_env_specs(env)
    assert env.rollout(20)["next", "observation"].shape == (20, 97)
    env.close()
