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
    extras: dict = field(default_factory=dict)


def sky_frame(sun_dir, haziness, luts, overcast_amount=0.0, overcast_zenith_rgb=(0.0, 0.0, 0.0),
              overcast_ground_rgb=None, exposure=1.0):
    """The per-frame constants for a sun direction, the weather's haziness and overcast amount."""
    sun_dir = np.asarray(sun_dir, float)
    sun_dir = sun_dir / np.linalg.norm(sun_dir)
    sun_el = float(np.degrees(np.arcsin(np.clip(sun_dir[2], -1.0, 1.0))))
    kf = float(sky_lut.haziness_coordinate(haziness))
    k0 = min(int(np.floor(kf)), len(sky_lut.HAZINESS) - 1)
    k1 = min(k0 + 1, len(sky_lut.HAZINESS) - 1)
    t = kf - k0
    c = float(sky_lut.sun_coordinate(sun_el))
    cols = np.arange(sky_lut.SUN_COUNT)
    ground = [np.array([np.interp(c, cols, luts.ground[k, :, ch]) for ch in range(3)]) for k in (k0, k1)]
    zenith = np.asarray(overcast_zenith_rgb, float)
    og = np.asarray(overcast_ground_rgb if overcast_ground_rgb is not None else zenith * (7.0 / 9.0) * 0.3, float)
    return SkyFrame(sun_dir=sun_dir, sun_u=(c + 0.5) / sky_lut.SUN_COUNT,
                    row0=float(k0 * sky_lut.VIEW_COUNT), row1=float(k1 * sky_lut.VIEW_COUNT), slice_mix=t,
                    g0=sky_lut.HAZINESS[k0], g1=sky_lut.HAZINESS[k1],
                    ground_rgb=ground[0] * (1 - t) + ground[1] * t,
                    overcast_amount=float(np.clip(overcast_amount, 0.0, 1.0)),
                    overcast_zenith_rgb=zenith, overcast_ground_rgb=og, exposure=float(exposure))


def clear_sky(view_dirs, frame, luts):
    """The LUT sky exactly as the node group samples it (two slices, bilinear, ground below 0)."""
    view_dirs = np.asarray(view_dirs, float)
    el = np.degrees(np.arcsin(np.clip(view_dirs[:, 2], -1.0, 1.0)))
    cos_mu = np.clip(view_dirs @ frame.sun_dir, -1.0, 1.0)
    t = np.sqrt(np.clip(el, 0.0, 90.0) / 90.0) * (sky_lut.VIEW_COUNT - 1)
    height = luts.rayleigh.shape[0]
    u = np.full(len(view_dirs), frame.sun_u)
    pr = sky_lut.phase_rayleigh(cos_mu)[:, None]
    out = 0.0
    for row, g, w in ((frame.row0, frame.g0, 1.0 - frame.slice_mix), (frame.row1, frame.g1, frame.slice_mix)):
        v = (row + t + 0.5) / height
        r = sky_lut.sample_bilinear(luts.rayleigh, u, v)
        m = sky_lut.sample_bilinear(luts.mie, u, v)
        out = out + w * (r * pr + m * sky_lut.phase_mie(cos_mu, g)[:, None])
    above = (view_dirs[:, 2] >= 0.0)[:, None]
    return np.where(above, np.maximum(out, 0.0), frame.ground_rgb[None, :])


def overcast_sky(view_dirs, frame):
    """CIE standard overcast sky (ISO 15469 type 1): Lzoc (1 + 2 sin(elevation)) / 3; the ground below."""
    sin_el = np.clip(np.asarray(view_dirs, float)[:, 2], 0.0, 1.0)[:, None]
    above = (np.asarray(view_dirs)[:, 2] >= 0.0)[:, None]
    return np.where(above, frame.overcast_zenith_rgb[None, :] * (1.0 + 2.0 * sin_el) / 3.0,
                    frame.overcast_ground_rgb[None, :])


def sky_radiance(view_dirs, frame, luts):
    """The world's radiance along view_dirs (N, 3): clear and overcast mixed, times the exposure."""
    clear = clear_sky(view_dirs, frame, luts)
    over = overcast_sky(view_dirs, frame)
    a = frame.overcast_amount
    return frame.exposure * (clear * (1.0 - a) + over * a)
