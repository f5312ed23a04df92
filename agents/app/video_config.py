"""How the demo video looks: its size, rate and cadence, and the ``--resolution`` parser.

Standard library only, so that the command line can parse ``--resolution`` and
``--fps`` without importing numpy, Pillow or PyBullet (they load when the demo runs).
"""

from __future__ import annotations

import argparse
import math
import re
from dataclasses import dataclass

#: Smallest frame the layout still fits legibly into (the text needs about 12 px per line at 360 px).
MIN_SIZE_PX = (640, 360)
#: Largest frame: 4K UHD. Beyond it a frame of the composed panels costs more than the physics.
MAX_SIZE_PX = (3840, 2160)
_RESOLUTION = re.compile(r"^\s*(\d+)\s*[xX]\s*(\d+)\s*$")


def check_resolution(width_px: object, height_px: object) -> tuple[int, int]:
    """``(width_px, height_px)`` if both are even integers within ``MIN_SIZE_PX``..``MAX_SIZE_PX``.

    Raises ``ValueError`` naming the rule otherwise. Even sizes because H.264's
    4:2:0 chroma subsampling halves both sides (imageio would silently rescale).
    """
    for name, value, low, high in (
        ("width", width_px, MIN_SIZE_PX[0], MAX_SIZE_PX[0]),
        ("height", height_px, MIN_SIZE_PX[1], MAX_SIZE_PX[1]),
    ):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"the video {name} must be an integer number of pixels, got {value!r}")
        if not low <= value <= high or value % 2:
            raise ValueError(
                f"the video {name} must be an even number of pixels in [{low}, {high}], got {value}"
            )
    return int(width_px), int(height_px)  # type: ignore[call-overload]


def parse_resolution(text: str) -> tuple[int, int]:
    """An argparse type for ``--resolution WxH`` (e.g. ``1280x720``); argparse names the option on error."""
    match = _RESOLUTION.match(text)
    if match is None:
        raise argparse.ArgumentTypeError(f"must be WIDTHxHEIGHT in pixels, e.g. 1280x720, got {text!r}")
    try:
        return check_resolution(int(match.group(1)), int(match.group(2)))
    except ValueError as error:
        raise argparse.ArgumentTypeError(f"{error} (in {text!r})") from None


def parse_fps(text: str) -> float:
    """An argparse type for ``--fps``: a frame rate in [1, 60] frames per second."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or not 1.0 <= value <= 60.0:
        raise argparse.ArgumentTypeError(f"must be a frame rate in [1, 60] frames per second, got {text!r}")
    return value


@dataclass(frozen=True)
class VideoConfig:
    """The demo video: size and rate, how often each part is drawn, and the GIF preview.

    One frame is written per control step (0.1 s at the mission's 10 Hz), so ``fps``
    sets the speed-up: 20 fps plays the mission at 2x real time. The 3-D view is the costly part
    (PyBullet's software TinyRenderer, about 0.4 us per pixel on top of a fixed
    cost for the scene's bodies), so it is rendered every ``view_every_frames``-th frame, at
    ``view_scale`` of its panel's size and scaled up; the map, the strip chart
    and the status panel are drawn every frame.

    Attributes:
        width_px, height_px: frame size, even, in [640, 3840] x [360, 2160].
        fps: frames per second of the video, in [1, 60].
        view_every_frames: render the 3-D view every this many frames (>= 1).
        view_scale: the 3-D view's render size over its panel's size, in (0, 1].
        strip_window_s: simulated seconds the strip chart spans.
        trail_s: simulated seconds of each rover's trail on the map.
        gif_width_px: width of the GIF preview (0: no preview).
        gif_fps: about this many frames per second in the GIF preview (it keeps every
            ``gif_every_frames``-th frame and plays at the video's speed).
    """

    width_px: int = 1280
    height_px: int = 720
    fps: float = 20.0
    view_every_frames: int = 2
    view_scale: float = 0.5
    strip_window_s: float = 40.0
    trail_s: float = 60.0
    gif_width_px: int = 480
    gif_fps: float = 3.0

    def __post_init__(self) -> None:
        check_resolution(self.width_px, self.height_px)
        checks = (
            ("fps", self.fps, 1.0, 60.0),
            ("view_scale", self.view_scale, 1e-3, 1.0),
            ("strip_window_s", self.strip_window_s, 1.0, 3600.0),
            ("trail_s", self.trail_s, 0.0, 3600.0),
            ("gif_fps", self.gif_fps, 0.1, 60.0),
        )
        for name, value, low, high in checks:
            if isinstance(value, bool) or not isinstance(value, int | float) or not low <= value <= high:
                raise ValueError(f"VideoConfig.{name} must be a number in [{low:g}, {high:g}], got {value!r}")
        for name, count in (
            ("view_every_frames", self.view_every_frames),
            ("gif_width_px", self.gif_width_px),
        ):
            if isinstance(count, bool) or not isinstance(count, int) or count < (1 if name[0] == "v" else 0):
                raise ValueError(f"VideoConfig.{name} must be a non-negative integer, got {count!r}")
        if 0 < self.gif_width_px < 64 or self.gif_width_px > self.width_px:
            raise ValueError(
                f"VideoConfig.gif_width_px must be 0 or in [64, width_px], got {self.gif_width_px!r}"
            )

    def speed_up(self, control_rate_hz: float) -> float:
        """Simulated seconds per second of video, at one frame per control step."""
        return self.fps / control_rate_hz

    @property
    def gif_every_frames(self) -> int:
        """Keep every this many video frames in the GIF preview (so it plays at the video's speed)."""
        return max(1, round(self.fps / self.gif_fps))
