"""One small bag per format, written once per test session (a bag takes about half a second)."""

from __future__ import annotations

import pytest

from tests.rescue_env.data.bags.bag_factory import write_rover_bag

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
    import numpy as np

    from detector import paper_like_trace
    from rescue_env.data.logs import LogMetadata, RoverLog

    trace = paper_like_trace(np.random.default_rng(0))
    n = trace["t"].size
    keys = ("v_assumed", "w_assumed", "v_measured", "w_measured", "v_true", "w_true", "entrapped_truth")
    metadata = LogMetadata(
        scenario="synthetic",
        seed=0,
        physics_rate_hz=200.0,
        sensor_rate_hz=100.0,
        control_rate_hz=10.0,
        criterion={"eps0_mps": 0.04},
    )
    return RoverLog(
        t=trace["t"] + 0.01,
        **{k: trace[k] for k in keys},
        wheel_speed=np.zeros((n, 4)),
        steer_angle=np.zeros((n, 2)),
        throttle=np.zeros(n),
        steer=np.zeros(n),
        measured_valid=np.ones(n, dtype=bool),
        position=np.zeros((n, 3)),
        yaw=np.zeros(n),
        metadata=metadata,
    )
