"""The talk's aerial perspective: (inscatter colour) + (transmittance) * (object colour).

"Rendering Techniques of Final Fantasy XV" (SIGGRAPH 2016), Atmospheric Scattering (Aerial
perspective): transmittance follows Beer's law, exp(-a * distance); the in-scattered light is
taken in the horizontal direction only and is a combination of mid-ground LUTs and a background
LUT, for each of the Rayleigh and Mie components, weighted by B-spline basis functions of the
distance; the background LUT is the horizon row of the sky LUT, and designers can tint the
mid-ground colour.

Here: distance d (m) maps to s = d / (d + D_HALF) in [0, 1). Uniform clamped cubic B-splines
B_0..B_K over s form a partition of unity; control point 0 is zero (no in-scatter at d = 0), the
last is the background (the sky LUT at the horizon, reached as d -> infinity), and the K - 1 in
between are the mid-ground LUTs MidR_k(theta), MidM_k(theta), fitted by least squares to a
ray-traced horizontal segment of the reference atmosphere:

    inscatter(d, theta, mu) = sum_{k=1}^{K-1} B_k(s) [MidR_k phaseR(mu) + MidM_k phaseM(mu, g)] * tint
                              + B_K(s) [LutR(theta, horizon) phaseR(mu) + LutM(theta, horizon) phaseM(mu, g)]

with a (per RGB, 1/m) the reference's extinction at the ground.
"""
import numpy as np

from . import sky_lut

D_HALF_M = 8000.0        # distance where s = 0.5: most of the curve's detail lies within ~20 km
CONTROL_COUNT = 6        # B_0 .. B_5: B_0 pinned to 0, B_1..B_4 mid-ground, B_5 background


def distance_coordinate(distance_m):
    d = np.maximum(np.asarray(distance_m, float), 0.0)
    return d / (d + D_HALF_M)


def bspline_basis(s, count=CONTROL_COUNT):
    """Uniform clamped cubic B-spline basis (len(s), count) on [0, 1]: rows sum to 1,
    B_0(0) = 1 and B_{count-1}(1) = 1 (Cox-de Boor recursion; s = 1 is taken from the left)."""
    degree = 3
    s = np.clip(np.asarray(s, float), 0.0, 1.0 - 1e-12)
    inner = count - degree - 1
    knots = np.concatenate([np.zeros(degree + 1), np.arange(1, inner + 1) / (inner + 1), np.ones(degree + 1)])
    n = len(knots) - 1
    B = np.stack([(s >= knots[i]) & (s < knots[i + 1]) for i in range(n)], -1).astype(float)
    for p in range(1, degree + 1):
        Bn = np.zeros((len(s), n - p))
        for i in range(n - p):
            d1 = knots[i + p] - knots[i]
            d2 = knots[i + p + 1] - knots[i + 1]
            if d1 > 0:
                Bn[:, i] += (s - knots[i]) / d1 * B[:, i]
            if d2 > 0:
                Bn[:, i] += (knots[i + p + 1] - s) / d2 * B[:, i + 1]
        B = Bn
    return B


def _horizontal_dirs(azimuths):
    return np.stack([np.sin(azimuths), np.cos(azimuths), np.zeros_like(azimuths)], -1)


def fit_midground(inscatter_fn, horizon_r, horizon_m, g, distances_m=None, azimuth_count=24):
    """Fit the mid-ground tables of one haziness slice.

    inscatter_fn(sun_elevation_deg, view_dirs (N,3), distance_m) -> (N,3) RGB in-scattered
    radiance of a horizontal segment (sun at azimuth 0, +Y). horizon_r/m: (SUN_COUNT, 3) the sky
    LUT's horizon row (the background). Returns mid_r, mid_m (CONTROL_COUNT - 2, SUN_COUNT, 3) and
    the residual per sun elevation: the worst over the distances of the relative RMS error.

    Each distance's rows are weighted by 1 / its RMS in-scatter, so every distance counts in
    relative terms: fitting the absolute values let the far distances (in-scatter 10-100x larger)
    decide, and near the camera the fit was 0.3-2.3x off (measured at g = 0.8, sun 5-60 deg:
    100 m 0.73-2.25, 700 m 0.31-0.96 relative RMS; weighted 0.02-0.06 everywhere up to 10 km,
    0.05-0.34 at 70 km where it was 0.05-0.22).
    """
    if distances_m is None:
        distances_m = np.array([100, 300, 700, 1500, 3000, 6000, 10000, 16000, 25000, 40000, 70000], float)
    az = sky_lut.azimuth_samples(azimuth_count)
    dirs = _horizontal_dirs(az)
    basis = bspline_basis(distance_coordinate(distances_m))            # (D, K)
    mids = CONTROL_COUNT - 2
    mid_r = np.zeros((mids, sky_lut.SUN_COUNT, 3))
    mid_m = np.zeros((mids, sky_lut.SUN_COUNT, 3))
    residual = np.zeros(sky_lut.SUN_COUNT)
    for i, sun_el in enumerate(sky_lut.sun_elevations_deg()):
        s = np.radians(sun_el)
        cos_mu = dirs @ np.array([0.0, np.cos(s), np.sin(s)])
        pr = sky_lut.phase_rayleigh(cos_mu)
        pm = sky_lut.phase_mie(cos_mu, g)
        target = np.stack([inscatter_fn(sun_el, dirs, d) for d in distances_m])        # (D, Az, 3)
        background = (basis[:, -1][:, None, None]
                      * (horizon_r[i][None, None, :] * pr[None, :, None] + horizon_m[i][None, None, :] * pm[None, :, None]))
        rhs = target - background
        # unknowns per channel: MidR_k, MidM_k for k = 1..K-2; design rows = (distance, azimuth)
        cols = [basis[:, k][:, None] * pr[None, :] for k in range(1, CONTROL_COUNT - 1)] + \
               [basis[:, k][:, None] * pm[None, :] for k in range(1, CONTROL_COUNT - 1)]
        X = np.stack([c.ravel() for c in cols], -1)                                      # (D*Az, 2*mids)
        rms = np.sqrt(np.mean(target ** 2, axis=(1, 2)))                                  # (D,)
        w = np.repeat(np.where(rms > 0, 1.0 / np.maximum(rms, 1e-300), 0.0), len(az))
        for ch in range(3):
            sol, *_ = np.linalg.lstsq(X * w[:, None], rhs[..., ch].ravel() * w, rcond=1e-10)
            mid_r[:, i, ch] = sol[:mids]
            mid_m[:, i, ch] = sol[mids:]
        fit = background + np.einsum("nk,kc->nc", X, np.concatenate([mid_r[:, i], mid_m[:, i]], 0)).reshape(target.shape)
        err = np.sqrt(np.mean((fit - target) ** 2, axis=(1, 2)))
        residual[i] = float(np.max(np.where(rms > 0, err / np.maximum(rms, 1e-300), 0.0)))
    return mid_r, mid_m, residual


def aerial_perspective(distance_m, view_dirs, sun_dir, g, mid_r, mid_m, horizon_r, horizon_m,
                       extinction_per_m, tint=(1.0, 1.0, 1.0)):
    """(inscatter (N,3), transmittance (N,3)) for surfaces at distance_m (N,) seen along view_dirs.

    mid_r/mid_m: (CONTROL_COUNT - 2, SUN_COUNT, 3) of one slice; horizon_r/m: (SUN_COUNT, 3);
    extinction_per_m: (3,) Beer's-law coefficient a. Sun elevation is interpolated linearly
    between the tables' columns. Composite as colour * transmittance + inscatter.
    """
    view_dirs = np.asarray(view_dirs, float)
    sun_dir = np.asarray(sun_dir, float)
    d = np.asarray(distance_m, float)
    sun_el = np.degrees(np.arcsin(np.clip(sun_dir[2], -1, 1)))
    c = float(sky_lut.sun_coordinate(sun_el))
    i0 = min(int(np.floor(c)), sky_lut.SUN_COUNT - 2)
    t = c - i0

    def col(table):
        return table[..., i0, :] * (1 - t) + table[..., i0 + 1, :] * t

    # the talk: in-scatter only in the horizontal direction
    horiz = view_dirs * np.array([1.0, 1.0, 0.0])
    n = np.linalg.norm(horiz, axis=1, keepdims=True)
    horiz = np.where(n > 1e-9, horiz / np.maximum(n, 1e-9), np.array([0.0, 1.0, 0.0]))
    cos_mu = np.clip(horiz @ sun_dir, -1, 1)
    pr = sky_lut.phase_rayleigh(cos_mu)[:, None]
    pm = sky_lut.phase_mie(cos_mu, g)[:, None]
    B = bspline_basis(distance_coordinate(d))
    mr, mm = col(mid_r), col(mid_m)                 # (K-2, 3)
    mid = (B[:, 1:-1] @ mr) * pr + (B[:, 1:-1] @ mm) * pm
    bg = B[:, -1:] * (col(horizon_r)[None, :] * pr + col(horizon_m)[None, :] * pm)
    inscatter = np.maximum(mid * np.asarray(tint, float)[None, :] + bg, 0.0)
    transmittance = np.exp(-np.outer(d, np.asarray(extinction_per_m, float)))
    return inscatter, transmittance


def pack_ap_table(slices):
    """The aerial-perspective texture: for each haziness slice, CONTROL_COUNT - 2 mid-ground
    Rayleigh rows, as many Mie rows, then one extinction row (1/m, the same in every column).
    slices: [(mid_r, mid_m, extinction_per_m (3,)), ...] -> (rows, SUN_COUNT, 3)."""
    rows = []
    for mid_r, mid_m, ext in slices:
        rows += list(mid_r) + list(mid_m) + [np.tile(np.asarray(ext, float)[None, :], (sky_lut.SUN_COUNT, 1))]
    return np.stack(rows).astype(np.float32)


AP_ROWS_PER_SLICE = 2 * (CONTROL_COUNT - 2) + 1


def aerial_perspective_slice(distance_m, view_dirs, sun_dir, k, ap_table, luts, tint=(1.0, 1.0, 1.0)):
    """aerial_perspective for haziness slice k read from the packed table and the sky LUTs
    (the exact twin of GLSL aerial_perspective in shaders_glsl/sky_lut_lib.glsl)."""
    base = k * AP_ROWS_PER_SLICE
    mids = CONTROL_COUNT - 2
    horizon_row = k * sky_lut.VIEW_COUNT
    return aerial_perspective(distance_m, view_dirs, sun_dir, sky_lut.HAZINESS[k],
                              ap_table[base:base + mids], ap_table[base + mids:base + 2 * mids],
                              luts.rayleigh[horizon_row], luts.mie[horizon_row],
                              ap_table[base + 2 * mids, 0], tint)


AP_FILE = "sky_ap.exr"


def load_ap_table(folder):
    """The packed aerial-perspective table written by `make luts` (ValueError naming the file if bad)."""
    import os
    from . import exr
    path = os.path.join(folder, AP_FILE)
    table = exr.read_rgb(path)
    want = (len(sky_lut.HAZINESS) * AP_ROWS_PER_SLICE, sky_lut.SUN_COUNT, 3)
    if table.shape != want:
        raise ValueError(f"{path}: expected a {want[1]}x{want[0]} table, got {table.shape[1]}x{table.shape[0]}")
    return table


def extinction_for_haziness(ap_table, haziness):
    """Ground-level extinction a (RGB, 1/m) for a haziness, between the tabulated slices."""
    kf = float(sky_lut.haziness_coordinate(haziness))
    k0 = min(int(np.floor(kf)), len(sky_lut.HAZINESS) - 1)
    k1 = min(k0 + 1, len(sky_lut.HAZINESS) - 1)
    t = kf - k0
    row = lambda k: ap_table[k * AP_ROWS_PER_SLICE + AP_ROWS_PER_SLICE - 1, 0]   # noqa: E731
    return row(k0) * (1 - t) + row(k1) * t


def _ground_rgb_coefficients():
    """Ground-level (Rayleigh scattering, aerosol scattering, aerosol extinction) per metre, RGB,
    of the reference atmosphere's default air (core.atmosphere): each the sun-weighted mean over
    the spectrum, as an optically thin path's RGB transmittance sees it."""
    from . import atmosphere as at
    ext, sca = at.spectral_coefficients_per_km(at.AtmosphereParams())
    rho = np.asarray(at.profile_densities(np.array([0.0]))).ravel()
    to_rgb = at.CMF_BIN_WEIGHTS_NM @ at.XYZ_TO_REC709.T
    sun = at.SOLAR_BINS_W_M2_NM

    def rgb(beta_per_km):
        return (sun * beta_per_km) @ to_rgb / (sun @ to_rgb) / 1000.0
    return rgb(sca[0] * rho[0]), rgb(sca[1] * rho[1]), rgb(ext[1] * rho[1])


_GROUND_RGB = None


def air_volume_coefficients(extinction_rgb):
    """The box of air's volume coefficients for a ground-level extinction (RGB, 1/m; the tables'
    extinction_for_haziness): (Rayleigh scattering, aerosol scattering, absorption), RGB per metre,
    summing to the extinction. The molecules' share is the reference atmosphere's (it does not
    change with the weather), the aerosols take the rest and scatter the reference's share of it
    (single-scattering albedo ~0.97), so a renderer can give each its own phase function (Rayleigh;
    Henyey-Greenstein with the weather's haziness g)."""
    global _GROUND_RGB
    if _GROUND_RGB is None:
        _GROUND_RGB = _ground_rgb_coefficients()
    rayleigh, aer_sca, aer_ext = _GROUND_RGB
    ext = np.maximum(np.asarray(extinction_rgb, float), 0.0)
    r = np.minimum(rayleigh, ext)
    aerosol = ext - r
    s = aerosol * (aer_sca / aer_ext)
    return r, s, aerosol - s


def overcast_inscatter(transmittance, overcast_zenith_rgb, overcast_ground_rgb):
    """In-scatter (N, 3) of the air in front of a surface under the CIE overcast deck: the deck lights
    the air from every direction, so the talk's sun-driven tables do not apply; a homogeneous path
    lit by a uniform radiance L scatters L (1 - T) towards the eye (single-scattering albedo 1,
    any phase function), L the mean over the sphere of the overcast sky (its upper half averages
    2/3 of the zenith's Lzoc (1 + 2 sin h) / 3) and its ground. Unexposed, like the sky's inputs."""
    t = np.asarray(transmittance, float)
    mean = 0.5 * ((2.0 / 3.0) * np.asarray(overcast_zenith_rgb, float) + np.asarray(overcast_ground_rgb, float))
    return (1.0 - t) * mean


def weather_inscatter(clear_inscatter, transmittance, overcast_amount, overcast_zenith_rgb, overcast_ground_rgb):
    """The in-scatter under a partly overcast sky, mixed like the sky itself: clear (the tables')
    to overcast (overcast_inscatter) by the weather's overcast amount."""
    a = min(max(float(overcast_amount), 0.0), 1.0)
    oc = overcast_inscatter(transmittance, overcast_zenith_rgb, overcast_ground_rgb)
    return np.asarray(clear_inscatter, float) * (1.0 - a) + oc * a
