"""Firmament's sky for one frame: the per-frame constants and the full sky radiance (numpy twin of the node group).

The world node group ("Firmament Sky", addon/nodes/sky_group.py) evaluates per pixel only what
depends on the view direction; everything that is constant over a frame (sun table column,
haziness slices, ground and overcast colours, exposure) is computed here once per frame by the
frame handler and written into the group's inputs. `sky_radiance` is the same computation in
numpy, term for term, so a Cycles panorama of the node group can be checked against it.

Terms (the talk's "layers of sky"): the LUT clear sky (core.sky_lut), mixed with the CIE
overcast sky (1 + 2 sin gamma)/3 * Lzoc by the weather's overcast amount (core.overcast for
Lzoc), the ground below the horizon; all multiplied by one exposure value (the talk's Exposure
slide: "exposure value is multiplied to all light sources, sky, etc.").
"""
import functools
import math
from dataclasses import dataclass, field

import numpy as np

from . import sky_lut


@dataclass
class SkyFrame:
    """Constants of one frame, in the order the node group takes them."""
    sun_dir: np.ndarray                  # unit, world frame (+Z up, +Y north)
    sun_u: float                         # texture u of the sun's column in the LUTs
    row0: float                          # first table row of the lower haziness slice
    row1: float                          # ... of the upper slice
    slice_mix: float                     # 0 = lower slice, 1 = upper
    g0: float                            # phaseM g of the lower slice
    g1: float
    ground_rgb: np.ndarray               # radiance of the ground below the horizon (clear sky)
    overcast_amount: float               # 0 clear .. 1 overcast
    overcast_zenith_rgb: np.ndarray      # CIE overcast zenith radiance Lzoc (RGB)
    overcast_ground_rgb: np.ndarray      # ground under an overcast sky
    exposure: float = 1.0                # multiplier applied to everything (1 = physical units)
    # celestial layer (camera rays only for the disks; the lamps carry their light)
    sun_disk_rgb: np.ndarray = field(default_factory=lambda: np.zeros(3))   # centre radiance, exposed
    sun_radius: float = 0.00465
    moon_dir: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, -1.0]))
    moon_lit_rgb: np.ndarray = field(default_factory=lambda: np.zeros(3))   # E (2p/pi) c(g), exposed
    moon_shine_rgb: np.ndarray = field(default_factory=lambda: np.zeros(3))  # earthshine term, exposed
    moon_radius: float = 0.00452
    star_matrix: np.ndarray = field(default_factory=lambda: np.eye(3))      # world -> equatorial
    star_scale: float = 0.0              # multiplier on the star map's values (exposure / map scale)


def ground_albedo_rgb(albedo):
    """The user's ground albedo as RGB in [0, 1] (None: the tables' own ground; a number: grey;
    NaN or out of range clipped), so a broken value draws a sensible ground instead of failing."""
    if albedo is None:
        return np.full(3, sky_lut.TABLE_GROUND_ALBEDO)
    a = np.broadcast_to(np.asarray(albedo, float).ravel()[:3], (3,)).copy()
    return np.clip(np.where(np.isfinite(a), a, sky_lut.TABLE_GROUND_ALBEDO), 0.0, 1.0)


def sky_frame(sun_dir, haziness, luts, overcast_amount=0.0, overcast_zenith_rgb=(0.0, 0.0, 0.0),
              overcast_ground_rgb=None, exposure=1.0, ground_albedo=None):
    """The per-frame constants for a sun direction, the weather's haziness and overcast amount.

    Below the horizon the views see the user's ground (the talk's "user-defined ground" of the sky
    cube map), a Lambertian surface of albedo `ground_albedo` (RGB; None: the tables' 0.3) lit by
    the sun and the sky: the tables' ground radiance times (a / 0.3) (1 - 0.3 S) / (1 - a S), S the
    air's spherical albedo (the light the ground sends up partly comes back: +1..6 % on the
    ground's irradiance at a = 0.6); under the overcast deck albedo times the CIE overcast sky's
    irradiance over pi, (7 / 9) Lzoc a. The sky above the horizon stays the tables' (fitted over a
    0.3 ground): in the reference atmosphere a 0.6 ground brightens the zenith sky by ~20 % at sun
    30 deg (snow brightens the sky), which is not modelled."""
    x, y, z = _unit3(sun_dir)
    sun_el = math.degrees(math.asin(min(max(z, -1.0), 1.0)))
    c, kf = sky_lut.scalar_coordinates(sun_el, haziness)
    k0 = min(int(kf), len(sky_lut.HAZINESS) - 1)
    k1 = min(k0 + 1, len(sky_lut.HAZINESS) - 1)
    t = kf - k0
    albedo = ground_albedo_rgb(ground_albedo)
    s = np.asarray(sky_lut.SPHERICAL_ALBEDO_RGB)
    a0 = sky_lut.TABLE_GROUND_ALBEDO
    ground = np.asarray(sky_lut.per_sun(luts.rows("ground"), sun_el, haziness), float) * (
        (albedo / a0) * (1.0 - a0 * s) / (1.0 - albedo * s))
    zenith = np.array([float(v) for v in overcast_zenith_rgb])
    og = zenith * ((7.0 / 9.0) * albedo) if overcast_ground_rgb is None else np.array([float(v) for v in overcast_ground_rgb])
    return SkyFrame(sun_dir=np.array([x, y, z]), sun_u=(c + 0.5) / sky_lut.SUN_COUNT,
                    row0=float(k0 * sky_lut.VIEW_COUNT), row1=float(k1 * sky_lut.VIEW_COUNT), slice_mix=t,
                    g0=sky_lut.HAZINESS[k0], g1=sky_lut.HAZINESS[k1],
                    ground_rgb=np.array(ground),
                    overcast_amount=min(max(float(overcast_amount), 0.0), 1.0),
                    overcast_zenith_rgb=zenith, overcast_ground_rgb=og, exposure=float(exposure))


def clear_sky(view_dirs, frame, luts):
    """The LUT sky exactly as the node group samples it (two slices, bilinear, ground below 0)."""
    view_dirs = np.asarray(view_dirs, float)
    el = np.degrees(np.arcsin(np.clip(view_dirs[:, 2], -1.0, 1.0)))
    cos_mu = np.clip(view_dirs @ frame.sun_dir, -1.0, 1.0)
    t = np.sqrt(np.clip(el, 0.0, 90.0) / 90.0) * (sky_lut.VIEW_COUNT - 1)
    height = luts.rayleigh.shape[0]
    u = np.full(len(view_dirs), frame.sun_u)
    out = 0.0
    for row, g, w in ((frame.row0, frame.g0, 1.0 - frame.slice_mix), (frame.row1, frame.g1, frame.slice_mix)):
        v = (row + t + 0.5) / height
        pr, pm, pt = sky_lut.phase_terms(cos_mu, g)
        out = out + w * (sky_lut.sample_bilinear(luts.rayleigh, u, v) * pr[:, None]
                         + sky_lut.sample_bilinear(luts.mie, u, v) * pm[:, None]
                         + sky_lut.sample_bilinear(luts.twilight, u, v) * pt[:, None])
    above = (view_dirs[:, 2] >= 0.0)[:, None]
    return np.where(above, np.maximum(out, 0.0), frame.ground_rgb[None, :])


def overcast_sky(view_dirs, frame):
    """CIE standard overcast sky (ISO 15469 type 1): Lzoc (1 + 2 sin(elevation)) / 3; the ground below."""
    sin_el = np.clip(np.asarray(view_dirs, float)[:, 2], 0.0, 1.0)[:, None]
    above = (np.asarray(view_dirs)[:, 2] >= 0.0)[:, None]
    return np.where(above, frame.overcast_zenith_rgb[None, :] * (1.0 + 2.0 * sin_el) / 3.0,
                    frame.overcast_ground_rgb[None, :])


DISK_EDGE_WIDTH_RAD = 4.0e-4      # core.celestial's anti-aliased rim
STAR_HORIZON_FADE = 10.0          # stars fade in over the first ~6 degrees above the horizon (extinction)


def celestial(view_dirs, frame, star_map=None):
    """Sun disk, moon disk and stars as the node group draws them for camera rays (exposure applied)."""
    from . import celestial as cel
    from . import stars
    v = np.asarray(view_dirs, float)
    out = np.zeros((len(v), 3))
    # sun: limb-darkened disk, angle from the chord
    theta = 2.0 * np.arcsin(np.minimum(0.5 * np.linalg.norm(v - frame.sun_dir, axis=1), 1.0))
    r = theta / frame.sun_radius
    mu = np.sqrt(np.maximum(1.0 - r * r, 0.0))
    cov = np.clip((frame.sun_radius + 0.5 * DISK_EDGE_WIDTH_RAD - theta) / DISK_EDGE_WIDTH_RAD, 0.0, 1.0)
    out += frame.sun_disk_rgb[None, :] * cel.sun_limb_darkening(mu) * cov[:, None]
    # moon: Lommel-Seeliger sphere lit from the sun
    m, sd = frame.moon_dir, frame.sun_dir
    d = v - m
    q = (d - (d @ m)[:, None] * m) / np.sin(frame.moon_radius)
    q = q / np.maximum(np.linalg.norm(q, axis=1) / cel.MOON_RIM_Q, 1.0)[:, None]
    mu = np.sqrt(np.maximum(1.0 - np.sum(q * q, axis=1), 0.0))
    mu0 = (q - mu[:, None] * m) @ sd
    lit = np.maximum(mu0, 0.0) / np.maximum(mu0 + mu, 1e-6)
    theta = 2.0 * np.arcsin(np.minimum(0.5 * np.linalg.norm(v - m, axis=1), 1.0))
    cov = np.clip((frame.moon_radius + 0.5 * DISK_EDGE_WIDTH_RAD - theta) / DISK_EDGE_WIDTH_RAD, 0.0, 1.0)
    out += (frame.moon_lit_rgb[None, :] * lit[:, None] + frame.moon_shine_rgb[None, :]) * cov[:, None]
    if star_map is not None and frame.star_scale > 0.0:
        eq = v @ np.asarray(frame.star_matrix, float).T
        fade = np.clip(v[:, 2] * STAR_HORIZON_FADE, 0.0, 1.0)[:, None]
        out += frame.star_scale * fade * stars.star_map_sample(star_map, eq)
    return out


def night_glow(view_dirs, frame):
    """The night sky's own light (core.night_sky: airglow, zodiacal light) for every ray, exposed and
    dimmed by the clouds like the stars (star_scale carries both: zero without a star frame)."""
    if frame.star_scale <= 0.0:
        return 0.0
    from . import night_sky
    v = np.asarray(view_dirs, float)
    eq = v @ np.asarray(frame.star_matrix, float).T
    return (frame.star_scale * STAR_MAP_SCALE) * night_sky.night_sky_glow(v, frame.sun_dir, eq)


def sky_radiance(view_dirs, frame, luts, star_map=None, camera=True):
    """The world's radiance along view_dirs (N, 3): clear and overcast mixed, times the exposure, the
    night sky's glow, plus for camera rays the sun and moon disks and the stars (already exposed)."""
    clear = clear_sky(view_dirs, frame, luts)
    over = overcast_sky(view_dirs, frame)
    a = frame.overcast_amount
    out = frame.exposure * (clear * (1.0 - a) + over * a) + night_glow(view_dirs, frame)
    if camera:
        out = out + celestial(view_dirs, frame, star_map)
    return out


# ---------------------------------------------------------------------------------------------
# one frame's lighting: the sky constants, the lamps and the exposure that scales all of them
# ---------------------------------------------------------------------------------------------

OVERCAST_BEAM_BLOCKING = 0.98    # a full overcast deck lets 2 % of the direct beam through (design value)


@dataclass
class Lighting:
    frame: SkyFrame                 # world group constants (exposure already applied)
    ev: float                       # exposure value used (EV100)
    scale: float                    # multiplier on physical radiance / irradiance
    sun_irradiance_rgb: np.ndarray  # physical direct sun at the observer, W m^-2 (Y/683 units)
    moon_irradiance_rgb: np.ndarray


def _unit3(v):
    """A direction as a unit (x, y, z) tuple of Python floats."""
    x, y, z = (float(c) for c in v)
    n = math.sqrt(x * x + y * y + z * z)
    return x / n, y / n, z / n


@functools.lru_cache(maxsize=1)
def _sun_disk_unit_irradiance():
    """Irradiance of a unit-centre-radiance sun disk (core.celestial, a fixed numerical integral)."""
    from . import celestial as cel
    return cel.sun_disk_irradiance(np.ones(3), cel.SUN_ANGULAR_RADIUS_RAD)


STAR_MAP_SCALE = 1.0e4            # core.stars.star_map(scale=...) of the baked map (half-float safe)


def frame_lighting(sun_dir, moon_dir, moon_fraction, haziness, overcast_amount, luts,
                   compensation_ev=0.0, ev_override=None, equatorial_matrix=None, night_brightness_ev=0.0,
                   ground_albedo=None):
    """Everything the rig needs for one frame, from unit sun/moon directions (world frame).

    The sun lamp carries the tabulated direct irradiance (reference atmosphere: transmittance,
    Earth's shadow, the disk setting), dimmed by the overcast deck; the moon lamp the same path
    times the full-Moon ratio (the talk: the Sun is ~400,000 times the Moon) and Allen's phase law.
    Exposure: core.exposure's automatic EV (plus compensation, and the artist's Night Brightness at
    night) unless ev_override is given; its scale multiplies the sky and both lamps, as in the talk.
    """
    from . import celestial as cel
    from . import exposure, overcast, sunlight
    sun = _unit3(sun_dir)
    moon = _unit3(moon_dir)
    sun_el = math.degrees(math.asin(min(max(sun[2], -1.0), 1.0)))
    moon_el = math.degrees(math.asin(min(max(moon[2], -1.0), 1.0)))
    fraction = float(moon_fraction)
    a = min(max(float(overcast_amount), 0.0), 1.0)
    if ev_override is None:
        ev = float(exposure.auto_exposure_ev(sun_el, moon_el, fraction, a, compensation_ev, night_brightness_ev))
    else:
        ev = float(ev_override) + float(compensation_ev)
    scale = float(exposure.exposure_scale(ev))
    beam = 1.0 - OVERCAST_BEAM_BLOCKING * a
    irradiance, transmittance = luts.rows("sun_irradiance"), luts.rows("sun_transmittance")
    moon_factor = beam * sunlight.FULL_MOON_TO_SUN * sunlight.lunar_phase_factor(fraction)
    sun_e = [beam * v for v in sky_lut.per_sun(irradiance, sun_el, haziness)]
    moon_e = [moon_factor * v for v in sky_lut.per_sun(irradiance, moon_el, haziness)]
    # overcast_radiance at the zenith: Lzoc times the overcast tint (the (1 + 2 sin)/3 ramp is 1 there)
    zenith_y = float(overcast.overcast_zenith_luminance_y(sun_el, moon_el, fraction))
    zenith = [zenith_y * float(v) for v in overcast.OVERCAST_TINT]
    frame = sky_frame(sun, haziness, luts, overcast_amount=a, overcast_zenith_rgb=zenith, exposure=scale,
                      ground_albedo=ground_albedo)
    # celestial layer: what reaches the observer through the atmosphere and the clouds, exposed
    toa = sky_lut.sun_outside_atmosphere(luts)
    sun_t = np.array(sky_lut.per_sun(transmittance, sun_el, haziness))
    moon_t = np.array(sky_lut.per_sun(transmittance, moon_el, haziness))
    clouds = 1.0 - a
    frame.sun_radius = cel.SUN_ANGULAR_RADIUS_RAD
    frame.moon_radius = cel.MOON_ANGULAR_RADIUS_RAD
    frame.sun_disk_rgb = toa * ((clouds * scale) / _sun_disk_unit_irradiance()) * sun_t
    frame.moon_dir = np.array(moon)
    # phase angle at the Moon, cos g = -moon . sun (core.celestial.moon_phase_angle_of)
    g = math.acos(min(max(-(moon[0] * sun[0] + moon[1] * sun[1] + moon[2] * sun[2]), -1.0), 1.0))
    lit_coeff = (2.0 * cel.MOON_ALBEDO / math.pi) * float(cel.moon_phase_correction(g))
    shine_coeff = (cel.MOON_ALBEDO / math.pi) * cel.EARTHSHINE_FACTOR * 0.5 * (1.0 - math.cos(g))
    moon_light = toa * moon_t * (clouds * scale)
    frame.moon_lit_rgb = moon_light * lit_coeff
    frame.moon_shine_rgb = moon_light * shine_coeff
    if equatorial_matrix is not None:
        frame.star_matrix = np.asarray(equatorial_matrix, float)
        frame.star_scale = scale * clouds / STAR_MAP_SCALE
    return Lighting(frame=frame, ev=ev, scale=scale, sun_irradiance_rgb=np.array(sun_e),
                    moon_irradiance_rgb=np.array(moon_e))
