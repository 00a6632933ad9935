"""Tests for core.exposure: the calibration (key luminance -> 0.18), the automatic EV's published key
values, monotonicity and smoothness, and the illuminance model behind it.

Key values (EV100): the brief of issue 3 and the classic EV tables (sunny 16 rule: EV 15 in full sun;
heavy to light overcast 12-13; full Moon -2 to -3; starlight -5 to -6); sunset ~8. Illuminances:
the classic natural-illumination figures quoted in core/exposure.py's docstring.
"""
import numpy as np
import pytest

from core import exposure as X


def test_exposure_scale_maps_the_key_to_018():
    ev = np.linspace(-8.0, 17.0, 51)
    np.testing.assert_allclose(X.exposure_scale(ev) * X.key_luminance_y(ev), 0.18, rtol=1e-12)
    assert float(X.exposure_scale(0.0)) == pytest.approx(0.18 * 100 * 683 / 12.5)
    np.testing.assert_allclose(X.ev_from_luminance_y(X.key_luminance_y(ev)), ev, atol=1e-12)
    # EV 15 is a 5120 cd/m^2 key (S = 100, K = 12.5): 2^15 * 12.5 / 100
    assert float(X.key_luminance_y(15.0)) * 683 == pytest.approx(4096.0)


@pytest.mark.parametrize("args,lo,hi", [
    ((60.0, -30.0, 0.0, 0.0), 14.5, 15.7),      # clear, high Sun
    ((90.0, -30.0, 0.0, 0.0), 15.0, 16.0),
    ((45.0, -30.0, 0.0, 1.0), 12.0, 13.0),      # full overcast
    ((60.0, -30.0, 0.0, 1.0), 12.5, 13.3),
    ((0.0, -30.0, 0.0, 0.0), 7.3, 8.5),         # sunset
    ((-18.0, 60.0, 1.0, 0.0), -3.0, -2.0),      # high full Moon
    ((-18.0, 40.0, 0.5, 0.0), -5.0, -3.5),      # quarter Moon
    ((-18.0, -30.0, 0.0, 0.0), -6.0, -5.0),     # starlight
])
def test_key_values(args, lo, hi):
    assert lo <= float(X.auto_exposure_ev(*args)) <= hi


def test_monotone_and_smooth_in_sun_elevation():
    h = np.linspace(-40.0, 90.0, 13001)          # 0.01 deg steps
    for moon_el, k, o in ((-30.0, 0.0, 0.0), (45.0, 1.0, 0.0), (-30.0, 0.0, 1.0), (20.0, 0.3, 0.5)):
        ev = X.auto_exposure_ev(h, moon_el, k, o)
        assert np.all(np.diff(ev) >= -1e-12)
        assert np.max(np.abs(np.diff(ev))) < 0.02    # no jumps: < 2 EV per degree anywhere
    # during the day the Sun dominates: strictly increasing
    ev = X.auto_exposure_ev(h, -30.0, 0.0, 0.0)
    assert np.all(np.diff(ev)[h[1:] > -17] > 0)


def test_monotone_in_the_moon_and_overcast():
    m = np.linspace(-20.0, 90.0, 221)
    for k in (0.1, 0.5, 1.0):
        assert np.all(np.diff(X.auto_exposure_ev(-20.0, m, k)) >= 0)
    k = np.linspace(0.0, 1.0, 101)
    assert np.all(np.diff(X.auto_exposure_ev(-20.0, 50.0, k)) >= 0)
    o = np.linspace(0.0, 1.0, 101)
    assert np.all(np.diff(X.auto_exposure_ev(40.0, -30.0, 0.0, o)) < 0)    # clouds darken the day


def test_compensation_and_the_night_knee():
    assert float(X.auto_exposure_ev(30.0, 0.0, 0.5, 0.2, 1.5)) == pytest.approx(
        float(X.auto_exposure_ev(30.0, 0.0, 0.5, 0.2)) + 1.5)
    assert float(X.night_adaptation_ev(8.0)) == pytest.approx(8.0, abs=1e-3)    # the identity by day
    assert float(X.night_adaptation_ev(15.0)) == pytest.approx(15.0, abs=1e-5)
    lo = X.night_adaptation_ev(np.array([-20.0, -19.0]))
    assert lo[1] - lo[0] == pytest.approx(X.NIGHT_SLOPE, abs=1e-4)            # compressed far below the knee
    assert np.all(np.isfinite(X.night_adaptation_ev(np.array([-1e4, 1e4]))))


@pytest.mark.parametrize("h,lux,rel", [
    (90.0, 117000.0, 0.1), (30.0, 50000.0, 0.15), (10.0, 11000.0, 0.2), (0.0, 500.0, 0.01),
    (-6.0, 3.4, 0.05), (-12.0, 0.01, 0.2),
])
def test_clear_sky_illuminance_table(h, lux, rel):
    assert float(X.clear_sky_illuminance_lux(h)) == pytest.approx(lux, rel=rel)


def test_moonlight_and_the_sun_to_moon_ratio():
    full = float(X.clear_sky_illuminance_lux(-30.0, 60.0, 1.0) - X.clear_sky_illuminance_lux(-30.0))
    assert full == pytest.approx(0.25, rel=0.1)
    day = float(X.clear_sky_illuminance_lux(60.0) - X.clear_sky_illuminance_lux(-30.0) - X.SUNSET_LUX * 2.49)
    assert day / full == pytest.approx(400000, rel=0.03)
