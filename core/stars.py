"""Stars: the bright-star catalogue plus a procedural faint field, their brightness and colour, and the
equirectangular star map (stars + Milky Way) that the sky samples in equatorial coordinates.

"Rendering Techniques of Final Fantasy XV" (SIGGRAPH 2016), Sky Rendering: small stars and large
stars as layers of celestial objects. Sources: positions and V magnitudes of the bright stars from
the Hipparcos Catalogue via PyEphem (core/star_catalog.py, tools/make_star_catalog.py); the faint
field follows the whole-sky star counts log10 N(<V) = 0.5 V + log10(4800) - 3, i.e. ~4800 stars
brighter than V = 6 and ~8500 brighter than 6.5 (the star-count tables of Allen's Astrophysical
Quantities, 4th ed., 2000; the Yale Bright Star Catalogue has 9110 entries to V ~ 6.5), with a mild
concentration to the galactic plane (density 1 + 1.5 exp(-|b| / 15 deg), an assumption of the order
of Seares' counts). Brightness: a star of magnitude V gives E = 2.54e-6 * 10^(-0.4 V) lux outside
the atmosphere (Allen's Astrophysical Quantities; equivalently E = 10^(-0.4 (V + 13.98)) lux; the
same zero point puts the Sun, V = -26.74, at 127 klx, the luminous solar constant, and the full
Moon, V = -12.73, at 0.32 lux; the often-quoted 14.18 would make the Sun 105 klx). Colour: B-V to
effective temperature by Ballesteros (2012, EPL 97, 34008), T = 4600 K (1/(0.92 (B-V) + 1.7) +
1/(0.92 (B-V) + 0.62)), then a Planck spectrum through the CIE 1931 colour-matching functions (the
multi-lobe Gaussian fit of Wyman, Sloan & Shirley 2013, JCGT 2(2)) to XYZ and Rec.709 linear RGB
(IEC 61966-2-1 matrix, D65 white), normalised to luminance 1. Radiance units: W m^-2 sr^-1 in
scene-linear Rec.709 with Y = luminance / 683 (illuminance likewise: Y = lux / 683).

Star map layout: exactly what Blender's Environment Texture node (equirectangular) reads for a
direction vector, here an EQUATORIAL unit vector e = (cos d cos a, cos d sin a, sin d):
u = 0.5 - atan2(e_y, e_x) / (2 pi)  (wrapped to [0, 1); u = 0.5 - RA / 360),
v = 0.5 + asin(e_z) / pi            (v = 0.5 + Dec / 180),
image[j, i] (row j = 0 at the BOTTOM, Dec -90, as Blender image pixels and GL textures) holds the
texel centred at u = (i + 0.5) / W, v = (j + 0.5) / H. Each star's irradiance is spread over a
Gaussian of sigma = STAR_SIGMA_TEXELS texel heights (pi / H rad) and normalised over the texels'
solid angles, so sum(radiance * texel solid angle) = the star's irradiance exactly.
"""

import functools
import math

import numpy as np

from . import colour, star_catalog

__all__ = [
    "MAG0_ILLUMINANCE_LUX", "STAR_SIGMA_TEXELS", "STAR_FIELD_SEED", "FAINT_FIELD_MAG_RANGE",
    "star_illuminance_lux", "star_irradiance_y", "bv_to_temperature", "cie_xyz_bar", "planck_rgb", "bv_to_rgb",
    "star_count_law", "catalog_stars", "procedural_stars", "all_stars", "star_radiance", "star_map_uv",
    "star_map_direction", "texel_solid_angles", "star_map", "star_map_sample",
]

MAG0_ILLUMINANCE_LUX = colour.MAG0_ILLUMINANCE_LUX   # V = 0 outside the atmosphere (Allen's Astrophysical Quantities)
STAR_SIGMA_TEXELS = 0.6               # footprint sigma in texel heights: >= 0.5 keeps the discrete sum exact to ~1e-3
STAR_FIELD_SEED = 20160724            # the faint field is deterministic (numpy's frozen RandomState stream)
FAINT_FIELD_MAG_RANGE = (2.0, 6.5)    # magnitudes the procedural field fills (the catalogue covers V < 2 well)
STAR_COUNT_SLOPE = 0.5                # d log10 N(<V) / dV
STAR_COUNT_AT_6 = 4800.0              # stars brighter than V = 6 over the whole sky
GALACTIC_CONCENTRATION = (1.5, 15.0)  # density 1 + A exp(-|b| / B deg)

# colour and the magnitude zero point: core.colour's (one place for the whole project)
XYZ_TO_REC709 = colour.XYZ_TO_REC709
REC709_LUMINANCE = colour.REC709_LUMINANCE


# ----------------------------------------------------------------------------------------------
# brightness and colour
# ----------------------------------------------------------------------------------------------

def star_illuminance_lux(vmag):
    """Illuminance (lux) outside the atmosphere of a source of V magnitude ``vmag``."""
    return MAG0_ILLUMINANCE_LUX * 10.0 ** (-0.4 * np.asarray(vmag, float))


def star_irradiance_y(vmag):
    """The same in this project's radiometric units: Y irradiance = lux / 683."""
    return star_illuminance_lux(vmag) / 683.0


bv_to_temperature = colour.bv_to_temperature
planck_rgb = colour.planck_rgb
bv_to_rgb = colour.bv_to_rgb


def cie_xyz_bar(lam_nm):
    """CIE 1931 2-degree colour-matching functions (x, y, z) at wavelengths in nm, (N, 3)
    (core.colour.cie_1931_cmf, flattened)."""
    return colour.cie_1931_cmf(np.asarray(lam_nm, float).reshape(-1))


# ----------------------------------------------------------------------------------------------
# the stars
# ----------------------------------------------------------------------------------------------

def star_count_law(vmag):
    """Whole-sky number of stars brighter than ``vmag``: 10^(0.5 V + log10(4800) - 3)."""
    return 10.0 ** (STAR_COUNT_SLOPE * (np.asarray(vmag, float) - 6.0) + math.log10(STAR_COUNT_AT_6))


def catalog_stars():
    """The bright-star catalogue as a dict of arrays: ra_deg, dec_deg, vmag, bv (+ names)."""
    rows = star_catalog.STARS
    return {"name": [r[0] for r in rows],
            "ra_deg": np.array([r[1] for r in rows]), "dec_deg": np.array([r[2] for r in rows]),
            "vmag": np.array([r[3] for r in rows]), "bv": np.array([r[4] for r in rows])}


@functools.lru_cache(maxsize=4)
def _procedural(seed, m_lo, m_hi, count):
    rng = np.random.RandomState(seed)
    a, scale = GALACTIC_CONCENTRATION
    keep_l, keep_z = [], []
    while sum(len(k) for k in keep_l) < count:
        n = 2 * count
        z = rng.uniform(-1.0, 1.0, n)                 # sin b: uniform on the sphere
        lon = rng.uniform(-math.pi, math.pi, n)
        b_deg = np.degrees(np.arcsin(z))
        accept = rng.uniform(0.0, 1.0 + a, n) < 1.0 + a * np.exp(-np.abs(b_deg) / scale)
        keep_l.append(lon[accept])
        keep_z.append(z[accept])
    lon = np.concatenate(keep_l)[:count]
    z = np.concatenate(keep_z)[:count]
    r = np.sqrt(1.0 - z * z)
    gal = np.stack([r * np.cos(lon), r * np.sin(lon), z], -1)
    from .celestial import GALACTIC_FROM_EQUATORIAL   # lazy: celestial imports this module
    eq = gal @ GALACTIC_FROM_EQUATORIAL             # rows: e = G^T g
    lo, hi = 10.0 ** (0.5 * m_lo), 10.0 ** (0.5 * m_hi)
    vmag = 2.0 * np.log10(lo + rng.uniform(0.0, 1.0, count) * (hi - lo))   # N(<m) ~ 10^(0.5 m)
    # B-V: the bimodal distribution of naked-eye stars (B/A dwarfs near 0, K giants near 1.1), assumed.
    hot = rng.uniform(0.0, 1.0, count) < 0.45
    bv = np.where(hot, rng.normal(0.05, 0.15, count), rng.normal(1.05, 0.25, count))
    bv = np.clip(bv, -0.3, 1.9)
    ra = np.degrees(np.arctan2(eq[:, 1], eq[:, 0])) % 360.0
    dec = np.degrees(np.arcsin(np.clip(eq[:, 2], -1.0, 1.0)))
    return ra, dec, vmag, bv


def procedural_stars(seed=STAR_FIELD_SEED, mag_range=FAINT_FIELD_MAG_RANGE):
    """The deterministic faint field: as many stars in ``mag_range`` as the count law asks for, less
    the catalogue's own stars in that range. Dict of arrays ra_deg, dec_deg, vmag, bv."""
    m_lo, m_hi = map(float, mag_range)
    cat = catalog_stars()["vmag"]
    in_range = int(np.sum((cat >= m_lo) & (cat < m_hi)))
    count = max(int(round(star_count_law(m_hi) - star_count_law(m_lo))) - in_range, 0)
    ra, dec, vmag, bv = _procedural(int(seed), m_lo, m_hi, count)
    return {"ra_deg": ra.copy(), "dec_deg": dec.copy(), "vmag": vmag.copy(), "bv": bv.copy()}


def all_stars(seed=STAR_FIELD_SEED):
    """Catalogue + faint field, dict of arrays ra_deg, dec_deg, vmag, bv (catalogue first)."""
    cat, faint = catalog_stars(), procedural_stars(seed)
    return {k: np.concatenate([cat[k], faint[k]]) for k in ("ra_deg", "dec_deg", "vmag", "bv")}


def _star_vectors(stars):
    ra, dec = np.radians(stars["ra_deg"]), np.radians(stars["dec_deg"])
    return np.stack([np.cos(dec) * np.cos(ra), np.cos(dec) * np.sin(ra), np.sin(dec)], -1)


def _star_flux_rgb(stars):
    return star_irradiance_y(stars["vmag"])[:, None] * bv_to_rgb(np.asarray(stars["bv"], float))


def star_radiance(view_dirs_equatorial, sigma_rad, stars=None, include_milky_way=False):
    """Radiance (N, 3) of the stars, each a normalised Gaussian of angular sigma ``sigma_rad``:
    L = sum_k E_k rgb_k exp(-theta_k^2 / (2 sigma^2)) / (2 pi sigma^2), theta from the chord (the
    continuous counterpart of :func:`star_map` at sigma = STAR_SIGMA_TEXELS * pi / H)."""
    v = np.asarray(view_dirs_equatorial, float).reshape(-1, 3)
    stars = all_stars() if stars is None else stars
    sv = _star_vectors(stars)
    flux = _star_flux_rgb(stars)
    out = np.zeros((len(v), 3))
    sigma = float(sigma_rad)
    cos_cut = math.cos(min(8.0 * sigma, math.pi))
    for start in range(0, len(sv), 512):
        s = sv[start:start + 512]
        dots = v @ s.T
        rows, cols = np.nonzero(dots > cos_cut)
        if len(rows) == 0:
            continue
        chord = np.linalg.norm(v[rows] - s[cols], axis=1)
        theta = 2.0 * np.arcsin(np.minimum(0.5 * chord, 1.0))
        w = np.exp(-0.5 * (theta / sigma) ** 2) / (2.0 * math.pi * sigma * sigma)
        np.add.at(out, rows, w[:, None] * flux[start + cols])
    if include_milky_way:
        from .celestial import milky_way
        out += milky_way(v)
    return out


# ----------------------------------------------------------------------------------------------
# the map
# ----------------------------------------------------------------------------------------------

def star_map_uv(view_dirs_equatorial):
    """(u, v) arrays of equatorial directions in the star map (Blender's equirectangular mapping)."""
    e = np.asarray(view_dirs_equatorial, float).reshape(-1, 3)
    u = (0.5 - np.arctan2(e[:, 1], e[:, 0]) / (2.0 * math.pi)) % 1.0
    v = 0.5 + np.arcsin(np.clip(e[:, 2], -1.0, 1.0)) / math.pi
    return u, v


def star_map_direction(u, v):
    """Equatorial unit vectors (..., 3) of map coordinates (inverse of :func:`star_map_uv`)."""
    ra = 2.0 * math.pi * (0.5 - np.asarray(u, float))
    dec = math.pi * (np.asarray(v, float) - 0.5)
    return np.stack(np.broadcast_arrays(np.cos(dec) * np.cos(ra), np.cos(dec) * np.sin(ra), np.sin(dec)), -1)


def texel_solid_angles(width, height):
    """Solid angle (sr) of one texel in each row, (height,): (2 pi / W) (sin d_top - sin d_bottom)."""
    edges = math.pi * (np.arange(height + 1) / height - 0.5)
    return (2.0 * math.pi / width) * np.diff(np.sin(edges))


def star_map(width, height, include_milky_way=True, scale=1.0, sigma_texels=STAR_SIGMA_TEXELS,
             seed=STAR_FIELD_SEED, stars=None):
    """Bake the stars (and the Milky Way) into a float32 (height, width, 3) equirectangular map.

    Layout: see the module docstring (u = 0.5 - RA/360, v = 0.5 + Dec/180, row 0 at the bottom).
    Values are radiance times ``scale`` (e.g. 1e4 so a half-float texture keeps the Milky Way's
    ~4e-7 out of the subnormals; divide by it when sampling). Deterministic for a given seed."""
    w, h = int(width), int(height)
    stars = all_stars(seed) if stars is None else stars
    img = np.zeros((h, w, 3))
    d_dec = math.pi / h
    d_ra = 2.0 * math.pi / w
    sigma = float(sigma_texels) * d_dec
    reach = 4.0 * sigma
    dec_c = math.pi * ((np.arange(h) + 0.5) / h - 0.5)
    u_c = (np.arange(w) + 0.5) / w
    ra_c = 2.0 * math.pi * (0.5 - u_c)
    cos_dec, sin_dec = np.cos(dec_c), np.sin(dec_c)
    cos_ra, sin_ra = np.cos(ra_c), np.sin(ra_c)
    omega = texel_solid_angles(w, h)
    sv = _star_vectors(stars)
    flux = _star_flux_rgb(stars)
    dec_s = np.radians(stars["dec_deg"])
    ra_s = np.radians(stars["ra_deg"])
    # Each star's window: rows within `reach` of it, columns within `reach` at the row nearest the
    # pole. Stars are grouped by their window width so each group is one vectorised block.
    y = (dec_s / math.pi + 0.5) * h - 0.5
    n_rows = int(math.ceil(2.0 * reach / d_dec)) + 2
    j_start = np.floor(y - reach / d_dec).astype(int)
    far = np.cos(np.minimum(np.abs(dec_s) + reach + d_dec, 0.5 * math.pi))
    half = np.ceil(reach / (d_ra * np.maximum(far, 1e-9)) + 1.0)
    half = np.where(2 * half + 1 >= w, w, half).astype(int)      # w: the whole row
    x = (0.5 - ra_s / (2.0 * math.pi)) * w - 0.5
    flat = np.zeros((3, h * w))
    for width_key in np.unique(half):
        sel = np.nonzero(half == width_key)[0]
        if width_key >= w:
            cols = np.broadcast_to(np.arange(w), (len(sel), w))
        else:
            c0 = np.floor(x[sel] - width_key).astype(int)
            cols = (c0[:, None] + np.arange(2 * width_key + 2)[None, :]) % w
        rows = j_start[sel][:, None] + np.arange(n_rows)[None, :]
        valid = (rows >= 0) & (rows < h)
        rows_c = np.clip(rows, 0, h - 1)
        ct = cos_dec[rows_c][:, :, None]
        tx = ct * cos_ra[cols][:, None, :]
        ty = ct * sin_ra[cols][:, None, :]
        tz = sin_dec[rows_c][:, :, None]
        svk = sv[sel]
        chord2 = (tx - svk[:, 0, None, None]) ** 2 + (ty - svk[:, 1, None, None]) ** 2 + (tz - svk[:, 2, None, None]) ** 2
        theta = 2.0 * np.arcsin(np.minimum(0.5 * np.sqrt(chord2), 1.0))
        wgt = np.exp(-0.5 * (theta / sigma) ** 2) * valid[:, :, None]
        norm = np.sum(wgt * omega[rows_c][:, :, None], axis=(1, 2))
        wgt = wgt / np.where(norm > 0.0, norm, 1.0)[:, None, None]
        index = (rows_c[:, :, None] * w + cols[:, None, :]).reshape(-1)
        for c in range(3):
            flat[c] += np.bincount(index, (wgt * flux[sel, c][:, None, None]).reshape(-1), minlength=h * w)
    img += flat.T.reshape(h, w, 3)
    if include_milky_way:
        from .celestial import milky_way
        for j0 in range(0, h, 256):
            j1 = min(j0 + 256, h)
            uu, vv = np.meshgrid(u_c, (np.arange(j0, j1) + 0.5) / h)
            img[j0:j1] += milky_way(star_map_direction(uu, vv).reshape(-1, 3)).reshape(j1 - j0, w, 3)
    return (img * float(scale)).astype(np.float32)


def star_map_sample(image, view_dirs_equatorial):
    """Bilinear sample (N, 3) of a star map along equatorial directions: between texel centres,
    wrapped in u, clamped in v (the twin of GLSL star_map_sample; Blender's Linear interpolation)."""
    img = np.asarray(image, float)
    h, w = img.shape[:2]
    u, v = star_map_uv(view_dirs_equatorial)
    x = u * w - 0.5
    y = np.clip(v * h - 0.5, 0.0, h - 1.0)
    i0 = np.floor(x)
    fx = (x - i0)[:, None]
    i0 = i0.astype(int) % w
    i1 = (i0 + 1) % w
    j0 = np.minimum(np.floor(y).astype(int), h - 1)
    fy = (y - j0)[:, None]
    j1 = np.minimum(j0 + 1, h - 1)
    bottom = img[j0, i0] * (1.0 - fx) + img[j0, i1] * fx
    top = img[j1, i0] * (1.0 - fx) + img[j1, i1] * fx
    return bottom * (1.0 - fy) + top * fy
