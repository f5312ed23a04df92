"""The env's hot-path shortcuts give the same bits as the general code they stand in for.

Each shortcut (a rover's motor command, the height patch, the truth criterion)
is compared with the reference code path on many inputs, bit for bit:
trajectories and observations must not change.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import rescue_env
from detector.criteria import ENTRAPPED, TruthCriterion, entrapment_truth
from rescue_env.sim.bullet import Sim
from rescue_env.sim.height_patch import HeightPatch
from rescue_env.sim.kinematics import ackermann_steer_angles, ackermann_wheel_speeds
from rescue_env.sim.rover import Rover
from rescue_env.sim.rover_config import RoverConfig


@pytest.mark.parametrize("wheel_shape", ["cylinder", "sphere"])
def test_rover_command_targets_are_the_kinematics_bit_for_bit(wheel_shape):
    rng = np.random.default_rng(0)
    commands = [tuple(c) for c in rng.uniform(-1.2, 1.2, (400, 2))]
    commands += [(0.0, 0.0), (-0.0, -0.0), (1.0, -1.0), (-1.0, 1.0), (0.0, 1.0), (1e-300, -0.0)]
    with Sim() as sim:
        rover = Rover(sim, "rover_0", RoverConfig(wheel_shape=wheel_shape))
        cfg = rover.config
        for throttle, steer in commands:
            rover.command(float(throttle), float(steer))
            t, s = rover.last_command
            assert (t, s) == (min(1.0, max(-1.0, throttle)), min(1.0, max(-1.0, steer)))
            k = s * cfg.max_curvature_1pm
            wheels = ackermann_wheel_speeds(t * cfg.max_speed_mps, k, rover.geometry)
            steering = ackermann_steer_angles(k, rover.geometry)
            assert rover.wheel_speed_targets_radps.tobytes() == wheels.tobytes()
            assert rover.steer_angle_targets_rad.tobytes() == steering.tobytes()
        with pytest.raises(ValueError, match="throttle"):
            rover.command(math.nan, 0.0)


class _ReferencePatch:
    """The height patch as first written: ``Terrain.height_at`` and one pass per nearby obstacle."""

    def __init__(self, patch: HeightPatch) -> None:
        self.p = patch

    def sample_many(self, poses: np.ndarray) -> np.ndarray:
        p = self.p
        x, y, yaw = poses[:, 0:1], poses[:, 1:2], poses[:, 2:3]
        c, s = np.cos(yaw), np.sin(yaw)
        wx = x + c * p._gx - s * p._gy
        wy = y + s * p._gx + c * p._gy
        ground = p.terrain.height_at(wx, wy)
        h = ground
        if len(p._obstacles):
            d2 = (p._centres[None, :, 0] - x) ** 2 + (p._centres[None, :, 1] - y) ** 2
            for k in np.flatnonzero((d2 <= p._radii**2).any(axis=0)):
                poly, edges, top = p._obstacles[k]
                cross = edges[:, 0, None, None] * (wy[None] - poly[:, 1, None, None]) - edges[
                    :, 1, None, None
                ] * (wx[None] - poly[:, 0, None, None])
                inside = np.all(cross >= 0.0, axis=0)
                h = np.where(inside, np.maximum(h, top), h)
        for profile in p._profiles:
            h = np.maximum(h, ground + profile(wx, wy))
        return h[:, :-1] - ground[:, -1:]


@pytest.mark.parametrize("scenario", ["rocky", "high_centered", "jiggling", "flat"])
def test_height_patch_equals_the_per_obstacle_reference(scenario):
    env = rescue_env.parallel_env(scenario=scenario, fidelity="fast", settle_s=0.0)
    env.reset(seed=2)
    patch = env.height_patch
    reference = _ReferencePatch(patch)
    rng = np.random.default_rng(1)
    x0, x1, y0, y1 = env.terrain.extent_m if scenario != "flat" else (-10.0, 10.0, -10.0, 10.0)
    centres = [np.asarray(ob.center_m) for ob in env.terrain.obstacles[:20]]
    if env.layout.hazard is not None:
        centres.append(np.asarray(env.layout.hazard.position_m))
    batches = [np.column_stack([rng.uniform(x0, x1, 2), rng.uniform(y0, y1, 2), rng.uniform(-4, 4, 2)])]
    batches += [
        np.column_stack([c[0] + rng.normal(0, 0.6, 3), c[1] + rng.normal(0, 0.6, 3), rng.uniform(-4, 4, 3)])
        for c in centres
        for _ in range(5)
    ]
    batches += [np.column_stack([rng.uniform(x0 - 3, x1 + 3, 1), rng.uniform(y0 - 3, y1 + 3, 1), [0.3]])]
    touched = 0
    for poses in batches:
        got = patch.sample_many(poses)
        assert got.tobytes() == reference.sample_many(poses).tobytes()
        touched += int(np.any(got != 0.0))
    assert touched > 0 or scenario == "flat"  # rocks and hazards show in the patch
    with pytest.raises(ValueError, match="finite"):
        patch.sample_many(np.array([[0.0, math.nan, 0.0]]))
    env.close()


def test_truth_criterion_equals_entrapment_truth():
    rng = np.random.default_rng(4)
    criterion = TruthCriterion()
    labels = []
    for odometry_scale, true_scale in ((0.3, 0.01), (0.05, 0.05), (0.3, 0.3), (0.02, 0.01)):
        va, wa = (rng.normal(0, odometry_scale, (64, 3)) for _ in range(2))
        vg, wg = (rng.normal(0, true_scale, (64, 3)) for _ in range(2))
        expected = entrapment_truth(va, wa, vg, wg) == ENTRAPPED
        got = criterion.holds(va, wa, vg, wg)
        assert got.dtype == bool and np.array_equal(got, expected)
        labels.append(got)
    assert np.concatenate(labels).any() and not np.concatenate(labels).all()
