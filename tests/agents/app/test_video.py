"""The demo video: composed frames of the configured size, role colours on the rovers, the options."""

from __future__ import annotations

import argparse

import numpy as np
import pytest

import rescue_env
from agents.app.cli import main
from agents.app.video import DECK_SHAPE_INDEX, ActionCamera, FrameComposer, VideoRecorder, frame_boxes
from agents.app.video_config import VideoConfig, check_resolution, parse_fps, parse_resolution
from agents.app.video_panels import ROLE_RGB, place_labels
from rescue_env.mission.phases import Role

SMALL = VideoConfig(width_px=640, height_px=360, gif_width_px=160)


@pytest.fixture(scope="module")
def env():
    env = rescue_env.parallel_env(scenario="high_centered", fidelity="fast", max_cycles=20)
    env.reset(seed=0)
    yield env
    env.close()


def _seen_from_above(env, rover) -> np.ndarray:
    """The mean colour of a small top view of the rover's deck (PyBullet's data misreports per-shape
    colours, see Sim.set_colour, so the test looks at the picture)."""
    sim = env.sim
    position = rover.read_base()[0]
    view = sim.view_matrix(position.tolist(), 1.0, 0.0, -89.0, 0.0)
    image = sim.camera_image(32, 32, view, sim.projection_matrix(20.0, 1.0, 0.05, 5.0))
    return image[12:20, 12:20].reshape(-1, 3).mean(axis=0)


def _looks_like(rgb: np.ndarray, role: str) -> bool:
    """Same colour up to the lighting: the direction of the RGB vectors agrees."""
    want = np.array(ROLE_RGB[role], dtype=float)
    return float(rgb @ want / (np.linalg.norm(rgb) * np.linalg.norm(want))) > 0.98


def test_a_composed_frame_has_the_configured_size_and_dtype(env):
    composer = FrameComposer(SMALL)
    first = composer.frame(env)
    env.step({a: np.zeros(3, dtype=np.float32) for a in env.agents})
    second = composer.frame(env)  # the 3-D view is reused (every other frame), the panels redrawn
    for frame in (first, second):
        assert frame.shape == (360, 640, 3) and frame.dtype == np.uint8
    assert composer.frames == 2 and len(composer.history) == 2
    assert frame.std() > 10  # something is drawn, not a blank frame
    assert composer.timings_s["view"] > 0 and composer.timings_s["panels"] > 0


def test_rovers_are_painted_by_role_and_repainted_when_it_changes(env, monkeypatch):
    composer = FrameComposer(SMALL)
    calls = []
    set_colour = env.sim.set_colour
    monkeypatch.setattr(env.sim, "set_colour", lambda *a, **k: (calls.append((a, k)), set_colour(*a, **k)))
    composer.frame(env)
    assert all(_looks_like(_seen_from_above(env, rover), "explorer") for rover in env.rovers)
    assert len(calls) == 2 and all(k == {"shape_index": DECK_SHAPE_INDEX} for _, k in calls)
    roles = env.mission.role
    saved = list(roles)
    try:
        roles[0], roles[1] = Role.RESCUER, Role.VICTIM
        composer.frame(env)
        composer.frame(env)  # unchanged roles: not painted again
    finally:
        roles[:] = saved
    assert len(calls) == 4
    assert _looks_like(_seen_from_above(env, env.rovers[0]), "rescuer")
    assert _looks_like(_seen_from_above(env, env.rovers[1]), "victim")


def test_the_recorder_writes_atomically_and_leaves_nothing_when_dropped(env, tmp_path):
    recorder = VideoRecorder(tmp_path, SMALL)
    for _ in range(3):
        recorder.add(env)
    assert not list(tmp_path.glob("rescue*"))  # only hidden partial files while recording
    recorder.close(keep=True)
    assert recorder.path.stat().st_size > 1000 and recorder.preview_path.read_bytes()[:6] == b"GIF89a"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rescue.mp4", "rescue_preview.gif"]
    dropped = tmp_path / "dropped"
    dropped.mkdir()
    recorder = VideoRecorder(dropped, SMALL)
    recorder.add(env)
    recorder.close(keep=False)
    assert not list(dropped.iterdir())


def test_the_layout_tiles_the_frame():
    for size in ((1280, 720), (640, 360), (1920, 1080), (800, 600)):
        boxes = frame_boxes(*size)
        assert sum(w * h for _, _, w, h in boxes.values()) == size[0] * size[1]
        assert all(x + w <= size[0] and y + h <= size[1] for x, y, w, h in boxes.values())


def test_the_camera_frames_the_victim_first_then_the_rescue_pair_then_everyone():
    camera = ActionCamera("rover_1")
    agents = ("rover_0", "rover_1")
    assert camera.framed(agents, ("explorer", "explorer")) == [1]
    assert camera.framed(agents, ("rescuer", "victim")) == [0, 1]
    assert camera.framed(agents, ("explorer", "explorer")) == [0, 1]  # after the rescue
    assert ActionCamera(None).framed(agents, ("explorer", "explorer")) == [0, 1]


def test_labels_are_moved_off_each_other():
    boxes = [(0, 0, 50, 10), (10, 2, 50, 10), (200, 0, 50, 10)]
    shifts = place_labels(boxes, 12)
    assert shifts == [0.0, 12.0, 0.0]


def test_resolution_and_fps_parse_and_reject():
    assert parse_resolution("1920x1080") == (1920, 1080) and parse_resolution(" 640X360 ") == (640, 360)
    for bad in ("1280", "1281x720", "320x240", "8000x720", "axb", "1280x720x3"):
        with pytest.raises(argparse.ArgumentTypeError):
            parse_resolution(bad)
    assert parse_fps("25") == 25.0
    for bad in ("0", "nan", "120", "x"):
        with pytest.raises(argparse.ArgumentTypeError):
            parse_fps(bad)
    with pytest.raises(ValueError, match="even"):
        check_resolution(1280, 721)
    with pytest.raises(ValueError, match="view_every_frames"):
        VideoConfig(view_every_frames=0)
    with pytest.raises(ValueError, match="gif_width_px"):
        VideoConfig(gif_width_px=2000)
    assert VideoConfig().speed_up(10.0) == 2.0 and VideoConfig().gif_every_frames == 7


@pytest.mark.parametrize("value", ["1281x720", "huge"])
def test_a_bad_resolution_is_one_error_line_and_exit_status_2(value, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["demo", "--resolution", value])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("rover-rescue: error: argument --resolution:")
