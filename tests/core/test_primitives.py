"""core.primitives: hair tubes and point spheres (what the engine draws for Curves and PointCloud
objects), checked against their round shapes."""
import numpy as np

from core import primitives


def _outward(positions, normals):
    tri = positions.reshape(-1, 3, 3)
    face = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    return np.sum(face * normals.reshape(-1, 3, 3).mean(axis=1), -1)


def test_tube_follows_a_helix_with_constant_width_and_outward_winding():
    t = np.linspace(0.0, 4.0 * np.pi, 60)
    helix = np.stack([np.cos(t), np.sin(t), 0.3 * t], -1)
    r = 0.05
    pos, nor, curve = primitives.tube_mesh(helix, np.full(len(t), r), [0, len(t)], caps=False)
    assert len(pos) == 59 * primitives.TUBE_SIDES * 2 * 3 and np.all(curve == 0)
    assert np.all(_outward(pos, nor) > 0.0)
    # every ring vertex at the polygon's scaled radius from its point, around the curve (no twist
    # pinches the tube): distance to the nearest point of the polyline
    scale = np.pi / (primitives.TUBE_SIDES * np.sin(np.pi / primitives.TUBE_SIDES))
    d = np.linalg.norm(pos[:, None, :] - helix[None], axis=-1).min(axis=1)
    assert np.allclose(d.max(), r * scale, rtol=1e-3) and d.min() > 0.9 * r
    assert np.allclose(np.linalg.norm(nor, axis=1), 1.0, atol=1e-5)


def test_tube_skips_short_and_zero_radius_curves_and_caps_the_ends():
    pts = np.array([[0, 0, 0], [0, 0, 1], [5, 0, 0], [9, 0, 0], [9, 0, 1]], float)
    radius = np.array([0.1, 0.1, 0.1, 0.0, 0.0])
    pos, nor, curve = primitives.tube_mesh(pts, radius, [0, 2, 3, 5])
    assert set(np.unique(curve)) == {0}                       # a 1-point curve and a radius-0 curve: nothing
    assert pos[:, 2].min() < -0.09 and pos[:, 2].max() > 1.09  # the end spheres reach past the ends
    assert np.all(_outward(pos, nor) > 0.0)


def test_spheres_have_the_round_mean_silhouette():
    centres = np.array([[0, 0, 0], [3, 0, 0], [6, 0, 0]], float)
    pos, nor, point = primitives.sphere_mesh(centres, [1.0, 0.0, 2.0], level=1)
    assert set(np.unique(point)) == {0, 2}
    assert np.all(_outward(pos, nor) > 0.0)
    tri = pos[point.repeat(3) == 0].reshape(-1, 3, 3).astype(np.float64)
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum()
    assert abs(area - 4.0 * np.pi) < 1e-3 * 4.0 * np.pi      # Cauchy: mean projected area = pi r^2
