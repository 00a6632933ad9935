"""Local occlusion of the indirect light: the talk's SSAO and analytic "AO spheres".

"Rendering Techniques of Final Fantasy XV" (SIGGRAPH 2016), Indirect Diffuse: Local occlusion:
half-resolution screen-space AO with 8 samples, a blur with upsampling and temporal reprojection,
plus analytic AO spheres attached to foliage and heroes, applied in a tiled fashion. These are the
numpy twins of shaders_glsl/ao_lib.glsl (the same names) and of the two stages that use it,
ssao_frag.glsl (half resolution, temporal) and ao_resolve_frag.glsl (bilateral upsample x spheres).

What is estimated is Cycles' ambient occlusion (its AO node / AO pass): the cosine-weighted
fraction of the hemisphere around the normal that is NOT hit by a ray shorter than the AO
distance D (`world.light_settings.distance`), so the engine compares with Cycles directly.

* Sphere occlusion. A sphere (centre c, radius r) seen from p with normal n covers the
  cosine-weighted fraction  F = max(0, h) r^2 / d^3  (d = |c - p|, h = n . (c - p)) while it is
  wholly above the horizon: the form factor of a sphere (Quilez, "sphere ambient occlusion"; the
  1 - r^2 h / d^3 form of the project's notes). Where it straddles the horizon, the exact form
  factor of Lagarde & de Rousiers, "Moving Frostbite to PBR" (2014), sec. 4.7.2 (sphere lights):
  F = (cos(t) acos(-cos(t) sqrt((H^2 - 1) / sin^2 t)) - sqrt(k (H^2 - 1))) / (pi H^2)
      + atan(sqrt(k / (H^2 - 1))) / pi,   H = d / r, cos(t) = h / d, k = 1 - H^2 cos^2(t).
  Inside a sphere (d <= r) the boundary's value is used, faded to 0 at the centre (the object a
  sphere is attached to is not blackened). A sphere's occlusion is scaled by its strength s and
  ends at its reach  min(16 r sqrt(s), r + D)  (where r^2 / d^2 s < 1/256, or beyond the AO
  distance) with a linear window over the last quarter; spheres combine by product.
* SSAO. Per half-resolution pixel (the full-resolution texel 2 q), 8 cosine-weighted rays
  (stratified in the disk radius, golden-angle azimuths, rotated per pixel by interleaved
  gradient noise [Jimenez 2014] and per frame by the R2 sequence) are marched in 4 jittered steps
  t_j = D (j + c) / (3 + c) in view space (the last at D: a hit just short of D is still found, one
  beyond it never) from the point lifted one pixel footprint along its normal; a step is a hit
  where the depth buffer's surface S at its pixel hides it (in front of it by less than D) and it
  lies behind S's tangent plane (the G-buffer normal there) by more than half a pixel footprint:
  the plane test is exact on a slanted plane, where comparing depths at the texel centre is off
  by the slope. AO = 1 - hits / 8.
* Temporal. The half-resolution AO is blended with its history: the exact running mean while the
  camera is still (alpha = 1 / (k + 1)), alpha 0.2 while it moves, the history reprojected (current
  clip -> previous clip, core.taa's convention) and dropped where its depth disagrees.
* Bilateral upsample (the blur). A full-resolution pixel is the weighted mean of the 3 x 3
  half-resolution texels around it: Gaussian in distance (sigma 1.5 px), exp(-|dz| / (0.05 |z|))
  in view depth, (n . n')^8 in normal.

Arrays are float64 numpy, vectorised over leading axes. Pure numpy.
"""
import math

import numpy as np

from .brdf import tangent_frame

__all__ = ("SAMPLES", "STEPS", "MAX_SPHERES", "MAX_PER_TILE", "SPHERE_FLOATS", "sphere_occlusion", "sphere_reach",
           "ao_spheres", "sanitize_spheres", "pack_spheres", "sphere_tiles", "ign", "ssao_noise", "tangent_frame",
           "ray_dir", "ssao", "temporal", "bilateral_upsample", "temporal_alpha", "TEMPORAL_ALPHA_MOVING")

SAMPLES = 8                 # the talk: 8 samples
STEPS = 4                   # march steps per ray
MAX_SPHERES = 4096          # more are dropped with a warning
MAX_PER_TILE = 32           # the tiled loop's bound: spheres per screen tile
SPHERE_FLOATS = 8           # per sphere on the GPU: (centre, radius), (strength, reach, 0, 0)
TEMPORAL_ALPHA_MOVING = 0.2
GOLDEN = 0.6180339887498949
R2 = (0.7548776662466927, 0.5698402909980532)


def _dot(a, b):
    return np.sum(np.asarray(a, np.float64) * np.asarray(b, np.float64), axis=-1)


def sphere_occlusion(p, n, centre, radius):
    """Cosine-weighted fraction of the hemisphere (p, unit n) that the sphere (centre, radius)
    covers, in [0, 1] (module header: Quilez above the horizon, Lagarde & de Rousiers across it;
    inside, the boundary's value faded to 0 at the centre)."""
    p, n, centre = (np.asarray(x, np.float64) for x in (p, n, centre))
    radius = np.asarray(radius, np.float64)
    di = centre - p
    d = np.sqrt(_dot(di, di))
    inside = np.clip(d / np.maximum(radius, 1e-30), 0.0, 1.0)
    dd = np.maximum(d, radius)
    nl = np.clip(_dot(n, di) / np.maximum(d, 1e-30), -1.0, 1.0)
    h = dd / radius
    h2 = h * h
    k2 = 1.0 - h2 * nl * nl
    res = np.maximum(nl, 0.0) / h2
    hm = np.maximum(h2 - 1.0, 1e-12)
    s2 = np.maximum(1.0 - nl * nl, 1e-12)
    cross = (nl * np.arccos(np.clip(-nl * np.sqrt(hm / s2), -1.0, 1.0)) - np.sqrt(np.maximum(k2, 0.0) * hm)) / h2 \
        + np.arctan(np.sqrt(np.maximum(k2, 0.0) / hm))
    res = np.where(k2 > 0.0, cross / math.pi, res)
    return np.clip(res, 0.0, 1.0) * np.where(d < radius, inside * inside, 1.0)


def sphere_reach(radius, strength, distance):
    """Distance from a sphere's centre beyond which it occludes nothing (module header)."""
    radius, strength = np.asarray(radius, np.float64), np.asarray(strength, np.float64)
    return np.minimum(16.0 * radius * np.sqrt(np.maximum(strength, 0.0)), radius + max(float(distance), 0.0))


def _window(d, reach):
    return np.clip((reach - d) / np.maximum(0.25 * reach, 1e-30), 0.0, 1.0)


def ao_spheres(p, n, spheres):
    """Visibility (1 = open) at points p (..., 3) with unit normals n from packed spheres
    ((N, SPHERE_FLOATS), pack_spheres): the product of 1 - s F w over the spheres."""
    p, n = np.asarray(p, np.float64), np.asarray(n, np.float64)
    out = np.ones(p.shape[:-1])
    for row in np.asarray(spheres, np.float64).reshape(-1, SPHERE_FLOATS):
        c, r, s, reach = row[:3], row[3], row[4], row[5]
        d = np.sqrt(_dot(c - p, c - p))
        out *= 1.0 - s * sphere_occlusion(p, n, c, r) * _window(d, reach)
    return out


def sanitize_spheres(rows, max_count=MAX_SPHERES):
    """(N, 5) rows (centre xyz, radius, strength) -> (kept (M, 5), warnings): a non-finite value or
    a radius <= 0 drops the row, strength is clamped to [0, 1], at most `max_count` are kept
    (the largest radii first). Never raises for bad values."""
    warnings = []
    a = np.asarray(rows, np.float64).reshape(-1, 5) if len(rows) else np.zeros((0, 5))
    bad = ~np.all(np.isfinite(a), axis=1) | ~(a[:, 3] > 0.0)
    if bad.any():
        warnings.append(f"AO spheres: {int(bad.sum())} with a radius <= 0 or a non-finite value left out")
    a = a[~bad]
    if (a[:, 4] < 0.0).any() or (a[:, 4] > 1.0).any():
        warnings.append("AO spheres: strength clamped to [0, 1]")
    a[:, 4] = np.clip(a[:, 4], 0.0, 1.0)
    if len(a) > max_count:
        warnings.append(f"AO spheres: {len(a)} in the scene, only the {max_count} largest are drawn")
        a = a[np.argsort(-a[:, 3], kind="stable")[:max_count]]
    return a, warnings


def pack_spheres(rows, distance):
    """Sanitised (N, 5) rows -> (N, SPHERE_FLOATS) float32: (centre, radius), (strength, reach, 0, 0)."""
    a = np.asarray(rows, np.float64).reshape(-1, 5)
    out = np.zeros((len(a), SPHERE_FLOATS), np.float32)
    out[:, :4] = a[:, :4]
    out[:, 4] = a[:, 4]
    out[:, 5] = sphere_reach(a[:, 3], a[:, 4], distance)
    return out


def sphere_tiles(packed, view, proj, width, height, tile_px, max_per_tile=MAX_PER_TILE):
    """Screen-tile lists of the spheres whose reach can touch a tile: ((tiles_y * tiles_x, 2)
    float32 (first, count), item indices float32, number of spheres dropped from full tiles).
    Conservative: the projected bounds of the reach's view-space box; a box crossing the camera
    plane covers the screen; a tile keeps at most `max_per_tile` (the nearest first)."""
    tx, ty = -(-int(width) // tile_px), -(-int(height) // tile_px)
    packed = np.asarray(packed, np.float64).reshape(-1, SPHERE_FLOATS)
    lists = [[] for _ in range(tx * ty)]
    view, proj = np.asarray(view, np.float64), np.asarray(proj, np.float64)
    ortho = abs(proj[3, 3] - 1.0) < 1e-9
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], np.float64)
    order = []
    for i, row in enumerate(packed):
        c = view[:3, :3] @ row[:3] + view[:3, 3]
        reach = row[5]
        order.append((-c[2] - reach, i))
    for _, i in sorted(order):
        row = packed[i]
        c = view[:3, :3] @ row[:3] + view[:3, 3]
        reach = row[5]
        if c[2] - reach > 0.0 and not ortho:            # wholly behind the camera
            continue
        if not ortho and c[2] + reach > -1e-6:           # crosses the camera plane: everywhere
            x0, y0, x1, y1 = 0, 0, tx - 1, ty - 1
        else:
            pts = c + corners * reach
            clip = np.c_[pts, np.ones(8)] @ proj.T
            ndc = clip[:, :2] / clip[:, 3:4]
            lo, hi = ndc.min(axis=0), ndc.max(axis=0)
            if (hi < -1.0).any() or (lo > 1.0).any():
                continue
            x0 = int(np.clip(math.floor((lo[0] * 0.5 + 0.5) * width / tile_px), 0, tx - 1))
            x1 = int(np.clip(math.floor((hi[0] * 0.5 + 0.5) * width / tile_px), 0, tx - 1))
            y0 = int(np.clip(math.floor((lo[1] * 0.5 + 0.5) * height / tile_px), 0, ty - 1))
            y1 = int(np.clip(math.floor((hi[1] * 0.5 + 0.5) * height / tile_px), 0, ty - 1))
        for yy in range(y0, y1 + 1):
            for xx in range(x0, x1 + 1):
                lists[yy * tx + xx].append(i)
    grid = np.zeros((tx * ty, 2), np.float32)
    items = []
    dropped = 0
    for k, lst in enumerate(lists):
        dropped += max(len(lst) - max_per_tile, 0)
        lst = lst[:max_per_tile]
        grid[k] = (len(items), len(lst))
        items.extend(lst)
    return grid, np.asarray(items, np.float32), dropped


# --- SSAO -----------------------------------------------------------------------------------------

def ign(x, y):
    """Interleaved gradient noise (Jimenez 2014) of pixel coordinates, float32 like the GPU."""
    x, y = np.float32(x), np.float32(y)
    f = np.float32(0.06711056) * x + np.float32(0.00583715) * y
    f = f - np.floor(f)
    g = np.float32(52.9829189) * f
    return (g - np.floor(g)).astype(np.float64)


def ssao_noise(px, py, frame):
    """(azimuth rotation a, radius offset b, step offset c) in [0, 1) of a pixel and frame."""
    a = ign(px, py)
    b = ign(py + 11.0, px + 7.0)
    c = ign(px + 37.0, py + 19.0)
    return (np.mod(a + frame * GOLDEN, 1.0), np.mod(b + frame * R2[0], 1.0), np.mod(c + frame * R2[1], 1.0))


def ray_dir(k, a, b, n):
    """The k-th of SAMPLES cosine-weighted directions about unit n for noise (a, b)."""
    u = (k + b) / SAMPLES
    phi = 2.0 * math.pi * np.mod(a + k * GOLDEN, 1.0)
    t, bt = tangent_frame(n)
    r = np.sqrt(u)[..., None]
    return t * (r * np.cos(phi)[..., None]) + bt * (r * np.sin(phi)[..., None]) + n * np.sqrt(1.0 - u)[..., None]


def _view_points(inv_proj, uv, depth):
    ndc = np.stack([uv[..., 0] * 2 - 1, uv[..., 1] * 2 - 1, depth * 2 - 1, np.ones_like(depth)], -1)
    h = ndc @ np.asarray(inv_proj, np.float64).T
    return h[..., :3] / h[..., 3:4]


def ssao(depth, normal_view, proj, inv_proj, distance, frame=0):
    """The SSAO estimate of ssao_frag.glsl before its temporal blend: depth (H, W) window depth
    (1 = nothing), normal_view (H, W, 3) unit view-space normals, the jittered projection and its
    inverse; returns the half-resolution AO (ceil(H/2), ceil(W/2)), 1 where nothing was drawn.
    Row 0 is the bottom row (window coordinates)."""
    depth = np.asarray(depth, np.float64)
    h, w = depth.shape
    hh, hw = -(-h // 2), -(-w // 2)
    qy, qx = np.mgrid[0:hh, 0:hw]
    px, py = np.minimum(2 * qx, w - 1), np.minimum(2 * qy, h - 1)
    d0 = depth[py, px]
    uv = np.stack([(px + 0.5) / w, (py + 0.5) / h], -1)
    p = _view_points(inv_proj, uv, d0)
    nv = np.asarray(normal_view, np.float64)
    n = nv[py, px]
    proj = np.asarray(proj, np.float64)
    ortho = abs(proj[3, 3] - 1.0) < 1e-9
    ps = 2.0 * (np.ones_like(d0) if ortho else np.abs(p[..., 2])) / (proj[1, 1] * h)   # pixel footprint (m)
    plane_eps = 0.5 * ps
    origin = p + n * ps[..., None]
    a, b, c = ssao_noise(px.astype(np.float64), py.astype(np.float64), frame)
    hits = np.zeros(d0.shape)
    D = float(distance)
    for k in range(SAMPLES):
        dirs = ray_dir(k, a, b, n)
        alive = d0 < 1.0
        hit = np.zeros(d0.shape, bool)
        ck = np.mod(c + k * (1.0 - GOLDEN), 1.0)
        for j in range(STEPS):
            t = D * (j + ck) / (STEPS - 1 + ck)          # jittered, the last step at D exactly
            q = origin + dirs * t[..., None]
            clip = np.c_[q.reshape(-1, 3), np.ones(q[..., 0].size)] @ proj.T
            clip = clip.reshape(q.shape[:-1] + (4,))
            cw = clip[..., 3]
            ok = alive & (cw > 0.0)
            with np.errstate(divide="ignore", invalid="ignore"):
                uvq = clip[..., :2] / np.where(ok, cw, 1.0)[..., None] * 0.5 + 0.5
            ok &= np.all((uvq >= 0.0) & (uvq < 1.0), axis=-1)
            alive &= ok
            sx = np.clip(np.floor(uvq[..., 0] * w), 0, w - 1).astype(int)
            sy = np.clip(np.floor(uvq[..., 1] * h), 0, h - 1).astype(int)
            ds = depth[sy, sx]
            suv = np.stack([(sx + 0.5) / w, (sy + 0.5) / h], -1)
            s = _view_points(inv_proj, suv, ds)
            dz = s[..., 2] - q[..., 2]
            below = _dot(q - s, nv[sy, sx])
            new = ok & ~hit & (ds < 1.0) & (dz > 0.0) & (dz < D) & (below < -plane_eps)
            hit |= new
            alive &= ~new
        hits += hit
    return np.where(d0 < 1.0, 1.0 - hits / SAMPLES, 1.0)


def temporal(ao_now, depth, history, reproject, alpha):
    """The temporal step of ssao_frag.glsl: this frame's half-resolution AO (hh, hw) blended with
    the previous output `history` ((hh, hw, 2): AO, window depth) fetched where the texel was
    (`reproject`: current clip -> previous clip), kept only where the stored depth matches the
    reprojected one within 2 % of (1 - depth) (about 2 % of the view depth). Returns (hh, hw, 2)."""
    depth = np.asarray(depth, np.float64)
    h, w = depth.shape
    hh, hw = ao_now.shape
    qy, qx = np.mgrid[0:hh, 0:hw]
    px, py = np.minimum(2 * qx, w - 1), np.minimum(2 * qy, h - 1)
    d0 = depth[py, px]
    out = np.stack([np.where(d0 < 1.0, ao_now, 1.0), np.where(d0 < 1.0, d0, 1.0)], -1)
    if alpha >= 1.0:
        return out
    ndc = np.stack([(px + 0.5) / w * 2 - 1, (py + 0.5) / h * 2 - 1, d0 * 2 - 1, np.ones_like(d0)], -1)
    prev = ndc @ np.asarray(reproject, np.float64).T
    pw = prev[..., 3]
    safe = np.where(pw > 0.0, pw, 1.0)
    puv = prev[..., :2] / safe[..., None] * 0.5 + 0.5
    pd = prev[..., 2] / safe * 0.5 + 0.5
    ok = (pw > 0.0) & np.all((puv >= 0.0) & (puv < 1.0), axis=-1) & (d0 < 1.0)
    hx = np.clip(np.floor(puv[..., 0] * hw), 0, hw - 1).astype(int)
    hy = np.clip(np.floor(puv[..., 1] * hh), 0, hh - 1).astype(int)
    hist = np.asarray(history, np.float64)[hy, hx]
    ok &= np.abs(hist[..., 1] - pd) <= 0.02 * (1.0 - pd) + 1e-6
    out[..., 0] = np.where(ok, hist[..., 0] + (out[..., 0] - hist[..., 0]) * alpha, out[..., 0])
    return out


def temporal_alpha(frames_accumulated, moving):
    """Weight of this frame's SSAO against its history (module header)."""
    if frames_accumulated <= 0:
        return 1.0
    return TEMPORAL_ALPHA_MOVING if moving else 1.0 / (frames_accumulated + 1)


def bilateral_upsample(ao_half, depth, normal_view, inv_proj):
    """The full-resolution AO of ao_resolve_frag.glsl's upsample (no spheres): (H, W) from the half
    resolution AO, the full-resolution window depth and view normals (module header)."""
    depth = np.asarray(depth, np.float64)
    h, w = depth.shape
    hh, hw = ao_half.shape
    yy, xx = np.mgrid[0:h, 0:w]
    uv = np.stack([(xx + 0.5) / w, (yy + 0.5) / h], -1)
    zp = _view_points(inv_proj, uv, depth)[..., 2]
    n_p = np.asarray(normal_view, np.float64)
    q0x, q0y = xx // 2, yy // 2
    wsum = np.zeros((h, w))
    acc = np.zeros((h, w))
    for j in (-1, 0, 1):
        for i in (-1, 0, 1):
            qx = np.clip(q0x + i, 0, hw - 1)
            qy = np.clip(q0y + j, 0, hh - 1)
            fx, fy = np.minimum(2 * qx, w - 1), np.minimum(2 * qy, h - 1)
            dq = depth[fy, fx]
            zq = _view_points(inv_proj, np.stack([(fx + 0.5) / w, (fy + 0.5) / h], -1), dq)[..., 2]
            nq = n_p[fy, fx]
            r2 = (fx - xx) ** 2 + (fy - yy) ** 2
            wt = np.exp(-r2 / (2.0 * 1.5 ** 2)) * np.exp(-np.abs(zq - zp) / (0.05 * np.abs(zp) + 1e-6)) \
                * np.maximum(_dot(nq, n_p), 0.0) ** 8
            wt = np.where(dq < 1.0, wt, 0.0)
            wsum += wt
            acc += wt * ao_half[qy, qx]
    nearest = ao_half[np.minimum(q0y, hh - 1), np.minimum(q0x, hw - 1)]
    out = np.where(wsum > 1e-6, acc / np.maximum(wsum, 1e-30), nearest)
    return np.where(depth < 1.0, out, 1.0)
