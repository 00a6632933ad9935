"""The user-defined ground below the horizon (the talk's sky cube map: "lower hemisphere is
user-defined ground, lit by sky/sun as diffuse material"): core.sky.sky_frame scales the tables'
albedo-0.3 ground by the user's albedo with the air's spherical albedo, checked against the
reference atmosphere computed for other albedos."""
import os

import numpy as np
import pytest

from core import atmosphere, sky, sky_lut

DATA = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "data")

DOWN = np.array([[0.0, 0.0, -1.0]])


@pytest.fixture(scope="module")
def luts():
    return sky_lut.load_luts(DATA)


@pytest.fixture(scope="module")
def reference():
    """Ground radiance straight down (what the ground table holds) for albedo 0.3 / 0.1 / 0.8."""
    out = {}
    for a in (0.3, 0.1, 0.8):
        atm = atmosphere.Atmosphere(atmosphere.AtmosphereParams(ground_albedo=a), quality="test")
        out[a] = np.array([atm.sky_radiance(el, DOWN)[0] for el in (2.0, 10.0, 30.0, 60.0)])
    return out


@pytest.mark.parametrize("albedo", [0.1, 0.8])
def test_ground_of_another_albedo_matches_the_reference_atmosphere(reference, albedo):
    """The ratio of the ground's radiance to the 0.3 ground's: the scaling of sky_frame against the
    reference atmosphere recomputed with that albedo (spectral, multiply scattering), within 1 %
    at every sun elevation (plain albedo / 0.3 is off by up to 11 % at 0.8 in blue)."""
    s = np.asarray(sky_lut.SPHERICAL_ALBEDO_RGB)
    a0 = sky_lut.TABLE_GROUND_ALBEDO
    model = (albedo / a0) * (1.0 - a0 * s) / (1.0 - albedo * s)
    measured = reference[albedo] / reference[a0]
    np.testing.assert_allclose(measured, np.broadcast_to(model, measured.shape), rtol=0.01)
    plain = albedo / a0
    assert np.abs(measured / plain - 1.0).max() > 0.03          # the coupling is worth modelling


def test_sky_frame_ground_follows_the_albedo(luts):
    sun = np.array([0.3, 0.2, 0.5])
    base = sky.sky_frame(sun, 0.8, luts, overcast_zenith_rgb=(1.0, 1.0, 1.0))
    same = sky.sky_frame(sun, 0.8, luts, overcast_zenith_rgb=(1.0, 1.0, 1.0), ground_albedo=(0.3, 0.3, 0.3))
    np.testing.assert_allclose(same.ground_rgb, base.ground_rgb, rtol=1e-12)
    np.testing.assert_allclose(base.overcast_ground_rgb, np.full(3, 0.3 * 7.0 / 9.0), rtol=1e-12)
    snow = sky.sky_frame(sun, 0.8, luts, overcast_zenith_rgb=(1.0, 1.0, 1.0), ground_albedo=(0.9, 0.9, 0.9))
    assert np.all(snow.ground_rgb > 3.0 * base.ground_rgb)
    np.testing.assert_allclose(snow.overcast_ground_rgb, np.full(3, 0.9 * 7.0 / 9.0), rtol=1e-12)
    grass = sky.sky_frame(sun, 0.8, luts, ground_albedo=(0.1, 0.3, 0.05))
    assert grass.ground_rgb[1] > grass.ground_rgb[0] and grass.ground_rgb[1] > grass.ground_rgb[2]
    # the sky above the horizon does not change: only the views below it
    view = np.array([[0.0, 0.6, 0.8], [0.0, 0.6, -0.8]])
    a = sky.clear_sky(view, base, luts)
    b = sky.clear_sky(view, snow, luts)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_allclose(b[1], snow.ground_rgb, rtol=1e-6)


@pytest.mark.parametrize("bad", [float("nan"), -1.0, 7.0, (np.inf, 0.2, -np.inf), 0.5])
def test_bad_albedo_gives_a_sensible_ground(luts, bad):
    frame = sky.sky_frame(np.array([0.3, 0.2, 0.5]), 0.8, luts, overcast_zenith_rgb=(1.0, 1.0, 1.0),
                          ground_albedo=bad)
    assert np.all(np.isfinite(frame.ground_rgb)) and np.all(frame.ground_rgb >= 0.0)
    assert np.all(sky.ground_albedo_rgb(bad) >= 0.0) and np.all(sky.ground_albedo_rgb(bad) <= 1.0)
