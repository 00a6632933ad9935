"""core.ao: the analytic sphere occlusion against brute-force hemisphere quadrature, the SSAO
estimator against the exact AO of a floor meeting a wall (rays cut at the AO distance, as Cycles
cuts them), the spheres' sanitising, reach and screen tiles."""
import math

import numpy as np
import pytest

from conftest import hemisphere
from core import ao
from projections import perspective

DIRS = hemisphere(500)            # cosine-weighted about +z


def _frame(n):
    """Rotation taking +z to unit n."""
    t, b = ao.tangent_frame(n)
    return np.stack([t, b, n], -1)


def quadrature_occlusion(p, n, c, r, max_t=np.inf):
    """Cosine-weighted fraction of rays from p (about n) that hit the sphere (c, r) within max_t."""
    d = DIRS @ _frame(np.asarray(n, np.float64)).T
    oc = np.asarray(c, np.float64) - p
    b = d @ oc
    disc = b * b - (oc @ oc - r * r)
    t0 = b - np.sqrt(np.maximum(disc, 0.0))
    return float(np.mean((disc > 0) & (b > 0) & (t0 < max_t)))


def test_sphere_occlusion_matches_quadrature_above_and_across_the_horizon():
    rng = np.random.default_rng(1)
    crossing = 0
    for _ in range(60):
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        r = rng.uniform(0.2, 1.0)
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        c = d * r * rng.uniform(1.05, 6.0)
        h = c @ n
        crossing += abs(h) < r
        want = quadrature_occlusion(np.zeros(3), n, c, r)
        got = float(ao.sphere_occlusion(np.zeros(3), n, c, r))
        assert got == pytest.approx(want, abs=2.5e-3), (r, c, n)
    assert crossing > 10
    # the 1 - r^2 h / d^3 form wholly above the horizon
    assert float(ao.sphere_occlusion(np.zeros(3), (0, 0, 1), (0.3, 0, 2.0), 0.5)) == \
        pytest.approx(0.25 * 2.0 / math.hypot(0.3, 2.0) ** 3)


def test_inside_a_sphere_fades_to_zero_at_the_centre():
    n = np.array([0.0, 0.0, 1.0])
    at_surface = float(ao.sphere_occlusion(np.zeros(3), n, (0, 0, 1.0), 1.0))
    assert at_surface == pytest.approx(1.0)
    assert float(ao.sphere_occlusion(np.zeros(3), n, (0, 0, 0.5), 1.0)) == pytest.approx(0.25 * 1.0)
    assert float(ao.sphere_occlusion(np.zeros(3), n, (0, 0, 0.0), 1.0)) == 0.0


def test_spheres_reach_strength_and_product():
    n = np.array([0.0, 0.0, 1.0])
    rows = np.array([[0, 0, 1.0, 0.5, 1.0], [0, 0, 30.0, 0.5, 1.0]])
    packed = ao.pack_spheres(rows, 100.0)
    assert packed[0, 5] == pytest.approx(8.0)             # 16 r sqrt(s)
    assert ao.pack_spheres(rows, 1.0)[0, 5] == pytest.approx(1.5)  # r + the AO distance
    assert float(ao.ao_spheres(np.zeros(3), n, packed[1])) == 1.0  # beyond its reach
    one = float(ao.ao_spheres(np.zeros(3), n, packed[0]))
    assert one == pytest.approx(1.0 - float(ao.sphere_occlusion(np.zeros(3), n, (0, 0, 1.0), 0.5)))
    half = ao.pack_spheres(np.array([[0, 0, 1.0, 0.5, 0.5]]), 100.0)
    assert float(ao.ao_spheres(np.zeros(3), n, half)) == pytest.approx(1.0 - 0.5 * (1.0 - one))
    both = ao.pack_spheres(np.array([[0, 0, 1.0, 0.5, 1.0], [1.0, 0, 1.0, 0.5, 1.0]]), 100.0)
    other = float(ao.ao_spheres(np.zeros(3), n, both[1]))
    assert float(ao.ao_spheres(np.zeros(3), n, both)) == pytest.approx(one * other)


def test_sanitize_drops_bad_rows_with_warnings_and_caps_the_count():
    rows = [(0, 0, 0, 0.0, 1), (0, 0, 0, -1.0, 1), (0, math.nan, 0, 1, 1), (0, 0, 0, 1, math.inf),
            (0, 0, 0, 0.5, 2.0), (1, 1, 1, 0.3, -0.5)]
    kept, warnings = ao.sanitize_spheres(rows)
    assert len(kept) == 2 and list(kept[:, 4]) == [1.0, 0.0]
    assert len(warnings) == 2
    kept, warnings = ao.sanitize_spheres([])
    assert kept.shape == (0, 5) and not warnings
    many = np.c_[np.zeros((ao.MAX_SPHERES + 10, 3)), np.arange(1, ao.MAX_SPHERES + 11), np.ones(ao.MAX_SPHERES + 10)]
    kept, warnings = ao.sanitize_spheres(many)
    assert len(kept) == ao.MAX_SPHERES and kept[:, 3].min() == 11 and "largest" in warnings[0]


def _look_at(eye, target):
    eye, target = np.asarray(eye, np.float64), np.asarray(target, np.float64)
    f = target - eye
    f /= np.linalg.norm(f)
    s = np.cross(f, (0, 0, 1.0))
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    view = np.eye(4)
    view[0, :3], view[1, :3], view[2, :3] = s, u, -f
    view[:3, 3] = -view[:3, :3] @ eye
    return view


def test_sphere_tiles_are_conservative_and_cull():
    w, h, tile = 320, 180, 32
    view = _look_at((0, -8, 3), (0, 0, 0))
    proj = perspective(math.radians(50), w / h, 0.1, 100.0)
    rng = np.random.default_rng(4)
    rows = np.c_[rng.uniform(-4, 4, (200, 2)), rng.uniform(0, 1, 200), rng.uniform(0.05, 0.2, 200), np.ones(200)]
    packed = ao.pack_spheres(rows, 0.3)
    grid, items, dropped = ao.sphere_tiles(packed, view, proj, w, h, tile, max_per_tile=1000)
    assert dropped == 0 and grid.shape == (6 * 10, 2)
    assert grid[:, 1].mean() < 0.5 * len(packed)        # it culls
    # every point of the floor within a sphere's reach is in its tile's list
    pts = np.c_[rng.uniform(-5, 5, (4000, 2)), np.zeros(4000)]
    clip = np.c_[pts, np.ones(len(pts))] @ (proj @ view).T
    ndc = clip[:, :2] / clip[:, 3:]
    on = np.all(np.abs(ndc) < 1, axis=1)
    for p, q in zip(pts[on], ndc[on]):
        tx, ty = int((q[0] * 0.5 + 0.5) * w // tile), int((q[1] * 0.5 + 0.5) * h // tile)
        first, count = grid[ty * 10 + tx].astype(int)
        listed = set(items[first:first + count].astype(int))
        near = np.nonzero(np.linalg.norm(packed[:, :3] - p, axis=1) < packed[:, 5])[0]
        assert set(near) <= listed
    # the loop bound: at most max_per_tile each, the rest counted
    grid, items, dropped = ao.sphere_tiles(packed, view, proj, w, h, tile, max_per_tile=2)
    assert grid[:, 1].max() <= 2 and dropped > 0


def _floor_and_wall(w, h, view, proj, wall=True):
    """Window depth and view normals of the floor z = 0 (x > 0) meeting the wall x = 0 (z > 0)."""
    inv_vp = np.linalg.inv(proj @ view)
    yy, xx = np.mgrid[0:h, 0:w]
    ndc = np.stack([(xx + 0.5) / w * 2 - 1, (yy + 0.5) / h * 2 - 1], -1)
    a = np.c_[ndc.reshape(-1, 2), -np.ones(w * h), np.ones(w * h)] @ inv_vp.T
    b = np.c_[ndc.reshape(-1, 2), np.ones(w * h), np.ones(w * h)] @ inv_vp.T
    o, e = a[:, :3] / a[:, 3:], b[:, :3] / b[:, 3:]
    d = e - o
    with np.errstate(divide="ignore", invalid="ignore"):
        tf = -o[:, 2] / d[:, 2]
        tw = -o[:, 0] / d[:, 0]
    pf, pw = o + d * tf[:, None], o + d * tw[:, None]
    ok_f = (tf > 0) & (pf[:, 0] >= 0)
    ok_w = (tw > 0) & (pw[:, 2] >= 0) & wall
    ok_f = (tf > 0) & ((pf[:, 0] >= 0) | (not wall))
    tf, tw = np.where(ok_f, tf, np.inf), np.where(ok_w, tw, np.inf)
    floor = tf <= tw
    t = np.minimum(tf, tw)
    p = o + d * np.where(np.isfinite(t), t, 0)[:, None]
    clip = np.c_[p, np.ones(len(p))] @ (proj @ view).T
    depth = np.where(np.isfinite(t), clip[:, 2] / clip[:, 3] * 0.5 + 0.5, 1.0)
    n_world = np.where(floor[:, None], (0, 0, 1.0), (1.0, 0, 0))
    return depth.reshape(h, w), (n_world @ view[:3, :3].T).reshape(h, w, 3), p.reshape(h, w, 3), floor.reshape(h, w)


def test_ssao_estimates_the_exact_ao_of_a_floor_meeting_a_wall():
    """Cycles' AO of the corner in closed form per point (the fraction of cosine-weighted rays that
    reach the other plane within D) against the mean of 16 frames of the estimator."""
    w, h, dist = 160, 90, 1.0
    view = _look_at((3.5, -3.0, 2.5), (0.4, 0.0, 0.3))
    proj = perspective(math.radians(55), w / h, 0.1, 100.0)
    depth, n_view, p, floor = _floor_and_wall(w, h, view, proj)
    est = np.mean([ao.ssao(depth, n_view, proj, np.linalg.inv(proj), dist, frame=k) for k in range(16)], axis=0)
    q = p[0::2, 0::2]
    fl = floor[0::2, 0::2]
    # exact: a point at x from the other plane (along a tangent axis, the same for floor and wall by
    # symmetry) is hit by the rays whose component c towards it exceeds x / D
    x = np.where(fl, q[..., 0], q[..., 2])
    towards = np.sort(-DIRS[:, 0])
    exact = 1.0 - (len(towards) - np.searchsorted(towards, x / dist, side="right")) / len(towards)
    valid = depth[0::2, 0::2] < 1.0
    err = np.abs(est - exact)[valid]
    print(f"SSAO vs exact corner AO: mean |err| {err.mean():.4f}, bias {(est - exact)[valid].mean():+.4f}")
    assert exact[valid].min() < 0.75
    # measured 0.0087 / +0.0083: screen-space misses the planes beyond the image's edges
    assert err.mean() < 0.015 and abs((est - exact)[valid].mean()) < 0.012
    # a flat floor alone (seen at grazing angles towards its horizon) is open everywhere
    depth_f, n_f, _, _ = _floor_and_wall(w, h, view, proj, wall=False)
    only = ao.ssao(depth_f, n_f, proj, np.linalg.inv(proj), dist)
    drawn = depth_f[0::2, 0::2] < 1.0
    assert drawn.mean() > 0.3 and np.all(only[drawn] == 1.0)


def test_temporal_alpha():
    assert ao.temporal_alpha(0, False) == 1.0 and ao.temporal_alpha(3, False) == 0.25
    assert ao.temporal_alpha(3, True) == ao.TEMPORAL_ALPHA_MOVING
