"""One small bag per format, written once per test session (a bag takes about half a second)."""

from __future__ import annotations

import pytest

from tests.rescue_env.data.bags.bag_factory import synthetic_rover_log, write_rover_bag

#: --format name -> the file or folder name it writes.
FORMATS = {"bag": "rover.bag", "rosbag2": "rover_ros2", "mcap": "rover.mcap"}


@pytest.fixture(scope="session", params=list(FORMATS))
def rover_bag(request, tmp_path_factory):
    """A bag of every topic of :mod:`bag_factory`, with a gap and out-of-order stamps in ``/mocap/pose``."""
    folder = tmp_path_factory.mktemp(f"bag-{request.param}")
    return write_rover_bag(folder / FORMATS[request.param], request.param, gap_s=(2.0, 2.6), swapped=50)


@pytest.fixture(scope="session")
def synthetic_log():
    """A project log of the paper-like synthetic trace (no physics): driving, then entrapped."""
    return synthetic_rover_log()
