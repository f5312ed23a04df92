"""An HTC Vive-like pose tracker: noisy poses, differenced and low-pass filtered into velocities."""

from __future__ import annotations

import numpy as np

from rescue_env.sim.rotations import (
    CONJUGATE,
    quat_multiply,
    rotation_matrices,
    rotation_vectors,
    yaw_from_matrices,
)
from rescue_env.sim.sensors.arrays import draw_normals, pose_xyyaw, readonly
from rescue_env.sim.sensors.base import PoseReference
from rescue_env.sim.sensors.checks import check_unit
from rescue_env.sim.sensors.config import TrackerConfig
from rescue_env.sim.sensors.readings import RoverRngs, VelocityMeasurement


class Tracker(PoseReference[TrackerConfig]):
    """An HTC Vive-like pose tracker on ``n_rovers`` rovers.

    At each sample it reads the true pose with Gaussian position noise and a
    small random rotation of the orientation (per body axis), and estimates the
    world velocities by differencing consecutive measured poses (linear: the
    positions; angular: the rotation vector of ``q_k q_{k-1}^-1``) over the
    time between them, then a first-order low-pass ``y += a (x - y)`` with
    ``a = dt / (tau + dt)``. The filtered world velocities are rotated into the
    body frame with the *measured* orientation. During a dropout the sample is
    missing: the reading holds the last estimate and is marked invalid; the
    next good sample differences against the last good one.

    After a reset with a pose the rover is taken to be at rest there; without
    one the first sample only initialises the tracker and is invalid.
    """

    config_type = TrackerConfig
    outage_fields = ("dropout_probability", "dropout_mean_duration_s")

    def __init__(self, config: TrackerConfig, n_rovers: int, rng: RoverRngs) -> None:
        super().__init__(config, n_rovers, rng)
        # The half angle of the rotation noise goes straight into a quaternion's vector part.
        self._noise_scale = np.array(
            [config.position_noise_std_m] * 3 + [0.5 * config.orientation_noise_std_rad] * 3
        )
        self._noise = np.zeros((self._n, 6))
        self._rotation_noise = np.zeros((self._n, 4))
        self._rotation_noise[:, 3] = 1.0
        self._tau = config.velocity_filter_time_constant_s
        self._windows: dict[int, dict[str, np.ndarray]] = {}
        self.reset()

    def _start_estimate(
        self, t_s: float, position: np.ndarray | None, quaternion: np.ndarray | None
    ) -> np.ndarray:
        """At a pose: take a sample of a rover at rest there (drawing its noise)."""
        n = self._n
        self._sample_t: float | np.ndarray = t_s
        self._velocity_world = np.zeros((n, 2, 3))  # filtered linear and angular velocity
        if position is not None and quaternion is not None:
            self._position, self._quaternion, matrices = self._sample_pose(
                self._inputs.load(position, quaternion)
            )
            return pose_xyyaw(self._position, matrices)
        self._position = np.zeros((n, 3))
        self._quaternion = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
        return np.zeros((n, 3))

    def _sample_pose(self, x: np.ndarray) -> tuple[np.ndarray, ...]:
        """Measured positions, unit quaternions and rotation matrices, with this sample's noise.

        ``x`` is the loaded (N, 7) true positions and quaternions.
        """
        q = x[:, 3:]
        check_unit("Tracker", "quaternion", (q * q).sum(axis=1))
        noise = self._noise
        draw_normals(self._rngs, noise)
        noise *= self._noise_scale
        p = x[:, :3] + noise[:, :3]
        # Rotation noise about the body axes: q * dq with dq = (theta / 2, 1), a rotation by theta to
        # third order. The product is left unnormalised: rotation matrices normalise as they are
        # built and rotation vectors do not depend on the norm.
        dq = self._rotation_noise
        dq[:, :3] = noise[:, 3:]
        q = quat_multiply(q, dq)
        return p, q, rotation_matrices(q)

    def _sample(self, t: float, x: np.ndarray) -> VelocityMeasurement:
        self._last_t = t
        up = self._step_outages(t)
        p, q, matrices = self._sample_pose(x)
        pose = pose_xyyaw(p, matrices)
        if not self._initialised:
            self._initialised = True
            self._position, self._quaternion = p, q
            self._sample_t = t
            readonly(pose)
            self._last = self._last._replace(pose_xyyaw=pose, fresh=self._not_fresh)
            return self._last
        sample_t = self._sample_t
        velocity = self._filtered_velocity(t, p, q)
        body = velocity @ matrices
        if up is None or up.all():
            valid = self._all_valid
            self._position, self._quaternion, self._velocity_world = p, q, velocity
            self._sample_t = t
        else:
            # Rovers in a dropout keep their previous state and report their last estimate.
            last = self._last
            valid = up
            rows = up[:, None]
            self._position = np.where(rows, p, self._position)
            self._quaternion = np.where(rows, q, self._quaternion)
            self._velocity_world = np.where(rows[:, :, None], velocity, self._velocity_world)
            self._sample_t = np.where(up, t, sample_t)
            body = np.where(rows[:, :, None], body, np.stack([last.v_body_mps, last.w_body_radps], axis=1))
            pose = np.where(rows, pose, last.pose_xyyaw)
        readonly(body, pose)
        valid.setflags(write=False)
        self._last = VelocityMeasurement(body[:, 0], body[:, 1], pose, valid, valid)
        return self._last

    def _filtered_velocity(self, t: float, p: np.ndarray, q: np.ndarray) -> np.ndarray:
        """(N, 2, 3) world linear and angular velocity from the last good sample to this one, low-passed."""
        # The last good sample's time: one float while all rovers share it, else one per rover.
        sample_t = self._sample_t
        if isinstance(sample_t, float):
            inv_dt = 1.0 / (t - sample_t)
            gain = 1.0 / (1.0 + self._tau * inv_dt)
        else:
            inv_dt = (1.0 / (t - sample_t))[:, None]
            gain = (1.0 / (1.0 + self._tau * inv_dt))[:, :, None]
        raw = np.empty((self._n, 2, 3))
        raw[:, 0] = (p - self._position) * inv_dt
        raw[:, 1] = rotation_vectors(quat_multiply(q, self._quaternion * CONJUGATE)) * inv_dt
        if self._tau > 0.0:
            raw -= self._velocity_world
            raw *= gain
            raw += self._velocity_world
        return raw

    def measure_window(
        self, t_s: np.ndarray, position: np.ndarray, quaternion: np.ndarray
    ) -> VelocityMeasurement:
        """:meth:`measure` at ``T`` consecutive ticks in one call (see "Windows" in the package docstring).

        Args:
            t_s: (T,) tick times (s), non-decreasing (an array or a list of floats).
            position: (T, N, 3) true world positions of the body origin (m).
            quaternion: (T, N, 4) true world orientations (x, y, z, w).

        Returns:
            A :class:`VelocityMeasurement` whose arrays have the leading time axis ``T``.
        """
        times = self._window_times(t_s)
        x = self._inputs.load_window(len(times), position, quaternion)
        if (
            not self._initialised
            or self._outages.enabled
            or self._schedule_touches(times)
            or not isinstance(self._sample_t, float)
            or not self._clock.all_due(times)
        ):
            return self._measure_ticks(times, x)
        return self._measure_samples(times, x)

    def _measure_samples(self, times: list[float], x: np.ndarray) -> VelocityMeasurement:
        """A window in which every tick is a sample and every rover is up: one vectorised pass.

        ``x`` is the loaded (T, N, 7) window of positions and quaternions.
        """
        steps, n = len(times), self._n
        m = steps * n
        flat = x.reshape(m, 7)
        check_unit("Tracker", "quaternion", np.einsum("ij,ij->i", flat[:, 3:], flat[:, 3:]))
        self._clock.advance(times[-1])
        w = self._window(steps)
        # The same draws, in the same order per rover, as T calls of _sample_pose.
        noise = w["noise"]
        draw_normals(self._rngs, noise)
        noise *= self._noise_scale
        noise = noise.transpose(1, 0, 2)
        # Row 0 of these buffers holds the last sample, rows 1..T this window's: each sample
        # differences against the row before it.
        p_rows, q_rows = w["p"], w["q"]
        p_rows[0] = self._position
        q_rows[0] = self._quaternion
        np.add(x[..., :3], noise[..., :3], out=p_rows[1:])
        dq = w["dq"]
        dq[..., :3] = noise[..., 3:]
        q = q_rows[1:].reshape(m, 4)
        quat_multiply(flat[:, 3:], dq.reshape(m, 4), out=q)
        matrices = rotation_matrices(q)
        pose = np.empty((steps, n, 3))
        pose[..., :2] = p_rows[1:, :, :2]
        pose[..., 2] = yaw_from_matrices(matrices).reshape(steps, n)
        inverse = q_rows[:-1] * CONJUGATE
        raw = np.empty((steps, n, 2, 3))
        np.subtract(p_rows[1:], p_rows[:-1], out=raw[:, :, 0])
        raw[:, :, 1] = rotation_vectors(quat_multiply(q, inverse.reshape(m, 4))).reshape(steps, n, 3)
        inv_dt = [1.0 / (b - a) for a, b in zip([self._sample_t, *times[:-1]], times, strict=True)]
        raw *= np.array(inv_dt)[:, None, None, None]
        if self._tau > 0.0:
            # The low-pass is the only recursion: the same three operations per tick as measure().
            # (A closed form y = L x + d y_0 would need L rebuilt for every window: float tick
            # times make the periods differ in their last bits.)
            tau = self._tau
            previous = self._velocity_world
            for k in range(steps):
                row = raw[k]
                row -= previous
                row *= 1.0 / (1.0 + tau * inv_dt[k])
                row += previous
                previous = row
        body = (raw.reshape(m, 2, 3) @ matrices).reshape(steps, n, 2, 3)
        self._position, self._quaternion = p_rows[-1].copy(), q_rows[-1].copy()
        self._velocity_world = raw[-1].copy()
        self._sample_t = self._last_t = times[-1]
        readonly(body, pose)
        v, w_body = body[:, :, 0], body[:, :, 1]
        valid = w["valid"]
        self._last = VelocityMeasurement(v[-1], w_body[-1], pose[-1], self._all_valid, self._all_valid)
        return VelocityMeasurement(v, w_body, pose, valid, valid)

    def _window(self, steps: int) -> dict[str, np.ndarray]:
        """Scratch buffers for windows of ``steps`` ticks (never returned), and the all-valid flags."""
        buffers = self._windows.get(steps)
        if buffers is None:
            n = self._n
            dq = np.zeros((steps, n, 4))
            dq[..., 3] = 1.0  # rotation noise q * (theta / 2, 1), as in _sample_pose
            valid = np.ones((steps, n), dtype=bool)
            readonly(valid)
            buffers = self._windows[steps] = {
                "noise": np.empty((n, steps, 6)),
                "p": np.empty((steps + 1, n, 3)),
                "q": np.empty((steps + 1, n, 4)),
                "dq": dq,
                "valid": valid,
            }
        return buffers
