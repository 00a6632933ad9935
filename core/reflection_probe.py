"""The talk's time-of-day reflection probes: local cubemaps split into sky mask, local lighting and
"sun and sky", packed into 5 channels, recombined with the current frame's sky.

"Rendering Techniques of Final Fantasy XV" (SIGGRAPH 2016), slides "Specular Reflection": a local
cubemap probe stores three components.

1. The sky mask M (float, 0 or 1): where the reflection sees the sky. At run time the shader falls
   back to the dynamic sky there, so reflections show the moving clouds.
2. L, the static LOCAL lighting, baked with the Sun, the skylight, fog and atmosphere all OFF; used
   as-is at run time (with the usual roughness-based lookup into the prefiltered mips).
3. S_n, "sun and sky": baked with all lights ON, the local lighting L subtracted, then the sky
   colour (the constant term of the sky's SH) divided out before saving; at run time the current
   frame's sky colour D_r is multiplied back in, so the probe follows the time of day.

Reflection = (S_n D_r + L)(1 - M) + K_r M, K_r the dynamic sky seen along the reflection vector.
Stored naively that is 7 channels (S_n RGB, L RGB, M). The talk's key idea: assume S_n and L have
roughly the same colour, and keep ONE colour (the "key", the brighter of the two by luminance) plus
one ratio channel R':

* S = 0 and L = 0: key = (0, 0, 0), R' = 0;
* lum(S) >= lum(L): key = S, R' = lum(L) / lum(S), in [0, 1];
* otherwise:        key = L, R' = 2 - lum(S) / lum(L), in [1, 2].

Decoding: R' in [0, 1] -> the key is S and L = R' key; R' in [1, 2] -> the key is L and
S = (2 - R') key. At R' = 1 both branches give S = L = key, so the code is continuous across the
switch. Texel = key RGB + R' + M: 5 channels instead of 7.

Properties (tested in tests/core/test_reflection_probe.py): exact when S and L have the same
chromaticity (proportional) and in the pure limits (outdoor L = 0, indoor S = 0, both 0); the
luminances of both components are always preserved, only the dimmer component's chromaticity is
replaced by the key's. "Luminance" here is Rec.709 / sRGB linear luminance
Y = 0.2126 R + 0.7152 G + 0.0722 B (the project's scene-linear Rec.709 space; the talk does not say
which weights). Inputs are non-negative scene-linear radiance; the ratio is clipped to [0, 2].

Also here: the parallax-corrected (box-projected) lookup of a local cubemap (Lagarde & Zanuttini
2012, "Local image-based lighting with parallax-corrected cubemaps", SIGGRAPH 2012 talk / GPU Pro 4),
a linear box fade weight for blending probes, and the cube-map texel directions and exact texel
solid angles (OpenGL / Blender GPU face order +X, -X, +Y, -Y, +Z, -Z) that a bake or a prefilter
integrates over. Pure numpy, vectorised over any leading shape (..., 3).
"""

import numpy as np

from . import colour

__all__ = [
    "LUMA_REC709", "RATIO_MAX",
    "luminance", "encode", "decode", "recombine", "reference_reflection", "split_bake",
    "box_projected_direction", "box_fade_weight", "influence_weight",
    "CUBE_FACES", "cubemap_directions", "cubemap_texel_solid_angles",
    "engine_atlas", "engine_probe_radiance", "engine_reflection", "pack_engine_buffer", "engine_texture",
]

LUMA_REC709 = colour.REC709_LUMINANCE   # Rec.709 / sRGB linear luminance weights (core.colour)
RATIO_MAX = 2.0                                    # R' in [0, 1]: key is S; [1, 2]: key is L

CUBE_FACES = ("+X", "-X", "+Y", "-Y", "+Z", "-Z")  # OpenGL / Blender GPU cube face (layer) order


def _rgb(a):
    a = np.asarray(a, dtype=float)
    if a.shape[-1:] != (3,):
        raise ValueError(f"expected an RGB array of shape (..., 3), got {a.shape}")
    return a


def luminance(rgb):
    """Rec.709 luminance 0.2126 R + 0.7152 G + 0.0722 B of linear RGB (..., 3) -> (...).

    The talk compares S and L "by luminance" without naming the weights; Rec.709 matches the
    project's scene-linear Rec.709 colour space."""
    rgb = _rgb(rgb)
    return rgb[..., 0] * LUMA_REC709[0] + rgb[..., 1] * LUMA_REC709[1] + rgb[..., 2] * LUMA_REC709[2]


def encode(sun_sky_rgb, local_rgb, sky_mask):
    """Pack one probe texel (talk, "Specular Reflection": the 7 -> 5 channel compression).

    sun_sky_rgb: S_n (..., 3), the "sun and sky" component already divided by the bake-time sky
    colour (see :func:`split_bake`); local_rgb: L (..., 3), the static local lighting; sky_mask:
    M (...), 1 where the reflection sees the sky. Returns (key_rgb (..., 3), ratio (...) in
    [0, 2], mask (...)): key = the brighter (by :func:`luminance`) of S and L, ratio
    R' = lum(L)/lum(S) in [0, 1] when the key is S, 2 - lum(S)/lum(L) in [1, 2] when it is L,
    and key = 0, R' = 0 where both are 0 (no division, no NaN). Ties lum(S) = lum(L) pick S with
    R' = 1 (where both decodings agree). The mask is passed through as float, clipped to [0, 1] and
    broadcast to the texels' shape. Inputs are expected >= 0 (negative luminances count as 0)."""
    s = _rgb(sun_sky_rgb)
    l = _rgb(local_rgb)
    s, l = np.broadcast_arrays(s, l)
    ls = np.maximum(luminance(s), 0.0)
    ll = np.maximum(luminance(l), 0.0)
    s_is_key = ls >= ll
    key = np.where(s_is_key[..., None], s, l)
    with np.errstate(divide="ignore", invalid="ignore"):
        r_s = np.where(ls > 0.0, ll / np.where(ls > 0.0, ls, 1.0), 0.0)
        r_l = 2.0 - np.where(ll > 0.0, ls / np.where(ll > 0.0, ll, 1.0), 0.0)
    both_zero = (ls <= 0.0) & (ll <= 0.0)
    ratio = np.where(s_is_key, r_s, r_l)
    ratio = np.where(both_zero, 0.0, np.clip(ratio, 0.0, RATIO_MAX))
    key = np.where(both_zero[..., None], 0.0, key)
    mask = np.broadcast_to(np.clip(np.asarray(sky_mask, dtype=float), 0.0, 1.0), ratio.shape).copy()
    return key, ratio, mask


def decode(key_rgb, ratio):
    """Unpack (key, R') into (S_n approx, L approx), each (..., 3) (talk, "Specular Reflection").

    R' in [0, 1]: the key is S, so S = key, L = R' key. R' in (1, 2]: the key is L, so L = key,
    S = (2 - R') key. Exact when S and L were proportional and in the pure limits (either zero);
    the luminance of both is always what encode saw."""
    key = _rgb(key_rgb)
    r = np.asarray(ratio, dtype=float)
    s_is_key = (r <= 1.0)[..., None]
    rk = np.where(s_is_key, r[..., None], RATIO_MAX - r[..., None]) * key
    sun_sky = np.where(s_is_key, key, rk)
    local = np.where(s_is_key, rk, key)
    return sun_sky, local


def reference_reflection(sun_sky_rgb, local_rgb, sky_mask, sky_colour_rgb, sky_radiance_rgb):
    """The uncompressed 7-channel reflection (S_n D_r + L)(1 - M) + K_r M (talk, "Specular
    Reflection"), the target :func:`recombine` approximates."""
    m = np.asarray(sky_mask, dtype=float)[..., None]
    return ((_rgb(sun_sky_rgb) * _rgb(sky_colour_rgb) + _rgb(local_rgb)) * (1.0 - m)
            + _rgb(sky_radiance_rgb) * m)


def recombine(key_rgb, ratio, mask, sky_colour_rgb, sky_radiance_rgb):
    """Run-time reflection from a 5-channel texel: (S D_r + L)(1 - M) + K_r M (talk, "Specular
    Reflection"), with S, L from :func:`decode`.

    sky_colour_rgb: D_r, the current frame's sky colour (constant SH term), (3,) or per texel;
    sky_radiance_rgb: K_r, the dynamic sky (moving clouds) along the reflection vector, per texel
    (..., 3) or broadcastable; mask: M (...). Returns radiance (..., 3)."""
    s, l = decode(key_rgb, ratio)
    return reference_reflection(s, l, mask, sky_colour_rgb, sky_radiance_rgb)


def split_bake(all_lights_rgb, local_only_rgb, sky_colour_at_bake_rgb, sky_mask):
    """The 3rd component from the two bake passes (talk, "Specular Reflection", "sun and sky"):
    S_n = (all - local) / D_bake.

    all_lights_rgb: the probe baked with every light on (Sun, skylight, fog, atmosphere);
    local_only_rgb: the same probe with them off (= L); sky_colour_at_bake_rgb: D_bake, the sky
    colour (constant SH term) of the bake, (3,) or per texel. Choices made here: all - local is
    clamped at >= 0 (noise or different sampling in the two passes must not give negative light);
    a sky-colour channel <= 0 gives S_n = 0 in that channel (nothing to divide out; it could not
    be lit back anyway); texels with sky_mask >= 0.5 (the reflection sees the sky, so run time
    uses K_r there and ignores S_n) get S_n = 0 so the sky radiance does not end up in the key or
    bleed into prefiltered mips. sky_mask may be None (no masking). Returns S_n (..., 3)."""
    diff = np.maximum(_rgb(all_lights_rgb) - _rgb(local_only_rgb), 0.0)
    d = _rgb(sky_colour_at_bake_rgb)
    diff, d = np.broadcast_arrays(diff, d)
    ok = d > 0.0
    sn = np.where(ok, diff / np.where(ok, d, 1.0), 0.0)
    if sky_mask is not None:
        sky = np.asarray(sky_mask, dtype=float) >= 0.5
        sn = np.where(sky[..., None], 0.0, sn)
    return sn


def box_projected_direction(position, reflection_dir, box_min, box_max, probe_centre):
    """Parallax-corrected cubemap lookup direction (Lagarde & Zanuttini 2012, "Local image-based
    lighting with parallax-corrected cubemaps"): intersect position + t reflection_dir (t > 0) with
    the axis-aligned box [box_min, box_max] from inside, and return the unit vector from
    probe_centre to the hit point. All arguments (..., 3) or broadcastable (the box and centre
    usually (3,)). The position must be inside (or on) the box; reflection_dir need not be unit
    length but must be non-zero. If the hit point coincides with probe_centre the (normalised)
    reflection direction is returned."""
    p = _rgb(position)
    d = _rgb(reflection_dir)
    bmin, bmax, c = _rgb(box_min), _rgb(box_max), _rgb(probe_centre)
    with np.errstate(divide="ignore", invalid="ignore"):
        plane = np.where(d > 0.0, bmax, bmin)
        t_axis = np.where(d != 0.0, (plane - p) / np.where(d != 0.0, d, 1.0), np.inf)
    t = np.min(t_axis, axis=-1, keepdims=True)
    hit = p + t * d
    v = hit - c
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    dn = d / np.linalg.norm(d, axis=-1, keepdims=True)
    v, n, dn = np.broadcast_arrays(v, n, dn)
    return np.where(n > 0.0, v / np.where(n > 0.0, n, 1.0), dn)


def box_fade_weight(position, box_min, box_max, fade):
    """Probe blend weight in [0, 1]: 1 inside the box shrunk by `fade` on every side, falling
    linearly to 0 at the box faces, 0 outside. fade: scalar or per axis (3,) (or broadcastable);
    an axis with fade <= 0 is a hard edge (1 strictly inside, 0 on the face or outside). With a
    fade larger than half the box the weight never reaches 1. Returns (...)."""
    p = _rgb(position)
    dist = np.minimum(p - _rgb(box_min), _rgb(box_max) - p)          # per-axis distance to a face
    f = np.broadcast_to(np.asarray(fade, dtype=float), dist.shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        w_axis = np.where(f > 0.0, dist / np.where(f > 0.0, f, 1.0), np.where(dist > 0.0, 1.0, 0.0))
    return np.min(np.clip(w_axis, 0.0, 1.0), axis=-1)


def influence_weight(position, box_min, box_max, fade):
    """The engine's probe blend weight in [0, 1]: 1 inside the box and on its faces, falling
    linearly to 0 at `fade` (scalar, >= 0) OUTSIDE it, by the Euclidean distance to the box. The
    box is the room (the parallax proxy), so the room's own floor, walls and ceiling, which lie on
    its faces, get the whole probe; the fade reaches past them into the neighbours (where a smaller
    box, which comes first in the blend, keeps its own). fade <= 0: a hard edge (1 on the box,
    0 off it). Returns (...)."""
    p = _rgb(position)
    outside = np.maximum(np.maximum(_rgb(box_min) - p, p - _rgb(box_max)), 0.0)
    dist = np.linalg.norm(outside, axis=-1)
    f = float(fade)
    if f <= 0.0:
        return np.where(dist > 0.0, 0.0, 1.0)
    return np.clip(1.0 - dist / f, 0.0, 1.0)


def _face_coords(size):
    """Texel-centre face coordinates in [-1, 1]: sc (column index i), tc (row index j)."""
    u = (np.arange(size) + 0.5) / size * 2.0 - 1.0
    tc, sc = np.meshgrid(u, u, indexing="ij")                     # [j, i]: row j <-> t, column i <-> s
    return sc, tc


def cubemap_directions(size):
    """(6, size, size, 3) unit directions of the cube-map texel centres, faces in OpenGL / Blender
    GPU order +X, -X, +Y, -Y, +Z, -Z, indexed [face, row j, column i] with s = (i + 0.5)/size,
    t = (j + 0.5)/size as in the OpenGL cube-map face selection table (OpenGL 4.6 spec, table 8.19:
    +X: sc = -z, tc = -y; -X: sc = z, tc = -y; +Y: sc = x, tc = z; -Y: sc = x, tc = -z;
    +Z: sc = x, tc = -y; -Z: sc = -x, tc = -y; s = (sc/|ma| + 1)/2, t = (tc/|ma| + 1)/2), so row 0
    is the t = 0 row that glTexImage2D / GPUTexture uploads first. Directions are in the cube
    map's own lookup space (the vector a samplerCube is sampled with)."""
    sc, tc = _face_coords(int(size))
    one = np.ones_like(sc)
    faces = [
        (one, -tc, -sc),    # +X
        (-one, -tc, sc),    # -X
        (sc, one, tc),      # +Y
        (sc, -one, -tc),    # -Y
        (sc, -tc, one),     # +Z
        (-sc, -tc, -one),   # -Z
    ]
    v = np.stack([np.stack(f, axis=-1) for f in faces], axis=0)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _area_element(x, y):
    return np.arctan2(x * y, np.sqrt(x * x + y * y + 1.0))


def cubemap_texel_solid_angles(size):
    """(6, size, size) exact solid angles of the cube-map texels (sum 4 pi): a texel spanning
    [x0, x1] x [y0, y1] on the face plane at distance 1 subtends
    A(x0, y0) - A(x0, y1) - A(x1, y0) + A(x1, y1), A(x, y) = atan2(x y, sqrt(x^2 + y^2 + 1))
    (the integral of dx dy / (1 + x^2 + y^2)^(3/2); e.g. Driscoll's "Cubemap texel solid angle",
    as in AMD CubeMapGen). Identical on every face; the same [face, row, column] layout as
    :func:`cubemap_directions`."""
    size = int(size)
    e = np.arange(size + 1) / size * 2.0 - 1.0
    y0, x0 = np.meshgrid(e[:-1], e[:-1], indexing="ij")
    y1, x1 = np.meshgrid(e[1:], e[1:], indexing="ij")
    w = _area_element(x0, y0) - _area_element(x0, y1) - _area_element(x1, y0) + _area_element(x1, y1)
    return np.broadcast_to(w, (6, size, size)).copy()


# ----------------------------------------------------------------------------------------------
# equirectangular panoramas (what the Cycles bake renders), resampled onto the cube map
# ----------------------------------------------------------------------------------------------

def equirect_directions(width, height):
    """World directions (H, W, 3) of an equirectangular panorama's pixel centres, row 0 at the top:
    row i has elevation 90 - 180 (i + 0.5) / H degrees, column j azimuth 360 ((j + 0.5) / W - 0.5)
    degrees clockwise from north (+Y), so the centre column looks north (a Blender panoramic camera
    at rotation (90 deg, 0, 0); the convention of tools/sky_render.panorama_directions)."""
    el = np.radians(90.0 - 180.0 * (np.arange(height) + 0.5) / height)[:, None]
    az = np.radians(360.0 * ((np.arange(width) + 0.5) / width - 0.5))[None, :]
    return np.stack(np.broadcast_arrays(np.sin(az) * np.cos(el), np.cos(az) * np.cos(el), np.sin(el)), -1)


def sample_equirect(image, directions):
    """Bilinear lookup of an equirect_directions panorama (H, W, C) along directions (..., 3):
    wraps in azimuth, clamps at the poles."""
    img = np.asarray(image, float)
    h, w = img.shape[:2]
    d = np.asarray(directions, float)
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    az = np.degrees(np.arctan2(d[..., 0], d[..., 1]))
    el = np.degrees(np.arcsin(np.clip(d[..., 2], -1.0, 1.0)))
    x = (az / 360.0 + 0.5) * w - 0.5
    y = np.clip((90.0 - el) / 180.0 * h - 0.5, 0.0, h - 1.0)
    x0 = np.floor(x).astype(int)
    y0 = np.minimum(np.floor(y).astype(int), h - 2)
    fx, fy = (x - x0)[..., None], (y - y0)[..., None]
    x0w, x1w = x0 % w, (x0 + 1) % w
    top = img[y0, x0w] * (1 - fx) + img[y0, x1w] * fx
    bot = img[y0 + 1, x0w] * (1 - fx) + img[y0 + 1, x1w] * fx
    return top * (1 - fy) + bot * fy


def sample_cubemap(cube, directions):
    """Bilinear lookup (within a face, clamped at its edges) of a cube map (6, S, S, C) laid out as
    :func:`cubemap_directions`, along directions (..., 3); the OpenGL face selection by the major
    axis. Returns (..., C)."""
    cube = np.asarray(cube, float)
    size = cube.shape[1]
    d = np.asarray(directions, float)
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    ax, ay, az = np.abs(x), np.abs(y), np.abs(z)
    face = np.where((ax >= ay) & (ax >= az), np.where(x >= 0, 0, 1),
                    np.where(ay >= az, np.where(y >= 0, 2, 3), np.where(z >= 0, 4, 5)))
    ma = np.where(face < 2, ax, np.where(face < 4, ay, az))
    sc = np.select([face == 0, face == 1, face == 2, face == 3, face == 4], [-z, z, x, x, x], -x)
    tc = np.select([face == 0, face == 1, face == 2, face == 3, face == 4], [-y, -y, z, -z, -y], -y)
    s = (sc / ma + 1.0) * 0.5 * size - 0.5
    t = (tc / ma + 1.0) * 0.5 * size - 0.5
    s = np.clip(s, 0.0, size - 1.0)
    t = np.clip(t, 0.0, size - 1.0)
    i0 = np.minimum(np.floor(s).astype(int), size - 2)
    j0 = np.minimum(np.floor(t).astype(int), size - 2)
    fs, ft = (s - i0)[..., None], (t - j0)[..., None]
    c00, c01 = cube[face, j0, i0], cube[face, j0, i0 + 1]
    c10, c11 = cube[face, j0 + 1, i0], cube[face, j0 + 1, i0 + 1]
    return (c00 * (1 - fs) + c01 * fs) * (1 - ft) + (c10 * (1 - fs) + c11 * fs) * ft


# ----------------------------------------------------------------------------------------------
# the engine's form: the probe prefiltered by roughness into core.env_map's octahedral atlas
# layout, relit and blended per pixel (twin of shaders_glsl/reflection_probe_lib.glsl)
# ----------------------------------------------------------------------------------------------

ENGINE_ATLAS_SIZE = (192, 256)       # width, height of one probe: env_map's atlas twice, stacked
ENGINE_MASK_ROW = 128                # rows [0, 128): key RGB + ratio R'; rows [128, 256): the mask in R
ENGINE_HEADER_VEC4 = 2               # header rows before the probes': (count), (sky colour D_r)
ENGINE_PROBE_VEC4 = 3                # per probe: (box min, fade), (box max, atlas row), (capture centre)
MAX_ENGINE_PROBES = 16               # 16 x 256 rows: a 192 x 4096 texture


def engine_atlas(key_rgb, ratio, mask, samples=None):
    """One baked probe (the cache's cube maps: key (6, S, S, 3), ratio and mask (6, S, S)) as the
    engine samples it: (256, 192, 4), row 0 at the bottom. The three components are decoded and
    made premultiplied, A = S_n (1 - M) and B = L (1 - M) (what the reflection shows of the
    surfaces) and M, then GGX-prefiltered by roughness exactly as the sky environment is
    (core.env_map.build_atlas: octahedral levels for roughness 0 .. 1, N = V = R), then packed
    again per texel with :func:`encode` (the talk's 5 channels: key + R' in the upper part's RGBA,
    M in the lower part's R). A prefiltered texel mixes surfaces and sky, so the run time adds the
    sky as K_r M (see :func:`engine_probe_radiance`) instead of the binary mix of :func:`recombine`."""
    from . import env_map
    s_n, local = decode(key_rgb, ratio)
    m = np.clip(np.asarray(mask, float), 0.0, 1.0)[..., None]
    cube = np.concatenate([s_n * (1.0 - m), local * (1.0 - m), m], -1)
    at = env_map.build_atlas(lambda d: sample_cubemap(cube, d), samples or env_map.SAMPLES, channels=7)
    k, r, mm = encode(np.maximum(at[..., 0:3], 0.0), np.maximum(at[..., 3:6], 0.0), at[..., 6])
    w, h = ENGINE_ATLAS_SIZE
    out = np.zeros((h, w, 4))
    out[:ENGINE_MASK_ROW, :, :3] = k
    out[:ENGINE_MASK_ROW, :, 3] = r
    out[ENGINE_MASK_ROW:, :, 0] = mm
    return out


def engine_probe_radiance(atlas, dirs, roughness, sky_colour_rgb, sky_radiance_rgb):
    """A probe's reflection along lookup directions dirs (N, 3) (already box-projected) at a GGX
    roughness: A D_r + B + K_r M from the atlas of :func:`engine_atlas` (bilinear within a level,
    linear between levels, then decoded: the GPU filters the packed texels too). sky_colour_rgb:
    D_r (3,); sky_radiance_rgb: K_r (N, 3), the live sky along the reflection (not box-projected:
    the sky is at infinity). Returns (N, 3)."""
    from . import env_map
    atlas = np.asarray(atlas, float)
    kr = env_map.lookup(atlas[:ENGINE_MASK_ROW], dirs, roughness)
    m = env_map.lookup(atlas[ENGINE_MASK_ROW:], dirs, roughness)[:, 0]
    a, b = decode(kr[:, :3], kr[:, 3])
    return a * _rgb(sky_colour_rgb) + b + np.asarray(sky_radiance_rgb, float) * m[:, None]


def engine_reflection(probes, positions, reflections, roughness, sky_colour_rgb, sky_radiance_rgb, fallback_rgb):
    """The reflection at surface points (N, 3) along reflection directions (N, 3): the probes in
    priority order (a list of dicts with atlas, box_min, box_max, fade, centre: the capture point),
    each weighted by :func:`influence_weight` of what the probes before it left, over the fallback
    (N, 3) (the sky, occluded by the probe grids: shading_lib's world_reflection) for the rest;
    the talk's blend of local probes. Twin of reflection_probe_lib.glsl's reflection_probes."""
    p = _rgb(positions)
    r = _rgb(reflections)
    left = np.ones(len(p))
    acc = np.zeros((len(p), 3))
    for probe in probes:
        lo, hi = _rgb(probe["box_min"]), _rgb(probe["box_max"])
        w = influence_weight(p, lo, hi, float(np.max(np.asarray(probe["fade"], float)))) * left
        sel = w > 0.0
        if not sel.any():
            continue
        # a point in the fade band outside the box looks up from the nearest point of the box
        d = box_projected_direction(np.clip(p[sel], lo, hi), r[sel], lo, hi, probe["centre"])
        rough = np.broadcast_to(np.asarray(roughness, float), (len(p),))[sel]
        acc[sel] += w[sel, None] * engine_probe_radiance(probe["atlas"], d, rough, sky_colour_rgb,
                                                         np.asarray(sky_radiance_rgb, float)[sel])
        left = left - w
    return acc + left[:, None] * _rgb(fallback_rgb)


def pack_engine_buffer(probes, sky_colour_rgb):
    """The header of the engine's probe texture (vec4 rows, float32; reflection_probe_lib.glsl's
    refl_row): row 0 the probe count, row 1 D_r, then per probe (box min, fade), (box max, first
    atlas row), (capture centre, 0); probe i's atlas is texture rows 1 + 256 i .. 256 (i + 1)."""
    probes = list(probes)[:MAX_ENGINE_PROBES]
    rows = np.zeros((ENGINE_HEADER_VEC4 + ENGINE_PROBE_VEC4 * max(len(probes), 1), 4), np.float32)
    rows[0, 0] = len(probes)
    rows[1, :3] = _rgb(sky_colour_rgb)
    for i, pr in enumerate(probes):
        o = ENGINE_HEADER_VEC4 + ENGINE_PROBE_VEC4 * i
        fade = float(np.max(np.asarray(pr["fade"], float)))
        rows[o] = (*_rgb(pr["box_min"]), fade)
        rows[o + 1] = (*_rgb(pr["box_max"]), 1 + ENGINE_ATLAS_SIZE[1] * i)
        rows[o + 2, :3] = _rgb(pr["centre"])
    return rows


def engine_texture(probes, sky_colour_rgb):
    """The one texture the lit shaders read the probes from, `refl_atlas` (1 + 256 N, 192, 4), row 0
    at the bottom: row 0 the header of :func:`pack_engine_buffer` (texel k = its row k; a texture
    and not a storage buffer because the lit shaders already use the 8 storage blocks OpenGL
    guarantees), then each probe's :func:`engine_atlas`."""
    probes = list(probes)[:MAX_ENGINE_PROBES]
    rows = pack_engine_buffer(probes, sky_colour_rgb)
    w, h = ENGINE_ATLAS_SIZE
    out = np.zeros((1 + h * len(probes), w, 4), np.float32)
    out[0, :len(rows)] = rows
    for i, pr in enumerate(probes):
        out[1 + h * i:1 + h * (i + 1)] = pr["atlas"]
    return out
