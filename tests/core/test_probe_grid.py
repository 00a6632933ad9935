"""core.probe_fit (bake samples -> SH) and core.probe_grid (the talk's run-time blend of grids)."""
import os

import numpy as np
import pytest

from core import probe_fit, probe_grid, sh

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def random_rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def rot_z(deg):
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


# ------------------------------------------------------------------------------------------------
# probe_fit
# ------------------------------------------------------------------------------------------------

def test_fit_directions_are_18_unit_normals_and_condition_the_fit():
    d = probe_fit.fit_directions()
    assert d.shape == (18, 3)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0)
    assert len({tuple(np.round(v, 6)) for v in d}) == 18
    b = sh.sh9_basis(d)
    s = np.linalg.svd(b, compute_uv=False)
    assert s.min() / s.max() > 0.2                      # full rank and well conditioned
    # the 6 axes alone cannot see the xy, yz, xz terms
    assert np.linalg.matrix_rank(sh.sh9_basis(d[:6])) < 9


def test_fit_recovers_a_band_limited_radiance_exactly():
    rng = np.random.default_rng(1)
    c = rng.normal(size=(9, 3))
    d = probe_fit.fit_directions()
    samples = sh.sh9_irradiance(c, d)                   # (18, 3) irradiance of that radiance
    np.testing.assert_allclose(probe_fit.radiance_sh_from_irradiance(samples, d), c, atol=1e-12)


def test_transfer_from_synthetic_bakes_is_the_linear_map():
    """Feed transfer_from_bakes the exact irradiance responses of a known transfer T (offset world +
    basis functions in the three channels): it gives T back."""
    rng = np.random.default_rng(2)
    t_true = rng.normal(size=(4, 9, 9)) * 0.3 + np.eye(9)
    d = probe_fit.fit_directions()

    def bake(world_coeffs_per_channel):            # (9, 3) sky radiance SH -> (P, D, 3) irradiance
        out = sh.sh9_transfer_apply(t_true, world_coeffs_per_channel)        # (P, 9, 3)
        return np.einsum("pkc,dk->pdc", out * sh.sh9_cosine_lobe()[None, :, None], sh.sh9_basis(d))

    offset = sh.sh9_from_constant(np.full(3, probe_fit.BASIS_OFFSET))
    off_bake = bake(offset)
    bakes = []
    for channels in probe_fit.BASIS_BAKES:
        w = offset.copy()
        for c, j in enumerate(channels):
            w[j, c] += 1.0
        bakes.append(bake(w))
    np.testing.assert_allclose(probe_fit.transfer_from_bakes(off_bake, bakes, d), t_true, atol=1e-10)


def test_sky_sh_of_a_constant_sky():
    c = probe_fit.sky_sh(lambda d: np.ones((len(d), 3)) * [1.0, 2.0, 3.0])
    np.testing.assert_allclose(c[0], np.array([1.0, 2.0, 3.0]) * np.sqrt(4 * np.pi), rtol=1e-12)
    np.testing.assert_allclose(c[1:], 0.0, atol=1e-12)


# ------------------------------------------------------------------------------------------------
# probe_grid
# ------------------------------------------------------------------------------------------------

def sky_coeffs(rng=None):
    rng = rng or np.random.default_rng(7)
    c = rng.normal(size=(9, 3)) * 0.2
    c[0] = [2.0, 2.2, 2.6]
    return c


def make_grid(res=(3, 4, 2), transfer=None, local=None, **kw):
    return probe_grid.ProbeGrid(resolution=res, transfer=transfer, local=local, **kw)


def test_positions_span_the_box_faces():
    m = np.diag([2.0, 3.0, 1.0, 1.0])
    m[:3, 3] = [10.0, 0.0, 1.0]
    g = make_grid(matrix_world=m)
    p = probe_grid.probe_positions(g)
    assert p.shape == (3, 4, 2, 3)
    np.testing.assert_allclose(p[0, 0, 0], [8.0, -3.0, 0.0])
    np.testing.assert_allclose(p[-1, -1, -1], [12.0, 3.0, 2.0])
    np.testing.assert_allclose(probe_grid.grid_local(g, p.reshape(-1, 3)).min(0), [-1, -1, -1])


def test_bad_shapes_are_refused_with_the_grid_named():
    with pytest.raises(ValueError, match="resolution"):
        make_grid(res=(1, 2, 2))
    with pytest.raises(ValueError, match="'attic'.*transfer"):
        make_grid(res=(2, 2, 2), transfer=np.zeros((2, 2, 2, 9, 8)), name="attic")


def test_unoccluded_grid_reproduces_the_sky():
    """T = identity everywhere (nothing occludes): irradiance = the sky's, for any normal, inside and out."""
    g = make_grid(transfer=np.broadcast_to(np.eye(9), (3, 4, 2, 9, 9)).copy())
    sky = sky_coeffs()
    rng = np.random.default_rng(3)
    pts = rng.uniform(-1.5, 1.5, (50, 3))
    n = rng.normal(size=(50, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    np.testing.assert_allclose(probe_grid.irradiance([g], pts, n, sky), sh.sh9_irradiance(sky, n), rtol=1e-12)


def test_trilinear_is_exact_at_probes_and_linear_between():
    rng = np.random.default_rng(4)
    local = rng.normal(size=(3, 4, 2, 9, 3))
    g = make_grid(local=local)
    pos = probe_grid.probe_positions(g)
    np.testing.assert_allclose(probe_grid.sample_grid_sh(g, pos.reshape(-1, 3), np.zeros((9, 3))),
                               local.reshape(-1, 9, 3), atol=1e-12)
    mid = 0.5 * (pos[0, 1, 0] + pos[1, 1, 0])
    np.testing.assert_allclose(probe_grid.sample_grid_sh(g, mid[None], np.zeros((9, 3)))[0],
                               0.5 * (local[0, 1, 0] + local[1, 1, 0]), atol=1e-12)


def test_talk_blend_weights_fade_and_priority():
    """w_i from fade margins, higher priority first; the sky keeps 1 - sum w."""
    big = make_grid(matrix_world=np.diag([4.0, 4.0, 4.0, 1.0]), priority=0, fade=(0.25, 0.25, 0.25))
    small = make_grid(matrix_world=np.diag([1.0, 1.0, 1.0, 1.0]), priority=5, fade=(0.5, 0.5, 0.5))
    pts = np.array([[0.0, 0.0, 0.0],       # inside both: small (higher priority) takes all
                    [1.25, 0.0, 0.0],      # in small's fade margin (0.5 m outside it): half small, half big
                    [2.0, 0.0, 0.0],       # big only
                    [4.5, 0.0, 0.0],       # big's fade margin (1 m outside it): 0.5
                    [6.0, 0.0, 0.0]])      # beyond: sky
    w = probe_grid.grid_weights([big, small], pts)
    np.testing.assert_allclose(w[1], [1.0, 0.5, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(w[0], [0.0, 0.5, 1.0, 0.5, 0.0])
    assert np.all(w.sum(0) <= 1.0 + 1e-12)
    # and the irradiance is that blend of grid and sky terms
    sky = sky_coeffs()
    grey = np.zeros((3, 4, 2, 9, 9))
    grey[..., 0, 0] = 0.5                          # a grid that halves the constant term
    g = make_grid(matrix_world=np.diag([4.0, 4.0, 4.0, 1.0]), transfer=grey, fade=(0.25, 0.25, 0.25))
    n = np.tile([0.0, 0.0, 1.0], (5, 1))
    e = probe_grid.irradiance([g], pts, n, sky)
    k = sh.sh9_irradiance(sky, n)
    c = np.zeros((9, 3))
    c[0] = 0.5 * sky[0]
    e_grid = sh.sh9_irradiance(c, n)
    wg = probe_grid.grid_weights([g], pts)[0]
    np.testing.assert_allclose(e, wg[:, None] * e_grid + (1 - wg)[:, None] * k, rtol=1e-12)


def test_moving_grid_rotates_with_its_object():
    """A grid baked in its local frame and turned by R lights a point as the same grid baked in the
    turned pose would: irradiance(rotated grid, R n) == irradiance(grid at rest under R^T sky, n)."""
    rng = np.random.default_rng(5)
    transfer = rng.normal(size=(2, 2, 2, 9, 9)) * 0.2 + np.eye(9)
    local = rng.normal(size=(2, 2, 2, 9, 3)) * 0.1
    sky = sky_coeffs(rng)
    r = random_rotation(rng)
    rest = make_grid(res=(2, 2, 2), transfer=transfer, local=local)
    m = np.eye(4)
    m[:3, :3] = r * 2.0                                        # rotated and scaled
    moved = make_grid(res=(2, 2, 2), transfer=transfer, local=local, matrix_world=m)
    q = rng.uniform(-0.5, 0.5, (20, 3))                        # grid-local points
    n = rng.normal(size=(20, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    at_rest = probe_grid.irradiance([rest], q, n, sh.sh9_rotate(sky, r.T))
    moved_e = probe_grid.irradiance([moved], (q * 2.0) @ r.T, n @ r.T, sky)
    np.testing.assert_allclose(moved_e, at_rest, rtol=1e-10, atol=1e-12)
    # a turn about the vertical axis moves where a sunny side points
    assert not np.allclose(probe_grid.irradiance([moved], (q * 2.0) @ r.T, n, sky), moved_e)


def test_probe_sh_precomputed_once_gives_the_same_answer():
    rng = np.random.default_rng(6)
    g = make_grid(transfer=rng.normal(size=(3, 4, 2, 9, 9)) * 0.1 + np.eye(9))
    sky = sky_coeffs(rng)
    pts = rng.uniform(-1, 1, (10, 3))
    n = np.tile([0.0, 0.0, 1.0], (10, 1))
    a = probe_grid.irradiance([g], pts, n, sky)
    b = probe_grid.irradiance([g], pts, n, sky, probes=[probe_grid.probe_sh(g, sky)])
    np.testing.assert_allclose(a, b)


def test_mirrored_horizon_makes_ground_plane_prt_accurate():
    """An exact ground-plane transfer (upper-hemisphere visibility) lit by the Firmament sky: the
    mirrored-horizon projection keeps PRT within 5.5 % (measured 2.7-4.2 %), the plain one is
    4.7-6.4 times worse (12.7-23.5 %)."""
    from core import sky, sky_lut
    luts = sky_lut.load_luts(os.path.join(ROOT, "data"))
    d, w = sh.sh9_sphere_quadrature(64)
    y = sh.sh9_basis(d)
    vis = (d[:, 2] > 0.0).astype(float)
    transfer = (y * (w * vis)[:, None]).T @ y
    normals = probe_fit.fit_directions()
    for el in (25.0, 8.0, 2.0):
        a = np.radians(250.0)
        sun = np.array([np.sin(a) * np.cos(np.radians(el)), np.cos(a) * np.cos(np.radians(el)), np.sin(np.radians(el))])
        frame = sky.sky_frame(sun, 0.78, luts, exposure=1.0)
        fn = lambda q: sky.sky_radiance(q, frame, luts, camera=False)          # noqa: E731
        radiance = fn(d)
        exact = np.array([[np.sum(w * vis * radiance[:, c] * np.maximum(d @ nn, 0.0)) for c in range(3)]
                          for nn in normals])
        errs = {}
        for horizon in ("mirror", "none"):
            c = transfer @ probe_fit.sky_sh(fn, 48, horizon=horizon)
            pred = np.einsum("kc,dk->dc", c * sh.sh9_cosine_lobe()[:, None], sh.sh9_basis(normals))
            errs[horizon] = np.abs(pred - exact).mean() / np.abs(exact).mean()
        print(f"ground-plane PRT, sun {el}: mirrored {errs['mirror']:.3f}, plain {errs['none']:.3f}")
        assert errs["mirror"] < 0.055, (el, errs)                  # measured 2.7 / 4.2 / 3.7 %
        assert errs["none"] > 4.0 * errs["mirror"], (el, errs)     # plain: 12.7 / 22.6 / 23.5 %


def test_dilate_invalid_fills_from_valid_neighbours():
    field = np.zeros((4, 3, 3, 2))
    field[..., 0] = np.arange(4)[:, None, None]          # valid probes: a ramp along x
    valid = np.ones((4, 3, 3), bool)
    valid[1:3, :, :] = False                             # a thick wall through the middle
    field[1:3] = -99.0                                   # what a probe inside geometry reads
    out = probe_grid.dilate_invalid(field, valid)
    assert np.all(out > -1.0)                            # nothing of the inside is left
    np.testing.assert_allclose(out[0], field[0])         # valid probes untouched
    np.testing.assert_allclose(out[3], field[3])
    np.testing.assert_allclose(out[1, 1, 1, 0], 0.0)     # first pass: from the x = 0 face
    np.testing.assert_allclose(out[2, 1, 1, 0], 3.0)     # and from the x = 3 face
    none_valid = probe_grid.dilate_invalid(field, np.zeros((4, 3, 3), bool))
    np.testing.assert_allclose(none_valid, field)        # nothing to fill from: unchanged


def test_sun_transfer_with_the_mirrored_sun_fits_a_window_response():
    """A sun transfer built from a known response: a probe that gets u R(s) (u a fixed radiance SH)
    from a unit sun at s, R(s) = max(0, -s_y) above the horizon and 0 below it (a window facing -y
    over a ground). The transfer holds the L2 projection of R; fed E (Y(s) + Y(s')) (sun_sh's
    mirror) it gives the fit of R's even extension, a clamped cosine, against the step-ridden fit of
    the plain E Y(s): measured over random suns above the horizon."""
    rng = np.random.default_rng(12)
    d, w = sh.sh9_sphere_quadrature(96)
    response = np.maximum(-d[:, 1], 0.0) * (d[:, 2] > 0.0)
    u = rng.normal(size=9)
    transfer = np.outer(u, sh.sh9_basis(d).T @ (w * response))        # (9, 9): T[:, j] = u <R, Y_j>
    grid = make_grid(res=(2, 2, 2), transfer=np.zeros((2, 2, 2, 9, 9)))
    grid.sun_transfer = np.broadcast_to(transfer, (2, 2, 2, 9, 9)).copy()
    suns = rng.normal(size=(400, 3))
    suns[:, 2] = np.abs(suns[:, 2]) + 0.05
    suns /= np.linalg.norm(suns, axis=1, keepdims=True)
    err = {}
    for mirror in (True, False):
        got, want = [], []
        for s in suns:
            e = np.array([1.0, 0.5, 0.25])
            c = probe_grid.probe_sh(grid, np.zeros((9, 3)), probe_grid.sun_sh([s], [e], mirror=mirror))[0, 0, 0]
            got.append(c)
            want.append(np.outer(u, e) * max(-s[1], 0.0))
        got, want = np.array(got), np.array(want)
        err[mirror] = np.abs(got - want).mean() / np.abs(want).mean()
    print(f"window response through the sun transfer: mirrored {err[True]:.3f}, plain {err[False]:.3f}")
    assert err[True] < 0.2 and err[False] > 1.5 * err[True], err


def test_sun_sh_is_the_projected_delta_and_turns_with_a_moving_grid():
    rng = np.random.default_rng(4)
    s = np.array([0.3, -0.4, 0.8])
    s /= np.linalg.norm(s)
    e = np.array([2.0, 1.5, 1.0])
    np.testing.assert_allclose(probe_grid.sun_sh([s * 3.0], [e], mirror=False), np.outer(sh.sh9_basis(s), e))
    mirrored = s * np.array([1.0, 1.0, -1.0])
    np.testing.assert_allclose(probe_grid.sun_sh([s], [e]),
                               np.outer(sh.sh9_basis(s) + sh.sh9_basis(mirrored), e))
    assert np.all(probe_grid.sun_sh([], []) == 0.0)
    # a grid turned by R under a sun turned by R gives the turned SH of the grid at rest
    sun_t = rng.normal(size=(2, 2, 2, 9, 9)) * 0.3
    r = random_rotation(rng)
    m = np.eye(4)
    m[:3, :3] = r
    rest = make_grid(res=(2, 2, 2), transfer=np.zeros((2, 2, 2, 9, 9)))
    rest.sun_transfer = sun_t
    moved = make_grid(res=(2, 2, 2), transfer=np.zeros((2, 2, 2, 9, 9)), matrix_world=m)
    moved.sun_transfer = sun_t
    sun = probe_grid.sun_sh([s], [e], mirror=False)
    a = probe_grid.probe_sh(moved, np.zeros((9, 3)), sh.sh9_rotate(sun, r))
    b = sh.sh9_rotate(probe_grid.probe_sh(rest, np.zeros((9, 3)), sun)[0, 0, 0], r)
    np.testing.assert_allclose(a[0, 0, 0], b, atol=1e-10)


def test_probe_buffer_layout_is_what_probe_lib_reads():
    rng = np.random.default_rng(8)
    g_low = make_grid(res=(2, 3, 2), local=rng.normal(size=(2, 3, 2, 9, 3)))
    g_high = make_grid(res=(3, 2, 2), local=rng.normal(size=(3, 2, 2, 9, 3)))
    g_high.priority = 4
    g_high.column_heights = rng.uniform(-0.2, 0.2, (3, 2))
    sky = sky_coeffs(rng)
    probes = [probe_grid.probe_sh(g, sky) for g in (g_low, g_high)]
    buf = probe_grid.pack_probe_buffer([g_low, g_high], probes)
    assert buf.dtype == np.float32 and buf.shape[1] == 4 and buf[0, 0] == 2
    h = 1                                             # the high-priority grid comes first
    np.testing.assert_allclose(buf[h:h + 4], np.linalg.inv(g_high.matrix_world).T, atol=1e-7)
    nx, ny, nz, first = buf[h + 4]
    assert (nx, ny, nz) == g_high.resolution
    heights_row = int(buf[h + 5, 3])
    flat = buf[heights_row:heights_row + 2].ravel()[:6]
    np.testing.assert_allclose(flat, g_high.column_heights.T.ravel(), atol=1e-7)      # i + nx j
    i, j, k = 2, 1, 1
    row = int(first) + 9 * (i + 3 * (j + 2 * k))
    np.testing.assert_allclose(buf[row:row + 9, :3], probes[1][i, j, k], rtol=1e-6, atol=1e-6)
    assert int(buf[1 + probe_grid.PROBE_HEADER_VEC4 + 5, 3]) == -1                     # the flat grid
