"""core.night_sky: the night sky's own light (airglow, zodiacal light) against published numbers, and
its effect: a moonless ground lit as the exposure meter assumes, and the artist's Night Brightness.

Outside numbers: the van Rhijn factor of a 90 km shell (Roach & Gordon 1973: ~1.9 at z = 60 deg,
~6 at the horizon); the natural zenith night sky at a dark site, 21.6 V mag/arcsec^2 (Patat 2003,
A&A 400, 1183, Paranal; sea-level sites are a little brighter); the horizontal illuminance of a
clear moonless night, 1-2 mlx (the Explanatory Supplement to the Astronomical Almanac's floor of
2 mlx, which core.exposure.CLEAR_NIGHT_LUX is; ~1 mlx in Spitschan et al. 2016, Sci. Rep. 6, 26756).
"""
import math

import numpy as np
import pytest

from core import celestial, exposure, night_sky as N, sky, sky_lut
from conftest import ROOT, hemisphere

Y = np.array([0.2126, 0.7152, 0.0722])


def test_van_rhijn_factor():
    assert N.van_rhijn(1.0) == pytest.approx(1.0)
    assert N.van_rhijn(0.5) == pytest.approx(1.92, abs=0.01)       # z = 60 deg
    assert N.van_rhijn(0.0) == pytest.approx(6.0, abs=0.05)        # the horizon, h = 90 km


def test_zodiacal_light_shape():
    e = np.array([30.0, 45.0, 60.0, 90.0, 120.0, 150.0])
    in_plane = N.zodiacal_s10(e, 0.0)
    assert np.all(np.diff(in_plane) < 0)                          # fainter away from the Sun ...
    assert 2000 < in_plane[0] < 3000 and 300 < in_plane[3] < 450   # ~2400 at 30 deg, ~370 at 90 deg
    assert N.zodiacal_s10(90.0, 90.0) == pytest.approx(N.ZODIACAL_POLE_S10, rel=0.05)   # ... and off the ecliptic
    assert N.zodiacal_s10(90.0, 20.0) < 0.6 * N.zodiacal_s10(90.0, 0.0)


def _night(lat=35.0, lst=120.0, sun_el=-40.0, seed=0):
    frame_eq = celestial.equatorial_frame(lat, lst)
    a = np.random.default_rng(seed).uniform(0, 2 * np.pi)
    e = math.radians(sun_el)
    sun = np.array([math.cos(a) * math.cos(e), math.sin(a) * math.cos(e), math.sin(e)])
    return sun, frame_eq


def test_zenith_brightness_is_a_dark_sites():
    """Glow + the Milky Way model's starlight floor at the zenith: 21.2-21.8 V mag/arcsec^2."""
    for seed in range(5):
        sun, m = _night(seed=seed, lst=60.0 * seed)
        z = np.array([[0.0, 0.0, 1.0]])
        eq = celestial.world_to_equatorial(z, m)
        cd = float((N.night_sky_glow(z, sun, eq)[0] + celestial.milky_way(eq)[0]) @ Y) * 683.0
        mag = -2.5 * math.log10(cd / 10.8e4)
        assert 21.2 < mag < 21.8, (seed, mag)


def test_moonless_horizontal_illuminance_is_the_meters_within_a_factor_two():
    """Measured 1.3-1.4 mlx (the meter assumes 2 mlx); the stars' field adds a little in the renders."""
    dirs = hemisphere()
    for seed in range(6):
        sun, m = _night(lat=-60 + 24 * seed, lst=55.0 * seed, seed=seed)
        eq = celestial.world_to_equatorial(dirs, m)
        rad = N.night_sky_glow(dirs, sun, eq) + celestial.milky_way(eq)
        lux = math.pi * float((rad @ Y).mean()) * 683.0
        assert 0.5 * exposure.CLEAR_NIGHT_LUX < lux < 2.0 * exposure.CLEAR_NIGHT_LUX, (seed, lux)


def test_the_glow_is_in_the_exposed_sky_of_a_night_frame_for_every_ray():
    luts = sky_lut.load_luts(ROOT + "/data")
    sun, m = _night()
    lighting = sky.frame_lighting(sun, np.array([0.0, 0.0, -1.0]), 0.0, 0.8, 0.0, luts, equatorial_matrix=m)
    dirs = hemisphere(64)
    eq = celestial.world_to_equatorial(dirs, m)
    want = lighting.scale * N.night_sky_glow(dirs, sun, eq)
    for camera in (True, False):
        got = sky.sky_radiance(dirs, lighting.frame, luts, camera=camera)
        assert np.all(got >= want * (1 - 1e-9))                   # the glow, plus the (dark) LUT sky
        assert float((want @ Y).mean()) > 0.5 * float((got @ Y).mean())
    # an overcast deck hides it with the stars; without a star frame there is none
    covered = sky.frame_lighting(sun, np.array([0.0, 0.0, -1.0]), 0.0, 0.8, 1.0, luts, equatorial_matrix=m)
    assert sky.night_glow(dirs, covered.frame) == pytest.approx(0.0) or np.all(sky.night_glow(dirs, covered.frame) == 0)
    bare = sky.frame_lighting(sun, np.array([0.0, 0.0, -1.0]), 0.0, 0.8, 0.0, luts)
    assert sky.night_glow(dirs, bare.frame) == 0.0


def test_night_brightness_brightens_nights_only():
    night, full_moon, day = (-40.0, -30.0, 0.0), (-40.0, 60.0, 1.0), (40.0, -30.0, 0.0)
    base = {k: float(exposure.auto_exposure_ev(*v)) for k, v in (("night", night), ("moon", full_moon), ("day", day))}
    plus = {k: float(exposure.auto_exposure_ev(*v, night_brightness_ev=2.0))
            for k, v in (("night", night), ("moon", full_moon), ("day", day))}
    assert plus["night"] == pytest.approx(base["night"] - 2.0)   # a brighter night: 2 EV less exposure
    assert plus["day"] == pytest.approx(base["day"])
    assert -2.0 < plus["moon"] - base["moon"] < 0.0               # a high full Moon gets part of it
    assert plus["moon"] < plus["night"] + 4.0 and base["moon"] > base["night"]   # full Moon still brighter
    ev = np.linspace(-12.0, 4.0, 1601)
    w = exposure.night_weight(ev)
    assert w[0] == 1.0 and w[-1] == 0.0 and np.all(np.diff(w) <= 0) and np.abs(np.diff(w)).max() < 0.01
