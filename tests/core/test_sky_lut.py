"""core.sky_lut: the talk's LUT sky model, its least-squares fit, sampling and files."""
import functools

import numpy as np
import pytest

from core import sky_lut as S


def synthetic(g):
    """A sky that is exactly of the LUT form, with smooth known tables."""
    def A(sun_el, view_el):
        return np.stack([0.02 + 0.01 * np.cos(np.radians(view_el)) * (1 + sun_el / 90),
                         0.04 + 0.02 * np.sin(np.radians(sun_el + 20)) + 0 * view_el,
                         0.08 + 0.03 * np.cos(np.radians(view_el) / 2) + 0 * sun_el], -1)

    def B(sun_el, view_el):
        return np.stack([0.01 + 0.002 * view_el / 90 + 0 * sun_el] * 3, -1) * np.array([1.0, 0.9, 0.8])

    def radiance(sun_el, dirs):
        s = np.radians(sun_el)
        sun = np.array([0.0, np.cos(s), np.sin(s)])
        view_el = np.degrees(np.arcsin(dirs[:, 2]))
        mu = dirs @ sun
        return (A(sun_el, view_el) * S.phase_rayleigh(mu)[:, None]
                + B(sun_el, view_el) * S.phase_mie(mu, g)[:, None])
    return A, B, radiance


def test_phase_functions_match_the_talk():
    mu = np.linspace(-1, 1, 11)
    assert np.allclose(S.phase_rayleigh(mu), 1 + mu ** 2)
    g = 0.8
    want = (1 - g * g) / (2 + g * g) * (1 + mu ** 2) * (1 + g * g - 2 * g * mu) ** -1.5
    assert np.allclose(S.phase_mie(mu, g), want)
    assert S.phase_mie(np.array([1.0]), 0.9)[0] > 50 * S.phase_mie(np.array([-1.0]), 0.9)[0]


def test_fit_recovers_tables_of_an_exact_lut_sky():
    g = 0.85
    A, B, radiance = synthetic(g)
    r, m, tw, residual = S.fit_slice(radiance, g, azimuth_count=16)
    sun = S.sun_elevations_deg()[None, :]
    view = S.view_elevations_deg()[:, None]
    # where mu varies with azimuth the split is determined: the tables come back exactly
    # (near the zenith view or a zenith sun mu hardly varies with azimuth: the split is ill-conditioned)
    ok = (slice(0, S.VIEW_COUNT - 4), slice(0, S.SUN_COUNT - 4))
    assert np.allclose(r[ok], A(sun + 0 * view, view + 0 * sun)[ok], rtol=1e-3, atol=1e-9)
    assert np.allclose(m[ok], B(sun + 0 * view, view + 0 * sun)[ok], rtol=1e-3, atol=1e-9)
    # at the zenith (and for a zenith sun) only the sum is determined, and it is exact there too
    assert np.allclose(tw[ok], 0.0, atol=1e-5)        # a sky of the talk's form needs no third term
    assert residual.max() < 1e-6
    assert np.isfinite(r).all() and np.isfinite(m).all() and np.isfinite(tw).all()


def test_fit_reports_what_the_model_cannot_represent():
    g = 0.8
    _, _, radiance = synthetic(g)

    def with_azimuth_term(sun_el, dirs):
        return radiance(sun_el, dirs) + 0.01 * np.abs(dirs[:, :1])   # depends on |x|: not a phase of mu
    _, _, _, residual = S.fit_slice(with_azimuth_term, g, azimuth_count=16)
    assert residual.min() > 1e-3


@functools.lru_cache(maxsize=1)
def synthetic_luts():
    return _luts_from(lambda g: synthetic(g)[2])


def _luts_from(radiance_by_slice):
    slices = []
    for k, g in enumerate(S.HAZINESS):
        r, m, tw, res = S.fit_slice(radiance_by_slice(g), g, azimuth_count=12)
        ground = np.full((S.SUN_COUNT, 3), 0.01 * (k + 1))
        trans = np.tile(np.linspace(0, 1, S.SUN_COUNT)[:, None], (1, 3))
        slices.append((r, m, tw + 0.001, res, ground, trans * 180.0, trans))
    return S.assemble(slices)


def test_lut_sky_reproduces_the_sky_at_table_points_and_blends_slices():
    luts = synthetic_luts()
    rng = np.random.default_rng(1)
    g = S.HAZINESS[2]
    for sun_el in (S.sun_elevations_deg()[10], S.sun_elevations_deg()[50]):
        s = np.radians(sun_el)
        sun = np.array([0.0, np.cos(s), np.sin(s)])
        el = np.radians(S.view_elevations_deg()[[3, 20, 40]])
        az = rng.uniform(0, 2 * np.pi, 3)
        dirs = np.stack([np.sin(az) * np.cos(el), np.cos(az) * np.cos(el), np.sin(el)], -1)
        got = S.lut_sky(dirs, sun, g, luts)
        mu = dirs @ sun
        want = synthetic(g)[2](sun_el, dirs) + 0.001 * S.phase_mie(mu, S.TWILIGHT_G)[:, None]
        assert np.allclose(got, want, rtol=1e-4)
    # halfway between two slices: the mean of both slices' skies
    sun = np.array([0.0, np.cos(0.5), np.sin(0.5)])
    dirs = np.array([[0.0, 0.6, 0.8]])
    mid = S.lut_sky(dirs, sun, 0.5 * (S.HAZINESS[1] + S.HAZINESS[2]), luts)
    a = S.lut_sky(dirs, sun, S.HAZINESS[1], luts)
    b = S.lut_sky(dirs, sun, S.HAZINESS[2], luts)
    assert np.allclose(mid, 0.5 * (a + b))
    # below the horizon: the ground table
    down = S.lut_sky(np.array([[0.0, 0.0, -1.0]]), sun, S.HAZINESS[0], luts)
    assert np.allclose(down, 0.01)


def test_bilinear_sampling_is_exact_at_texel_centres_and_linear_between():
    table = np.arange(4 * 5 * 3, dtype=float).reshape(4, 5, 3)
    u = (np.array([0, 2, 4]) + 0.5) / 5
    v = (np.array([0, 1, 3]) + 0.5) / 4
    assert np.allclose(S.sample_bilinear(table, u, v), table[[0, 1, 3], [0, 2, 4]])
    mid = S.sample_bilinear(table, np.array([1.0 / 5]), np.array([0.5 / 4]))
    assert np.allclose(mid, 0.5 * (table[0, 0] + table[0, 1]))


def test_files_round_trip(tmp_path):
    luts = synthetic_luts()
    S.save_luts(luts, str(tmp_path))
    back = S.load_luts(str(tmp_path))
    for name in ("rayleigh", "mie", "twilight", "ground", "sun_irradiance", "sun_transmittance"):
        assert np.array_equal(getattr(back, name), getattr(luts, name)), name
    assert np.allclose(back.residual, luts.residual, atol=1e-5)


def test_corrupt_lut_file_gives_a_clear_error(tmp_path):
    luts = synthetic_luts()
    S.save_luts(luts, str(tmp_path))
    (tmp_path / S.LUT_FILES[1]).write_bytes(b"not an exr")
    with pytest.raises(ValueError, match="sky_lut_mie.exr"):
        S.load_luts(str(tmp_path))
