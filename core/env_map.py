"""The dynamic sky environment map: the sky (no disks, as glossy rays see it) prefiltered by GGX
roughness, for the split-sum specular of the engine (the talk's "Sky Cubemap", in an atlas).

Blender's Python gpu module gives Python-made textures one mip level, so the roughness levels are
laid side by side in one RGBA32F 2D atlas (one sampler for the lit shaders instead of a cube map
per level): level k is an octahedral map (core.gbuffer's encoding, the G-buffer's normals) of
LEVEL_SIZES[k]^2 texels at LEVEL_RECTS[k], for GGX roughness LEVEL_ROUGHNESS[k] (alpha =
roughness^2, core.brdf's convention). Level 0 is the sky itself (each texel's mean over four
points, LEVEL0_SUBSAMPLES); the others are the radiance
prefiltered with N = V = R (Karis 2013, "Real Shading in Unreal Engine 4"): GGX-importance-sampled
half vectors from a Hammersley set, weighted by n.l, the sky evaluated directly per sample (it is
an analytic function: no mip chain needed). `prefilter` is the numpy twin of
shaders_glsl/env_map_lib.glsl's env_prefilter; `lookup` of env_radiance (bilinear within a level,
linear between levels).
"""
import math

import numpy as np

from . import colour, gbuffer, sh

__all__ = ("LEVEL_ROUGHNESS", "LEVEL_SIZES", "LEVEL_RECTS", "ATLAS_SIZE", "SAMPLES", "hammersley",
           "texel_directions", "texel_subsample_directions", "texel_solid_angles", "prefilter", "build_atlas", "lookup", "project_sh",
           "sky_intensity")

LEVEL_ROUGHNESS = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0)
LEVEL_SIZES = (128, 64, 32, 32, 16, 16)
LEVEL_RECTS = ((0, 0), (128, 0), (128, 64), (160, 64), (128, 96), (144, 96))   # lower-left texel of each
ATLAS_SIZE = (192, 128)                                                         # width, height
SAMPLES = 96


def hammersley(n):
    """(n, 2) points of the Hammersley set (i / n, radical inverse base 2 of i)."""
    i = np.arange(n, dtype=np.uint32)
    b = i.copy()
    b = ((b << 16) | (b >> 16)) & 0xFFFFFFFF
    b = ((b & 0x55555555) << 1) | ((b & 0xAAAAAAAA) >> 1)
    b = ((b & 0x33333333) << 2) | ((b & 0xCCCCCCCC) >> 2)
    b = ((b & 0x0F0F0F0F) << 4) | ((b & 0xF0F0F0F0) >> 4)
    b = ((b & 0x00FF00FF) << 8) | ((b & 0xFF00FF00) >> 8)
    return np.stack([i / n, (b & 0xFFFFFFFF).astype(np.float64) / 4294967296.0], -1)


def texel_directions(level):
    """Unit directions (S, S, 3) of a level's texel centres (row 0 at the bottom)."""
    s = LEVEL_SIZES[level]
    c = (np.arange(s) + 0.5) / s * 2.0 - 1.0
    x, y = np.meshgrid(c, c)
    return gbuffer.decode_normal(np.stack([x, y], -1).reshape(-1, 2)).reshape(s, s, 3)


# Level 0 is each texel's mean over four rotated-grid points (offsets in texels): a texel that the
# horizon (the octahedron's equator, a diagonal of the texel grid, where the sky steps to the ground)
# crosses through its centre is then half sky and half ground, as its area is, instead of all sky
# (texel centres of an even-sized map lie on that diagonal: point sampling biased the SH projection by
# +1..4 % towards the horizon).
LEVEL0_SUBSAMPLES = ((0.125, 0.375), (0.375, -0.125), (-0.125, -0.375), (-0.375, 0.125))


def texel_subsample_directions(level):
    """Unit directions (S, S, 4, 3) of LEVEL0_SUBSAMPLES in every texel of a level."""
    s = LEVEL_SIZES[level]
    c = (np.arange(s) + 0.5) / s * 2.0 - 1.0
    x, y = np.meshgrid(c, c)
    off = np.asarray(LEVEL0_SUBSAMPLES) * (2.0 / s)
    e = np.stack([x[..., None] + off[:, 0], y[..., None] + off[:, 1]], -1)
    return gbuffer.decode_normal(e.reshape(-1, 2)).reshape(s, s, len(LEVEL0_SUBSAMPLES), 3)


def texel_solid_angles(level):
    """Solid angles (S, S) of a level's texels, summing to 4 pi: the octahedral map (u, v) ->
    p = (u, v, 1 - |u| - |v|) folded, d = p / |p|, has d(omega) = du dv / |p|^3 on every face
    (p . (dp/du x dp/dv) = 1 there), and |p| = 1 / |d|_1; midpoint rule, renormalised."""
    d = texel_directions(level)
    w = np.sum(np.abs(d), axis=-1) ** 3
    return w * (4.0 * math.pi / w.sum())


def project_sh(level0):
    """The radiance SH (9, 3) of the environment from level 0 (S, S, 3) (row 0 at the bottom):
    the sum of texel radiance x solid angle x basis (core.sh's convention), the twin of
    shaders_glsl/env_sh_frag.glsl. The talk's "SH projection of cubemap" for the diffuse sky light:
    what the atlas holds (the sky and the user's ground below the horizon) is what lights."""
    level0 = np.asarray(level0, float)
    s = LEVEL_SIZES[0]
    return sh.sh9_project(texel_directions(0).reshape(-1, 3), level0.reshape(s * s, 3),
                          texel_solid_angles(0).ravel())


def sky_intensity(radiance, order=6):
    """The sky's intensity the atlas is stored relative to: the luminance of its mean radiance over
    the sphere (a 2 order^2-point product quadrature: cheap, smooth in time; only a scale)."""
    d, w = sh.sh9_sphere_quadrature(order)
    mean = np.sum(np.asarray(radiance(d), float) * w[:, None], axis=0) / (4.0 * math.pi)
    return max(float(colour.luminance(mean)), 1e-30)


def _tangent_frame(n):
    up = np.where(np.abs(n[:, 2:3]) < 0.999, np.array([[0.0, 0.0, 1.0]]), np.array([[1.0, 0.0, 0.0]]))
    t = np.cross(up, n)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    return t, np.cross(n, t)


def prefilter(dirs, roughness, radiance, samples=SAMPLES):
    """GGX-prefiltered radiance (N, 3) along dirs (N, 3) for one roughness: sum over Hammersley
    half vectors h of L(l) n.l / sum n.l, l = reflect(-n, h); roughness 0 is radiance(dirs)."""
    dirs = np.asarray(dirs, float)
    if roughness <= 0.0:
        return radiance(dirs)
    a = roughness * roughness
    u = hammersley(samples)
    phi = 2.0 * math.pi * u[:, 0]
    cos_t = np.sqrt((1.0 - u[:, 1]) / (1.0 + (a * a - 1.0) * u[:, 1]))
    sin_t = np.sqrt(1.0 - cos_t * cos_t)
    t, b = _tangent_frame(dirs)
    acc = None
    wsum = np.zeros(len(dirs))
    for k in range(samples):
        h = (t * (sin_t[k] * math.cos(phi[k])) + b * (sin_t[k] * math.sin(phi[k])) + dirs * cos_t[k])
        n_h = np.sum(dirs * h, axis=1)
        l = 2.0 * n_h[:, None] * h - dirs
        n_l = np.sum(dirs * l, axis=1)
        ok = n_l > 0.0
        if ok.any():
            value = np.asarray(radiance(l[ok]), float)
            if acc is None:
                acc = np.zeros((len(dirs), value.shape[-1]))
            acc[ok] += value * n_l[ok, None]
            wsum[ok] += n_l[ok]
    if acc is None:
        return np.zeros((len(dirs), np.asarray(radiance(dirs[:1]), float).shape[-1]))
    return acc / np.maximum(wsum, 1e-12)[:, None]


def build_atlas(radiance, samples=SAMPLES, channels=3):
    """The whole atlas (H, W, channels), row 0 at the bottom, every level prefiltered in numpy
    (radiance: directions (N, 3) -> (N, channels))."""
    w, h = ATLAS_SIZE
    atlas = np.zeros((h, w, channels))
    for k, (x0, y0) in enumerate(LEVEL_RECTS):
        s = LEVEL_SIZES[k]
        if LEVEL_ROUGHNESS[k] <= 0.0:
            d = texel_subsample_directions(k)
            atlas[y0:y0 + s, x0:x0 + s] = np.asarray(radiance(d.reshape(-1, 3))).reshape(s, s, -1, channels).mean(axis=2)
            continue
        d = texel_directions(k).reshape(-1, 3)
        atlas[y0:y0 + s, x0:x0 + s] = prefilter(d, LEVEL_ROUGHNESS[k], radiance, samples).reshape(s, s, channels)
    return atlas


def _level_bilinear(atlas, k, dirs):
    s = LEVEL_SIZES[k]
    x0, y0 = LEVEL_RECTS[k]
    e = gbuffer.encode_normal(dirs)
    p = np.clip((e * 0.5 + 0.5) * s - 0.5, 0.0, s - 1.0)
    i0 = np.minimum(np.floor(p).astype(int), s - 2)
    f = p - i0
    tex = atlas[y0:y0 + s, x0:x0 + s]
    c00 = tex[i0[:, 1], i0[:, 0]]
    c10 = tex[i0[:, 1], i0[:, 0] + 1]
    c01 = tex[i0[:, 1] + 1, i0[:, 0]]
    c11 = tex[i0[:, 1] + 1, i0[:, 0] + 1]
    fx, fy = f[:, :1], f[:, 1:]
    return (c00 * (1 - fx) + c10 * fx) * (1 - fy) + (c01 * (1 - fx) + c11 * fx) * fy


def lookup(atlas, dirs, roughness):
    """The prefiltered radiance along dirs (N, 3) at a roughness in [0, 1] (N,) or scalar: (N, C)
    for an atlas of C channels."""
    dirs = np.asarray(dirs, float)
    r = np.broadcast_to(np.clip(np.asarray(roughness, float), 0.0, 1.0), (len(dirs),))
    f = r * (len(LEVEL_ROUGHNESS) - 1)
    k0 = np.minimum(np.floor(f).astype(int), len(LEVEL_ROUGHNESS) - 2)
    t = (f - k0)[:, None]
    out = np.zeros((len(dirs), np.shape(atlas)[-1]))
    for k in range(len(LEVEL_ROUGHNESS) - 1):
        sel = k0 == k
        if sel.any():
            a = _level_bilinear(atlas, k, dirs[sel])
            b = _level_bilinear(atlas, k + 1, dirs[sel])
            out[sel] = a * (1 - t[sel]) + b * t[sel]
    return out
