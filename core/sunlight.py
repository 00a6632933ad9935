"""Colour and strength of the rig's sun lamp and moon lamp from a small, documented clear-sky model.

The direct beam of the Sun (or of moonlight) is the top-of-atmosphere irradiance times the Beer-
Lambert transmittance exp(-m * tau) of three representative wavelengths, 680 / 550 / 440 nm for
R / G / B, where tau sums: Rayleigh scattering, tau_R = 0.008569 lambda^-4 (1 + 0.0113 lambda^-2
+ 0.00013 lambda^-4) (lambda in um, sea level; Hansen & Travis 1974, Space Sci. Rev. 16, 527);
aerosol by Angstrom's law tau_a = beta lambda^-1.3 with the turbidity beta = 0.4 * haziness (0 clean,
0.04 clear (the default), 0.4 very hazy); and ozone Chappuis-band absorption for a 300 DU column,
0.0098 / 0.0282 / 0.0013 (cross-sections of Serdyuchenko et al. 2014, as tabulated for these
wavelengths by Bruneton 2017 and Hillaire 2020's atmosphere models). The relative air mass m is
Kasten & Young (1989, Appl. Opt. 28, 4735) for the Rayleigh and aerosol terms and the spherical-
shell air mass of a thin layer at 22 km for ozone (Iqbal 1983, "An Introduction to Solar
Radiation", ch. 5). The broadband irradiance in W/m^2 weights the three band transmittances by
the Rec.709 luminance weights and also removes the near-infrared water-vapour absorption of Lacis
& Hansen (1974, J. Atmos. Sci. 31, 118) for 1.4 cm of precipitable water. The top-of-atmosphere
Sun is 1361 W/m^2 (Kopp & Lean 2011) and is taken as the white point of the colour; the full
Moon is 1/400,000 of it (V = -26.74 vs -12.73), dimmed with phase by Allen's law as used by
Krisciunas & Schaefer (1991, PASP 103, 1033) and tinted by the Moon's redder reflectance. A
later issue replaces all this with a spectral atmosphere; until then it is deliberately simple.
Pure Python; no Blender imports.
"""

import math

from . import colour
from .xp import xp

__all__ = [
    "SOLAR_CONSTANT_W_M2", "FULL_MOON_TO_SUN", "BAND_WAVELENGTHS_UM", "RAYLEIGH_TAU", "OZONE_TAU",
    "air_mass", "ozone_air_mass", "aerosol_tau", "transmittance", "visible_disk_fraction",
    "lunar_phase_factor", "sun_lamp", "moon_lamp",
]

SOLAR_CONSTANT_W_M2 = 1361.0          # total solar irradiance at 1 AU (Kopp & Lean 2011)
FULL_MOON_TO_SUN = 1.0 / 400000.0     # full-Moon / Sun irradiance: 10^(-0.4 (26.74 - 12.73)) ~ 1/400,000
BAND_WAVELENGTHS_UM = (0.680, 0.550, 0.440)
LUMINANCE_WEIGHTS = tuple(float(w) for w in colour.REC709_LUMINANCE)   # Rec.709 Y of linear R, G, B
ANGSTROM_ALPHA = 1.3                  # Angstrom's exponent for a typical continental aerosol
TURBIDITY_PER_HAZINESS = 0.4          # Angstrom beta at haziness = 1
OZONE_TAU = (0.0098, 0.0282, 0.0013)  # 300 DU column at 680 / 550 / 440 nm
OZONE_LAYER_KM = 22.0
EARTH_RADIUS_KM = 6370.0
PRECIPITABLE_WATER_CM = 1.4           # mid-latitude mean column of water vapour
SUN_SEMI_DIAMETER_DEG = 0.2666        # 959.63" at 1 AU
MOON_SEMI_DIAMETER_DEG = 0.2590       # 15'32.6" at the mean distance
OVERCAST_BEAM_LOSS = 0.95             # full overcast keeps 5 % of the direct beam (a faint shadow)
# Lunar reflectance relative to 550 nm: the Moon is redder than the Sun by B-V 0.92 - 0.65 = 0.27 mag
# (Allen's Astrophysical Quantities), i.e. 10^(-0.4*0.27) = 0.78 at 440 nm; taken linear in wavelength,
# that is 1.26 at 680 nm.
MOON_REFLECTANCE_TINT = (1.26, 1.0, 0.78)


def _rayleigh_tau(lam_um):
    l2 = lam_um ** -2
    return 0.008569 * l2 * l2 * (1.0 + 0.0113 * l2 + 0.00013 * l2 * l2)


RAYLEIGH_TAU = tuple(_rayleigh_tau(l) for l in BAND_WAVELENGTHS_UM)   # ~ (0.0411, 0.0973, 0.2430)


def air_mass(elevation_deg):
    """Relative optical air mass, Kasten & Young (1989): 1 / (sin h + 0.50572 (h + 6.07995)^-1.6364).

    ``elevation_deg`` is the apparent elevation; below 0 it is held at its horizon value (~38).
    A float for a scalar, an array for an array (core.xp)."""
    m = xp(elevation_deg)
    h = m.clip(m.asarray(elevation_deg, float), 0.0, 90.0)
    return 1.0 / (m.sin(m.radians(h)) + 0.50572 * (h + 6.07995) ** -1.6364)


def ozone_air_mass(elevation_deg):
    """Air mass of a thin layer at 22 km over a spherical Earth: (1 + z/R) / sqrt(sin^2 h + 2 z/R)."""
    h = min(max(float(elevation_deg), 0.0), 90.0)
    r = OZONE_LAYER_KM / EARTH_RADIUS_KM
    return (1.0 + r) / math.sqrt(math.sin(math.radians(h)) ** 2 + 2.0 * r)


def haziness_from_mie_g(g):
    """The weather's SKY_HAZINESS (the talk's Mie asymmetry g) as this module's 0..1 haziness.

    g = 0.76 is clear air (Bruneton & Neyret 2008), which maps to 0.1 (beta = 0.04, a clean
    day); g = 0.95, the most forward-scattering haze the weather files use, maps to 1.0.
    Linear in between and clamped: a documented design mapping, not a physical law.
    """
    return _unit(0.1 + 0.9 * (float(g) - 0.76) / 0.19)


def aerosol_tau(haziness):
    """Aerosol optical depths (R, G, B) by Angstrom's law, beta = 0.4 * haziness, alpha = 1.3."""
    beta = TURBIDITY_PER_HAZINESS * _unit(haziness)
    return tuple(beta * lam ** -ANGSTROM_ALPHA for lam in BAND_WAVELENGTHS_UM)


def transmittance(elevation_deg, haziness=0.1):
    """Direct-beam transmittance (R, G, B) of the clear atmosphere along the line of sight."""
    m = air_mass(elevation_deg)
    mo = ozone_air_mass(elevation_deg)
    return tuple(math.exp(-m * (tr + ta) - mo * to)
                 for tr, ta, to in zip(RAYLEIGH_TAU, aerosol_tau(haziness), OZONE_TAU))


def _water_vapour_transmittance(elevation_deg):
    """1 - broadband water-vapour absorptance of Lacis & Hansen (1974): A = 2.9 u / ((1 + 141.5 u)^0.635 + 5.925 u),
    u = precipitable water (cm) times the air mass."""
    u = PRECIPITABLE_WATER_CM * air_mass(elevation_deg)
    return 1.0 - 2.9 * u / ((1.0 + 141.5 * u) ** 0.635 + 5.925 * u)


def visible_disk_fraction(elevation_deg, semi_diameter_deg=SUN_SEMI_DIAMETER_DEG):
    """Fraction of a disk's area above the (flat, apparent) horizon when its centre is at
    ``elevation_deg``: 1 above +semi-diameter, 0 below -semi-diameter, a circular segment between
    (smooth, 0.5 at 0). This is how the beam fades out at sunset / moonset."""
    x = float(elevation_deg) / semi_diameter_deg
    if x >= 1.0:
        return 1.0
    if x <= -1.0:
        return 0.0
    return (math.acos(-x) + x * math.sqrt(1.0 - x * x)) / math.pi


def lunar_phase_factor(illuminated_fraction):
    """Moon brightness relative to full, from the illuminated fraction k.

    The phase angle is alpha = arccos(2k - 1) (Meeus eq. 48.1 inverted) and Allen's law
    m(alpha) = -12.73 + 0.026 |alpha| + 4e-9 alpha^4 (alpha in degrees; Krisciunas & Schaefer 1991,
    eq. 9) gives 10^(-0.4 (0.026 alpha + 4e-9 alpha^4)): 1 at full, 0.09 at quarter (k = 0.5),
    3e-4 at new. It falls much faster than k because of shadowing on the lunar surface."""
    k = _unit(illuminated_fraction)
    alpha = math.degrees(math.acos(2.0 * k - 1.0))
    return 10.0 ** (-0.4 * (0.026 * alpha + 4e-9 * alpha ** 4))


def _unit(x):
    return min(max(float(x), 0.0), 1.0)


def _beam(elevation_deg, haziness, overcast, semi_diameter_deg, tint):
    """(rgb normalised to max 1, broadband beam transmittance incl. horizon fade and overcast)."""
    t = transmittance(elevation_deg, haziness)
    bands = [ti * ci for ti, ci in zip(t, tint)]
    peak = max(bands)
    rgb = tuple(b / peak for b in bands) if peak > 0.0 else (1.0, 0.0, 0.0)
    broadband = sum(w * b for w, b in zip(LUMINANCE_WEIGHTS, bands)) * _water_vapour_transmittance(elevation_deg)
    factor = visible_disk_fraction(elevation_deg, semi_diameter_deg) * (1.0 - OVERCAST_BEAM_LOSS * _unit(overcast))
    return rgb, broadband * factor


def sun_lamp(elevation_deg, haziness=0.1, overcast=0.0):
    """(rgb, irradiance_w_m2) of the direct Sun for a Blender sun lamp.

    ``elevation_deg``: the Sun's APPARENT elevation (``astronomy.sun_position(..., refraction=True)``).
    ``rgb``: linear Rec.709, normalised to max 1: the band transmittances, the top-of-atmosphere Sun
    being white (warm white at noon, orange-red at the horizon). ``irradiance_w_m2``: broadband direct
    normal irradiance (~950 W/m^2 at 60 deg, clear), faded to 0 as the disk sinks below the horizon
    (:func:`visible_disk_fraction`, 0 below -0.27 deg) and times (1 - 0.95 overcast).
    ``haziness`` and ``overcast`` are clamped to [0, 1]. Colour does not depend on ``overcast``.
    Note: Blender's "W/m^2" for a sun lamp are photometric watts (683 lm/W at 555 nm); converting
    a physical irradiance to a sun strength is the caller's business (exposure).
    """
    rgb, t = _beam(elevation_deg, haziness, overcast, SUN_SEMI_DIAMETER_DEG, (1.0, 1.0, 1.0))
    return rgb, SOLAR_CONSTANT_W_M2 * t


_MOON_TINT = tuple(c / sum(w * t for w, t in zip(LUMINANCE_WEIGHTS, MOON_REFLECTANCE_TINT))
                   for c in MOON_REFLECTANCE_TINT)   # luminance-neutral: tint changes hue, not brightness


def moon_lamp(moon_elevation_deg, illuminated_fraction, haziness=0.1, overcast=0.0):
    """(rgb, irradiance_w_m2) of direct moonlight for a Blender sun lamp standing in for the Moon.

    Top of the atmosphere: 1361 W/m^2 / 400,000 at full Moon times :func:`lunar_phase_factor`
    (mean Earth-Moon distance, so about +-10 % off at perigee/apogee). Then the same atmosphere,
    horizon fade and overcast factor as :func:`sun_lamp`. ``rgb`` is the transmitted spectrum of
    reflected sunlight, a little redder than the Sun's (``MOON_REFLECTANCE_TINT``).
    ``moon_elevation_deg`` is apparent (``astronomy.moon_position(..., refraction=True)``);
    ``illuminated_fraction`` from ``astronomy.moon_illuminated_fraction``.
    """
    rgb, t = _beam(moon_elevation_deg, haziness, overcast, MOON_SEMI_DIAMETER_DEG, _MOON_TINT)
    return rgb, SOLAR_CONSTANT_W_M2 * FULL_MOON_TO_SUN * lunar_phase_factor(illuminated_fraction) * t
