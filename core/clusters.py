"""Clustered light culling: screen tiles x logarithmic depth slices, each cluster with its light list.

"Rendering Techniques of Final Fantasy XV" (SIGGRAPH 2016), Local Lights: "Tile/Depth culling -
32 depth slices, logarithmical; each tile has a light list". That is clustered shading (Olsson,
Billeter & Assarsson 2012, "Clustered Deferred and Forward Shading", HPG; the log depth slicing as
in Persson 2015, "Practical Clustered Shading", SIGGRAPH course): the view frustum is cut into
screen tiles of ``tile_px`` x ``tile_px`` pixels and ``slices`` view-depth slices, and each
cluster lists the local lights whose bounding sphere touches it. A deferred (or forward) shader
finds its fragment's cluster with :func:`cluster_index` and loops over that list only.

Conventions
-----------
View space is OpenGL / Blender camera space: the camera looks down -z, +y is up, and the VIEW
DEPTH of a point is d = -z_view (> 0 in front of the camera). ``proj`` is a 4x4 float64 OpenGL
projection (column vectors, p_clip = proj @ p_view, NDC z in [-1, 1]); it may be a perspective
with an off-centre shift (proj[0, 2], proj[1, 2] != 0) or an orthographic one (proj[3, 3] = 1).
Pixels are window coordinates as gl_FragCoord.xy: (0, 0) is the BOTTOM-LEFT corner of the image,
px in [0, width), py in [0, height), pixel centres at half integers, and
px = (x_ndc + 1) / 2 * width, py = (y_ndc + 1) / 2 * height.

Cluster index (the GLSL twin must use exactly this)::

    tiles_x = ceil(width / tile_px)            tiles_y = ceil(height / tile_px)
    tile_x  = clamp(int(floor(px / tile_px)), 0, tiles_x - 1)
    tile_y  = clamp(int(floor(py / tile_px)), 0, tiles_y - 1)
    slice   = clamp(int(floor(log(d / near) / log(far / near) * slices)), 0, slices - 1)
    index   = (slice * tiles_y + tile_y) * tiles_x + tile_x

so a depth in front of ``near`` falls in slice 0 and one beyond ``far`` in the last slice (d <= 0
too: slice 0). The GLSL form of the slice is ``floor(log(d) * scale + bias)`` with
scale = slices / log(far / near) and bias = -log(near) * scale (:func:`slice_scale_bias`).
Slice k spans the depths [near (far / near)^(k / slices), near (far / near)^((k + 1) / slices)]
(:func:`slice_bounds`); the last tile column / row may be narrower than ``tile_px``.

Culling
-------
Each cluster's view-space axis-aligned box is the box of its 8 corners: the 4 tile-corner pixel
rays (unprojected through the inverse projection, so shifted and orthographic frusta work alike)
at the slice's near and far depths. A frustum piece between two planes z = const is the convex
hull of those 8 corners, so the box contains it. To match the clamping of :func:`cluster_index`,
slice 0 reaches down to the projection's near plane and the last slice out to its far plane
(infinity for an infinite far plane) when those lie outside [near, far]; every box is padded by a
relative 1e-5 so float32 rounding of a GLSL twin near a boundary cannot drop a light. A light
is a sphere (view-space centre, radius) and goes into every cluster whose box it touches:
dist(centre, box)^2 <= radius^2, which is conservative (no cluster the sphere touches is missed)
with false positives only near the box corners. A radius of inf puts the light everywhere.
:func:`light_radius` gives the cull radius of an inverse-square light.

Output: ``offsets``, ``counts`` (int32, one per cluster) and ``indices`` (int32): cluster c's lights
are indices[offsets[c] : offsets[c] + counts[c]], in ascending light order; :func:`pack_clusters`
turns them into float texels for upload. Pure numpy, float64 math.
"""
import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "SLICES", "TILE_PX", "INDEX_ROW",
    "slice_scale_bias", "slice_of_depth", "slice_bounds", "ClusterGrid", "make_grid", "cluster_index",
    "cluster_boxes", "cull_lights", "pack_clusters", "light_radius",
]

SLICES = 32                 # the talk: 32 logarithmic depth slices
TILE_PX = 32                # screen tile size in pixels
INDEX_ROW = 1024            # the light-index texels are padded to whole rows of this many
_BOX_PAD = 1e-5             # relative padding of every cluster box (float32 slack of the GLSL twin)
_MAX_FLOAT_INT = 1 << 24    # float32 holds integers exactly up to here


def _int_result(a):
    """A 0-d integer array as a Python int, anything else unchanged."""
    return int(a) if np.ndim(a) == 0 else a


def _check_range(near, far):
    near, far = float(near), float(far)
    if not (0.0 < near < far < math.inf):
        raise ValueError(f"need 0 < near < far < inf, got near={near}, far={far}")
    return near, far


def slice_scale_bias(near, far, slices=SLICES):
    """(scale, bias) with slice = floor(log(d) * scale + bias) before clamping (the GLSL form)."""
    near, far = _check_range(near, far)
    scale = slices / math.log(far / near)
    return scale, -math.log(near) * scale


def slice_of_depth(d, near, far, slices=SLICES):
    """Logarithmic depth slice of view depth ``d``: floor(log(d / near) / log(far / near) * slices),
    clamped to [0, slices - 1] (d <= near and d <= 0 give 0, d >= far gives slices - 1). Vectorised;
    a scalar gives an int, an array an int64 array of its shape."""
    near, far = _check_range(near, far)
    d = np.asarray(d, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.log(np.maximum(d, 0.0) / near) / math.log(far / near) * slices
    t = np.where(np.isnan(t), 0.0, t)
    s = np.clip(np.floor(np.clip(t, -1.0, slices)), 0, slices - 1).astype(np.int64)
    return _int_result(s)


def slice_bounds(near, far, slices=SLICES):
    """The slices + 1 view depths bounding the slices: near (far / near)^(k / slices), k = 0..slices,
    with the end points exactly near and far."""
    near, far = _check_range(near, far)
    b = near * (far / near) ** (np.arange(slices + 1, dtype=np.float64) / slices)
    b[0], b[-1] = near, far
    return b


@dataclass(frozen=True)
class ClusterGrid:
    """The cluster layout of one view: tiles_x x tiles_y screen tiles of tile_px pixels over a
    width x height image, and ``slices`` logarithmic depth slices between view depths near and far."""
    tiles_x: int
    tiles_y: int
    slices: int
    tile_px: int
    width: int
    height: int
    near: float
    far: float

    @property
    def n_clusters(self):
        return self.tiles_x * self.tiles_y * self.slices


def make_grid(width, height, near, far, tile_px=TILE_PX, slices=SLICES):
    """The :class:`ClusterGrid` of a width x height image (tiles_x = ceil(width / tile_px), ...)."""
    width, height, tile_px, slices = int(width), int(height), int(tile_px), int(slices)
    if width <= 0 or height <= 0 or tile_px <= 0 or slices <= 0:
        raise ValueError(f"need positive width, height, tile_px and slices, got "
                         f"{width}, {height}, {tile_px}, {slices}")
    near, far = _check_range(near, far)
    return ClusterGrid(tiles_x=-(-width // tile_px), tiles_y=-(-height // tile_px), slices=slices,
                       tile_px=tile_px, width=width, height=height, near=near, far=far)


def cluster_index(grid, px, py, d):
    """Flat cluster index (slice * tiles_y + tile_y) * tiles_x + tile_x of window pixel coordinates
    (px, py) (gl_FragCoord.xy: origin bottom-left, px in [0, width)) at view depth d; the tile and
    slice are clamped into the grid (formula in the module docstring). Vectorised (px, py, d
    broadcast); a scalar gives an int, arrays an int64 array."""
    px, py = np.asarray(px, dtype=np.float64), np.asarray(py, dtype=np.float64)
    tx = np.clip(np.floor(px / grid.tile_px), 0, grid.tiles_x - 1).astype(np.int64)
    ty = np.clip(np.floor(py / grid.tile_px), 0, grid.tiles_y - 1).astype(np.int64)
    s = np.asarray(slice_of_depth(d, grid.near, grid.far, grid.slices))
    return _int_result((s * grid.tiles_y + ty) * grid.tiles_x + tx)


def _unproject(inv_proj, x_ndc, y_ndc, z_ndc):
    """View-space points (..., 3) of NDC (x, y, z) through the inverse projection."""
    x_ndc, y_ndc = np.broadcast_arrays(np.asarray(x_ndc, np.float64), np.asarray(y_ndc, np.float64))
    ndc = np.stack([x_ndc, y_ndc, np.full_like(x_ndc, z_ndc), np.ones_like(x_ndc)], axis=-1)
    h = ndc @ inv_proj.T
    with np.errstate(divide="ignore", invalid="ignore"):
        return h[..., :3] / h[..., 3:]


def _pixel_rays(proj, x_ndc, y_ndc):
    """Each NDC (x, y) pixel ray as view points p(d) = a + b d (d the view depth, b_z = -1), from the
    unprojections at NDC z = -1 and z = 0 (both finite also for an infinite far plane)."""
    inv_proj = np.linalg.inv(proj)
    q0, q1 = _unproject(inv_proj, x_ndc, y_ndc, -1.0), _unproject(inv_proj, x_ndc, y_ndc, 0.0)
    d0, d1 = -q0[..., 2:], -q1[..., 2:]
    if not (np.all(np.isfinite(q0)) and np.all(np.isfinite(q1)) and np.all(np.abs(d1 - d0) > 0.0)):
        raise ValueError("degenerate projection: NDC z = -1 and z = 0 do not unproject to two depths")
    b = (q1 - q0) / (d1 - d0)
    return q0 - b * d0, b


def _ray_at(a, b, d):
    """a + b d, with d = +-inf giving +-inf where b != 0 and a where b == 0 (no 0 * inf NaN)."""
    with np.errstate(invalid="ignore"):
        p = a + b * d
    return np.where(b == 0.0, a, p)


def projection_depth_range(proj):
    """View depths of the projection's near and far planes (far = inf for an infinite far plane)."""
    inv_proj = np.linalg.inv(proj)
    near = -_unproject(inv_proj, 0.0, 0.0, -1.0)[2]
    far = -_unproject(inv_proj, 0.0, 0.0, 1.0)[2]
    if not np.isfinite(far) or far <= near:
        far = math.inf
    return float(near), float(far)


def cluster_boxes(grid, proj):
    """View-space axis-aligned boxes of all clusters: (lo, hi), each (n_clusters, 3), in flat
    cluster-index order. Slice 0 and the last slice are stretched to the projection's near and far
    planes where those lie outside [grid.near, grid.far]; boxes are padded by a relative 1e-5."""
    proj = np.asarray(proj, dtype=np.float64)
    tp = grid.tile_px
    ex = np.minimum(np.arange(grid.tiles_x + 1) * tp, grid.width) * (2.0 / grid.width) - 1.0
    ey = np.minimum(np.arange(grid.tiles_y + 1) * tp, grid.height) * (2.0 / grid.height) - 1.0
    a, b = _pixel_rays(proj, ex[None, :], ey[:, None])            # (ty + 1, tx + 1, 3)
    bounds = slice_bounds(grid.near, grid.far, grid.slices)
    p_near, p_far = projection_depth_range(proj)
    bounds[0] = min(bounds[0], p_near)
    bounds[-1] = max(bounds[-1], p_far)
    d_lo = bounds[:-1] - _BOX_PAD * np.abs(bounds[:-1])
    d_hi = bounds[1:] + _BOX_PAD * np.abs(bounds[1:])
    # corner points (slices, 2 depths, ty + 1, tx + 1, 3)
    d = np.stack([d_lo, d_hi], axis=1)[:, :, None, None, None]
    pts = _ray_at(a[None, None], b[None, None], d)
    lo = np.minimum.reduce([pts[:, :, :-1, :-1], pts[:, :, :-1, 1:], pts[:, :, 1:, :-1], pts[:, :, 1:, 1:]])
    hi = np.maximum.reduce([pts[:, :, :-1, :-1], pts[:, :, :-1, 1:], pts[:, :, 1:, :-1], pts[:, :, 1:, 1:]])
    lo, hi = lo.min(axis=1), hi.max(axis=1)                       # (slices, ty, tx, 3)
    with np.errstate(invalid="ignore"):
        pad = _BOX_PAD * np.maximum(np.abs(lo), np.abs(hi))
        pad = np.where(np.isfinite(pad), pad, 0.0)
    return (lo - pad).reshape(-1, 3), (hi + pad).reshape(-1, 3)


def _axis_gap(lo, hi, c):
    """Distance along one axis from coordinates c (N,) to intervals [lo, hi] (M,): (M, N), >= 0."""
    return np.maximum(np.maximum(lo[:, None] - c[None, :], c[None, :] - hi[:, None]), 0.0)


def cull_lights(grid, proj, view_positions, radii, spot=None):
    """Light lists of all clusters for spherical lights.

    grid: a :class:`ClusterGrid`; proj: the 4x4 projection the frame is rendered with (perspective,
    shifted or orthographic); view_positions (N, 3) light centres in VIEW space; radii (N,) >= 0
    (inf: the light reaches everywhere). ``spot`` (per-light cone data) is accepted and ignored:
    the test is the bounding sphere only, which is conservative for spot lights too.
    Returns (offsets, counts, indices), int32: cluster c lists lights
    indices[offsets[c] : offsets[c] + counts[c]] in ascending order (see the module docstring).
    """
    del spot
    c = np.asarray(view_positions, dtype=np.float64).reshape(-1, 3)
    r = np.broadcast_to(np.asarray(radii, dtype=np.float64), (c.shape[0],))
    if np.any(np.isnan(r)) or np.any(r < 0.0) or not np.all(np.isfinite(c)):
        raise ValueError("light radii must be >= 0 (or inf) and positions finite")
    n_lights, n_tiles = c.shape[0], grid.tiles_x * grid.tiles_y
    lo, hi = cluster_boxes(grid, proj)
    lo = lo.reshape(grid.slices, n_tiles, 3)
    hi = hi.reshape(grid.slices, n_tiles, 3)
    r2 = r * r
    mask = np.zeros((grid.slices, n_tiles, n_lights), dtype=bool)
    # z extent of a slice's boxes is the same for all its tiles: cull lights per slice first
    z_lo, z_hi = lo[:, :, 2].min(axis=1), hi[:, :, 2].max(axis=1)
    left = r2[None, :] - _axis_gap(z_lo, z_hi, c[:, 2]) ** 2          # (slices, N)
    for s in range(grid.slices):
        sel = np.nonzero(left[s] >= 0.0)[0]
        if sel.size == 0:
            continue
        d2 = _axis_gap(lo[s, :, 0], hi[s, :, 0], c[sel, 0]) ** 2       # gaps are finite, also for
        d2 += _axis_gap(lo[s, :, 1], hi[s, :, 1], c[sel, 1]) ** 2      # the unbounded boxes of an
        d2 += _axis_gap(lo[s, :, 2], hi[s, :, 2], c[sel, 2]) ** 2      # infinite far plane
        mask[s][:, sel] = d2 <= r2[sel][None, :]
    mask = mask.reshape(grid.n_clusters, n_lights)
    counts = mask.sum(axis=1).astype(np.int32)
    offsets = np.zeros(grid.n_clusters, dtype=np.int64)
    np.cumsum(counts[:-1], out=offsets[1:])
    indices = np.nonzero(mask)[1].astype(np.int32)                  # row-major: cluster, then light
    return offsets.astype(np.int32), counts, indices


def pack_clusters(offsets, counts, indices):
    """Float texels for upload: grid_texels (n_clusters, 2) float32 = (offset, count) per cluster,
    and index_texels float32 1-D = indices padded with zeros to a whole number of INDEX_ROW (1024)
    texels (at least one row), i.e. reshape(-1, 1024) gives a 2-D texture whose texel k sits at
    (k % 1024, k // 1024). All values are integers below 2^24, exact in float32."""
    offsets, counts = np.asarray(offsets), np.asarray(counts)
    indices = np.asarray(indices).reshape(-1)
    if offsets.shape != counts.shape or offsets.ndim != 1:
        raise ValueError(f"offsets and counts need one shape (n_clusters,), got {offsets.shape}, {counts.shape}")
    top = max(int(offsets.max(initial=0)) + int(counts.max(initial=0)), indices.size, int(indices.max(initial=0)))
    if top >= _MAX_FLOAT_INT:
        raise ValueError(f"cluster data too large for exact float32 texels ({top} >= 2^24)")
    grid_texels = np.stack([offsets, counts], axis=-1).astype(np.float32)
    n = max(INDEX_ROW, -(-indices.size // INDEX_ROW) * INDEX_ROW)
    index_texels = np.zeros(n, dtype=np.float32)
    index_texels[:indices.size] = indices
    return grid_texels, index_texels


def light_radius(intensity_max, threshold=1e-3):
    """Cull radius of an inverse-square light: the distance sqrt(I / threshold) beyond which
    I / distance^2 < threshold, for the largest radiant (or luminous) intensity I over its channels
    and directions (same units as threshold, per steradian). I <= 0 gives 0. Vectorised."""
    if not threshold > 0.0:
        raise ValueError(f"threshold must be > 0, got {threshold}")
    r = np.sqrt(np.maximum(np.asarray(intensity_max, dtype=np.float64), 0.0) / threshold)
    return float(r) if r.ndim == 0 else r
