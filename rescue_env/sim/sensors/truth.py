"""The simulator's true state of the rovers, in the frames the other sensors report."""

from __future__ import annotations

import numpy as np

from rescue_env.sim.rotations import rotation_matrices_and_norms
from rescue_env.sim.sensors.arrays import pose_xyyaw, readonly
from rescue_env.sim.sensors.checks import check_n_rovers, check_unit
from rescue_env.sim.sensors.inputs import Inputs
from rescue_env.sim.sensors.readings import TruthReading


class GroundTruth:
    """The true twist in the body frame and the true pose of ``n_rovers`` rovers.

    Stateless and rate-free: it converts the simulator's world-frame state
    whenever it is called.
    """

    def __init__(self, n_rovers: int) -> None:
        self._n = check_n_rovers("GroundTruth", n_rovers)
        self._inputs = Inputs(
            "GroundTruth",
            self._n,
            [("position", 3), ("quaternion", 4), ("linear_velocity", 3), ("angular_velocity", 3)],
        )

    @property
    def n_rovers(self) -> int:
        return self._n

    def reset(self) -> None:
        """Nothing to forget; present so that every sensor can be reset alike."""

    def measure(
        self,
        position: np.ndarray,
        quaternion: np.ndarray,
        linear_velocity: np.ndarray,
        angular_velocity: np.ndarray,
    ) -> TruthReading:
        """Convert world-frame state to body-frame twists.

        Args:
            position: (N, 3) world position of the body origin (m).
            quaternion: (N, 4) world orientation (x, y, z, w).
            linear_velocity: (N, 3) world velocity of the body origin (m/s).
            angular_velocity: (N, 3) world angular velocity (rad/s).
        """
        x = self._inputs.load(position, quaternion, linear_velocity, angular_velocity)
        matrices, squared_norms = rotation_matrices_and_norms(x[:, 3:7])
        check_unit("GroundTruth", "quaternion", squared_norms)
        # Row vectors times R give R^T v: world to body, linear and angular in one product.
        body = x[:, 7:].reshape(self._n, 2, 3) @ matrices
        pose = pose_xyyaw(x, matrices)
        p = x[:, :3].copy()
        readonly(body, pose, p)
        return TruthReading(body[:, 0], body[:, 1], pose, p)
