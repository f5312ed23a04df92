"""The tow line in a running world: one rescuer's claw and winch bound to a victim's tow point.

Every physics substep the rig reads both tow points' positions and velocities,
asks its :class:`~rescue_env.sim.tow_line.TowLine` for the tension and applies
it as equal and opposite external forces at the two points. PyBullet clears
external forces after each ``stepSimulation``, so :meth:`TowRig.apply` must
run before every substep while the line is latched.
"""

from __future__ import annotations

import math

import numpy as np

from rescue_env.sim.bullet import WORLD_FRAME
from rescue_env.sim.capture import capture_geometry
from rescue_env.sim.tow_line import TowCommand, TowLine


def _rotation(quat_xyzw: tuple[float, float, float, float]) -> np.ndarray:
    x, y, z, w = quat_xyzw
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


class TowRig:
    """One rescuer's claw and winch, bound to a victim's tow point in a running Sim.

    Args:
        line: the line's state (owned by the rig's caller, reset per episode).
        rescuer, victim: :class:`rescue_env.sim.rover.Rover` handles.
        victim_side: the victim's tow point used ("front" or "rear").
    """

    def __init__(self, line: TowLine, rescuer, victim, victim_side: str) -> None:
        if victim_side not in ("front", "rear"):
            raise ValueError(f"victim_side must be 'front' or 'rear', got {victim_side!r}")
        self.line = line
        self.rescuer = rescuer
        self.victim = victim
        self.victim_side = victim_side
        self.rescuer_side = line.config.rescuer_side
        self._r_local = rescuer.config.tow_point_m(self.rescuer_side)
        self._v_local = victim.config.tow_point_m(victim_side)
        sim = rescuer.sim
        self._pose = sim.get_base_pose
        self._vel = sim.get_base_velocity
        self._force = sim.apply_external_force
        self.last_force_n = 0.0

    def _point_state(self, body: int, local: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        pos, quat = self._pose(body)
        lin, (wx, wy, wz) = self._vel(body)
        rot = _rotation(quat)
        ax, ay, az = arm = rot @ local
        point = np.asarray(pos) + arm
        # The tow point's velocity v + w x r, written out (np.cross costs ~10 us a call).
        velocity = np.array(
            [lin[0] + wy * az - wz * ay, lin[1] + wz * ax - wx * az, lin[2] + wx * ay - wy * ax]
        )
        outward = rot[:, 0] * (1.0 if local[0] > 0 else -1.0)
        return point, velocity, outward

    def geometry(self) -> tuple[float, float]:
        """(distance m, misalignment rad) between the claw and the victim's tow point now (3-D points,
        see :mod:`rescue_env.sim.capture`)."""
        _, distance, misalignment = self.offset()
        return distance, misalignment

    def offset(self) -> tuple[np.ndarray, float, float]:
        """The world 3-D vector (m) from the claw to the victim's tow point, and :meth:`geometry`.

        The tow points are the ones the line pulls at (the rovers' bodies' tow points, pitch and
        roll included); the docking sensor measures this same vector.
        """
        rp, _, ro = self._point_state(self.rescuer.body_id, self._r_local)
        vp, _, vo = self._point_state(self.victim.body_id, self._v_local)
        distance, misalignment = capture_geometry(rp, ro, vp, vo)
        return vp - rp, distance, misalignment

    def command(self, band: TowCommand, dt_s: float) -> None:
        """Pass one control step's tow command to the claw and winch."""
        distance, misalignment = self.geometry()
        self.line.command(band, distance, misalignment, dt_s)

    def apply(self, dt_s: float) -> float:
        """Compute the tension for the coming substep and apply it at both tow points.

        Must be called before every ``stepSimulation`` while latched: PyBullet
        clears external forces after each step. Returns the tension (N).
        """
        if not self.line.latched:
            self.last_force_n = 0.0
            return 0.0
        rp, rv, _ = self._point_state(self.rescuer.body_id, self._r_local)
        vp, vv, _ = self._point_state(self.victim.body_id, self._v_local)
        delta = rp - vp
        distance = float(math.sqrt(delta @ delta))
        unit = delta / distance if distance > 1e-9 else np.zeros(3)
        rate = float((rv - vv) @ unit)
        tension = self.line.tension(distance, rate, dt_s)
        self.last_force_n = tension
        if tension > 0.0:
            f = unit * tension
            self._force(self.victim.body_id, -1, f.tolist(), vp.tolist(), WORLD_FRAME)
            self._force(self.rescuer.body_id, -1, (-f).tolist(), rp.tolist(), WORLD_FRAME)
        return tension
