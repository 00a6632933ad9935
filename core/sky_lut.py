"""The talk's precomputed sky: Sky = LutR(theta, gamma) * phaseR(mu) + LutM(theta, gamma) * phaseM(mu, g).

"Rendering Techniques of Final Fantasy XV" (SIGGRAPH 2016), Atmospheric Scattering (Sky): the
sky's radiance is two RGB look-up tables over the sun's zenith angle theta and the view's
zenith angle gamma, each multiplied by a phase function of the angle mu between the view and
the sun: phaseR = 1 + cos^2 mu and phaseM = (1 - g^2) / (2 + g^2) * phaseR * (1 + g^2 - 2 g cos mu)^-1.5
(Cornette & Shanks 1992, the talk's form with its constants omitted), g being the weather's
"haziness". The tables are fitted by linear least squares, per (theta, gamma, channel), to a
ray-traced sky sampled over the azimuth around the sun (core.atmosphere is our ray tracer).

Layout (shared by numpy, GLSL and the Blender node group, so all three sample identically):
one table per component, `SUN_COUNT` columns by `len(HAZINESS) * VIEW_COUNT` rows, RGB.
Column i is sun elevation SUN_MIN_DEG + i * SUN_STEP_DEG. Within the block of haziness slice k,
row j holds view elevation 90 * (j / (VIEW_COUNT - 1))^2 degrees (dense near the horizon, where
the sky changes fastest). Sampling is bilinear between texel centres, as GPUs and Cycles' Linear
image interpolation do: u = (i + 0.5) / width, v = (row + 0.5) / height with row 0 at the bottom.
Views below the horizon see the ground: the sky's ground table `ground[k, i]` (RGB radiance of
an albedo-0.3 Lambertian ground at the observer) replaces the LUT there.
"""
import os
from dataclasses import dataclass

import numpy as np

SUN_MIN_DEG = -18.0
SUN_STEP_DEG = 1.5
SUN_COUNT = 73                      # -18 .. 90 degrees
VIEW_COUNT = 48
HAZINESS = (0.70, 0.75, 0.80, 0.85, 0.90, 0.95)   # the weather's SKY_HAZINESS (Mie g) of each slice


def aerosol_density_for_haziness(g):
    """Aerosol density (Blender's Sky Texture 'Aerosols' scale) for a haziness g.

    A design mapping, not a law: g = 0.8 is Blender's default atmosphere (density 1, HG g 0.8);
    each 0.1 of g multiplies the aerosol load by 4 (0.7 -> 0.25: very clean air; 0.95 -> 8: heavy haze).
    """
    return float(4.0 ** ((float(g) - 0.8) / 0.1))


def phase_rayleigh(cos_mu):
    """The talk's phaseR = 1 + cos^2 mu (constants omitted; the LUT absorbs them)."""
    return 1.0 + cos_mu * cos_mu


def phase_mie(cos_mu, g):
    """The talk's phaseM = (1 - g^2)/(2 + g^2) * (1 + cos^2 mu) * (1 + g^2 - 2 g cos mu)^-1.5."""
    g = np.clip(g, 0.0, 0.999)
    return (1.0 - g * g) / (2.0 + g * g) * (1.0 + cos_mu * cos_mu) * (1.0 + g * g - 2.0 * g * cos_mu) ** -1.5


def sun_elevations_deg():
    return SUN_MIN_DEG + SUN_STEP_DEG * np.arange(SUN_COUNT)


def view_elevations_deg():
    t = np.arange(VIEW_COUNT) / (VIEW_COUNT - 1)
    return 90.0 * t * t


def sun_coordinate(sun_elevation_deg):
    """Fractional column index (clamped to the table) of a sun elevation."""
    return np.clip((np.asarray(sun_elevation_deg, float) - SUN_MIN_DEG) / SUN_STEP_DEG, 0.0, SUN_COUNT - 1.0)


def view_coordinate(view_elevation_deg):
    """Fractional row index within a haziness slice of a view elevation (clamped to 0..90 degrees)."""
    e = np.clip(np.asarray(view_elevation_deg, float), 0.0, 90.0)
    return np.sqrt(e / 90.0) * (VIEW_COUNT - 1)


def haziness_coordinate(g):
    """Fractional slice index of a haziness (clamped to the tabulated range)."""
    return np.interp(np.asarray(g, float), HAZINESS, np.arange(len(HAZINESS), dtype=float))


@dataclass
class SkyLuts:
    """The fitted tables: rayleigh/mie (rows, SUN_COUNT, 3) in the layout above, ground (slices, SUN_COUNT, 3),
    sun_irradiance (slices, SUN_COUNT, 3): the direct sun at the observer (W m^-2, same Y/683 units,
    Earth's shadow and the disk's setting included), and residual (slices, SUN_COUNT) = relative
    RMS error of the fit; sun_transmittance (slices, SUN_COUNT, 3): the atmosphere's transmittance
    towards the sun (for the disks of the sun and moon; irradiance / transmittance is the sun
    outside the atmosphere)."""
    rayleigh: np.ndarray
    mie: np.ndarray
    ground: np.ndarray
    sun_irradiance: np.ndarray
    residual: np.ndarray
    sun_transmittance: np.ndarray = None

    def table_uv(self, slice_index, sun_elevation_deg, view_elevation_deg):
        """Texture coordinates (u, v) of a sample in slice `slice_index` (an integer), bottom-up v."""
        height = len(HAZINESS) * VIEW_COUNT
        u = (sun_coordinate(sun_elevation_deg) + 0.5) / SUN_COUNT
        v = (slice_index * VIEW_COUNT + view_coordinate(view_elevation_deg) + 0.5) / height
        return u, v


def sample_bilinear(table, u, v):
    """Bilinear lookup between texel centres with clamped edges, like GPU LINEAR + CLAMP_TO_EDGE.

    table: (height, width, C) with row 0 at v = 0 (the bottom); u, v arrays of the same shape.
    """
    h, w = table.shape[:2]
    x = np.clip(np.asarray(u) * w - 0.5, 0.0, w - 1.0)
    y = np.clip(np.asarray(v) * h - 0.5, 0.0, h - 1.0)
    x0 = np.minimum(np.floor(x).astype(int), w - 2) if w > 1 else np.zeros_like(x, int)
    y0 = np.minimum(np.floor(y).astype(int), h - 2) if h > 1 else np.zeros_like(y, int)
    fx = (x - x0)[..., None]
    fy = (y - y0)[..., None]
    x1 = np.minimum(x0 + 1, w - 1)
    y1 = np.minimum(y0 + 1, h - 1)
    top = table[y1, x0] * (1 - fx) + table[y1, x1] * fx
    bottom = table[y0, x0] * (1 - fx) + table[y0, x1] * fx
    return bottom * (1 - fy) + top * fy


def _slice_sample(luts, table, k, sun_el, view_el):
    u, v = luts.table_uv(k, sun_el, view_el)
    return sample_bilinear(table, u, v)


def lut_sky(view_dirs, sun_dir, haziness, luts):
    """The fitted clear sky (N, 3) RGB for unit view directions (N, 3) and a unit sun direction (3,).

    Radiance in the reference's units (W m^-2 sr^-1, Y = luminance / 683). Haziness between two
    slices blends the two slices' results linearly; views below the horizon see the ground.
    """
    view_dirs = np.asarray(view_dirs, float)
    sun_dir = np.asarray(sun_dir, float)
    sun_el = np.degrees(np.arcsin(np.clip(sun_dir[2], -1.0, 1.0)))
    view_el = np.degrees(np.arcsin(np.clip(view_dirs[:, 2], -1.0, 1.0)))
    cos_mu = np.clip(view_dirs @ sun_dir, -1.0, 1.0)
    kf = float(haziness_coordinate(haziness))
    k0 = min(int(np.floor(kf)), len(HAZINESS) - 1)
    k1 = min(k0 + 1, len(HAZINESS) - 1)
    t = kf - k0
    out = np.zeros((len(view_dirs), 3))
    sun_u = (float(sun_coordinate(sun_el)) + 0.5) / SUN_COUNT
    for k, w in ((k0, 1.0 - t), (k1, t)):
        if w == 0.0:
            continue
        g = HAZINESS[k]
        r = _slice_sample(luts, luts.rayleigh, k, sun_el, view_el)
        m = _slice_sample(luts, luts.mie, k, sun_el, view_el)
        sky = r * phase_rayleigh(cos_mu)[:, None] + m * phase_mie(cos_mu, g)[:, None]
        ground = sample_bilinear(luts.ground[k][None, :, :], np.full(1, sun_u), np.full(1, 0.5))[0]
        out += w * np.where((view_el < 0.0)[:, None], ground[None, :], sky)
    return np.maximum(out, 0.0)


def _per_sun(table, sun_elevation_deg, haziness):
    kf = float(haziness_coordinate(haziness))
    c = float(sun_coordinate(sun_elevation_deg))
    cols = np.arange(SUN_COUNT)
    k0 = min(int(np.floor(kf)), len(HAZINESS) - 1)
    k1 = min(k0 + 1, len(HAZINESS) - 1)
    t = kf - k0
    rows = [np.array([np.interp(c, cols, table[k, :, ch]) for ch in range(3)]) for k in (k0, k1)]
    return rows[0] * (1 - t) + rows[1] * t


def sun_irradiance(sun_elevation_deg, haziness, luts):
    """RGB direct irradiance of the sun at the observer (what the sun lamp carries), W m^-2 (Y/683)."""
    return _per_sun(luts.sun_irradiance, sun_elevation_deg, haziness)


def sun_transmittance(sun_elevation_deg, haziness, luts):
    """RGB transmittance of the atmosphere towards a body at this elevation (sun or moon disk)."""
    return _per_sun(luts.sun_transmittance, sun_elevation_deg, haziness)


def sun_outside_atmosphere(luts):
    """RGB irradiance of the sun above the atmosphere (irradiance / transmittance at the zenith)."""
    k = HAZINESS.index(0.80)
    return luts.sun_irradiance[k, -1] / np.maximum(luts.sun_transmittance[k, -1], 1e-12)


# ---------------------------------------------------------------------------------------------
# fitting
# ---------------------------------------------------------------------------------------------

RIDGE = 1e-9   # relative ridge weight towards neighbouring solutions (see fit_slice)


def azimuth_samples(count=32):
    """Azimuths (radians, relative to the sun) used for the fit: 0..pi, denser near the sun where
    the Mie peak lives; the sky is symmetric about the sun's vertical plane."""
    t = (np.arange(count) + 0.5) / count
    return np.pi * t * t


def fit_slice(radiance_fn, g, azimuth_count=32):
    """Fit LutR and LutM of one haziness slice.

    radiance_fn(sun_elevation_deg, view_dirs (N,3)) -> (N,3) RGB with the sun at azimuth 0 (+Y).
    Returns (rayleigh (VIEW_COUNT, SUN_COUNT, 3), mie (same), residual (SUN_COUNT,)), where residual
    is the relative RMS error of the fit over all samples of that sun elevation.
    """
    az = azimuth_samples(azimuth_count)
    view_el = np.radians(view_elevations_deg())
    # every (view elevation, azimuth) pair; sun at azimuth 0 along +Y
    E, A = np.meshgrid(view_el, az, indexing="ij")          # (V, Az)
    dirs = np.stack([np.sin(A) * np.cos(E), np.cos(A) * np.cos(E), np.sin(E)], -1).reshape(-1, 3)
    # solid-angle weights of the azimuth samples (density ~ t dt -> d(az) = 2 pi t dt)
    w_az = np.gradient(az)
    lut_r = np.zeros((VIEW_COUNT, SUN_COUNT, 3))
    lut_m = np.zeros((VIEW_COUNT, SUN_COUNT, 3))
    residual = np.zeros(SUN_COUNT)
    for i, sun_el in enumerate(sun_elevations_deg()):
        s = np.radians(sun_el)
        sun_dir = np.array([0.0, np.cos(s), np.sin(s)])
        L = np.asarray(radiance_fn(sun_el, dirs), float).reshape(VIEW_COUNT, len(az), 3)
        cos_mu = np.clip((dirs @ sun_dir).reshape(VIEW_COUNT, len(az)), -1.0, 1.0)
        pr = phase_rayleigh(cos_mu)
        pm = phase_mie(cos_mu, g)
        W = w_az[None, :]
        # 2x2 normal equations per (view elevation, channel), weighted over azimuth
        a11 = (W * pr * pr).sum(1)
        a12 = (W * pr * pm).sum(1)
        a22 = (W * pm * pm).sum(1)
        b1 = (W[..., None] * pr[..., None] * L).sum(1)
        b2 = (W[..., None] * pm[..., None] * L).sum(1)
        r = np.zeros((VIEW_COUNT, 3))
        m = np.zeros((VIEW_COUNT, 3))
        for j in range(VIEW_COUNT):
            # Looking at the zenith, or with the sun at the zenith, mu no longer varies with azimuth
            # and the split between the two tables is undetermined: a ridge term pulls the solution
            # towards its neighbours (the row below, the previous sun column), negligible elsewhere.
            priors = [(r[j - 1], m[j - 1])] if j > 0 else []
            if i > 0:
                priors.append((lut_r[j, i - 1], lut_m[j, i - 1]))
            pr0 = np.mean([p[0] for p in priors], 0) if priors else np.zeros(3)
            pm0 = np.mean([p[1] for p in priors], 0) if priors else np.zeros(3)
            lam = RIDGE * (a11[j] + a22[j]) if priors else 0.0
            A11, A12, A22 = a11[j] + lam, a12[j], a22[j] + lam
            B1, B2 = b1[j] + lam * pr0, b2[j] + lam * pm0
            det = A11 * A22 - A12 * A12
            if det <= 0.0:
                r[j], m[j] = pr0, pm0
                continue
            r[j] = (A22 * B1 - A12 * B2) / det
            m[j] = (A11 * B2 - A12 * B1) / det
        lut_r[:, i] = r
        lut_m[:, i] = m
        fit = r[:, None, :] * pr[..., None] + m[:, None, :] * pm[..., None]
        err = np.sqrt((W[..., None] * (fit - L) ** 2).sum() / (W.sum() * VIEW_COUNT * 3))
        scale = np.sqrt((W[..., None] * L ** 2).sum() / (W.sum() * VIEW_COUNT * 3))
        residual[i] = err / scale if scale > 0 else 0.0
    return lut_r, lut_m, residual


def assemble(slices):
    """SkyLuts from per-slice tuples (rayleigh, mie, residual, ground, sun_irradiance, sun_transmittance),
    the last three (SUN_COUNT, 3)."""
    if len(slices) != len(HAZINESS):
        raise ValueError(f"expected {len(HAZINESS)} haziness slices, got {len(slices)}")
    return SkyLuts(
        rayleigh=np.concatenate([s[0] for s in slices], 0).astype(np.float32),
        mie=np.concatenate([s[1] for s in slices], 0).astype(np.float32),
        ground=np.stack([s[3] for s in slices]).astype(np.float32),
        sun_irradiance=np.stack([s[4] for s in slices]).astype(np.float32),
        residual=np.stack([s[2] for s in slices]).astype(np.float32),
        sun_transmittance=np.stack([s[5] for s in slices]).astype(np.float32),
    )


# ---------------------------------------------------------------------------------------------
# files: data/sky_lut_{rayleigh,mie,aux}.exr and the fit report
# ---------------------------------------------------------------------------------------------

LUT_FILES = ("sky_lut_rayleigh.exr", "sky_lut_mie.exr", "sky_lut_aux.exr")
REPORT_FILE = "sky_lut_report.tsv"


def aux_table(luts):
    """Ground radiance rows (one per slice), sun-irradiance rows, sun-transmittance rows: (3 * slices, SUN_COUNT, 3)."""
    return np.concatenate([luts.ground, luts.sun_irradiance, luts.sun_transmittance], 0)


def save_luts(luts, folder):
    from . import exr
    os.makedirs(folder, exist_ok=True)
    exr.write_rgb(os.path.join(folder, LUT_FILES[0]), luts.rayleigh)
    exr.write_rgb(os.path.join(folder, LUT_FILES[1]), luts.mie)
    exr.write_rgb(os.path.join(folder, LUT_FILES[2]), aux_table(luts))
    lines = ["# Relative RMS error of the least-squares LUT fit against the reference sky, per sun elevation",
             "SUN_ELEVATION_DEG\t" + "\t".join(f"G_{g:.2f}" for g in HAZINESS)]
    for i, el in enumerate(sun_elevations_deg()):
        lines.append(f"{el:g}\t" + "\t".join(f"{luts.residual[k, i]:.5f}" for k in range(len(HAZINESS))))
    tmp = os.path.join(folder, REPORT_FILE + ".tmp")
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write("\n".join(lines) + "\n")
    os.replace(tmp, os.path.join(folder, REPORT_FILE))


def load_luts(folder):
    """Load the tables written by save_luts; ValueError naming the file when one is missing or malformed."""
    from . import exr
    rayleigh = exr.read_rgb(os.path.join(folder, LUT_FILES[0]))
    mie = exr.read_rgb(os.path.join(folder, LUT_FILES[1]))
    aux = exr.read_rgb(os.path.join(folder, LUT_FILES[2]))
    n = len(HAZINESS)
    want = (n * VIEW_COUNT, SUN_COUNT, 3)
    for name, table in ((LUT_FILES[0], rayleigh), (LUT_FILES[1], mie)):
        if table.shape != want:
            raise ValueError(f"{os.path.join(folder, name)}: expected a {want[1]}x{want[0]} table, got {table.shape[1]}x{table.shape[0]}")
    if aux.shape != (3 * n, SUN_COUNT, 3):
        raise ValueError(f"{os.path.join(folder, LUT_FILES[2])}: unexpected size {aux.shape[1]}x{aux.shape[0]}")
    residual = np.zeros((n, SUN_COUNT), np.float32)
    report = os.path.join(folder, REPORT_FILE)
    if os.path.isfile(report):
        rows = [l.split("\t") for l in open(report, encoding="utf-8").read().splitlines()
                if l and not l.startswith(("#", "SUN_"))]
        if len(rows) == SUN_COUNT:
            residual = np.array([[float(x) for x in r[1:]] for r in rows], np.float32).T
    return SkyLuts(rayleigh=rayleigh, mie=mie, ground=aux[:n], sun_irradiance=aux[n:2 * n], residual=residual,
                   sun_transmittance=aux[2 * n:])
