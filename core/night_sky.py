"""The night sky's own light: airglow and zodiacal light, the diffuse glow that lights a moonless
landscape (the stars, the Milky Way and the integrated light of faint stars are core.celestial's
and core.stars').

A clear, moonless night far from towns is ~21.6 V mag/arcsec^2 at the zenith (2.5e-4 cd/m^2;
Patat 2003, A&A 400, 1183, Paranal) and gives ~1-2 mlx on the ground (the Explanatory Supplement
to the Astronomical Almanac's night floor, 2 mlx, which core.exposure's meter assumes). Most of it
is not starlight:

- Airglow (chemiluminescence of O, Na, OH at ~90-100 km): ~60 % of the zenith brightness at
  solar-cycle average. Seen through a thin shell at height h, it brightens towards the horizon by
  the van Rhijn factor 1 / sqrt(1 - (R / (R + h))^2 sin^2 z) (Roach & Gordon 1973, "The Light of
  the Night Sky", ch. 3): ~1.9 at z = 60 degrees, ~6 at the horizon for h = 90 km. Its visible
  light is a yellow-green pseudo-continuum with the green OI 557.7 nm line, the Na doublet and the
  red OI 630 nm line on it (Roach & Gordon 1973, ch. 4): AIRGLOW_RGB is a design colour in that
  direction (cameras see it green, the dark-adapted eye colourless).
- Zodiacal light (sunlight scattered by interplanetary dust), brightest towards the set Sun along
  the ecliptic and faintest at the ecliptic pole, with a faint counter-glow (gegenschein) opposite
  the Sun: a smooth design curve (ZODIACAL_*) through values of the order of those tabulated in
  the V band by Leinert et al. 1998 (A&AS 127, 1, table 17), as remembered, not re-checked against
  the table here: ~2400 S10 in the ecliptic 30 degrees from the Sun, ~370 at 90, ~200 at 150-180,
  ~77 at the pole. The colour is the Sun's, slightly reddened.
- Both are above the air: seen through the V-band extinction of a dark site, 0.16 mag per air
  mass (Patat 2003; the air mass is core.sunlight's Kasten & Young), of which half is taken to be scattered on towards the ground (see
  `extinction`): near the horizon the glow is spread rather than lost.

S10 = one V = 10 star per square degree = 8.34e-7 cd/m^2 (core.celestial.S10_LUMINANCE_CD_M2).
Radiances are scene-linear Rec.709 W m^-2 sr^-1 with Y = luminance / 683 (the sky's units),
physical (before exposure). The zenith airglow is calibrated (AIRGLOW_ZENITH_S10) so that with
the zodiacal light and the integrated starlight of core.celestial's Milky Way a moonless ground
receives the meter's CLEAR_NIGHT_LUX (tests/core/test_night_sky.py). Pure numpy; GLSL twin
`night_sky_glow` in shaders_glsl/celestial_lib.glsl, node twin in addon/nodes/sky_group.py.
"""
import math

import numpy as np

from . import celestial, sunlight
from . import colour

__all__ = ["S10_Y", "AIRGLOW_ZENITH_S10", "AIRGLOW_HEIGHT_KM", "NIGHT_EXTINCTION_MAG", "ZODIACAL_POLE_S10",
           "ECLIPTIC_POLE_EQUATORIAL", "AIRGLOW_RGB", "ZODIACAL_RGB", "van_rhijn",
           "extinction", "zodiacal_s10", "night_sky_glow"]

EARTH_RADIUS_KM = celestial.EARTH_RADIUS_KM
AIRGLOW_HEIGHT_KM = 90.0
AIRGLOW_ZENITH_S10 = 220.0            # ~21.9 V mag/arcsec^2 alone (calibrated, see the module docstring)
NIGHT_EXTINCTION_MAG = 0.16           # V-band extinction per air mass at a dark site
SCATTERED_FRACTION = 0.5              # of the extinguished glow, what still reaches the ground (see extinction)
ZODIACAL_POLE_S10 = 77.0              # at the ecliptic pole (of the order of Leinert et al. 1998)
ZODIACAL_FLOOR_S10 = 180.0            # ... in the ecliptic far from the Sun (gegenschein region)
ZODIACAL_NEAR_S10 = 2300.0            # ... the rise towards the Sun: FLOOR + NEAR (30 deg / elong)^POWER
ZODIACAL_POWER = 2.3
ZODIACAL_BETA_SCALE_DEG = 20.0        # e-folding of the ecliptic band in ecliptic latitude
ZODIACAL_MIN_ELONGATION_DEG = 15.0    # the formula is held below this (the Sun is down anyway)
OBLIQUITY_J2000_DEG = 23.4392911
ECLIPTIC_POLE_EQUATORIAL = np.array([0.0, -math.sin(math.radians(OBLIQUITY_J2000_DEG)),
                                     math.cos(math.radians(OBLIQUITY_J2000_DEG))])
S10_Y = celestial.S10_LUMINANCE_CD_M2 / 683.0
_AIRGLOW_TINT = np.array([0.95, 1.0, 0.7])             # design colour: the visible pseudo-continuum + lines
AIRGLOW_RGB = _AIRGLOW_TINT / float(_AIRGLOW_TINT @ colour.REC709_LUMINANCE)
ZODIACAL_RGB = colour.bv_to_rgb(0.75)                  # the Sun (B-V 0.65), reddened by the dust


def van_rhijn(cos_zenith, height_km=AIRGLOW_HEIGHT_KM):
    """Brightening of a thin emitting shell at height_km seen at zenith angle z: 1 at the zenith."""
    c = np.clip(np.asarray(cos_zenith, float), 0.0, 1.0)
    k = EARTH_RADIUS_KM / (EARTH_RADIUS_KM + height_km)
    return 1.0 / np.sqrt(1.0 - k * k * (1.0 - c * c))


def extinction(cos_zenith):
    """What reaches the ground of light from above the air along a view: the direct part 10^(-0.4 k X)
    plus SCATTERED_FRACTION of what the air removes, scattered forward into nearby directions (a
    rough single-scattering estimate: near the horizon the glow is not extinguished but spread, as
    the bright band of airglow a few degrees up shows)."""
    elevation = np.degrees(np.arcsin(np.clip(np.asarray(cos_zenith, float), 0.0, 1.0)))
    t = 10.0 ** (-0.4 * NIGHT_EXTINCTION_MAG * sunlight.air_mass(elevation))
    return t + SCATTERED_FRACTION * (1.0 - t)


def zodiacal_s10(elongation_deg, ecliptic_latitude_deg):
    """Zodiacal light (S10, V) at an elongation from the Sun and an ecliptic latitude (degrees)."""
    e = np.maximum(np.asarray(elongation_deg, float), ZODIACAL_MIN_ELONGATION_DEG)
    in_plane = ZODIACAL_FLOOR_S10 + ZODIACAL_NEAR_S10 * (30.0 / e) ** ZODIACAL_POWER
    band = np.exp(-np.abs(np.asarray(ecliptic_latitude_deg, float)) / ZODIACAL_BETA_SCALE_DEG)
    return ZODIACAL_POLE_S10 + (in_plane - ZODIACAL_POLE_S10) * band


def night_sky_glow(view_dirs, sun_dir, view_dirs_equatorial):
    """Radiance (N, 3) of airglow + zodiacal light reaching the ground along world view directions
    (zero below the horizon); sun_dir the world sun direction, view_dirs_equatorial the same views
    in the equatorial frame (the star map's, core.celestial.world_to_equatorial)."""
    v = np.asarray(view_dirs, float).reshape(-1, 3)
    cz = v[:, 2]
    up = cz > 0.0
    t = extinction(cz)
    airglow = AIRGLOW_ZENITH_S10 * van_rhijn(cz)
    cos_e = np.clip(v @ np.asarray(sun_dir, float), -1.0, 1.0)
    beta = np.degrees(np.arcsin(np.clip(np.asarray(view_dirs_equatorial, float).reshape(-1, 3)
                                        @ ECLIPTIC_POLE_EQUATORIAL, -1.0, 1.0)))
    zodiacal = zodiacal_s10(np.degrees(np.arccos(cos_e)), beta)
    rgb = airglow[:, None] * AIRGLOW_RGB + zodiacal[:, None] * ZODIACAL_RGB
    return np.where(up[:, None], rgb * (t * S10_Y)[:, None], 0.0)
