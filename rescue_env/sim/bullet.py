"""The PyBullet world: one physics client, a fixed rate, a body registry, snapshots and body helpers.

``Sim`` is the only module of the package that talks to PyBullet. Every other
module (rover, terrain, hazards, renderer, tow rig) receives a ``Sim`` and
calls its helpers: they create bodies, change their dynamics, drive motors,
apply forces, read states and contacts and render camera images, each on this
``Sim``'s own connection. So two ``Sim`` objects in one process never share a
world: the module-level ``pybullet.*`` calls would all talk to the first
connection opened.

Units are SI (m, kg, s, N, rad) unless a name says otherwise; positions and
orientations are in the world frame, quaternions (x, y, z, w).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import shutil
import sys
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from types import MappingProxyType

import numpy as np


def _import_pybullet_quietly():
    """Import PyBullet with file descriptor 2 at /dev/null: its C code prints a build-time banner
    on stderr at import, in front of every command's output and error line."""
    try:
        fd = sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):  # no real stderr (e.g. captured): nothing to guard
        fd = None
    if fd is not None:
        sys.stderr.flush()
        saved = os.dup(fd)
        with open(os.devnull, "wb") as devnull:
            os.dup2(devnull.fileno(), fd)
    try:
        import pybullet as module
    finally:
        if fd is not None:
            os.dup2(saved, fd)
            os.close(saved)
    return module


pybullet = _import_pybullet_quietly()
from pybullet_utils.bullet_client import BulletClient  # noqa: E402 (after the quiet import above)

from rescue_env.sim.physics_config import PhysicsConfig  # noqa: E402

#: Motor control modes of :meth:`Sim.set_joint_motors` and :meth:`Sim.set_joint_motor`.
VELOCITY_CONTROL: int = pybullet.VELOCITY_CONTROL
POSITION_CONTROL: int = pybullet.POSITION_CONTROL
#: Frames of :meth:`Sim.apply_external_force`'s force and point: world, or the link's own.
WORLD_FRAME: int = pybullet.WORLD_FRAME
LINK_FRAME: int = pybullet.LINK_FRAME

Vec3 = Sequence[float]
Quaternion = Sequence[float]
Rgba = Sequence[float]


@contextlib.contextmanager
def _c_stdout_silenced(active: bool = True) -> Iterator[None]:
    """Point file descriptor 1 at /dev/null while PyBullet's C code would print on it.

    Connecting parses the (empty) options string and prints ``argv[0]=`` on the
    process's stdout, bypassing ``sys.stdout``: every simulator would otherwise
    put a stray line in front of a ``--json`` report.
    """
    if not active:
        yield
        return
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # no real stdout (e.g. captured): nothing to guard
        yield
        return
    sys.stdout.flush()
    saved = os.dup(fd)
    try:
        with open(os.devnull, "wb") as devnull:
            os.dup2(devnull.fileno(), fd)
        yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)


class Sim:
    """One PyBullet world with a fixed step, a name->body registry, snapshots and body helpers.

    Use it as a context manager or call ``close()`` (idempotent). ``reset()``
    empties the world and re-applies the engine settings, which
    ``resetSimulation`` silently reverts to PyBullet's defaults.

    The per-step calls are attributes bound once to the client (a
    ``BulletClient`` builds a new ``functools.partial`` on every attribute
    access, which would cost as much as many of the calls themselves); they
    take PyBullet's own arguments:

    * ``get_base_pose(body) -> (position, quaternion)`` of the base's centre of mass;
    * ``get_base_velocity(body) -> (linear, angular)``, world frame;
    * ``get_joint_states(body, joints)``: per joint ``(position, velocity, reaction, motor torque)``;
    * ``set_joint_motors(body, joints, mode, targetVelocities=..., forces=...)`` and
      ``set_joint_motor(body, joint, mode, targetPosition=..., force=..., maxVelocity=...)``,
      with ``mode`` one of :data:`VELOCITY_CONTROL`, :data:`POSITION_CONTROL`;
    * ``get_contact_points(bodyA, bodyB, linkIndexA=...)``: PyBullet's contact tuples
      (index 2: body B, 7: normal on B, 9: normal force N);
    * ``apply_external_force(body, link, force, point, frame)`` for the next step only,
      ``frame`` one of :data:`WORLD_FRAME`, :data:`LINK_FRAME`;
    * ``step_simulation()``: one raw engine step that does *not* advance
      :attr:`step_count`; for benchmarks that time the physics floor, use
      :meth:`step` everywhere else.

    Args:
        physics: engine settings.
        gui: open the PyBullet GUI instead of a headless DIRECT connection (at
            most one GUI per process).
    """

    def __init__(self, physics: PhysicsConfig | None = None, gui: bool = False) -> None:
        self.physics = physics if physics is not None else PhysicsConfig()
        self.gui = bool(gui)
        # Explicit mode: a bare BulletClient() first tries shared memory.
        with _c_stdout_silenced(not self.gui):
            self._client: BulletClient | None = BulletClient(
                connection_mode=pybullet.GUI if self.gui else pybullet.DIRECT
            )
        self._bodies: dict[str, int] = {}
        self._snapshots: dict[int, int] = {}  # state id -> step count at save
        self._steps = 0
        self._files_dir = Path(tempfile.mkdtemp(prefix="rover_rescue_sim_"))
        # BulletClient builds a functools.partial on every attribute access: bind the hot ones once.
        c = self._client
        self.step_simulation = c.stepSimulation
        self.get_base_pose = c.getBasePositionAndOrientation
        self.get_base_velocity = c.getBaseVelocity
        self.get_joint_states = c.getJointStates
        self.set_joint_motors = c.setJointMotorControlArray
        self.set_joint_motor = c.setJointMotorControl2
        self.get_contact_points = c.getContactPoints
        self.apply_external_force = c.applyExternalForce
        self._apply_settings()

    # -- connection -------------------------------------------------------------------------------

    @property
    def client(self) -> BulletClient:
        """The raw physics client, for tests that probe the engine; the package uses the helpers."""
        if self._client is None:
            raise RuntimeError("Sim is closed")
        return self._client

    @property
    def closed(self) -> bool:
        return self._client is None

    def close(self) -> None:
        """Disconnect and delete generated files; calling it again does nothing."""
        if self._client is not None:
            try:
                self._client.disconnect()
            except pybullet.error:
                pass
            self._client = None
            self._bodies.clear()
            self._snapshots.clear()
        if self._files_dir is not None:
            shutil.rmtree(self._files_dir, ignore_errors=True)
            self._files_dir = None

    def __enter__(self) -> Sim:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        # Last resort only; callers should close() explicitly.
        try:
            self.close()
        except Exception:
            pass

    def _apply_settings(self) -> None:
        c = self.client
        c.setGravity(0.0, 0.0, -self.physics.gravity_mps2)
        c.setPhysicsEngineParameter(
            fixedTimeStep=self.physics.timestep_s,
            numSolverIterations=self.physics.solver_iterations,
            numSubSteps=0,
            deterministicOverlappingPairs=int(self.physics.deterministic_overlapping_pairs),
            enableConeFriction=int(self.physics.cone_friction),
        )

    # -- time -------------------------------------------------------------------------------------

    @property
    def timestep_s(self) -> float:
        return self.physics.timestep_s

    @property
    def step_count(self) -> int:
        """Physics steps since construction or the last ``reset()``."""
        return self._steps

    @property
    def time_s(self) -> float:
        """Simulated time: step count times the fixed step (no float drift)."""
        return self._steps * self.physics.timestep_s

    def step(self, n_substeps: int = 1) -> None:
        """Advance the world by ``n_substeps`` fixed physics steps."""
        if not isinstance(n_substeps, int) or n_substeps < 0:
            raise ValueError(f"n_substeps must be a non-negative integer, got {n_substeps!r}")
        step = self.step_simulation
        if self._client is None:
            raise RuntimeError("Sim is closed")
        for _ in range(n_substeps):
            step()
        self._steps += n_substeps

    def reset(self) -> None:
        """Empty the world (bodies, snapshots, time) and re-apply the engine settings."""
        c = self.client
        for state_id in list(self._snapshots):
            c.removeState(state_id)
        self._snapshots.clear()
        c.resetSimulation()
        self._bodies.clear()
        self._steps = 0
        self._apply_settings()

    # -- bodies -----------------------------------------------------------------------------------

    def register(self, name: str, body_id: int) -> int:
        """Record a body under a unique name; returns ``body_id``."""
        if not isinstance(name, str) or not name:
            raise ValueError(f"body name must be a non-empty string, got {name!r}")
        if name in self._bodies:
            raise ValueError(f"a body named {name!r} is already registered (id {self._bodies[name]})")
        if not isinstance(body_id, int) or body_id < 0:
            raise ValueError(f"body_id for {name!r} must be a non-negative int, got {body_id!r}")
        self._bodies[name] = body_id
        return body_id

    def body(self, name: str) -> int:
        """The body id registered under ``name``."""
        try:
            return self._bodies[name]
        except KeyError:
            raise KeyError(f"no body named {name!r}; registered: {sorted(self._bodies)}") from None

    @property
    def bodies(self) -> Mapping[str, int]:
        """Read-only view of the registry."""
        return MappingProxyType(self._bodies)

    @staticmethod
    def file_name(name: str, text: str) -> str:
        """The content-addressed file name ``file_path`` gives ``text``: ``stem_<hash>.ext``.

        Lets a generated file refer to another one (a URDF to its mesh) by a
        name relative to the shared folder.
        """
        digest = hashlib.sha1(text.encode()).hexdigest()[:16]
        stem, dot, ext = name.rpartition(".")
        return f"{stem}_{digest}.{ext}" if dot else f"{name}_{digest}"

    def file_path(self, name: str, text: str) -> str:
        """Write generated text (a URDF, an .obj) once into this Sim's private folder.

        The file name carries a hash of the content, so the same content maps to
        the same file and different contents never collide.
        """
        if self._files_dir is None:
            raise RuntimeError("Sim is closed")
        path = self._files_dir / self.file_name(name, text)
        if not path.exists():
            path.write_text(text)
        return str(path)

    # -- creating bodies --------------------------------------------------------------------------

    def load_urdf(self, path: str, position_m: Vec3, orientation_xyzw: Quaternion) -> int:
        """Load a URDF file with the inertia it states (not one PyBullet computes); returns the body id."""
        c = self.client
        return c.loadURDF(
            path,
            basePosition=position_m,
            baseOrientation=orientation_xyzw,
            flags=c.URDF_USE_INERTIA_FROM_FILE,
        )

    def joint_indices(self, body_id: int) -> dict[str, int]:
        """Joint name -> joint index of a body (a joint's child link has the same index)."""
        c = self.client
        joints = {}
        for j in range(c.getNumJoints(body_id)):
            joints[c.getJointInfo(body_id, j)[1].decode()] = j
        return joints

    def create_plane(self, position_m: Vec3 | None = None) -> int:
        """A static infinite plane, normal +z, through ``position_m`` (the origin if omitted)."""
        c = self.client
        shape = c.createCollisionShape(c.GEOM_PLANE)
        if position_m is None:
            return c.createMultiBody(baseMass=0, baseCollisionShapeIndex=shape)
        return c.createMultiBody(baseMass=0, baseCollisionShapeIndex=shape, basePosition=position_m)

    def create_heightfield(self, heights_m: np.ndarray, cell_m: float, center_xy_m: Sequence[float]) -> int:
        """A static heightfield; returns the body id.

        ``heights_m`` (nx, ny) holds world heights (m): ``heights_m[i, j]`` at
        ``center_xy_m + ((i, j) - ((nx, ny) - 1) / 2) * cell_m``. Bullet
        centres a heightfield on the middle of its height range, so the body is
        placed there and the grid's heights come out as world heights.
        """
        c = self.client
        nx, ny = heights_m.shape
        lo, hi = float(heights_m.min()), float(heights_m.max())
        shape = c.createCollisionShape(
            c.GEOM_HEIGHTFIELD,
            meshScale=[cell_m, cell_m, 1.0],
            # PyBullet reads row index i (along x) fastest: data[i + j * nx] = h[i, j].
            heightfieldData=heights_m.T.ravel().tolist(),
            numHeightfieldRows=nx,
            numHeightfieldColumns=ny,
        )
        return c.createMultiBody(
            baseMass=0, baseCollisionShapeIndex=shape, basePosition=(*center_xy_m, (lo + hi) / 2)
        )

    def create_mesh_body(
        self,
        path: str,
        position_m: Vec3,
        orientation_xyzw: Quaternion,
        rgba: Rgba,
        mesh_scale: Vec3 | None = None,
    ) -> int:
        """A static body whose collision shape is the convex hull of a Wavefront ``.obj`` file.

        The faces give the visual, coloured ``rgba``; ``mesh_scale`` scales
        both along the body's x, y, z. Shapes from files, unlike shapes from
        ``vertices=`` lists, do not leak memory when the world is reset.
        """
        c = self.client
        scale = {} if mesh_scale is None else {"meshScale": mesh_scale}
        return c.createMultiBody(
            baseMass=0,
            baseCollisionShapeIndex=c.createCollisionShape(c.GEOM_MESH, fileName=path, **scale),
            baseVisualShapeIndex=c.createVisualShape(c.GEOM_MESH, fileName=path, rgbaColor=rgba, **scale),
            basePosition=position_m,
            baseOrientation=orientation_xyzw,
        )

    def create_box(self, half_extents_m: Vec3, mass_kg: float, position_m: Vec3) -> int:
        """A box body (static if ``mass_kg`` is 0), axis-aligned, centred at ``position_m``."""
        c = self.client
        shape = c.createCollisionShape(c.GEOM_BOX, halfExtents=half_extents_m)
        return c.createMultiBody(mass_kg, shape, basePosition=position_m)

    def create_sphere(self, radius_m: float, mass_kg: float, position_m: Vec3) -> int:
        """A sphere body (static if ``mass_kg`` is 0) centred at ``position_m``."""
        c = self.client
        shape = c.createCollisionShape(c.GEOM_SPHERE, radius=radius_m)
        return c.createMultiBody(mass_kg, shape, basePosition=position_m)

    def change_dynamics(self, body_id: int, link_index: int, **params: float) -> None:
        """Set contact and friction parameters of one link (-1: the base), PyBullet's names.

        E.g. ``lateralFriction``, ``rollingFriction``, ``spinningFriction``,
        ``contactStiffness`` (N/m) with ``contactDamping`` (N s/m).
        """
        self.client.changeDynamics(body_id, link_index, **params)

    def set_colour(self, body_id: int, link_index: int, rgba: Rgba, shape_index: int = -1) -> None:
        """Colour of one link's visuals (-1: the base); ``shape_index`` picks one of them (-1: all).

        A link with several visual shapes (the rover's base: belly, then deck) can be
        recoloured in part. The renderer honours ``shape_index``, but PyBullet 3.2.7's
        ``getVisualShapeData`` then reports the new colour for every shape of the link.
        """
        self.client.changeVisualShape(body_id, link_index, shapeIndex=shape_index, rgbaColor=rgba)

    # -- placing bodies -----------------------------------------------------------------------------

    def reset_base_pose(self, body_id: int, position_m: Vec3, orientation_xyzw: Quaternion) -> None:
        """Teleport a body's base (its centre of mass) without stepping."""
        self.client.resetBasePositionAndOrientation(body_id, position_m, orientation_xyzw)

    def reset_base_velocity(self, body_id: int, linear_mps: Vec3, angular_radps: Vec3) -> None:
        """Set a base's linear and angular velocity (world frame)."""
        self.client.resetBaseVelocity(body_id, linear_mps, angular_radps)

    def reset_joint_states(
        self,
        body_id: int,
        joints: Sequence[int],
        positions: Sequence[Sequence[float]],
        velocities: Sequence[Sequence[float]],
    ) -> None:
        """Set several joints' positions and velocities in one call (one list per joint)."""
        self.client.resetJointStatesMultiDof(
            body_id, joints, targetValues=positions, targetVelocities=velocities
        )

    def update_contacts(self) -> None:
        """Run one collision pass without stepping: refreshes the contact points of moved bodies."""
        self.client.performCollisionDetection()

    # -- camera ------------------------------------------------------------------------------------

    def view_matrix(
        self, target_m: Vec3, distance_m: float, yaw_deg: float, pitch_deg: float, roll_deg: float = 0.0
    ) -> list[float]:
        """Camera view matrix (16 floats, column-major) looking at ``target_m`` from ``distance_m``, z up."""
        return self.client.computeViewMatrixFromYawPitchRoll(
            target_m, distance_m, yaw_deg, pitch_deg, roll_deg, 2
        )

    def projection_matrix(self, fov_deg: float, aspect: float, near_m: float, far_m: float) -> list[float]:
        """Perspective projection matrix (16 floats, column-major); ``fov_deg`` vertical."""
        return self.client.computeProjectionMatrixFOV(fov_deg, aspect, near_m, far_m)

    def camera_image(
        self, width_px: int, height_px: int, view: Sequence[float], projection: Sequence[float]
    ) -> np.ndarray:
        """An RGB image (height_px, width_px, 3) uint8 from the software renderer (works headless)."""
        c = self.client
        _, _, rgba, _, _ = c.getCameraImage(
            width_px,
            height_px,
            viewMatrix=view,
            projectionMatrix=projection,
            renderer=c.ER_TINY_RENDERER,
            flags=c.ER_NO_SEGMENTATION_MASK,
        )
        return np.asarray(rgba, dtype=np.uint8).reshape(height_px, width_px, 4)[:, :, :3].copy()

    def euler_from_quaternion(self, orientation_xyzw: Quaternion) -> tuple[float, float, float]:
        """(roll, pitch, yaw) in rad of a quaternion, PyBullet's convention."""
        return self.client.getEulerFromQuaternion(orientation_xyzw)

    # -- snapshots --------------------------------------------------------------------------------

    def save_snapshot(self) -> int:
        """Save the dynamic state of every body; returns an id for ``restore_snapshot``.

        Only ``max_snapshots`` are kept: saving one more removes the oldest.
        Motor targets are not part of a snapshot: command the rovers again after
        restoring.
        """
        c = self.client
        while len(self._snapshots) >= self.physics.max_snapshots:
            oldest = next(iter(self._snapshots))
            c.removeState(oldest)
            del self._snapshots[oldest]
        state_id = c.saveState()
        self._snapshots[state_id] = self._steps
        return state_id

    def restore_snapshot(self, state_id: int) -> None:
        """Put every body back where it was at ``save_snapshot`` and rewind the clock."""
        if state_id not in self._snapshots:
            raise ValueError(f"unknown snapshot id {state_id!r}; kept: {sorted(self._snapshots)}")
        self.client.restoreState(stateId=state_id)
        self._steps = self._snapshots[state_id]

    def remove_snapshot(self, state_id: int) -> None:
        if state_id not in self._snapshots:
            raise ValueError(f"unknown snapshot id {state_id!r}; kept: {sorted(self._snapshots)}")
        self.client.removeState(state_id)
        del self._snapshots[state_id]

    @property
    def snapshots(self) -> tuple[int, ...]:
        return tuple(self._snapshots)
