"""Rendering: TinyRenderer frames with the tow line and a status overlay; the human mode headless."""

from __future__ import annotations

import numpy as np
import pytest
from pettingzoo.test import render_test
from pettingzoo.utils.conversions import parallel_to_aec

import rescue_env
from rescue_env.envs.mission_env import RoverRescueEnv
from rescue_env.sim.bullet import Sim
from rescue_env.sim.render import MissionRenderer, RenderConfig, project
from rescue_env.sim.world import display_available

FAST = dict(scenario="flat", fidelity="fast", settle_s=0.1, max_cycles=20)


class HeadlessRoverRescueEnv(RoverRescueEnv):
    # Without a display the PyBullet GUI would kill the process, so the checker only sees rgb_array.
    metadata = {**RoverRescueEnv.metadata, "render_modes": ["rgb_array"]}


def test_pettingzoo_render_test():
    if display_available():
        render_test(lambda render_mode=None: rescue_env.env(render_mode=render_mode, **FAST))
    else:
        render_test(
            lambda render_mode=None: parallel_to_aec(HeadlessRoverRescueEnv(render_mode=render_mode, **FAST))
        )


def test_rgb_frame_shows_the_world_and_the_overlay():
    env = rescue_env.parallel_env(render_mode="rgb_array", render_config=RenderConfig(160, 120), **FAST)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
    assert frame[40:].std() > 10  # terrain and rovers, not a blank image
    band = frame[:14]
    assert (band.max(axis=2) > 150).any() and (band.max(axis=2) < 20).mean() > 0.5  # text on black
    env.close()


def test_render_without_a_mode_warns_and_returns_none():
    env = rescue_env.parallel_env(**FAST)
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None
    env.close()


@pytest.mark.skipif(display_available(), reason="a display is available")
def test_human_mode_headless_raises_a_clear_error():
    env = rescue_env.parallel_env(render_mode="human", **FAST)  # constructing opens nothing
    with pytest.raises(RuntimeError, match="display"):
        env.reset(seed=0)
    env.close()


def test_projection_matches_the_camera():
    with Sim() as sim:
        view = sim.view_matrix([1.0, 2.0, 0.0], 5.0, 30.0, -40.0, 0.0)
        proj = sim.projection_matrix(50.0, 4 / 3, 0.05, 100.0)
    uv, front = project(np.array([[1.0, 2.0, 0.0]]), view, proj, 320, 240)
    assert front.all()
    np.testing.assert_allclose(uv[0], [160.0, 120.0], atol=1e-6)  # the target is the image centre
    # A point above the target shows higher in the image.
    uv_up, _ = project(np.array([[1.0, 2.0, 0.5]]), view, proj, 320, 240)
    assert uv_up[0, 1] < 120.0


def test_tow_line_is_drawn_between_the_projected_tow_points():
    env = rescue_env.parallel_env(
        render_mode="rgb_array", render_config=RenderConfig(320, 240, overlay=False), **FAST
    )
    env.reset(seed=0)
    plain = env.render()
    a = env.rovers[0].tow_point_world("rear")
    b = env.rovers[1].tow_point_world("front")
    env.tow_segments = lambda: [(a, b, 10.0)]  # the drawing step only, with a known segment
    with_line = env.render()
    changed = np.any(with_line != plain, axis=2)
    assert changed.sum() > 50
    ys, xs = np.nonzero(changed)
    view, proj = env.renderer.camera(env)
    uv, _ = project(np.stack([a, b]), view, proj, 320, 240)
    lo, hi = uv.min(axis=0) - 3, uv.max(axis=0) + 3
    assert (xs >= lo[0]).all() and (xs <= hi[0]).all() and (ys >= lo[1]).all() and (ys <= hi[1]).all()
    env.close()


def test_chase_camera_follows_a_rover():
    cfg = RenderConfig(96, 72, camera="chase", chase_agent="rover_1", overlay=False)
    env = rescue_env.parallel_env(render_mode="rgb_array", render_config=cfg, **FAST)
    env.reset(seed=0)
    view, proj = MissionRenderer(cfg).camera(env)
    uv, front = project(env.rovers[1].read_base()[0][None], view, proj, 96, 72)
    assert front.all() and np.allclose(uv[0], [48, 36], atol=1.0)  # the chased rover is the image centre
    frame = env.render()
    assert frame.shape == (72, 96, 3) and frame.std() > 5
    env.close()
    with pytest.raises(ValueError, match="camera"):
        RenderConfig(camera="drone")


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"width_px": 8}, "width_px"),
        ({"height_px": 5000}, "height_px"),
        ({"width_px": 320.0}, "width_px"),
        ({"fov_deg": 170.0}, "fov_deg"),
        ({"min_distance_m": 0.0}, "min_distance_m"),
        ({"pitch_deg": 0.0}, "pitch_deg"),
        ({"chase_agent": 1}, "chase_agent"),
        ({"overlay": "yes"}, "overlay"),
    ],
)
def test_bad_render_config_is_rejected_naming_the_field(kwargs, field):
    with pytest.raises(ValueError, match=f"RenderConfig.{field}"):
        RenderConfig(**kwargs)
