"""The reference atmosphere: a spectral, spherical, multiply-scattering ray tracer of Blender's sky.

This is the "ray-traced sky" of the talk ("Rendering Techniques of Final Fantasy XV", SIGGRAPH
2016, Atmospheric Scattering (Sky): "Ray-trace sky (inscatter) ... A least squares fitting"): the
LUTs of core.sky_lut and core.aerial are fitted to it, and `make bench-sky` scores Blender's own
Sky Texture against it. Its atmosphere is Blender 5.3's "Multiple Scattering" sky
(intern/sky/source/sky_multiple_scattering.cpp, Fernando Garcia Linan 2022, MIT; read, not
copied): a spherical Earth of radius 6371 km under 100 km of air; molecular (Rayleigh)
scattering 6.605e-3, 1.067e-2, 1.842e-2, 3.156e-2 per km at 630/560/490/430 nm with the altitude
profile exp(-0.07771971 h^1.16364243) below 30 km and, above, the shape of the U.S. Standard
Atmosphere 1976 joined to it (`molecular_density`: Blender's fit falls to 0.2-0.4 of the real air
at 60-80 km, where the twilight sky is scattered; this one change is not Blender's, and it brings
the twilight to the measured illuminance and zenith luminance, tests/core/test_twilight.py) and
the phase 3/(16 pi) (1 + cos^2); ozone absorption
cross sections 3.472e-25, 3.914e-25, 1.349e-25, 1.103e-26 m^2 times 334.5 (Dobson) times the
log-normal profile 3.78547397e20 exp(-(ln h - 3.22261)^2 5.5555 - ln h) (a column of ~354 DU);
aerosol scattering and absorption cross sections 1.5908e-22, 1.7711e-22, 2.0942e-22, 2.4033e-22
and 2.8722e-24, 4.6168e-24, 7.9706e-24, 1.3578e-23 times the density 1.3681e20 (exp(-h/0.73) +
2e6/1.3681e20) (h in km, coefficients per km), the Henyey & Greenstein (1941) phase with g = 0.8;
a Lambertian ground of albedo 0.3; and Blender's knobs scale air (molecular scattering),
aerosols and ozone, the observer's altitude being clamped to >= 1 m as Blender does.

Spectral model: 21 wavelength bins of 20 nm centred on 380..780 nm (`WAVELENGTHS_NM`); every
spectral quantity is the mean of its model over the bin. Blender's 4-wavelength constants are
extended physically and reproduced exactly at 630/560/490/430 nm: molecular scattering by the
least-squares power law through the four values (lambda^-4.09) and aerosol cross sections by
Angstrom power laws through theirs (scattering lambda^-1.10, absorption lambda^-4.07), each times
a smooth correction (log-linear in lambda between the four wavelengths, constant outside; within
1.5 % of 1 for the power laws) that makes the model pass through Blender's values; ozone by the
233 K cross sections of Serdyuchenko et al. (2014, Atmos. Meas. Tech. 7, 625; Gorshelev et al.
2014), 10-nm bin means as tabulated in Bruneton's precomputed_atmospheric_scattering (2017,
atmosphere/demo/demo.cc), times the same kind of correction (x1.00 at 560-630 nm, x1.6 at
430-490 nm where Blender's values are narrow-band samples of the band's fine structure). The
solar spectrum is the ASTM G173-03 extraterrestrial (ETR) column at 1 nm (SMARTS 2.9.2; the copy
in pvlib-python's data folder), bin-averaged; it is NOT bent to Blender's four values: its 20-nm
means are within 2 % of them at 630/560/490 nm, but Blender's 1.307 at 430 nm sits in the
Fraunhofer G band (G173: 1.212 at 430 nm, 1.099 at 431 nm) while the 420-440 nm mean is 1.65.

Colour: XYZ = sum over bins of L_lambda times the bin integral of the CIE 1931 2-degree
colour-matching functions, here the multi-lobe Gaussian fit of Wyman, Sloan & Shirley (2013,
JCGT 2(2), "Simple Analytic Approximations to the CIE XYZ Color Matching Functions"), so Y is
luminance / 683 in W m^-2 sr^-1 (Blender's sky units before its own XYZ -> RGB); RGB is linear
Rec.709 / sRGB (D65) through the IEC 61966-2-1 matrix (the one tools/sky_render.py uses).

Method (after Bruneton & Neyret 2008, "Precomputed Atmospheric Scattering", and Bruneton 2017):
column densities of the three profiles in a 2D table over (r, mu) with Bruneton's 2017
parameterisation (Gauss-Legendre along each ray, split at its lowest point; interpolated in the
logarithm). Single scattering by ray marching each view ray exactly: nodes dense toward the
ray's lowest point, the sun's transmittance per node from the table, Earth's shadow (a node
whose sun ray meets the ground gets no direct light), and each segment integrated in closed form
for a transmittance and densities exponential in distance and a source linear in distance (a
generalisation of Hillaire's 2015 energy-conserving step, "Physically Based Sky, Atmosphere and
Cloud Rendering in Frostbite"). Rays that meet the ground add the Lambertian ground lit by the
transmitted sun (order 1) and by the sky irradiance of order n - 1 (order n): a ground reflection
counts as an order, as a scattering does. Orders 2..N explicitly, on a coarse grid of the
radiance field over (altitude, sun elevation, view zenith cosine, view azimuth from the sun):
the scattering density J_n = beta_R A_R + beta_M A_M with A_c = integral of P_c(w.w') L_{n-1}(w')
dw' as matrix products over a Gauss-Legendre x uniform-azimuth sphere (phase functions
integrated over each quadrature cell, so every row conserves energy; for order 2 the product of
the outgoing phase and the single-scattering phase P(w'.sun) is integrated over sub-cells, the
phase-free single scattering being smooth), then L_n by ray marching J_n along each grid ray, A
interpolated at each node's local (r, mu_s, mu, phi) (quadrilinearly in its logarithm: exact for
the exponential fall of the twilight field) and multiplied by the node's exact densities. The
view rays march the sum of A over the requested orders the same way. One precomputation per
parameter set serves every sun elevation and, through `Atmosphere.at_altitude`, every altitude.

Accuracy (measured; see tests/core/test_atmosphere.py): optical depths within 1e-7 of the
analytic exponential-atmosphere values and 2e-4 of Chapman's function; single scattering within
0.2 % of a direct altitude quadrature; N = 8 orders by default: the last adds <= 0.03 % of the
sky's luminance by day and 0.13 % at -18 degrees (order 5 would still add 0.8 % at noon and 1.3 %
at -10 degrees; at 380 nm the orders fall only by ~0.5 each and order 8 adds 0.5 %); fluxes
within ~1.5 % of a plane-parallel Monte Carlo of the same column; the multiple-scattering field
within ~0.2 % (rms over the sky, by day), 1.5 % (-6 degrees) and 4 % (-10 degrees) of a grid 1.4-2
times finer in every dimension.
Limitations: no sun or moon disk (`sun_irradiance` is the direct beam), no refraction (the bent
sun rays would brighten the twilight a little further; addon/evaluation.py indexes the sky by the
sun's apparent elevation, so adding it here would count it twice), no
polarisation, a single-layer Lambertian ground of constant albedo, and a point sun (its shadow
edge and the horizon are sharp).

Conventions: km for lengths, W m^-2 nm^-1 for spectral irradiance and W m^-2 sr^-1 nm^-1 for
spectral radiance; XYZ and RGB are their colour-matching integrals (W m^-2 sr^-1, Y = luminance /
683; RGB may go slightly negative where a colour lies outside Rec.709, e.g. the low sun). View
directions are unit vectors in the observer's frame, +Z up, the sun at azimuth +Y:
sun_dir = (0, cos el, sin el). Pure numpy; no Blender imports.
"""
from dataclasses import dataclass, replace

import numpy as np

from . import colour

__all__ = [
    "WAVELENGTHS_NM", "BIN_WIDTH_NM", "AtmosphereParams", "Atmosphere",
    "EARTH_RADIUS_KM", "ATMOSPHERE_THICKNESS_KM", "TOP_RADIUS_KM",
    "BLENDER_WAVELENGTHS_NM", "BLENDER_MOLECULAR_SCATTERING_PER_KM", "BLENDER_OZONE_CROSS_SECTION_M2",
    "BLENDER_AEROSOL_SCATTERING_CROSS_SECTION", "BLENDER_AEROSOL_ABSORPTION_CROSS_SECTION",
    "BLENDER_SUN_SPECTRAL_IRRADIANCE_W_M2_NM", "XYZ_TO_REC709",
    "molecular_scattering_per_km", "aerosol_scattering_cross_section", "aerosol_absorption_cross_section",
    "ozone_cross_section_m2", "solar_irradiance_w_m2_nm", "cie_1931_cmf", "CMF_BIN_WEIGHTS_NM",
    "profile_densities", "molecular_density", "us_standard_1976_density", "MOLECULAR_JOIN_KM", "column_density_km", "phase_rayleigh", "phase_hg", "spectral_coefficients_per_km",
]

# ---------------------------------------------------------------------------------------------
# Blender 5.3's atmosphere (intern/sky/source/sky_multiple_scattering.cpp)
# ---------------------------------------------------------------------------------------------

EARTH_RADIUS_KM = 6371.0
ATMOSPHERE_THICKNESS_KM = 100.0
TOP_RADIUS_KM = EARTH_RADIUS_KM + ATMOSPHERE_THICKNESS_KM
BLENDER_WAVELENGTHS_NM = np.array([630.0, 560.0, 490.0, 430.0])
BLENDER_MOLECULAR_SCATTERING_PER_KM = np.array([6.605e-3, 1.067e-2, 1.842e-2, 3.156e-2])
BLENDER_OZONE_CROSS_SECTION_M2 = np.array([3.472e-25, 3.914e-25, 1.349e-25, 11.03e-27])
OZONE_MEAN_DOBSON = 334.5
OZONE_PROFILE_SCALE = 3.78547397e20
BLENDER_AEROSOL_ABSORPTION_CROSS_SECTION = np.array([2.8722e-24, 4.6168e-24, 7.9706e-24, 1.3578e-23])
BLENDER_AEROSOL_SCATTERING_CROSS_SECTION = np.array([1.5908e-22, 1.7711e-22, 2.0942e-22, 2.4033e-22])
AEROSOL_BASE_DENSITY = 1.3681e20
AEROSOL_BACKGROUND_DENSITY = 2e6
AEROSOL_HEIGHT_SCALE_KM = 0.73
BLENDER_SUN_SPECTRAL_IRRADIANCE_W_M2_NM = np.array([1.679, 1.828, 1.986, 1.307])
MIN_ALTITUDE_KM = 0.001                 # Blender clamps the observer to 1 m .. 99.999 km
MAX_ALTITUDE_KM = 99.999

# ---------------------------------------------------------------------------------------------
# spectral data
# ---------------------------------------------------------------------------------------------

WAVELENGTHS_NM = np.arange(380.0, 781.0, 20.0)          # bin centres; bins [c - 10, c + 10]
BIN_WIDTH_NM = 20.0

# Serdyuchenko et al. 2014 (233 K) ozone cross sections, m^2, mean over [l, l + 10) nm for
# l = 360, 370, ..., 830 (as tabulated by Bruneton 2017); placed at the bin centres l + 5.
_OZONE_TABLE_START_NM = 360.0
_OZONE_TABLE_M2 = np.array([
    1.18e-27, 2.182e-28, 2.818e-28, 6.636e-28, 1.527e-27, 2.763e-27, 5.52e-27, 8.451e-27,
    1.582e-26, 2.316e-26, 3.669e-26, 4.924e-26, 7.752e-26, 9.016e-26, 1.48e-25, 1.602e-25,
    2.139e-25, 2.755e-25, 3.091e-25, 3.5e-25, 4.266e-25, 4.672e-25, 4.398e-25, 4.701e-25,
    5.019e-25, 4.305e-25, 3.74e-25, 3.215e-25, 2.662e-25, 2.238e-25, 1.852e-25, 1.473e-25,
    1.209e-25, 9.423e-26, 7.455e-26, 6.566e-26, 5.105e-26, 4.15e-26, 4.228e-26, 3.237e-26,
    2.451e-26, 2.801e-26, 2.534e-26, 1.624e-26, 1.465e-26, 2.078e-26, 1.383e-26, 7.105e-27])

# ASTM G173-03 extraterrestrial spectral irradiance (W m^-2 nm^-1) at 360, 361, ..., 830 nm.
_G173_START_NM = 360.0
_G173_ETR_W_M2_NM = np.array("""
    1.089 0.9415 0.958 1.071 1.0716 1.097 1.286 1.2577 1.157 1.1944 1.2934 1.1811
    1.1444 1.0445 0.93442 0.985 1.124 1.1813 1.4144 1.226 1.152 1.249 0.95426 0.73603
    0.821 1.0802 0.99113 1.0354 1.0067 1.081 1.2519 1.3322 1.24 0.745 0.76675 1.245
    1.1626 0.652 1.301 1.6245 1.6885 1.752 1.814 1.74 1.763 1.715 1.666 1.63
    1.699 1.809 1.537 1.715 1.816 1.7392 1.7144 1.7688 1.815 1.766 1.685 1.749
    1.599 1.811 1.782 1.721 1.708 1.755 1.699 1.638 1.651 1.523 1.212 1.099
    1.822 1.6913 1.56 1.709 1.868 1.9 1.663 1.601 1.83 1.799 1.922 1.949
    1.8941 1.965 1.7557 1.99 2.014 2.001 2.069 2.142 2.047 1.8864 2.018 2.001
    2.063 2.077 2.032 2.012 1.9973 2.0639 2.078 2.084 2.015 1.984 2.021 1.931
    2.012 2.018 1.939 1.969 2.07 1.9882 2.012 2.08 2.012 2.025 2.086 2.04
    2.068 2.061 2.0623 2.031 1.989 1.979 1.601 1.789 1.935 1.8224 2.032 1.949
    1.856 1.983 1.9339 2.051 1.949 1.98 1.924 1.923 1.916 1.858 1.86 1.949
    1.833 1.9472 2.025 1.9354 1.88 1.965 1.91 1.941 1.989 1.866 1.824 1.875
    1.891 1.539 1.759 1.704 1.86 1.873 1.915 1.804 1.941 1.928 1.874 1.641
    1.88 1.969 1.892 1.995 1.958 1.747 1.869 1.895 1.974 1.824 1.913 1.864
    1.8 1.734 1.888 1.851 1.919 1.874 1.8609 1.882 1.826 1.88 1.863 1.859
    1.896 1.842 1.878 1.889 1.857 1.812 1.853 1.755 1.786 1.89 1.801 1.871
    1.836 1.849 1.75 1.868 1.859 1.831 1.828 1.762 1.872 1.881 1.873 1.834
    1.818 1.862 1.799 1.816 1.834 1.833 1.852 1.863 1.854 1.836 1.792 1.838
    1.821 1.624 1.7218 1.809 1.788 1.792 1.789 1.778 1.796 1.806 1.772 1.764
    1.77 1.742 1.715 1.749 1.779 1.773 1.758 1.762 1.751 1.734 1.724 1.712
    1.736 1.71 1.655 1.712 1.664 1.641 1.702 1.709 1.711 1.724 1.6784 1.682
    1.667 1.644 1.64 1.693 1.693 1.687 1.665 1.659 1.5901 1.674 1.637 1.652
    1.6093 1.661 1.665 1.653 1.613 1.61 1.609 1.625 1.614 1.627 1.591 1.606
    1.602 1.551 1.526 1.613 1.591 1.598 1.575 1.523 1.3233 1.384 1.539 1.542
    1.558 1.566 1.571 1.563 1.554 1.567 1.555 1.5354 1.5348 1.558 1.534 1.529
    1.506 1.517 1.513 1.499 1.515 1.5 1.507 1.493 1.494 1.487 1.493 1.476
    1.466 1.465 1.433 1.472 1.476 1.478 1.479 1.468 1.454 1.458 1.457 1.435
    1.442 1.438 1.417 1.434 1.422 1.4131 1.3987 1.4095 1.4187 1.433 1.4138 1.404
    1.399 1.39 1.404 1.397 1.3818 1.3702 1.3819 1.3502 1.3694 1.365 1.357 1.301
    1.3487 1.348 1.36 1.351 1.3607 1.3465 1.3429 1.3444 1.337 1.2796 1.3357 1.3104
    1.3333 1.3108 1.339 1.3271 1.31 1.312 1.3 1.2646 1.283 1.2707 1.2649 1.2892
    1.2955 1.292 1.2892 1.289 1.2808 1.276 1.274 1.268 1.272 1.265 1.2809 1.2771
    1.261 1.2598 1.268 1.25 1.259 1.2487 1.246 1.2543 1.2566 1.2452 1.2 1.212
    1.231 1.2142 1.2146 1.2073 1.212 1.21 1.209 1.208 1.2102 1.2028 1.2014 1.2067
    1.193 1.1898 1.195 1.1896 1.181 1.1874 1.189 1.1877 1.18 1.1812 1.1704 1.1632
    1.15 1.1449 1.126 1.128 1.1427 1.158 1.1501 1.135 1.1248 1.1427 1.1422 1.1241
    1.1342 1.1001 1.1309 1.123 1.1162 1.098 1.11 1.1143 1.116 1.118 1.1174 1.1091
    1.105 1.1083 1.0861 1.0738 1.074 1.076 1.056 1.076 1.0715 1.0699 1.0759 1.0762
    1.0749 1.062 1.0563
""".split(), float)

# IEC 61966-2-1 (sRGB) / ITU-R BT.709, D65: linear Rec.709 from CIE XYZ (core.colour's)
XYZ_TO_REC709 = colour.XYZ_TO_REC709


def _as_nm(wavelength_nm):
    return np.asarray(wavelength_nm, float)


def _power_law_fit(lam_nm, values):
    """(value at 550 nm, exponent p) of the least-squares line through log(values) vs log(lam): v ~ lam^-p."""
    x = np.log(np.asarray(lam_nm, float) / 550.0)
    y = np.log(np.asarray(values, float))
    slope, intercept = np.polyfit(x, y, 1)
    return float(np.exp(intercept)), float(-slope)


def _power_law(fit):
    v550, p = fit
    return lambda lam: v550 * (_as_nm(lam) / 550.0) ** (-p)


MOLECULAR_POWER_LAW = _power_law_fit(BLENDER_WAVELENGTHS_NM, BLENDER_MOLECULAR_SCATTERING_PER_KM)
AEROSOL_SCATTERING_POWER_LAW = _power_law_fit(BLENDER_WAVELENGTHS_NM, BLENDER_AEROSOL_SCATTERING_CROSS_SECTION)
AEROSOL_ABSORPTION_POWER_LAW = _power_law_fit(BLENDER_WAVELENGTHS_NM, BLENDER_AEROSOL_ABSORPTION_CROSS_SECTION)


def _anchored(base, blender_values):
    ratios = np.log(blender_values / base(BLENDER_WAVELENGTHS_NM))

    def model(wavelength_nm):
        lam = _as_nm(wavelength_nm)
        return base(lam) * np.exp(np.interp(lam, BLENDER_WAVELENGTHS_NM[::-1], ratios[::-1]))
    model.correction_at_anchors = np.exp(ratios)
    return model


def _ozone_table_model(wavelength_nm):
    centres = _OZONE_TABLE_START_NM + 5.0 + 10.0 * np.arange(len(_OZONE_TABLE_M2))
    return np.interp(_as_nm(wavelength_nm), centres, _OZONE_TABLE_M2)


_molecular = _anchored(_power_law(MOLECULAR_POWER_LAW), BLENDER_MOLECULAR_SCATTERING_PER_KM)
_aerosol_sca = _anchored(_power_law(AEROSOL_SCATTERING_POWER_LAW), BLENDER_AEROSOL_SCATTERING_CROSS_SECTION)
_aerosol_abs = _anchored(_power_law(AEROSOL_ABSORPTION_POWER_LAW), BLENDER_AEROSOL_ABSORPTION_CROSS_SECTION)
_ozone = _anchored(_ozone_table_model, BLENDER_OZONE_CROSS_SECTION_M2)


def molecular_scattering_per_km(wavelength_nm):
    """Sea-level molecular scattering coefficient (per km, air_density 1) at a wavelength."""
    return _molecular(wavelength_nm)


def aerosol_scattering_cross_section(wavelength_nm):
    """Aerosol scattering cross section in Blender's units (times `AEROSOL_BASE_DENSITY` = per km at the ground)."""
    return _aerosol_sca(wavelength_nm)


def aerosol_absorption_cross_section(wavelength_nm):
    """Aerosol absorption cross section in Blender's units (times `AEROSOL_BASE_DENSITY` = per km at the ground)."""
    return _aerosol_abs(wavelength_nm)


def ozone_cross_section_m2(wavelength_nm):
    """Ozone absorption cross section (m^2): Serdyuchenko 233 K bin means, interpolated, through Blender's four."""
    return _ozone(wavelength_nm)


def solar_irradiance_w_m2_nm(wavelength_nm):
    """ASTM G173-03 extraterrestrial spectral irradiance (W m^-2 nm^-1), linear between its 1-nm samples."""
    lam = _G173_START_NM + np.arange(len(_G173_ETR_W_M2_NM))
    return np.interp(_as_nm(wavelength_nm), lam, _G173_ETR_W_M2_NM)


def cie_1931_cmf(wavelength_nm):
    """(x-bar, y-bar, z-bar) of the CIE 1931 2-degree observer, Wyman, Sloan & Shirley's multi-lobe fit; (..., 3)
    (core.colour's)."""
    return colour.cie_1931_cmf(_as_nm(wavelength_nm))


def _bin_mean(fn, step_nm=0.5):
    """Mean of fn over each bin [c - 10, c + 10] nm (trapezoid rule on a `step_nm` grid); (bins, ...)."""
    n = int(round(BIN_WIDTH_NM / step_nm))
    lam = WAVELENGTHS_NM[:, None] + np.linspace(-BIN_WIDTH_NM / 2, BIN_WIDTH_NM / 2, n + 1)[None, :]
    w = np.full(n + 1, 1.0 / n)
    w[[0, -1]] *= 0.5
    v = np.asarray(fn(lam), float)
    return np.tensordot(w, np.moveaxis(v, 1, 0), axes=(0, 0))


CMF_BIN_WEIGHTS_NM = _bin_mean(cie_1931_cmf) * BIN_WIDTH_NM          # (bins, 3): XYZ = L @ weights
SOLAR_BINS_W_M2_NM = _bin_mean(solar_irradiance_w_m2_nm, 1.0)
MOLECULAR_BINS_PER_KM = _bin_mean(molecular_scattering_per_km)
AEROSOL_SCATTERING_BINS = _bin_mean(aerosol_scattering_cross_section)
AEROSOL_ABSORPTION_BINS = _bin_mean(aerosol_absorption_cross_section)
OZONE_BINS_M2 = _bin_mean(ozone_cross_section_m2)

# ---------------------------------------------------------------------------------------------
# profiles, phases, geometry
# ---------------------------------------------------------------------------------------------


# U.S. Standard Atmosphere, 1976 (NOAA/NASA/USAF, NOAA-S/T 76-1562), below 86 km: geopotential
# base heights (km'), temperature lapse rates (K/km') of its seven layers, sea-level temperature
# and pressure, and its constants (earth radius for geopotential, g0, molar mass of air, gas constant).
_US76_BASE_KM = np.array([0.0, 11.0, 20.0, 32.0, 47.0, 51.0, 71.0])
_US76_LAPSE_K_KM = np.array([-6.5, 0.0, 1.0, 2.8, 0.0, -2.8, -2.0])
_US76_R0_KM, _US76_G0, _US76_M, _US76_RGAS = 6356.766, 9.80665, 0.0289644, 8.31432
_US76_EXPONENT = _US76_G0 * _US76_M / _US76_RGAS * 1e3                  # K per km' per unit ln p


def _us76_layer_bases():
    T, lnp = [288.15], [np.log(101325.0)]
    for i in range(len(_US76_BASE_KM) - 1):
        dh, L = _US76_BASE_KM[i + 1] - _US76_BASE_KM[i], _US76_LAPSE_K_KM[i]
        T1 = T[i] + L * dh
        lnp.append(lnp[i] - (_US76_EXPONENT * dh / T[i] if L == 0.0 else _US76_EXPONENT / L * np.log(T1 / T[i])))
        T.append(T1)
    return np.array(T), np.array(lnp)


_US76_BASE_T, _US76_BASE_LNP = _us76_layer_bases()


def us_standard_1976_density(h_km):
    """Air density of the U.S. Standard Atmosphere 1976 relative to its sea-level 1.2250 kg m^-3, at
    geometric altitude h (km): hydrostatic, ideal gas, its seven layers of constant lapse rate to
    86 km; above 86 km the last layer (-2 K/km') is continued (within 4 % of the 1976 tables at
    100 km, where the density is 5e-7 of the ground's)."""
    h = np.maximum(np.asarray(h_km, float), 0.0)
    H = _US76_R0_KM * h / (_US76_R0_KM + h)                                # geopotential km'
    i = np.clip(np.searchsorted(_US76_BASE_KM, H, side="right") - 1, 0, len(_US76_BASE_KM) - 1)
    T0, L, dH = _US76_BASE_T[i], _US76_LAPSE_K_KM[i], H - _US76_BASE_KM[i]
    T = T0 + L * dH
    isothermal = L == 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        dlnp = np.where(isothermal, -_US76_EXPONENT * dH / T0,
                        -_US76_EXPONENT / np.where(isothermal, 1.0, L) * np.log(T / T0))
    return np.exp(_US76_BASE_LNP[i] + dlnp - _US76_BASE_LNP[0]) * 288.15 / T


# Molecules follow Blender's profile below this height and the shape of the 1976 standard above it.
MOLECULAR_JOIN_KM = 30.0


def molecular_density(h_km):
    """Relative density of the scattering molecules: Blender's exp(-0.07771971 h^1.16364243) up to
    MOLECULAR_JOIN_KM, then the U.S. Standard Atmosphere 1976 scaled to join it continuously.
    Blender's fit holds the lower air, which makes the day sky (the column above 30 km is 1.5 % of
    the total; joined, the whole column changes by +0.2 %), but above 50 km it falls far below the
    real air (x0.61 at 50 km, x0.36 at 60, x0.22 at 70, x0.16 at 80 of the 1976 standard), and the
    twilight sky is scattered there: with Blender's profile the reference gave 2.4 lx on the ground
    and 0.27 cd m^-2 at the zenith with the sun at -6 degrees against 3.4 lx and 0.5-0.65 cd m^-2
    measured (tests/core/test_twilight.py)."""
    h = np.maximum(np.asarray(h_km, float), 0.0)
    blender = np.exp(-0.07771971 * np.minimum(h, MOLECULAR_JOIN_KM) ** 1.16364243)
    above = us_standard_1976_density(np.maximum(h, MOLECULAR_JOIN_KM)) / us_standard_1976_density(MOLECULAR_JOIN_KM)
    return np.where(h <= MOLECULAR_JOIN_KM, blender, blender * above)


def profile_densities(h_km):
    """Relative densities (..., 3) at altitude h (km): molecules (`molecular_density`), aerosols
    (1 at the ground), and Blender's ozone profile without its 3.78547397e20 scale (~0.04 at its
    25 km peak)."""
    h = np.maximum(np.asarray(h_km, float), 0.0)
    rayleigh = molecular_density(h)
    aerosol = np.exp(-h / AEROSOL_HEIGHT_SCALE_KM) + AEROSOL_BACKGROUND_DENSITY / AEROSOL_BASE_DENSITY
    log_h = np.log(np.maximum(h, 1e-4))
    ozone = np.exp(-(log_h - 3.22261) ** 2 * 5.55555555 - log_h)
    return np.stack([rayleigh, aerosol, ozone], -1)


def phase_rayleigh(nu):
    """Rayleigh phase function 3/(16 pi) (1 + nu^2), nu the cosine of the scattering angle (sr^-1)."""
    nu = np.asarray(nu, float)
    return 3.0 / (16.0 * np.pi) * (1.0 + nu * nu)


def phase_hg(nu, g):
    """Henyey-Greenstein phase function (1 - g^2) / (4 pi (1 + g^2 - 2 g nu)^1.5) (sr^-1)."""
    nu = np.asarray(nu, float)
    den = 1.0 + g * g - 2.0 * g * nu
    return (1.0 - g * g) / (4.0 * np.pi * den * np.sqrt(den))


def _dist_top(r, mu):
    disc = r * r * (mu * mu - 1.0) + TOP_RADIUS_KM ** 2
    return np.maximum(-r * mu + np.sqrt(np.maximum(disc, 0.0)), 0.0)


def _dist_ground(r, mu):
    """Distance to the ground along (r, mu), and whether the ray meets it."""
    disc = r * r * (mu * mu - 1.0) + EARTH_RADIUS_KM ** 2
    hits = (mu < 0.0) & (disc >= 0.0)
    return np.where(hits, np.maximum(-r * mu - np.sqrt(np.maximum(disc, 0.0)), 0.0), np.inf), hits


def _ray_extent(r, mu, max_distance_km=None):
    """(distance, meets_ground, clipped) of rays from radius r with zenith cosine mu."""
    d_top = _dist_top(r, mu)
    d_ground, hits = _dist_ground(r, mu)
    d = np.where(hits, d_ground, d_top)
    clipped = np.zeros_like(hits)
    if max_distance_km is not None:
        m = np.broadcast_to(np.asarray(max_distance_km, float), np.shape(d))
        clipped = m < d
        d = np.minimum(d, np.maximum(m, 0.0))
    return d, hits & ~clipped, clipped


def _horizon_mu(r):
    """Zenith cosine of the geometric horizon (the ray grazing the ground) seen from radius r."""
    return -np.sqrt(np.maximum(1.0 - (EARTH_RADIUS_KM / np.maximum(r, EARTH_RADIUS_KM)) ** 2, 0.0))


_GL_CACHE = {}


def _gauss01(n):
    if n not in _GL_CACHE:
        x, w = np.polynomial.legendre.leggauss(n)
        _GL_CACHE[n] = (0.5 * (x + 1.0), 0.5 * w)
    return _GL_CACHE[n]


def _radius_along(r0, mu, t):
    """Distance from the Earth's centre after t km along a ray from radius r0 with zenith cosine mu."""
    return np.sqrt(np.maximum(r0 * r0 + t * t + 2.0 * r0 * mu * t, 0.0))


def _column_along(r, mu, d, profile, nodes):
    """Integral of profile(altitude) over [0, d] along rays (r, mu): split at the lowest point and
    Gauss-Legendre in u on each part with t = t_low -+ L u^2 (dense where the air is)."""
    t_low = np.clip(-r * mu, 0.0, d)[..., None]
    span = (d[..., None] - t_low)
    u, w = _gauss01(nodes)
    t = np.concatenate([t_low * (1.0 - u * u), t_low + span * u * u], -1)
    wt = np.concatenate([t_low * 2.0 * u * w, span * 2.0 * u * w], -1)
    dens = np.asarray(profile(_radius_along(r[..., None], mu[..., None], t) - EARTH_RADIUS_KM), float)
    return np.einsum("...n,...nk->...k", wt, dens)


def column_density_km(r_km, mu, distance_km=None, profile=profile_densities, nodes=64):
    """Integral of `profile`(altitude) along rays from radius r_km with zenith cosine mu (km x density).

    Up to `distance_km` or the top of the atmosphere (or the ground, where the ray meets it).
    profile(h (...)) -> (..., K); returns (..., K)."""
    r, mu = np.broadcast_arrays(np.asarray(r_km, float), np.asarray(mu, float))
    d, _, _ = _ray_extent(r, mu, distance_km)
    return _column_along(r, mu, d, profile, nodes)


def _ab(x):
    """a(x) = int_0^1 e^{-xs} (1 - s) ds and b(x) = int_0^1 e^{-xs} s ds (any sign of x; x's dtype).

    Taylor series to x^4 where |x| < 0.1 (relative error < 1e-7), the closed forms elsewhere."""
    a = x * (1.0 / 720.0)
    a -= 1.0 / 120.0
    a *= x
    a += 1.0 / 24.0
    a *= x
    a -= 1.0 / 6.0
    a *= x
    a += 0.5
    b = x * (1.0 / 144.0)
    b -= 1.0 / 30.0
    b *= x
    b += 1.0 / 8.0
    b *= x
    b -= 1.0 / 3.0
    b *= x
    b += 0.5
    big = np.abs(x) >= 0.1
    if big.any():
        xb = x[big]
        em = np.expm1(-xb)
        inv = 1.0 / (xb * xb)
        a[big] = (xb + em) * inv
        b[big] = (-em - xb * (1.0 + em)) * inv
    return a, b


def _segment_weights(T0, dtau, rho0, rho1, dt):
    """Weights (w0, w1) of a segment's end values: int_0^dt T(s) rho(s) f(s) ds = w0 f(0) + w1 f(dt)
    exactly when T = T0 e^{-dtau s/dt} and rho = rho0 (rho1/rho0)^{s/dt} (exponential in distance)
    and f is linear. Arrays broadcast; the result has the dtype of T0 * dtau."""
    x = dtau + np.log(rho0 / rho1).astype(dtau.dtype)
    a, b = _ab(x)
    scale = T0 * (rho0 * dt).astype(dtau.dtype)
    return a * scale, b * scale


# ---------------------------------------------------------------------------------------------
# parameters and quality
# ---------------------------------------------------------------------------------------------


def spectral_coefficients_per_km(params):
    """(extinction (3, L), scattering (2, L)) per km at unit relative density of each profile of
    `profile_densities` (molecules, aerosols, ozone; the two scatterers), for an AtmosphereParams."""
    beta_r = MOLECULAR_BINS_PER_KM * params.air_density
    beta_ms = AEROSOL_SCATTERING_BINS * AEROSOL_BASE_DENSITY * params.aerosol_density
    beta_ma = AEROSOL_ABSORPTION_BINS * AEROSOL_BASE_DENSITY * params.aerosol_density
    beta_o = OZONE_BINS_M2 * OZONE_MEAN_DOBSON * OZONE_PROFILE_SCALE * params.ozone_density
    return np.stack([beta_r, beta_ms + beta_ma, beta_o]), np.stack([beta_r, beta_ms])


@dataclass(frozen=True)
class AtmosphereParams:
    """Blender's Sky Texture (Multiple Scattering) knobs: air, aerosol and ozone density multipliers,
    the observer's altitude (m), and the ground albedo and aerosol anisotropy (Blender: 0.3, 0.8)."""
    air_density: float = 1.0
    aerosol_density: float = 1.0
    ozone_density: float = 1.0
    altitude_m: float = 0.0
    ground_albedo: float = 0.3
    aerosol_g: float = 0.8

    def __post_init__(self):
        for name in ("air_density", "aerosol_density", "ozone_density"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)!r}")
        if not 0.0 <= self.ground_albedo <= 1.0:
            raise ValueError(f"ground_albedo must be in [0, 1], got {self.ground_albedo!r}")
        if not -1.0 < self.aerosol_g < 1.0:
            raise ValueError(f"aerosol_g must be in (-1, 1), got {self.aerosol_g!r}")
        if not 0.0 <= self.altitude_m <= 1000.0 * ATMOSPHERE_THICKNESS_KM:
            raise ValueError(f"altitude_m must be in [0, 100000], got {self.altitude_m!r}")


@dataclass(frozen=True)
class _Quality:
    lut_r: int                 # transmittance table: radius samples
    lut_mu: int                # ... and zenith-cosine samples
    grid_r: int                # radiance field: altitude levels
    grid_sun_el_deg: tuple     # ... sun elevations
    grid_mu_half: int          # ... Gauss-Legendre view zenith cosines per hemisphere
    grid_phi: int              # ... view azimuths 0..pi (both ends included)
    grid_nodes: int            # nodes per half ray when marching the grid
    sub: int                   # sub-samples per cell side for the phase integrals
    view_nodes_single: int     # nodes per half view ray, single scattering
    view_nodes_multiple: int   # ... multiple scattering


_QUALITIES = {
    "default": _Quality(256, 256, 14,
                        (-30, -24, -19, -15, -12, -10, -8, -6.5, -5, -3.5, -2.5, -1.5, -0.5, 0.5, 1.5, 3,
                         5, 7.5, 10.5, 14, 19, 25, 32, 40, 50, 62, 76, 90),
                        10, 10, 12, 6, 64, 24),
    "test": _Quality(128, 256, 7, (-24, -15, -9, -5, -2, 0, 2, 5, 10, 20, 40, 65, 90), 5, 6, 8, 4, 32, 12),
}

_FIELD_FLOOR = 1e-30             # radiance floor of the log-interpolated multiple-scattering field
_CHUNK_ELEMENTS = 3_000_000      # nodes x wavelengths per chunk of rays (bounds temporary memory)


# ---------------------------------------------------------------------------------------------
# the atmosphere
# ---------------------------------------------------------------------------------------------


class Atmosphere:
    """A precomputed reference atmosphere: transmittance table and the multiple-scattering field.

    ``orders``: number of scattering orders N >= 1 computed explicitly (single scattering is order
    1; a ground reflection counts as an order); 8 keeps the last under 0.2 % of the luminance down
    to -18 degrees. ``quality``: 'default' (~25 s to precompute on two cores, ~1 s per 2048
    directions) or 'test' (coarse: ~2 s, for unit tests).
    Every public method takes the sun elevation (degrees) and view directions in the observer's
    frame: +Z up, the sun at azimuth +Y, i.e. sun_dir = (0, cos el, sin el).
    """

    def __init__(self, params=AtmosphereParams(), orders=8, quality="default"):
        if quality not in _QUALITIES:
            raise ValueError(f"quality must be one of {sorted(_QUALITIES)}, got {quality!r}")
        if int(orders) < 1:
            raise ValueError("orders must be >= 1")
        self.params = params
        self.orders = int(orders)
        self.quality = quality
        self._q = q = _QUALITIES[quality]
        self.extinction, self.scattering = spectral_coefficients_per_km(params)
        self.solar = SOLAR_BINS_W_M2_NM.copy()
        self._build_transmittance_table()
        self._build_grid()
        self._precompute_orders()

    # -- derived observers ----------------------------------------------------------------------

    def at_altitude(self, altitude_m):
        """The same atmosphere (sharing every table) seen from another altitude."""
        other = object.__new__(Atmosphere)
        other.__dict__.update(self.__dict__)
        other.params = replace(self.params, altitude_m=float(altitude_m))
        return other

    @property
    def observer_radius_km(self):
        h = min(max(self.params.altitude_m / 1000.0, MIN_ALTITUDE_KM), MAX_ALTITUDE_KM)
        return EARTH_RADIUS_KM + h

    # -- transmittance table --------------------------------------------------------------------

    def _build_transmittance_table(self):
        q = self._q
        H = np.sqrt(TOP_RADIUS_KM ** 2 - EARTH_RADIUS_KM ** 2)
        xr = np.linspace(0.0, 1.0, q.lut_r)
        xm = np.linspace(0.0, 1.0, q.lut_mu)
        rho = H * xr[:, None]
        r = np.sqrt(rho * rho + EARTH_RADIUS_KM ** 2) * np.ones_like(xm)[None, :]
        d_min = TOP_RADIUS_KM - r
        d_max = rho + H
        d = d_min + xm[None, :] * (d_max - d_min)
        mu = np.where(d > 0.0, (H * H - rho * rho - d * d) / (2.0 * r * np.maximum(d, 1e-9)), 1.0)
        mu = np.clip(mu, -1.0, 1.0)
        # exactly the table's distance (no ground test: the grazing ray at xm = 1 touches it)
        self._lut = _column_along(r, mu, d, profile_densities, 64)
        self._lut_log = np.log(np.maximum(self._lut, 1e-30))   # interpolated log-linearly (exponential profiles)
        self._lut_H = H

    def _lut_column(self, r, mu):
        """Column densities (..., 3) from (r, mu) to the top: bilinear in the logarithm of the table (mu above the horizon)."""
        H = self._lut_H
        q = self._q
        r = np.clip(r, EARTH_RADIUS_KM, TOP_RADIUS_KM)
        rho = np.sqrt(np.maximum(r * r - EARTH_RADIUS_KM ** 2, 0.0))
        d = _dist_top(r, mu)
        d_min = TOP_RADIUS_KM - r
        d_max = rho + H
        xm = np.clip((d - d_min) / np.maximum(d_max - d_min, 1e-9), 0.0, 1.0) * (q.lut_mu - 1)
        xr = np.clip(rho / H, 0.0, 1.0) * (q.lut_r - 1)
        i = np.minimum(xr.astype(np.int64), q.lut_r - 2)
        j = np.minimum(xm.astype(np.int64), q.lut_mu - 2)
        fi = (xr - i)[..., None]
        fj = (xm - j)[..., None]
        t = self._lut_log
        return np.exp((t[i, j] * (1 - fj) + t[i, j + 1] * fj) * (1 - fi)
                      + (t[i + 1, j] * (1 - fj) + t[i + 1, j + 1] * fj) * fi)

    def _sun_transmittance_at(self, r, mu_s):
        """Spectral transmittance (..., L) to the sun from (r, mu_s); 0 in Earth's shadow."""
        lit = mu_s >= _horizon_mu(r)
        T = np.exp(-(self._lut_column(r, mu_s) @ self.extinction).astype(np.float32))
        T[~lit] = 0.0
        return T

    # -- ray marching ---------------------------------------------------------------------------

    @staticmethod
    def _nodes(r0, mu, d, k):
        """Node distances (N, 2k+1) on [0, d], dense toward each ray's lowest point (a node)."""
        t_low = np.clip(-r0 * mu, 0.0, d)
        f = np.where(t_low <= 0.0, 0.0, np.where(t_low >= d, 1.0, 0.5))[:, None]
        u = np.linspace(0.0, 1.0, 2 * k + 1)[None, :]
        va = (f - u) / np.maximum(f, 1e-12)
        vb = (u - f) / np.maximum(1.0 - f, 1e-12)
        ta = t_low[:, None] * (1.0 - va * va)
        tb = t_low[:, None] + (d - t_low)[:, None] * vb * vb
        return np.where(u < f, ta, tb)

    def _march(self, r0, mu, mu_s0, nu, d, k):
        """Geometry and integration weights along rays (all (N,) arrays).

        Returns a dict: t, r, mu, mu_s, cos_phi at the nodes (N, n); T (N, n, L) transmittance
        from the origin; W (N, n, 2, L) such that the integral of T(t) rho_c(t) a_c(t) dt is
        sum_j W[j, c] a_c(t_j) for the two scattering profiles c (a_c linear between nodes).
        """
        t = self._nodes(r0, mu, d, k)
        r0c, muc = r0[:, None], mu[:, None]
        r = _radius_along(r0c, muc, t)
        rho = profile_densities(r - EARTH_RADIUS_KM)                       # (N, n, 3)
        # column density of each segment by 3-point Gauss-Legendre
        dt = np.diff(t, axis=1)                                            # (N, n-1)
        u, w = _gauss01(3)
        ts = t[:, :-1, None] + dt[..., None] * u
        seg = dt[..., None] * np.tensordot(
            profile_densities(_radius_along(r0c[..., None], muc[..., None], ts) - EARTH_RADIUS_KM), w,
            axes=([2], [0]))                                               # (N, n-1, 3)
        dtau = (seg @ self.extinction).astype(np.float32)                  # (N, n-1, L)
        tau = np.zeros(t.shape + dtau.shape[2:], np.float32)
        np.cumsum(dtau, axis=1, out=tau[:, 1:])
        T = np.exp(-tau)
        W = np.zeros(t.shape + (2, dtau.shape[2]), np.float32)
        for c in range(2):
            w0, w1 = _segment_weights(T[:, :-1], dtau, rho[:, :-1, c, None], rho[:, 1:, c, None], dt[..., None])
            W[:, :-1, c] += w0
            W[:, 1:, c] += w1
        rr = np.maximum(r, 1e-9)
        mu_n = np.clip((r0c * muc + t) / rr, -1.0, 1.0)
        mus_n = np.clip((r0c * mu_s0[:, None] + t * nu[:, None]) / rr, -1.0, 1.0)
        den = np.sqrt(np.maximum((1.0 - mu_n ** 2) * (1.0 - mus_n ** 2), 0.0))
        cos_phi = np.where(den > 1e-9, (nu[:, None] - mu_n * mus_n) / np.maximum(den, 1e-9), 1.0)
        return dict(t=t, r=r, mu=mu_n, mu_s=mus_n, cos_phi=np.clip(cos_phi, -1.0, 1.0), T=T, W=W)

    @staticmethod
    def _chunks(count, nodes_per_ray, bins):
        step = max(1, _CHUNK_ELEMENTS // max(1, nodes_per_ray * bins))
        for s in range(0, count, step):
            yield slice(s, min(count, s + step))

    # -- grid of the radiance field ----------------------------------------------------------------

    def _build_grid(self):
        q = self._q
        H = np.sqrt(TOP_RADIUS_KM ** 2 - EARTH_RADIUS_KM ** 2)
        self.grid_r = np.sqrt((H * np.linspace(0.0, 1.0, q.grid_r)) ** 2 + EARTH_RADIUS_KM ** 2)
        self.grid_sun_el = np.array(q.grid_sun_el_deg, float)
        self.grid_mu_s = np.sin(np.radians(self.grid_sun_el))
        x, w = _gauss01(q.grid_mu_half)
        b = np.concatenate([[0.0], np.cumsum(w)])
        b[-1] = 1.0
        self.grid_mu = np.concatenate([-x[::-1], x])
        mu_lo = np.concatenate([-b[1:][::-1], b[:-1]])
        mu_hi = np.concatenate([-b[:-1][::-1], b[1:]])
        n_phi = q.grid_phi
        self.grid_phi = np.linspace(0.0, np.pi, n_phi)
        dphi = np.pi / (n_phi - 1)
        phi_lo = np.maximum(self.grid_phi - dphi / 2, 0.0)
        phi_hi = np.minimum(self.grid_phi + dphi / 2, np.pi)
        M, P = np.meshgrid(self.grid_mu, self.grid_phi, indexing="ij")
        self._dir_mu = M.ravel()
        sin_t = np.sqrt(1.0 - M * M)
        self._dir_vec = np.stack([sin_t * np.cos(P), sin_t * np.sin(P), M], -1).reshape(-1, 3)
        # sub-samples of each folded cell (the cell and its mirror image phi -> -phi)
        s = q.sub
        o = (np.arange(s) + 0.5) / s
        cell_mu_lo = np.repeat(mu_lo, n_phi)
        cell_mu_hi = np.repeat(mu_hi, n_phi)
        cell_phi_lo = np.tile(phi_lo, len(self.grid_mu))
        cell_phi_hi = np.tile(phi_hi, len(self.grid_mu))
        sm = cell_mu_lo[:, None, None] + (cell_mu_hi - cell_mu_lo)[:, None, None] * o[None, :, None]
        sp = cell_phi_lo[:, None, None] + (cell_phi_hi - cell_phi_lo)[:, None, None] * o[None, None, :]
        sm, sp = np.broadcast_arrays(sm, sp)
        sm = np.concatenate([sm.reshape(len(cell_mu_lo), -1)] * 2, 1)
        sp = np.concatenate([sp.reshape(len(cell_mu_lo), -1), -sp.reshape(len(cell_mu_lo), -1)], 1)
        sw = ((cell_mu_hi - cell_mu_lo) * (cell_phi_hi - cell_phi_lo) / (s * s))[:, None] * np.ones(sm.shape[1])
        st = np.sqrt(np.maximum(1.0 - sm * sm, 0.0))
        self._sub_vec = np.stack([st * np.cos(sp), st * np.sin(sp), sm], -1)     # (cells, subs, 3)
        self._sub_w = sw                                                         # (cells, subs)
        self._sub_mu = sm
        assert abs(sw.sum() - 4.0 * np.pi) < 1e-9
        g = self.params.aerosol_g
        cos_os = np.einsum("ok,csk->ocs", self._dir_vec, self._sub_vec)         # (out, cells, subs)
        self._pout = np.stack([phase_rayleigh(cos_os), phase_hg(cos_os, g)])     # (2, out, cells, subs)
        phi_m = np.einsum("zocs,cs->zoc", self._pout, self._sub_w)
        self._phase_matrix = phi_m / phi_m.sum(-1, keepdims=True)               # rows integrate to 1
        self._cell_cos = (sw * np.maximum(sm, 0.0)).sum(-1)                      # int over cell of max(mu,0)

    def _sun_vec(self, mu_s):
        return np.stack([np.sqrt(np.maximum(1.0 - mu_s ** 2, 0.0)), np.zeros_like(mu_s), mu_s], -1)

    def _grid_rays(self):
        nr, ns, nd = len(self.grid_r), len(self.grid_mu_s), len(self._dir_mu)
        R, S, D = np.meshgrid(np.arange(nr), np.arange(ns), np.arange(nd), indexing="ij")
        r0 = self.grid_r[R.ravel()]
        mu_s0 = self.grid_mu_s[S.ravel()]
        mu = self._dir_mu[D.ravel()]
        nu = (self._dir_vec[D.ravel()] * self._sun_vec(mu_s0)).sum(-1)
        return r0, mu, mu_s0, nu

    def _field_coords(self, r, mu_s, mu, cos_phi):
        """Base flat index (int) and four fractions into the (r, sun, mu, phi) grid."""
        H = self._lut_H
        nr, ns, nm, nphi = len(self.grid_r), len(self.grid_mu_s), len(self.grid_mu), len(self.grid_phi)
        xr = np.sqrt(np.maximum(r * r - EARTH_RADIUS_KM ** 2, 0.0)) / H * (nr - 1)
        el = np.degrees(np.arcsin(np.clip(mu_s, -1.0, 1.0)))
        xs = np.interp(el, self.grid_sun_el, np.arange(ns, dtype=float))
        xm = np.interp(mu, self.grid_mu, np.arange(nm, dtype=float))
        xp = np.arccos(np.clip(cos_phi, -1.0, 1.0)) / np.pi * (nphi - 1)
        out = []
        for x, n in ((xr, nr), (xs, ns), (xm, nm), (xp, nphi)):
            x = np.clip(x, 0.0, n - 1.0)
            i = np.minimum(x.astype(np.int64), n - 2)
            out.append((i, (x - i).astype(np.float32)))
        (ir, fr), (is_, fs), (im, fm), (ip, fp) = out
        base = ((ir * ns + is_) * nm + im) * nphi + ip
        return base.astype(np.int64), np.stack([fr, fs, fm, fp], -1)

    @staticmethod
    def _log_field(table):
        """The logarithm of a field table (float32, floored), which `_interp_field` interpolates."""
        return np.log(np.maximum(np.asarray(table, np.float32), _FIELD_FLOOR))

    def _interp_field(self, table, base, frac):
        """Field at nodes given by base (M,) and frac (M, 4), from its `_log_field` table (G, 2, L):
        quadrilinear in the logarithm.

        Log-linear is exact for the exponential fall of the twilight field with the sun's depression
        and as accurate as linear elsewhere. The 16 corners of a node are one block of a strided view
        of the table (offsets along r, sun, mu and phi), gathered at once and contracted with the
        weights by a batched matmul."""
        ns, nm, nphi = len(self.grid_mu_s), len(self.grid_mu), len(self.grid_phi)
        table = np.ascontiguousarray(table, np.float32)
        row = table.strides[0]
        span = ((ns + 1) * nm + 1) * nphi + 1          # offset of the far corner
        view = np.lib.stride_tricks.as_strided(
            table, shape=(table.shape[0] - span, 2, 2, 2, 2) + table.shape[1:],
            strides=(row, ns * nm * nphi * row, nm * nphi * row, nphi * row, row) + table.strides[1:],
            writeable=False)
        out = np.empty((len(base),) + table.shape[1:], np.float32)
        width = int(np.prod(table.shape[1:]))
        for s in range(0, len(base), 8192):
            sl = slice(s, s + 8192)
            f = frac[sl]
            g = 1.0 - f
            w = (np.stack([g[:, 0], f[:, 0]], 1)[:, :, None, None, None]
                 * np.stack([g[:, 1], f[:, 1]], 1)[:, None, :, None, None]
                 * np.stack([g[:, 2], f[:, 2]], 1)[:, None, None, :, None]
                 * np.stack([g[:, 3], f[:, 3]], 1)[:, None, None, None, :]).reshape(-1, 1, 16)
            blk = view[base[sl]].reshape(-1, 16, width)
            out[sl] = np.matmul(w, blk).reshape((-1,) + table.shape[1:])
        np.exp(out, out=out)
        out[out <= _FIELD_FLOOR * 1.0001] = 0.0
        return out

    def _ground_irradiance_table(self, E, mu_s):
        """Interpolate a ground irradiance table E (suns, L) at sun zenith cosines mu_s (...), log-linearly."""
        el = np.degrees(np.arcsin(np.clip(mu_s, -1.0, 1.0)))
        x = np.interp(el, self.grid_sun_el, np.arange(len(self.grid_sun_el), dtype=float))
        i = np.minimum(x.astype(np.int64), len(self.grid_sun_el) - 2)
        f = (x - i)[..., None]
        logE = np.log(np.maximum(E, _FIELD_FLOOR))
        out = np.exp(logE[i] * (1 - f) + logE[i + 1] * f)
        return np.where(out <= _FIELD_FLOOR * 1.0001, 0.0, out)

    def _direct_ground_irradiance(self, mu_s):
        """Spectral irradiance (..., L) of the transmitted sun on the ground where its zenith cosine is mu_s."""
        r = np.full(np.shape(mu_s), EARTH_RADIUS_KM)
        return self.solar * self._sun_transmittance_at(r, mu_s) * np.maximum(mu_s, 0.0)[..., None]

    # -- the orders -----------------------------------------------------------------------------

    def _precompute_orders(self):
        """Orders 2..N of the field A_c (r, sun, direction, c, L) and the sky irradiance E_n of the ground.

        Order 1 on the grid rays is kept without its phase function (smooth in direction); order 2's
        A integrates it against P_c(w.w') P_c'(w'.sun) over sub-cells, higher orders use the cell-
        integrated phase matrices on the marched L_{n-1}. The per-node data of the grid rays are
        kept only while precomputing."""
        q = self._q
        L = self.extinction.shape[1]
        nr, ns, nd = len(self.grid_r), len(self.grid_mu_s), len(self._dir_mu)
        albedo = self.params.ground_albedo
        r0, mu, mu_s0, nu = self._grid_rays()
        n_rays = len(r0)
        d, hits, _ = _ray_extent(r0, mu)
        mu_s_ground = np.clip((r0 * mu_s0 + d * nu) / EARTH_RADIUS_KM, -1.0, 1.0)
        n_nodes = 2 * q.grid_nodes + 1
        phase_free = np.zeros((n_rays, 2, L))       # single scattering without its phase function
        ground_T = np.zeros((n_rays, L))
        self._g_base = np.zeros((n_rays, n_nodes), np.int64)
        self._g_frac = np.zeros((n_rays, n_nodes, 4), np.float32)
        self._g_W = np.zeros((n_rays, n_nodes, 2, L), np.float32)
        for sl in self._chunks(n_rays, n_nodes, L):
            m = self._march(r0[sl], mu[sl], mu_s0[sl], nu[sl], d[sl], q.grid_nodes)
            Tsun = self._sun_transmittance_at(m["r"], m["mu_s"])              # (N, n, L)
            phase_free[sl] = (m["W"] * Tsun[:, :, None, :]).sum(1) * self.solar * self.scattering
            ground_T[sl] = m["T"][:, -1]
            b, f = self._field_coords(m["r"], m["mu_s"], m["mu"], m["cos_phi"])
            self._g_base[sl], self._g_frac[sl], self._g_W[sl] = b, f, m["W"]
        self._g_hits = hits
        self._g_ground_T = np.where(hits[:, None], ground_T, 0.0)
        self._g_mu_s_ground = mu_s_ground
        shape = (nr, ns, nd)
        phase_free = phase_free.reshape(shape + (2, L))
        # order 1 on the grid: ground lit by the direct sun
        G1 = (self._g_ground_T * albedo / np.pi * self._direct_ground_irradiance(mu_s_ground)).reshape(shape + (L,))
        g = self.params.aerosol_g
        sun = self._sun_vec(self.grid_mu_s)                                       # (ns, 3)
        cos_sub_sun = np.einsum("sk,cqk->scq", sun, self._sub_vec)                # (ns, cells, subs)
        pin = np.stack([phase_rayleigh(cos_sub_sun), phase_hg(cos_sub_sun, g)], 1) * self._sub_w  # (ns, 2, c, q)
        # ground irradiance of order 1 from the sky (sun peak integrated over sub-cells)
        up = np.maximum(self._sub_mu, 0.0)
        ek = np.einsum("szcq,cq->szc", pin, up)                                   # (ns, 2, cells)
        E = [None, np.einsum("szc,sczl->sl", ek, phase_free[0])]                  # E[n]: (ns, L)
        # order 2 scattering density: A_c = sum_c' K_cc' S_c' + Phi_c G1
        A2 = np.zeros((nr, ns, nd, 2, L))
        pout_t = np.ascontiguousarray(self._pout.transpose(0, 2, 1, 3))          # (2, cells, out, subs)
        for j in range(ns):
            g1 = G1[:, j].transpose(1, 0, 2).reshape(nd, -1)                      # (cells, r * L)
            for z in range(2):
                acc = self._phase_matrix[z] @ g1
                for w in range(2):
                    K = (pout_t[z] @ pin[j, w][:, :, None])[..., 0].T            # (out, cells)
                    acc += K @ phase_free[:, j, :, w, :].transpose(1, 0, 2).reshape(nd, -1)
                A2[:, j, :, z, :] = acc.reshape(nd, nr, L).transpose(1, 0, 2)
        self._A = {}
        self._E = {1: E[1]}
        A = A2
        for n in range(2, self.orders + 1):
            self._A[n] = A.astype(np.float32)
            if n == self.orders:
                break
            Ln = self._march_field(self._A[n], self._E[n - 1]).reshape(shape + (L,))
            self._E[n] = np.einsum("c,scl->sl", self._cell_cos, Ln[0])
            Lt = Ln.transpose(2, 0, 1, 3).reshape(nd, -1)                         # (cells, r * s * L)
            A = np.stack([(self._phase_matrix[z] @ Lt).reshape(nd, nr, ns, L) for z in range(2)], -2)
            A = A.transpose(1, 2, 0, 3, 4)                                          # (r, s, out, 2, L)
        del self._g_base, self._g_frac, self._g_W

    def _march_field(self, A, E_prev):
        """L_n on the grid rays: J_n = beta_c rho_c A_c marched, plus the ground lit by E_{n-1}."""
        L = self.extinction.shape[1]
        table = self._log_field(A.reshape(-1, 2, L))
        n_rays, n_nodes = self._g_base.shape
        out = np.zeros((n_rays, L))
        for sl in self._chunks(n_rays, n_nodes * 2, L):
            nb = self._g_base[sl].ravel()
            nf = self._g_frac[sl].reshape(-1, 4)
            a = self._interp_field(table, nb, nf).reshape(self._g_W[sl].shape)
            out[sl] = ((self._g_W[sl] * a).sum(1) * self.scattering).sum(1)
        ground = self._g_ground_T * self.params.ground_albedo / np.pi \
            * self._ground_irradiance_table(E_prev, self._g_mu_s_ground)
        return out + np.where(self._g_hits[:, None], ground, 0.0)

    # -- public evaluation ----------------------------------------------------------------------

    def _to_space(self, spectral, space):
        space = str(space).upper()
        if space == "SPECTRAL":
            return spectral
        xyz = spectral @ CMF_BIN_WEIGHTS_NM
        if space == "XYZ":
            return xyz
        if space == "RGB":
            return xyz @ XYZ_TO_REC709.T
        raise ValueError(f"space must be 'RGB', 'XYZ' or 'SPECTRAL', got {space!r}")

    def _ratio_to_space(self, T, space):
        """A spectral transmittance as the ratio of the transmitted sun to the sun in `space`.

        RGB is clamped to [0, 1]: a low sun's transmitted colour lies outside Rec.709 (its blue
        channel goes slightly negative, about -0.1 % of the sun's blue at the horizon)."""
        if str(space).upper() == "SPECTRAL":
            return T
        ratio = self._to_space(T * self.solar, space) / self._to_space(self.solar, space)
        return np.clip(ratio, 0.0, 1.0) if str(space).upper() == "RGB" else ratio

    @staticmethod
    def _sun_dir(sun_elevation_deg):
        e = np.radians(float(sun_elevation_deg))
        return np.array([0.0, np.cos(e), np.sin(e)])

    @staticmethod
    def _dirs(view_dirs):
        v = np.atleast_2d(np.asarray(view_dirs, float))
        return v / np.linalg.norm(v, axis=-1, keepdims=True)

    def _selected_orders(self, orders):
        if orders is None:
            return tuple(range(1, self.orders + 1))
        sel = tuple(sorted(set(int(o) for o in orders)))
        if any(o < 1 or o > self.orders for o in sel):
            raise ValueError(f"orders must lie in 1..{self.orders}, got {orders!r}")
        return sel

    def sky_radiance(self, sun_elevation_deg, view_dirs, space="RGB", max_distance_km=None, orders=None,
                     include_ground=True):
        """Radiance arriving at the observer from view_dirs (N, 3): (N, 3) RGB/XYZ or (N, L) spectral.

        W m^-2 sr^-1 (XYZ: Y = luminance / 683; SPECTRAL: per nm). Directions below the horizon see
        the Lambertian ground through the atmosphere (unless include_ground=False: in-scattering
        only, as Blender's Sky Texture draws it). max_distance_km limits the rays: the in-scattered
        light of that segment only (aerial perspective), no ground or background. orders: an
        iterable of orders in 1..N to include (default all).
        """
        sel = self._selected_orders(orders)
        v = self._dirs(view_dirs)
        s = self._sun_dir(sun_elevation_deg)
        n = len(v)
        r0 = np.full(n, self.observer_radius_km)
        mu = v[:, 2]
        nu = v @ s
        mu_s0 = np.full(n, s[2])
        d, hits, _ = _ray_extent(r0, mu, max_distance_km)
        ground_visible = hits & (include_ground and max_distance_km is None)
        q = self._q
        L = self.extinction.shape[1]
        out = np.zeros((n, L))
        mu_s_ground = np.clip((r0 * mu_s0 + d * nu) / EARTH_RADIUS_KM, -1.0, 1.0)
        T_end = np.zeros((n, L))
        if 1 in sel:
            nodes = 2 * q.view_nodes_single + 1
            for sl in self._chunks(n, nodes, L):
                m = self._march(r0[sl], mu[sl], mu_s0[sl], nu[sl], d[sl], q.view_nodes_single)
                Tsun = self._sun_transmittance_at(m["r"], m["mu_s"])
                ph = np.stack([phase_rayleigh(nu[sl]), phase_hg(nu[sl], self.params.aerosol_g)], -1)  # (N, 2)
                ss = (m["W"] * Tsun[:, :, None, :]).sum(1)
                out[sl] += np.einsum("ncl,nc,cl->nl", ss, ph, self.scattering) * self.solar
                T_end[sl] = m["T"][:, -1]
            out += np.where(ground_visible[:, None], T_end * self.params.ground_albedo / np.pi
                            * self._direct_ground_irradiance(mu_s_ground), 0.0)
        ms = [o for o in sel if o >= 2]
        if ms:
            table = self._log_field(sum(self._A[o] for o in ms).reshape(-1, 2, L))
            E = sum(self._E[o - 1] for o in ms)
            nodes = 2 * q.view_nodes_multiple + 1
            for sl in self._chunks(n, nodes * 2, L):
                m = self._march(r0[sl], mu[sl], mu_s0[sl], nu[sl], d[sl], q.view_nodes_multiple)
                b, f = self._field_coords(m["r"], m["mu_s"], m["mu"], m["cos_phi"])
                a = self._interp_field(table, b.ravel(), f.reshape(-1, 4)).reshape(m["W"].shape)
                out[sl] += ((m["W"] * a).sum(1) * self.scattering).sum(1)
                Tg = m["T"][:, -1]
                gv = ground_visible[sl]
                out[sl] += np.where(gv[:, None], Tg * self.params.ground_albedo / np.pi
                                    * self._ground_irradiance_table(E, mu_s_ground[sl]), 0.0)
        return self._to_space(np.maximum(out, 0.0), space)

    def radiance_by_order(self, sun_elevation_deg, view_dirs, space="RGB", max_distance_km=None,
                          include_ground=True):
        """(N_orders, N, 3 or L): the contribution of each order 1..N to `sky_radiance`."""
        return np.stack([self.sky_radiance(sun_elevation_deg, view_dirs, space, max_distance_km, (o,), include_ground)
                         for o in range(1, self.orders + 1)])

    def transmittance(self, view_dirs, max_distance_km=None, space="RGB"):
        """Transmittance along view_dirs from the observer to the top of the atmosphere, the ground
        (rays that meet it) or max_distance_km. RGB/XYZ: the transmitted sun over the sun (Beer's
        law for sunlight-coloured light); SPECTRAL: per bin. (N, 3) or (N, L)."""
        v = self._dirs(view_dirs)
        r0 = np.full(len(v), self.observer_radius_km)
        D = column_density_km(r0, v[:, 2], max_distance_km)
        return self._ratio_to_space(np.exp(-D @ self.extinction), space)

    def _spectral_sun_transmittance(self, sun_elevation_deg):
        e = np.atleast_1d(np.asarray(sun_elevation_deg, float))
        r0 = np.full(e.shape, self.observer_radius_km)
        mu_s = np.sin(np.radians(e))
        _, hits = _dist_ground(r0, mu_s)
        T = np.exp(-column_density_km(r0, mu_s) @ self.extinction)
        return np.where(hits[..., None], 0.0, T), np.ndim(sun_elevation_deg) == 0

    def sun_transmittance(self, sun_elevation_deg, space="RGB"):
        """Transmittance of the direct sun at the observer (0 once the Earth hides it), (3,) or (N, 3)."""
        T, scalar = self._spectral_sun_transmittance(sun_elevation_deg)
        out = self._ratio_to_space(T, space)
        return out[0] if scalar else out

    def sun_irradiance(self, sun_elevation_deg, space="RGB"):
        """Direct-normal irradiance of the sun at the observer, W m^-2 (weighted like the radiance:
        XYZ's Y = illuminance / 683; SPECTRAL per nm). (3,) or (N, 3)."""
        T, scalar = self._spectral_sun_transmittance(sun_elevation_deg)
        out = self._to_space(T * self.solar, space)
        return out[0] if scalar else out

    def ground_irradiance(self, sun_elevation_deg, space="RGB"):
        """Irradiance (W m^-2, weighted like the radiance) on horizontal ground where the sun has this
        elevation: the transmitted sun plus the sky of orders 1..N-1 (the light the ground reflects
        into orders 1..N). (3,) or (L,)."""
        mu_s = np.array([np.sin(np.radians(float(sun_elevation_deg)))])
        E = self._direct_ground_irradiance(mu_s)
        for o in range(1, self.orders):
            E = E + self._ground_irradiance_table(self._E[o], mu_s)
        return self._to_space(E, space)[0]
