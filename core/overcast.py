"""The talk's overcast sky: the CIE standard overcast sky with a zenith luminance that follows the Sun
(and the Moon), and its mix with the clear sky.

"Rendering Techniques of Final Fantasy XV" (SIGGRAPH 2016), Atmospheric Scattering (Sky), special
case: the overcast sky uses a different model [ISO 2004], L = (1 + 2 sin gamma) / 3 * Lzoc, mixed
with the clear sky. That is the CIE standard overcast sky (ISO 15469:2004 / CIE S 011/E:2003, sky
type 1; Moon & Spencer 1942) with gamma the view's ELEVATION above the horizon (the talk calls it
gamma; with the view-zenith angle Z it reads (1 + 2 cos Z) / 3): 1/3 of the zenith luminance at
the horizon, Lzoc at the zenith, no dependence on azimuth or on the Sun's position in the sky.
Integrating it over the hemisphere gives the diffuse horizontal illuminance E_h = (7 pi / 9) Lzoc.
Zenith luminance: Krochmann's fit for the overcast sky, E_h = 300 + 21000 sin(h) lux, h the solar
elevation (Krochmann & Seidl 1974, Lighting Res. Technol. 6, 165; equivalently Lzoc = 123 + 8600
sin h cd/m^2, Krochmann 1970), for h >= 0. Below the horizon (a twilight tail, an assumption
stated here): 300 lux times the clear sky's relative twilight decline, 10^(a h + b h^2) with
a = 0.3233 / deg and b = -0.00639 / deg^2, which passes through the classic clear-sky twilight
illuminances relative to sunset (~500 lux at h = 0, 3.4 lux at -6, 0.008 lux at -12 deg;
e.g. Bond & Henderson 1963, "The Conquest of Darkness"), so the overcast sky is 2 lux at the end
of civil twilight; continuous at h = 0, with a kink in slope. The Moon lights the cloud deck the
same way, scaled by its top-of-atmosphere illuminance relative to the Sun's (1/400,000 at full
Moon times Allen's phase law, as core.sunlight), and the moonless overcast night keeps a floor of
1e-4 lux (the commonly tabulated "moonless overcast night sky"). Colour: CIE illuminant D75
chromaticity (x, y) = (0.29902, 0.31485) (CIE 15:2004), 7500 K, the colour temperature typical of
overcast daylight, as a luminance-1 Rec.709 tint ~ (0.93, 1.01, 1.15): slightly bluish grey.
Views below the horizon get the horizon's luminance. Units: W m^-2 sr^-1 in scene-linear Rec.709
with Y = luminance / 683. GLSL twins: shaders_glsl/overcast_lib.glsl.
"""

import math

import numpy as np

from . import celestial
from .xp import xp
from .sunlight import FULL_MOON_TO_SUN

__all__ = [
    "OVERCAST_TINT", "OVERCAST_NIGHT_FLOOR_LUX", "KROCHMANN_LUX", "TWILIGHT_DECLINE",
    "twilight_decline", "overcast_deck_lux", "overcast_horizontal_illuminance_lux", "overcast_zenith_luminance_y",
    "overcast_radiance", "overcast_mix",
]

KROCHMANN_LUX = (300.0, 21000.0)         # E_h = 300 + 21000 sin h
TWILIGHT_DECLINE = (0.3233, -0.00639)   # log10 of the relative twilight illuminance: a h + b h^2, h in deg (h < 0)
OVERCAST_NIGHT_FLOOR_LUX = 1e-4
D75_XY = (0.29902, 0.31485)


def _tint_from_xy(x, y):
    xyz = np.array([x / y, 1.0, (1.0 - x - y) / y])
    from .colour import REC709_LUMINANCE, XYZ_TO_REC709
    rgb = XYZ_TO_REC709 @ xyz           # Y = 1, up to the matrix's rounding: normalised exactly
    return rgb / float(rgb @ REC709_LUMINANCE)


OVERCAST_TINT = _tint_from_xy(*D75_XY)  # ~ (0.929, 1.006, 1.145)


def twilight_decline(elevation_deg):
    """Illuminance relative to h = 0 for a body below the horizon, 10^(a h + b h^2) (h clamped to <= 0)."""
    m = xp(elevation_deg)
    h = m.minimum(m.asarray(elevation_deg, float), 0.0)
    a, b = TWILIGHT_DECLINE
    return 10.0 ** (a * h + b * h * h)


def overcast_deck_lux(elevation_deg):
    """Krochmann's overcast deck lit by a body at ``elevation_deg``: 300 twilight_decline(h) + 21000 max(sin h, 0) lux."""
    m = xp(elevation_deg)
    h = m.asarray(elevation_deg, float)
    e0, e1 = KROCHMANN_LUX
    return e0 * twilight_decline(h) + e1 * m.maximum(m.sin(m.radians(h)), 0.0)


def overcast_horizontal_illuminance_lux(sun_elevation_deg, moon_elevation_deg=-90.0, moon_illuminated_fraction=0.0):
    """Diffuse horizontal illuminance (lux) under a full overcast: Krochmann's 300 + 21000 sin h for the
    Sun (with the twilight tail below the horizon), the same for the Moon scaled by its illuminance
    ratio to the Sun, plus the 1e-4 lux night floor."""
    m = xp(moon_illuminated_fraction)
    k = m.clip(m.asarray(moon_illuminated_fraction, float), 0.0, 1.0)
    moon_ratio = FULL_MOON_TO_SUN * celestial.moon_phase_law(m.arccos(2.0 * k - 1.0))
    return (overcast_deck_lux(sun_elevation_deg) + moon_ratio * overcast_deck_lux(moon_elevation_deg)
            + OVERCAST_NIGHT_FLOOR_LUX)


def overcast_zenith_luminance_y(sun_elevation_deg, moon_elevation_deg=-90.0, moon_illuminated_fraction=0.0):
    """Zenith luminance Lzoc of the overcast sky in Y units (cd/m^2 / 683): 9 / (7 pi) E_h / 683."""
    return overcast_horizontal_illuminance_lux(sun_elevation_deg, moon_elevation_deg, moon_illuminated_fraction) \
        * (9.0 / (7.0 * math.pi)) / 683.0


def overcast_radiance(view_dirs, sun_elevation_deg, moon_elevation_deg=-90.0, moon_illuminated_fraction=0.0):
    """Radiance (N, 3) of the CIE overcast sky: Lzoc (1 + 2 sin gamma) / 3 * OVERCAST_TINT, gamma the
    view elevation (sin gamma = view z, clamped at 0 below the horizon)."""
    v = np.asarray(view_dirs, float).reshape(-1, 3)
    lz = float(overcast_zenith_luminance_y(sun_elevation_deg, moon_elevation_deg, moon_illuminated_fraction))
    gradation = (1.0 + 2.0 * np.maximum(v[:, 2], 0.0)) / 3.0
    return (lz * gradation)[:, None] * OVERCAST_TINT


def overcast_mix(clear_rgb, overcast_rgb, amount):
    """The talk's mix of the two sky models: clear + (overcast - clear) * saturate(amount)."""
    t = np.clip(np.asarray(amount, float), 0.0, 1.0)
    if t.ndim == 1:
        t = t[:, None]
    clear = np.asarray(clear_rgb, float)
    return clear + (np.asarray(overcast_rgb, float) - clear) * t
