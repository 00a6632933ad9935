"""The clouds' sky dome: the talk's "Project clouds onto sky dome", in numpy (the twin of
shaders_glsl/cloud_dome_frag.glsl and of the dome functions of clouds_lib.glsl).

The clouds are marched once per dome texel from the camera region's origin (0, 0, camera altitude)
instead of once per pixel; the sky pass looks the dome up by view direction. Parameterisation: the
hemispherical octahedral map of the upper hemisphere (z >= 0) onto the square [-1, 1]^2:
    p = d / (|d_x| + |d_y| + d_z),   e = (p_x + p_y, p_x - p_y)          (encode)
    p = ((e_x + e_y) / 2, (e_x - e_y) / 2),  z = 1 - |p_x| - |p_y|,  d = p / |p|   (decode)
The zenith is the square's centre, the horizon its border, so the horizon (where clouds crowd by
perspective) gets the square's whole perimeter. Texel (i, j), column i along e_x and row j along
e_y (row 0 at the bottom, as a framebuffer reads back), has its centre at
e = ((i + 0.5) / S * 2 - 1, (j + 0.5) / S * 2 - 1): no texel centre lies on the horizon (the lowest
centres are about 1/S radians above it).

Texture: S x S RGBA32F, rgb the clouds' in-scatter (radiance), a their transmittance (1 clear), so
sky_behind * a + rgb is the sky seen through the clouds. `lookup` samples it bilinearly between
texel centres (clamp to edge), directions below the horizon folded onto it (z clamped to 0).
For Cycles and EEVEE the dome is resampled into a full-sphere equirectangular image in Blender's
Environment Texture convention (`to_equirect`; addon/nodes/cloud_dome_nodes.py composites it):
u = -atan2(d.y, d.x) / (2 pi) + 0.5 (the -X axis at the image's edges, +X at its centre),
v = asin(d.z) / pi + 0.5 (the zenith at the top row); `equirect_directions` gives its texel
centres (row 0 at the top), `equirect_lookup` the Linear lookup; below the horizon it is clear
(T = 1). tests/blender/test_cloud_dome_world.py checks the convention in Cycles and EEVEE.
"""
import numpy as np

from . import clouds

__all__ = ("encode", "decode", "dome_directions", "lookup", "march_dome", "row_bands", "equirect_uv",
           "equirect_directions", "equirect_lookup", "to_equirect", "under_deck")


def encode(dirs):
    """(..., 3) directions -> (..., 2) dome coordinates in [-1, 1]^2 (z < 0 folded onto the horizon)."""
    d = np.asarray(dirs, np.float64)
    z = np.maximum(d[..., 2], 0.0)
    norm = np.abs(d[..., 0]) + np.abs(d[..., 1]) + z
    norm = np.where(norm > 0.0, norm, 1.0)
    px, py = d[..., 0] / norm, d[..., 1] / norm
    return np.stack([px + py, px - py], -1)


def decode(e):
    """(..., 2) dome coordinates -> (..., 3) unit directions of the upper hemisphere."""
    e = np.asarray(e, np.float64)
    px = 0.5 * (e[..., 0] + e[..., 1])
    py = 0.5 * (e[..., 0] - e[..., 1])
    pz = np.maximum(1.0 - np.abs(px) - np.abs(py), 0.0)
    p = np.stack([px, py, pz], -1)
    return p / np.linalg.norm(p, axis=-1, keepdims=True)


def dome_directions(size):
    """Unit directions (S, S, 3) of the dome's texel centres, [row j, column i], row 0 at the bottom."""
    c = (np.arange(size) + 0.5) / size * 2.0 - 1.0
    x, y = np.meshgrid(c, c)
    return decode(np.stack([x, y], -1))


def lookup(dome, dirs):
    """Bilinear lookup of a dome (S, S, C) along directions (..., 3): (..., C)."""
    dome = np.asarray(dome)
    s = dome.shape[0]
    e = encode(dirs)
    f = (e + 1.0) * 0.5 * s - 0.5               # texel centres at integers
    i0 = np.floor(f)
    w = f - i0
    i0 = i0.astype(np.int64)
    out = 0.0
    for dj in (0, 1):
        j = np.clip(i0[..., 1] + dj, 0, s - 1)
        wj = w[..., 1] if dj else 1.0 - w[..., 1]
        for di in (0, 1):
            i = np.clip(i0[..., 0] + di, 0, s - 1)
            wi = w[..., 0] if di else 1.0 - w[..., 0]
            out = out + (wi * wj)[..., None] * dome[j, i].astype(np.float64)
    return out


def row_bands(size, slices):
    """The rows [(first, end), ...] of each of `slices` bands of an S-row dome (the talk's dome
    "split into 64 slices, 1 slice update / frame"): band k is rows size*k//slices .. size*(k+1)//slices."""
    n = max(1, min(int(slices), int(size)))
    return [(size * k // n, size * (k + 1) // n) for k in range(n)]


def march_dome(params, noise, light_dirs, light_colours, sky_above, ground_below, size, camera_altitude, *,
               etms, steps=64, lighting=None):
    """The dome (S, S, 4) by core.clouds.march_clouds in 'etm' mode along dome_directions(size) from
    (0, 0, camera_altitude): rgb in-scatter, a transmittance. What the GLSL dome must reproduce."""
    d = dome_directions(size).reshape(-1, 3)
    o = np.broadcast_to(np.array([0.0, 0.0, float(camera_altitude)]), d.shape)
    rgb, trans = clouds.march_clouds(o, d, params, noise, light_dirs, light_colours, sky_above, ground_below,
                                     lighting=lighting, shadow="etm", etms=etms, steps=steps)
    return np.concatenate([rgb, trans[:, None]], -1).reshape(size, size, 4)


def equirect_uv(dirs):
    """(u, v) in [0, 1] of unit directions (..., 3), Blender's equirectangular convention."""
    d = np.asarray(dirs, float)
    u = -np.arctan2(d[..., 1], d[..., 0]) / (2.0 * np.pi) + 0.5
    v = np.arctan2(d[..., 2], np.hypot(d[..., 0], d[..., 1])) / np.pi + 0.5
    return u, v


def equirect_directions(width, height):
    """Unit directions (H, W, 3) of the texel centres, row 0 at the top (v = 1)."""
    u = (np.arange(width) + 0.5) / width
    v = 1.0 - (np.arange(height) + 0.5) / height
    uu, vv = np.meshgrid(u, v)
    phi = -(uu - 0.5) * 2.0 * np.pi
    el = (vv - 0.5) * np.pi
    return np.stack([np.cos(el) * np.cos(phi), np.cos(el) * np.sin(phi), np.sin(el)], -1)


def equirect_lookup(dome, dirs):
    """Bilinear lookup (..., C) of an equirectangular dome (H, W, C) (row 0 at the top) along unit
    directions, wrapping in azimuth and clamping in elevation, as the Environment Texture's Linear does."""
    dome = np.asarray(dome, float)
    h, w = dome.shape[:2]
    u, v = equirect_uv(dirs)
    x = u * w - 0.5
    y = (1.0 - v) * h - 0.5
    x0 = np.floor(x).astype(int)
    y0 = np.floor(y).astype(int)
    fx, fy = (x - x0)[..., None], (y - y0)[..., None]
    xa, xb = x0 % w, (x0 + 1) % w
    ya, yb = np.clip(y0, 0, h - 1), np.clip(y0 + 1, 0, h - 1)
    top = dome[ya, xa] * (1 - fx) + dome[ya, xb] * fx
    bottom = dome[yb, xa] * (1 - fx) + dome[yb, xb] * fx
    return top * (1 - fy) + bottom * fy


def to_equirect(dome, width, height):
    """The octahedral dome (S, S, 4) (row 0 at the bottom) resampled into the equirectangular image
    (height, width, 4) (row 0 at the top) the world composites; clear below the horizon."""
    d = equirect_directions(width, height)
    out = lookup(dome, d.reshape(-1, 3)).reshape(height, width, -1)
    below = d[..., 2] < 0.0
    out[below] = 0.0
    out[below, 3] = 1.0
    return out


def under_deck(rgba, overcast_amount):
    """The clouds as the sky shows them under the weather's overcast deck: the talk's CIE overcast
    sky takes over as the deck closes, so the clouds' opacity and light fade by (1 - overcast):
    T' = 1 - (1 - T) k, in-scatter' = in-scatter k, k = 1 - overcast (a storm's sky is the overcast
    model; a partly cloudy one, overcast ~0.2, shows its clouds at 80 %). (..., 4)."""
    k = 1.0 - min(max(float(overcast_amount), 0.0), 1.0)
    out = np.array(rgba, dtype=np.float64, copy=True)
    out[..., :3] *= k
    out[..., 3] = 1.0 - (1.0 - out[..., 3]) * k
    return out
