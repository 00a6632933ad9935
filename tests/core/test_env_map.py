"""core.env_map's SH projection of the sky environment (the talk's "SH projection of cubemap"):
the octahedral texels' solid angles, band-limited functions recovered, and level 0's four-point
texels unbiased at the horizon step (point-sampled texel centres lie on it)."""
import math

import numpy as np

from core import env_map, sh


def test_texel_solid_angles_integrate_the_sphere():
    d = env_map.texel_directions(0)
    raw = np.sum(np.abs(d), axis=-1) ** 3 * (2.0 / env_map.LEVEL_SIZES[0]) ** 2
    assert abs(raw.sum() / (4.0 * math.pi) - 1.0) < 1e-8          # the Jacobian, before renormalising
    w = env_map.texel_solid_angles(0)
    assert abs(w.sum() - 4.0 * math.pi) < 1e-12 and w.min() > 0.0


def test_projection_recovers_band_limited_radiance():
    rng = np.random.default_rng(3)
    c = rng.normal(size=(9, 3))
    d = env_map.texel_directions(0).reshape(-1, 3)
    level0 = sh.sh9_evaluate(c, d).reshape(128, 128, 3)
    got = env_map.project_sh(level0)
    np.testing.assert_allclose(got, c, atol=2e-3 * np.abs(c).max())


def _step_sky(d):
    """A bright horizon band over a dark ground: the step the atlas has at its equator."""
    z = d[:, 2]
    above = np.exp(-4.0 * np.maximum(z, 0.0)) * 3.0 + 0.5
    return np.where(z >= 0.0, above, 0.1)[:, None] * np.array([1.0, 0.8, 0.6])


def test_four_point_texels_are_unbiased_at_the_horizon():
    dq, wq = sh.sh9_sphere_quadrature(256)
    exact = sh.sh9_project(dq, _step_sky(dq), wq)
    s = env_map.LEVEL_SIZES[0]
    sub = _step_sky(env_map.texel_subsample_directions(0).reshape(-1, 3)).reshape(s, s, 4, 3).mean(2)
    point = _step_sky(env_map.texel_directions(0).reshape(-1, 3)).reshape(s, s, 3)
    normals = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, 0, -1.0], [0.6, 0.0, -0.8]])
    e = lambda c: sh.sh9_irradiance(c, normals)[:, 0]
    good = e(env_map.project_sh(sub)) / e(exact)
    bad = e(env_map.project_sh(point)) / e(exact)
    np.testing.assert_allclose(good, 1.0, atol=2e-3)
    assert np.abs(bad - 1.0).max() > 5e-3                           # what the four points fix
    # and build_atlas's level 0 is that mean
    atlas_level0 = env_map.build_atlas(_step_sky, samples=4)[:s, :s]
    np.testing.assert_allclose(atlas_level0, sub, rtol=1e-12)


def test_sky_intensity_is_the_mean_luminance():
    grey = env_map.sky_intensity(lambda d: np.full((len(d), 3), 2.0))
    assert abs(grey - 2.0) < 1e-9
    assert env_map.sky_intensity(lambda d: np.zeros((len(d), 3))) > 0.0      # never a zero scale
