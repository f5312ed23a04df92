"""Pictures of the mission: a camera on the PyBullet world plus the tow line and a status overlay.

:class:`MissionRenderer` renders with PyBullet's software TinyRenderer
(``getCameraImage``), so it works headless. The tow line is not a body, so it
is drawn on the image: its end points are projected with the same view and
projection matrices the camera used. The overlay lists each rover's phase and
P(entrapped) and the simulated time, drawn with Pillow's ``ImageDraw`` (a
matplotlib dependency); without Pillow only the line is drawn.

Cameras: ``"overview"`` looks down at about 55 degrees on the rovers'
centroid from a distance that keeps them all in view; ``"chase"`` follows one
rover from behind.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from detector.validation import (
    at_least,
    boolean,
    checked,
    float_in,
    instance_of,
    one_of,
    positive_float,
    validate_fields,
)

CAMERAS = ("overview", "chase")
MAX_IMAGE_PX = 4096
_LINE_COLOUR = (255, 220, 40)
_PHASE_COLOURS = {
    "explore": (200, 200, 200),
    "entrapped": (255, 140, 0),
    "sos_sent": (255, 60, 60),
    "approaching": (120, 180, 255),
    "docked": (80, 220, 255),
    "towing": (255, 220, 40),
    "freed": (120, 255, 120),
    "resumed": (180, 255, 180),
    "done": (60, 255, 60),
    "failed": (255, 0, 0),
}


def _image_size(name: str, value: object) -> int:
    """Pixels along one side of the image: an int in [16, ``MAX_IMAGE_PX``]."""
    size = at_least(16)(name, value)
    if size > MAX_IMAGE_PX:
        raise ValueError(f"{name} must be an integer in [16, {MAX_IMAGE_PX}], got {value!r}")
    return size


@dataclass(frozen=True)
class RenderConfig:
    """How to picture the mission.

    Attributes:
        width_px, height_px: image size, each in [16, 4096].
        camera: one of ``CAMERAS``.
        chase_agent: the rover the ``"chase"`` camera follows.
        fov_deg: vertical field of view, in (1, 170).
        min_distance_m: closest the overview camera comes to the rovers' centroid.
        pitch_deg: the overview camera's pitch, in (-90, 0) (looking down).
        overlay: draw the status text (phases, P(entrapped), time).
    """

    width_px: int = checked(480, _image_size)
    height_px: int = checked(360, _image_size)
    camera: str = checked("overview", one_of(*CAMERAS))
    chase_agent: str = checked("rover_0", instance_of(str))
    fov_deg: float = checked(50.0, float_in(1.0, 170.0, closed=False))
    min_distance_m: float = checked(5.0, positive_float)
    pitch_deg: float = checked(-55.0, float_in(-90.0, 0.0, closed=False))
    overlay: bool = checked(True, boolean)

    def __post_init__(self) -> None:
        validate_fields(self)


def project(points_world: np.ndarray, view: list[float], projection: list[float], width: int, height: int):
    """Pixel coordinates (u right, v down) and an in-front flag of world points.

    PyBullet returns its matrices as 16 floats in column-major (OpenGL) order.
    """
    v = np.asarray(view, dtype=float).reshape(4, 4, order="F")
    p = np.asarray(projection, dtype=float).reshape(4, 4, order="F")
    pts = np.asarray(points_world, dtype=float).reshape(-1, 3)
    homogeneous = np.concatenate([pts, np.ones((len(pts), 1))], axis=1)
    clip = homogeneous @ (p @ v).T
    w = clip[:, 3]
    front = w > 1e-9
    safe = np.where(front, w, 1.0)
    ndc = clip[:, :3] / safe[:, None]
    u = (ndc[:, 0] + 1.0) * 0.5 * width
    vv = (1.0 - ndc[:, 1]) * 0.5 * height
    return np.stack([u, vv], axis=1), front


class MissionRenderer:
    """Renders a :class:`rescue_env.envs.mission_env.RoverRescueEnv` to an RGB uint8 array."""

    def __init__(self, config: RenderConfig | None = None) -> None:
        self.config = config if config is not None else RenderConfig()

    def camera(self, env) -> tuple[list[float], list[float]]:
        """View and projection matrices for the configured camera."""
        cfg = self.config
        sim = env.sim
        positions = np.array([r.read_base()[0] for r in env.rovers])
        if cfg.camera == "chase":
            i = env.possible_agents.index(cfg.chase_agent)
            _, quat, _, _ = env.rovers[i].read_base()
            yaw = math.degrees(sim.euler_from_quaternion(quat)[2])
            target = positions[i]
            view = sim.view_matrix(target.tolist(), 3.0, yaw - 90.0, -25.0, 0.0)
        else:
            target = positions.mean(axis=0)
            spread = float(np.max(np.linalg.norm(positions[:, :2] - target[:2], axis=1)))
            distance = max(cfg.min_distance_m, 2.2 * spread + 2.0)
            view = sim.view_matrix(target.tolist(), distance, 0.0, cfg.pitch_deg, 0.0)
        aspect = cfg.width_px / cfg.height_px
        projection = sim.projection_matrix(cfg.fov_deg, aspect, 0.05, 100.0)
        return view, projection

    def render(self, env) -> np.ndarray:
        cfg = self.config
        view, projection = self.camera(env)
        image = env.sim.camera_image(cfg.width_px, cfg.height_px, view, projection)
        segments = env.tow_segments()
        try:
            from PIL import Image, ImageDraw
        except ImportError:  # pragma: no cover - Pillow ships with matplotlib
            for a, b, _ in segments:
                self._draw_line_numpy(image, a, b, view, projection)
            return image
        pil = Image.fromarray(image)
        draw = ImageDraw.Draw(pil)
        for a, b, _ in segments:
            uv, front = project(np.stack([a, b]), view, projection, cfg.width_px, cfg.height_px)
            if front.all():
                draw.line([tuple(uv[0]), tuple(uv[1])], fill=_LINE_COLOUR, width=3)
        if cfg.overlay:
            self._overlay(draw, env)
        return np.asarray(pil, dtype=np.uint8).copy()

    def _overlay(self, draw, env) -> None:
        mission = env.mission
        lines = [f"t = {env.sim_time_s:6.1f} s   {env.layout.scenario}"]
        colours = [(255, 255, 255)]
        for i, agent in enumerate(env.possible_agents):
            phase = mission.phase[i]
            p = float(env.p_entrapped[i])
            lines.append(f"{agent}  {mission.role[i]:<8} {phase:<11} P(entrapped) {p:4.2f}")
            colours.append(_PHASE_COLOURS.get(phase, (255, 255, 255)))
        height = 14 * len(lines) + 6
        draw.rectangle([0, 0, self.config.width_px, height], fill=(0, 0, 0))
        for k, (text, colour) in enumerate(zip(lines, colours, strict=True)):
            draw.text((6, 3 + 14 * k), text, fill=colour)

    def _draw_line_numpy(self, image, a, b, view, projection) -> None:
        cfg = self.config
        uv, front = project(np.stack([a, b]), view, projection, cfg.width_px, cfg.height_px)
        if not front.all():
            return
        n = int(max(2, np.max(np.abs(uv[1] - uv[0]))))
        for s in np.linspace(0.0, 1.0, n):
            u, v = (uv[0] + s * (uv[1] - uv[0])).astype(int)
            if 0 <= v < image.shape[0] and 0 <= u < image.shape[1]:
                image[v, u] = _LINE_COLOUR
