"""Screen-space reflections: the numpy twin of shaders_glsl/ssr_lib.glsl.

The talk ("Rendering Techniques of Final Fantasy XV", SIGGRAPH 2016, "Specular Reflection"):
"Screenspace reflection [Wronski 2014, Valient 2014] - classic ray march - roughness-based
bilateral blur (half-res) & upsample". Here:

* Ray direction (`ray_direction`). A mirror reflects v about n. A rough surface reflects v about a
  microfacet normal drawn from GGX's distribution of visible normals (Heitz 2018, "Sampling the
  GGX Distribution of Visible Normals", JCGT 7(4)), alpha = brdf_alpha(roughness) as in
  brdf_lib; one ray per pixel per frame (`noise`: interleaved gradient noise (Jimenez 2014)
  rotated by the golden ratio each frame), so the TAA's running mean integrates the lobe. A sample
  below the surface falls back to the mirror direction.
* The march (`march`): the classic linear march, in window space. The view-space segment from the
  surface point along the ray (`max_distance` long) is clipped in homogeneous clip space to the
  near and far planes (h = z + w >= 0, w - z >= 0), projected, and clipped to the screen; window x,
  y and depth are all affine along a projected line (perspective and orthographic alike), so
  stepping the projected segment uniformly gives the ray's exact depth at every step. Steps:
  one per pixel of the segment's longest axis, at most `steps`, offset by `jitter` in [0, 1) of a
  step; samples within one pixel of the start are skipped (self-intersection). A step hits when
  the ray is behind the depth buffer (window depth greater, the buffer not sky) by less than a
  thickness (metres of view distance): the ray's own depth change over the step plus
  `thickness` times the surface's view distance. Then `refine` bisection steps between the last
  miss and the hit. Depth is fetched at the texel under the sample (no filtering).
* Weights (`edge_fade`, `roughness_fade`): hits within `EDGE` of the screen border fade out
  (smoothstep), surfaces above ROUGH_FADE[1] take the world's reflection only.
* The roughness-aware bilateral filter (`resolve`): each pixel averages the traced samples of
  RESOLVE_TAPS around it within a radius proportional to the GGX lobe's footprint at the hit
  (alpha x hit distance, in pixels), weighted by depth and normal similarity; rgb is
  the weight-and-hit-weighted mean, the alpha the mean hit weight, so mix(world, rgb, alpha) is the
  mean of the neighbours' mix(world, L, a).

Conventions: window coordinates with the origin at the bottom-left, uv = (pixel + 0.5) / size,
window depth in [0, 1] (ndc z / 2 + 1/2), matrices OpenGL (column vectors), view space looking
down -z. Arrays broadcast over leading axes; float64 unless stated.
"""
import numpy as np

from .brdf import tangent_frame

__all__ = ("MIN_ROUGHNESS", "EDGE", "ROUGH_FADE", "RESOLVE_TAPS", "alpha_of", "tangent_frame", "sample_vndf",
           "ray_direction", "noise", "linear_distance", "march", "edge_fade", "roughness_fade", "footprint_px",
           "resolve")

MIN_ROUGHNESS = 0.02           # brdf_lib BRDF_MIN_ROUGHNESS
EDGE = 0.05                    # fraction of the screen over which hits fade at the border
ROUGH_FADE = (0.45, 0.65)      # roughness over which SSR hands over to the world reflection
MAX_RADIUS_PX = 6.0            # the resolve filter's largest radius
# the resolve filter's taps: a 5 x 5 grid in units of the radius / 2
RESOLVE_TAPS = tuple((i, j) for j in range(-2, 3) for i in range(-2, 3))


def _dot(a, b):
    return np.sum(a * b, axis=-1)


def _normalize(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _smoothstep(e0, e1, x):
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def alpha_of(roughness):
    """GGX alpha of a roughness, as brdf_lib's brdf_alpha (clamped at MIN_ROUGHNESS)."""
    r = np.clip(np.asarray(roughness, np.float64), MIN_ROUGHNESS, 1.0)
    return r * r


def sample_vndf(v_local, alpha, u1, u2):
    """A GGX visible normal (Heitz 2018, listing 1) for the view direction `v_local` (..., 3) in
    the tangent frame (z = normal), isotropic `alpha`, uniforms u1, u2 in [0, 1)."""
    v = np.asarray(v_local, np.float64)
    alpha = np.asarray(alpha, np.float64)
    vh = _normalize(np.stack([alpha * v[..., 0], alpha * v[..., 1], v[..., 2]], -1))
    lensq = vh[..., 0] ** 2 + vh[..., 1] ** 2
    inv = np.where(lensq > 0.0, 1.0 / np.sqrt(np.maximum(lensq, 1e-300)), 0.0)
    t1 = np.where((lensq > 0.0)[..., None], np.stack([-vh[..., 1] * inv, vh[..., 0] * inv, np.zeros_like(inv)], -1),
                  np.array([1.0, 0.0, 0.0]))
    t2 = np.cross(vh, t1)
    r = np.sqrt(u1)
    phi = 2.0 * np.pi * np.asarray(u2, np.float64)
    p1 = r * np.cos(phi)
    p2 = r * np.sin(phi)
    s = 0.5 * (1.0 + vh[..., 2])
    p2 = (1.0 - s) * np.sqrt(np.maximum(1.0 - p1 * p1, 0.0)) + s * p2
    nh = p1[..., None] * t1 + p2[..., None] * t2 + np.sqrt(np.maximum(1.0 - p1 * p1 - p2 * p2, 0.0))[..., None] * vh
    return _normalize(np.stack([alpha * nh[..., 0], alpha * nh[..., 1], np.maximum(nh[..., 2], 0.0)], -1))


def ray_direction(n, v, roughness, u1, u2):
    """The reflected ray (world, unit) for unit normal n and unit direction to the viewer v:
    v reflected about a GGX visible normal (`sample_vndf`); the mirror direction where that
    reflection falls below the surface (or n.v <= 0)."""
    n = np.asarray(n, np.float64)
    v = np.asarray(v, np.float64)
    mirror = 2.0 * _dot(n, v)[..., None] * n - v
    t, b = tangent_frame(n)
    vl = np.stack([_dot(v, t), _dot(v, b), np.maximum(_dot(v, n), 1e-4)], -1)
    h = sample_vndf(vl, alpha_of(roughness), u1, u2)
    hw = h[..., 0:1] * t + h[..., 1:2] * b + h[..., 2:3] * n
    r = 2.0 * _dot(hw, v)[..., None] * hw - v
    ok = (_dot(r, n) > 1e-4) & (_dot(n, v) > 0.0)
    return _normalize(np.where(ok[..., None], r, mirror))


def noise(px, py, frame, salt=0):
    """The per-pixel, per-frame uniform in [0, 1): interleaved gradient noise (Jimenez 2014) of
    the pixel (shifted by `salt` pixels), plus the frame times an irrational step, mod 1. float32
    arithmetic like the shader's (the two agree to a few ulps, not bit for bit)."""
    f32 = np.float32
    x = np.asarray(px, f32) + f32(salt * 17)
    y = np.asarray(py, f32) + f32(salt * 31)
    ign = np.mod(f32(52.9829189) * np.mod(f32(0.06711056) * x + f32(0.00583715) * y, f32(1.0)), f32(1.0))
    return np.mod(ign + f32(0.61803399) * f32(frame % 1024), f32(1.0)).astype(np.float64)


def linear_distance(depth_window, inv_proj):
    """View distance (-z_view, metres) of window depths (...), for a projection whose view z
    depends on ndc z only (perspective and orthographic, shifted, jittered)."""
    z = 2.0 * np.asarray(depth_window, np.float64) - 1.0
    ip = np.asarray(inv_proj, np.float64)
    return -(ip[2, 2] * z + ip[2, 3]) / (ip[3, 2] * z + ip[3, 3])


def march(depth, origin_view, dir_view, proj, max_distance=50.0, steps=48, refine=4, jitter=0.0,
          thickness=0.02):
    """The classic linear screen-space march (module docstring).

    depth: (H, W) window depths (row 0 at the bottom), origin_view / dir_view (N, 3) view-space
    ray origins and unit directions, proj (4, 4) the view -> clip matrix that drew `depth`,
    jitter (N,) or scalar. Returns (hit (N,) bool, uv (N, 2) of the hit (or of the last
    sample), frac (N,): where along the view segment of max_distance, distance (N,) metres to the
    hit or the last sample)."""
    depth = np.asarray(depth, np.float64)
    h, w = depth.shape
    size = np.array([w, h], np.float64)
    proj = np.asarray(proj, np.float64)
    inv_proj = np.linalg.inv(proj)
    o = np.asarray(origin_view, np.float64)
    d = np.asarray(dir_view, np.float64)
    n = o.shape[0]
    jitter = np.broadcast_to(np.asarray(jitter, np.float64), (n,))
    one = np.ones((n, 1))
    c0 = np.concatenate([o, one], -1) @ proj.T
    c1 = np.concatenate([o + d * max_distance, one], -1) @ proj.T
    t_end = np.ones(n)
    for g0, g1 in ((c0[:, 2] + c0[:, 3], c1[:, 2] + c1[:, 3]), (c0[:, 3] - c0[:, 2], c1[:, 3] - c1[:, 2])):
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(g1 < 0.0, g0 / (g0 - g1), 1.0)
        t_end = np.minimum(t_end, np.clip(t, 0.0, 1.0))
    c1 = c0 + (c1 - c0) * t_end[:, None]
    s0 = c0[:, :3] / c0[:, 3:]
    s1 = c1[:, :3] / np.maximum(c1[:, 3:], 1e-9)
    w0 = np.concatenate([(s0[:, :2] * 0.5 + 0.5) * size, s0[:, 2:] * 0.5 + 0.5], -1)     # pixels, window depth
    w1 = np.concatenate([(s1[:, :2] * 0.5 + 0.5) * size, s1[:, 2:] * 0.5 + 0.5], -1)
    delta = w1 - w0
    # clip to the screen rectangle [0, size]
    f_screen = np.ones(n)
    for k in range(2):
        with np.errstate(divide="ignore", invalid="ignore"):
            f = np.where(delta[:, k] > 0.0, (size[k] - w0[:, k]) / delta[:, k],
                         np.where(delta[:, k] < 0.0, -w0[:, k] / delta[:, k], 1.0))
        f_screen = np.minimum(f_screen, np.clip(f, 0.0, 1.0))
    delta = delta * f_screen[:, None]
    length_px = np.max(np.abs(delta[:, :2]), axis=-1)
    count = np.clip(np.ceil(length_px), 1.0, float(steps))
    surface = linear_distance(w0[:, 2], inv_proj)
    hit = np.zeros(n, bool)
    f_hit = np.ones(n)
    f_prev = np.zeros(n)
    f_last_miss = np.zeros(n)
    lin_prev = surface.copy()

    def behind(f):
        q = w0 + delta * f[:, None]
        ix = np.clip(np.floor(q[:, 0]), 0, w - 1).astype(int)
        iy = np.clip(np.floor(q[:, 1]), 0, h - 1).astype(int)
        scene = depth[iy, ix]
        return q, scene, (q[:, 2] > scene) & (scene < 1.0)

    for i in range(steps):
        active = (~hit) & (i < count)
        if not active.any():
            break
        f = (i + jitter) / count
        q, scene, back = behind(f)
        lin_ray = linear_distance(q[:, 2], inv_proj)
        lin_scene = linear_distance(scene, inv_proj)
        thick = np.abs(lin_ray - lin_prev) + thickness * np.maximum(surface, 0.0)
        near_start = f * length_px < 1.0
        got = active & back & (lin_ray - lin_scene < thick) & ~near_start
        f_hit = np.where(got, f, f_hit)
        f_last_miss = np.where(active & ~got, f, f_last_miss)
        lin_prev = np.where(active, lin_ray, lin_prev)
        hit |= got
        f_prev = np.where(active, f, f_prev)
    lo, hi = f_last_miss.copy(), f_hit.copy()
    for _ in range(refine):
        mid = 0.5 * (lo + hi)
        _, _, back = behind(mid)
        hi = np.where(hit & back, mid, hi)
        lo = np.where(hit & ~back, mid, lo)
    f_final = np.where(hit, hi, f_prev)
    q = w0 + delta * f_final[:, None]
    uv = q[:, :2] / size
    # screen-space fraction -> fraction of the clipped view segment (1 / w is affine on screen)
    fs = f_final * f_screen
    k0, k1 = 1.0 / c0[:, 3], 1.0 / np.maximum(c1[:, 3], 1e-9)
    frac = fs * k1 / ((1.0 - fs) * k0 + fs * k1) * t_end
    return hit, uv, frac, frac * max_distance


def edge_fade(uv):
    """1 inside the screen, fading to 0 over EDGE at each border (smoothstep)."""
    uv = np.asarray(uv, np.float64)
    e = np.minimum(uv, 1.0 - uv).min(axis=-1)
    return _smoothstep(0.0, EDGE, e)


def roughness_fade(roughness):
    """1 for roughness up to ROUGH_FADE[0], 0 from ROUGH_FADE[1] (smoothstep between)."""
    return 1.0 - _smoothstep(ROUGH_FADE[0], ROUGH_FADE[1], np.asarray(roughness, np.float64))


def footprint_px(roughness, hit_distance, view_distance, pixels_per_metre_at_1m, ortho=False):
    """The resolve filter's radius in pixels: alpha x hit distance projected at the surface's
    view distance (orthographic: not divided), clamped to [0, MAX_RADIUS_PX]."""
    a = alpha_of(roughness)
    world = a * np.asarray(hit_distance, np.float64)
    px = world * pixels_per_metre_at_1m / (1.0 if ortho else np.maximum(view_distance, 1e-4))
    return np.clip(px, 0.0, MAX_RADIUS_PX)


def resolve(traced, hit_distance, view_distance, normal, roughness, pixels_per_metre_at_1m, ortho=False):
    """The roughness-aware bilateral filter (module docstring) over whole images, row 0 at the
    bottom: traced (H, W, 4) rgb + hit weight, hit_distance (H, W), view_distance (H, W)
    (>= 1e29 for no surface: 0 there), normal (H, W, 3), roughness (H, W). Returns (H, W, 4)."""
    traced = np.asarray(traced, np.float64)
    h, w = traced.shape[:2]
    radius = footprint_px(roughness, hit_distance, view_distance, pixels_per_metre_at_1m, ortho)
    yy, xx = np.mgrid[0:h, 0:w]
    acc = np.zeros((h, w, 3))
    acc_a = np.zeros((h, w))
    acc_w = np.zeros((h, w))
    for i, j in RESOLVE_TAPS:
        qx = np.clip(np.floor(xx + 0.5 + i * 0.5 * radius).astype(int), 0, w - 1)
        qy = np.clip(np.floor(yy + 0.5 + j * 0.5 * radius).astype(int), 0, h - 1)
        s = traced[qy, qx]
        dz = np.abs(view_distance[qy, qx] - view_distance) / np.maximum(0.05 * view_distance, 1e-3)
        nn = np.maximum(_dot(normal[qy, qx], normal), 0.0)
        wt = np.exp(-0.5 * (i * i + j * j) / 2.0) * np.exp(-dz) * nn ** 8
        wt = np.where(np.isfinite(wt), wt, 0.0)
        acc += (wt * s[..., 3])[..., None] * s[..., :3]
        acc_a += wt * s[..., 3]
        acc_w += wt
    rgb = np.where((acc_a > 0.0)[..., None], acc / np.maximum(acc_a, 1e-30)[..., None], 0.0)
    a = np.where(acc_w > 0.0, acc_a / np.maximum(acc_w, 1e-30), 0.0)
    out = np.concatenate([rgb, a[..., None]], -1)
    return np.where((np.asarray(view_distance) >= 1e29)[..., None], 0.0, out)     # no surface
