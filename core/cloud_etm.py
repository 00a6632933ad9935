"""Extinction transmittance maps (Gautron, Delalandre, Marvie 2011, "Extinction Transmittance Maps",
SIGGRAPH Asia 2011 Technical Briefs): the clouds' self-shadow and their shadow on the ground, the
talk's "transmittance curve along sun ray ... encoded into 4 values using DCT, 2 values for
start/end point of the curve ... packed into 2 textures".

Light space: orthographic along the light, the grid laid on the field's top plane z = top (the
cloud layer's top) rather than perpendicular to the light: texel (i, j) (column i along x east, row
j along y north) is the light ray entering the top plane at (x0 + (i + 0.5)(x1 - x0)/S,
y0 + (j + 0.5)(y1 - y0)/S), and depth is the distance along the light below that plane. A world
point p has depth s = (top - z) / l_z and crosses the plane at (x, y) + s (l_x, l_y), l = light_dir
(unit, towards the light): `ETM.world_to_light()` is that affine map. On this grid neighbouring
texels' curves start at about the same depth, so the bilinear mix of neighbours' curves (below)
does not shift them (on a grid perpendicular to a low sun, a wide thin layer's depth changes by
km from texel to texel). [x0, x1] x [y0, y1] bounds the field box's corners projected along the
light onto the plane. The light's elevation is clamped to at least MIN_ELEVATION_DEG (2 degrees):
below that the map would stretch without bound (and the sun is red and dim anyway).

Per texel ray, `samples` midpoint density samples over the ray's span in the box give the optical
depth tau(s) (piecewise linear between sample boundaries). The curve's end value tau_full is the
ray's whole optical depth, capped at TAU_CAP (6, T = 0.0025: beyond, the light is spent). Its span
[start, end]: start where tau reaches TAU_START (0.01, T = 0.99; the first non-zero sample if it
never does), end at the last non-zero sample's far side or where tau reaches the cap if that comes
first; start = end: no cloud. With x = (s - start) / (end - start) in [0, 1] the curve is
    tau_c(x) = a0 x + sum_{k=1..3} a_k (cos(k pi x) - (1 - x))
i.e. the 4-term cosine (DCT) series with the linear correction that makes it 0 at the start folded
into the basis (tau_c(0) = 0, tau_c(1) = a0 - a1 + a2 - a3). The coefficients are fitted at 64
midpoints (`_fit`): least squares weighted by T^2 (an error dtau costs T dtau of transmittance) with
tau_c(1) fixed to tau_full exactly (every depth past the end, the ground included, reads it), then
3 Gauss-Newton steps on the transmittance error itself. The start and end are free parameters of
the encoding, so a ray whose fit errs by more than SEARCH_ABOVE somewhere (a light ray crossing a
thin puff, clear air, then the cloud body) tries the other spans START_TAUS x END_SLACKS (a later
start costs at most 1 - exp(-tau_start) ahead of the curve; an earlier end, where T - T_full <= slack,
at most the slack past it) and for each also an L_4 refinement of the fit (`_refine_lp`, towards the
per-ray maximum), keeping the candidate with the smallest maximum error on its sample boundaries.
Plain DCT projection of tau (or of T) was tried first and measured worse (docs/clouds.md). We
encode the optical depth, not the transmittance, as float32 (RGBA32F = a0..a3, RG32F = start, end in metres; the talk quantises to
RGBA8 / RG16, we keep float). Reconstruction of one texel at depth s (`_texel_tau`): x clamped to
[0, 1], tau_c(x) clamped to [0, tau_c(1)] (removes the truncation's dips below 0 and overshoots past the end),
0 for an empty texel. A lookup (`etm_optical_depth`) reconstructs the 4 texels around the point's
(u, v) (texel centres at (i + 0.5) / S, clamp to edge) and mixes their optical depths bilinearly:
mixing start/end first would shift the shadows' edges. T = exp(-tau).
"""
from dataclasses import dataclass

import numpy as np

__all__ = ("ETM", "build_etm", "etm_optical_depth", "etm_transmittance", "ground_shadow", "clamp_light",
           "ground_shadow_map", "shadow_map_lookup")

DCT_TERMS = 4
MIN_ELEVATION_DEG = 2.0
DCT_SAMPLES = 64
GAUSS_NEWTON_STEPS = 3  # refine the fit on the transmittance itself
TAU_START = 0.01       # the curve starts where T = 0.99
TAU_CAP = 6.0          # optical depth where a curve may end early: T = exp(-6) = 0.0025 beyond
START_TAUS = (0.01, 0.02, 0.04)        # candidate starts: where T has fallen to 0.99 / 0.98 / 0.96
END_SLACKS = (0.0, 0.005, 0.015, 0.03)  # candidate ends: the transmittance left to lose past them
SEARCH_ABOVE = 0.035   # a ray whose first candidate errs by more (per-ray maximum) tries the others
LP_CANDIDATE = True    # each searched span also tries the L_4 refinement of its fit
LP_POWER = 4.0
LP_STEPS = 6


@dataclass(frozen=True)
class ETM:
    coeffs: np.ndarray      # (S, S, 4) float32 a0..a3 (RGBA texture), [row j (y), column i (x)]
    start_end: np.ndarray   # (S, S, 2) float32 start, end depth in metres (RG texture)
    light_dir: np.ndarray   # (3,) towards the light (elevation clamped to MIN_ELEVATION_DEG)
    x_range: tuple          # (x0, x1) metres on the top plane
    y_range: tuple
    top: float              # the plane's height, metres

    @property
    def size(self):
        return self.coeffs.shape[0]

    def world_to_light(self):
        """3x4 matrix M with M @ (x, y, z, 1) = (texture u, texture v in [0, 1] over the map, depth s in
        metres): the GLSL twin's uniform (u -> column i, v -> row j)."""
        (x0, x1), (y0, y1) = self.x_range, self.y_range
        lx, ly, lz = self.light_dir
        m = np.zeros((3, 4))
        m[0] = np.array([1.0, 0.0, -lx / lz, self.top * lx / lz - x0]) / (x1 - x0)
        m[1] = np.array([0.0, 1.0, -ly / lz, self.top * ly / lz - y0]) / (y1 - y0)
        m[2] = np.array([0.0, 0.0, -1.0 / lz, self.top / lz])
        return m


def clamp_light(light_dir):
    """The unit light direction with its elevation raised to MIN_ELEVATION_DEG if lower."""
    ld = np.asarray(light_dir, np.float64).reshape(3)
    ld = ld / np.linalg.norm(ld)
    min_z = np.sin(np.radians(MIN_ELEVATION_DEG))
    if ld[2] < min_z:
        h = np.hypot(ld[0], ld[1])
        hx, hy = (ld[0] / h, ld[1] / h) if h > 0 else (1.0, 0.0)
        c = np.sqrt(1.0 - min_z * min_z)
        ld = np.array([hx * c, hy * c, min_z])
    return ld


def _encode_rays(field, starts, ld, s_in, s_out, samples, tau_cap=None, weighted=True):
    """(coeffs (R, 4), start_end (R, 2)) for rays P(s) = starts - ld * s, s in [s_in, s_out].

    The curve's span is chosen per ray among START_TAUS x END_SLACKS (module docstring): each
    candidate is fitted (`_fit`, then `_refine_lp` as a second candidate) and scored by its largest
    transmittance error on the ray's sample boundaries; the ray keeps the best."""
    tau_cap = TAU_CAP if tau_cap is None else tau_cap
    r = len(starts)
    span = np.maximum(s_out - s_in, 0.0)
    ds = span / samples
    sigma = np.zeros((r, samples))
    live = span > 0.0
    for k in range(samples):
        s = s_in[live] + (k + 0.5) * ds[live]
        sigma[live, k] = field.extinction(starts[live] - ld * s[:, None])
    cum = np.concatenate([np.zeros((r, 1)), np.cumsum(sigma * ds[:, None], 1)], 1)
    capped = np.minimum(cum, tau_cap)
    nz = sigma > 0.0
    any_nz = nz.any(1)
    k_idx = np.arange(samples)[None, :]
    # the latest end: the last non-zero sample's far side, or where tau reaches the cap (the light
    # is spent) if that comes first; every candidate's curve ends at this tau (tau_full) exactly,
    # which is what the ground and every depth past the end read
    last_full = samples - 1 - np.argmax(nz[:, ::-1], 1)
    spent = cum[:, 1:] >= tau_cap
    last_full = np.where(spent.any(1), np.minimum(last_full, np.argmax(spent, 1)), last_full)
    tau_full = capped[np.arange(r), last_full + 1]
    t_full = np.exp(-tau_full)
    t_bound = np.exp(-capped)                                        # (R, samples + 1) the exact curve
    s_bound = s_in[:, None] + np.arange(samples + 1)[None, :] * ds[:, None]
    xj = (np.arange(DCT_SAMPLES) + 0.5) / DCT_SAMPLES
    safe_ds = np.where(ds > 0, ds, 1.0)
    best_err = np.full(r, np.inf)
    best_c = np.zeros((r, DCT_TERMS))
    best_se = np.zeros((r, 2))
    rows = np.arange(r)
    for n, (tau_start, slack) in enumerate((a, b) for a in START_TAUS for b in END_SLACKS):
        if n == 1:
            # only the rays the first candidate fits badly try the others
            rows = np.nonzero(best_err > SEARCH_ABOVE)[0]
            if not len(rows):
                break
        cm, sg, cp, tb, ti = cum[rows], sigma[rows], capped[rows], t_bound[rows], s_in[rows]
        dr = ds[rows]
        # the curve starts where the light has lost tau_start of itself (T = 1 - tau_start at most
        # ahead of it); the first non-zero sample if it never does
        begun = cm[:, 1:] >= tau_start
        first = np.where(begun.any(1), np.argmax(begun, 1), np.argmax(nz[rows], 1))
        last = last_full[rows]
        if slack > 0.0:
            # the earliest end past which reading tau_full costs at most `slack` of transmittance:
            # T(s) - T_full <= slack (the curve is fixed to tau_full at its end)
            ok = ((tb[:, 1:] - t_full[rows, None]) <= slack) & (k_idx >= first[:, None])
            last = np.minimum(np.where(ok.any(1), np.argmax(ok, 1), last), last)
        start = ti + first * dr
        end = ti + (last + 1) * dr
        sj = start[:, None] + xj[None, :] * (end - start)[:, None]
        g = np.where(dr[:, None] > 0, (sj - ti[:, None]) / safe_ds[rows, None], 0.0)
        i = np.clip(np.floor(g).astype(np.int64), 0, samples - 1)
        frac = np.clip(g - i, 0.0, 1.0)
        tau = np.minimum(np.take_along_axis(cm, i, 1) + frac * np.take_along_axis(sg, i, 1) * dr[:, None], tau_cap)
        se = np.stack([start, end], -1)
        fit = _fit(xj, tau, tau_full[rows], weighted)
        for coeffs in (fit, _refine_lp(fit, xj, tau)) if n and LP_CANDIDATE else (fit,):
            rec = _texel_tau(coeffs[:, None, :], se[:, None, :], s_bound[rows])
            err = np.abs(np.exp(-rec) - tb).max(1)
            better = err < best_err[rows]
            sel = rows[better]
            best_err[sel] = err[better]
            best_c[sel] = coeffs[better]
            best_se[sel] = se[better]
    best_c[~any_nz] = 0.0
    best_se[~any_nz] = 0.0
    return best_c, best_se


def _basis(x):
    """The reconstruction's basis: tau_c(x) = sum_k a_k phi_k(x), phi_k = cos(pi k x) - (1 - x)
    (the start correction folded in; phi_0 = x)."""
    x = np.asarray(x, np.float64)[..., None]
    return np.cos(np.pi * np.arange(DCT_TERMS) * x) - (1.0 - x)


def _solve(weights, basis, b, end_value, ridge):
    """Per ray, the x (R, 4) minimising x^T A x - 2 b^T x with A = sum_m weights_m phi_m phi_m^T
    (+ ridge I) subject to tau_c(1) = sum_k x_k (-1)^k = end_value: the KKT system, A built as one
    matrix product over the basis' outer products."""
    r, m = weights.shape
    outer = (basis[:, :, None] * basis[:, None, :]).reshape(m, DCT_TERMS * DCT_TERMS)
    kkt = np.zeros((r, DCT_TERMS + 1, DCT_TERMS + 1))
    kkt[:, :DCT_TERMS, :DCT_TERMS] = (weights @ outer).reshape(r, DCT_TERMS, DCT_TERMS) + ridge * np.eye(DCT_TERMS)
    end_row = _basis(1.0)                                            # (-1)^k
    kkt[:, :DCT_TERMS, DCT_TERMS] = end_row
    kkt[:, DCT_TERMS, :DCT_TERMS] = end_row
    rhs = np.zeros((r, DCT_TERMS + 1))
    rhs[:, :DCT_TERMS] = b
    rhs[:, DCT_TERMS] = end_value
    return np.linalg.solve(kkt, rhs[..., None])[:, :DCT_TERMS, 0]


def _gauss_newton_step(a, basis, t_want, weights=None):
    """One Gauss-Newton step on sum_m weights_m (exp(-tau_c(x_m)) - t_want_m)^2 keeping tau_c(1):
    the Jacobian of exp(-tau_c) is -T phi, so J^T W J = sum W T^2 phi phi^T, J^T W r = -sum W T r phi."""
    t_rec = np.exp(-np.clip(a @ basis.T, 0.0, None))
    res = t_want - t_rec
    w = t_rec * t_rec if weights is None else weights * t_rec * t_rec
    wr = -(t_rec * res) if weights is None else -(weights * t_rec * res)
    return _solve(w, basis, wr @ basis, 0.0, 1e-6), res


def _fit(xj, tau, tau_end, weighted):
    """Per ray, the coefficients minimising sum_j w_j (tau_c(x_j) - tau_j)^2 with tau_c(1) = tau_end
    exactly (what every depth past the end, the ground included, reads). w_j = T_j^2 + 1e-4: an error
    dtau costs T dtau in transmittance, so the fit spends its four terms where light is left; then
    GAUSS_NEWTON_STEPS on sum_j (exp(-tau_c(x_j)) - T_j)^2 itself (same constraint)."""
    basis = _basis(xj)                                               # (M, 4)
    w = np.exp(-2.0 * tau) + 1e-4 if weighted else np.ones_like(tau)
    a = _solve(w, basis, (w * tau) @ basis, tau_end, 1e-9)
    t_want = np.exp(-tau)
    for _ in range(GAUSS_NEWTON_STEPS):
        a = a + _gauss_newton_step(a, basis, t_want)[0]
    return a


def _refine_lp(a, xj, tau):
    """LP_STEPS damped iteratively reweighted Gauss-Newton steps from `a` towards the L_LP_POWER
    fit of the transmittance (an approach to the per-ray maximum error), same end constraint."""
    basis = _basis(xj)
    t_want = np.exp(-tau)
    for _ in range(LP_STEPS):
        res = t_want - np.exp(-np.clip(a @ basis.T, 0.0, None))
        w = (np.abs(res) / (np.abs(res).max(1, keepdims=True) + 1e-6) + 1e-3) ** (LP_POWER - 2.0)
        a = a + 0.7 * _gauss_newton_step(a, basis, t_want, w)[0]
    return a


def build_etm(params, noise, light_dir, size=256, *, samples=256, field=None, chunk=8192):
    """The ETM of the cloud layer (or of `field`, a clouds.DensityField) for a light towards
    `light_dir`, `size` x `size` texels, `samples` density samples per texel ray."""
    from . import clouds
    if field is None:
        field = clouds.layer_field(params, noise)
    ld = clamp_light(light_dir)
    lo, hi = field.box_min, field.box_max
    top = float(hi[2])
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    depth = (top - corners[:, 2]) / ld[2]
    cx, cy = corners[:, 0] + depth * ld[0], corners[:, 1] + depth * ld[1]
    x0, x1, y0, y1 = cx.min(), cx.max(), cy.min(), cy.max()
    c = (np.arange(size) + 0.5) / size
    xx, yy = np.meshgrid(x0 + c * (x1 - x0), y0 + c * (y1 - y0))      # [row j (y), column i (x)]
    starts = np.stack([xx, yy, np.full_like(xx, top)], -1).reshape(-1, 3)
    t_in, t_out = clouds.ray_box(starts, np.broadcast_to(-ld, starts.shape), lo, hi)
    t_in = np.maximum(t_in, 0.0)
    t_out = np.maximum(t_out, t_in)
    coeffs = np.zeros((len(starts), DCT_TERMS))
    start_end = np.zeros((len(starts), 2))
    for a in range(0, len(starts), chunk):
        b = slice(a, a + chunk)
        coeffs[b], start_end[b] = _encode_rays(field, starts[b], ld, t_in[b], t_out[b], samples)
    return ETM(coeffs.reshape(size, size, DCT_TERMS).astype(np.float32),
               start_end.reshape(size, size, 2).astype(np.float32), ld,
               (float(x0), float(x1)), (float(y0), float(y1)), top)


def _texel_tau(coeffs, start_end, s):
    """The reconstructed optical depth of texels (coeffs (..., 4), start_end (..., 2)) at depth s."""
    a = coeffs.astype(np.float64)
    start, end = start_end[..., 0].astype(np.float64), start_end[..., 1].astype(np.float64)
    length = end - start
    empty = length <= 0.0
    x = np.clip((s - start) / np.where(empty, 1.0, length), 0.0, 1.0)
    tau = (a[..., 0] * x + a[..., 1] * (np.cos(np.pi * x) - (1.0 - x))
           + a[..., 2] * (np.cos(2.0 * np.pi * x) - (1.0 - x)) + a[..., 3] * (np.cos(3.0 * np.pi * x) - (1.0 - x)))
    tau_end = np.maximum(a[..., 0] - a[..., 1] + a[..., 2] - a[..., 3], 0.0)
    tau = np.clip(tau, 0.0, tau_end)
    return np.where(empty, 0.0, tau)


def etm_optical_depth(etm, points):
    """Optical depth from the light to `points` (..., 3) through the clouds, from the ETM."""
    p = np.asarray(points, np.float64)
    m = etm.world_to_light()
    tu = p @ m[0, :3] + m[0, 3]
    tv = p @ m[1, :3] + m[1, 3]
    s = p @ m[2, :3] + m[2, 3]
    n = etm.size
    fu, fv = tu * n - 0.5, tv * n - 0.5           # texel centres at (i + 0.5) / n
    i0, j0 = np.floor(fu), np.floor(fv)
    wu, wv = fu - i0, fv - j0
    i0, j0 = i0.astype(np.int64), j0.astype(np.int64)
    out = np.zeros(p.shape[:-1])
    for dj in (0, 1):
        j = np.clip(j0 + dj, 0, n - 1)
        w_j = wv if dj else 1.0 - wv
        for di in (0, 1):
            i = np.clip(i0 + di, 0, n - 1)
            w = w_j * (wu if di else 1.0 - wu)
            out = out + w * _texel_tau(etm.coeffs[j, i], etm.start_end[j, i], s)
    return out


def etm_transmittance(etm, points):
    """Transmittance from the light to `points` (..., 3): exp(-etm_optical_depth)."""
    return np.exp(-etm_optical_depth(etm, points))


def ground_shadow(etm, points_on_ground):
    """The clouds' shadow on the ground: the light's transmittance through the whole layer at ground
    points (..., 3) (below the layer every depth is past the curves' end: tau_c(1))."""
    return etm_transmittance(etm, points_on_ground)


def ground_shadow_map(etm, centre_xy, half_size_m, size):
    """The talk's "shadow map for ground": T (size, size) of ground_shadow on the ground z = 0 over
    the square of half side `half_size_m` around centre_xy, texel centres, [row y, column x]."""
    c = (np.arange(size) + 0.5) / size * 2.0 - 1.0
    x, y = np.meshgrid(c * half_size_m + centre_xy[0], c * half_size_m + centre_xy[1])
    pts = np.stack([x, y, np.zeros_like(x)], -1).reshape(-1, 3)
    return ground_shadow(etm, pts).reshape(size, size)


def shadow_map_lookup(shadow_map, centre_xy, half_size_m, points, light_dir):
    """The shadow map at surface points (..., 3) lit along light_dir: each point projected along the
    light onto z = 0 (exact on the ground, a close guess for anything well below the clouds),
    bilinear between texel centres, clamped to the edge; 1 for a light at or below the horizon.
    The twin of shaders_glsl/shading_lib.glsl cloud_ground_shadow."""
    m = np.asarray(shadow_map, np.float64)
    s = m.shape[0]
    p = np.asarray(points, np.float64)
    l = np.asarray(light_dir, np.float64)
    if l[2] <= 1e-3:
        return np.ones(p.shape[:-1])
    q = p[..., :2] - l[:2] * (np.maximum(p[..., 2], 0.0) / l[2])[..., None]
    f = ((q - np.asarray(centre_xy, np.float64)) / (2.0 * half_size_m) + 0.5) * s - 0.5
    i0 = np.floor(f)
    w = f - i0
    i0 = i0.astype(np.int64)
    a = np.clip(i0, 0, s - 1)
    b = np.clip(i0 + 1, 0, s - 1)
    wx, wy = w[..., 0], w[..., 1]
    top = m[a[..., 1], a[..., 0]] * (1 - wx) + m[a[..., 1], b[..., 0]] * wx
    bottom = m[b[..., 1], a[..., 0]] * (1 - wx) + m[b[..., 1], b[..., 0]] * wx
    return top * (1 - wy) + bottom * wy
