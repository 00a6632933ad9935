"""core.ssr, the screen-space reflections' numpy twin, against closed forms: a ray marched through
the depth buffer of a plane hits where the ray meets the plane; a ray that leaves the screen or
points at the sky misses; the GGX visible-normal sample is a unit vector whose reflection stays
near the mirror direction for small roughness and spreads with it; the filter is the identity
for a mirror."""
import numpy as np

from core import ssr


def perspective(fov_y=np.radians(60), aspect=16 / 9, near=0.1, far=100.0):
    f = 1.0 / np.tan(fov_y / 2)
    return np.array([[f / aspect, 0, 0, 0], [0, f, 0, 0], [0, 0, (far + near) / (near - far), 2 * far * near / (near - far)],
                     [0, 0, -1, 0]])


def orthographic(half_h=3.0, aspect=16 / 9, near=0.1, far=50.0):
    return np.array([[1 / (half_h * aspect), 0, 0, 0], [0, 1 / half_h, 0, 0], [0, 0, -2 / (far - near), -(far + near) / (far - near)],
                     [0, 0, 0, 1]])


def wall_depth(proj, w, h, z_wall):
    """Window depth of a wall facing the camera at view z = z_wall (< 0) over the whole screen."""
    c = proj @ np.array([0.0, 0.0, z_wall, 1.0])
    return np.full((h, w), c[2] / c[3] * 0.5 + 0.5)


def test_a_ray_hits_a_wall_where_it_meets_it():
    w, h = 128, 72
    for proj in (perspective(), orthographic()):
        depth = wall_depth(proj, w, h, -8.0)
        o = np.array([[0.3, -0.5, -3.0], [-0.2, 0.1, -2.0], [0.0, 0.0, -4.0]])
        d = np.array([[0.1, 0.05, -1.0], [-0.05, 0.1, -1.0], [0.03, -0.04, -1.0]])
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        hit, uv, frac, dist = ssr.march(depth, o, d, proj, max_distance=20.0, steps=64, refine=6, jitter=0.5)
        assert hit.all()
        t = (-8.0 - o[:, 2]) / d[:, 2]
        want = o + d * t[:, None]
        c = np.c_[want, np.ones(3)] @ proj.T
        want_uv = c[:, :2] / c[:, 3:] * 0.5 + 0.5
        assert np.abs(uv - want_uv).max() < 2.0 / w, (uv, want_uv)
        assert np.allclose(dist, t, rtol=0.05), (dist, t)


def test_rays_that_leave_the_screen_or_see_sky_miss():
    w, h = 64, 36
    proj = perspective()
    depth = wall_depth(proj, w, h, -8.0)
    sky = np.ones((h, w))
    o = np.array([[0.0, 0.0, -3.0]])
    # towards the camera (through the near plane), sideways off the screen, and into a sky
    for dbuf, d in ((depth, [0.0, 0.0, 1.0]), (depth, [1.0, 0.0, 0.0]), (sky, [0.0, 0.0, -1.0])):
        hit, uv, _, dist = ssr.march(dbuf, o, np.array([d], float), proj)
        assert not hit.any() and np.isfinite(uv).all() and np.isfinite(dist).all()


def test_vndf_sample_reflections_spread_with_roughness():
    rng = np.random.default_rng(1)
    n = np.tile([0.0, 0.0, 1.0], (4000, 1))
    v = np.tile([np.sin(0.6), 0.0, np.cos(0.6)], (4000, 1))
    mirror = 2 * np.sum(n * v, 1)[:, None] * n - v
    spreads = []
    for rough in (0.0, 0.1, 0.3, 0.6):
        r = ssr.ray_direction(n, v, rough, rng.uniform(size=4000), rng.uniform(size=4000))
        assert np.allclose(np.linalg.norm(r, axis=1), 1.0) and (r[:, 2] > 0).all()
        spreads.append(np.degrees(np.arccos(np.clip(np.sum(r * mirror, 1), -1, 1))).mean())
    assert spreads[0] < 0.3 and spreads[0] < spreads[1] < spreads[2] < spreads[3], spreads


def test_the_filter_keeps_a_mirror_sharp_and_blurs_a_rough_surface():
    rng = np.random.default_rng(2)
    h, w = 16, 24
    traced = np.concatenate([rng.uniform(size=(h, w, 3)), (rng.uniform(size=(h, w, 1)) > 0.5).astype(float)], -1)
    vd = np.full((h, w), 5.0)
    nrm = np.tile([0.0, 0.0, 1.0], (h, w, 1))
    dist = np.full((h, w), 3.0)
    out = ssr.resolve(traced, dist, vd, nrm, np.zeros((h, w)), 60.0)
    hitw = traced[..., 3] > 0
    assert np.allclose(out[hitw], traced[hitw]) and np.allclose(out[~hitw][:, 3], 0.0)
    blurred = ssr.resolve(traced, dist, vd, nrm, np.full((h, w), 0.4), 60.0)
    assert 0.05 < blurred[..., 3].std() < 0.5 * traced[..., 3].std()
