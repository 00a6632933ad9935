"""The clouds (core.cloud_noise, core.clouds, core.cloud_etm): the shipped noise is what the generator
makes and tiles; the density follows the weather continuously and sanely; the marcher matches the
closed-form single scattering of a constant-density slab; the ETM reproduces the exact light
transmittance through a test cloud. Measured values sit next to the assertions."""
import math
import os

import numpy as np
import pytest

from core import cloud_etm, cloud_noise, clouds

DATA_FILE = cloud_noise.default_path()


@pytest.fixture(scope="module")
def noise():
    return cloud_noise.load_cloud_noise()


# ------------------------------------------------------------------------------------------------
# noise texture
# ------------------------------------------------------------------------------------------------

def test_shipped_noise_is_a_bit_exact_regeneration(noise):
    fresh = cloud_noise.generate()                       # ~0.3 s
    assert fresh.dtype == np.float32 and fresh.shape == (32, 32, 32, 3)
    assert np.array_equal(fresh.view(np.uint32), noise.view(np.uint32))
    assert os.path.getsize(DATA_FILE) < 2 * 1024 * 1024


def test_noise_functions_are_periodic_on_the_unit_tile():
    rng = np.random.default_rng(3)
    p = rng.random((500, 3))
    base = cloud_noise.channels_at(p)
    for axis in range(3):
        shifted = p.copy()
        shifted[:, axis] += 1.0
        for a, b in zip(base, cloud_noise.channels_at(shifted)):
            np.testing.assert_allclose(a, b, atol=1e-12)


def test_noise_texture_wraps_across_opposite_faces(noise):
    """The step from the last texel to the first (across the tile's boundary) is like any other
    neighbour step: no seam on any axis or channel."""
    for axis in range(3):
        tex = np.moveaxis(noise, axis, 0).astype(np.float64)
        interior = np.abs(np.diff(tex, axis=0))
        wrap = np.abs(tex[0] - tex[-1])
        for c in range(3):
            assert wrap[..., c].max() <= interior[..., c].max()
            assert wrap[..., c].mean() <= 1.5 * interior[..., c].mean(), (axis, c)


def test_noise_channels_span_the_unit_range(noise):
    assert noise.min() == 0.0 and noise.max() == 1.0
    for c in range(3):
        assert 0.4 < noise[..., c].mean() < 0.6 and noise[..., c].std() > 0.1   # measured 0.50-0.58, 0.14


def test_load_cloud_noise_errors_name_the_file(tmp_path):
    missing = tmp_path / "nope.exr"
    with pytest.raises(cloud_noise.CloudNoiseError, match="nope.exr.*missing"):
        cloud_noise.load_cloud_noise(missing)
    damaged = tmp_path / "damaged.exr"
    damaged.write_bytes(open(DATA_FILE, "rb").read()[:2000])
    with pytest.raises(cloud_noise.CloudNoiseError, match="damaged.exr.*damaged"):
        cloud_noise.load_cloud_noise(damaged)
    from core import exr
    wrong = tmp_path / "wrong.exr"
    exr.write_rgb(str(wrong), np.zeros((5, 4, 3)))
    with pytest.raises(cloud_noise.CloudNoiseError, match="wrong.exr.*not a cloud noise"):
        cloud_noise.load_cloud_noise(wrong)
    assert issubclass(cloud_noise.CloudNoiseError, ValueError)


# ------------------------------------------------------------------------------------------------
# sampling: GLSL sampler3D, LINEAR, REPEAT
# ------------------------------------------------------------------------------------------------

def test_sample_noise_hits_texel_centres_and_wraps(noise):
    n = noise.shape[0]
    idx = np.array([[0, 0, 0], [5, 17, 31], [31, 31, 31], [12, 3, 8]])     # (x, y, z)
    uvw = (idx + 0.5) / n
    got = clouds.sample_noise(noise, uvw)
    np.testing.assert_array_equal(got, noise[idx[:, 2], idx[:, 1], idx[:, 0]].astype(np.float64))
    np.testing.assert_allclose(clouds.sample_noise(noise, uvw + np.array([3.0, -2.0, 1.0])), got, atol=1e-12)
    # u = 0 lies halfway between texel N-1 and texel 0 (REPEAT)
    edge = clouds.sample_noise(noise, np.array([[0.0, 0.5 / n, 0.5 / n]]))[0]
    np.testing.assert_allclose(edge, 0.5 * (noise[0, 0, 0] + noise[0, 0, n - 1]), atol=1e-7)


def test_sample_noise_is_trilinear(noise):
    n = noise.shape[0]
    uvw = np.array([(3 + 0.5 + 0.25) / n, (7 + 0.5 + 0.5) / n, (30 + 0.5 + 0.75) / n])
    x0, y0, z0, fx, fy, fz = 3, 7, 30, 0.25, 0.5, 0.75
    want = 0.0
    for dz in (0, 1):
        for dy in (0, 1):
            for dx in (0, 1):
                w = (fx if dx else 1 - fx) * (fy if dy else 1 - fy) * (fz if dz else 1 - fz)
                want = want + w * noise[(z0 + dz) % n, (y0 + dy) % n, (x0 + dx) % n].astype(np.float64)
    np.testing.assert_allclose(clouds.sample_noise(noise, uvw), want, atol=1e-12)


# ------------------------------------------------------------------------------------------------
# parameters and density
# ------------------------------------------------------------------------------------------------

def test_params_from_weather_sanitise_without_exceptions():
    p = clouds.CloudParams.from_weather({'CLOUD_COVERAGE': 2.0, 'CLOUD_DENSITY': -1.0,
                                         'CLOUD_ALTITUDE_MIN': 5000.0, 'CLOUD_ALTITUDE_MAX': 2000.0},
                                        wind_offset=(float('nan'), 3.0), seed=7)
    assert p.coverage == 1.0 and p.density == 0.0 and p.empty
    assert (p.base, p.top) == (2000.0, 5000.0) and p.wind_offset == (0.0, 3.0) and p.seed == 7
    q = clouds.CloudParams.from_weather({'CLOUD_COVERAGE': float('nan'), 'CLOUD_DENSITY': float('inf'),
                                         'CLOUD_ALTITUDE_MIN': None, 'CLOUD_ALTITUDE_MAX': "x"})
    assert (q.coverage, q.density, q.altitude_min, q.altitude_max) == (0.3, 0.5, 1500.0, 4000.0)
    assert clouds.CloudParams.from_weather({}) == clouds.CloudParams()
    assert clouds.CloudParams.from_weather(None).coverage == 0.3
    assert clouds.CloudParams.from_weather({'CLOUD_COVERAGE': -0.5}).coverage == 0.0
    assert clouds.CloudParams().extinction_max == pytest.approx(0.05)       # 0.5 x 0.1 /m


def _points(n=4000, seed=0, radius=15000.0, z=(1500.0, 4000.0)):
    rng = np.random.default_rng(seed)
    return np.stack([rng.uniform(-radius, radius, n), rng.uniform(-radius, radius, n), rng.uniform(*z, n)], -1)


def test_density_stays_in_the_layer_and_the_radius(noise):
    par = clouds.CloudParams(coverage=0.9, density=0.5, radius=10000.0)
    p = _points(radius=12000.0, z=(0.0, 6000.0))
    d = clouds.cloud_density(p, par, noise)
    r = np.hypot(p[:, 0], p[:, 1])
    assert np.all(np.isfinite(d)) and d.min() >= 0.0 and d.max() <= par.extinction_max
    assert np.all(d[(p[:, 2] <= 1500.0) | (p[:, 2] >= 4000.0) | (r >= 10000.0)] == 0.0)
    assert (d > 0).mean() > 0.05                # measured 0.12 (the layer and disc are 23 % of the box)
    # faces of the layer: exactly zero whatever the coverage
    face = p.copy()
    face[:, 2] = 1500.0 + 1e-6
    assert clouds.cloud_density(face, par, noise).max() == 0.0


def test_crossed_altitudes_swap_and_zero_thickness_is_empty(noise):
    p = _points(n=500)
    a = clouds.cloud_density(p, clouds.CloudParams(altitude_min=1500.0, altitude_max=4000.0), noise)
    b = clouds.cloud_density(p, clouds.CloudParams(altitude_min=4000.0, altitude_max=1500.0), noise)
    np.testing.assert_array_equal(a, b)
    z = clouds.cloud_density(p, clouds.CloudParams(altitude_min=2000.0, altitude_max=2000.0), noise)
    assert np.all(z == 0.0)
    assert np.all(clouds.cloud_density(p, clouds.CloudParams(coverage=0.0), noise) == 0.0)


def test_density_is_continuous_in_coverage(noise):
    """A weather transition sweeps coverage: the density never pops. Steps of 1e-3 in coverage move
    the density by at most sigma_max x (max table slope) x 1e-3 / EDGE, and halving the step halves
    the largest jump."""
    p = _points(n=3000, seed=5)
    slope = np.max(np.abs(np.diff(clouds.COVERAGE_THRESHOLDS))) / 0.1
    jumps = {}
    for step in (1e-3, 5e-4):
        cov = np.arange(0.0, 1.0 + 1e-12, step)
        prev, worst = None, 0.0
        for c in cov:
            d = clouds.cloud_density(p, clouds.CloudParams(coverage=float(c)), noise)
            if prev is not None:
                worst = max(worst, float(np.abs(d - prev).max()))
            prev = d
        jumps[step] = worst
        assert worst <= 0.05 * slope * step / clouds.EDGE * 1.0001
    assert jumps[5e-4] <= 0.6 * jumps[1e-3]


def test_coverage_reads_as_the_fraction_covered(noise):
    """Coverage is the cloud fraction: of vertical columns through the default layer, a fraction
    ~coverage has T < 1/2 (COVERAGE_THRESHOLDS re-measured on other random columns, between the
    table's nodes too)."""
    rng = np.random.default_rng(11)
    n, k = 1200, 48
    r = 12000.0 * np.sqrt(rng.random(n))
    a = 2.0 * np.pi * rng.random(n)
    z = 1500.0 + (np.arange(k) + 0.5) / k * 2500.0
    p = np.concatenate([np.repeat(np.stack([r * np.cos(a), r * np.sin(a)], -1), k, 0), np.tile(z, n)[:, None]], 1)
    for c in (0.15, 0.2, 0.45, 0.5, 0.8):
        tau = clouds.cloud_density(p, clouds.CloudParams(coverage=c), noise).reshape(n, k).sum(1) * (2500.0 / k)
        frac = (tau > np.log(2.0)).mean()
        assert abs(frac - c) < 0.06, (c, frac)


def test_wind_and_seed_offset_each_octave(noise):
    calm = clouds.CloudParams()
    windy = clouds.CloudParams(wind_offset=(300.0, -120.0))
    scale, off0 = clouds.octave_uniforms(calm)
    _, off1 = clouds.octave_uniforms(windy)
    for i, o in enumerate(clouds.OCTAVES):
        want = (off0[i] - np.array([300.0, -120.0, 0.0]) * o.wind_factor / o.tile_m) % 1.0
        np.testing.assert_allclose(off1[i], want, atol=1e-12)
        assert scale[i] == 1.0 / o.tile_m
    assert clouds.OCTAVES[0].wind_factor == 1.0        # the dominant speed is the wind's own
    # the rough shape (octave 0) drifts with the wind: p + W in the windy field has octave 0's value at p
    p = _points(n=50)
    shifted = p + np.array([300.0, -120.0, 0.0])
    o = clouds.OCTAVES[0]
    a = clouds.sample_noise(noise, p * scale[0] + off0[0])[:, o.channel]
    b = clouds.sample_noise(noise, shifted * scale[0] + off1[0])[:, o.channel]
    np.testing.assert_allclose(a, b, atol=1e-9)
    d0 = clouds.cloud_density(p, calm, noise)
    d1 = clouds.cloud_density(p, clouds.CloudParams(seed=1), noise)
    assert not np.array_equal(d0, d1)


# ------------------------------------------------------------------------------------------------
# lighting
# ------------------------------------------------------------------------------------------------

def test_expint_e2_matches_quadrature():
    x = np.array([0.0, 1e-4, 0.01, 0.3, 0.999, 1.0, 1.001, 2.5, 7.0, 30.0])
    mu = (np.arange(200000) + 0.5) / 200000      # E2(x) = int_0^1 exp(-x / mu) d mu
    for xi, got in zip(x, clouds.expint_e2(x)):
        want = float(np.exp(-xi / mu).mean())
        assert got == pytest.approx(want, rel=1e-4, abs=1e-9), xi


def _slab(sigma, z0, z1):
    def ext(p):
        z = np.asarray(p)[..., 2]
        return np.where((z > z0) & (z < z1), sigma, 0.0)
    return clouds.DensityField(ext, np.array([-1e5, -1e5, z0]), np.array([1e5, 1e5, z1]), z1, z0)


def test_marcher_matches_the_closed_form_slab():
    """A constant-density slab (sigma 0.004 /m, 1000 m thick) lit by the sun at 50 degrees, seen from
    below at several angles: L = E p sigma exp(-sigma H / mu_s) (1 - exp(-sigma L_v k)) / (sigma k),
    k = 1 - mu_v / mu_s, T = exp(-sigma H / mu_v)."""
    sigma, z0, z1 = 0.004, 1000.0, 2000.0
    field = _slab(sigma, z0, z1)
    el = math.radians(50.0)
    sun = np.array([math.cos(el), 0.0, math.sin(el)])
    ang = np.radians([0.0, 20.0, 45.0, 60.0])
    dirs = np.stack([np.sin(ang) * 0.3, -np.sin(ang) * 0.95, np.cos(ang)], -1)
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    origins = np.zeros_like(dirs)
    g = 0.6
    light = clouds.CloudLighting.single(g)
    H, mu_s, mu_v = z1 - z0, sun[2], dirs[:, 2]
    k = 1.0 - mu_v / mu_s
    E = np.array([2.0, 1.0, 0.5])
    want = (clouds.phase_hg(dirs @ sun, g) * sigma * math.exp(-sigma * H / mu_s)
            * (1.0 - np.exp(-sigma * H / mu_v * k)) / (sigma * k))[:, None] * E
    for shadow in ("exact", "etm"):
        etms = [cloud_etm.build_etm(None, None, sun, 8, field=field, samples=256)] if shadow == "etm" else None
        L, T = clouds.march_clouds(origins, dirs, None, None, [sun], [E], field=field, lighting=light,
                                   shadow=shadow, etms=etms, steps=256, shadow_steps=16)
        np.testing.assert_allclose(T, np.exp(-sigma * H / mu_v), rtol=1e-12)
        np.testing.assert_allclose(L, want, rtol=2e-4)        # measured 4e-6 (exact), 7e-5 (etm)


def test_ambient_of_a_slab_is_the_e2_integral():
    """With only the sky (radiance 1 above) a thin sample layer at the base of a deep slab receives
    sky E2(sigma h) / 2 per unit scattering: the marcher's ambient against the formula."""
    sigma, z0, z1 = 0.01, 1000.0, 1500.0
    field = _slab(sigma, z0, z1)
    L, T = clouds.march_clouds(np.zeros((1, 3)), np.array([[0.0, 0.0, 1.0]]), None, None, np.zeros((0, 3)),
                               np.zeros((0, 3)), sky_above=(1.0, 1.0, 1.0), field=field, steps=2000)
    h = np.linspace(0.0, 500.0, 200001)
    integrand = np.exp(-sigma * h) * sigma * 0.5 * clouds.expint_e2(sigma * (500.0 - h))
    want = float(np.sum((integrand[1:] + integrand[:-1]) * 0.5 * np.diff(h)))
    assert L[0, 0] == pytest.approx(want, rel=1e-3)
    assert T[0] == pytest.approx(math.exp(-5.0))


def test_dual_lobe_gives_a_silver_lining(noise):
    par = clouds.CloudParams(coverage=0.6, radius=4000.0, altitude_min=1500.0, altitude_max=2500.0)
    sun = np.array([0.0, 0.6, 0.8])
    towards = np.array([[0.0, 0.6, 0.8]])
    away = np.array([[0.0, -0.6, 0.8]])
    etm = cloud_etm.build_etm(par, noise, sun, 48, samples=96)
    Lt, Tt = clouds.march_clouds(np.zeros((1, 3)), towards, par, noise, [sun], [[1.0, 1.0, 1.0]], etms=[etm], steps=64)
    La, Ta = clouds.march_clouds(np.zeros((1, 3)), away, par, noise, [sun], [[1.0, 1.0, 1.0]], etms=[etm], steps=64)
    p = clouds.CloudLighting().phase
    assert clouds.phase_lobes(1.0, p) > 10 * clouds.phase_lobes(-1.0, p) > 0
    assert 0.0 <= Tt[0] <= 1.0 and 0.0 <= Ta[0] <= 1.0
    assert np.all(Lt >= 0) and np.all(La >= 0)


# ------------------------------------------------------------------------------------------------
# ETM
# ------------------------------------------------------------------------------------------------

ETM_PARAMS = clouds.CloudParams(coverage=0.8, density=0.5, altitude_min=1500.0, altitude_max=3000.0, radius=3000.0)


def _etm_errors(noise, elevation_deg, size=96, depths=32, fine=384):
    """|T_etm - T_exact| at `depths` depths on every texel-centre ray (T_exact: a `fine`-step march of
    the same ray), for the rays that meet cloud."""
    field = clouds.layer_field(ETM_PARAMS, noise)
    el = math.radians(elevation_deg)
    ld = np.array([0.6 * math.cos(el), 0.8 * math.cos(el), math.sin(el)])
    etm = cloud_etm.build_etm(ETM_PARAMS, noise, ld, size, samples=256)
    c = (np.arange(size) + 0.5) / size
    (x0, x1), (y0, y1) = etm.x_range, etm.y_range
    xx, yy = np.meshgrid(x0 + c * (x1 - x0), y0 + c * (y1 - y0))
    starts = np.stack([xx, yy, np.full_like(xx, etm.top)], -1).reshape(-1, 3)
    ti, to = clouds.ray_box(starts, np.broadcast_to(-etm.light_dir, starts.shape), field.box_min, field.box_max)
    ti = np.maximum(ti, 0.0)
    ds = np.maximum(to - ti, 0.0) / fine
    cum = np.zeros((len(starts), fine + 1))
    for k in range(fine):
        cum[:, k + 1] = cum[:, k] + field.extinction(starts - etm.light_dir * (ti + (k + 0.5) * ds)[:, None]) * ds
    cols = ((np.arange(depths) + 0.5) / depths * fine).astype(int)
    err = np.empty((len(starts), depths))
    for q, kk in enumerate(cols):
        pts = starts - etm.light_dir * (ti + kk * ds)[:, None]
        err[:, q] = np.abs(cloud_etm.etm_transmittance(etm, pts) - np.exp(-cum[:, kk]))
    through = cum[:, -1] > cloud_etm.TAU_START
    below = starts - etm.light_dir * (to + 10.0)[:, None]          # just under the layer: the ground shadow
    ground_err = np.abs(cloud_etm.ground_shadow(etm, below) - np.exp(-cum[:, -1]))
    return err[through], ground_err, etm


@pytest.fixture(scope="module")
def etm_60(noise):
    return _etm_errors(noise, 60.0)


def test_etm_mean_error(etm_60):
    err, ground, etm = etm_60
    assert len(err) >= 4096                          # measured 5256 of 9216 texel rays meet cloud
    assert err.mean() <= 0.01                        # measured 0.0030
    # the ground reads the curve's fixed end: only the ETM's own 256-sample march differs from the
    # reference's finer one (measured max 0.011, mean 0.0011)
    assert ground.max() <= 0.02 and ground.mean() <= 0.002
    rgba, rg = etm.coeffs, etm.start_end
    assert rgba.dtype == np.float32 and rgba.shape == (96, 96, 4) and rg.shape == (96, 96, 2)


def test_etm_per_ray_maximum(etm_60):
    """The issue's bound, at a 60-degree sun: the 95th percentile of each ray's largest transmittance
    error <= 0.05 (measured 0.046; 0.064 with one span per ray, before the per-ray search of start and
    end). Lower suns are harder for four terms (measured 0.073 at 30 degrees, 0.108 at 15, 128^2:
    docs/clouds.md)."""
    err, _, _ = etm_60
    assert np.percentile(err.max(1), 95) <= 0.05


def test_etm_span_search_keeps_the_ground(noise):
    """The per-ray search of the curve's span does pick other spans, and every candidate ends at the
    ray's whole optical depth, so the ground shadow reads the same with the search on or off."""
    field = clouds.layer_field(ETM_PARAMS, noise)
    ld = np.array([0.3, 0.4, math.sqrt(0.75)])
    full = cloud_etm.build_etm(ETM_PARAMS, noise, ld, 32, samples=128, field=field)
    saved = cloud_etm.SEARCH_ABOVE
    try:
        cloud_etm.SEARCH_ABOVE = math.inf
        single = cloud_etm.build_etm(ETM_PARAMS, noise, ld, 32, samples=128, field=field)
    finally:
        cloud_etm.SEARCH_ABOVE = saved
    changed = np.any(full.start_end != single.start_end, -1) | np.any(full.coeffs != single.coeffs, -1)
    assert changed.sum() >= 10                      # the search did pick other spans somewhere
    # the ground (the curves' fixed end) reads the same whichever span was kept
    gs = cloud_etm.ground_shadow_map(full, (0.0, 0.0), 2500.0, 48)
    gs1 = cloud_etm.ground_shadow_map(single, (0.0, 0.0), 2500.0, 48)
    assert np.abs(gs - gs1).max() <= 1e-5
