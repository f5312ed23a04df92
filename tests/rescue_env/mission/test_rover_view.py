"""RoverView: one observation decoded by name into world-frame quantities; the action helpers.

:func:`observation` builds a mission observation from world-frame quantities
with the layout of :mod:`rescue_env.mission.observation`, the way the mission
environment fills it; the tests here show that :class:`RoverView` reads back
what it was given, so the behaviour tests elsewhere can build their inputs
with it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rescue_env.mission.geometry import RoverSpec, chassis_to_reference
from rescue_env.mission.observation import OBS_SIZE, obs_bounds, obs_component_names, rotate_into
from rescue_env.mission.rover_view import RoverView, action, hold_action, observation_size

SPEC = RoverSpec()
# The roles and phases, in the order of the observation's one-hot blocks.
ROLES = tuple(name.removeprefix("role_") for name in obs_component_names() if name.startswith("role_"))
PHASES = tuple(name.removeprefix("phase_") for name in obs_component_names() if name.startswith("phase_"))


def observation(
    pose=(0.0, 0.0, 0.0),
    role="explorer",
    phase="explore",
    waypoint=(5.0, 0.0),
    peer=None,
    peer_age_s=0.0,
    target=None,
    odom_vx=0.0,
    meas_vx=0.0,
    p_entrapped=0.0,
    alarm=False,
    latched=False,
    capture=False,
    line_length_m=0.0,
    tension=0.0,
    patch_size=7,
) -> np.ndarray:
    """A mission observation of a rover at world ``pose`` (chassis centre) seeing a world ``waypoint``.

    ``peer`` is the peer's world pose as last reported, ``target`` the docking
    sensor's offset (own body frame); every other component is zero.
    """
    index = {name: i for i, name in enumerate(obs_component_names(patch_size))}
    o = np.zeros(len(index), dtype=np.float32)
    x, y, yaw = pose

    def put(**values: float) -> None:
        for name, value in values.items():
            o[index[name]] = value

    put(x_m=x, y_m=y, cos_yaw=math.cos(yaw), sin_yaw=math.sin(yaw))
    put(odom_vx_mps=odom_vx, meas_vx_mps=meas_vx, p_entrapped=p_entrapped, alarm=float(alarm))
    put(**{f"role_{role}": 1.0, f"phase_{phase}": 1.0})
    dx, dy = rotate_into(yaw, waypoint[0] - x, waypoint[1] - y)
    put(waypoint_dx_m=dx, waypoint_dy_m=dy, waypoint_distance_m=math.hypot(dx, dy))
    if peer is not None:
        px, py, pyaw = peer
        dx, dy = rotate_into(yaw, px - x, py - y)
        put(
            peer_dx_m=dx, peer_dy_m=dy, peer_cos_dyaw=math.cos(pyaw - yaw), peer_sin_dyaw=math.sin(pyaw - yaw)
        )
        put(peer_age_s=peer_age_s, peer_valid=1.0)
    if target is not None:
        put(target_dx_m=target[0], target_dy_m=target[1], target_valid=1.0)
    put(tow_latched=float(latched), tow_in_capture=float(capture))
    put(tow_line_length_m=line_length_m, tow_tension=tension)
    return o


def view(**kwargs) -> RoverView:
    """:func:`observation` decoded."""
    obs = observation(**kwargs)
    return RoverView.from_observation(obs, len(obs))


def test_a_view_reads_back_every_component_it_was_built_from():
    built = dict(
        pose=(1.5, -2.0, 2.5),
        role="rescuer",
        phase="approaching",
        waypoint=(4.0, 1.0),
        peer=(3.0, -1.0, -2.9),
        peer_age_s=0.4,
        target=(-0.3, 0.05),
        odom_vx=0.21,
        meas_vx=-0.05,
        p_entrapped=0.7,
        alarm=True,
        latched=True,
        capture=True,
        line_length_m=0.6,
        tension=0.8,
    )
    obs = observation(**built)
    low, high = obs_bounds()
    assert obs.shape == (OBS_SIZE,) and np.all((low <= obs) & (obs <= high))
    v = RoverView.from_observation(obs, OBS_SIZE, "rover_3")
    np.testing.assert_allclose(v.pose, built["pose"], atol=1e-6)
    np.testing.assert_allclose(v.waypoint, built["waypoint"], atol=1e-5)
    np.testing.assert_allclose(v.peer_pose, built["peer"], atol=1e-5)
    np.testing.assert_allclose(v.target, built["target"], atol=1e-7)
    assert (v.role, v.phase, v.alarm, v.tow_latched, v.tow_in_capture) == (
        "rescuer",
        "approaching",
        True,
        True,
        True,
    )
    for field, expected in (
        ("peer_age_s", 0.4),
        ("odom_speed_mps", 0.21),
        ("measured_speed_mps", -0.05),
        ("p_entrapped", 0.7),
        ("tow_line_length_m", 0.6),
        ("tow_tension", 0.8),
    ):
        assert getattr(v, field) == pytest.approx(expected, abs=1e-6), field
    assert v.reference_pose(SPEC) == pytest.approx(chassis_to_reference(v.pose, SPEC))


@pytest.mark.parametrize("role", ROLES)
def test_every_role_and_phase_decodes_by_name(role):
    for phase in PHASES:
        v = view(role=role, phase=phase)
        assert (v.role, v.phase) == (role, phase)


def test_view_decodes_world_frame_peer_and_waypoint():
    v = view(pose=(1.0, 2.0, math.pi / 2), peer=(3.0, 2.0, 0.0), waypoint=(1.0, 5.0), role="rescuer")
    np.testing.assert_allclose(v.peer_pose, [3.0, 2.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(v.waypoint, [1.0, 5.0], atol=1e-5)
    assert v.role == "rescuer" and v.phase == "explore" and v.target is None


def test_nothing_heard_and_nothing_in_range_decode_as_none():
    v = view(pose=(0.0, 0.0, 1.0))
    assert v.peer_pose is None and v.target is None
    assert not v.alarm and not v.tow_latched and not v.tow_in_capture


def test_a_bad_observation_names_the_agent():
    good = observation()
    with pytest.raises(ValueError, match=r"rover_1.*shape"):
        RoverView.from_observation(np.zeros(5), OBS_SIZE, "rover_1")
    bad = good.copy()
    bad[0] = np.nan
    with pytest.raises(ValueError, match=r"rover_0.*finite"):
        RoverView.from_observation(bad, OBS_SIZE, "rover_0")
    with pytest.raises(ValueError, match=r"rover_2.*numeric"):
        RoverView.from_observation(["a"] * OBS_SIZE, OBS_SIZE, "rover_2")


def test_observation_size_follows_the_height_patch():
    assert observation_size(7) == OBS_SIZE
    assert observation_size(5) == OBS_SIZE - 49 + 25
    small = observation(patch_size=5, waypoint=(0.0, 3.0))
    assert RoverView.from_observation(small, observation_size(5)).waypoint == pytest.approx(
        [0.0, 3.0], abs=1e-6
    )


def test_actions_are_clipped_float32_and_hold_is_still():
    a = action(2.0, -0.5, -3.0)
    assert a.dtype == np.float32 and a.tolist() == [1.0, -0.5, -1.0]
    assert action(0.25, 0.5).tolist() == [0.25, 0.5, 0.0]
    hold = hold_action()
    assert hold.dtype == np.float32 and not hold.any()
