"""The 2-D panels of the demo video, drawn with Pillow: the map, the strip chart and the status.

Each panel draws into its own box of the frame (``Box``: left, top, width,
height in pixels) from a :class:`Snapshot` history the composer keeps (one
entry per video frame). Everything here is plain Pillow on RGB images, a few
milliseconds per frame at 1280 x 720; nothing reads the simulation.

Colours say the role: victim red, rescuer blue, explorer light grey (the 3-D
view paints the rovers' decks the same), the tow line yellow.
"""

from __future__ import annotations

import importlib.util
import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

Box = tuple[int, int, int, int]
RGB = tuple[int, int, int]
#: Role colours, shared by the 3-D view's decks, the map, the strip chart and the status panel.
ROLE_RGB: dict[str, RGB] = {"victim": (228, 60, 52), "rescuer": (52, 125, 235), "explorer": (215, 215, 220)}
TOW_RGB: RGB = (255, 214, 40)
BACKGROUND_RGB: RGB = (22, 24, 30)
GRID_RGB: RGB = (52, 56, 66)
TEXT_RGB: RGB = (235, 235, 240)
DIM_RGB: RGB = (150, 154, 165)
HAZARD_RGB: RGB = (150, 96, 60)
ALARM_RGB: RGB = (255, 80, 60)
#: Words for each phase in the status panel and the view's headline.
PHASE_TEXT = {
    "explore": "exploring",
    "entrapped": "stuck (not yet detected)",
    "sos_sent": "stuck, SOS sent",
    "approaching": "approaching the victim",
    "docked": "docked, latching",
    "towing": "towing",
    "freed": "freed",
    "resumed": "exploring again",
    "done": "route done",
    "failed": "failed",
}
#: What a phase means for a victim (the rescue pair share their phase).
VICTIM_PHASE_TEXT = {
    "approaching": "stuck, rescuer on its way",
    "docked": "stuck, rescuer latching",
    "towing": "being towed",
}


@dataclass(frozen=True)
class Snapshot:
    """What one video frame shows of the mission (per rover arrays in the env's agent order).

    Attributes:
        t_s: simulated time.
        xy_m: (N, 2) true positions; yaw_rad: (N,) headings.
        roles, phases: per rover, the mission's role and phase names.
        p_entrapped: (N,) onboard P(entrapped); alarm: (N,) the onboard alarm is raised.
        tow: latched lines as ((x, y) rescuer end m, (x, y) victim end m, tension N).
    """

    t_s: float
    xy_m: np.ndarray
    yaw_rad: np.ndarray
    roles: tuple[str, ...]
    phases: tuple[str, ...]
    p_entrapped: np.ndarray
    alarm: np.ndarray
    tow: tuple[tuple[tuple[float, float], tuple[float, float], float], ...]

    @property
    def tension_n(self) -> float:
        """The largest tension of the latched lines (0 if none)."""
        return max((t for _, _, t in self.tow), default=0.0)


@lru_cache(maxsize=32)
def font(
    size_px: int, bold: bool = False, mono: bool = False
) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    """DejaVu from matplotlib's data folder (a dependency), else Pillow's own scalable default."""
    name = "DejaVuSans" + ("Mono" if mono else "") + ("-Bold" if bold else "") + ".ttf"
    spec = importlib.util.find_spec("matplotlib")
    if spec is not None and spec.submodule_search_locations:
        path = Path(next(iter(spec.submodule_search_locations))) / "mpl-data" / "fonts" / "ttf" / name
        if path.exists():
            return ImageFont.truetype(str(path), size_px)
    return ImageFont.load_default(size=size_px)


@lru_cache(maxsize=1024)
def fitting_font(text: str, width_px: int, size_px: int, bold: bool = False):
    """The largest font of at most ``size_px`` (down to 2/3 of it) that fits ``text`` in ``width_px``."""
    for size in range(size_px, max(8, size_px * 2 // 3) - 1, -1):
        face = font(size, bold=bold)
        if face.getlength(text) <= width_px:
            return face
    return font(max(8, size_px * 2 // 3), bold=bold)


@lru_cache(maxsize=4096)
def _sprite(text: str, face, fill: RGB, stroke_width: int) -> tuple[Image.Image, int, int]:
    """``text`` rendered once on a transparent image, and the offset of its box from the text origin."""
    left, top, right, bottom = face.getbbox(text, stroke_width=stroke_width)
    sprite = Image.new("RGBA", (max(1, int(right - left)), max(1, int(bottom - top))), (0, 0, 0, 0))
    ImageDraw.Draw(sprite).text(
        (-left, -top), text, fill=fill, font=face, stroke_width=stroke_width, stroke_fill=(0, 0, 0)
    )
    return sprite, int(left), int(top)


class Painter:
    """``ImageDraw.Draw`` whose ``text`` pastes cached sprites: most labels repeat from frame to frame,
    and rasterising them with FreeType anew was the panels' largest cost (0.35 ms a string).

    ``stroke_fill`` is always black. Every other method is the ``ImageDraw`` one.
    """

    def __init__(self, image: Image.Image) -> None:
        self.image = image
        self._draw = ImageDraw.Draw(image)

    def __getattr__(self, name: str):
        return getattr(self._draw, name)

    def text(
        self, xy, text: str, fill: RGB, font, stroke_width: int = 0, stroke_fill: RGB | None = None
    ) -> None:
        sprite, left, top = _sprite(text, font, tuple(fill), stroke_width)
        self.image.paste(sprite, (int(xy[0]) + left, int(xy[1]) + top), sprite)


def phase_text(role: str, phase: str) -> str:
    """A phase in words, from the rover's side (``towing`` is ``being towed`` for a victim)."""
    if role == "victim" and phase in VICTIM_PHASE_TEXT:
        return VICTIM_PHASE_TEXT[phase]
    return PHASE_TEXT.get(phase, phase)


def place_labels(boxes: Sequence[tuple[float, float, float, float]], step_px: float) -> list[float]:
    """Vertical shifts that keep label boxes (left, top, width, height) from covering each other.

    Each label moves down by ``step_px`` until it clears the ones placed before it (at most 6 steps).
    """
    placed: list[tuple[float, float, float, float]] = []
    shifts = []
    for left, top, width, height in boxes:
        shift = 0.0
        for _ in range(6):
            box = (left, top + shift, width, height)
            if not any(_overlap(box, other) for other in placed):
                break
            shift += step_px
        placed.append((left, top + shift, width, height))
        shifts.append(shift)
    return shifts


def _overlap(a: tuple[float, float, float, float], b: tuple[float, float, float, float]) -> bool:
    return a[0] < b[0] + b[2] and b[0] < a[0] + a[2] and a[1] < b[1] + b[3] and b[1] < a[1] + a[3]


def role_rgb(role: str) -> RGB:
    return ROLE_RGB.get(role, ROLE_RGB["explorer"])


class MapPanel:
    """Top-down map: obstacles, the hazard's outline, routes, trails, the tow line, the rovers.

    The static part (ground, grid, obstacles, routes) is drawn once into a
    background image; each frame pastes it and draws what moves.

    Args:
        box: where it goes in the frame.
        obstacles: :class:`rescue_env.sim.terrain.Obstacle` s of the known map.
        routes: per rover, (M, 2) route waypoints (m).
        agents: rover names; body_size_m: (length, width) of a rover's chassis.
        hazard_xy_m: the scenario's hazard centre, outlined, or None.
        scale: text size factor (1 at a 720 px frame).
    """

    def __init__(
        self,
        box: Box,
        obstacles: Sequence,
        routes: Sequence[np.ndarray],
        agents: Sequence[str],
        body_size_m: tuple[float, float],
        hazard_xy_m: tuple[float, float] | None,
        scale: float,
    ) -> None:
        self.box, self.agents, self.body_size_m, self.scale = box, tuple(agents), body_size_m, scale
        points = np.vstack([np.asarray(r, dtype=float) for r in routes])
        low, high = points.min(axis=0) - 1.5, points.max(axis=0) + 1.5
        _, _, w, h = box
        self._title_h = int(30 * scale)
        usable_w, usable_h = w - 2 * int(10 * scale), h - self._title_h - int(10 * scale)
        self._px_per_m = min(usable_w / (high[0] - low[0]), usable_h / (high[1] - low[1]))
        centre = (low + high) / 2.0
        self._origin = np.array([w / 2.0, self._title_h + usable_h / 2.0 + int(4 * scale)])
        self._centre = centre
        self._fixed_labels: list[tuple[float, float, float, float]] = []
        self.background = self._draw_background(obstacles, routes, hazard_xy_m)

    def to_px(self, xy_m: np.ndarray) -> np.ndarray:
        """Panel pixel coordinates of world (x, y) points (x right, y up on the screen)."""
        xy = np.asarray(xy_m, dtype=float)
        d = (xy - self._centre) * self._px_per_m
        return np.stack([self._origin[0] + d[..., 0], self._origin[1] - d[..., 1]], axis=-1)

    def _draw_background(self, obstacles, routes, hazard_xy_m) -> Image.Image:
        _, _, w, h = self.box
        image = Image.new("RGB", (w, h), BACKGROUND_RGB)
        draw = Painter(image)
        step_m = 1.0 if self._px_per_m > 25 else 2.0
        lo = self._centre - np.array([w, h]) / 2 / self._px_per_m
        hi = self._centre + np.array([w, h]) / 2 / self._px_per_m
        for x in np.arange(math.ceil(lo[0] / step_m) * step_m, hi[0], step_m):
            u = float(self.to_px(np.array([x, 0.0]))[0])
            draw.line([(u, self._title_h), (u, h)], fill=GRID_RGB, width=1)
        for y in np.arange(math.ceil(lo[1] / step_m) * step_m, hi[1], step_m):
            v = float(self.to_px(np.array([0.0, y]))[1])
            if v > self._title_h:
                draw.line([(0, v), (w, v)], fill=GRID_RGB, width=1)
        for route in routes:
            loop = self.to_px(np.vstack([route, route[:1]]))
            draw.line([tuple(p) for p in loop], fill=(78, 84, 100), width=1)
        for ob in obstacles:
            self._draw_obstacle(draw, ob, hazard_xy_m)
        self._draw_scale_bar(draw)
        draw.text(
            (int(10 * self.scale), int(6 * self.scale)),
            "map, top-down (grid 1 m)" if step_m == 1.0 else "map, top-down (grid 2 m)",
            fill=DIM_RGB,
            font=font(int(15 * self.scale)),
        )
        return image

    def _draw_obstacle(self, draw: Painter, ob, hazard_xy_m) -> None:
        is_hazard = hazard_xy_m is not None and math.dist(ob.center_m, hazard_xy_m) < 1e-6
        if len(ob.footprint_m) >= 3 and (ob.blocking or is_hazard):
            outline = [tuple(p) for p in self.to_px(np.asarray(ob.footprint_m))]
            draw.polygon(outline, fill=HAZARD_RGB, outline=ALARM_RGB if is_hazard else None, width=2)
            if is_hazard:
                u, v = self.to_px(np.asarray(ob.center_m))
                below = max(p[1] for p in outline) - v
                text, face = f"hazard: {ob.kind}", font(int(13 * self.scale))
                xy = (u - 30 * self.scale, v + below + 3 * self.scale)
                draw.text(xy, text, fill=ALARM_RGB, font=face)
                self._fixed_labels.append((xy[0], xy[1], draw.textlength(text, font=face), 16 * self.scale))
        else:  # small rocks the rovers drive over: a dot each
            u, v = self.to_px(np.asarray(ob.center_m))
            r = max(1.0, ob.radius_m * self._px_per_m)
            draw.ellipse([u - r, v - r, u + r, v + r], fill=(95, 85, 80))

    def _draw_scale_bar(self, draw: Painter) -> None:
        _, _, w, h = self.box
        length = self._px_per_m
        x0, y0 = w - int(14 * self.scale) - length, h - int(14 * self.scale)
        draw.line([(x0, y0), (x0 + length, y0)], fill=TEXT_RGB, width=max(2, int(3 * self.scale)))
        draw.text((x0, y0 - int(20 * self.scale)), "1 m", fill=TEXT_RGB, font=font(int(13 * self.scale)))

    def draw(self, frame: Image.Image, history: Sequence[Snapshot], trail_s: float) -> None:
        """Paste the background and draw the trails, the tow line and the rovers of ``history[-1]``."""
        x0, y0, _, _ = self.box
        panel = self.background.copy()
        draw = Painter(panel)
        now = history[-1]
        start = next((k for k, s in enumerate(history) if s.t_s >= now.t_s - trail_s), 0)
        if len(history) - start >= 2:
            xy = self.to_px(np.stack([s.xy_m for s in history[start:]]))
            width = max(1, int(2 * self.scale))
            for i in range(len(self.agents)):
                roles = [s.roles[i] for s in history[start:]]
                for a, b in _runs(roles):  # each stretch in the colour of the role it was driven in
                    if b - a >= 2:
                        draw.line([tuple(p) for p in xy[a:b, i]], fill=_dim(role_rgb(roles[a])), width=width)
        for end_a, end_b, _ in now.tow:
            pa, pb = self.to_px(np.array([end_a, end_b]))
            draw.line([tuple(pa), tuple(pb)], fill=TOW_RGB, width=max(2, int(4 * self.scale)))
        for i in range(len(self.agents)):
            self._draw_rover(draw, now.xy_m[i], float(now.yaw_rad[i]), now.roles[i])
        label_font = font(int(14 * self.scale), bold=True)
        centres = self.to_px(now.xy_m)
        texts = [f"{agent} ({role})" for agent, role in zip(self.agents, now.roles, strict=True)]
        boxes = [
            (
                u + 10 * self.scale,
                v - 24 * self.scale,
                draw.textlength(text, font=label_font),
                18 * self.scale,
            )
            for (u, v), text in zip(centres, texts, strict=True)
        ]
        # The background's labels (the hazard's) go first, so that the rovers' labels move off them.
        fixed = len(self._fixed_labels)
        shifts = place_labels([*self._fixed_labels, *boxes], 18 * self.scale)[fixed:]
        for (left, top, _, _), shift, text, role in zip(boxes, shifts, texts, now.roles, strict=True):
            draw.text((left, top + shift), text, fill=role_rgb(role), font=label_font, stroke_width=2)
        frame.paste(panel, (x0, y0))

    def _draw_rover(self, draw: Painter, xy: np.ndarray, yaw: float, role: str = "explorer") -> None:
        # Drawn at least 14 px long so that a zoomed-out map still shows which way a rover faces.
        length_m = max(self.body_size_m[0], 14 / self._px_per_m)
        width_m = length_m * self.body_size_m[1] / self.body_size_m[0]
        c, s = math.cos(yaw), math.sin(yaw)
        half = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]]) * [length_m / 2, width_m / 2]
        corners = xy + half @ np.array([[c, s], [-s, c]])
        draw.polygon([tuple(p) for p in self.to_px(corners)], fill=role_rgb(role), outline=(0, 0, 0), width=1)
        nose = self.to_px(xy + 0.5 * length_m * np.array([c, s]))
        centre = self.to_px(xy)
        draw.line([tuple(centre), tuple(nose)], fill=(0, 0, 0), width=max(1, int(2 * self.scale)))


def _runs(values: Sequence) -> list[tuple[int, int]]:
    """(start, end) index pairs of the runs of equal values; each run reaches one past its end
    (to the next run's first point), so that the polylines join."""
    runs, start = [], 0
    for k in range(1, len(values) + 1):
        if k == len(values) or values[k] != values[start]:
            runs.append((start, min(k + 1, len(values))))
            start = k
    return runs


def _dim(rgb: RGB, factor: float = 0.6) -> RGB:
    return (int(rgb[0] * factor), int(rgb[1] * factor), int(rgb[2] * factor))


class StripChart:
    """P(entrapped) per rover (coloured by its role at each moment) and the tow tension over time.

    The time axis spans ``window_s``; "now" moves right until 80 % of it, then the chart scrolls.

    Args:
        box: where it goes; agents: rover names; threshold: the alarm threshold, dashed.
        window_s: simulated seconds shown; scale: text size factor.
    """

    def __init__(
        self, box: Box, agents: Sequence[str], threshold: float, window_s: float, scale: float
    ) -> None:
        self.box, self.agents, self.threshold, self.window_s, self.scale = (
            box,
            tuple(agents),
            threshold,
            window_s,
            scale,
        )
        self._tension_max_n = 50.0
        self._static: tuple[float, Image.Image] | None = None
        _, _, w, h = box
        self._left, self._right = int(92 * scale), w - int(14 * scale)
        top, bottom = int(34 * scale), h - int(34 * scale)
        gap = int(12 * scale)
        mid = (top + bottom) // 2
        self._p_rows, self._n_rows = (top, mid - gap // 2), (mid + gap // 2, bottom)

    def _span(self, now_s: float) -> tuple[float, float]:
        start = max(0.0, now_s - 0.8 * self.window_s)
        return start, start + self.window_s

    def draw(
        self, frame: Image.Image, history: Sequence[Snapshot], events: Sequence[tuple[float, str]]
    ) -> None:
        """Draw the axes, the traces up to ``history[-1]`` and ``events`` ((t s, label)) as ticks."""
        x0, y0, _, _ = self.box
        panel = self._background().copy()
        draw = Painter(panel)
        t0, t1 = self._span(history[-1].t_s)
        first = next((k for k, s in enumerate(history) if s.t_s >= t0), len(history) - 1)
        shown = history[max(first - 1, 0) :]
        t = np.array([s.t_s for s in shown])
        u = self._left + (t - t0) / (t1 - t0) * (self._right - self._left)
        self._time_ticks(draw, t0, t1)
        self._alarm_bands(draw, shown, u)
        self._p_traces(draw, shown, u)
        tension = np.array([s.tension_n for s in shown])
        self._tension_max_n = max(self._tension_max_n, float(tension.max(initial=0.0)) * 1.15)
        self._tension_trace(draw, tension, u)
        self._events(draw, events, t0, t1)
        now_u = u[-1]
        draw.line([(now_u, self._p_rows[0]), (now_u, self._n_rows[1])], fill=TEXT_RGB, width=1)
        frame.paste(panel, (x0, y0))

    def _y(self, rows: tuple[int, int], fraction: np.ndarray) -> np.ndarray:
        # 3 px inside the frame at both ends, so that a trace at 0 or 1 is not hidden by the axis lines.
        return rows[1] - 3 - np.clip(fraction, 0.0, 1.0) * (rows[1] - rows[0] - 6)

    def _legend(self, draw: Painter) -> None:
        """One row of keys above the chart: the role colours of the P traces, the alarm bar, the tension."""
        small = font(int(13 * self.scale))
        x, y = float(self._left), int(4 * self.scale)
        keys = [(f"P {role}", rgb, "line") for role, rgb in ROLE_RGB.items()]
        keys += [("alarm raised", ALARM_RGB, "bar"), ("tow tension", TOW_RGB, "line")]
        for text, rgb, kind in keys:
            mid = y + int(8 * self.scale)
            if kind == "bar":
                draw.rectangle([x, mid - 3 * self.scale, x + 18 * self.scale, mid + 3 * self.scale], fill=rgb)
            else:
                draw.line([(x, mid), (x + 18 * self.scale, mid)], fill=rgb, width=max(2, int(3 * self.scale)))
            draw.text((x + 23 * self.scale, y), text, fill=TEXT_RGB, font=small)
            x += 23 * self.scale + draw.textlength(text, font=small) + 16 * self.scale

    def _background(self) -> Image.Image:
        """The legend, the frames, their labels and the threshold: drawn once per tension scale."""
        if self._static is None or self._static[0] != self._tension_max_n:
            _, _, w, h = self.box
            image = Image.new("RGB", (w, h), BACKGROUND_RGB)
            draw = Painter(image)
            self._legend(draw)
            self._axes(draw)
            self._static = (self._tension_max_n, image)
        return self._static[1]

    def _axes(self, draw: Painter) -> None:
        small = font(int(13 * self.scale))
        for rows, label, top_text in ((self._p_rows, "P(entrapped)", "1"), (self._n_rows, "tow (N)", None)):
            draw.rectangle([self._left, rows[0], self._right, rows[1]], outline=GRID_RGB, width=1)
            draw.text(
                (int(6 * self.scale), (rows[0] + rows[1]) // 2 - int(8 * self.scale)),
                label,
                fill=TEXT_RGB,
                font=font(int(14 * self.scale), bold=True),
            )
            draw.text(
                (self._left - int(24 * self.scale), rows[0] - 2),
                top_text or f"{self._tension_max_n:.0f}",
                fill=DIM_RGB,
                font=small,
            )
            draw.text(
                (self._left - int(16 * self.scale), rows[1] - int(14 * self.scale)),
                "0",
                fill=DIM_RGB,
                font=small,
            )
        y = float(self._y(self._p_rows, np.array(self.threshold)))
        for x in range(self._left, self._right, 10):  # dashed threshold
            draw.line([(x, y), (min(x + 5, self._right), y)], fill=ALARM_RGB, width=1)
        draw.text(
            (self._right - int(120 * self.scale), y + 2),  # below the line: the alarm bar is above it
            f"alarm threshold {self.threshold:g}",
            fill=ALARM_RGB,
            font=small,
        )
        draw.text(
            (self._right - int(110 * self.scale), self._n_rows[1] + 5 + int(14 * self.scale)),
            "sim time (s)",
            fill=DIM_RGB,
            font=small,
        )

    def _time_ticks(self, draw: Painter, t0: float, t1: float) -> None:
        small = font(int(13 * self.scale))
        step_s = 5.0 if self.window_s <= 60 else 10.0 * math.ceil(self.window_s / 120)
        bottom = self._n_rows[1]
        for tick in np.arange(math.ceil(t0 / step_s) * step_s, t1 + 1e-9, step_s):
            x = self._left + (tick - t0) / (t1 - t0) * (self._right - self._left)
            draw.line([(x, bottom), (x, bottom + 4)], fill=DIM_RGB, width=1)
            draw.text((x - 8 * self.scale, bottom + 5), f"{tick:.0f}", fill=DIM_RGB, font=small)

    def _alarm_bands(self, draw: Painter, shown: Sequence[Snapshot], u: np.ndarray) -> None:
        """A red bar above the P panel where some rover's alarm is raised."""
        raised = [bool(np.any(s.alarm)) for s in shown]
        top = self._p_rows[0]
        for a, b in _runs(raised):  # one bar per run, not one per sample
            if raised[a]:
                x1 = u[b - 1] if b - a >= 2 or b < len(u) else u[a] + 2
                draw.rectangle([u[a], top - int(6 * self.scale), x1, top - 1], fill=ALARM_RGB)

    def _p_traces(self, draw: Painter, shown: Sequence[Snapshot], u: np.ndarray) -> None:
        p = np.stack([s.p_entrapped for s in shown])
        width = max(2, int(2.5 * self.scale))
        for i in range(p.shape[1]):
            y = self._y(self._p_rows, p[:, i])
            roles = [s.roles[i] for s in shown]
            for a, b in _runs(roles):  # one polyline per run of the same role, in its colour
                if b - a >= 2:
                    points = list(zip(u[a:b].tolist(), y[a:b].tolist(), strict=True))
                    draw.line(points, fill=role_rgb(roles[a]), width=width)

    def _tension_trace(self, draw: Painter, tension: np.ndarray, u: np.ndarray) -> None:
        y = self._y(self._n_rows, tension / self._tension_max_n)
        if len(u) >= 2:
            draw.line(
                list(zip(u.tolist(), y.tolist(), strict=True)),
                fill=TOW_RGB,
                width=max(2, int(2.5 * self.scale)),
            )

    def _events(self, draw: Painter, events: Sequence[tuple[float, str]], t0: float, t1: float) -> None:
        small = font(int(12 * self.scale))
        last_x = -1e9
        row = 0
        for t, label in events:
            if not t0 <= t <= t1:
                continue
            x = self._left + (t - t0) / (t1 - t0) * (self._right - self._left)
            draw.line([(x, self._p_rows[0]), (x, self._n_rows[1])], fill=DIM_RGB, width=1)
            # Events a second apart (latched, towing, freed) would print over each other: step down.
            row = row + 1 if x - last_x < 70 * self.scale else 0
            draw.text(
                (x + 3, self._p_rows[0] + 2 + row * int(14 * self.scale)), label, fill=DIM_RGB, font=small
            )
            last_x = x


class StatusPanel:
    """Sim time and speed-up, each rover's role, phase, P(entrapped) and alarm, the tow tension.

    Args:
        box: where it goes; agents: rover names; speed_up: simulated seconds per video second;
        scale: text size factor.
    """

    def __init__(self, box: Box, agents: Sequence[str], speed_up: float, scale: float) -> None:
        self.box, self.agents, self.speed_up, self.scale = box, tuple(agents), speed_up, scale

    def draw(self, frame: Image.Image, now: Snapshot, scenario: str) -> None:
        x0, y0, w, h = self.box
        panel = Image.new("RGB", (w, h), BACKGROUND_RGB)
        draw = Painter(panel)
        s = self.scale
        big, text, mono = font(int(22 * s), bold=True), font(int(15 * s)), font(int(15 * s), mono=True)
        pad = int(12 * s)
        draw.text((pad, pad), f"t = {now.t_s:5.1f} s", fill=TEXT_RGB, font=big)
        draw.text(
            (pad + int(150 * s), pad + int(5 * s)),
            f"sim time, x{self.speed_up:g} | {scenario}",
            fill=DIM_RGB,
            font=text,
        )
        y = pad + int(36 * s)
        line_h = int(21 * s)
        rows = max(1, (h - y - line_h - pad) // (2 * line_h))  # rovers that fit; more are left out
        for i, agent in enumerate(self.agents[:rows]):
            colour = role_rgb(now.roles[i])
            draw.rectangle([pad, y + 3, pad + int(12 * s), y + int(15 * s)], fill=colour)
            draw.text(
                (pad + int(18 * s), y),
                f"{agent}  {now.roles[i]}",
                fill=colour,
                font=font(int(16 * s), bold=True),
            )
            draw.text(
                (pad + int(200 * s), y),
                phase_text(now.roles[i], now.phases[i]),
                fill=TEXT_RGB,
                font=text,
            )
            alarm = "ALARM" if now.alarm[i] else "no alarm"
            draw.text(
                (pad + int(18 * s), y + line_h),
                f"P(entrapped) {now.p_entrapped[i]:4.2f}",
                fill=TEXT_RGB,
                font=mono,
            )
            draw.text(
                (pad + int(200 * s), y + line_h),
                alarm,
                fill=ALARM_RGB if now.alarm[i] else DIM_RGB,
                font=mono,
            )
            y += 2 * line_h + int(4 * s)
        tow = f"tow line: {now.tension_n:5.0f} N" if now.tow else "tow line: not latched"
        draw.text((pad, h - pad - line_h), tow, fill=TOW_RGB if now.tow else DIM_RGB, font=mono)
        frame.paste(panel, (x0, y0))
