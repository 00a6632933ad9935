"""The clouds' small tileable 3D noise texture (the talk: "noise is obtained by sampling a small 3d
texture"), its generator and its loader.

`generate()` builds an N^3 (N = 32) texture with three channels, each periodic over the unit tile
(Perlin lattices of integer period, Worley feature points in a wrapped grid of cells):

  R  Perlin-Worley: Perlin fBm (periods 4, 8, 16; weights 1, 1/2, 1/4) remapped by an inverted
     Worley fBm (cells 4, 8, 16; weights 0.625, 0.25, 0.125), Schneider's "Nubis" construction
     (`remap(perlin, worley - 1, 1, 0, 1)`): billowy blobs with cellular edges; the shape octaves.
  G  inverted Worley fBm, cells 8, 16, 32 (0.625, 0.25, 0.125): cauliflower detail.
  B  Perlin fBm, periods 8, 16 (2/3, 1/3): wispy detail.

Each channel is scaled to [0, 1] by its own min and max. Deterministic: one `numpy.random.default_rng`
(PCG64, fixed seed) draws the gradients and feature points, and the float work is elementwise
+ - * / sqrt min max in float64 only (correctly rounded on every SIMD path: no reductions, no
transcendental functions), cast to float32 at the end, so a regeneration reproduces the shipped
file bit for bit (`tools/make_cloud_noise.py`, tests/core/test_clouds.py).

Storage (`data/cloud_noise.exr`, core.exr's RGB float32): the texture as an array `tex[z, y, x, c]`
is written as the image of N*N rows (row z*N + y, row 0 at the bottom as core.exr stores it) by N
columns (x). Flattened in C order that is x fastest, then y, then z: what a 3D texture upload
(glTexImage3D / gpu.types.GPUTexture((N, N, N))) expects. Texel (x, y, z) covers
uvw in [x/N, (x+1)/N) and its value sits at the texel centre (x + 0.5)/N, as GLSL samplers define.
"""
import os

import numpy as np

__all__ = ("NOISE_SIZE", "NOISE_FILE", "NOISE_SEED", "CloudNoiseError", "generate", "save_cloud_noise",
           "load_cloud_noise", "default_path", "perlin", "worley")

NOISE_SIZE = 32
NOISE_SEED = 20160724        # SIGGRAPH 2016's first day
NOISE_FILE = "cloud_noise.exr"
_DATA = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "data")

# the 12 edge-midpoint gradients of Perlin's improved noise (integers: exact dot products)
_GRADIENTS = np.array([[1, 1, 0], [-1, 1, 0], [1, -1, 0], [-1, -1, 0], [1, 0, 1], [-1, 0, 1], [1, 0, -1],
                       [-1, 0, -1], [0, 1, 1], [0, -1, 1], [0, 1, -1], [0, -1, -1]], np.float64)


class CloudNoiseError(ValueError):
    """The cloud noise file is missing, unreadable or not a cloud noise texture (the message names it)."""


def default_path():
    return os.path.join(_DATA, NOISE_FILE)


def _fade(t):
    return t * t * t * (t * (t * 6.0 - 15.0) + 10.0)


def perlin(points, period, gradient_index):
    """Perlin's improved gradient noise of integer `period` over the unit tile at `points` (..., 3)
    (unit-tile coordinates, any real values: periodic with period 1 on each axis). `gradient_index`
    (period, period, period) ints in 0..11 pick the lattice gradients. Values ~[-1, 1]."""
    p = np.asarray(points, np.float64) * period
    i0 = np.floor(p)
    f = p - i0
    i0 = i0.astype(np.int64)
    u = _fade(f)
    out = np.zeros(p.shape[:-1])
    for dz in (0, 1):
        for dy in (0, 1):
            for dx in (0, 1):
                ix = (i0[..., 0] + dx) % period
                iy = (i0[..., 1] + dy) % period
                iz = (i0[..., 2] + dz) % period
                g = _GRADIENTS[gradient_index[ix, iy, iz]]
                dot = (g[..., 0] * (f[..., 0] - dx) + g[..., 1] * (f[..., 1] - dy)) + g[..., 2] * (f[..., 2] - dz)
                w = ((u[..., 0] if dx else 1.0 - u[..., 0]) * (u[..., 1] if dy else 1.0 - u[..., 1])
                     * (u[..., 2] if dz else 1.0 - u[..., 2]))
                out = out + w * dot
    return out


def worley(points, cells, feature):
    """Distance to the nearest feature point, in cell sizes, clipped to [0, 1] (F1 cellular noise),
    periodic over the unit tile: `cells` per axis, `feature` (cells, cells, cells, 3) the point's
    position inside its cell in [0, 1)."""
    p = np.asarray(points, np.float64) * cells
    c0 = np.floor(p)
    f = p - c0
    c0 = c0.astype(np.int64)
    best = np.full(p.shape[:-1], 8.0)
    for dz in (-1, 0, 1):
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                q = feature[(c0[..., 0] + dx) % cells, (c0[..., 1] + dy) % cells, (c0[..., 2] + dz) % cells]
                ex = (q[..., 0] + dx) - f[..., 0]
                ey = (q[..., 1] + dy) - f[..., 1]
                ez = (q[..., 2] + dz) - f[..., 2]
                best = np.minimum(best, (ex * ex + ey * ey) + ez * ez)
    return np.minimum(np.sqrt(best), 1.0)


class _Tables:
    """All random draws, in a fixed order from one generator."""

    def __init__(self, seed):
        rng = np.random.default_rng(seed)
        self.perlin = {p: rng.integers(0, 12, size=(p, p, p)) for p in (4, 8, 16)}
        self.perlin_detail = {p: rng.integers(0, 12, size=(p, p, p)) for p in (8, 16)}
        self.worley = {c: rng.random((c, c, c, 3)) for c in (4, 8, 16)}
        self.worley_detail = {c: rng.random((c, c, c, 3)) for c in (8, 16, 32)}


def _unit(x):
    lo, hi = x.min(), x.max()          # exact (no rounding): deterministic on every path
    return (x - lo) / (hi - lo)


def channels_at(points, seed=NOISE_SEED):
    """The three unnormalised channel functions at unit-tile `points` (..., 3): (R, G, B) before the
    per-channel [0, 1] scaling. Periodic with period 1 on every axis (the tileability tests)."""
    t = _Tables(seed)
    per = ((perlin(points, 4, t.perlin[4]) + 0.5 * perlin(points, 8, t.perlin[8]))
           + 0.25 * perlin(points, 16, t.perlin[16])) / 1.75
    per01 = np.clip(per * 0.5 + 0.5, 0.0, 1.0)
    wor = ((0.625 * (1.0 - worley(points, 4, t.worley[4])) + 0.25 * (1.0 - worley(points, 8, t.worley[8])))
           + 0.125 * (1.0 - worley(points, 16, t.worley[16])))
    red = np.clip((per01 - (wor - 1.0)) / (1.0 - (wor - 1.0)), 0.0, 1.0)
    green = ((0.625 * (1.0 - worley(points, 8, t.worley_detail[8]))
              + 0.25 * (1.0 - worley(points, 16, t.worley_detail[16])))
             + 0.125 * (1.0 - worley(points, 32, t.worley_detail[32])))
    blue = (2.0 * perlin(points, 8, t.perlin_detail[8]) + perlin(points, 16, t.perlin_detail[16])) / 3.0
    return red, green, blue


def texel_centres(n=NOISE_SIZE):
    """(n, n, n, 3) unit-tile coordinates of the texel centres, indexed [z, y, x] -> (u, v, w)."""
    c = (np.arange(n, dtype=np.float64) + 0.5) / n
    z, y, x = np.meshgrid(c, c, c, indexing="ij")
    return np.stack([x, y, z], -1)


def generate(n=NOISE_SIZE, seed=NOISE_SEED):
    """The texture `tex[z, y, x, c]`, (n, n, n, 3) float32 in [0, 1] (see the module docstring)."""
    r, g, b = channels_at(texel_centres(n), seed)
    return np.stack([_unit(r), _unit(g), _unit(b)], -1).astype(np.float32)


def to_image(tex):
    n = tex.shape[0]
    return np.ascontiguousarray(tex.reshape(n * n, n, 3))


def save_cloud_noise(tex, path=None):
    from . import exr
    exr.write_rgb(path or default_path(), to_image(tex))


def load_cloud_noise(path=None):
    """The shipped (or given) noise texture as `tex[z, y, x, c]` float32 (N, N, N, 3).

    Raises CloudNoiseError naming the file when it is missing, unreadable, of the wrong shape or
    holds non-finite values or values outside [0, 1]."""
    from . import exr
    path = str(path or default_path())
    if not os.path.isfile(path):
        raise CloudNoiseError(f"{path}: the cloud noise texture is missing (regenerate it with "
                              f"tools/make_cloud_noise.py)")
    try:
        image = exr.read_rgb(path)
    except ValueError as exc:
        raise CloudNoiseError(f"{path}: the cloud noise texture is damaged ({exc})") from None
    h, w = image.shape[:2]
    if w < 2 or h != w * w:
        raise CloudNoiseError(f"{path}: not a cloud noise texture (expected N*N rows of N texels, got "
                              f"{w}x{h})")
    if not np.all(np.isfinite(image)) or image.min() < 0.0 or image.max() > 1.0:
        raise CloudNoiseError(f"{path}: the cloud noise texture holds values outside [0, 1]")
    return np.ascontiguousarray(image.reshape(w, w, w, 3))
