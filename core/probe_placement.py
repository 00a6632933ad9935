"""Automatic placement of light-probe grids over terrain and navigation meshes, in numpy.

"Rendering Techniques of Final Fantasy XV" (SIGGRAPH 2016): grids of local light probes "can be
placed to fit navigation meshes or heightmaps automatically". Here a grid is made terrain-following
(core.probe_grid.ProbeGrid.column_heights): every lattice column (i, j) is lifted so that its probes
sit at fixed heights above the surface under it, terrain(x_i, y_j) + heights_above[k].

- ray_heights: the surface height under (x, y) points (vertical rays against a triangle mesh).
- fit_grid_to_terrain: one axis-aligned terrain-following grid over an xy rectangle.
- fit_grids_to_navmesh: tiles of such grids over a navigation mesh's xy bounding box, probes every
  cell_size metres, no grid above max_probes_per_grid, tiles without navmesh dropped.

World z is up (Blender). Meshes: vertices (V, 3) float, triangles (T, 3) integer vertex indices.

Heights above the surface. The lattice's vertical spacing is uniform, so ``heights_above`` (nz,)
must be strictly increasing and evenly spaced (each step equal to the mean step within 1e-6 of the
total span); it is refused with a ValueError otherwise (no resampling). The grid's flat z range is
[ref + heights_above[0], ref + heights_above[-1]], ref the mid-range of the columns' terrain
heights, and column_heights = (terrain - ref) / half extent z. The grid's weight is full up to its
lowest layer and fades out over the z fade margin below it (core.probe_grid.grid_fade_weight), so
the ground under a grid with heights_above[0] > 0 gets the grid's lowest probes as long as the
margin reaches it (fade_z >= heights_above[0] / half extent z).
"""
import numpy as np

from .probe_grid import ProbeGrid

__all__ = ["ray_heights", "fit_grid_to_terrain", "fit_grids_to_navmesh"]

_BARY_EPS = 1e-10         # barycentric tolerance: points on shared edges hit both triangles
_CHUNK_ELEMS = 1 << 21    # points x triangles evaluated at once (bounds temporary memory)
_BLOCK = 32               # points per culling cell (about)


def _mesh(vertices, triangles):
    v = np.asarray(vertices, float).reshape(-1, 3)
    t = np.asarray(triangles)
    if t.size == 0:
        return v, np.zeros((0, 3), int)
    if not np.issubdtype(t.dtype, np.integer):
        raise ValueError(f"triangles must be integer vertex indices, got dtype {t.dtype}")
    t = t.reshape(-1, 3)
    if t.min() < 0 or t.max() >= len(v):
        raise ValueError(f"triangle indices out of range for {len(v)} vertices")
    return v, t


def ray_heights(vertices, triangles, xy, up=(0.0, 0.0, 1.0)):
    """Heights (N,) of the HIGHEST surface under each (x, y) of ``xy`` (N, 2), NaN where the line
    hits no triangle.

    The line through (x, y, 0) along the unit ``up`` u is intersected with every triangle
    (Möller–Trumbore, both faces, the whole line, not a half ray); a hit at (x, y, 0) + t u has the
    height t, and the largest t wins (with the default up, t is the world z of the topmost surface).
    Points on an edge or a vertex hit (barycentric tolerance 1e-10); triangles parallel to the line
    (vertical walls for the default up) and degenerate ones are never hit, nor are non-finite points. Vectorised over points x
    triangles, chunked over the points so that at most ~2M pairs are held at once; the points are
    binned into square xy cells (about 32 points each), each cell's points tested only against the
    triangles whose shadow along up on z = 0 has an xy bounding box reaching the cell (no culling
    for a horizontal up)."""
    v, tri = _mesh(vertices, triangles)
    p = np.asarray(xy, float).reshape(-1, 2)
    d = np.asarray(up, float).reshape(3)
    norm = np.linalg.norm(d)
    if not np.isfinite(norm) or norm == 0.0:
        raise ValueError(f"up must be a non-zero direction, got {tuple(d.tolist())}")
    d = d / norm
    out = np.full(len(p), np.nan)
    finite = np.all(np.isfinite(p), axis=1)
    if not finite.all():                      # non-finite points hit nothing
        out[finite] = ray_heights(v, tri, p[finite], d)
        return out
    if len(tri) == 0 or len(p) == 0:
        return out
    v0, v1, v2 = v[tri[:, 0]], v[tri[:, 1]], v[tri[:, 2]]
    e1, e2 = v1 - v0, v2 - v0
    # Möller–Trumbore with one direction for every ray: with s = o - v0, det = e1 . (d x e2),
    # u = s . (d x e2) / det, v = d . (s x e1) / det = s . (e1 x d) / det,
    # t = e2 . (s x e1) / det = s . (e1 x e2) / det: three dot products with per-triangle vectors.
    pv = np.cross(d, e2)
    det = np.einsum("ij,ij->i", e1, pv)
    scale = np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1)
    ok = np.abs(det) > 1e-12 * np.maximum(scale, 1e-300)
    if not np.any(ok):
        return out
    v0, e1, e2, pv, det = v0[ok], e1[ok], e2[ok], pv[ok], det[ok]
    qv = np.cross(e1, d)
    nv = np.cross(e1, e2)
    inv = 1.0 / det
    a_u, a_v, a_t = pv * inv[:, None], qv * inv[:, None], nv * inv[:, None]      # (T, 3)
    b_u = np.einsum("ij,ij->i", v0, a_u)                                          # v0 terms
    b_v = np.einsum("ij,ij->i", v0, a_v)
    b_t = np.einsum("ij,ij->i", v0, a_t)
    # cull: a line through (x, y, 0) can only hit a triangle whose shadow along u on z = 0 has an
    # xy bounding box around (x, y). Points and those boxes are binned into g x g square cells;
    # each cell's points are tested against the triangles whose box reaches the cell.
    if d[2] == 0.0:                                       # horizontal up: no shadow, no culling
        groups = [(np.arange(len(p)), np.arange(len(det)))]
    else:
        tv = np.stack([v0, v0 + e1, v0 + e2], 1)                                  # (T, 3, 3)
        shadow = tv[..., :2] - tv[..., 2:] * (d[:2] / d[2])
        pad = 1e-8 * (1.0 + np.abs(shadow).max(axis=(1, 2)))[:, None]  # beyond the barycentric slack
        groups = _cells(p, shadow.min(1) - pad, shadow.max(1) + pad)
    for idx, cand in groups:
        o_all = p[idx]
        au, av, at = a_u[cand, :2].T, a_v[cand, :2].T, a_t[cand, :2].T
        cu, cv, ct = b_u[cand], b_v[cand], b_t[cand]
        chunk = max(1, _CHUNK_ELEMS // len(cand))
        for s in range(0, len(idx), chunk):
            o = o_all[s:s + chunk]                            # origins (x, y, 0): z terms vanish
            bu = o @ au - cu
            bv = o @ av - cv
            bt = o @ at - ct
            hit = (bu >= -_BARY_EPS) & (bv >= -_BARY_EPS) & (bu + bv <= 1.0 + _BARY_EPS)
            t = np.where(hit, bt, -np.inf).max(axis=1)
            out[idx[s:s + chunk]] = np.where(np.isfinite(t), t, np.nan)
    return out


def _cells(p, bmin, bmax):
    """Bin points p (N, 2) and boxes [bmin, bmax] (T, 2) into g x g square cells over the points'
    bounding square (g ~ sqrt(N / _BLOCK), halved while the (cell, box) pairs exceed
    max(16 T, 2^22)): a list of (point indices, indices of the boxes reaching their cell), nonempty
    both. A point on a cell border and a box reaching that border land in the same cell (the same
    monotone floor expression bins both)."""
    lo = p.min(0)
    span = max(float(np.max(p.max(0) - lo)), 1e-300)
    g = max(1, int(np.ceil(np.sqrt(len(p) / _BLOCK))))
    keep = np.flatnonzero(np.all((bmax >= lo) & (bmin <= lo + span), axis=1))
    bmin, bmax = bmin[keep], bmax[keep]
    while True:
        def cell_of(x):
            return np.clip(np.floor((x - lo) / span * g), 0, g - 1).astype(np.int64)
        c0, c1 = cell_of(bmin), cell_of(bmax)
        n = c1 - c0 + 1
        cnt = n[:, 0] * n[:, 1]
        if g == 1 or cnt.sum() <= max(16 * len(keep), 1 << 22):
            break
        g = max(1, g // 2)
    pc = cell_of(p)
    pkey = pc[:, 0] * g + pc[:, 1]
    box = np.repeat(np.arange(len(keep)), cnt)
    k = np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    bkey = (c0[box, 0] + k // n[box, 1]) * g + (c0[box, 1] + k % n[box, 1])
    border = np.argsort(bkey, kind="stable")
    bkey, bidx = bkey[border], keep[box[border]]
    porder = np.argsort(pkey, kind="stable")
    pkey_sorted = pkey[porder]
    starts = np.flatnonzero(np.r_[True, np.diff(pkey_sorted) != 0])
    out = []
    for idx, key in zip(np.split(porder, starts[1:]), pkey_sorted[starts]):
        a, b = np.searchsorted(bkey, key, "left"), np.searchsorted(bkey, key, "right")
        if b > a:
            out.append((idx, bidx[a:b]))
    return out


def _fill_nearest(xs, ys, h):
    """Copy into every NaN column of h (nx, ny) the value of the nearest (xy distance, first on
    ties) finite column. Assumes at least one finite column."""
    hit = np.isfinite(h)
    if hit.all():
        return h
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    pts = np.stack([gx, gy], -1)
    src, dst = pts[hit], pts[~hit]
    vals = h[hit]
    filled = np.empty(len(dst))
    chunk = max(1, _CHUNK_ELEMS // len(src))
    for s in range(0, len(dst), chunk):
        d2 = ((dst[s:s + chunk, None, :] - src[None, :, :]) ** 2).sum(-1)
        filled[s:s + chunk] = vals[np.argmin(d2, axis=1)]
    out = h.copy()
    out[~hit] = filled
    return out


def _heights_above(heights_above, nz):
    a = np.asarray(heights_above, float).reshape(-1)
    if len(a) != nz:
        raise ValueError(f"heights_above has {len(a)} entries, expected one per probe layer ({nz})")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"heights_above must be finite, got {tuple(a.tolist())}")
    span = a[-1] - a[0]
    steps = np.diff(a)
    if not (span > 0.0 and np.all(steps > 0.0)):
        raise ValueError(f"heights_above must be strictly increasing, got {tuple(a.tolist())}")
    if np.max(np.abs(steps - span / (nz - 1))) > 1e-6 * span:
        raise ValueError(f"heights_above must be evenly spaced (the lattice's vertical spacing is "
                         f"uniform), got {tuple(a.tolist())}")
    return a


def _grid_over_columns(xs, ys, terrain, a, name, priority, fade):
    """The axis-aligned ProbeGrid whose columns sit on the lattice xs (nx,) x ys (ny,) with probe k
    of column (i, j) at terrain[i, j] + a[k] (a evenly spaced, increasing)."""
    ref = 0.5 * (terrain.min() + terrain.max())
    half = np.array([0.5 * (xs[-1] - xs[0]), 0.5 * (ys[-1] - ys[0]), 0.5 * (a[-1] - a[0])])
    centre = np.array([0.5 * (xs[0] + xs[-1]), 0.5 * (ys[0] + ys[-1]), ref + 0.5 * (a[0] + a[-1])])
    m = np.eye(4)
    m[:3, :3] = np.diag(half)
    m[:3, 3] = centre
    return ProbeGrid(resolution=(len(xs), len(ys), len(a)), matrix_world=m, priority=priority,
                     fade=fade, name=name, column_heights=(terrain - ref) / half[2])


def fit_grid_to_terrain(vertices, triangles, box_min_xy, box_max_xy, resolution, heights_above,
                        name="", priority=0, fade=(0.1, 0.1, 0.1)):
    """A terrain-following ProbeGrid over the xy rectangle [box_min_xy, box_max_xy].

    resolution (nx, ny, nz): the lattice columns are at x_i = linspace(min x, max x, nx),
    y_j = linspace(min y, max y, ny); heights_above (nz,) metres, strictly increasing and evenly
    spaced (ValueError otherwise, see the module docstring). The surface height under each column
    is ray_heights (world z up, the topmost surface); a column whose ray misses takes the height of
    the nearest column that hits (xy distance), and a ValueError naming the box is raised if none
    does. Probe (i, j, k) is then at (x_i, y_j, terrain(x_i, y_j) + heights_above[k]).

    The grid's matrix_world is axis-aligned: xy half extents of the rectangle, z from
    ref + heights_above[0] to ref + heights_above[-1] (ref: mid-range of the column heights), and
    column_heights = (terrain - ref) / half extent z. name, priority, fade go to the ProbeGrid."""
    res = tuple(int(n) for n in resolution)
    if len(res) != 3 or min(res) < 2:
        raise ValueError(f"probe grid {name!r}: resolution must be 3 integers >= 2, got {res}")
    lo = np.asarray(box_min_xy, float).reshape(2)
    hi = np.asarray(box_max_xy, float).reshape(2)
    if not np.all(hi > lo):
        raise ValueError(f"probe grid {name!r}: empty box {tuple(lo.tolist())} .. {tuple(hi.tolist())}")
    a = _heights_above(heights_above, res[2])
    xs = np.linspace(lo[0], hi[0], res[0])
    ys = np.linspace(lo[1], hi[1], res[1])
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    terrain = ray_heights(vertices, triangles, np.stack([gx.ravel(), gy.ravel()], -1)).reshape(res[:2])
    if not np.any(np.isfinite(terrain)):
        raise ValueError(f"probe grid {name!r}: no surface under any column of the box "
                         f"{tuple(lo.tolist())} .. {tuple(hi.tolist())}")
    terrain = _fill_nearest(xs, ys, terrain)
    return _grid_over_columns(xs, ys, terrain, a, name, priority, fade)


def _tiles_overlapping(foot, fmin, fmax, lo, hi, tol):
    """Whether any triangle's xy footprint (foot (T, 3, 2), its bounding boxes fmin, fmax (T, 2))
    overlaps the rectangle [lo, hi] with positive area (separating axes: x, y and the three edge
    normals; touching along an edge does not count)."""
    p = foot[np.all((fmax > lo + tol) & (fmin < hi - tol), axis=1)]   # bounding boxes overlap
    if len(p) == 0:
        return False
    sep = np.zeros(len(p), bool)
    corners = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
    for e in range(3):
        edge = p[:, (e + 1) % 3] - p[:, e]
        nrm = np.stack([-edge[:, 1], edge[:, 0]], -1)                # (T, 2)
        length = np.linalg.norm(nrm, axis=1)
        good = length > 0.0
        nrm = np.where(good[:, None], nrm / np.where(good, length, 1.0)[:, None], 0.0)
        tp = np.einsum("tvk,tk->tv", p, nrm)                         # triangle projections
        cp = corners @ nrm.T                                         # (4, T)
        sep |= good & ((tp.max(1) <= cp.min(0) + tol) | (tp.min(1) >= cp.max(0) - tol))
    return bool(np.any(~sep))


def _tile_split(n_cols, cols_max):
    """Tile boundaries over n_cols lattice columns, adjacent tiles sharing their boundary column,
    each tile with at most cols_max (>= 2) columns: the fewest tiles, as even as possible."""
    k = -(-(n_cols - 1) // (cols_max - 1))
    return [(a * (n_cols - 1)) // k for a in range(k + 1)]


def fit_grids_to_navmesh(vertices, triangles, cell_size, heights_above, max_probes_per_grid=4096,
                         name="navmesh", priority=0, fade=(0.1, 0.1, 0.1)):
    """Terrain-following ProbeGrids (a list) covering a navigation mesh, probes every cell_size metres.

    One lattice of columns, spacing exactly cell_size in x and y, is centred on the xy bounding box
    of the triangles' vertices (it overhangs the box by less than cell_size / 2 per side; at least
    2 columns per axis). The topmost navmesh height under every column is taken (ray_heights);
    columns that miss the navmesh take the height of the nearest hit column of the whole lattice
    (so adjacent tiles agree on their shared columns). The lattice is split into the fewest tiles
    (the column count per axis as even as possible, squarer tiles on ties) with
    nx * ny * nz <= max_probes_per_grid, nz = len(heights_above); adjacent tiles SHARE their
    boundary row of columns, so the tiles' boxes cover the lattice without gaps. A tile whose
    rectangle holds no navmesh (no triangle footprint overlapping it with positive area) is dropped.
    Each kept tile is a grid as fit_grid_to_terrain builds (heights_above rules, z range and
    column_heights alike), named f"{name}_{tx}_{ty}" (tile indices along x and y).

    Seams: with fade margins in x and y, the blend weight dips toward the sky along the shared tile
    faces; pass fade=(0, 0, fz) for tiles that meet with full weight (their shared probes coincide)."""
    v, tri = _mesh(vertices, triangles)
    if len(tri) == 0:
        raise ValueError(f"navmesh {name!r}: no triangles")
    cell = float(cell_size)
    if not (np.isfinite(cell) and cell > 0.0):
        raise ValueError(f"navmesh {name!r}: cell_size must be > 0, got {cell_size}")
    a = np.asarray(heights_above, float).reshape(-1)
    nz = len(a)
    if nz < 2:
        raise ValueError(f"navmesh {name!r}: heights_above needs at least 2 layers, got {tuple(a.tolist())}")
    a = _heights_above(a, nz)
    if 4 * nz > max_probes_per_grid:
        raise ValueError(f"navmesh {name!r}: max_probes_per_grid {max_probes_per_grid} is below the "
                         f"smallest grid, 2 x 2 x {nz} = {4 * nz} probes")
    used = v[np.unique(tri)]
    lo, hi = used[:, :2].min(0), used[:, :2].max(0)
    n = np.maximum(2, np.ceil((hi - lo) / cell - 1e-9).astype(int) + 1)      # columns per axis
    start = 0.5 * (lo + hi) - 0.5 * (n - 1) * cell
    xs = start[0] + cell * np.arange(n[0])
    ys = start[1] + cell * np.arange(n[1])
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    terrain = ray_heights(v, tri, np.stack([gx.ravel(), gy.ravel()], -1)).reshape(n)
    if not np.any(np.isfinite(terrain)):
        raise ValueError(f"navmesh {name!r}: no lattice column hits the navmesh (vertical triangles only?)")
    terrain = _fill_nearest(xs, ys, terrain)

    cols = max_probes_per_grid // nz                                          # columns per tile
    best = None
    for cx in range(2, min(n[0], cols // 2) + 1):
        bx = _tile_split(n[0], cx)
        by = _tile_split(n[1], min(n[1], cols // cx))
        wx, wy = max(np.diff(bx)) * cell, max(np.diff(by)) * cell
        key = ((len(bx) - 1) * (len(by) - 1), max(wx, wy) / min(wx, wy))
        if best is None or key < best[0]:
            best = (key, bx, by)
    _, bx, by = best

    grids = []
    tol = 1e-9 * cell
    foot = v[tri][:, :, :2]
    fmin, fmax = foot.min(1), foot.max(1)
    for tx in range(len(bx) - 1):
        for ty in range(len(by) - 1):
            i0, i1, j0, j1 = bx[tx], bx[tx + 1], by[ty], by[ty + 1]
            t_lo, t_hi = np.array([xs[i0], ys[j0]]), np.array([xs[i1], ys[j1]])
            if not _tiles_overlapping(foot, fmin, fmax, t_lo, t_hi, tol):
                continue
            grids.append(_grid_over_columns(xs[i0:i1 + 1], ys[j0:j1 + 1], terrain[i0:i1 + 1, j0:j1 + 1],
                                            a, f"{name}_{tx}_{ty}", priority, fade))
    return grids
