"""Tests for core.sunlight: plausibility of the clear-sky sun and moon lamp model."""
import math

import pytest

from core import sunlight as S


def _frange(a, b, step):
    n = int(round((b - a) / step))
    return [a + i * step for i in range(n + 1)]


def test_optical_depths_are_the_documented_ones():
    # Rayleigh optical depth at sea level (Hansen & Travis 1974 formula): ~0.097 at 550 nm, ~lambda^-4
    r, g, b = S.RAYLEIGH_TAU
    assert g == pytest.approx(0.0973, abs=0.0005)
    assert r == pytest.approx(0.0411, abs=0.0005) and b == pytest.approx(0.2428, abs=0.0005)
    # Angstrom: beta = 0.4 haziness, alpha = 1.3 -> tau(1 um) = beta
    assert S.aerosol_tau(0.0) == (0.0, 0.0, 0.0)
    ar, ag, ab = S.aerosol_tau(0.5)
    assert ag == pytest.approx(0.2 * 0.55 ** -1.3)
    assert ar < ag < ab


def test_air_mass_kasten_young():
    assert S.air_mass(90.0) == pytest.approx(1.0, abs=0.001)
    assert S.air_mass(30.0) == pytest.approx(1.994, abs=0.005)           # ~ 1/sin 30 deg
    assert S.air_mass(0.0) == pytest.approx(37.9, abs=0.2)               # Kasten & Young's horizon value
    assert S.air_mass(-3.0) == S.air_mass(0.0)                           # held below the horizon
    assert S.ozone_air_mass(90.0) == pytest.approx(1.0, abs=1e-4)
    assert 10.0 < S.ozone_air_mass(0.0) < 14.0                           # thin high layer: much less than 38


def test_noon_sun_irradiance_is_plausible():
    _, e60 = S.sun_lamp(60.0)
    assert 800.0 < e60 < 1100.0                    # clear-sky direct normal irradiance at 60 deg elevation
    _, e90 = S.sun_lamp(90.0)
    assert e60 < e90 < S.SOLAR_CONSTANT_W_M2
    rgb, _ = S.sun_lamp(60.0)
    assert max(rgb) == 1.0 and min(rgb) > 0.7      # white-ish (warm white) at noon
    assert rgb[0] >= rgb[1] >= rgb[2]


def test_irradiance_increases_monotonically_with_elevation():
    hs = _frange(-5.0, 90.0, 0.05)
    es = [S.sun_lamp(h)[1] for h in hs]
    assert all(e2 >= e1 for e1, e2 in zip(es, es[1:]))
    assert es[-1] > es[0]
    # strictly increasing once the disk is up
    up = [e for h, e in zip(hs, es) if h > 0.3]
    assert all(e2 > e1 for e1, e2 in zip(up, up[1:]))


def test_sun_reddens_towards_the_horizon():
    hs = [90.0, 60.0, 30.0, 15.0, 8.0, 4.0, 2.0, 1.0, 0.5, 0.0]
    ratios = []
    for h in hs:
        (r, g, b), _ = S.sun_lamp(h)
        assert max(r, g, b) == pytest.approx(1.0)
        ratios.append(r / b)
    assert all(q2 > q1 for q1, q2 in zip(ratios, ratios[1:]))
    (r, g, b), _ = S.sun_lamp(2.0)
    assert r == 1.0 and g < 0.5 and b < 0.1        # orange-red near the horizon


def test_zero_well_below_the_horizon():
    for h in (-0.5, -1.0, -5.0, -18.0, -90.0):
        rgb, e = S.sun_lamp(h)
        assert e == 0.0
        assert all(math.isfinite(c) and 0.0 <= c <= 1.0 for c in rgb)
        assert S.moon_lamp(h, 1.0)[1] == 0.0


def test_continuous_across_the_horizon():
    hs = _frange(-2.0, 2.0, 0.001)
    prev_rgb, prev_e = S.sun_lamp(hs[0])
    for h in hs[1:]:
        rgb, e = S.sun_lamp(h)
        assert abs(e - prev_e) < 0.05, h           # W/m^2 per 0.001 deg; the values near 0 are a few W/m^2
        assert max(abs(a - b) for a, b in zip(rgb, prev_rgb)) < 0.01, h
        prev_rgb, prev_e = rgb, e
    # the fade is the visible part of the disk: half of it with the centre on the horizon
    assert S.visible_disk_fraction(0.0) == pytest.approx(0.5)
    assert S.visible_disk_fraction(S.SUN_SEMI_DIAMETER_DEG) == 1.0
    assert S.visible_disk_fraction(-S.SUN_SEMI_DIAMETER_DEG) == 0.0


def test_haziness_reduces_irradiance_and_reddens():
    for h in (5.0, 30.0, 60.0, 90.0):
        es = [S.sun_lamp(h, haziness=x)[1] for x in (0.0, 0.1, 0.3, 0.6, 1.0)]
        assert all(e2 < e1 for e1, e2 in zip(es, es[1:])), h
    (r0, _, b0), _ = S.sun_lamp(20.0, haziness=0.0)
    (r1, _, b1), _ = S.sun_lamp(20.0, haziness=1.0)
    assert r1 / b1 > r0 / b0
    # out-of-range inputs are clamped
    assert S.sun_lamp(30.0, haziness=5.0) == S.sun_lamp(30.0, haziness=1.0)


def test_overcast_dims_the_direct_beam():
    rgb0, e0 = S.sun_lamp(45.0)
    rgb1, e1 = S.sun_lamp(45.0, overcast=1.0)
    assert e1 == pytest.approx(0.05 * e0)
    assert rgb1 == rgb0
    assert S.sun_lamp(45.0, overcast=0.5)[1] == pytest.approx((1 - 0.475) * e0)


def test_full_moon_is_sun_over_400000():
    for h in (10.0, 45.0, 80.0):
        _, e_sun = S.sun_lamp(h)
        _, e_moon = S.moon_lamp(h, 1.0)
        # the same atmosphere; the Moon's redder tint moves the band weighting by a few per cent at most
        assert e_moon == pytest.approx(e_sun / 400000.0, rel=0.05)
    assert 2e-3 < S.moon_lamp(60.0, 1.0)[1] < 4e-3   # full Moon high up: ~0.25 lux ~ 2.4 mW/m^2


def test_lunar_phase_law():
    assert S.lunar_phase_factor(1.0) == pytest.approx(1.0)
    quarter = S.lunar_phase_factor(0.5)
    assert 0.07 < quarter < 0.12                      # Allen: ~2.6 mag fainter than full at quarter
    assert quarter < 0.5                              # much faster than the illuminated fraction
    ks = _frange(0.0, 1.0, 0.01)
    fs = [S.lunar_phase_factor(k) for k in ks]
    assert all(f2 > f1 for f1, f2 in zip(fs, fs[1:]))
    _, full = S.moon_lamp(45.0, 1.0)
    _, new = S.moon_lamp(45.0, 0.0)
    assert new < 1e-3 * full                          # new Moon ~ 0


def test_moonlight_is_slightly_redder_than_sunlight():
    for h in (10.0, 45.0, 80.0):
        (sr, sg, sb), _ = S.sun_lamp(h)
        (mr, mg, mb), _ = S.moon_lamp(h, 1.0)
        assert max(mr, mg, mb) == pytest.approx(1.0)
        assert mr / mb > sr / sb
        assert mb > 0.5 * sb                          # warm, but not orange: same order as the Sun's colour
    (r, g, b), _ = S.moon_lamp(60.0, 1.0)
    assert min(r, g, b) > 0.4


def test_haziness_from_mie_g_maps_clear_and_hazy_air():
    assert S.haziness_from_mie_g(0.76) == pytest.approx(0.1)
    assert S.haziness_from_mie_g(0.95) == pytest.approx(1.0)
    assert S.haziness_from_mie_g(0.0) == 0.0 and S.haziness_from_mie_g(1.0) == 1.0
    clear = S.sun_lamp(60.0, S.haziness_from_mie_g(0.76))[1]
    assert 850.0 < clear < 1050.0
