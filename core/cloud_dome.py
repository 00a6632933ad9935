"""The clouds' sky dome as the world samples it: a full-sphere equirectangular image in Blender's
Environment Texture convention, so Cycles and EEVEE look it up natively:
u = -atan2(d.y, d.x) / (2 pi) + 0.5 (the -X axis at the image's edges, +X at its centre),
v = asin(d.z) / pi + 0.5 (the zenith at the top row). `equirect_directions` gives the texel
centres' directions (row 0 at the top), `lookup` the Linear (bilinear) lookup. RGB: the clouds'
in-scatter (exposed, like the sky), A: the transmittance along the view. Below the horizon the dome
is clear (T = 1): the layer is above the camera region. (tests/blender/test_cloud_dome_world.py
checks the convention in Cycles and EEVEE.)"""
import numpy as np

__all__ = ("equirect_directions", "equirect_uv", "lookup")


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


def lookup(dome, dirs):
    """Bilinear lookup (..., C) of a dome (H, W, C) (row 0 at the top) along unit directions,
    wrapping in azimuth and clamping in elevation, as the Environment Texture's Linear does."""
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
