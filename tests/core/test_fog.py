"""core.fog: the froxel fog's numpy model (issue 15), against the closed form of homogeneous fog."""
import numpy as np
import pytest

from core import fog


def _psnr(a, b, peak):
    mse = np.mean((np.asarray(a) - np.asarray(b)) ** 2)
    return float("inf") if mse == 0 else 10.0 * np.log10(peak * peak / mse)


@pytest.mark.parametrize("distribution", [0.0, 0.4, 1.0])
def test_slice_and_depth_are_inverse_everywhere(distribution):
    grid = fog.FroxelGrid(slices=64, near=0.5, far=100.0, distribution=distribution)
    b = grid.boundaries()
    assert b[0] == 0.0 and abs(b[-1] - 100.0) < 1e-9 and np.all(np.diff(b) > 0)
    rng = np.random.default_rng(1)
    s = np.concatenate([rng.uniform(0, 64, 2000), np.arange(65.0)])
    assert np.allclose(grid.slice_of_depth(grid.depth_of_slice(s)), s, atol=1e-7)
    d = rng.uniform(0, 100, 2000)
    assert np.allclose(grid.depth_of_slice(grid.slice_of_depth(d)), d, rtol=1e-9, atol=1e-9)
    if distribution == 1.0:        # Wronski's exponential slices: equal depth ratios past the first
        assert np.allclose(b[2:] / b[1:-1], (100.0 / 0.5) ** (1 / 64), rtol=1e-9)


def test_the_talks_grid_scales_with_the_resolution():
    assert (fog.FroxelGrid.for_resolution(1920, 1080).width, fog.FroxelGrid.for_resolution(1920, 1080).height) == (160, 90)
    g = fog.FroxelGrid.for_resolution(640, 360)
    assert (g.width, g.height, g.slices) == (54, 30, 64)
    with pytest.raises(ValueError):
        fog.FroxelGrid(near=10.0, far=5.0)


@pytest.mark.parametrize("sigma_t", [1e-4, 0.01, 0.05, 0.3])
def test_homogeneous_fog_under_a_sun_matches_the_closed_form(sigma_t):
    """The acceptance's oracle: in-scatter E p (sigma_s / sigma_t)(1 - exp(-sigma_t d)) and
    transmittance exp(-sigma_t d), exact at every slice boundary (the energy-conserving step) and
    >= 40 dB at random depths between them (the lookup's linear interpolation within a slice)."""
    grid = fog.FroxelGrid(slices=64, near=0.5, far=100.0)
    albedo, g = 0.9, 0.6
    sigma_s = albedo * sigma_t
    sun = np.array([3.0, 2.8, 2.5])
    cos = 0.7
    p = fog.phase_hg(cos, g)
    b = grid.boundaries()
    lengths = np.diff(b)
    st = np.full(grid.slices, sigma_t)
    ls = np.tile(sigma_s * p * sun, (grid.slices, 1))
    scatter, trans = fog.integrate(st, ls, lengths)
    ref_s, ref_t = fog.closed_form(sun, p, sigma_s, sigma_t, b)
    assert np.allclose(scatter, ref_s, rtol=1e-9, atol=1e-15) and np.allclose(trans, ref_t, rtol=1e-12)
    rng = np.random.default_rng(2)
    d = np.concatenate([rng.uniform(0, 100, 4000), rng.uniform(0, 5, 1000)])
    surface = rng.uniform(0, 1, (len(d), 3))
    got = fog.apply(surface, d, grid, scatter, trans)
    cs, ct = fog.closed_form(sun, p, sigma_s, sigma_t, d)
    want = surface * ct[:, None] + cs
    db = _psnr(got, want, max(float(want.max()), 1e-12))
    print(f"sigma_t {sigma_t}: {db:.1f} dB")
    assert db >= 40.0, db


def test_phase_function_integrates_to_one():
    mu = np.linspace(-1, 1, 200001)
    for g in (-0.5, 0.0, 0.3, 0.8):
        integral = 2 * np.pi * np.trapezoid(fog.phase_hg(mu, g), mu)
        assert abs(integral - 1.0) < 1e-4, (g, integral)


def test_height_fog_and_bad_input():
    z = np.array([-50.0, 0.0, 10.0, 100.0, np.nan, np.inf])
    s = fog.height_fog_extinction(z, 0.02, 0.05, 0.0)
    assert np.allclose(s[:4], [0.02, 0.02, 0.02 * np.exp(-0.5), 0.02 * np.exp(-5.0)])
    assert np.all(np.isfinite(s)) and np.all(s >= 0)
    for bad in (-1.0, np.nan, np.inf):
        assert np.all(fog.height_fog_extinction(z, bad, 0.05) == 0.0)
    # a huge or zero density and NaN lighting integrate to finite values
    sc, tr = fog.integrate(np.array([0.0, 1e6, np.nan]), np.array([[1, 1, 1], [np.nan, 1, 1], [1, 1, 1.0]]),
                           np.array([1.0, 1.0, 1.0]))
    assert np.all(np.isfinite(sc)) and np.all(np.isfinite(tr)) and tr[-1] == 0.0


def test_height_fog_optical_depth_is_the_integral_along_the_segment():
    """The exact optical depth (a local lamp's light dimmed on its way to a froxel) against a dense
    midpoint quadrature of height_fog_extinction, at random segments: level, steep, crossing the base."""
    rng = np.random.default_rng(3)
    n = 400
    p0 = rng.uniform([-50, -50, -10], [50, 50, 60], (n, 3))
    p1 = p0 + rng.normal(0.0, 25.0, (n, 3))
    p1[:50, 2] = p0[:50, 2]
    p1[50:100, 2] = p0[50:100, 2] + rng.uniform(-1e-7, 1e-7, 50)
    density, falloff, base = rng.uniform(0, 0.08, n), rng.uniform(0, 0.3, n), rng.uniform(-5, 20, n)
    t = (np.arange(20000) + 0.5) / 20000
    for k in range(n):
        pts = p0[k] + t[:, None] * (p1[k] - p0[k])
        want = fog.height_fog_extinction(pts[:, 2], density[k], falloff[k], base[k]).mean() * np.linalg.norm(p1[k] - p0[k])
        got = fog.height_fog_optical_depth(p0[k], p1[k], density[k], falloff[k], base[k])
        assert abs(got - want) <= 1e-6 + 1e-5 * want, (k, got, want)
    # vectorised, and bad inputs read as no fog (finite, >= 0)
    v = fog.height_fog_optical_depth(p0, p1, 0.02, 0.1, 3.0)
    assert v.shape == (n,) and np.all(v >= 0)
    for bad in (-1.0, np.nan, np.inf):
        assert np.all(fog.height_fog_optical_depth(p0, p1, bad, 0.1) == 0.0)
    assert np.all(np.isfinite(fog.height_fog_optical_depth(p0, p1, 0.02, np.nan, np.inf)))


def test_fog_params_from_weather_old_files_and_bad_values():
    """A weather file from before the near-fog rows loads with no fog; NaN, negative and huge
    values are sanitised into the rows' ranges."""
    from core.weather_file import parse_weather
    old = parse_weather("FIRMAMENT_WEATHER\t1\nNAME\tOld\nTIME_OF_DAY\tINTERPOLATION\t0\n"
                        "VOLLIGHT_FARFOG_EXTINCTION\tLINEAR\t5\n")
    params = old.values(10.0)
    assert params["VOLLIGHT_FOG_DENSITY"] == 0.0
    assert not fog.FogParams.from_weather(params).on
    p = fog.FogParams.from_weather({"VOLLIGHT_FOG_DENSITY": float("nan"), "VOLLIGHT_FOG_HEIGHT_FALLOFF": -3.0,
                                    "VOLLIGHT_FOG_ANISOTROPY": 7.0, "VOLLIGHT_FOG_BASE_HEIGHT": float("inf")})
    assert (p.density, p.falloff, p.anisotropy, p.base_height) == (0.0, 0.0, 0.9, 0.0)
    assert fog.FogParams.from_weather({"VOLLIGHT_FOG_DENSITY": 50.0}).density == 1.0
    assert fog.FogParams.from_weather(None) == fog.FogParams()


def test_fog_noise_drifts_with_the_wind_and_keeps_the_mean():
    """core.fog.noise_factor: the density's noise is the clouds' tileable noise at (p - W) / size, so the
    field blown by the wind offset W is the still field moved by W (a pure function of the frame); its
    mean over space stays ~1 (the weather's density keeps its meaning), it is never negative, and
    amount 0 or an old file without the rows is no noise."""
    from core import cloud_noise
    noise = cloud_noise.load_cloud_noise()
    rng = np.random.default_rng(4)
    p = rng.uniform(-500, 500, (20000, 3))
    still = fog.FogParams(density=0.02, falloff=0.0, noise_amount=0.8, noise_size=25.0)
    blown = fog.FogParams(density=0.02, falloff=0.0, noise_amount=0.8, noise_size=25.0, wind=(1234.5, -77.25))
    a = fog.noise_factor(p, still, noise)
    b = fog.noise_factor(p + np.array([1234.5, -77.25, 0.0]), blown, noise)
    np.testing.assert_allclose(a, b, atol=1e-9)
    assert abs(a.mean() - 1.0) < 0.03 and a.min() >= 0.0 and a.std() > 0.25
    # tileable: one noise size along each axis repeats it
    np.testing.assert_allclose(fog.noise_factor(p + np.array([25.0, 0, 0]), still, noise), a, atol=1e-9)
    np.testing.assert_allclose(fog.fog_extinction(p, still, noise), 0.02 * a, rtol=1e-12)
    assert np.all(fog.noise_factor(p, fog.FogParams(density=0.02), noise) == 1.0)
    old = fog.FogParams.from_weather({"VOLLIGHT_FOG_DENSITY": 0.01})
    assert old.noise_amount == 0.0 and old.wind == (0.0, 0.0)
    new = fog.FogParams.from_weather({"VOLLIGHT_FOG_NOISE": 0.5, "VOLLIGHT_FOG_NOISE_SIZE": float("nan")},
                                     wind_offset=(3.0, float("inf")))
    assert new.noise_amount == 0.5 and new.noise_size == 30.0 and new.wind == (3.0, 0.0)


def _box(centre, half, rot_z=0.0, **kw):
    c, s = np.cos(rot_z), np.sin(rot_z)
    m = np.eye(4)
    m[:3, :3] = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]]) @ np.diag(half)
    m[:3, 3] = centre
    return fog.FogVolume(matrix_world=m, **kw)


def test_fog_volumes_pack_media_and_fade():
    """A rotated box: its density inside, none outside, the linear fade over the last `fade` of the
    half extent; two overlapping boxes add; the anisotropy is the sigma_s-weighted mean; bad boxes
    (zero or NaN scale, no density) are left out and bad values clamped, never raised."""
    a = _box((1.0, 2.0, 3.0), (4.0, 2.0, 1.0), rot_z=0.7, density=0.2, colour=(1.0, 0.5, 0.25), fade=0.25,
             anisotropy=0.5)
    packed, bad = fog.pack_volumes([a])
    assert packed.shape == (1, 5, 4) and bad == 0
    m = np.asarray(a.matrix_world)
    rng = np.random.default_rng(4)
    q = rng.uniform(-1.3, 1.3, (4000, 3))
    p = q @ m[:3, :3].T + m[:3, 3]
    st, ss, g = fog.volume_media(p, packed)
    k = np.abs(q).max(-1)
    want = np.where(k < 1.0, 0.2 * np.clip((1.0 - k) / 0.25, 0.0, 1.0), 0.0)
    np.testing.assert_allclose(st, want, atol=2e-6)
    np.testing.assert_allclose(ss, want[:, None] * [1.0, 0.5, 0.25], atol=2e-6)
    assert np.all(g[want > 0] == pytest.approx(0.5, abs=1e-6)) and np.all(g[want == 0] == 0.0)
    b = _box((1.0, 2.0, 3.0), (1.0, 1.0, 1.0), density=0.6, colour=(1.0, 1.0, 1.0), fade=0.0, anisotropy=-0.5)
    packed2, _ = fog.pack_volumes([a, b])
    st2, _, g2 = fog.volume_media(np.array([[1.0, 2.0, 3.0]]), packed2)
    assert st2[0] == pytest.approx(0.8, rel=1e-6)
    w_a, w_b = 0.2 * (1.75 / 3), 0.6
    assert g2[0] == pytest.approx((0.5 * w_a - 0.5 * w_b) / (w_a + w_b), rel=1e-5)
    zero = _box((0, 0, 0), (1.0, 0.0, 1.0))
    nan = _box((0, 0, 0), (np.nan, 1.0, 1.0))
    empty = _box((0, 0, 0), (1.0, 1.0, 1.0), density=0.0)
    wild = _box((0, 0, 0), (1.0, 1.0, 1.0), density=np.inf, colour=(2.0, -1.0, np.nan), fade=7.0, anisotropy=3.0)
    packed3, bad3 = fog.pack_volumes([zero, nan, empty, wild])
    assert bad3 == 2 and packed3.shape == (1, 5, 4)
    assert packed3[0, 3].tolist() == [1.0, 0.0, 1.0, fog.MAX_VOLUME_DENSITY]     # NaN colour: white
    assert np.all(np.isfinite(packed3)) and packed3[0, 4, 0] == 1.0 and packed3[0, 4, 1] == pytest.approx(0.9)
    assert fog.volume_media(np.zeros((2, 3)), np.zeros((0, 5, 4)))[0].tolist() == [0.0, 0.0]
    assert len(fog.pack_volumes([_box((0, 0, 0), (1, 1, 1))] * (fog.MAX_VOLUMES + 5))[0]) == fog.MAX_VOLUMES


def test_fog_volume_optical_depth_is_the_integral_along_the_ray():
    """volume_optical_depth against a fine quadrature of the boxes' density along random rays, finite
    and infinite, starting inside and outside a rotated, mirrored box (fade 0: exact) and a faded one
    (its 8-point midpoint rule: within 3 % of the optical depth)."""
    a = _box((0.5, -1.0, 2.0), (3.0, 1.5, 2.0), rot_z=0.4, density=0.3, fade=0.0)
    m = np.asarray(a.matrix_world).copy()
    m[:3, 0] *= -1.0                                   # mirrored: negative scale is a box too
    a = fog.FogVolume(matrix_world=m, density=0.3, fade=0.0)
    for faded in (False, True):
        _optical_depths(fog.FogVolume(matrix_world=m, density=0.3, fade=0.4) if faded else a, faded)


def _optical_depths(a, faded):
    packed, _ = fog.pack_volumes([a])
    rng = np.random.default_rng(9)
    o = rng.uniform(-6.0, 6.0, (200, 3)) + [0.5, -1.0, 2.0]
    d = rng.normal(size=(200, 3))
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    length = np.where(rng.uniform(size=200) < 0.5, rng.uniform(0.5, 12.0, 200), np.inf)
    got = fog.volume_optical_depth(o, d, length, packed)
    t = (np.arange(40000) + 0.5) / 40000 * 30.0
    for k in range(200):
        ln = min(length[k], 30.0)
        pts = o[k] + np.minimum(t, ln)[:, None] * d[k]
        st, _, _ = fog.volume_media(pts, packed)
        want = np.sum(np.where(t < ln, st, 0.0)) * (30.0 / 40000)
        assert got[k] == pytest.approx(want, abs=3e-3 + (0.03 * want if faded else 0.0)), k
    assert np.all(got >= 0.0) and got.max() > 0.5


def test_froxel_jitter_and_history_weights():
    """The jitter covers the froxel evenly (its running mean -> the centre, every octant visited),
    frame 0 is the centre; the history weighs in only while the camera moves over a valid history."""
    j = np.array([fog.froxel_jitter(n) for n in range(1, 257)])
    assert fog.froxel_jitter(0) == (0.0, 0.0, 0.0)
    assert np.all(j >= -0.5) and np.all(j < 0.5)
    assert np.abs(j.mean(0)).max() < 0.01
    octants = {tuple(x) for x in (j[:8] > 0).astype(int)}
    assert len(octants) >= 6
    assert fog.history_alpha(False) == 1.0 and fog.history_alpha(True, valid=False) == 1.0
    assert fog.history_alpha(True) == fog.HISTORY_MOVING_ALPHA < 1.0
