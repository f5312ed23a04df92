"""Frame-to-frame visual odometry: noisy relative motion, dead-reckoned into a drifting pose."""

from __future__ import annotations

import numpy as np

from rescue_env.sim.rotations import (
    CONJUGATE,
    exp_rotations,
    quat_multiply,
    rotation_matrices,
    rotation_vectors,
)
from rescue_env.sim.sensors.arrays import draw_normals, pose_xyyaw, readonly
from rescue_env.sim.sensors.base import PoseReference
from rescue_env.sim.sensors.checks import check_unit
from rescue_env.sim.sensors.config import VisualOdometryConfig
from rescue_env.sim.sensors.readings import RoverRngs, VelocityMeasurement


class VisualOdometry(PoseReference[VisualOdometryConfig]):
    """Frame-to-frame visual odometry on ``n_rovers`` rovers, with a drifting dead-reckoned pose.

    At each frame it takes the true relative motion since the last good frame,
    expressed in the body frame of that frame (what VO measures: the
    translation ``R_{k-1}^T (p_k - p_{k-1})`` and the rotation vector of
    ``q_{k-1}^-1 q_k``), divides it by the time between the frames and adds
    Gaussian noise with a per-axis std of ``floor + fraction * |true velocity|``.
    The velocities are therefore the mean over the last frame interval, in the
    body axes at its start (they lag by half an interval). The pose estimate
    integrates the noisy motion in 3-D (reported as x, y, yaw) and so drifts.
    Between frames the reading is held (not fresh). A failed frame yields an
    invalid reading that holds the last estimate; the next good frame is
    matched against the last good one.

    After a reset with a pose the estimate starts there (a rover knows where it
    starts its mission); without one the first frame initialises it at the true
    pose and is invalid.
    """

    config_type = VisualOdometryConfig
    outage_fields = ("failure_probability", "failure_mean_duration_s")

    def __init__(self, config: VisualOdometryConfig, n_rovers: int, rng: RoverRngs) -> None:
        super().__init__(config, n_rovers, rng)
        self._noise = np.zeros((self._n, 6))
        self.reset()

    def _squared_norms(self, q: np.ndarray) -> np.ndarray:
        squared_norms = (q * q).sum(axis=1)
        check_unit("VisualOdometry", "quaternion", squared_norms)
        return squared_norms

    def _start_estimate(
        self, t_s: float, position: np.ndarray | None, quaternion: np.ndarray | None
    ) -> np.ndarray:
        """At a pose: the dead-reckoned estimate starts there, exactly."""
        n = self._n
        self._frame_t = np.full(n, t_s)
        if position is not None and quaternion is not None:
            x = self._inputs.load(position, quaternion)
            q = x[:, 3:]
            q = q / np.sqrt(self._squared_norms(q))[:, None]
            self._true_position = x[:, :3].copy()
        else:
            q = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
            self._true_position = np.zeros((n, 3))
        self._true_quaternion = q
        self._est_position = self._true_position.copy()
        self._est_quaternion = q.copy()
        return pose_xyyaw(self._est_position, rotation_matrices(q))

    def _sample(self, t: float, x: np.ndarray) -> VelocityMeasurement:
        if not self._initialised:
            self.reset(t, x[:, :3], x[:, 3:])
            self._last = self._last._replace(valid=self._not_fresh)
            return self._last
        self._last_t = t
        q = x[:, 3:]
        # Left unnormalised: rotation matrices and vectors do not depend on the norm.
        self._squared_norms(q)
        q = q.copy()
        p = x[:, :3].copy()
        up = self._step_outages(t)
        noise = self._noise
        draw_normals(self._rngs, noise)
        dt = (t - self._frame_t)[:, None]
        v, w = self._noisy_motion(p, q, dt, noise)
        # Dead reckoning with the noisy motion: p += R_est (v dt), q_est = q_est * exp(w dt).
        est_position = (
            self._est_position + (rotation_matrices(self._est_quaternion) @ (v * dt)[:, :, None])[:, :, 0]
        )
        est_quaternion = quat_multiply(self._est_quaternion, exp_rotations(w * dt))
        est_quaternion /= np.sqrt(np.einsum("ij,ij->i", est_quaternion, est_quaternion))[:, None]
        if up is None or up.all():
            valid = self._all_valid
            self._frame_t = np.full(self._n, t)
        else:
            last = self._last
            valid = up
            rows = up[:, None]
            v = np.where(rows, v, last.v_body_mps)
            w = np.where(rows, w, last.w_body_radps)
            est_position = np.where(rows, est_position, self._est_position)
            est_quaternion = np.where(rows, est_quaternion, self._est_quaternion)
            p = np.where(rows, p, self._true_position)
            q = np.where(rows, q, self._true_quaternion)
            self._frame_t = np.where(up, t, self._frame_t)
        self._true_position, self._true_quaternion = p, q
        self._est_position, self._est_quaternion = est_position, est_quaternion
        pose = pose_xyyaw(est_position, rotation_matrices(est_quaternion))
        readonly(v, w, pose)
        valid.setflags(write=False)
        self._last = VelocityMeasurement(v, w, pose, valid, valid)
        return self._last

    def _noisy_motion(
        self, p: np.ndarray, q: np.ndarray, dt: np.ndarray, noise: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Measured (N, 3) linear and angular velocity since the last good frame, ``dt`` (N, 1) s ago.

        The true motion, in that frame's body axes, as mean velocities, plus ``noise`` (N, 6)
        standard normals scaled by the configured speed-dependent std.
        """
        v = ((p - self._true_position)[:, None, :] @ rotation_matrices(self._true_quaternion))[:, 0] / dt
        w = rotation_vectors(quat_multiply(self._true_quaternion * CONJUGATE, q)) / dt
        cfg = self.config
        v_std = cfg.linear_noise_floor_mps + cfg.linear_noise_fraction * np.sqrt(np.einsum("ij,ij->i", v, v))
        w_std = cfg.angular_noise_floor_radps + cfg.angular_noise_fraction * np.sqrt(
            np.einsum("ij,ij->i", w, w)
        )
        v += noise[:, :3] * v_std[:, None]
        w += noise[:, 3:] * w_std[:, None]
        return v, w

    def measure_window(
        self, t_s: np.ndarray, position: np.ndarray, quaternion: np.ndarray
    ) -> VelocityMeasurement:
        """:meth:`measure` at ``T`` consecutive ticks, with a leading time axis on inputs and outputs.

        Frames are rarer than ticks (VO runs slower than the other sensors), so
        the window is processed tick by tick.
        """
        times = self._window_times(t_s)
        x = self._inputs.load_window(len(times), position, quaternion)
        return self._measure_ticks(times, x)
