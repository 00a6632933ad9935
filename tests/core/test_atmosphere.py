"""Tests for core.atmosphere, the spectral reference atmosphere.

Its data against Blender's four-wavelength constants and the CIE tables; optical depths against the
analytic exponential atmosphere and Chapman's function; the ray-march integrator against brute force;
single scattering against a direct altitude quadrature; multiple scattering against an independent
plane-parallel Monte Carlo of the same column and an energy balance; orders, symmetry about the
sun's plane and the physical sanity of the sky (blue zenith, red sunset, luminances, twilight).
All on quality='test' (coarse grids, a few seconds per precomputation)."""
import math

import numpy as np
import pytest

from core import atmosphere as A

R = A.EARTH_RADIUS_KM


def dirs(el_deg, az_deg):
    """Unit vectors for elevations/azimuths (degrees) in the observer frame (+Z up, azimuth 0 = +Y = the sun)."""
    el, az = np.broadcast_arrays(np.radians(np.asarray(el_deg, float)), np.radians(np.asarray(az_deg, float)))
    return np.stack([np.sin(az) * np.cos(el), np.cos(az) * np.cos(el), np.sin(el)], -1).reshape(-1, 3)


def hemisphere(upper, n_mu=12, n_phi=24, mu_min=0.0):
    """Quadrature over a hemisphere (or its cap |mu| > mu_min): directions (N, 3) and weights |mu| d(omega)."""
    x, w = np.polynomial.legendre.leggauss(n_mu)
    mu, wmu = mu_min + (1.0 - mu_min) * 0.5 * (x + 1.0), (1.0 - mu_min) * 0.5 * w
    if not upper:
        mu = -mu
    phi = (np.arange(n_phi) + 0.5) * 2.0 * np.pi / n_phi
    M, P = np.meshgrid(mu, phi, indexing="ij")
    W = (wmu * np.abs(mu))[:, None] * np.full(n_phi, 2.0 * np.pi / n_phi)[None, :]
    s = np.sqrt(1.0 - M * M)
    return np.stack([s * np.sin(P), s * np.cos(P), M], -1).reshape(-1, 3), W.ravel()


@pytest.fixture(scope="module")
def atm():
    return A.Atmosphere(quality="test")


@pytest.fixture(scope="module")
def black():
    """Blender's atmosphere over a black ground."""
    return A.Atmosphere(A.AtmosphereParams(ground_albedo=0.0), quality="test")


@pytest.fixture(scope="module")
def clean_black():
    """Air only (no aerosol, no ozone: no absorption) over a black ground."""
    return A.Atmosphere(A.AtmosphereParams(aerosol_density=0.0, ozone_density=0.0, ground_albedo=0.0),
                        orders=8, quality="test")


# --- spectral data --------------------------------------------------------------------------------


def test_spectral_sampling_and_colour_matching():
    lam = A.WAVELENGTHS_NM
    assert len(lam) >= 16 and lam[0] <= 400 and lam[-1] >= 760 and np.all(np.diff(lam) == A.BIN_WIDTH_NM)
    # the Wyman-Sloan-Shirley fit integrates to the CIE 1931 tables' ~106.86 nm for each of x, y, z
    np.testing.assert_allclose(A.CMF_BIN_WEIGHTS_NM.sum(0), 106.86, rtol=0.006)
    ybar = A.cie_1931_cmf(np.array([555.0, 450.0, 650.0]))[:, 1]
    np.testing.assert_allclose(ybar, [1.0, 0.038, 0.107], atol=0.012)        # CIE: 1.000, 0.038, 0.107
    # D65's white point maps to Rec.709 (1, 1, 1)
    np.testing.assert_allclose(A.XYZ_TO_REC709 @ [0.95047, 1.0, 1.08883], 1.0, atol=2e-4)
    # extraterrestrial sun: ~133 klx (Y * 683), slightly bluish-white in xy
    xyz = A.SOLAR_BINS_W_M2_NM @ A.CMF_BIN_WEIGHTS_NM
    assert 128e3 < xyz[1] * 683 < 138e3
    assert 0.31 < xyz[0] / xyz.sum() < 0.34 and 0.32 < xyz[1] / xyz.sum() < 0.345


def test_blender_constants_reproduced_at_its_four_wavelengths():
    lam = A.BLENDER_WAVELENGTHS_NM                                            # 630, 560, 490, 430
    np.testing.assert_allclose(A.molecular_scattering_per_km(lam), [6.605e-3, 1.067e-2, 1.842e-2, 3.156e-2], rtol=1e-9)
    np.testing.assert_allclose(A.ozone_cross_section_m2(lam), [3.472e-25, 3.914e-25, 1.349e-25, 11.03e-27], rtol=1e-9)
    np.testing.assert_allclose(A.aerosol_scattering_cross_section(lam),
                               [1.5908e-22, 1.7711e-22, 2.0942e-22, 2.4033e-22], rtol=1e-9)
    np.testing.assert_allclose(A.aerosol_absorption_cross_section(lam),
                               [2.8722e-24, 4.6168e-24, 7.9706e-24, 1.3578e-23], rtol=1e-9)
    # physically extended: a ~lambda^-4.09 power law for molecules, Angstrom laws for aerosols
    assert 4.0 < A.MOLECULAR_POWER_LAW[1] < 4.2
    assert 0.9 < A.AEROSOL_SCATTERING_POWER_LAW[1] < 1.3
    mid = A.molecular_scattering_per_km(np.array([400.0, 520.0, 700.0]))
    np.testing.assert_allclose(mid, A.MOLECULAR_POWER_LAW[0] * (np.array([400.0, 520.0, 700.0]) / 550) ** -A.MOLECULAR_POWER_LAW[1],
                               rtol=0.01)
    # ozone follows Serdyuchenko's Chappuis band: peak near 600 nm, tiny in the blue
    oz = A.ozone_cross_section_m2(A.WAVELENGTHS_NM)
    assert 580 <= A.WAVELENGTHS_NM[np.argmax(oz)] <= 620 and oz[0] < 0.01 * oz.max()
    # the sun: ASTM G173 band means match Blender's values within 2.5 % at 630/560/490 nm ...
    band = np.array([A.solar_irradiance_w_m2_nm(np.arange(l - 10, l + 10.5, 0.5)).mean() for l in lam])
    np.testing.assert_allclose(band[:3], A.BLENDER_SUN_SPECTRAL_IRRADIANCE_W_M2_NM[:3], rtol=0.025)
    # ... while Blender's 430 nm value is a sample of the Fraunhofer G band, not the band mean
    fine = A.solar_irradiance_w_m2_nm(np.arange(425.0, 436.0))
    assert fine.min() < A.BLENDER_SUN_SPECTRAL_IRRADIANCE_W_M2_NM[3] < fine.max()
    assert band[3] > 1.2 * A.BLENDER_SUN_SPECTRAL_IRRADIANCE_W_M2_NM[3]


def test_coefficients_follow_the_knobs(atm):
    ext, sca = A.spectral_coefficients_per_km(A.AtmosphereParams())
    np.testing.assert_allclose(atm.extinction, ext)
    knobs, _ = A.spectral_coefficients_per_km(A.AtmosphereParams(air_density=2.0, aerosol_density=0.5, ozone_density=3.0))
    np.testing.assert_allclose(knobs / ext, np.broadcast_to([[2.0], [0.5], [3.0]], ext.shape), rtol=1e-12)
    # aerosols absorb a little: extinction = scattering + absorption (single-scattering albedo 0.92-0.99)
    albedo = sca[1] / ext[1]
    np.testing.assert_allclose(albedo, A.AEROSOL_SCATTERING_BINS / (A.AEROSOL_SCATTERING_BINS + A.AEROSOL_ABSORPTION_BINS))
    assert np.all((albedo > 0.9) & (albedo < 0.995))
    np.testing.assert_allclose(sca[0], ext[0])                               # molecules only scatter
    np.testing.assert_allclose(ext[1, 9] / A.AEROSOL_BASE_DENSITY,
                               A.aerosol_scattering_cross_section(560.0) + A.aerosol_absorption_cross_section(560.0), rtol=2e-3)


def test_profiles_are_blenders():
    h = np.array([0.0, 1.0, 8.0, 25.0, 60.0])
    rho = A.profile_densities(h)
    # molecules: Blender's below 30 km; above, the 1976 standard's shape (tests/core/test_twilight.py)
    np.testing.assert_allclose(rho[:4, 0], np.exp(-0.07771971 * h[:4] ** 1.16364243))
    np.testing.assert_allclose(rho[:, 0], A.molecular_density(h))
    np.testing.assert_allclose(rho[:, 1], np.exp(-h / 0.73) + 2e6 / 1.3681e20)
    assert np.argmax(A.profile_densities(np.linspace(1, 60, 600))[:, 2]) in range(180, 260)   # ozone peak ~ 20-27 km
    # Blender's ozone column: 334.5 x 3.785e20 x integral of the profile ~ 354 DU (2.687e20 m^-2 each)
    hh = np.linspace(0.01, 100, 200001)
    column_du = A.OZONE_MEAN_DOBSON * A.OZONE_PROFILE_SCALE * np.trapezoid(A.profile_densities(hh)[:, 2], hh) / 2.687e20
    assert 340 < column_du < 370


# --- optical depth --------------------------------------------------------------------------------


def _exponential(H):
    return lambda h: np.exp(-np.maximum(h, 0.0) / H)[..., None]


def _chapman(x, chi):
    """Chapman's grazing-incidence function by its integral Ch = x sin(chi) int_0^chi exp(x (1 - sin chi / sin l)) / sin^2 l dl."""
    n = 400000
    lam = (np.arange(n) + 0.5) * chi / n
    return x * np.sin(chi) * np.sum(np.exp(x * (1.0 - np.sin(chi) / np.sin(lam))) / np.sin(lam) ** 2) * chi / n


@pytest.mark.parametrize("H", [8.0, 1.2, 0.73])
def test_vertical_optical_depth_is_analytic(H):
    col = A.column_density_km(R, 1.0, profile=_exponential(H))[0]
    assert col == pytest.approx(H * (1.0 - math.exp(-A.ATMOSPHERE_THICKNESS_KM / H)), rel=1e-7)
    # from 3 km up, and downwards to the ground from 3 km
    assert A.column_density_km(R + 3.0, 1.0, profile=_exponential(H))[0] == pytest.approx(
        H * (math.exp(-3.0 / H) - math.exp(-100.0 / H)), rel=1e-7)
    assert A.column_density_km(R + 3.0, -1.0, profile=_exponential(H))[0] == pytest.approx(
        H * (1.0 - math.exp(-3.0 / H)), rel=1e-7)


@pytest.mark.parametrize("H", [8.0, 1.2, 0.73])
def test_slant_optical_depth_is_chapmans(H):
    vertical = A.column_density_km(R, 1.0, profile=_exponential(H))[0]
    for zenith_deg in (30.0, 60.0, 75.0, 85.0, 90.0):
        chi = math.radians(zenith_deg)
        slant = A.column_density_km(R, math.cos(chi), profile=_exponential(H))[0]
        assert slant / H == pytest.approx(_chapman(R / H, chi), rel=2e-4), zenith_deg
        if zenith_deg <= 60.0:     # plane-parallel limit: sec z (the sphere makes it slightly less)
            assert slant / vertical == pytest.approx(1.0 / math.cos(chi), rel=0.01)
            assert slant / vertical < 1.0 / math.cos(chi)
    # the horizontal ray: Ch(x, 90 deg) ~ sqrt(pi x / 2) (1 + 1/(8x))
    x = R / H
    horizontal = A.column_density_km(R, 0.0, profile=_exponential(H))[0]
    assert horizontal / H == pytest.approx(math.sqrt(math.pi * x / 2) * (1 + 1 / (8 * x)), rel=1e-3)


@pytest.mark.parametrize("H", [8.0, 0.73])
def test_limb_optical_depth_passes_its_lowest_point(H):
    """From 20 km looking below the horizontal (not reaching the ground): twice the horizontal column from
    the tangent point minus the upward column from the observer (both Chapman's)."""
    r = R + 20.0
    for mu in (-0.02, -0.05, -0.07):
        rp = r * math.sqrt(1.0 - mu * mu)
        assert rp > R + 1.0
        expected = H * (2.0 * _chapman(rp / H, math.pi / 2) * math.exp(-(rp - R) / H)
                        - _chapman(r / H, math.acos(-mu)) * math.exp(-20.0 / H))
        # split at the tangent point, even 16 nodes per part resolve a thin (0.73 km) layer there
        for nodes in (64, 16):
            limb = A.column_density_km(r, mu, profile=_exponential(H), nodes=nodes)[0]
            assert limb == pytest.approx(expected, rel=1e-4), (mu, nodes)


def test_segment_integrator_is_exact_for_its_model():
    """a(x), b(x) are the integrals of e^{-xs} (1 - s) and e^{-xs} s over [0, 1], for either sign of x."""
    s = (np.arange(200000) + 0.5) / 200000
    for x in (-8.0, -0.3, -0.05, 0.0, 1e-4, 0.05, 0.099, 0.101, 0.7, 4.0, 40.0):
        a, b = A._ab(np.array([x]))
        assert a[0] == pytest.approx(np.mean(np.exp(-x * s) * (1 - s)), rel=1e-6), x
        assert b[0] == pytest.approx(np.mean(np.exp(-x * s) * s), rel=1e-6), x


def test_segment_weights_are_exact_for_exponential_transmittance_and_density():
    s = (np.arange(100000) + 0.5) / 100000
    for T0, dtau, rho0, rho1, dt in ((0.8, 0.3, 1.0, 0.2, 2.0), (0.5, 0.01, 1e-3, 0.9, 40.0),
                                     (1.0, 2.5, 0.4, 0.41, 7.0), (0.9, 0.0, 1.0, 1.0, 1.0)):
        w0, w1 = A._segment_weights(np.array([T0]), np.array([dtau]), np.array([rho0]), np.array([rho1]), np.array([dt]))
        integrand = T0 * np.exp(-dtau * s) * rho0 * (rho1 / rho0) ** s * dt
        assert w0[0] == pytest.approx(np.mean(integrand * (1 - s)), rel=1e-6)
        assert w1[0] == pytest.approx(np.mean(integrand * s), rel=1e-6)


def test_ray_march_weights_integrate_transmittance_density_and_source(atm):
    """sum_j W[j, c] f(t_j) ~ int T(t) rho_c(t) f(t) dt along real rays (brute force with 200k steps)."""
    r0 = np.array([R + 0.001, R + 0.001, R + 3.0, R + 30.0])
    mu = np.array([1.0, 0.02, -0.3, -0.12])
    d, _, _ = A._ray_extent(r0, mu)
    m = atm._march(r0, mu, np.full(4, 0.5), np.full(4, 0.3), d, 32)
    for i in range(4):
        t = np.linspace(0.0, d[i], 200001)
        rr = np.sqrt(r0[i] ** 2 + t * t + 2 * r0[i] * mu[i] * t)
        rho = A.profile_densities(rr - R)
        tau = np.concatenate([np.zeros((1, atm.extinction.shape[1])),
                              np.cumsum(0.5 * (rho[1:] + rho[:-1]) @ atm.extinction * np.diff(t)[:, None], 0)])
        f = 1.0 + 3.0 * t / d[i]                                        # a source varying along the ray
        for c in range(2):
            exact = np.trapezoid(np.exp(-tau) * (rho[:, c] * f)[:, None], t, axis=0)
            fj = 1.0 + 3.0 * m["t"][i] / d[i]
            np.testing.assert_allclose(m["W"][i, :, c].T @ fj, exact, rtol=2e-3)


def test_single_scattering_matches_the_plane_parallel_integral(atm):
    """Sun at the zenith, views within 60 degrees of it: single scattering by direct quadrature in altitude
    (the sphere shortens the 60-degree path by ~0.2 %, Chapman vs sec z)."""
    view_mu = np.array([0.5, 0.7, 0.9, 0.99, 0.999])
    ours = atm.sky_radiance(90.0, dirs(np.degrees(np.arcsin(view_mu)), 40.0), space="SPECTRAL", orders=(1,))
    z = np.concatenate([np.linspace(0.0, 5.0, 20001), np.linspace(5.0005, 100.0, 40000)])
    rho = A.profile_densities(z)
    for li in (2, 10, 18):
        ext = rho @ atm.extinction[:, li]
        below = np.concatenate([[0.0], np.cumsum(0.5 * (ext[1:] + ext[:-1]) * np.diff(z))])
        for k, m in enumerate(view_mu):
            phase = np.array([A.phase_rayleigh(m), A.phase_hg(m, atm.params.aerosol_g)])
            source = (rho[:, :2] * atm.scattering[:, li]) @ phase * np.exp(-(below[-1] - below) - below / m) / m
            expected = atm.solar[li] * np.trapezoid(source, z)
            assert ours[k, li] == pytest.approx(expected, rel=2e-3 + 6e-3 * (1.0 - m)), (A.WAVELENGTHS_NM[li], m)


def test_segment_optical_depth_and_beer_law(atm):
    # a 2 km horizontal segment at the ground: Beer's law with the ground extinction (the air barely changes)
    ext0 = A.profile_densities(np.array([atm.observer_radius_km - R]))[0] @ atm.extinction
    T = atm.transmittance(dirs(0.0, 90.0), max_distance_km=2.0, space="SPECTRAL")[0]
    np.testing.assert_allclose(T, np.exp(-2.0 * ext0), rtol=2e-3)


def test_transmittance_bounded_and_monotone_in_zenith(atm):
    el = np.array([90.0, 60.0, 30.0, 15.0, 8.0, 4.0, 2.0, 1.0, 0.5, 0.0])
    for space in ("SPECTRAL", "XYZ"):
        T = atm.transmittance(dirs(el, 0.0), space=space)
        assert np.all(T > 0.0) and np.all(T <= 1.0)
        assert np.all(np.diff(T, axis=0) < 0.0)
    # RGB: the same, clamped to [0, 1] (the horizon sun's colour is outside Rec.709: blue < 0)
    T = atm.transmittance(dirs(el, 0.0))
    assert np.all(T >= 0.0) and np.all(T <= 1.0) and np.all(np.diff(T[:, 0]) < 0.0)
    Ts = atm.sun_transmittance(el[::-1])
    assert np.all(np.diff(Ts, axis=0) >= 0.0) and np.all(Ts[-1] <= 1.0)
    assert np.all(atm.sun_transmittance(-1.0) == 0.0)                         # set: behind the Earth
    # blue is scattered most: R > G > B through the atmosphere
    assert np.all(np.diff(atm.sun_transmittance(30.0)) < 0.0)


def test_transmittance_table_matches_direct_integration(atm):
    rng = np.random.default_rng(3)
    r = R + 100.0 * rng.random(400) ** 2
    mu = _lerp(A._horizon_mu(r) + 0.02, 1.0, rng.random(400))
    direct = np.exp(-A.column_density_km(r, mu) @ atm.extinction)
    table = atm._sun_transmittance_at(r, mu)
    np.testing.assert_allclose(table, direct, rtol=5e-3, atol=2e-4)


def _lerp(a, b, t):
    return a + (b - a) * t


# --- energy and orders ----------------------------------------------------------------------------


def test_no_scattering_means_a_black_sky():
    atm0 = A.Atmosphere(A.AtmosphereParams(air_density=0.0, aerosol_density=0.0), orders=3, quality="test")
    up = dirs(np.array([90.0, 45.0, 10.0, 1.0, 0.0]), np.array([0.0, 30.0, 0.0, 180.0, 90.0]))
    for el in (60.0, 5.0, -6.0):
        assert np.all(atm0.sky_radiance(el, up, space="SPECTRAL") == 0.0)
    # only ozone left: the sun is dimmed by ozone alone, the ground it lights is seen through clear air
    T = atm0.sun_transmittance(90.0, space="SPECTRAL")
    np.testing.assert_allclose(T, np.exp(-A.column_density_km(R + 0.001, 1.0)[2] * atm0.extinction[2]), rtol=1e-6)
    ground = atm0.sky_radiance(60.0, dirs(-30.0, 0.0), space="SPECTRAL")[0]
    T60 = atm0.sun_transmittance(60.0, space="SPECTRAL")
    np.testing.assert_allclose(ground, 0.3 / np.pi * A.SOLAR_BINS_W_M2_NM * T60 * math.sin(math.radians(60)), rtol=0.01)


@pytest.mark.parametrize("sun_el", [60.0, 20.0])
def test_every_order_is_positive_and_smaller_than_the_previous(atm, sun_el):
    v, w = hemisphere(True, 8, 16)
    by = atm.radiance_by_order(sun_el, v, space="SPECTRAL")                    # (orders, N, L)
    assert np.all(by >= 0.0) and np.all(by[:, :, :].sum(1) > 0.0)
    flux = np.einsum("onl,n->ol", by, w)                                       # downward flux per order
    assert np.all(np.diff(flux, axis=0) < 0.0)
    assert np.all(flux[1] < 0.8 * flux[0])
    # per direction too (daytime, upper sky)
    assert np.all(by[2:] <= by[1:-1] * 1.0001)
    # convergence: the last order adds under 1 % of the total
    assert np.all(flux[-1] < 0.01 * flux.sum(0))


def test_energy_balance_of_a_conservative_column(clean_black):
    """No absorption, black ground: what leaves the top plus what reaches the ground is the incident flux."""
    top = clean_black.at_altitude(1000.0 * A.ATMOSPHERE_THICKNESS_KM)
    v_down, w_down = hemisphere(False, 12, 24)
    v_up, w_up = hemisphere(True, 12, 24)
    for sun_el in (90.0, 60.0):
        mu_s = math.sin(math.radians(sun_el))
        incident = A.SOLAR_BINS_W_M2_NM * mu_s
        reflected = top.sky_radiance(sun_el, v_down, space="SPECTRAL").T @ w_down
        diffuse = clean_black.sky_radiance(sun_el, v_up, space="SPECTRAL").T @ w_up
        direct = clean_black.sun_irradiance(sun_el, space="SPECTRAL") * mu_s
        balance = (reflected + diffuse + direct) / incident
        np.testing.assert_allclose(balance, 1.0, atol=0.03)
        assert np.all(reflected > 0.01 * incident) and np.all(diffuse > reflected * 0.5)


def _monte_carlo_column(atm, li, n, albedo, seed=1):
    """Independent check: plane-parallel Monte Carlo photon transport through the same column at one
    wavelength, the sun at the zenith. Returns (direct, diffuse reaching the ground, leaving the top),
    each over the incident flux, the last two counting only directions steeper than 30 degrees from the
    horizon (where a spherical atmosphere and a plane-parallel one agree)."""
    rng = np.random.default_rng(seed)
    z = np.linspace(0.0, 100.0, 20001)
    rho = A.profile_densities(z)
    ext = rho @ atm.extinction[:, li]
    sca = rho[:, :2] * atm.scattering[:, li]
    below = np.concatenate([[0.0], np.cumsum(0.5 * (ext[1:] + ext[:-1]) * np.diff(z))])
    above = below[-1] - below                                # vertical optical depth above altitude z
    g = atm.params.aerosol_g
    tau = np.zeros(n)                                        # optical depth above each photon
    mu = -np.ones(n)                                         # direction cosine, down < 0
    w = np.ones(n)
    scattered = np.zeros(n, bool)
    alive = np.ones(n, bool)
    direct = diffuse = top = 0.0
    while alive.any():
        i = np.nonzero(alive)[0]
        new = tau[i] + np.log(rng.random(len(i))) * mu[i]   # free path of optical length -ln U
        ground, out = new >= above[0], new <= 0.0
        gi = i[ground]
        direct += w[gi][~scattered[gi]].sum()
        diffuse += w[gi][scattered[gi] & (mu[gi] < -0.5)].sum()
        w[gi] *= albedo                                      # Lambertian ground: cosine-weighted bounce
        tau[gi], mu[gi], scattered[gi] = above[0], np.sqrt(rng.random(len(gi))), True
        alive[gi[w[gi] == 0.0]] = False
        top += w[i[out]][mu[i[out]] > 0.5].sum()
        alive[i[out]] = False
        si, ts = i[~ground & ~out], new[~ground & ~out]
        tau[si] = ts
        zs = np.interp(-ts, -above, z)
        sr, sm = np.interp(zs, z, sca[:, 0]), np.interp(zs, z, sca[:, 1])
        w[si] *= (sr + sm) / np.interp(zs, z, ext)          # single-scattering albedo
        u = rng.random(len(si))
        t = 4.0 * u - 2.0                                    # Rayleigh: invert (3c + c^3 + 4) / 8 = u (Cardano)
        c = np.cbrt(t + np.sqrt(t * t + 1.0)) + np.cbrt(t - np.sqrt(t * t + 1.0))
        hg = (1 + g * g - ((1 - g * g) / (1 - g + 2 * g * u)) ** 2) / (2 * g)
        c = np.where(rng.random(len(si)) < sr / (sr + sm), c, hg)
        phi = 2.0 * np.pi * rng.random(len(si))
        m = mu[si]
        mu[si] = np.clip(m * c + np.sqrt(np.maximum(1 - m * m, 0) * np.maximum(1 - c * c, 0)) * np.cos(phi), -1.0, 1.0)
        scattered[si] = True
        low = alive & (w < 1e-3)                             # Russian roulette
        survive = rng.random(n) < 0.1
        w[low & survive] *= 10.0
        alive[low & ~survive] = False
    return direct / n, diffuse / n, top / n


@pytest.mark.parametrize("albedo", [0.0, 0.3])
def test_multiple_scattering_matches_a_monte_carlo_column(albedo, atm, black):
    atm = black if albedo == 0.0 else atm
    top = atm.at_altitude(1000.0 * A.ATMOSPHERE_THICKNESS_KM)
    v_down, w_down = hemisphere(False, 8, 48, mu_min=0.5)
    v_up, w_up = hemisphere(True, 8, 48, mu_min=0.5)
    reflected = top.sky_radiance(90.0, v_down, space="SPECTRAL").T @ w_down / atm.solar
    diffuse = atm.sky_radiance(90.0, v_up, space="SPECTRAL").T @ w_up / atm.solar
    direct = atm.sun_irradiance(90.0, space="SPECTRAL") / atm.solar
    for li in (2, 14):                                                       # 420 and 660 nm
        # 2e6 photons: ~0.7 % noise on the weakest tally (660 nm leaving the top over a black ground;
        # with 4e5 it was ~1.5 %, and the 3 % bound only 2 sigma: a reseeded run failed it)
        mc_direct, mc_diffuse, mc_top = _monte_carlo_column(atm, li, 2000000, albedo)
        assert direct[li] == pytest.approx(mc_direct, rel=0.01)
        assert diffuse[li] == pytest.approx(mc_diffuse, rel=0.03)
        assert reflected[li] == pytest.approx(mc_top, rel=0.03)


def test_absorption_removes_energy(atm, black):
    top = atm.at_altitude(1000.0 * A.ATMOSPHERE_THICKNESS_KM)
    v_down, w_down = hemisphere(False, 10, 16)
    mu_s = 1.0
    reflected = top.sky_radiance(90.0, v_down, space="SPECTRAL").T @ w_down
    assert np.all(reflected < A.SOLAR_BINS_W_M2_NM * mu_s)
    # the ground (albedo 0.3) is part of what the top sees: brighter than the black-ground case
    black_top = black.at_altitude(100000.0)
    assert np.all(reflected > black_top.sky_radiance(90.0, v_down, space="SPECTRAL").T @ w_down)


# --- symmetry and sanity --------------------------------------------------------------------------


def test_symmetric_about_the_sun_plane(atm):
    rng = np.random.default_rng(7)
    v = rng.normal(size=(200, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    mirror = v * np.array([-1.0, 1.0, 1.0])
    for sun_el in (35.0, 2.0, -5.0):
        a, b = atm.sky_radiance(sun_el, v), atm.sky_radiance(sun_el, mirror)
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12)


def test_multiple_scattering_peaks_toward_the_sun(atm):
    """Order 2 scatters the single-scattering aureole forward: brighter on the sun's side."""
    for sun_el in (30.0, 10.0):
        v = dirs(np.array([20.0, 20.0, 5.0, 5.0]), np.array([20.0, 160.0, 10.0, 170.0]))
        order2 = atm.radiance_by_order(sun_el, v, space="XYZ")[1, :, 1]
        assert order2[0] > 1.05 * order2[1] and order2[2] > 1.05 * order2[3]


def test_blue_zenith_and_red_sunset(atm):
    zen = atm.sky_radiance(80.0, dirs(90.0, 0.0))[0]
    assert zen[2] > zen[1] > zen[0] > 0.0
    low, high = atm.sun_irradiance(2.0), atm.sun_irradiance(60.0)
    assert low[0] > low[1] > low[2] >= 0.0
    assert low[0] / low[2] > 3.0 * high[0] / high[2]
    # the sky just above the setting sun is much warmer than the zenith
    near_sun = atm.sky_radiance(1.0, dirs(3.0, 0.0))[0]
    zenith = atm.sky_radiance(1.0, dirs(90.0, 0.0))[0]
    assert near_sun[0] / near_sun[2] > 1.5 * zenith[0] / zenith[2]


def test_luminance_orders_of_magnitude(atm):
    def cd(el, view):
        return atm.sky_radiance(el, view, space="XYZ")[:, 1] * 683.0
    zenith45 = cd(45.0, dirs(90.0, 0.0))[0]
    assert 1000.0 < zenith45 < 8000.0                 # clear-sky zenith: a few thousand cd/m^2
    # direct sun at 45 degrees: ~ 100 klx normal to the beam
    assert 80e3 < atm.sun_irradiance(45.0, space="XYZ")[1] * 683.0 < 125e3
    twilight = cd(-6.0, dirs(np.array([90.0, 30.0, 5.0, 5.0]), np.array([0.0, 0.0, 0.0, 180.0])))
    assert np.all(twilight > 0.0)
    assert 0.01 < twilight[0] < 50.0                  # civil twilight's end: dim but not black
    assert twilight[0] < 1e-2 * cd(0.0, dirs(90.0, 0.0))[0]
    assert twilight[2] > twilight[3]                  # brighter toward the sun's side
    assert cd(-18.0, dirs(90.0, 0.0))[0] < 1e-2 * twilight[0]


def test_spaces_are_consistent(atm):
    v = dirs(np.array([70.0, 10.0, -20.0]), np.array([0.0, 120.0, 40.0]))
    spec = atm.sky_radiance(25.0, v, space="SPECTRAL")
    assert spec.shape == (3, len(A.WAVELENGTHS_NM))
    xyz = atm.sky_radiance(25.0, v, space="XYZ")
    np.testing.assert_allclose(xyz, spec @ A.CMF_BIN_WEIGHTS_NM, rtol=1e-12)
    np.testing.assert_allclose(atm.sky_radiance(25.0, v), xyz @ A.XYZ_TO_REC709.T, rtol=1e-12)
    total = atm.sky_radiance(25.0, v, space="SPECTRAL")
    # orders add up (the multiple-scattering field is interpolated log-linearly, so to ~0.1 %)
    np.testing.assert_allclose(atm.radiance_by_order(25.0, v, space="SPECTRAL").sum(0), total, rtol=2e-3)
    with pytest.raises(ValueError):
        atm.sky_radiance(25.0, v, space="HSV")
    with pytest.raises(ValueError):
        atm.sky_radiance(25.0, v, orders=(0,))


def test_aerial_perspective_segments(atm):
    v = dirs(np.array([0.0, 0.0, 5.0]), np.array([0.0, 180.0, 90.0]))
    d = [0.5, 2.0, 10.0, 50.0, 300.0]
    ins = np.stack([atm.sky_radiance(20.0, v, space="XYZ", max_distance_km=x)[:, 1] for x in d])
    assert np.all(np.diff(ins, axis=0) > 0.0)
    full = atm.sky_radiance(20.0, v, space="XYZ")[:, 1]
    assert np.all(ins[-1] < full * 1.0001) and np.all(ins[-1] > 0.9 * full)
    # a segment into the ground: in-scatter only, no ground
    down = dirs(-10.0, 0.0)
    seg = atm.sky_radiance(20.0, down, max_distance_km=1e4)
    np.testing.assert_allclose(seg, atm.sky_radiance(20.0, down, include_ground=False), rtol=1e-9)
    assert np.all(atm.sky_radiance(20.0, down) > seg)


def test_altitude_shares_the_precomputation(atm):
    high = atm.at_altitude(10000.0)
    assert high._A is atm._A and high.observer_radius_km == pytest.approx(R + 10.0)
    z = dirs(90.0, 0.0)
    assert np.all(high.sky_radiance(45.0, z) < atm.sky_radiance(45.0, z))        # less air above
    assert np.all(high.sun_transmittance(10.0) > atm.sun_transmittance(10.0))
    # from 10 km the sun at -2 degrees is still up (the horizon dips 3.2 degrees)
    assert np.all(high.sun_transmittance(-2.0, space="XYZ") > 0.0)
    assert np.all(atm.sun_transmittance(-2.0, space="XYZ") == 0.0)


def test_parameters_are_validated():
    with pytest.raises(ValueError):
        A.AtmosphereParams(air_density=-1.0)
    with pytest.raises(ValueError):
        A.AtmosphereParams(aerosol_g=1.0)
    with pytest.raises(ValueError):
        A.AtmosphereParams(altitude_m=2e5)
    with pytest.raises(ValueError):
        A.Atmosphere(quality="ultra")
