"""Celestial objects of the talk's sky: the Sun's disk, the Moon as a lit sphere, the Milky Way, and
the rotation that turns the equatorial sky (stars) with local sidereal time.

"Rendering Techniques of Final Fantasy XV" (SIGGRAPH 2016), Sky Rendering: layers of celestial
objects (Milky Way, stars, Moon, Sun) under the clouds and atmosphere. Formulas and sources:
Sun: the quadratic limb-darkening law I(mu)/I(1) = 1 - u (1 - mu) - v (1 - mu^2), mu the cosine
of the emergent angle on the solar surface, with u(lambda) and v(lambda) the 5th-order polynomial
fits in wavelength (Angstrom) to the tables of Allen's Astrophysical Quantities (A. N. Cox ed.,
4th ed., 2000; the fits are those of SolarSoft's darklimb_u/darklimb_v and of sunpy),
evaluated at the 680 / 550 / 440 nm of core.sunlight's R / G / B bands; its disk-integrated mean
is 1 - u/3 - v/2. Moon: a sphere of geometric albedo p shaded with the Lommel-Seeliger law
(Hapke 1993, "Theory of Reflectance and Emittance Spectroscopy": r = w/(4 pi) mu0/(mu0+mu)),
normalised so that the full Moon's irradiance is p E alpha^2 (the definition of geometric
albedo), and given the Moon's measured phase curve by a per-phase factor: the Lommel-Seeliger
disk-integrated phase function 1 - sin(g/2) tan(g/2) ln(cot(g/4)) (the classical closed form, e.g.
Lumme & Bowell 1981, AJ 86, 1694; tests/core checks it against a direct integration) is replaced
by Allen's law 10^(-0.4 (0.026 g + 4e-9 g^4)) (g in degrees; Krisciunas & Schaefer 1991, PASP 103,
1033, eq. 9, as core.sunlight uses), so the disk integrates to the
same irradiance as core.sunlight.moon_lamp. Earthshine: Lommel-Seeliger lit from the Earth, the
Earth's irradiance at the Moon being 0.3 E (R_earth / d_moon)^2 times its illuminated fraction
(geometric albedo ~0.3, Goode et al. 2001, GRL 28, 1671). Milky Way: a smooth surface-brightness
model on galactic coordinates (J2000 pole RA 192.85948, Dec 27.12825; Hipparcos vol. 1 sect. 1.5.3
rotation matrix) in S10(V) units (one V = 10 star per square degree), rounded design values chosen
in the ranges of Roach & Gordon 1973 ("The Light of the Night Sky") and Leinert et al. 1998 (A&AS
127, 1, sect. 6), not a fit:
~25 S10 at the poles, ~100 S10 at the anticentre, ~300 S10 in the plane towards the inner Galaxy,
~1100 S10 in the Sagittarius star cloud, with a Great Rift of dust; see MILKY_WAY_* below.
Luminance: a V = 0 source outside the atmosphere gives 2.54e-6 lux (core.stars). Equatorial
frame: Meeus, "Astronomical Algorithms" (2nd ed.) eqs. 13.5/13.6 written as a rotation, and
precession from J2000 by Meeus eqs. 21.2/21.4 (optional). Radiances are W m^-2 sr^-1 in
scene-linear Rec.709 with Y = luminance / 683. Directions: unit vectors, world frame +X east,
+Y north, +Z up; equatorial frame +X to RA 0, +Y to RA 90 deg, +Z to the north celestial pole.
Pure numpy; every shading function has a GLSL twin of the same name in shaders_glsl/celestial_lib.glsl.
"""

import functools
import math

import numpy as np

from . import colour as _colour
from .xp import xp

__all__ = [
    "SUN_ANGULAR_RADIUS_RAD", "MOON_ANGULAR_RADIUS_RAD", "DISK_EDGE_WIDTH_RAD", "LIMB_DARKENING_U",
    "LIMB_DARKENING_V", "MOON_ALBEDO", "EARTHSHINE_FACTOR", "GALACTIC_FROM_EQUATORIAL",
    "limb_darkening_coefficients", "angle_between", "disk_coverage", "sun_limb_darkening", "sun_disk",
    "sun_disk_radiance_from_irradiance", "sun_disk_irradiance", "moon_phase_angle_of",
    "moon_phase_fraction_of", "lommel_seeliger_phase_integral", "moon_phase_law", "moon_phase_correction",
    "moon_disk", "moon_disk_irradiance", "galactic_coordinates", "milky_way_s10", "milky_way",
    "MILKY_WAY_RGB", "world_direction", "equatorial_direction", "precession_matrix", "equatorial_frame",
    "world_to_equatorial", "euler_xyz_from_matrix",
]

# ----------------------------------------------------------------------------------------------
# constants
# ----------------------------------------------------------------------------------------------

SUN_ANGULAR_RADIUS_RAD = math.radians(0.2666)    # 959.63" at 1 AU (as core.sunlight)
MOON_ANGULAR_RADIUS_RAD = math.radians(0.2590)   # 15'32.6" at the mean distance (as core.sunlight)
# Width of the anti-aliased rim of the Sun's and the Moon's disks: coverage falls linearly from 1 to 0
# over [r - w/2, r + w/2]. 4e-4 rad = 0.023 deg, about one pixel of a 50 deg wide, 1920 px image.
DISK_EDGE_WIDTH_RAD = 4.0e-4
BAND_WAVELENGTHS_NM = (680.0, 550.0, 440.0)      # R, G, B (core.sunlight.BAND_WAVELENGTHS_UM)

# Allen's Astrophysical Quantities (4th ed.) limb darkening, as 5th-order polynomials in lambda (A),
# valid 4000-15000 A: u = sum a_k lambda^k, v = sum b_k lambda^k.
_LIMB_U_POLY = (-8.9829751, 0.0069093916, -1.8144591e-6, 2.2540875e-10, -1.3389747e-14, 3.0453572e-19)
_LIMB_V_POLY = (9.2891180, -0.0062212632, 1.5788029e-6, -1.9359644e-10, 1.1444469e-14, -2.599494e-19)


def limb_darkening_coefficients(wavelength_nm):
    """(u, v) of the quadratic solar limb-darkening law at a wavelength in nm (400-1500 nm)."""
    lam = float(wavelength_nm) * 10.0
    powers = [lam ** k for k in range(6)]
    return (sum(a * p for a, p in zip(_LIMB_U_POLY, powers)),
            sum(b * p for b, p in zip(_LIMB_V_POLY, powers)))


LIMB_DARKENING_U = np.array([limb_darkening_coefficients(l)[0] for l in BAND_WAVELENGTHS_NM])  # ~(0.775, 0.914, 0.975)
LIMB_DARKENING_V = np.array([limb_darkening_coefficients(l)[1] for l in BAND_WAVELENGTHS_NM])  # ~(-0.194, -0.215, -0.149)

MOON_ALBEDO = 0.12                    # geometric albedo of the Moon in V (Allen's Astrophysical Quantities)
EARTH_RADIUS_KM = 6371.0
MOON_MEAN_DISTANCE_KM = 384400.0
EARTH_GEOMETRIC_ALBEDO = 0.3          # Goode et al. 2001 (earthshine): apparent albedo ~0.30
EARTHSHINE_FACTOR = EARTH_GEOMETRIC_ALBEDO * (EARTH_RADIUS_KM / MOON_MEAN_DISTANCE_KM) ** 2   # ~8.2e-5
MOON_PHASE_CORRECTION_MAX_DEG = 160.0  # Allen's law is a fit to |g| <~ 150-160 deg: the correction is frozen beyond
MOON_RIM_Q = 0.9999                    # |q| clamp: keeps mu >= 0.014 on the rim, so mu0 / (mu0 + mu) stays defined
_MIN_PHASE_RAD = 1e-4                  # keeps ln(cot(g/4)) finite at exactly full Moon

# Equatorial (J2000) -> galactic rotation (Hipparcos and Tycho Catalogues, ESA SP-1200, vol. 1,
# sect. 1.5.3, eq. 1.5.11): rows are the galactic x (to the centre), y (l = 90) and z (north pole).
GALACTIC_FROM_EQUATORIAL = np.array([
    [-0.0548755604, -0.8734370902, -0.4838350155],
    [+0.4941094279, -0.4448296300, +0.7469822445],
    [-0.8676661490, -0.1980763734, +0.4559837762],
])

# Milky Way surface brightness, S10(V) = one V = 10 star per square degree (see the module docstring):
#   S = POLE + PLANE * (MIN + (1 - MIN) (1 + cos l) / 2) * exp(-|b| / SCALE_B)
#       + BULGE * exp(-l^2 / (2 SIGMA_L^2) - (b - B0)^2 / (2 SIGMA_B^2))
#   times the Great Rift, exp(-RIFT_TAU * exp(-(b - RIFT_B)^2 / (2 RIFT_W^2)) * cos^2-window in l
#   of half-width RIFT_HALF_L around RIFT_L)
MILKY_WAY_POLE_S10 = 25.0             # 24.3 mag/arcsec^2, 21 ucd/m^2
MILKY_WAY_PLANE_S10 = 300.0           # in the plane towards the inner Galaxy: 21.6 mag/arcsec^2, 250 ucd/m^2
MILKY_WAY_PLANE_MIN = 0.3             # anticentre / inner-Galaxy plane brightness: ~100 S10, 22.8 mag/arcsec^2
MILKY_WAY_SCALE_B_DEG = 6.0
MILKY_WAY_BULGE_S10 = 900.0           # Sagittarius star cloud: ~1100 S10 with the disk, 20.2 mag/arcsec^2
MILKY_WAY_BULGE_SIGMA_L_DEG = 9.0
MILKY_WAY_BULGE_SIGMA_B_DEG = 5.0
MILKY_WAY_BULGE_B0_DEG = -3.0         # the star cloud sits south of the dust lane
MILKY_WAY_RIFT_TAU = 1.2
MILKY_WAY_RIFT_B_DEG = 1.0
MILKY_WAY_RIFT_W_DEG = 2.5
MILKY_WAY_RIFT_L_DEG = 35.0           # from Sagittarius/Ophiuchus (l ~ -10) to Cygnus (l ~ 80)
MILKY_WAY_RIFT_HALF_L_DEG = 50.0
MILKY_WAY_BV = 0.8                    # integrated light of the old disk: a little redder than the Sun (assumed)
S10_LUMINANCE_CD_M2 = _colour.MAG0_ILLUMINANCE_LUX * 1e-4 / math.radians(1.0) ** 2   # 8.34e-7 cd/m^2
MILKY_WAY_RGB = _colour.bv_to_rgb(MILKY_WAY_BV)   # luminance-1 colour; baked in celestial_lib.glsl


# ----------------------------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------------------------

def _dirs(view_dirs):
    v = np.asarray(view_dirs, dtype=float)
    return v.reshape(-1, 3)


def _unit(vector):
    v = np.asarray(vector, dtype=float).reshape(3)
    return v / np.linalg.norm(v)


def _rgb(value):
    return np.broadcast_to(np.asarray(value, dtype=float), (3,))


def angle_between(view_dirs, direction):
    """Angle (rad) between each view direction and a direction, from the chord: 2 asin(|v - d| / 2).

    Unlike acos(v.d), this keeps full precision at the small angles of the Sun's and Moon's disks
    (in float32, acos near 1 cannot resolve angles below ~3.5e-4 rad, 7 % of the Sun's radius)."""
    d = _dirs(view_dirs) - _unit(direction)
    return 2.0 * np.arcsin(np.minimum(0.5 * np.linalg.norm(d, axis=1), 1.0))


def disk_coverage(theta, radius_rad, edge_width_rad=DISK_EDGE_WIDTH_RAD):
    """Anti-aliased coverage of a disk: 1 inside r - w/2, 0 outside r + w/2, linear between (a pixel
    box filter across a straight edge)."""
    w = max(float(edge_width_rad), 1e-9)
    return np.clip((float(radius_rad) + 0.5 * w - np.asarray(theta, float)) / w, 0.0, 1.0)


# ----------------------------------------------------------------------------------------------
# the Sun
# ----------------------------------------------------------------------------------------------

def sun_limb_darkening(mu):
    """I(mu)/I(1) per R, G, B of the quadratic law with Allen's coefficients; (N,) -> (N, 3).
    mu = cos of the emergent angle = sqrt(1 - (r/R)^2) at fractional disk radius r/R."""
    mu = np.asarray(mu, float).reshape(-1, 1)
    return 1.0 - LIMB_DARKENING_U * (1.0 - mu) - LIMB_DARKENING_V * (1.0 - mu * mu)


def sun_disk(view_dirs, sun_dir, angular_radius_rad, center_radiance_rgb, edge_width_rad=DISK_EDGE_WIDTH_RAD):
    """Radiance (N, 3) of the Sun's limb-darkened disk seen along each view direction.

    ``center_radiance_rgb``: radiance at the disk centre (see :func:`sun_disk_radiance_from_irradiance`;
    atmospheric transmittance is the caller's). With r = theta / radius (theta from the chord,
    :func:`angle_between`): mu = sqrt(max(1 - r^2, 0)), L = L_c * limb(mu) * coverage(theta). Zero
    outside radius + edge/2."""
    theta = angle_between(view_dirs, sun_dir)
    r = theta / float(angular_radius_rad)
    mu = np.sqrt(np.maximum(1.0 - r * r, 0.0))
    cov = disk_coverage(theta, angular_radius_rad, edge_width_rad)
    return _rgb(center_radiance_rgb) * sun_limb_darkening(mu) * cov[:, None]


def _radial_integral(profile, radius, edge, n=20001):
    """int profile(theta) 2 pi sin(theta) d theta over [0, radius + edge/2] (trapezoid, fine grid)."""
    t = np.linspace(0.0, radius + 0.5 * max(edge, 1e-9), n)
    f = profile(t) * (2.0 * np.pi * np.sin(t))[:, None]
    return np.trapezoid(f, t, axis=0)


def sun_disk_irradiance(center_radiance_rgb, angular_radius_rad, edge_width_rad=DISK_EDGE_WIDTH_RAD):
    """Irradiance (3,) on a surface facing the Sun from :func:`sun_disk`'s radiance (its integral)."""
    a = float(angular_radius_rad)

    def profile(t):
        r = t / a
        mu = np.sqrt(np.maximum(1.0 - r * r, 0.0))
        return sun_limb_darkening(mu) * disk_coverage(t, a, edge_width_rad)[:, None]
    return _rgb(center_radiance_rgb) * _radial_integral(profile, a, edge_width_rad)


def sun_disk_radiance_from_irradiance(irradiance_rgb, angular_radius_rad=SUN_ANGULAR_RADIUS_RAD,
                                      edge_width_rad=DISK_EDGE_WIDTH_RAD):
    """Centre radiance (3,) that makes :func:`sun_disk` integrate to ``irradiance_rgb`` (normal
    incidence). Without the rim this is E / (pi r^2 (1 - u/3 - v/2)) per channel; the rim is included
    numerically. For the Sun at the top of the atmosphere (127 klx, Y = 186) about Y = 2.6e6."""
    return _rgb(irradiance_rgb) / sun_disk_irradiance(np.ones(3), angular_radius_rad, edge_width_rad)


# ----------------------------------------------------------------------------------------------
# the Moon
# ----------------------------------------------------------------------------------------------

def moon_phase_angle_of(moon_dir, sun_dir):
    """Phase angle g (rad, 0 full .. pi new) of the Moon from the observer's directions: the angle at
    the Moon between the Sun and the observer, cos g = -moon . sun (the Sun's ~0.15 deg parallax
    between the Earth and the Moon is neglected)."""
    c = -float(np.dot(_unit(moon_dir), _unit(sun_dir)))
    return math.acos(min(max(c, -1.0), 1.0))


def moon_phase_fraction_of(moon_dir, sun_dir):
    """Illuminated fraction (1 + cos g) / 2 of the disk (Meeus eq. 48.1) from the two directions."""
    return 0.5 * (1.0 + math.cos(moon_phase_angle_of(moon_dir, sun_dir)))


def lommel_seeliger_phase_integral(phase_rad):
    """Disk-integrated brightness of a Lommel-Seeliger sphere relative to full:
    1 - sin(g/2) tan(g/2) ln(cot(g/4)); 1 at g = 0, 0 at g = pi (g clamped to [1e-4, pi - 1e-4])."""
    m = xp(phase_rad)
    g = m.clip(m.asarray(phase_rad, float), _MIN_PHASE_RAD, math.pi - _MIN_PHASE_RAD)
    return 1.0 - m.sin(0.5 * g) * m.tan(0.5 * g) * m.log(1.0 / m.tan(0.25 * g))


def moon_phase_law(phase_rad):
    """Allen's lunar phase law: brightness relative to full, 10^(-0.4 (0.026 g + 4e-9 g^4)), g in deg."""
    m = xp(phase_rad)
    gd = m.degrees(m.abs(m.asarray(phase_rad, float)))
    return 10.0 ** (-0.4 * (0.026 * gd + 4e-9 * gd ** 4))


def moon_phase_correction(phase_rad):
    """Per-phase factor on the Lommel-Seeliger Moon so its disk integral follows Allen's law:
    moon_phase_law(g) / lommel_seeliger_phase_integral(g), frozen beyond 160 deg (1 at full, 0.24 at
    quarter, ~0.096 beyond 150 deg)."""
    m = xp(phase_rad)
    g = m.minimum(m.asarray(phase_rad, float), math.radians(MOON_PHASE_CORRECTION_MAX_DEG))
    return moon_phase_law(g) / lommel_seeliger_phase_integral(g)


def moon_disk(view_dirs, moon_dir, sun_dir, angular_radius_rad, irradiance_rgb, albedo=MOON_ALBEDO,
              earthshine=EARTHSHINE_FACTOR, edge_width_rad=DISK_EDGE_WIDTH_RAD):
    """Radiance (N, 3) of the Moon, a sphere lit from ``sun_dir``, along each view direction.

    ``irradiance_rgb``: the SUNLIGHT falling on the Moon (the top-of-atmosphere solar irradiance, Y =
    127 klx / 683 = 186; any transmittance of the observer's atmosphere towards the Moon is the
    caller's). ``albedo``: geometric albedo p. Per pixel: d = v - m, q = (d - (d.m) m) / sin(radius)
    (the disk coordinate, clamped to |q| <= 0.9999), mu = sqrt(1 - |q|^2), the surface normal
    n = q - mu m, mu0 = n . s. Lommel-Seeliger with the phase correction c(g):
    L = E (2p/pi) c(g) max(mu0, 0) / max(mu0 + mu, 1e-6) + E (p/pi) earthshine (1 - cos g)/2,
    times the rim coverage. At full Moon L = E p / pi, flat across the disk, integrating to E p r^2."""
    v = _dirs(view_dirs)
    m, s = _unit(moon_dir), _unit(sun_dir)
    a = float(angular_radius_rad)
    d = v - m
    perp = d - (d @ m)[:, None] * m
    q = perp / math.sin(a)
    qlen = np.linalg.norm(q, axis=1)
    q = q / np.maximum(qlen / MOON_RIM_Q, 1.0)[:, None]
    mu = np.sqrt(np.maximum(1.0 - np.sum(q * q, axis=1), 0.0))
    n = q - mu[:, None] * m
    mu0 = n @ s
    cos_g = -float(m @ s)
    g = math.acos(min(max(cos_g, -1.0), 1.0))
    lit = (2.0 * albedo / math.pi) * float(moon_phase_correction(g)) * np.maximum(mu0, 0.0) \
        / np.maximum(mu0 + mu, 1e-6)
    shine = (albedo / math.pi) * earthshine * 0.5 * (1.0 - cos_g)
    theta = angle_between(v, m)
    return _rgb(irradiance_rgb) * ((lit + shine) * disk_coverage(theta, a, edge_width_rad))[:, None]


def moon_disk_irradiance(moon_dir, sun_dir, angular_radius_rad, irradiance_rgb, albedo=MOON_ALBEDO,
                         earthshine=EARTHSHINE_FACTOR):
    """The irradiance (3,) :func:`moon_disk` integrates to with a vanishing rim: p E r^2 (Allen(g) +
    earthshine (1 - cos g)/2) (beyond g = 160 deg the Lommel-Seeliger curve times the frozen correction).
    The anti-aliased rim adds about w / (2 r) (4 % at the default w) of the lit limb's brightness, which
    only matters for thin crescents (at g = 170 deg the crescent is narrower than the rim)."""
    g = moon_phase_angle_of(moon_dir, sun_dir)
    phase = float(moon_phase_correction(g) * lommel_seeliger_phase_integral(g))
    r2 = float(angular_radius_rad) ** 2
    return _rgb(irradiance_rgb) * albedo * r2 * (phase + earthshine * 0.5 * (1.0 - math.cos(g)))


# ----------------------------------------------------------------------------------------------
# the Milky Way
# ----------------------------------------------------------------------------------------------

def galactic_coordinates(view_dirs_equatorial):
    """(l, b) in radians, l in (-pi, pi], of J2000 equatorial unit vectors (N, 3)."""
    g = _dirs(view_dirs_equatorial) @ GALACTIC_FROM_EQUATORIAL.T
    return np.arctan2(g[:, 1], g[:, 0]), np.arcsin(np.clip(g[:, 2], -1.0, 1.0))


def milky_way_s10(view_dirs_equatorial):
    """Surface brightness (N,) of the Milky Way model in S10(V) units (formula at MILKY_WAY_*)."""
    l, b = galactic_coordinates(view_dirs_equatorial)
    ld, bd = np.degrees(l), np.degrees(b)
    plane = MILKY_WAY_PLANE_S10 * (MILKY_WAY_PLANE_MIN + (1.0 - MILKY_WAY_PLANE_MIN) * 0.5 * (1.0 + np.cos(l)))
    disk = plane * np.exp(-np.abs(bd) / MILKY_WAY_SCALE_B_DEG)
    bulge = MILKY_WAY_BULGE_S10 * np.exp(-0.5 * (ld / MILKY_WAY_BULGE_SIGMA_L_DEG) ** 2
                                         - 0.5 * ((bd - MILKY_WAY_BULGE_B0_DEG) / MILKY_WAY_BULGE_SIGMA_B_DEG) ** 2)
    x = np.clip((ld - MILKY_WAY_RIFT_L_DEG) / MILKY_WAY_RIFT_HALF_L_DEG, -1.0, 1.0)
    window = np.cos(0.5 * np.pi * x) ** 2
    tau = MILKY_WAY_RIFT_TAU * window * np.exp(-0.5 * ((bd - MILKY_WAY_RIFT_B_DEG) / MILKY_WAY_RIFT_W_DEG) ** 2)
    return MILKY_WAY_POLE_S10 + (disk + bulge) * np.exp(-tau)


def milky_way(view_dirs_equatorial):
    """Radiance (N, 3) of the Milky Way, outside the atmosphere, along equatorial (J2000) directions.
    S10 -> luminance: 1 S10 = 2.54e-10 lux per square degree = 8.34e-7 cd/m^2; Y = cd/m^2 / 683."""
    s10 = milky_way_s10(view_dirs_equatorial)
    return (s10 * (S10_LUMINANCE_CD_M2 / 683.0))[:, None] * MILKY_WAY_RGB


# ----------------------------------------------------------------------------------------------
# frames
# ----------------------------------------------------------------------------------------------

def world_direction(azimuth_deg, elevation_deg):
    """World unit vector(s) (..., 3) of azimuth (clockwise from north) and elevation, in degrees."""
    az, el = np.radians(azimuth_deg), np.radians(elevation_deg)
    return np.stack(np.broadcast_arrays(np.sin(az) * np.cos(el), np.cos(az) * np.cos(el), np.sin(el)), -1)


def equatorial_direction(ra_deg, dec_deg):
    """Equatorial unit vector(s) (..., 3) of right ascension and declination in degrees."""
    ra, dec = np.radians(ra_deg), np.radians(dec_deg)
    return np.stack(np.broadcast_arrays(np.cos(dec) * np.cos(ra), np.cos(dec) * np.sin(ra), np.sin(dec)), -1)


def _rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@functools.lru_cache(maxsize=16)
def _precession_matrix(T):
    arcsec = math.pi / (180.0 * 3600.0)
    zeta = (2306.2181 * T + 0.30188 * T * T + 0.017998 * T ** 3) * arcsec
    z = (2306.2181 * T + 1.09468 * T * T + 0.018203 * T ** 3) * arcsec
    th = (2004.3109 * T - 0.42665 * T * T - 0.041833 * T ** 3) * arcsec
    c, s = math.cos(th), math.sin(th)
    ry = np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])
    m = _rot_z(z) @ ry @ _rot_z(zeta)
    m.flags.writeable = False
    return m


def precession_matrix(years_since_j2000):
    """3x3 P with e_date = P e_J2000: rigorous precession from J2000 (Meeus eqs. 21.2 and 21.4),
    P = Rz(z) Ry'(theta) Rz(zeta) where Ry' maps (x, z) -> (cos th x - sin th z, sin th x + cos th z)."""
    return _precession_matrix(float(years_since_j2000) / 100.0).copy()


def equatorial_frame(latitude_deg, local_sidereal_time_deg, precession_years=0.0):
    """3x3 M with e = M w: world (east, north, up) directions -> equatorial J2000 unit vectors.

    From the hour angle H = LST - RA (Meeus eqs. 13.5/13.6): east = -cos d sin H,
    north = sin d cos phi - cos d sin phi cos H, up = sin d sin phi + cos d cos phi cos H, i.e.
    w = A e_date with rows A = [(-sin t, cos t, 0), (-sin phi cos t, -sin phi sin t, cos phi),
    (cos phi cos t, cos phi sin t, sin phi)], t = LST. M = P^T A^T with P the precession from J2000 to
    the date ``precession_years`` Julian years after J2000 (default 0: precession ignored, stars then
    drift ~50"/year in longitude, 0.35 deg by 2025). Use the APPARENT sidereal time of
    core.astronomy.local_sidereal_time_deg. For arrays of row vectors: e = w @ M.T (world_to_equatorial)."""
    phi, t = math.radians(latitude_deg), math.radians(local_sidereal_time_deg)
    sp, cp, st, ct = math.sin(phi), math.cos(phi), math.sin(t), math.cos(t)
    a = np.array([[-st, ct, 0.0],
                  [-sp * ct, -sp * st, cp],
                  [cp * ct, cp * st, sp]])
    m = a.T
    if precession_years:
        m = precession_matrix(precession_years).T @ m
    return m


def world_to_equatorial(view_dirs, frame):
    """Equatorial directions (N, 3) of world directions through an :func:`equatorial_frame` matrix."""
    return _dirs(view_dirs) @ np.asarray(frame, float).T


def euler_xyz_from_matrix(matrix):
    """(x, y, z) Euler angles in radians with Rz(z) Ry(y) Rx(x) = matrix (Blender's 'XYZ' order, as the
    Vector Rotate and Mapping nodes apply a rotation), for a rotation matrix."""
    m = np.asarray(matrix, float)
    y = math.atan2(-m[2, 0], math.hypot(m[0, 0], m[1, 0]))
    x = math.atan2(m[2, 1], m[2, 2])
    z = math.atan2(m[1, 0], m[0, 0])
    return x, y, z
