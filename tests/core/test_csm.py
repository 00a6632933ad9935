"""Tests for core.csm: practical splits, frustum-slice corners, stable texel-snapped cascades."""
import math

import numpy as np
import pytest

from core import csm
from projections import perspective

W, H = 640, 360


PROJECTIONS = {
    "perspective": perspective(math.radians(60.0), W / H, 0.1, 500.0),
    "shifted": perspective(math.radians(45.0), W / H, 0.1, 500.0, 0.3, -0.25),
    "ortho": csm.ortho(-30.0, 30.0, -30.0 * H / W, 30.0 * H / W, 0.1, 500.0),
}


def random_rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def camera_view(rotation, position):
    """View matrix of a camera whose local axes (columns of rotation) sit at position in the world."""
    m = np.eye(4)
    m[:3, :3] = rotation
    m[:3, 3] = position
    return np.linalg.inv(m)


def project(m, p):
    h = np.c_[p, np.ones(len(p))] @ m.T
    return h[:, :3] / h[:, 3:]


def random_sun(rng):
    s = rng.normal(size=3)
    s[2] = abs(s[2]) + 0.05
    return s / np.linalg.norm(s)


# --------------------------------------------------------------------------- splits

def test_splits_monotone_with_exact_endpoints():
    for lam in (0.0, 0.3, 0.75, 1.0):
        s = csm.cascade_splits(0.1, 1000.0, 4, lam)
        assert s.shape == (5,) and s[0] == 0.1 and s[-1] == 1000.0
        assert np.all(np.diff(s) > 0.0)


def test_splits_uniform_and_logarithmic_limits():
    np.testing.assert_allclose(csm.cascade_splits(1.0, 101.0, 4, 0.0), [1.0, 26.0, 51.0, 76.0, 101.0], rtol=1e-14)
    np.testing.assert_allclose(csm.cascade_splits(0.1, 1000.0, 4, 1.0), [0.1, 1.0, 10.0, 100.0, 1000.0], rtol=1e-12)
    mid = csm.cascade_splits(0.1, 1000.0, 4, 0.5)
    np.testing.assert_allclose(mid, 0.5 * (csm.cascade_splits(0.1, 1000.0, 4, 0.0)
                                           + csm.cascade_splits(0.1, 1000.0, 4, 1.0)), rtol=1e-12)
    with pytest.raises(ValueError):
        csm.cascade_splits(0.0, 10.0)


def test_select_cascade():
    s = np.array([0.1, 5.0, 20.0, 80.0, 300.0])
    d = np.array([0.05, 0.1, 4.9, 5.0, 19.0, 20.0, 100.0, 300.0, 300.1, 1e9])
    np.testing.assert_array_equal(csm.select_cascade(d, s), [0, 0, 0, 1, 1, 2, 3, 3, -1, -1])
    assert csm.select_cascade(50.0, s) == 2 and isinstance(csm.select_cascade(50.0, s), int)


# --------------------------------------------------------------------------- corners and spheres

@pytest.mark.parametrize("name", sorted(PROJECTIONS))
def test_frustum_corners_depths_and_ndc(name):
    proj = PROJECTIONS[name]
    rng = np.random.default_rng(1)
    view = camera_view(random_rotation(rng), rng.normal(size=3) * 50.0)
    c = csm.frustum_corners_world(np.linalg.inv(proj @ view), 3.0, 40.0, proj)
    assert c.shape == (8, 3)
    v = project(view, c)                                          # view space (affine, w = 1)
    np.testing.assert_allclose(-v[:4, 2], 3.0, rtol=1e-12)
    np.testing.assert_allclose(-v[4:, 2], 40.0, rtol=1e-12)
    ndc = project(proj @ view, c)
    np.testing.assert_allclose(ndc[:, :2], np.tile(csm._CORNER_XY, (2, 1)), atol=1e-9)


def test_bounding_sphere():
    cube = np.array([[x, y, z] for z in (-1, 1) for y in (-1, 1) for x in (-1, 1)], float) * 2.0 + 5.0
    c, r = csm.bounding_sphere(cube)
    np.testing.assert_allclose(c, [5.0, 5.0, 5.0], atol=1e-12)
    assert r == pytest.approx(2.0 * math.sqrt(3.0))
    c, r = csm.bounding_sphere(np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [1.0, 0.1, 0.0]]))
    np.testing.assert_allclose(c, [1.0, 0.0, 0.0], atol=1e-12)                 # a diameter sphere
    assert r == pytest.approx(1.0)
    c, r = csm.bounding_sphere(np.ones((3, 3)))
    assert r == 0.0
    rng = np.random.default_rng(2)
    for trial in range(40):
        p = rng.normal(size=(8, 3)) * 10.0 ** rng.uniform(-4.0, 5.0) + rng.normal(size=3) * 10.0 ** (trial % 4)
        c, r = csm.bounding_sphere(p)
        dist = np.linalg.norm(p - c, axis=1)
        assert dist.max() <= r
        assert r <= np.linalg.norm(p - p.mean(0), axis=1).max()                  # no worse than the centroid's
        assert r >= 0.5 * np.max(np.linalg.norm(p[:, None] - p[None], axis=-1)) * (1 - 1e-12)
        for _ in range(20):                                       # a local minimum: nudging the centre never helps
            assert np.linalg.norm(p - (c + rng.normal(size=3) * 1e-3 * r), axis=1).max() >= r * (1 - 1e-9)


# --------------------------------------------------------------------------- cascades

@pytest.mark.parametrize("name", sorted(PROJECTIONS))
def test_every_slice_corner_is_inside_its_cascade(name):
    proj = PROJECTIONS[name]
    rng = np.random.default_rng(sum(map(ord, name)))
    splits = csm.cascade_splits(0.1, 500.0, 4, 0.75)
    for _ in range(25):
        view = camera_view(random_rotation(rng), rng.normal(size=3) * 1000.0)
        sun = random_sun(rng)
        cascades, texels = csm.cascade_matrices(view, proj, sun, splits, resolution=1024, caster_margin=150.0)
        assert len(cascades) == 4 and texels.shape == (4,)
        inv_vp = np.linalg.inv(proj @ view)
        for i, (lv, lp) in enumerate(cascades):
            corners = csm.frustum_corners_world(inv_vp, splits[i], splits[i + 1], proj)
            ndc = project(lp @ lv, corners)
            assert np.all(np.abs(ndc) <= 1.0 + 1e-9), (i, np.abs(ndc).max(axis=0))
            # towards the sun the margin is free: corners are at least margin / depth range from NDC -1
            depth_range = -2.0 / lp[2, 2]
            assert ndc[:, 2].min() >= -1.0 + 2.0 * 150.0 / depth_range * 0.999
            # the light looks along -sun: a point further towards the sun has a smaller NDC depth
            pts = np.array([corners[0], corners[0] + sun * 1.0])
            z = project(lp @ lv, pts)[:, 2]
            assert z[1] < z[0]
            np.testing.assert_allclose(texels[i], 2.0 / lp[0, 0] / 1024, rtol=1e-12)


def test_sun_at_zenith_and_margin_per_cascade():
    proj = PROJECTIONS["perspective"]
    view = camera_view(np.eye(3), np.zeros(3))
    splits = csm.cascade_splits(0.1, 500.0, 3)
    cascades, _ = csm.cascade_matrices(view, proj, [0.0, 0.0, 1.0], splits, caster_margin=[10.0, 20.0, 40.0])
    for i, (lv, lp) in enumerate(cascades):
        r = lv[:3, :3]
        np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(r[2], [0.0, 0.0, 1.0], atol=1e-12)
        corners = csm.frustum_corners_world(np.linalg.inv(proj @ view), splits[i], splits[i + 1], proj)
        assert np.all(np.abs(project(lp @ lv, corners)) <= 1.0 + 1e-9)


@pytest.mark.parametrize("name", sorted(PROJECTIONS))
def test_size_is_stable_under_camera_rotation_and_motion(name):
    proj = PROJECTIONS[name]
    rng = np.random.default_rng(4)
    splits = csm.cascade_splits(0.1, 500.0)
    sun = random_sun(rng)
    ref = None
    for _ in range(10):
        view = camera_view(random_rotation(rng), rng.normal(size=3) * 300.0)
        cascades, texels = csm.cascade_matrices(view, proj, sun, splits)
        scales = np.array([lp[0, 0] for _, lp in cascades] + [lp[2, 2] for _, lp in cascades])
        if ref is None:
            ref = (texels, scales)
        np.testing.assert_allclose(texels, ref[0], rtol=1e-9)
        np.testing.assert_allclose(scales, ref[1], rtol=1e-9)


@pytest.mark.parametrize("name", sorted(PROJECTIONS))
def test_texel_snapping(name):
    """Moving the camera by fractions of a texel moves the shadow map only by whole texels: the
    shadow-map coordinate of any fixed world point changes by an integer number of texels."""
    proj = PROJECTIONS[name]
    rng = np.random.default_rng(6)
    res = 1024
    splits = csm.cascade_splits(0.1, 500.0)
    sun = random_sun(rng)
    rot = random_rotation(rng)
    pos = rng.normal(size=3) * 200.0
    world_pts = np.vstack([np.zeros((1, 3)), rng.normal(size=(5, 3)) * 50.0])
    base, texels = csm.cascade_matrices(camera_view(rot, pos), proj, sun, splits, resolution=res)

    def texel_coords(cascades):
        return [(project(lp @ lv, world_pts)[:, :2] + 1.0) * 0.5 * res for lv, lp in cascades]

    u0 = texel_coords(base)
    moved_some = np.zeros(4, dtype=bool)
    for step in range(40):
        delta = rng.normal(size=3)
        delta *= rng.uniform(0.05, 3.0) * texels[0] / np.linalg.norm(delta)
        cascades, t2 = csm.cascade_matrices(camera_view(rot, pos + delta * step), proj, sun, splits, resolution=res)
        np.testing.assert_allclose(t2, texels, rtol=1e-12)
        for i, u in enumerate(texel_coords(cascades)):
            shift = u - u0[i]
            np.testing.assert_allclose(shift, np.round(shift), atol=1e-6)
            same = np.broadcast_to(shift[0], shift.shape)          # one whole-texel shift for all points
            np.testing.assert_allclose(shift, same, atol=1e-6)
            moved_some[i] |= np.any(np.abs(shift) > 0.5)
    assert moved_some[0]                                          # the finest cascade did move along
    # the world origin itself sits on a texel corner
    for lv, lp in base:
        uo = (project(lp @ lv, np.zeros((1, 3)))[0, :2] + 1.0) * 0.5 * res
        np.testing.assert_allclose(uo, np.round(uo), atol=1e-6)


def test_ortho_matches_gl():
    m = csm.ortho(-2.0, 4.0, -1.0, 3.0, 0.5, 10.0)
    p = project(m, np.array([[-2.0, -1.0, -0.5], [4.0, 3.0, -10.0]]))
    np.testing.assert_allclose(p, [[-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]], atol=1e-12)
