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
import math
import os
import shutil
import sys
import tempfile
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from types import MappingProxyType

import pybullet
from pybullet_utils.bullet_client import BulletClient

EARTH_GRAVITY_MPS2 = 9.81


@dataclass(frozen=True)
class PhysicsConfig:
    """How the physics engine integrates.

    The defaults are the cheapest settings measured to keep the behaviour the
    tests demand (commanded speed and turning radius within 10%, both hazards
    entrapping and holding, rocky ground drivable, the tow freeing the victim):
    ``benchmarks/bench_physics.py`` measures them beside the settings they
    replaced. On rocky ground a step is mostly wheel-versus-triangle contact
    queries and then the constraint solver. Together with 0.2 m heightfield
    cells (``TerrainConfig.cell_m``) and 16-lug staggered wheels
    (``RoverConfig.wheel_facets``) these settings cut the raw step of two
    rovers on the mission's rocky ground from 592 to 221 us (2.7x, minimum
    over 15 interleaved rounds on the loaded 2-core machine: 8x to 23x real
    time for physics alone; ``--all`` shows each change on its own).

    Attributes:
        rate_hz: physics steps per simulated second. The sensor (100 Hz, the
            paper's 10 ms samples) and control (10 Hz) rates must divide it.
            200 Hz: 100 Hz halves the steps but its 100 Hz sensors would get
            one physics step each, and contacts at 10 ms are visibly softer.
        solver_iterations: constraint-solver iterations per step; contacts and
            motors get stiffer and costlier with more. 20 instead of 50: the
            speed, turning and hazard tests pass alike, and 50 would cost about
            1.2x per rocky step.
        cone_friction: Bullet's implicit friction cone (True) or its friction
            pyramid (False, the default): two friction directions each limited
            to ``mu * N``, so that along a diagonal of the pair up to
            ``sqrt(2) mu N`` holds. Wheel slip is mostly along one of them
            (the rolling direction), where the two agree; the cone costs about
            5-10% more per rocky step.
        gravity_mps2: magnitude of gravity along -z. Earth by default, since the
            AutoKrawler data were taken on Earth.
        deterministic_overlapping_pairs: sort broadphase pairs so that the same
            inputs give bit-identical trajectories (REFERENCE.md §4).
        max_snapshots: how many saved states ``Sim`` keeps before it removes the
            oldest, so that repeated snapshots do not grow memory.
    """

    rate_hz: float = 200.0
    solver_iterations: int = 20
    cone_friction: bool = False
    gravity_mps2: float = EARTH_GRAVITY_MPS2
    deterministic_overlapping_pairs: bool = True
    max_snapshots: int = 8

    def __post_init__(self) -> None:
        if not math.isfinite(self.rate_hz) or self.rate_hz <= 0:
            raise ValueError(f"PhysicsConfig.rate_hz must be positive and finite, got {self.rate_hz!r}")
        if not isinstance(self.solver_iterations, int) or self.solver_iterations < 1:
            raise ValueError(
                f"PhysicsConfig.solver_iterations must be an integer >= 1, got {self.solver_iterations!r}"
            )
        for name in ("cone_friction", "deterministic_overlapping_pairs"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"PhysicsConfig.{name} must be a bool, got {getattr(self, name)!r}")
        if not math.isfinite(self.gravity_mps2) or self.gravity_mps2 < 0:
            raise ValueError(f"PhysicsConfig.gravity_mps2 must be finite and >= 0, got {self.gravity_mps2!r}")
        if not isinstance(self.max_snapshots, int) or self.max_snapshots < 1:
            raise ValueError(
                f"PhysicsConfig.max_snapshots must be an integer >= 1, got {self.max_snapshots!r}"
            )

    @classmethod
    def fast(cls, **overrides: object) -> PhysicsConfig:
        """A cheaper preset: 10 solver iterations instead of 20 (the rate stays 200 Hz unless given).

        With sphere wheels (``RoverConfig(wheel_shape="sphere")``), whose
        contacts with the ground's triangles are the cheapest kind, a rocky step
        of two rovers costs about 0.6x a default step (156 us at 100 Hz against 262 us
        at 200 Hz, quiet machine, benchmarks/bench_physics.py), at the price of
        softer contacts and motors and of wheels that spin without kicking (a
        rover stuck in sand barely jiggles). The ``fast`` fidelity runs it at
        50 Hz (``mission_config.FAST_PHYSICS_RATE_HZ``).
        """
        return replace(cls(solver_iterations=10), **overrides)

    @property
    def timestep_s(self) -> float:
        """Length of one physics step."""
        return 1.0 / self.rate_hz

    def substeps_per(self, rate_hz: float, what: str = "rate_hz") -> int:
        """Physics steps per period of a slower clock; raises unless it divides evenly."""
        if not math.isfinite(rate_hz) or rate_hz <= 0:
            raise ValueError(f"{what} must be positive and finite, got {rate_hz!r}")
        ratio = self.rate_hz / rate_hz
        n = round(ratio)
        if n < 1 or abs(ratio - n) > 1e-9 * ratio:
            raise ValueError(
                f"{what}={rate_hz!r} Hz must divide the physics rate {self.rate_hz!r} Hz evenly "
                f"(ratio {ratio!r})"
            )
        return n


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
