"""The rover in a running world: its body, its motors and cheap state reads.

:class:`Rover` loads the URDF of :mod:`rescue_env.sim.urdf` for a
:class:`~rescue_env.sim.rover_config.RoverConfig` and drives it: four
torque-limited velocity-controlled wheels and two steering knuckles that take
the Ackermann angles of the commanded curvature.
"""

from __future__ import annotations

import numpy as np

from detector.validation import finite_float, unit_float
from rescue_env.sim.bullet import POSITION_CONTROL, VELOCITY_CONTROL, Sim
from rescue_env.sim.kinematics import AckermannGeometry
from rescue_env.sim.rotations import quat_to_matrix, yaw_quaternion
from rescue_env.sim.rover_config import FLIP_TILT_RAD, RoverConfig, TowPoint, tilt_from_quaternion
from rescue_env.sim.urdf import rest_height_m, rover_urdf, wheel_obj

# Height above the ground at which a rover is dropped in, so its wheels do not
# start inside the terrain.
SPAWN_DROP_M = 0.005
# How far ``reset_pose`` lifts a rover clear of everything for the collision pass that
# drops its cached contact points: far beyond Bullet's 0.02 m contact breaking threshold.
CONTACT_FLUSH_LIFT_M = 1.0


def _position(position_m: object) -> tuple[float, float, float]:
    arr = np.asarray(position_m, dtype=float)
    if arr.shape not in ((2,), (3,)):
        raise ValueError(f"position_m must be (x, y) or (x, y, ground_z) in metres, got {position_m!r}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"position_m must be finite, got {position_m!r}")
    return float(arr[0]), float(arr[1]), float(arr[2]) if arr.shape == (3,) else 0.0


class _Drive:
    """A rover configuration's constants for :meth:`Rover.command`, computed once."""

    def __init__(self, config: RoverConfig, geometry: AckermannGeometry) -> None:
        self.max_curvature = config.max_curvature_1pm
        self.max_speed = config.max_speed_mps
        positions = geometry.wheel_positions_m()
        self.wheel_x = np.ascontiguousarray(positions[:, 0])
        self.wheel_y = np.ascontiguousarray(positions[:, 1])
        self.wheel_radius = geometry.wheel_radius_m
        self.wheelbase = geometry.wheelbase_m
        self.half_track = geometry.track_m / 2
        self.wheel_forces = [config.wheel_torque_limit_nm] * 4
        self.steer_force = config.steer_torque_limit_nm
        self.steer_rate = config.steer_rate_limit_radps


class Rover:
    """A rover body in a ``Sim``, with its motors and cheap state reads.

    Args:
        sim: the world to build in; the body is registered under ``name``.
        name: unique body name, e.g. ``"rover_0"``.
        config: the rover's geometry and drive.
        position_m: ``(x, y)`` or ``(x, y, ground_z)``: the ground point under the
            chassis centre; the rover is dropped in with its wheels just above it.
        yaw_rad: heading, counter-clockwise from +x.
    """

    def __init__(
        self,
        sim: Sim,
        name: str,
        config: RoverConfig | None = None,
        position_m: object = (0.0, 0.0),
        yaw_rad: float = 0.0,
    ) -> None:
        self.sim = sim
        self.name = name
        self.config = config if config is not None else RoverConfig()
        self.geometry = self.config.geometry
        self._drive = _Drive(self.config, self.geometry)
        if self.config.wheel_shape == "cylinder":
            sim.file_path("wheel.obj", wheel_obj(self.config))  # the URDF refers to it by name
        path = sim.file_path("rover.urdf", rover_urdf(self.config))
        x, y, z = _position(position_m)
        yaw = finite_float("yaw_rad", yaw_rad)
        self.body_id = sim.load_urdf(path, self._spawn_xyz(x, y, z), yaw_quaternion(yaw))
        sim.register(name, self.body_id)
        joints = sim.joint_indices(self.body_id)
        # The package-wide order (rescue_env.sim.kinematics.WHEEL_NAMES, STEER_NAMES).
        self.wheel_joints = tuple(joints[f"wheel_{s}"] for s in ("fl", "fr", "rl", "rr"))
        self.steer_joints = tuple(joints[f"steer_{s}"] for s in ("fl", "fr"))
        self._all_joints = list(self.wheel_joints + self.steer_joints)
        self.wheel_links = self.wheel_joints  # a joint's child link has the joint's index
        for link in self.wheel_links:
            sim.change_dynamics(
                self.body_id,
                link,
                lateralFriction=self.config.wheel_friction,
                rollingFriction=0.0,
                spinningFriction=0.0,
            )
        sim.change_dynamics(self.body_id, -1, lateralFriction=self.config.body_friction)
        self._gravity_n = self.config.total_mass_kg * sim.physics.gravity_mps2
        self._throttle = 0.0
        self._steer = 0.0
        self._wheel_targets = np.zeros(4)
        self._steer_targets = np.zeros(2)
        self.command(0.0, 0.0)

    def _spawn_xyz(self, x: float, y: float, ground_z: float) -> tuple[float, float, float]:
        return (x, y, ground_z + self.config.wheel_radius_m + SPAWN_DROP_M)

    # -- commands ---------------------------------------------------------------------------------

    def command(self, throttle: float, steer: float) -> None:
        """Set normalised drive commands; they hold until the next call.

        ``throttle`` in [-1, 1] scales ``max_speed_mps`` (rear-axle speed);
        ``steer`` in [-1, 1] scales the maximum curvature ``1 / min_turn_radius_m``
        (positive turns left). Values outside [-1, 1] are clipped; NaN or inf
        raise ``ValueError``. The wheel speeds follow the Ackermann rolling
        speeds of the commanded path, and the front knuckles turn to the true
        Ackermann angles at most ``steer_rate_limit_radps`` fast.
        """
        t = min(1.0, max(-1.0, finite_float("throttle", throttle)))
        s = min(1.0, max(-1.0, finite_float("steer", steer)))
        drive = self._drive
        k = s * drive.max_curvature
        v = t * drive.max_speed
        self._throttle, self._steer = t, s
        # ackermann_wheel_speeds and ackermann_steer_angles for one command, the same operations
        # on the same values (so the same bits) without their array set-up: this runs for every
        # rover at every control step.
        vx = v * (1.0 - k * drive.wheel_y)
        vy = v * k * drive.wheel_x
        self._wheel_targets = np.hypot(vx, vy) * np.sign(v) / drive.wheel_radius
        lk = drive.wheelbase * k
        self._steer_targets = np.array(
            [np.arctan2(lk, 1.0 - k * drive.half_track), np.arctan2(lk, 1.0 + k * drive.half_track)]
        )
        body = self.body_id
        self.sim.set_joint_motors(
            body,
            self.wheel_joints,
            VELOCITY_CONTROL,
            targetVelocities=self._wheel_targets.tolist(),
            forces=drive.wheel_forces,
        )
        # Per-joint calls: only setJointMotorControl2 takes maxVelocity, which
        # is how the servo's rate limit is enforced inside the physics.
        set_joint_motor = self.sim.set_joint_motor
        for joint, target in zip(self.steer_joints, self._steer_targets.tolist(), strict=True):
            set_joint_motor(
                body,
                joint,
                POSITION_CONTROL,
                targetPosition=target,
                force=drive.steer_force,
                maxVelocity=drive.steer_rate,
            )

    def set_wheel_strengths(self, strengths) -> None:
        """Each wheel motor's fraction of its torque limit (fl, fr, rl, rr), from the next
        :meth:`command` on: 1 is healthy, 0 a dead motor whose wheel rolls freely."""
        values = [unit_float(f"wheel strength [{k}]", v) for k, v in enumerate(strengths)]
        if len(values) != 4:
            raise ValueError(f"wheel strengths must be 4 numbers (fl, fr, rl, rr), got {strengths!r}")
        limit = self.config.wheel_torque_limit_nm
        self._drive.wheel_forces = [limit * v for v in values]

    def idle(self) -> None:
        """Switch the drive motors off: the wheels roll freely until the next ``command``.

        What a powered-down drive does (a victim's wheels idle while it is
        towed); ``command(0, 0)`` instead holds them at zero speed, a brake.
        The steering keeps its target.
        """
        sim = self.sim
        self._throttle = 0.0
        self._wheel_targets = np.zeros(4)
        sim.set_joint_motors(
            self.body_id,
            self.wheel_joints,
            VELOCITY_CONTROL,
            targetVelocities=[0.0] * 4,
            forces=[0.0] * 4,
        )

    @property
    def last_command(self) -> tuple[float, float]:
        """(throttle, steer) after clipping."""
        return self._throttle, self._steer

    @property
    def wheel_speed_targets_radps(self) -> np.ndarray:
        return self._wheel_targets.copy()

    @property
    def steer_angle_targets_rad(self) -> np.ndarray:
        return self._steer_targets.copy()

    # -- reads ------------------------------------------------------------------------------------

    def read_joints(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Joint state in one physics call.

        Returns:
            ``(wheel_angle_rad (4,), wheel_speed_radps (4,), steer_angle_rad (2,))``,
            wheels FL FR RL RR, angles cumulative and positive when rolling
            forward; steering FL FR, positive to the left.
        """
        states = self.sim.get_joint_states(self.body_id, self._all_joints)
        pos = np.array([s[0] for s in states])
        vel = np.array([s[1] for s in states])
        return pos[:4], vel[:4], pos[4:]

    def read_base(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Base state: position (3, m), quaternion (4, xyzw), linear and angular velocity (3, world)."""
        pos, quat = self.sim.get_base_pose(self.body_id)
        lin, ang = self.sim.get_base_velocity(self.body_id)
        return np.array(pos), np.array(quat), np.array(lin), np.array(ang)

    def read_twist_body(self) -> tuple[np.ndarray, np.ndarray]:
        """True linear (m/s) and angular (rad/s) velocity of the base, in the body frame."""
        _, quat, lin, ang = self.read_base()
        rot_t = quat_to_matrix(quat).T
        return rot_t @ lin, rot_t @ ang

    def tow_point_world(self, which: TowPoint) -> np.ndarray:
        """World position (3, m) of the front or rear tow point."""
        local = self.config.tow_point_m(which)
        pos, quat = self.sim.get_base_pose(self.body_id)
        return np.array(pos) + quat_to_matrix(quat) @ local

    def tilt_rad(self) -> float:
        """Angle between the body z axis and world up."""
        _, quat = self.sim.get_base_pose(self.body_id)
        return tilt_from_quaternion(quat[0], quat[1])

    def is_flipped(self, max_tilt_rad: float = FLIP_TILT_RAD) -> bool:
        """True when the body is tilted more than ``max_tilt_rad`` from upright."""
        return self.tilt_rad() > max_tilt_rad

    # -- contacts ---------------------------------------------------------------------------------

    def belly_load_fraction(self) -> float:
        """Share of the rover's weight carried by chassis contacts (last physics step).

        Sums the vertical component of the normal forces on the base link (belly
        and deck) from every other body, divided by the rover's weight. Near 1
        means the rover rests on its belly: high-centered.
        """
        contacts = self.sim.get_contact_points(bodyA=self.body_id, linkIndexA=-1)
        load = 0.0
        for cp in contacts:
            if cp[2] == self.body_id:
                continue
            # contactNormalOnB points from B to A: up when A rests on B.
            load += cp[9] * cp[7][2]
        return max(0.0, load) / self._gravity_n if self._gravity_n > 0 else 0.0

    def wheel_load_fraction(self) -> float:
        """Share of the rover's weight carried by the four wheels (last physics step)."""
        load = 0.0
        for link in self.wheel_links:
            for cp in self.sim.get_contact_points(bodyA=self.body_id, linkIndexA=link):
                if cp[2] != self.body_id:
                    load += cp[9] * cp[7][2]
        return max(0.0, load) / self._gravity_n if self._gravity_n > 0 else 0.0

    def wheel_force_on_n(self, other_body_id: int) -> float:
        """Total normal force (N) between the four wheels and another body (last physics step)."""
        wheels = set(self.wheel_links)
        return float(
            sum(
                cp[9]
                for cp in self.sim.get_contact_points(bodyA=self.body_id, bodyB=other_body_id)
                if cp[3] in wheels
            )
        )

    def chassis_contacts(self) -> dict[int, float]:
        """Bodies touching the chassis (not the wheels), with the total normal force (N) each."""
        out: dict[int, float] = {}
        for cp in self.sim.get_contact_points(bodyA=self.body_id, linkIndexA=-1):
            other = cp[2]
            if other != self.body_id:
                out[other] = out.get(other, 0.0) + cp[9]
        return out

    def contact_force_n(self, other_body_id: int) -> float:
        """Total normal force (N) between any part of this rover and another body."""
        return float(sum(cp[9] for cp in self.sim.get_contact_points(self.body_id, other_body_id)))

    def is_touching(self, other_body_id: int) -> bool:
        """Whether any part of this rover touches another body (last physics step)."""
        return len(self.sim.get_contact_points(self.body_id, other_body_id)) > 0

    # -- resets -----------------------------------------------------------------------------------

    def reset_pose(self, position_m: object, yaw_rad: float = 0.0) -> None:
        """Soft reset: place the rover at rest on its wheels, zero every velocity and joint, stop the motors.

        Args:
            position_m: ``(x, y)`` or ``(x, y, ground_z)``: the ground point
                under the chassis centre (ground height 0 if omitted).
            yaw_rad: heading, counter-clockwise from +x.

        The body is placed level at heading ``yaw_rad`` with its axles
        :func:`rest_height_m` above ``ground_z``, every wheel and steering
        joint at angle 0 and every velocity zero. On level ground that is the
        pose the rover rests in, its wheels in contact with the ground: it is
        at rest from the first physics step (below 1 mm/s) instead of
        dropping in and bouncing. On uneven ground pass the highest ground
        under the wheels (``Terrain.max_height_near``): the rover then falls
        onto the lower wheels and settles there.

        The rover's cached contact points are dropped first. Bullet keeps the
        points of a teleported body and only refreshes them at the next step,
        so points from where the rover was (the end of the last episode, or a
        restored snapshot) would carry into the new start and make it depend
        on what ran before; a drop-in washed them out in the landing. Lifting
        the rover clear and running one collision pass removes them all, so
        the contacts at the start depend on the start pose alone.
        """
        x, y, z = _position(position_m)
        yaw = finite_float("yaw_rad", yaw_rad)
        sim = self.sim
        base_z = z + rest_height_m(self.config)
        quat = yaw_quaternion(yaw)
        sim.reset_base_pose(self.body_id, (x, y, base_z + CONTACT_FLUSH_LIFT_M), quat)
        sim.update_contacts()
        sim.reset_base_pose(self.body_id, (x, y, base_z), quat)
        sim.reset_base_velocity(self.body_id, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        # One call for all six joints: bit-identical to one resetJointState each, a fifth of the cost.
        zeros = [[0.0]] * len(self._all_joints)
        sim.reset_joint_states(self.body_id, self._all_joints, zeros, zeros)
        self.command(0.0, 0.0)
