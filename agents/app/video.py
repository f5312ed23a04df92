"""The demo video: a composed frame per control step, streamed to an MP4, and a GIF preview.

A frame (:class:`FrameComposer`) has four parts::

    +--------------------------------+---------------+
    | 3-D view (TinyRenderer), name  | map, top-down |
    | labels, tow line, headline     |               |
    +--------------------------------+---------------+
    | strip chart: P(entrapped) per  | status: time, |
    | rover, tow tension, events     | roles, alarms |
    +--------------------------------+---------------+

The 3-D view is two thirds of the frame's height; its camera
(:class:`ActionCamera`) frames the victim from the start, the victim and its
rescuer during the rescue and every rover otherwise, smoothly. The rovers'
decks are painted by role (victim red, rescuer blue, explorer light grey)
through :meth:`rescue_env.sim.bullet.Sim.set_colour` whenever a role changes.
PyBullet's software renderer costs about 0.4 us per pixel, so the view is
rendered every ``VideoConfig.view_every_frames``-th frame at
``VideoConfig.view_scale`` of its panel and scaled up; the 2-D panels
(:mod:`agents.app.video_panels`) are drawn every frame.

:class:`VideoRecorder` writes ``rescue.mp4`` (H.264 through imageio-ffmpeg)
and ``rescue_preview.gif`` (every few frames, ``gif_width_px`` wide), each
under a temporary name moved into place only when the run finishes
(:mod:`rescue_env.data.atomic`). Without imageio-ffmpeg only the GIF is written.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from PIL import Image

from agents.app.video_config import VideoConfig
from agents.app.video_panels import (
    ROLE_RGB,
    TOW_RGB,
    Box,
    MapPanel,
    Painter,
    Snapshot,
    StatusPanel,
    StripChart,
    fitting_font,
    font,
    phase_text,
    place_labels,
    role_rgb,
)
from rescue_env.data.atomic import atomic_path, partial_path
from rescue_env.sim.render import project

#: The rover's base link has two visuals, the belly then the deck (rescue_env.sim.urdf); the deck shows
#: the role and the belly stays dark, so that a rover still reads as a rover.
DECK_SHAPE_INDEX = 1
#: Vertical field of view of the 3-D view (deg) and its pitch (deg, looking down).
FOV_DEG = 50.0
PITCH_DEG = -36.0
#: The camera looks from behind the victim's starting heading, turned this far to its left (deg),
#: so that the victim, the hazard ahead of it and a rescuer coming up its lane are all in view.
YAW_OFFSET_DEG = -125.0
#: Camera distance (m): at least MIN_DISTANCE_M, else DISTANCE_PER_SPREAD times the spread of the
#: rovers framed plus DISTANCE_MARGIN_M (with the 50 deg field of view both ends stay in the picture).
MIN_DISTANCE_M = 4.5
DISTANCE_PER_SPREAD = 1.1
DISTANCE_MARGIN_M = 3.0
#: Time constant (simulated s) of the camera's smoothing: it glides rather than jumps when a role changes.
CAMERA_TAU_S = 1.5
#: Phase changes ticked on the strip chart, and their labels.
EVENT_LABELS = {
    "sos_sent": "{agent} SOS",
    "towing": "towing",
    "freed": "freed",
    "done": "{agent} done",
    "failed": "{agent} failed",
}
#: Palette of the GIF preview: 64 colours by octree keep the role colours true and the text legible at
#: 480 px (0.8 MB for the default demo; median cut, Pillow's default, turned the blues and yellows grey).
GIF_COLOURS = 64
#: Label height above a rover's centre (m).
LABEL_HEIGHT_M = 0.45


def frame_boxes(width_px: int, height_px: int) -> dict[str, Box]:
    """The four panels' boxes (left, top, width, height) of a frame of this size."""
    top_h = round(height_px * 2 / 3)
    view_w = min(round(top_h * 16 / 9), width_px - width_px // 4)
    bottom_h = height_px - top_h
    return {
        "view": (0, 0, view_w, top_h),
        "map": (view_w, 0, width_px - view_w, top_h),
        "strip": (0, top_h, view_w, bottom_h),
        "status": (view_w, top_h, width_px - view_w, bottom_h),
    }


class ActionCamera:
    """Aims the 3-D view at the rovers that matter now; smooths the aim over simulated time.

    Args:
        victim: the scenario's victim (framed before any SOS), or None: every rover.
    """

    def __init__(self, victim: str | None) -> None:
        self.victim = victim
        self._target: np.ndarray | None = None
        self._distance_m = MIN_DISTANCE_M
        self._yaw_deg = 0.0
        self._t_s = 0.0
        self._rescue_seen = False

    def framed(self, agents: Sequence[str], roles: Sequence[str]) -> list[int]:
        """Indices of the rovers to frame: the rescue pair, else the victim-to-be before its SOS, else all."""
        pair = [i for i, role in enumerate(roles) if role in ("victim", "rescuer")]
        if pair:
            self._rescue_seen = True
            return pair
        if self.victim is not None and self.victim in agents and not self._rescue_seen:
            return [list(agents).index(self.victim)]
        return list(range(len(agents)))

    def aim(
        self,
        t_s: float,
        agents: Sequence[str],
        positions_m: np.ndarray,
        yaws_rad: np.ndarray,
        roles: Sequence[str],
    ) -> tuple[np.ndarray, float, float]:
        """(target xyz m, distance m, yaw deg) of the view at ``t_s``."""
        chosen = self.framed(agents, roles)
        points = positions_m[chosen]
        target = points.mean(axis=0)
        spread = float(np.max(np.linalg.norm(points[:, :2] - target[:2], axis=1))) * 2.0
        distance = max(MIN_DISTANCE_M, DISTANCE_PER_SPREAD * spread + DISTANCE_MARGIN_M)
        if self._target is None:
            first = (
                list(agents).index(self.victim) if self.victim is not None and self.victim in agents else 0
            )
            self._yaw_deg = math.degrees(float(yaws_rad[first])) + YAW_OFFSET_DEG
            self._target, self._distance_m = target, distance
        else:
            alpha = 1.0 - math.exp(-max(t_s - self._t_s, 0.0) / CAMERA_TAU_S)
            self._target = self._target + alpha * (target - self._target)
            self._distance_m += alpha * (distance - self._distance_m)
        self._t_s = t_s
        return self._target.copy(), self._distance_m, self._yaw_deg


def _alarm_raised(env) -> np.ndarray:
    """Each rover's onboard alarm (all False before the alarm's first update, at the reset)."""
    alarm = env.onboard.alarm
    if alarm.batch_shape is None:
        return np.zeros(len(env.possible_agents), dtype=bool)
    return np.asarray(alarm.raised, dtype=bool).reshape(-1)


class FrameComposer:
    """Composes one RGB frame (height_px, width_px, 3) uint8 of the mission per call.

    Call :meth:`frame` after the env's reset and after every step; it keeps the
    history the map's trails and the strip chart show. ``timings_s`` sums the
    wall time of each part (``view``, ``panels``) for benchmarks.
    """

    def __init__(self, config: VideoConfig | None = None) -> None:
        self.config = config if config is not None else VideoConfig()
        self.boxes = frame_boxes(self.config.width_px, self.config.height_px)
        self.scale = self.config.height_px / 720.0
        self._band_px = int(38 * self.scale)  # the headline's band at the top of the 3-D view
        self.history: list[Snapshot] = []
        self.events: list[tuple[float, str]] = []
        self.timings_s = {"view": 0.0, "panels": 0.0}
        self.frames = 0
        self._view: Image.Image | None = None
        self._painted: dict[int, str] = {}
        self._panels: tuple[MapPanel, StripChart, StatusPanel] | None = None
        self._camera: ActionCamera | None = None

    def _start(self, env) -> None:
        """Panels that need the episode's map and layout (built at the first frame)."""
        agents = tuple(env.possible_agents)
        known = env.known_map()
        layout = env.layout
        hazard = None
        if layout.hazard is not None:
            hazard = (float(layout.hazard.position_m[0]), float(layout.hazard.position_m[1]))
        rover_cfg = env.rovers[0].config
        cfg = env.config
        self._panels = (
            MapPanel(
                self.boxes["map"],
                known["obstacles"],
                layout.routes,
                agents,
                (rover_cfg.body_length_m, rover_cfg.body_width_m),
                hazard,
                self.scale,
            ),
            StripChart(
                self.boxes["strip"], agents, cfg.alarm_threshold, self.config.strip_window_s, self.scale
            ),
            StatusPanel(self.boxes["status"], agents, self.config.speed_up(cfg.control_rate_hz), self.scale),
        )
        self._camera = ActionCamera(layout.victim)

    def snapshot(self, env) -> Snapshot:
        """The mission's state now, as the panels draw it."""
        bases = [rover.read_base() for rover in env.rovers]
        positions = np.array([b[0] for b in bases], dtype=float)
        yaws = np.array([env.sim.euler_from_quaternion(b[1])[2] for b in bases], dtype=float)
        tow = tuple(
            ((float(a[0]), float(a[1])), (float(b[0]), float(b[1])), float(tension))
            for a, b, tension in env.tow_segments()
        )
        return Snapshot(
            t_s=env.sim_time_s,
            xy_m=positions[:, :2],
            yaw_rad=yaws,
            roles=tuple(str(r) for r in env.mission.role),
            phases=tuple(str(p) for p in env.mission.phase),
            p_entrapped=np.asarray(env.p_entrapped, dtype=float),
            alarm=_alarm_raised(env),
            tow=tow,
        )

    def frame(self, env) -> np.ndarray:
        """The next frame: the 3-D view (re-rendered every ``view_every_frames``-th frame) and the panels."""
        if self._panels is None:
            self._start(env)
        assert self._panels is not None
        now = self.snapshot(env)
        self._note_events(env.possible_agents, now)
        self.history.append(now)
        self._paint_roles(env, now.roles)
        start = time.perf_counter()
        if self._view is None or self.frames % self.config.view_every_frames == 0:
            self._view = self._render_view(env, now)
        mid = time.perf_counter()
        image = Image.new("RGB", (self.config.width_px, self.config.height_px))
        image.paste(self._view, self.boxes["view"][:2])
        map_panel, strip, status = self._panels
        map_panel.draw(image, self.history, self.config.trail_s)
        strip.draw(image, self.history, self.events)
        status.draw(image, now, env.layout.scenario)
        out = np.asarray(image, dtype=np.uint8)
        self.timings_s["view"] += mid - start
        self.timings_s["panels"] += time.perf_counter() - mid
        self.frames += 1
        return out

    def _note_events(self, agents: Sequence[str], now: Snapshot) -> None:
        """Phase changes since the last frame become strip-chart ticks (``rover_1 sos_sent``)."""
        if not self.history:
            return
        before = self.history[-1]
        for agent, old, new in zip(agents, before.phases, now.phases, strict=True):
            if new != old and new in EVENT_LABELS:
                label = EVENT_LABELS[new].format(agent=agent)
                if (now.t_s, label) not in self.events:  # the rescue pair enter towing and freed together
                    self.events.append((now.t_s, label))

    def _paint_roles(self, env, roles: Sequence[str]) -> None:
        """Paint each rover's deck in its role's colour when the role changed."""
        for i, (rover, role) in enumerate(zip(env.rovers, roles, strict=True)):
            if self._painted.get(i) != role:
                rgba = (*(c / 255.0 for c in ROLE_RGB.get(role, ROLE_RGB["explorer"])), 1.0)
                env.sim.set_colour(rover.body_id, -1, rgba, shape_index=DECK_SHAPE_INDEX)
                self._painted[i] = role

    def _render_view(self, env, now: Snapshot) -> Image.Image:
        """The TinyRenderer view at ``view_scale``, scaled to its panel, with labels, line and headline."""
        assert self._camera is not None
        _, _, w, h = self.boxes["view"]
        # Only the part below the headline band is rendered: TinyRenderer's cost is per pixel.
        band = self._band_px
        scene_h = h - band
        rw, rh = max(16, round(w * self.config.view_scale)), max(16, round(scene_h * self.config.view_scale))
        positions = np.array([rover.read_base()[0] for rover in env.rovers], dtype=float)
        target, distance, yaw = self._camera.aim(
            now.t_s, env.possible_agents, positions, now.yaw_rad, now.roles
        )
        sim = env.sim
        view = sim.view_matrix(target.tolist(), distance, yaw, PITCH_DEG, 0.0)
        fov_deg = 2.0 * math.degrees(math.atan(math.tan(math.radians(FOV_DEG / 2.0)) * scene_h / h))
        projection = sim.projection_matrix(fov_deg, w / scene_h, 0.05, 80.0)
        scene = Image.fromarray(sim.camera_image(rw, rh, view, projection))
        if (rw, rh) != (w, scene_h):
            scene = scene.resize((w, scene_h), Image.Resampling.BILINEAR)
        image = Image.new("RGB", (w, h))
        image.paste(scene, (0, band))
        draw = Painter(image)

        def to_frame(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            uv, front = project(points, view, projection, w, scene_h)
            return uv + np.array([0.0, band]), front

        for a, b, _ in env.tow_segments():
            uv, front = to_frame(np.stack([a, b]))
            if front.all():
                draw.line([tuple(uv[0]), tuple(uv[1])], fill=TOW_RGB, width=max(2, int(4 * self.scale)))
        uv, front = to_frame(positions + np.array([0.0, 0.0, LABEL_HEIGHT_M]))
        label_font = font(int(17 * self.scale), bold=True)
        shown = [
            i
            for i in range(len(env.possible_agents))
            if front[i] and 0 <= uv[i, 0] < w and band + 20 * self.scale <= uv[i, 1] < h
        ]
        texts = [f"{env.possible_agents[i]} ({now.roles[i]})" for i in shown]
        widths = [draw.textlength(text, font=label_font) for text in texts]
        # A label that would cover an earlier one moves up a line.
        boxes = [
            (uv[i, 0] - wd / 2, uv[i, 1] - 22 * self.scale, wd, 21 * self.scale)
            for i, wd in zip(shown, widths, strict=True)
        ]
        for (left, top, _, _), shift, text, i in zip(
            boxes, place_labels(boxes, -21 * self.scale), texts, shown, strict=True
        ):
            draw.text((left, top + shift), text, fill=role_rgb(now.roles[i]), font=label_font, stroke_width=3)
        self._headline(draw, now, env.possible_agents, w)
        return image

    def _headline(self, draw: Painter, now: Snapshot, agents: Sequence[str], width_px: int) -> None:
        """The story in one line on a dark band: the victim's and the rescuer's phases."""
        parts = [
            f"{agent} ({role}): {phase_text(role, phase)}"
            for agent, role, phase in zip(agents, now.roles, now.phases, strict=True)
            if role != "explorer"
        ]
        if not parts:
            done = all(phase == "done" for phase in now.phases)
            parts = ["every rover's route done" if done else "the rovers explore their routes"]
        band = self._band_px
        draw.rectangle([0, 0, width_px, band], fill=(0, 0, 0))
        text = "   |   ".join(parts)
        face = fitting_font(text, width_px - int(24 * self.scale), int(21 * self.scale), bold=True)
        draw.text((int(12 * self.scale), int(7 * self.scale)), text, fill=(255, 255, 255), font=face)


class VideoRecorder:
    """Streams composed frames to ``rescue.mp4`` and keeps every few for ``rescue_preview.gif``.

    Args:
        out_dir: the demo's output folder.
        config: the video's size, rate and cadence.

    Attributes:
        path: the video written (``rescue.mp4``, or the GIF without imageio-ffmpeg).
        preview_path: the GIF preview, or None (``gif_width_px`` 0, or it is the video).
        composer: the :class:`FrameComposer` (its ``timings_s`` and ``frames``).
    """

    MP4_NAME = "rescue.mp4"
    GIF_NAME = "rescue_preview.gif"

    def __init__(self, out_dir: Path, config: VideoConfig | None = None) -> None:
        self.config = config if config is not None else VideoConfig()
        self.composer = FrameComposer(self.config)
        self.encode_s = 0.0
        self._gif_frames: list[Image.Image] = []
        self._writer = None
        try:
            import imageio.v2 as imageio
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            # No H.264 encoder: the GIF is the video, at the preview's size (at least 480 px wide).
            self.path = out_dir / self.GIF_NAME
            self.preview_path: Path | None = None
            self._gif_path: Path | None = self.path
            self._gif_width_px = self.config.gif_width_px or min(480, self.config.width_px)
        else:
            self.path = out_dir / self.MP4_NAME
            self.preview_path = out_dir / self.GIF_NAME if self.config.gif_width_px else None
            self._gif_path, self._gif_width_px = self.preview_path, self.config.gif_width_px
            self._partial = partial_path(self.path)
            # veryfast: x264's default preset costs more than composing the frame; flat panels compress well.
            self._writer = imageio.get_writer(
                self._partial,
                fps=self.config.fps,
                codec="libx264",
                quality=6,
                macro_block_size=2,
                ffmpeg_params=["-preset", "veryfast"],
                pixelformat="yuv420p",
            )

    @property
    def frames(self) -> int:
        return self.composer.frames

    def add(self, env) -> None:
        """Compose the frame of the env's current state and write it (and keep it for the GIF, every few)."""
        frame = self.composer.frame(env)
        start = time.perf_counter()
        if self._writer is not None:
            self._writer.append_data(frame)
        if self._gif_path is not None and (self.frames - 1) % self.config.gif_every_frames == 0:
            self._keep_for_gif(frame)
        self.encode_s += time.perf_counter() - start

    def _keep_for_gif(self, frame: np.ndarray) -> None:
        width = self._gif_width_px
        height = round(width * self.config.height_px / self.config.width_px / 2) * 2
        small = Image.fromarray(frame).resize((width, height), Image.Resampling.BILINEAR)
        # One palette for every frame (the first one's): no flicker between frames, and long LZW runs.
        if self._gif_frames:
            small = small.quantize(palette=self._gif_frames[0], dither=Image.Dither.NONE)
        else:
            small = small.quantize(
                colors=GIF_COLOURS, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE
            )
        self._gif_frames.append(small)

    def close(self, keep: bool = True) -> None:
        """Finish the files and move them into place (``keep=False``: drop them, e.g. after an error)."""
        if self._writer is not None:
            self._writer.close()
            if keep:
                os.replace(self._partial, self.path)
            else:
                self._partial.unlink(missing_ok=True)
        gif = self._gif_path
        if keep and gif is not None and self._gif_frames:
            with atomic_path(gif) as tmp:
                self._gif_frames[0].save(
                    tmp,
                    save_all=True,
                    append_images=self._gif_frames[1:],
                    loop=0,
                    # The kept frames' own spacing, so that the preview plays at the video's speed.
                    duration=round(1000 * self.config.gif_every_frames / self.config.fps),
                )
        self._gif_frames.clear()
