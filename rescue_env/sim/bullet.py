"""The PyBullet world: one physics client, a fixed rate, a body registry and snapshots.

``Sim`` is the only place in the package that opens a physics connection. Every
other module (rover, terrain, hazards) receives a ``Sim`` and calls pybullet
through ``sim.client``, so two ``Sim`` objects in one process never share a
world (REFERENCE.md §4: the module-level ``pybullet.*`` calls all talk to the
first connection).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import shutil
import sys
import tempfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from types import MappingProxyType

import pybullet
from pybullet_utils.bullet_client import BulletClient

from rescue_env.sim.physics_config import PhysicsConfig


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
    """One PyBullet world with a fixed step, a name->body registry and snapshots.

    Use it as a context manager or call ``close()`` (idempotent). ``reset()``
    empties the world and re-applies the engine settings, which
    ``resetSimulation`` silently reverts (REFERENCE.md §4).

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
        # BulletClient builds a functools.partial on every attribute access
        # (about 1 us per call, REFERENCE.md §4): bind the hot ones once.
        c = self._client
        self._step_simulation = c.stepSimulation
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
        """The physics client; every pybullet call of the package goes through it."""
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
        step = self._step_simulation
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
