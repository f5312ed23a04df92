"""Hazards a scenario places on a rover's route: each entraps through contacts and friction alone,
and neither can be escaped under the victim's own power, while a tow of a few tens of newtons frees it.

* ``HighCenteringRidge``: a flat-topped rock ledge across the route, shorter
  than the wheelbase and taller than the ground clearance. The front wheels
  climb it and roll off its far edge; the belly lands flat on the top and
  every wheel hangs in the air, spinning at the commanded speed while the
  body is perfectly still.
* ``SandTrap``: a hollow of loose sand behind a raised rim of firm rock. The
  rover climbs the rim and drops over a short, steep sand lip onto the floor;
  on sand its wheels cannot climb any lip back out, so they spin under load
  while their staggered lugs make the body jiggle.

Why these shapes (measured with ``tests/rescue_env/sim/test_hazards.py``'s
harness): a rover that stops on an obstacle because its traction just
equals the friction holding it (the previous round ridge, and the previous
flat-entry sand cove) meets the same traction and less resistance when it
reverses, and got out every time (4 of 4 seeds within 4-7 s of full
reverse, for both). A trap that holds against the victim's own attempts
needs either no loaded wheel (the ledge: the drop off its far edge leaves
the belly carrying 100% of the weight) or traction too small for every way
out (the hollow: a lip of slope ``a`` needs a push of about
``tan(a - atan(mu))`` times a wheel's load from the other axle, which on
sand can give only ``mu`` times its own: 0.84 against 0.25 at 50 degrees).

Each hazard is a frozen dataclass: ``build(sim, terrain)`` creates its
static convex solids (hulls from generated ``.obj`` files, which do not leak
as ``vertices=`` shapes do: REFERENCE.md §4), registers them and records an
``Obstacle`` (footprint for maps) on the terrain; ``height_above_ground_m``
describes the same surface in numpy for maps and height patches. ``yaw_rad``
is the heading of a rover meeting the hazard head-on; ``position_m`` is its
reference point on the ground (the ledge's footprint centre, the foot of the
trap's back wall on its centre line). The solids reach ``SINK_M`` below the
highest ground under their footprint, so they stay embedded on uneven ground;
terrain levels its ``keep_clear`` circles, so on rocky ground too a hazard
meets the rover on level ground.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rescue_env.sim.bullet import Sim
from rescue_env.sim.terrain import Obstacle, Terrain, TerrainConfig, rectangle_footprint

#: How far below the ground each hazard solid reaches (rocky ground varies by a
#: few centimetres over a hazard's footprint before levelling).
SINK_M = 0.1
ROCK_RGBA = (0.5, 0.42, 0.36, 1.0)
SAND_RGBA = (0.86, 0.74, 0.5, 1.0)
#: Slope of the sand walls' outer faces: loose sand's angle of repose.
SAND_REPOSE_DEG = 30.0


def _check_numbers(obj: object, names: tuple[str, ...], *, allow_zero: bool) -> None:
    for name in names:
        value = getattr(obj, name)
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not math.isfinite(value)
            or value < 0
            or (value == 0 and not allow_zero)
        ):
            rule = "finite and >= 0" if allow_zero else "positive and finite"
            raise ValueError(f"{type(obj).__name__}.{name} must be {rule}, got {value!r}")


def _check_positive(obj: object, names: tuple[str, ...]) -> None:
    _check_numbers(obj, names, allow_zero=False)


def _check_friction(obj: object, names: tuple[str, ...]) -> None:
    _check_numbers(obj, names, allow_zero=True)


def _check_pose(obj: object) -> None:
    pos = obj.position_m  # type: ignore[attr-defined]
    if len(pos) != 2 or not all(math.isfinite(float(v)) for v in pos):
        raise ValueError(f"{type(obj).__name__}.position_m must be 2 finite numbers (m), got {pos!r}")
    yaw = obj.yaw_rad  # type: ignore[attr-defined]
    if not math.isfinite(yaw):
        raise ValueError(f"{type(obj).__name__}.yaw_rad must be finite, got {yaw!r}")


def _quat_yaw(yaw: float) -> tuple[float, float, float, float]:
    """Quaternion (xyzw) of a yaw about z."""
    return (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))


def _to_local(hazard: HighCenteringRidge | SandTrap, x_m, y_m) -> tuple[np.ndarray, np.ndarray]:
    """World points into the hazard frame: u along ``yaw_rad``, v to its left."""
    x = np.asarray(x_m, dtype=float) - hazard.position_m[0]
    y = np.asarray(y_m, dtype=float) - hazard.position_m[1]
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError("height_above_ground_m: x_m and y_m must be finite")
    c, s = math.cos(hazard.yaw_rad), math.sin(hazard.yaw_rad)
    return c * x + s * y, -s * x + c * y


def prism_obj(ends: tuple[list[tuple[float, float, float]], list[tuple[float, float, float]]]) -> str:
    """Wavefront .obj text of a convex solid lofted between two cross-sections.

    Each cross-section is the same number of (x, y, z) points in order around
    its outline; side faces join corresponding edges. PyBullet builds the
    collision hull from the vertices the faces use (all of them here); the
    faces also make the visual.
    """
    a, b = ends
    n = len(a)
    if len(b) != n or n < 3:
        raise ValueError(f"prism_obj needs two cross-sections of >= 3 points each, got {n} and {len(b)}")
    lines = [f"v {x:.9f} {y:.9f} {z:.9f}" for x, y, z in (*a, *b)]
    lines.append("f " + " ".join(str(k + 1) for k in reversed(range(n))))
    lines.append("f " + " ".join(str(n + k + 1) for k in range(n)))
    for k in range(n):
        k1 = (k + 1) % n
        lines.append(f"f {k + 1} {k1 + 1} {n + k1 + 1} {n + k + 1}")
    return "\n".join(lines) + "\n"


def _section(chain: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """A closed cross-section from a top chain (increasing abscissa): ends that meet the ground
    continue down at their slope to ``-SINK_M``, raised ends drop vertically (into a neighbour)."""

    def foot(end: tuple[float, float], inner: tuple[float, float]) -> tuple[float, float]:
        if end[1] > 0.0:
            return (end[0], -SINK_M)
        slope = (inner[1] - end[1]) / (inner[0] - end[0])
        return (end[0] - SINK_M / slope, -SINK_M)

    return [foot(chain[0], chain[1]), *chain, foot(chain[-1], chain[-2])]


def _chain_height(chain: list[tuple[float, float]], a: np.ndarray) -> np.ndarray:
    """Height of a top chain at abscissae ``a``; -inf outside it."""
    xs, zs = zip(*chain, strict=True)
    z = np.interp(a, xs, zs)
    return np.where((a >= xs[0]) & (a <= xs[-1]), z, -np.inf)


def _static_hull(
    sim: Sim,
    file_stem: str,
    obj_text: str,
    position: tuple[float, float, float],
    yaw_rad: float,
    friction: float,
    rgba: tuple[float, float, float, float],
) -> int:
    """A static convex body from generated .obj text, placed and yawed, with its friction."""
    path = sim.file_path(f"{file_stem}.obj", obj_text)
    body = sim.create_mesh_body(path, position, _quat_yaw(yaw_rad), rgba)
    sim.change_dynamics(body, -1, lateralFriction=friction)
    return body


def _footprint_ground_z(terrain: Terrain, hazard: HighCenteringRidge | SandTrap) -> float:
    """Highest ground over a hazard's footprint (corners, edge midpoints, centre, reference point)."""
    pts = np.array(hazard.footprint_m())
    mids = (pts + np.roll(pts, -1, axis=0)) / 2
    samples = np.vstack([pts, mids, [np.mean(pts, axis=0)], [hazard.position_m]])
    return float(np.max(terrain.height_at(samples[:, 0], samples[:, 1])))


@dataclass(frozen=True)
class HighCenteringRidge:
    """A flat-topped rock ledge across the route, shorter than the wheelbase: a high-centring trap.

    Profile along the route (u, the heading of a rover meeting it): a near face
    climbs to a flat top ``height_m`` above the ground and ``top_length_m``
    long, and a steep far face (``far_face_deg``) drops back to the ground. The
    front wheels climb the top and roll off its far edge; the nose drops until
    the belly lands flat on the top. The top being shorter than the wheelbase
    and higher than the ground clearance, every wheel then hangs (by
    ``height_m - ground_clearance_m``): the belly carries the whole weight,
    the wheels spin freely at the commanded speed and the body is still
    (REFERENCE.md §4 measured 87-99% belly load on round ridges; here it is
    100%). Reversing or rocking cannot help, as no wheel touches anything;
    a tow that drags the belly back off the top frees it (the belly's 0.5
    times the rock's ``friction`` times the weight, about 13 N, and with
    braked wheels the rear ones then drag too: tests pull with 45 N).

    The window for ``top_length_m`` is narrow and the defaults sit in its
    middle: short enough that the front wheels drop off before the belly
    catches the near edge (then the rover hangs on that edge with one axle
    loaded and backs off: at ``height_m`` 0.075 that needs less than about
    0.26 m), long enough that the centre of mass then lies over the top
    (the front wheel rolls about 0.1 m over the far edge before the belly
    lands: more than about 0.17 m).

    Attributes:
        position_m: (x, y) of the centre of its footprint on the ground.
        yaw_rad: heading of a rover crossing it (the ledge runs perpendicular).
        height_m: top height above the ground.
        half_base_m: half its width along the route at ground level; with
            ``top_length_m`` and ``far_face_deg`` it sets the near face's
            slope (41 degrees at the defaults).
        length_m: ledge length across the route (wider than the rover).
        friction: Coulomb coefficient of the rock.
        top_length_m: length of the flat top along the route.
        far_face_deg: slope of the far face: steep, so that the front wheels
            hang clear of it.
    """

    position_m: tuple[float, float] = (0.0, 0.0)
    yaw_rad: float = 0.0
    height_m: float = 0.075
    half_base_m: float = 0.155
    length_m: float = 1.4
    friction: float = 0.5
    top_length_m: float = 0.21
    far_face_deg: float = 80.0

    kind = "ridge"

    def __post_init__(self) -> None:
        _check_pose(self)
        _check_positive(self, ("height_m", "half_base_m", "length_m", "top_length_m", "far_face_deg"))
        _check_friction(self, ("friction",))
        if self.far_face_deg > 90:
            raise ValueError(f"HighCenteringRidge.far_face_deg must be at most 90, got {self.far_face_deg!r}")
        if self.near_run_m <= 0:
            raise ValueError(
                f"HighCenteringRidge.half_base_m={self.half_base_m!r} leaves no room for the near face: "
                f"2 * half_base_m must exceed top_length_m={self.top_length_m!r} plus the far face's run "
                f"({self.far_run_m!r} m)"
            )

    @property
    def far_run_m(self) -> float:
        """Horizontal run of the far face at ground level."""
        return self.height_m / math.tan(math.radians(self.far_face_deg))

    @property
    def near_run_m(self) -> float:
        """Horizontal run of the near face at ground level."""
        return 2 * self.half_base_m - self.top_length_m - self.far_run_m

    @property
    def near_face_deg(self) -> float:
        return math.degrees(math.atan2(self.height_m, self.near_run_m))

    @property
    def clear_radius_m(self) -> float:
        """Radius around ``position_m`` to keep free of terrain rocks (and level)."""
        return math.hypot(self.length_m / 2, self.half_base_m) + 0.1

    def footprint_m(self) -> tuple[tuple[float, float], ...]:
        return rectangle_footprint(self.position_m, 2 * self.half_base_m, self.length_m, self.yaw_rad)

    def _chain(self) -> list[tuple[float, float]]:
        """Top of the cross-section along u, near foot first."""
        hb, h = self.half_base_m, self.height_m
        near_top = -hb + self.near_run_m
        return [(-hb, 0.0), (near_top, h), (near_top + self.top_length_m, h), (hb, 0.0)]

    def height_above_ground_m(self, x_m: np.ndarray | float, y_m: np.ndarray | float) -> np.ndarray:
        """Height of the ledge's surface above the ground at world points (0 off the ledge).

        For maps and height patches, which must not call PyBullet.
        """
        u, v = _to_local(self, x_m, y_m)
        z = np.maximum(_chain_height(self._chain(), u), 0.0)
        return np.where(np.abs(v) <= self.length_m / 2, z, 0.0)

    def ground_z(self, terrain: Terrain) -> float:
        """Ground height the ledge stands on: the highest point under its footprint.

        Taking the maximum keeps the top at least ``height_m`` above the ground
        all over, so the rover high-centres wherever it meets it.
        """
        return _footprint_ground_z(terrain, self)

    def build(self, sim: Sim, terrain: Terrain, name: str = "hazard") -> Obstacle:
        """Create the ledge in ``sim``, register it as ``name`` and record it on ``terrain``."""
        half_len = self.length_m / 2
        obj = prism_obj(tuple([(u, v, z) for u, z in _section(self._chain())] for v in (-half_len, half_len)))
        pos = (float(self.position_m[0]), float(self.position_m[1]), self.ground_z(terrain))
        body = _static_hull(sim, "ledge", obj, pos, self.yaw_rad, self.friction, ROCK_RGBA)
        sim.register(name, body)
        obstacle = Obstacle(
            kind=self.kind,
            center_m=(float(self.position_m[0]), float(self.position_m[1])),
            radius_m=math.hypot(half_len, self.half_base_m),
            height_m=self.height_m,
            footprint_m=self.footprint_m(),
            body_id=body,
            blocking=True,
        )
        terrain.add_obstacle(obstacle)
        return obstacle


@dataclass(frozen=True)
class SandTrap:
    """A hollow of loose sand behind a firm rock rim: easy to drop into, impossible to climb out of alone.

    In the hazard's frame (u along ``yaw_rad``, v to the left, origin at
    ``position_m``, the foot of the back wall on the centre line), heights above
    the ground:

    * from the mouth at ``u = -channel_length_m`` a firm rock ramp (the rim,
      ``rim_friction``) climbs to ``wall_height_m`` and runs flat for
      ``rim_width_m``, followed by ``lip_top_m`` of sand at the same height;
    * there a lip of loose sand drops at ``lip_slope_deg`` to the sand floor,
      ``floor_height_m`` high and ``floor_length_m`` long, whose half-width
      narrows from ``mouth_half_width_m`` at the lip to ``half_width_m`` at
      the back (straight at the defaults);
    * sand side walls (``wall_slope_deg``, ``wall_height_m``, ``wall_top_m``
      flat on top) and a steep sand bank at the back (``back_wall_slope_deg``,
      ``back_wall_height_m``, taller than a wheel so no wheel reaches its
      edge) close the floor; their outer faces fall at sand's angle of repose.

    The rover climbs the firm ramp and drops over the 7 cm lip; if its belly
    touches the edge it slides over on the sand strip (on bare rock it could
    hang there). On the floor its wheels carry it, at sand's traction:
    ``friction`` times the tyre's 1.0. The floor is as long as the rover, so
    pressed against the bank it has its rear wheels at the lip and no free
    play: the first motion a tow gives it is up the lip. Pushing into the
    bank, its wheels spin and their staggered lugs make the body jiggle
    (about 0.015 m/s and 0.025 rad/s rms), which the sand's soft, damped
    contact (``sand_stiffness_n_per_m``, ``sand_damping_n_s_per_m``: about
    6 mm of sinkage under a wheel) keeps moderate, as loose sand does: the
    formal criterion holds on 90-98% of the samples. It cannot climb any way
    out: a wheel pressed
    against a lip of slope ``a`` rises only if the other axle pushes it with
    about ``tan(a - atan(mu))`` times its load, and on sand that axle pushes
    with ``mu`` times its own (0.84 against 0.25 at the defaults; a 40-degree
    lip let it reverse out). A tow needs no traction: pulled back at its rear
    hook with its wheels free or helping in reverse, the rover rides up the
    lip with 30-40 N (braked, its wheels slide and need about 57 N). The
    rescuer stands on the firm rim behind, close enough to hook the rear,
    with a rock grip for its pull.

    Attributes:
        position_m, yaw_rad: pose of the trap (see above).
        half_width_m: floor half-width at the back; a little more than half
            the rover's width, so it cannot turn round.
        mouth_half_width_m: floor half-width at the entry lip (>= half_width_m;
            the side walls are lofted between the two, exact when equal).
        channel_length_m: from the mouth (foot of the rim ramp) to the back
            bank; the ramp takes what the rim, sand strip, lip and floor leave.
        wall_slope_deg, wall_height_m: the side walls' slope and the height of
            the rim and side walls above the ground.
        floor_height_m: height of the sand floor above the ground: a few
            centimetres, so the ground under it stays out of contact reach.
        friction: Coulomb coefficient of the sand.
        cell_m: unused since the trap is built from exact convex solids
            rather than a heightfield; kept so existing arguments stay valid.
        floor_length_m: floor length from the lip's foot to the back bank:
            the rover's length between its nose on the bank and its rear wheels
            on the lip.
        rim_width_m: flat length of the rock rim.
        lip_top_m: strip of sand at rim height between the rock and the lip.
        wall_top_m: flat top of the sand walls.
        lip_slope_deg: slope of the entry lip.
        back_wall_height_m, back_wall_slope_deg: the bank at the back.
        rim_friction: Coulomb coefficient of the rock rim (the terrain's).
        sand_stiffness_n_per_m, sand_damping_n_s_per_m: the sand's contact
            (PyBullet's ``contactStiffness``/``contactDamping``).
    """

    position_m: tuple[float, float] = (0.0, 0.0)
    yaw_rad: float = 0.0
    half_width_m: float = 0.4
    mouth_half_width_m: float = 0.4
    channel_length_m: float = 1.9
    wall_slope_deg: float = 50.0
    wall_height_m: float = 0.10
    floor_height_m: float = 0.03
    friction: float = 0.25
    cell_m: float = 0.05
    floor_length_m: float = 0.72
    rim_width_m: float = 0.5
    lip_top_m: float = 0.05
    wall_top_m: float = 0.2
    lip_slope_deg: float = 50.0
    back_wall_height_m: float = 0.25
    back_wall_slope_deg: float = 80.0
    rim_friction: float = TerrainConfig.friction
    sand_stiffness_n_per_m: float = 2000.0
    sand_damping_n_s_per_m: float = 300.0

    kind = "sand_trap"

    def __post_init__(self) -> None:
        _check_pose(self)
        _check_positive(
            self,
            (
                "half_width_m",
                "mouth_half_width_m",
                "channel_length_m",
                "wall_slope_deg",
                "wall_height_m",
                "floor_height_m",
                "cell_m",
                "floor_length_m",
                "rim_width_m",
                "lip_top_m",
                "wall_top_m",
                "lip_slope_deg",
                "back_wall_height_m",
                "back_wall_slope_deg",
                "sand_stiffness_n_per_m",
                "sand_damping_n_s_per_m",
            ),
        )
        _check_friction(self, ("friction", "rim_friction"))
        if self.mouth_half_width_m < self.half_width_m:
            raise ValueError(
                f"SandTrap.mouth_half_width_m={self.mouth_half_width_m!r} must be >= "
                f"half_width_m={self.half_width_m!r} (the channel narrows inwards)"
            )
        for name in ("wall_slope_deg", "lip_slope_deg", "back_wall_slope_deg"):
            if getattr(self, name) >= 85:
                raise ValueError(f"SandTrap.{name} must be below 85, got {getattr(self, name)!r}")
        for name in ("wall_height_m", "back_wall_height_m"):
            if self.floor_height_m >= getattr(self, name):
                raise ValueError(
                    f"SandTrap.floor_height_m={self.floor_height_m!r} must be below "
                    f"{name}={getattr(self, name)!r}"
                )
        # The rover must not be able to climb the lips and walls on this sand.
        steepest = min(self.wall_slope_deg, self.lip_slope_deg, self.back_wall_slope_deg)
        if self.friction >= math.tan(math.radians(steepest)):
            raise ValueError(
                f"SandTrap.friction={self.friction!r} must be below the tangent of the wall and lip slopes "
                f"({math.tan(math.radians(steepest))!r}), or they can be climbed"
            )
        if self.ramp_run_m <= 0:
            raise ValueError(
                f"SandTrap.channel_length_m={self.channel_length_m!r} leaves no room for the rim ramp: it "
                f"must exceed floor_length_m + lip run + lip_top_m + rim_width_m = "
                f"{self.channel_length_m - self.ramp_run_m!r}"
            )

    # -- geometry ---------------------------------------------------------------------------------

    @property
    def wall_run_m(self) -> float:
        """Horizontal run of a side wall from the floor to its top."""
        return (self.wall_height_m - self.floor_height_m) / math.tan(math.radians(self.wall_slope_deg))

    @property
    def lip_run_m(self) -> float:
        """Horizontal run of the entry lip from the floor to the rim."""
        return (self.wall_height_m - self.floor_height_m) / math.tan(math.radians(self.lip_slope_deg))

    @property
    def ramp_run_m(self) -> float:
        """Horizontal run of the firm ramp from the mouth to the rim top."""
        used = self.floor_length_m + self.lip_run_m + self.lip_top_m + self.rim_width_m
        return self.channel_length_m - used

    def _u_chains(self) -> dict[str, list[tuple[float, float]]]:
        """Top chains (u, height) of the parts that span the trap's width: rim, lip, back bank."""
        f, h, hb = self.floor_height_m, self.wall_height_m, self.back_wall_height_m
        lip_foot = -self.floor_length_m
        lip_top = lip_foot - self.lip_run_m
        rock_edge = lip_top - self.lip_top_m
        rim_top = rock_edge - self.rim_width_m
        bank_top = (hb - f) / math.tan(math.radians(self.back_wall_slope_deg))
        bank_end = bank_top + self.wall_top_m
        return {
            "rim": [(-self.channel_length_m, 0.0), (rim_top, h), (rock_edge, h)],
            "lip": [(rock_edge, h), (lip_top, h), (lip_foot, f)],
            "back": [(0.0, f), (bank_top, hb), (bank_end, hb), (bank_end + _repose_run(hb), 0.0)],
        }

    def _side_chain(self, half_m: float) -> list[tuple[float, float]]:
        """Top chain (|v|, height) of a side wall whose foot is at ``half_m``."""
        f, h = self.floor_height_m, self.wall_height_m
        top = half_m + self.wall_run_m
        return [(half_m, f), (top, h), (top + self.wall_top_m, h), (self._v_half, 0.0)]

    @property
    def _v_half(self) -> float:
        return self.mouth_half_width_m + self.wall_run_m + self.wall_top_m + _repose_run(self.wall_height_m)

    @property
    def _extent_local(self) -> tuple[float, float, float]:
        """(u_min, u_max, v_half) of the trap in the hazard frame."""
        return -self.channel_length_m, self._u_chains()["back"][-1][0], self._v_half

    @property
    def clear_radius_m(self) -> float:
        """Radius around ``position_m`` to keep free of terrain rocks (and level)."""
        u0, u1, vh = self._extent_local
        return math.hypot(max(-u0, u1), vh) + 0.1

    def footprint_m(self) -> tuple[tuple[float, float], ...]:
        u0, u1, vh = self._extent_local
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        center = (
            self.position_m[0] + c * (u0 + u1) / 2,
            self.position_m[1] + s * (u0 + u1) / 2,
        )
        return rectangle_footprint(center, u1 - u0, 2 * vh, self.yaw_rad)

    def _half_width(self, u: np.ndarray) -> np.ndarray:
        taper = np.clip(-u / self.floor_length_m, 0.0, 1.0)
        return self.half_width_m + (self.mouth_half_width_m - self.half_width_m) * taper

    def local_profile_m(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Surface height above the ground at hazard-frame points: the top of whichever solid is highest.

        0 outside the trap. Exact for a straight channel; with a taper the
        side walls' hull bends slightly between their end sections.
        """
        u = np.asarray(u, dtype=float)
        v = np.abs(np.asarray(v, dtype=float))
        u0, u1, vh = self._extent_local
        z = np.full(np.broadcast_shapes(u.shape, v.shape), -np.inf)
        for chain in self._u_chains().values():
            z = np.maximum(z, _chain_height(chain, u))
        half = self._half_width(u)
        on_floor = (u >= -self.floor_length_m) & (u <= 0.0) & (v <= half)
        z = np.maximum(z, np.where(on_floor, self.floor_height_m, -np.inf))
        # The side walls' chain moves with the floor's half-width; its outer foot stays at vh.
        f, h, run, top = self.floor_height_m, self.wall_height_m, self.wall_run_m, self.wall_top_m
        w = v - half
        outer = h * (vh - v) / np.maximum(vh - half - run - top, 1e-9)
        wall = np.where(w < run, f + (h - f) * w / run, np.where(w < run + top, h, outer))
        wall = np.where((v >= half) & (v <= vh), wall, -np.inf)
        along = (u >= self._u_chains()["lip"][0][0]) & (u <= 0.0)
        z = np.maximum(z, np.where(along, wall, -np.inf))
        inside = (u >= u0) & (u <= u1) & (v <= vh)
        return np.where(inside, np.maximum(z, 0.0), 0.0)

    def height_above_ground_m(self, x_m: np.ndarray | float, y_m: np.ndarray | float) -> np.ndarray:
        """Height of the trap's surface above the ground at world points (0 off the trap).

        The profile of ``local_profile_m``; for maps and height patches, which
        must not call PyBullet.
        """
        u, v = _to_local(self, x_m, y_m)
        return self.local_profile_m(u, v)

    def _solids(self) -> list[tuple[str, str, bool]]:
        """(part name, .obj text, is sand) of each convex solid, in the hazard frame."""
        u0, u1, vh = self._extent_local
        chains = self._u_chains()

        def across(chain: list[tuple[float, float]]) -> str:
            section = _section(chain)
            return prism_obj(tuple([(u, v, z) for u, z in section] for v in (-vh, vh)))

        solids = [("rim", across(chains["rim"]), False), ("lip", across(chains["lip"]), True)]
        solids.append(("back", across(chains["back"]), True))
        lip_foot, z0 = -self.floor_length_m, -SINK_M
        hm, hb = self.mouth_half_width_m, self.half_width_m
        f = self.floor_height_m
        floor = prism_obj(
            (
                [(lip_foot, -hm, z0), (lip_foot, hm, z0), (lip_foot, hm, f), (lip_foot, -hm, f)],
                [(0.0, -hb, z0), (0.0, hb, z0), (0.0, hb, f), (0.0, -hb, f)],
            )
        )
        solids.append(("floor", floor, True))
        u_start = chains["lip"][0][0]
        for side in (-1.0, 1.0):
            ends = []
            for u, half in ((u_start, hm), (0.0, hb)):
                ends.append([(u, side * w, z) for w, z in _section(self._side_chain(half))])
            solids.append((f"side{int(side):+d}", prism_obj((ends[0], ends[1])), True))
        return solids

    def ground_z(self, terrain: Terrain) -> float:
        """Ground height the trap stands on: the highest point under its footprint."""
        return _footprint_ground_z(terrain, self)

    def build(self, sim: Sim, terrain: Terrain, name: str = "hazard") -> Obstacle:
        """Create the trap in ``sim`` and record it on ``terrain``.

        The floor is registered as ``name`` (the obstacle's body); the other
        parts as ``name/rim``, ``name/lip``, ``name/back``, ``name/side-1``,
        ``name/side+1``.
        """
        pos = (float(self.position_m[0]), float(self.position_m[1]), self.ground_z(terrain))
        body = -1
        for part, obj, sand in self._solids():
            friction = self.friction if sand else self.rim_friction
            rgba = SAND_RGBA if sand else ROCK_RGBA
            part_body = _static_hull(sim, f"trap_{part}", obj, pos, self.yaw_rad, friction, rgba)
            if sand:
                # Loose sand gives: a soft, damped contact absorbs the lugs' kicks.
                sim.change_dynamics(
                    part_body,
                    -1,
                    contactStiffness=self.sand_stiffness_n_per_m,
                    contactDamping=self.sand_damping_n_s_per_m,
                )
            if part == "floor":
                body = sim.register(name, part_body)
            else:
                sim.register(f"{name}/{part}", part_body)
        u0, u1, vh = self._extent_local
        obstacle = Obstacle(
            kind=self.kind,
            center_m=(float(self.position_m[0]), float(self.position_m[1])),
            radius_m=math.hypot(max(-u0, u1), vh),
            height_m=max(self.wall_height_m, self.back_wall_height_m),
            footprint_m=self.footprint_m(),
            body_id=body,
            blocking=True,
        )
        terrain.add_obstacle(obstacle)
        return obstacle


def _repose_run(height_m: float) -> float:
    """Horizontal run of a sand face of this height at the angle of repose."""
    return height_m / math.tan(math.radians(SAND_REPOSE_DEG))


Hazard = HighCenteringRidge | SandTrap
