"""The talk's precomputed sky: Sky = LutR(theta, gamma) * phaseR(mu) + LutM(theta, gamma) * phaseM(mu, g).

"Rendering Techniques of Final Fantasy XV" (SIGGRAPH 2016), Atmospheric Scattering (Sky): the
sky's radiance is two RGB look-up tables over the sun's zenith angle theta and the view's
zenith angle gamma, each multiplied by a phase function of the angle mu between the view and
the sun: phaseR = 1 + cos^2 mu and phaseM = (1 - g^2) / (2 + g^2) * phaseR * (1 + g^2 - 2 g cos mu)^-1.5
(Cornette & Shanks 1992, the talk's form with its constants omitted), g being the weather's
"haziness". The tables are fitted by linear least squares, per (theta, gamma, channel), to a
ray-traced sky sampled over the azimuth around the sun (core.atmosphere is our ray tracer).

A third table, LutT(theta, gamma) * phaseM(mu, TWILIGHT_G = 0.15), is our extension: the talk
dropped Earth's shadow, and with only the two phases the fit leaves 30-90 % RMS error in twilight
(the glow towards the set sun is far broader than the Mie peak); a third, broad forward lobe brings
sunset and civil twilight to ~5-8 % and improves the low sun too (g 0.15 measured best for sun
elevations -3 to +60 among 0.1-0.3 by the `make bench-sky` metric; the fit report of `make luts`
gives the residual per sun elevation).

Layout (shared by numpy, GLSL and the Blender node group, so all three sample identically):
one table per component, `SUN_COUNT` columns by `len(HAZINESS) * VIEW_COUNT` rows, RGB.
The sun axis is piecewise uniform (SUN_KNOTS_DEG / SUN_STEPS_DEG): columns every 1.5 degrees by
day and in deep night, every 0.5 degrees from -12 to -8 and every 0.25 degrees from -8 to +6,
where the sky's brightness falls exponentially with the sun (an e-fold per degree or so in
twilight): linear interpolation between 1.5-degree columns there left 12-30 % of error between
columns on top of the fit's own (measured: 0.41 at -4 degrees against 0.09 for a column fitted
there); at 0.25 degrees the interpolation adds ~1/36 of that. Within the block of haziness slice k,
row j holds view elevation 90 * (j / (VIEW_COUNT - 1))^2 degrees (dense near the horizon, where
the sky changes fastest). Sampling is bilinear between texel centres, as GPUs and Cycles' Linear
image interpolation do: u = (i + 0.5) / width, v = (row + 0.5) / height with row 0 at the bottom.
Views below the horizon see the ground: the sky's ground table `ground[k, i]` (RGB radiance of
an albedo-0.3 Lambertian ground at the observer) replaces the LUT there.
"""
import os
from dataclasses import dataclass, field

import numpy as np

SUN_KNOTS_DEG = (-18.0, -12.0, -8.0, 6.0, 90.0)    # the sun axis: uniform between knots ...
SUN_STEPS_DEG = (1.5, 0.5, 0.25, 1.5)               # ... with these steps (the knots are columns)
SUN_KNOT_COLUMNS = tuple(int(round(sum((SUN_KNOTS_DEG[i + 1] - SUN_KNOTS_DEG[i]) / SUN_STEPS_DEG[i]
                                       for i in range(k)))) for k in range(len(SUN_KNOTS_DEG)))
SUN_COUNT = SUN_KNOT_COLUMNS[-1] + 1                 # 125 columns, -18 .. 90 degrees
SUN_MIN_DEG = SUN_KNOTS_DEG[0]
VIEW_COUNT = 48
HAZINESS = (0.70, 0.75, 0.80, 0.85, 0.90, 0.95)   # the weather's SKY_HAZINESS (Mie g) of each slice
TABLE_GROUND_ALBEDO = 0.3   # the Lambertian ground the ground table was computed for (core.atmosphere's default)
# the air's spherical albedo S (RGB): a ground of albedo a gets E0 / (1 - a S) (the sky light it sends
# up comes back); measured in core.atmosphere (stable over sun elevation; tests/core/test_sky_ground.py)
SPHERICAL_ALBEDO_RGB = (0.046, 0.085, 0.166)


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
    """The sun elevation of each column (degrees)."""
    return np.interp(np.arange(SUN_COUNT, dtype=float), SUN_KNOT_COLUMNS, SUN_KNOTS_DEG)


def view_elevations_deg():
    t = np.arange(VIEW_COUNT) / (VIEW_COUNT - 1)
    return 90.0 * t * t


def sun_coordinate(sun_elevation_deg):
    """Fractional column index (clamped to the table) of a sun elevation: piecewise linear."""
    return np.interp(np.asarray(sun_elevation_deg, float), SUN_KNOTS_DEG, np.asarray(SUN_KNOT_COLUMNS, float))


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
    twilight: np.ndarray = None      # the third table (layout of rayleigh/mie), phase phaseM(TWILIGHT_G)
    _row_cache: dict = field(default_factory=dict, repr=False, compare=False)

    def rows(self, name):
        """A per-sun (slices, SUN_COUNT, 3) table as nested tuples of Python floats, built once: the
        scalar lookups of the frame handler interpolate these without numpy's per-call overhead."""
        hit = self._row_cache.get(name)
        if hit is None:
            hit = self._row_cache[name] = tuple(
                tuple(tuple(float(x) for x in rgb) for rgb in col) for col in np.asarray(getattr(self, name), float))
        return hit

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
        pr, pm, pt = phase_terms(cos_mu, g)
        sky = (_slice_sample(luts, luts.rayleigh, k, sun_el, view_el) * pr[:, None]
               + _slice_sample(luts, luts.mie, k, sun_el, view_el) * pm[:, None]
               + _slice_sample(luts, luts.twilight, k, sun_el, view_el) * pt[:, None])
        ground = sample_bilinear(luts.ground[k][None, :, :], np.full(1, sun_u), np.full(1, 0.5))[0]
        out += w * np.where((view_el < 0.0)[:, None], ground[None, :], sky)
    return np.maximum(out, 0.0)


def _scalar_sun_column(el):
    """sun_coordinate for one Python float (no numpy: the frame handler's path)."""
    if el <= SUN_KNOTS_DEG[0]:
        return 0.0
    for k in range(len(SUN_STEPS_DEG)):
        if el <= SUN_KNOTS_DEG[k + 1]:
            return SUN_KNOT_COLUMNS[k] + (el - SUN_KNOTS_DEG[k]) / SUN_STEPS_DEG[k]
    return SUN_COUNT - 1.0


def scalar_coordinates(sun_elevation_deg, haziness):
    """(sun column, haziness slice) fractional indices of one sun elevation and haziness: the scalar
    fast path of sun_coordinate / haziness_coordinate (the frame handler calls this every frame)."""
    c = _scalar_sun_column(float(sun_elevation_deg))
    g = float(haziness)
    if g <= HAZINESS[0]:
        return c, 0.0
    for k in range(len(HAZINESS) - 1):
        if g <= HAZINESS[k + 1]:
            return c, k + (g - HAZINESS[k]) / (HAZINESS[k + 1] - HAZINESS[k])
    return c, float(len(HAZINESS) - 1)


def per_sun(rows, sun_elevation_deg, haziness):
    """Linear interpolation of a per-sun table (SkyLuts.rows) in sun elevation and haziness: an
    RGB tuple of Python floats."""
    c, kf = scalar_coordinates(sun_elevation_deg, haziness)
    i0 = min(int(c), SUN_COUNT - 2)
    f = c - i0
    k0 = min(int(kf), len(HAZINESS) - 1)
    k1 = min(k0 + 1, len(HAZINESS) - 1)
    t = kf - k0
    wa, wb = (1.0 - f) * (1.0 - t), f * (1.0 - t)
    wc, wd = (1.0 - f) * t, f * t
    a, b = rows[k0][i0], rows[k0][i0 + 1]
    c_, d = rows[k1][i0], rows[k1][i0 + 1]
    return tuple(wa * a[i] + wb * b[i] + wc * c_[i] + wd * d[i] for i in range(3))


def sun_irradiance(sun_elevation_deg, haziness, luts):
    """RGB direct irradiance of the sun at the observer (what the sun lamp carries), W m^-2 (Y/683)."""
    return np.array(per_sun(luts.rows("sun_irradiance"), sun_elevation_deg, haziness))


def sun_transmittance(sun_elevation_deg, haziness, luts):
    """RGB transmittance of the atmosphere towards a body at this elevation (sun or moon disk)."""
    return np.array(per_sun(luts.rows("sun_transmittance"), sun_elevation_deg, haziness))


def sun_outside_atmosphere(luts):
    """RGB irradiance of the sun above the atmosphere (irradiance / transmittance at the zenith)."""
    hit = luts._row_cache.get("sun outside atmosphere")
    if hit is None:
        k = HAZINESS.index(0.80)
        hit = luts._row_cache["sun outside atmosphere"] = (
            luts.sun_irradiance[k, -1] / np.maximum(luts.sun_transmittance[k, -1], 1e-12)).astype(float)
    return hit.copy()


# ---------------------------------------------------------------------------------------------
# fitting
# ---------------------------------------------------------------------------------------------

RIDGE = 1e-9   # relative ridge weight towards neighbouring solutions (see fit_slice)
TWILIGHT_G = 0.15   # the broad forward lobe of the third table (see the module docstring)


def azimuth_samples(count=32):
    """Azimuths (radians, relative to the sun) used for the fit: 0..pi, denser near the sun where
    the Mie peak lives; the sky is symmetric about the sun's vertical plane."""
    t = (np.arange(count) + 0.5) / count
    return np.pi * t * t


def phase_terms(cos_mu, g):
    """The phase functions the tables multiply: the talk's phaseR and phaseM(g), and our third,
    twilight term phaseM(TWILIGHT_G) (see the module docstring)."""
    return (phase_rayleigh(cos_mu), phase_mie(cos_mu, g), phase_mie(cos_mu, TWILIGHT_G))


def fit_slice(radiance_fn, g, azimuth_count=32, sun_indices=None):
    """Fit LutR, LutM and LutT of one haziness slice by least squares over the azimuth.

    radiance_fn(sun_elevation_deg, view_dirs (N,3)) -> (N,3) RGB with the sun at azimuth 0 (+Y).
    Returns (rayleigh, mie, twilight) each (VIEW_COUNT, SUN_COUNT, 3), and residual (SUN_COUNT,): the
    relative RMS error of the fit over all samples of that sun elevation. sun_indices limits the fit
    to some columns (the others stay zero), e.g. to check committed tables quickly.
    """
    az = azimuth_samples(azimuth_count)
    view_el = np.radians(view_elevations_deg())
    # every (view elevation, azimuth) pair; sun at azimuth 0 along +Y
    E, A = np.meshgrid(view_el, az, indexing="ij")          # (V, Az)
    dirs = np.stack([np.sin(A) * np.cos(E), np.cos(A) * np.cos(E), np.sin(E)], -1).reshape(-1, 3)
    w_az = np.gradient(az)                                   # uniform measure in azimuth
    K = 3
    tables = np.zeros((K, VIEW_COUNT, SUN_COUNT, 3))
    residual = np.zeros(SUN_COUNT)
    columns = range(SUN_COUNT) if sun_indices is None else sorted(sun_indices)
    elevations = sun_elevations_deg()
    previous = None
    eye = np.eye(K)
    for i in columns:
        sun_el = elevations[i]
        s = np.radians(sun_el)
        sun_dir = np.array([0.0, np.cos(s), np.sin(s)])
        L = np.asarray(radiance_fn(sun_el, dirs), float).reshape(VIEW_COUNT, len(az), 3)
        cos_mu = np.clip((dirs @ sun_dir).reshape(VIEW_COUNT, len(az)), -1.0, 1.0)
        P = np.stack(phase_terms(cos_mu, g), -1)                          # (V, Az, K)
        W = w_az[None, :, None]
        M = np.einsum("vak,val->vkl", P * W, P)                           # (V, K, K)
        B = np.einsum("vak,vac->vkc", P * W, L)                           # (V, K, 3)
        sol = np.zeros((VIEW_COUNT, K, 3))
        for j in range(VIEW_COUNT):
            # Looking at the zenith, or with the sun at the zenith, mu no longer varies with azimuth
            # and the split between the tables is undetermined: a ridge term pulls the solution
            # towards its neighbours (the row below, the previous sun column), negligible elsewhere.
            priors = [sol[j - 1]] if j > 0 else []
            if previous is not None:
                priors.append(tables[:, j, previous])
            prior = np.mean(priors, 0) if priors else np.zeros((K, 3))
            lam = RIDGE * np.trace(M[j]) if priors else 1e-30 * max(np.trace(M[j]), 1e-30)
            try:
                sol[j] = np.linalg.solve(M[j] + lam * eye, B[j] + lam * prior)
            except np.linalg.LinAlgError:
                sol[j] = prior
        tables[:, :, i] = np.moveaxis(sol, 1, 0)
        previous = i
        fit = np.einsum("vak,vkc->vac", P, sol)
        err = np.sqrt((W * (fit - L) ** 2).sum() / (w_az.sum() * VIEW_COUNT * 3))
        scale = np.sqrt((W * L ** 2).sum() / (w_az.sum() * VIEW_COUNT * 3))
        residual[i] = err / scale if scale > 0 else 0.0
    return tables[0], tables[1], tables[2], residual


def assemble(slices):
    """SkyLuts from per-slice tuples (rayleigh, mie, twilight, residual, ground, sun_irradiance,
    sun_transmittance), the last three (SUN_COUNT, 3)."""
    if len(slices) != len(HAZINESS):
        raise ValueError(f"expected {len(HAZINESS)} haziness slices, got {len(slices)}")
    return SkyLuts(
        rayleigh=np.concatenate([s[0] for s in slices], 0).astype(np.float32),
        mie=np.concatenate([s[1] for s in slices], 0).astype(np.float32),
        ground=np.stack([s[4] for s in slices]).astype(np.float32),
        sun_irradiance=np.stack([s[5] for s in slices]).astype(np.float32),
        residual=np.stack([s[3] for s in slices]).astype(np.float32),
        sun_transmittance=np.stack([s[6] for s in slices]).astype(np.float32),
        twilight=np.concatenate([s[2] for s in slices], 0).astype(np.float32),
    )


# ---------------------------------------------------------------------------------------------
# files: data/sky_lut_{rayleigh,mie,aux}.exr and the fit report
# ---------------------------------------------------------------------------------------------

LUT_FILES = ("sky_lut_rayleigh.exr", "sky_lut_mie.exr", "sky_lut_aux.exr", "sky_lut_twilight.exr")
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
    exr.write_rgb(os.path.join(folder, LUT_FILES[3]), luts.twilight)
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
    twilight = exr.read_rgb(os.path.join(folder, LUT_FILES[3]))
    n = len(HAZINESS)
    want = (n * VIEW_COUNT, SUN_COUNT, 3)
    for name, table in ((LUT_FILES[0], rayleigh), (LUT_FILES[1], mie), (LUT_FILES[3], twilight)):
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
                   sun_transmittance=aux[2 * n:], twilight=twilight)
