"""Relief for rocky ground: smoothing, levelled zones and rock meshes, in numpy alone."""

from __future__ import annotations

import numpy as np
import pytest

from rescue_env.sim.relief import level_zones, rock_obj, smooth_field, smooth_noise


def test_smoothing_helpers_are_well_behaved():
    rng = np.random.default_rng(1)
    field = smooth_noise(rng, (64, 48), 0.1, 0.5, 0.02)
    assert field.shape == (64, 48)
    assert float(field.std()) == pytest.approx(0.02)
    # Smoother than its own differences at the cell scale would be for white noise.
    assert float(np.abs(np.diff(field, axis=0)).mean()) < 0.2 * 0.02
    step = np.zeros((40, 10))
    step[20:] = 1.0
    blurred = smooth_field(step, 0.05, 0.1)
    assert blurred[0, 0] == pytest.approx(0.0, abs=1e-4) and blurred[-1, 0] == pytest.approx(1.0, abs=1e-4)
    assert 0.3 < blurred[20, 5] < 0.7


def test_overlapping_zones_share_one_level():
    rng = np.random.default_rng(2)
    heights = rng.normal(0.0, 0.03, (60, 60))
    # Overlapping circles, and a third whose blend reaches theirs across a gap: one level for all.
    zones = ((1.5, 3.0, 0.8), (2.7, 3.0, 0.8), (4.9, 3.0, 0.8))
    out = level_zones(heights, (0.0, 0.0), 0.1, zones, 0.5)
    assert out[15, 30] == pytest.approx(out[27, 30]) == pytest.approx(out[21, 30])  # no step between
    assert out[49, 30] == pytest.approx(out[15, 30])
    alone = level_zones(heights, (0.0, 0.0), 0.1, zones[2:], 0.5)
    assert alone[49, 30] != pytest.approx(out[49, 30])
    np.testing.assert_array_equal(level_zones(heights, (0.0, 0.0), 0.1, (), 0.5), heights)


def test_rock_meshes_are_seeded_lumpy_unit_rocks():
    text = rock_obj(np.random.default_rng(4))
    assert text == rock_obj(np.random.default_rng(4)) != rock_obj(np.random.default_rng(5))
    verts = np.array([[float(v) for v in line.split()[1:]] for line in text.splitlines() if line[0] == "v"])
    faces = [line for line in text.splitlines() if line[0] == "f"]
    assert len(verts) == 2 + 5 * 10 and len(faces) == 2 * 10 + 2 * 4 * 10
    # Unit half-extents: meshScale gives the ground radius and the top height directly.
    np.testing.assert_allclose(np.abs(verts[:, :2]).max(axis=0), 1.0, atol=1e-6)
    assert verts[:, 2].min() == pytest.approx(-1.0, abs=1e-6) and verts[:, 2].max() == pytest.approx(
        1.0, abs=1e-6
    )
    radii = np.linalg.norm(verts[1:-1, :2], axis=1)
    assert np.ptp(radii) > 0.05  # lumpy, not a sphere
