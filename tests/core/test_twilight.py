"""Twilight against measurements: the reference atmosphere and the shipped sky tables, sun 0 to -12 deg.

Outside numbers (what was measured, not another model):
- Horizontal illuminance of a clear sky: the Explanatory Supplement to the Astronomical Almanac
  (Seidelmann 1992, pp. 490-493; a fit to the U.S. Navy's measured natural illumination), as
  tabulated by P. Schlyter ("Radiometry and photometry in astronomy", sec. 10): log10 E = 2.28,
  1.48, 0.53, -0.46, -1.38, -2.09 at -2, -4, -6, -8, -10, -12 deg; the AMS Glossary of Meteorology
  ("civil twilight": ~3.5-2 lux at its end; "nautical twilight": to ~0.008 lux) agrees.
- Zenith luminance: Koomen, Lock, Packer, Scolnik, Tousey & Hulburt 1952, "Measurements of the
  brightness of the twilight sky", JOSA 42, 353, Table II (Maryland, near sea level): 0.06, 0.0015,
  0.00012 candles/ft^2 at -6, -9, -12 deg; and Patat, Ugolnikov & Postylyakov 2006, "UBVRI twilight
  sky brightness at ESO-Paranal", A&A 455, 385, their quadratic fits m = a0 + a1 (z - 95) +
  a2 (z - 95)^2 (z = 90 - h, valid 95-105 deg), V: 11.84, 1.518, -0.057, converted with
  L = 1.08e5 x 10^(-0.4 m) cd m^-2 (+-15 % with the spectrum: Bara et al. 2020, MNRAS 493, 2429).
  Koomen's abstract: from -3 to -11 deg "the entire sky changed in brightness at about the same rate
  of a factor of 10 for each 2 deg change". Paranal (2635 m) is ~30 % darker than low sites.
- Zenith colour: Patat et al. 2006's B and R fits (B: 11.84, 1.411, -0.041; R: 11.40, 1.567,
  -0.064) against the Sun's B-V = 0.65, V-R = 0.52 (their Fig. 8): the zenith is bluer than the
  Sun through civil and nautical twilight; Lee, Meyer & Hoeppe 2011 (Appl. Opt. 50, F162) and
  Hulburt 1953: mostly by ozone's Chappuis absorption.

The tolerances are what the measurements can promise against each other: the illuminance sources
agree within ~12-25 %, the zenith sources within ~25 % (plus the 30 % site difference and the 15 %
of the magnitude conversion); in civil twilight the state of the aerosols (Blender's default air is
very clean) matters most, so there the bound is half a stop. Before the molecular profile above
30 km became the 1976 standard's, the reference gave 2.4 lx and 0.27 cd m^-2 at -6 deg, 0.0041 lx at
-12 (x0.5): every bound below except civil twilight's would have failed.

Known and stated, not hidden: the zenith is 0.3-0.7 mag bluer in B-V than Paranal's (its V-R is
within 0.2 mag): the test bounds that excess at 0.75 mag so it cannot grow unnoticed.
"""
import math

import numpy as np
import pytest

from core import atmosphere as A, sky, sky_lut
from conftest import ROOT, hemisphere

Y709 = np.array([0.2126, 0.7152, 0.0722])
LM_PER_W = 683.0

# Explanatory Supplement / Schlyter: log10 lux at sun elevation (deg)
ES_LOG_LUX = {-2: 2.28, -4: 1.48, -6: 0.53, -8: -0.46, -10: -1.38, -12: -2.09}
# Koomen et al. 1952, Table II, zenith, candles per square foot
KOOMEN_C_FT2 = {-6: 0.06, -9: 0.0015, -12: 0.00012}
CD_M2_PER_C_FT2 = 10.7639
PATAT = {"B": (11.84, 1.411, -0.041), "V": (11.84, 1.518, -0.057), "R": (11.40, 1.567, -0.064)}
SUN_B_V, SUN_V_R = 0.65, 0.52


def patat_mag(band, el):
    a0, a1, a2 = PATAT[band]
    x = (90.0 - el) - 95.0
    return a0 + a1 * x + a2 * x * x


def patat_zenith_cd_m2(el):
    return 1.08e5 * 10.0 ** (-0.4 * patat_mag("V", el))


def passband(centre_nm, fwhm_nm):
    """Gaussian stand-ins for the Johnson-Cousins B, V, R responses on the reference's 20-nm bins
    (the colours are taken relative to the Sun's through the same bands, so the shape cancels to
    first order)."""
    s = fwhm_nm / (2.0 * math.sqrt(2.0 * math.log(2.0)))
    return np.exp(-0.5 * ((A.WAVELENGTHS_NM - centre_nm) / s) ** 2)


BANDS = {"B": passband(436.0, 94.0), "V": passband(545.0, 85.0), "R": passband(641.0, 150.0)}


@pytest.fixture(scope="module")
def atm():
    return A.Atmosphere(A.AtmosphereParams())      # the default quality: what `make luts` fits


@pytest.fixture(scope="module")
def luts():
    return sky_lut.load_luts(f"{ROOT}/data")


ZENITH = np.array([[0.0, 0.0, 1.0]])


def test_molecules_follow_the_1976_standard_atmosphere_aloft():
    # U.S. Standard Atmosphere 1976, Table I, density in kg m^-3 at geometric altitude (km)
    table = {0: 1.2250, 10: 4.1351e-1, 20: 8.8910e-2, 30: 1.8410e-2, 40: 3.9957e-3, 50: 1.0269e-3,
             60: 3.0968e-4, 70: 8.2829e-5, 80: 1.8458e-5, 86: 6.958e-6}
    z = np.array(sorted(table), float)
    np.testing.assert_allclose(A.us_standard_1976_density(z) * 1.2250, [table[k] for k in sorted(table)], rtol=2e-4)
    # the reference's molecules: Blender's profile below the join, the standard's shape above it
    h = np.array([0.0, 5.0, 20.0, A.MOLECULAR_JOIN_KM])
    np.testing.assert_allclose(A.molecular_density(h), np.exp(-0.07771971 * h ** 1.16364243), rtol=1e-12)
    hi = np.array([40.0, 50.0, 60.0, 70.0, 80.0])
    shape = A.molecular_density(hi) / A.molecular_density(A.MOLECULAR_JOIN_KM)
    np.testing.assert_allclose(shape, A.us_standard_1976_density(hi) / A.us_standard_1976_density(30.0), rtol=1e-12)
    # continuous at the join, and the whole column within 0.5 % of Blender's (the day sky is kept)
    eps = 1e-9
    assert A.molecular_density(A.MOLECULAR_JOIN_KM + eps) == pytest.approx(A.molecular_density(A.MOLECULAR_JOIN_KM), rel=1e-6)
    hh = np.linspace(0.0, 100.0, 200001)
    ours = np.trapezoid(A.molecular_density(hh), hh)
    blender = np.trapezoid(np.exp(-0.07771971 * hh ** 1.16364243), hh)
    assert ours / blender == pytest.approx(1.0, abs=0.005)


def reference_horizontal_lux(atm, el):
    return float(np.asarray(atm.ground_irradiance(el, space="XYZ"))[1]) * LM_PER_W


def test_reference_horizontal_illuminance_matches_the_explanatory_supplement(atm):
    for el, log_lux in ES_LOG_LUX.items():
        ratio = reference_horizontal_lux(atm, el) / 10.0 ** log_lux
        bound = math.sqrt(2.0) if el > -5 else 1.25          # civil twilight: the aerosols' half stop
        assert 1.0 / bound < ratio < bound, (el, ratio)


def test_reference_zenith_luminance_matches_koomen_and_patat(atm):
    def zenith(el):
        return float(atm.sky_radiance(el, ZENITH, space="XYZ")[0][1]) * LM_PER_W
    for el, c_ft2 in KOOMEN_C_FT2.items():
        assert 0.6 < zenith(el) / (c_ft2 * CD_M2_PER_C_FT2) < 1.5, (el, "Koomen")
    for el in (-6.0, -8.0, -10.0, -12.0):
        assert 0.6 < zenith(el) / patat_zenith_cd_m2(el) < 1.5, (el, "Patat")
    # Koomen: about a factor of 10 per 2 degrees through the deepening twilight (Patat: 7-11)
    for el in (-4.0, -6.0, -8.0):
        assert 5.0 < zenith(el) / zenith(el - 2.0) < 16.0, el


def test_reference_zenith_is_bluer_than_the_sun_as_measured(atm):
    sun = atm.solar

    def colour(el, a, b):
        z = atm.sky_radiance(el, ZENITH, space="SPECTRAL")[0]
        flux = lambda s, band: float((s * BANDS[band]).sum())       # noqa: E731
        return -2.5 * math.log10(flux(z, a) / flux(z, b) / (flux(sun, a) / flux(sun, b)))
    for el in (-5.0, -6.0, -8.0, -10.0, -12.0):
        measured_bv = patat_mag("B", el) - patat_mag("V", el) - SUN_B_V      # -0.62 .. -0.83
        measured_vr = patat_mag("V", el) - patat_mag("R", el) - SUN_V_R      # -0.08 .. -0.16
        bv, vr = colour(el, "B", "V"), colour(el, "V", "R")
        assert bv < -0.5, (el, bv)                                 # blue hour: bluer than the Sun
        assert measured_bv - 0.75 < bv < measured_bv + 0.25, (el, bv, measured_bv)
        assert abs(vr - measured_vr) < 0.2, (el, vr, measured_vr)


def test_ozone_makes_the_twilight_zenith_blue():
    # Hulburt 1953, Lee et al. 2011: the Chappuis bands, not molecular scattering alone
    # (the band takes out the middle of the spectrum: V is absorbed more than B and than R)
    def bv(ozone):
        atm = A.Atmosphere(A.AtmosphereParams(ozone_density=ozone), quality="test")
        z = atm.sky_radiance(-6.0, ZENITH, space="SPECTRAL")[0]
        return -2.5 * math.log10(float((z * BANDS["B"]).sum()) / float((z * BANDS["V"]).sum()))
    with_ozone, without = bv(1.0), bv(0.0)
    print("B-V at the zenith, sun -6 deg: with ozone %.2f, without %.2f" % (with_ozone, without))
    assert with_ozone < without - 0.3


def es_polynomial_lux(el):
    """The Explanatory Supplement's fit itself, log10 E = L0 + L1 x + L2 x^2 + L3 x^3, x = h / 90
    (continuous between the tabulated elevations; the table above is its values)."""
    x = el / 90.0
    for lo, hi, c in ((-5.0, -0.8, (2.88, 21.81, -258.11, -858.36)), (-12.0, -5.0, (2.70, 12.17, -431.69, -1899.83))):
        if lo < el <= hi:
            return 10.0 ** (c[0] + c[1] * x + c[2] * x * x + c[3] * x ** 3)
    raise ValueError(el)


def test_shipped_tables_give_the_measured_twilight(luts):
    """What the renderers draw (core.sky over the committed tables), not only the reference, every
    0.25 deg from -12 to -2 and at random elevations between: ground within 0.91-1.14 of the
    almanac's fit from -12 to -4 (measured), the zenith 0.71-0.84 of Patat's from -12 to -5."""
    dirs = hemisphere(160)
    rng = np.random.default_rng(11)
    elevations = np.concatenate([np.arange(-11.75, -2.0, 0.25), rng.uniform(-11.9, -2.1, 12)])
    for el in elevations:
        s = math.radians(el)
        frame = sky.sky_frame(np.array([0.0, math.cos(s), math.sin(s)]), 0.8, luts)
        lux = math.pi * float(np.mean(sky.clear_sky(dirs, frame, luts) @ Y709)) * LM_PER_W
        ratio = lux / es_polynomial_lux(el)
        bound = math.sqrt(2.0) if el > -4.0 else 1.2      # measured 0.91-1.14 below -4
        assert 1.0 / bound < ratio < bound, (el, ratio)
        if el <= -5.0:                       # Patat's fit holds from 5 deg below the horizon
            zen = float(sky.clear_sky(ZENITH, frame, luts)[0] @ Y709) * LM_PER_W
            assert 0.6 < zen / patat_zenith_cd_m2(el) < 1.5, (el, zen)
