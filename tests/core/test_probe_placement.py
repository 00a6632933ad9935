"""core.probe_grid terrain-following grids (column_heights) and core.probe_placement (ray heights,
grids fitted to terrain and navigation meshes): the talk's "grids of local light probes ... can be
placed to fit navigation meshes or heightmaps automatically"."""
import numpy as np
import pytest

from core import probe_grid, probe_placement

ZERO_SKY = np.zeros((9, 3))


def random_rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def bilinear(values, x, y):
    """Reference bilinear interpolation of values (nx, ny) at grid-local x, y in [-1, 1]."""
    nx, ny = values.shape
    fx, fy = (x + 1.0) * 0.5 * (nx - 1), (y + 1.0) * 0.5 * (ny - 1)
    i, j = np.minimum(fx.astype(int), nx - 2), np.minimum(fy.astype(int), ny - 2)
    tx, ty = fx - i, fy - j
    return ((1 - tx) * (1 - ty) * values[i, j] + tx * (1 - ty) * values[i + 1, j]
            + (1 - tx) * ty * values[i, j + 1] + tx * ty * values[i + 1, j + 1])


def sample_scalar(grid, field, points):
    """A per-probe scalar field (nx, ny, nz) interpolated by probe_grid at world points."""
    probes = np.broadcast_to(np.asarray(field, float)[..., None, None], (*grid.resolution, 9, 3))
    return probe_grid.sample_grid_sh(grid, points, ZERO_SKY, probes=probes)[:, 0, 0]


def heightfield_mesh(f, x0, x1, y0, y1, nx, ny):
    """Triangulated heightfield z = f(x, y) on an nx x ny vertex lattice (two triangles per quad)."""
    xs, ys = np.linspace(x0, x1, nx), np.linspace(y0, y1, ny)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    v = np.stack([gx.ravel(), gy.ravel(), f(gx.ravel(), gy.ravel())], -1)
    idx = np.arange(nx * ny).reshape(nx, ny)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    t = np.concatenate([np.stack([a, b, c], -1), np.stack([a, c, d], -1)])
    return v, t


# ------------------------------------------------------------------------------------------------
# probe_grid: column_heights
# ------------------------------------------------------------------------------------------------

def rotated_grid(rng, res=(4, 3, 5), heights=True, **kw):
    m = np.eye(4)
    m[:3, :3] = random_rotation(rng) @ np.diag([3.0, 2.0, 1.5])
    m[:3, 3] = [1.0, -2.0, 0.5]
    ch = rng.uniform(-1.5, 1.5, res[:2]) if heights else None
    return probe_grid.ProbeGrid(resolution=res, matrix_world=m, column_heights=ch, **kw)


def test_column_heights_are_validated_with_the_grid_named():
    with pytest.raises(ValueError, match="'hill'.*column_heights"):
        probe_grid.ProbeGrid(resolution=(3, 4, 2), column_heights=np.zeros((4, 3)), name="hill")
    with pytest.raises(ValueError, match="'hill'.*column_heights"):
        probe_grid.ProbeGrid(resolution=(3, 4, 2), column_heights=np.full((3, 4), np.nan), name="hill")
    g = probe_grid.ProbeGrid(resolution=(3, 4, 2), column_heights=[[0, 1, 2, 3]] * 3)
    assert g.column_heights.dtype == float and g.column_heights.shape == (3, 4)


def test_probe_positions_lift_each_column():
    rng = np.random.default_rng(10)
    g = rotated_grid(rng)
    flat = probe_grid.ProbeGrid(resolution=g.resolution, matrix_world=g.matrix_world)
    lift = g.column_heights[:, :, None, None] * g.matrix_world[:3, 2]     # local z -> world
    np.testing.assert_allclose(probe_grid.probe_positions(g), probe_grid.probe_positions(flat) + lift,
                               atol=1e-12)


def test_zero_or_absent_column_heights_change_nothing_bit_for_bit():
    rng = np.random.default_rng(11)
    local = rng.normal(size=(4, 3, 5, 9, 3))
    g0 = rotated_grid(rng, heights=False, local=local, fade=(0.2, 0.3, 0.25))
    gz = probe_grid.ProbeGrid(resolution=g0.resolution, matrix_world=g0.matrix_world, local=local,
                              fade=g0.fade, column_heights=np.zeros((4, 3)))
    pts = g0.matrix_world[:3, :3] @ rng.uniform(-1.2, 1.2, (200, 3)).T
    pts = pts.T + g0.matrix_world[:3, 3]
    nrm = rng.normal(size=(200, 3))
    assert np.array_equal(probe_grid.probe_positions(g0), probe_grid.probe_positions(gz))
    assert np.array_equal(probe_grid.lattice_local(gz, pts), probe_grid.grid_local(g0, pts))
    assert np.array_equal(probe_grid.grid_fade_weight(g0, pts), probe_grid.grid_fade_weight(gz, pts))
    assert np.array_equal(probe_grid.sample_grid_sh(g0, pts, ZERO_SKY), probe_grid.sample_grid_sh(gz, pts, ZERO_SKY))
    assert np.array_equal(probe_grid.irradiance([g0], pts, nrm, ZERO_SKY + 1.0),
                          probe_grid.irradiance([gz], pts, nrm, ZERO_SKY + 1.0))
    assert np.array_equal(probe_grid.column_offset(g0, pts), np.zeros(200))


def test_terrain_following_interpolation_is_trilinear_in_lattice_coordinates():
    """A field trilinear in (x, y, z - h) is reproduced exactly everywhere inside, with h the
    BILINEAR interpolation of column_heights; probes are reproduced at their own positions."""
    rng = np.random.default_rng(12)
    g = rotated_grid(rng)
    c = rng.normal(size=8)

    def law(x, y, s):                          # any trilinear polynomial in the lattice coordinates
        return (c[0] + c[1] * x + c[2] * y + c[3] * s + c[4] * x * y + c[5] * x * s + c[6] * y * s
                + c[7] * x * y * s)

    axes = [np.linspace(-1.0, 1.0, n) for n in g.resolution]
    lx, ly, ls = np.meshgrid(*axes, indexing="ij")
    field = law(lx, ly, ls)
    # random points inside the terrain-following box, built from lattice coordinates
    q = rng.uniform(-1.0, 1.0, (500, 3))
    h = bilinear(g.column_heights, q[:, 0], q[:, 1])
    local = np.stack([q[:, 0], q[:, 1], q[:, 2] + h], -1)
    pts = local @ g.matrix_world[:3, :3].T + g.matrix_world[:3, 3]
    np.testing.assert_allclose(probe_grid.column_offset(g, pts), h, atol=1e-12)
    np.testing.assert_allclose(probe_grid.lattice_local(g, pts), q, atol=1e-12)
    np.testing.assert_allclose(sample_scalar(g, field, pts), law(*q.T), atol=1e-12)
    # ignoring the column offset would be visibly wrong
    assert np.max(np.abs(law(q[:, 0], q[:, 1], local[:, 2]) - law(*q.T))) > 0.1
    # an arbitrary per-probe field comes back at the probes
    rand = rng.normal(size=g.resolution)
    np.testing.assert_allclose(sample_scalar(g, rand, probe_grid.probe_positions(g).reshape(-1, 3)),
                               rand.ravel(), atol=1e-12)


def test_terrain_following_fade_box_follows_the_columns():
    rng = np.random.default_rng(13)
    g = rotated_grid(rng, fade=(0.2, 0.2, 0.2))
    # the fade margin lies OUTSIDE the box (core.probe_grid.grid_fade_weight): full weight up to the faces
    q = np.array([[0.0, 0.0, 0.0], [0.3, -0.5, 0.7], [0.0, 0.0, 1.0], [0.0, 0.0, 1.1], [0.0, 0.0, -1.3]])
    h = bilinear(g.column_heights, q[:, 0], q[:, 1])
    local = np.stack([q[:, 0], q[:, 1], q[:, 2] + h], -1)
    pts = local @ g.matrix_world[:3, :3].T + g.matrix_world[:3, 3]
    np.testing.assert_allclose(probe_grid.grid_fade_weight(g, pts), [1.0, 1.0, 1.0, 0.5, 0.0], atol=1e-12)


# ------------------------------------------------------------------------------------------------
# ray_heights
# ------------------------------------------------------------------------------------------------

SQUARE = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
QUAD = np.array([[0, 1, 2], [0, 2, 3]])


def test_ray_heights_on_a_tilted_plane_and_misses_are_nan():
    plane = lambda x, y: 0.2 * x - 0.3 * y + 1.0
    v = np.column_stack([SQUARE, plane(*SQUARE.T)])
    rng = np.random.default_rng(20)
    inside = rng.uniform(-1.0, 1.0, (300, 2))
    np.testing.assert_allclose(probe_placement.ray_heights(v, QUAD, inside), plane(*inside.T), atol=1e-12)
    # corners, edges and the shared diagonal hit too
    edge = np.array([[-1.0, -1.0], [1.0, 1.0], [0.0, 0.0], [1.0, 0.3], [-0.4, -1.0]])
    np.testing.assert_allclose(probe_placement.ray_heights(v, QUAD, edge), plane(*edge.T), atol=1e-12)
    outside = np.array([[1.01, 0.0], [0.0, -1.5], [5.0, 5.0], [-1.0001, 0.99]])
    assert np.all(np.isnan(probe_placement.ray_heights(v, QUAD, outside)))
    # a vertical wall is never hit; no triangles: all NaN
    wall = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    assert np.isnan(probe_placement.ray_heights(wall, [[0, 1, 2]], [[0.2, 0.0]]))[0]
    assert np.all(np.isnan(probe_placement.ray_heights(v, np.zeros((0, 3), int), inside[:3])))


def test_ray_heights_highest_surface_wins_in_any_order(monkeypatch):
    """Two stacked triangles (z = 0 and a tilted one above it) plus a small one higher still over
    part of them: the topmost hit at each point wins, whatever the triangle order and chunking."""
    tri_xy = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 4.0]])
    low = np.column_stack([tri_xy, np.zeros(3)])
    mid = np.column_stack([tri_xy, 2.0 + 0.1 * tri_xy[:, 0]])
    top = np.array([[0.0, 0.0, 9.0], [1.0, 0.0, 9.0], [0.0, 1.0, 9.0]])
    v = np.concatenate([low, mid, top])
    t = np.array([[0, 1, 2], [3, 4, 5], [6, 7, 8]])
    xy = np.array([[0.5, 0.5], [2.0, 1.0], [3.0, 0.5], [3.0, 3.0], [-0.1, 1.0]])
    want = np.array([9.0, 2.2, 2.3, np.nan, np.nan])
    for order in ([0, 1, 2], [2, 1, 0], [1, 2, 0]):
        np.testing.assert_allclose(probe_placement.ray_heights(v, t[order], xy), want, atol=1e-12)
    monkeypatch.setattr(probe_placement, "_CHUNK_ELEMS", 4)       # one or two points per chunk
    monkeypatch.setattr(probe_placement, "_BLOCK", 2)             # and tiny cull cells
    np.testing.assert_allclose(probe_placement.ray_heights(v, t, xy), want, atol=1e-12)
    # up reversed: the "highest" along -z is the lowest surface, height -z
    np.testing.assert_allclose(probe_placement.ray_heights(v, t, xy, up=(0, 0, -1)),
                               [0.0, 0.0, 0.0, np.nan, np.nan], atol=1e-12)


def reference_heights(v, t, xy, up):
    """Plain per point, per triangle Möller–Trumbore (no culling, no vectorisation)."""
    d = np.asarray(up, float) / np.linalg.norm(up)
    out = []
    for x, y in xy:
        o, best = np.array([x, y, 0.0]), -np.inf
        for a, b, c in v[t]:
            e1, e2 = b - a, c - a
            pv = np.cross(d, e2)
            det = e1 @ pv
            if abs(det) < 1e-12:
                continue
            s = o - a
            u = s @ pv / det
            q = np.cross(s, e1)
            w = d @ q / det
            if u >= 0 and w >= 0 and u + w <= 1:
                best = max(best, e2 @ q / det)
        out.append(best if np.isfinite(best) else np.nan)
    return np.array(out)


@pytest.mark.parametrize("up", [(0.0, 0.0, 1.0), (0.3, -0.2, 1.0), (0.0, 0.0, -2.0)])
def test_ray_heights_matches_a_plain_reference_on_a_random_soup(monkeypatch, up):
    rng = np.random.default_rng(21)
    centres = rng.uniform(-5.0, 5.0, (40, 3))
    v = (centres[:, None, :] + rng.normal(size=(40, 3, 3))).reshape(-1, 3)
    t = np.arange(120).reshape(40, 3)
    xy = rng.uniform(-6.0, 6.0, (250, 2))
    want = reference_heights(v, t, xy, up)
    assert 25 < np.isfinite(want).sum() < 225
    monkeypatch.setattr(probe_placement, "_BLOCK", 8)             # many cull cells
    got = probe_placement.ray_heights(v, t, xy, up)
    np.testing.assert_array_equal(np.isnan(got), np.isnan(want))
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)
    xy[3] = np.nan
    assert np.isnan(probe_placement.ray_heights(v, t, xy, up)[3])


# ------------------------------------------------------------------------------------------------
# fit_grid_to_terrain
# ------------------------------------------------------------------------------------------------

def terrain(x, y):
    return 0.3 * np.sin(x) + 0.1 * y


def terrain_mesh(f=terrain):
    # vertices every 0.25 m: the grid's columns (every 1 m) sit on mesh vertices
    return heightfield_mesh(f, -3.0, 3.0, -2.0, 2.0, 25, 17)


HEIGHTS = (0.5, 2.0, 3.5)


def test_fit_grid_to_terrain_puts_every_probe_at_its_height_above_the_terrain():
    v, t = terrain_mesh()
    g = probe_placement.fit_grid_to_terrain(v, t, (-3.0, -2.0), (3.0, 2.0), (7, 5, 3), HEIGHTS, name="vale")
    assert isinstance(g, probe_grid.ProbeGrid) and g.name == "vale" and g.resolution == (7, 5, 3)
    np.testing.assert_allclose(g.matrix_world[:3, :3], np.diag(np.diag(g.matrix_world[:3, :3])))  # axis-aligned
    p = probe_grid.probe_positions(g)
    np.testing.assert_allclose(p[..., 0], np.broadcast_to(np.linspace(-3, 3, 7)[:, None, None], (7, 5, 3)), atol=1e-12)
    np.testing.assert_allclose(p[..., 1], np.broadcast_to(np.linspace(-2, 2, 5)[None, :, None], (7, 5, 3)), atol=1e-12)
    above = p[..., 2] - terrain(p[..., 0], p[..., 1])
    assert np.max(np.abs(above - np.asarray(HEIGHTS))) <= 1e-9
    # a column's probes share x, y
    assert np.max(np.abs(p[:, :, :, :2] - p[:, :, :1, :2])) <= 1e-12


def test_fit_grid_to_terrain_interpolates_along_the_columns():
    """Between probes, interpolation follows the linear law in (x, y, z - h): the probes' height
    above the terrain comes back as the point's height above the bilinear terrain of the columns,
    and the probes' world x, y come back as the point's."""
    v, t = terrain_mesh()
    g = probe_placement.fit_grid_to_terrain(v, t, (-3.0, -2.0), (3.0, 2.0), (7, 5, 3), HEIGHTS)
    p = probe_grid.probe_positions(g)
    column_terrain = terrain(p[:, :, 0, 0], p[:, :, 0, 1])
    rng = np.random.default_rng(30)
    xy = rng.uniform([-3.0, -2.0], [3.0, 2.0], (400, 2))
    e = rng.uniform(HEIGHTS[0], HEIGHTS[-1], 400)
    base = bilinear(column_terrain, xy[:, 0] / 3.0, xy[:, 1] / 2.0)
    pts = np.column_stack([xy, base + e])
    above = np.broadcast_to(np.asarray(HEIGHTS), g.resolution)
    np.testing.assert_allclose(sample_scalar(g, above, pts), e, atol=1e-9)
    np.testing.assert_allclose(sample_scalar(g, p[..., 0], pts), xy[:, 0], atol=1e-9)
    np.testing.assert_allclose(sample_scalar(g, p[..., 1], pts), xy[:, 1], atol=1e-9)
    # between two probes of a column: the mean
    mid = 0.5 * (p[3, 2, 0] + p[3, 2, 1])
    np.testing.assert_allclose(sample_scalar(g, above, mid[None]), [0.5 * (HEIGHTS[0] + HEIGHTS[1])], atol=1e-12)


def test_fade_is_full_deep_inside_a_grid_on_a_steep_terrain():
    steep = lambda x, y: 0.3 * np.sin(x) + 2.5 * y                  # -5 m .. +5 m across the box
    v, t = terrain_mesh(steep)
    g = probe_placement.fit_grid_to_terrain(v, t, (-3.0, -2.0), (3.0, 2.0), (7, 5, 3), HEIGHTS,
                                            fade=(0.2, 0.2, 0.2))
    p = probe_grid.probe_positions(g)
    pts = p[1:-1, 1:-1, 1].reshape(-1, 3)                         # middle layer, interior columns
    pts = np.concatenate([pts, p[1:-1, -2:-1, 1].reshape(-1, 3) + [0.0, 0.0, 0.3]])
    flat_z = probe_grid.grid_local(g, pts)[:, 2]
    assert np.max(np.abs(flat_z)) > 2.0                           # far outside the flat z range
    np.testing.assert_allclose(probe_grid.grid_fade_weight(g, pts), 1.0, atol=1e-12)
    np.testing.assert_allclose(probe_grid.grid_weights([g], pts)[0], 1.0, atol=1e-12)
    # above the top layer and below the bottom layer by more than the fade margin: outside the grid
    beyond = 0.25 * g.matrix_world[2, 2]                           # 0.25 local units > fade 0.2
    out = np.concatenate([p[2:4, 2, -1] + [0.0, 0.0, beyond], p[2:4, 2, 0] - [0.0, 0.0, beyond]])
    np.testing.assert_allclose(probe_grid.grid_fade_weight(g, out), 0.0, atol=1e-12)


def test_fit_grid_to_terrain_fills_missed_columns_from_the_nearest_hit():
    v, t = heightfield_mesh(lambda x, y: 0.2 * x + 0.1 * y, -3.0, 0.0, -2.0, 2.0, 13, 17)  # x <= 0 only
    g = probe_placement.fit_grid_to_terrain(v, t, (-3.0, -2.0), (3.0, 2.0), (7, 5, 2), (0.0, 1.0))
    z = probe_grid.probe_positions(g)[..., 0, 2]
    np.testing.assert_allclose(z[:4], 0.2 * np.linspace(-3, 0, 4)[:, None] + 0.1 * np.linspace(-2, 2, 5), atol=1e-12)
    np.testing.assert_allclose(z[4:], np.broadcast_to(z[3], (3, 5)), atol=1e-12)   # x = 1, 2, 3 copy x = 0


def test_fit_grid_to_terrain_refusals():
    v, t = terrain_mesh()
    box = ((-3.0, -2.0), (3.0, 2.0))
    with pytest.raises(ValueError, match="evenly spaced"):
        probe_placement.fit_grid_to_terrain(v, t, *box, (7, 5, 3), (0.5, 2.0, 5.0))
    with pytest.raises(ValueError, match="increasing"):
        probe_placement.fit_grid_to_terrain(v, t, *box, (7, 5, 3), (3.5, 2.0, 0.5))
    with pytest.raises(ValueError, match="3"):
        probe_placement.fit_grid_to_terrain(v, t, *box, (7, 5, 3), (0.5, 2.0))
    with pytest.raises(ValueError, match=r"'lost'.*\(10\.0, 10\.0\)"):
        probe_placement.fit_grid_to_terrain(v, t, (10.0, 10.0), (12.0, 11.0), (3, 3, 3), HEIGHTS, name="lost")
    # evenly spaced within 1e-6 of the span is accepted
    probe_placement.fit_grid_to_terrain(v, t, *box, (7, 5, 3), (0.5, 2.0 + 1e-8, 3.5))


# ------------------------------------------------------------------------------------------------
# fit_grids_to_navmesh
# ------------------------------------------------------------------------------------------------

def in_l(x, y):
    """The L: [0, 10] x [0, 4] union [0, 4] x [0, 10] (closed)."""
    return (x >= 0) & (y >= 0) & (((x <= 10) & (y <= 4)) | ((x <= 4) & (y <= 10)))


def navmesh_height(x, y):
    return 0.05 * x + 0.02 * y + 1.0


def l_navmesh():
    verts, tris = [], []
    for i in range(10):
        for j in range(10):
            if not in_l(i + 0.5, j + 0.5):
                continue
            k = len(verts)
            for dx, dy in ((0, 0), (1, 0), (1, 1), (0, 1)):
                verts.append((i + dx, j + dy, navmesh_height(i + dx, j + dy)))
            tris += [(k, k + 1, k + 2), (k, k + 2, k + 3)]
    return np.array(verts), np.array(tris)


def test_navmesh_tiles_cover_the_l_and_none_is_empty():
    v, t = l_navmesh()
    heights = (0.0, 1.0, 2.0)
    limit = 3 * 9 * 9
    grids = probe_placement.fit_grids_to_navmesh(v, t, 0.5, heights, max_probes_per_grid=limit)
    assert 1 < len(grids)
    assert len({g.name for g in grids}) == len(grids)
    rng = np.random.default_rng(40)
    boxes = []
    for g in grids:
        assert np.prod(g.resolution) <= limit and g.resolution[2] == 3
        p = probe_grid.probe_positions(g)
        # probes every cell_size metres
        np.testing.assert_allclose(np.diff(p[:, 0, 0, 0]), 0.5, atol=1e-12)
        np.testing.assert_allclose(np.diff(p[0, :, 0, 1]), 0.5, atol=1e-12)
        # every probe over the navmesh is at its height above it
        on = in_l(p[:, :, 0, 0], p[:, :, 0, 1])
        assert on.any()
        above = p[..., 2] - navmesh_height(p[..., 0], p[..., 1])
        assert np.max(np.abs(above[on] - np.asarray(heights))) <= 1e-9
        lo, hi = p[0, 0, 0, :2], p[-1, -1, 0, :2]
        boxes.append((lo, hi))
        # not empty: a good share of the tile's interior lies over the L
        inner = rng.uniform(lo, hi, (2000, 2))
        assert in_l(*inner.T).mean() > 0.05
    # the empty quadrant (4, 10] x (4, 10] made at least one tile disappear: the kept tiles' area
    # is below the bounding box's, yet every point of the navmesh is inside some tile
    area = sum(np.prod(hi - lo) for lo, hi in boxes)
    assert area < 100.0 - 1.0
    pts = rng.uniform(0.0, 10.0, (20000, 2))
    pts = pts[in_l(*pts.T)]
    covered = np.zeros(len(pts), bool)
    for (lo, hi), g in zip(boxes, grids):
        xyz = np.column_stack([pts, navmesh_height(*pts.T) + 1.0])
        q = probe_grid.lattice_local(g, xyz)
        covered |= np.all(np.abs(q) <= 1.0 + 1e-12, axis=1)
        assert np.all(covered[(pts >= lo).all(1) & (pts <= hi).all(1)])
    assert covered.all()


def test_navmesh_tiles_share_boundary_columns_and_respect_small_limits():
    v, t = l_navmesh()
    grids = probe_placement.fit_grids_to_navmesh(v, t, 1.0, (0.0, 1.5), max_probes_per_grid=2 * 12)
    assert all(np.prod(g.resolution) <= 24 for g in grids)
    cols = {}
    for g in grids:
        p = probe_grid.probe_positions(g)
        for c in p.reshape(-1, 2, 3):
            key = tuple(np.round(c[0, :2], 9))
            if key in cols:                                         # shared column: same probes
                np.testing.assert_allclose(cols[key], c, atol=1e-12)
            cols[key] = c
    # the whole L's vertex lattice (every 1 m) is among the columns
    lattice = [(float(i), float(j)) for i in range(11) for j in range(11) if in_l(i, j)]
    assert set(lattice) <= set(cols)
    with pytest.raises(ValueError, match="max_probes_per_grid"):
        probe_placement.fit_grids_to_navmesh(v, t, 1.0, (0.0, 1.0, 2.0), max_probes_per_grid=11)
    with pytest.raises(ValueError, match="evenly spaced"):
        probe_placement.fit_grids_to_navmesh(v, t, 1.0, (0.5, 2.0, 5.0))


def test_navmesh_islands_in_tile_corners_keep_their_tiles_and_the_gap_is_dropped():
    """Two 1 m squares at opposite corners of a 10 m box: only the two tiles holding them remain,
    although neither square is under its tile's centre; all their columns take the squares' heights."""
    v = np.array([[0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1],
                  [9, 9, 3], [10, 9, 3], [10, 10, 3], [9, 10, 3]], float)
    t = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]])
    grids = probe_placement.fit_grids_to_navmesh(v, t, 0.5, (0.0, 1.0), max_probes_per_grid=2 * 81)
    assert len(grids) == 2
    for g, (corner, z) in zip(sorted(grids, key=lambda g: g.matrix_world[0, 3]), (((0.5, 0.5), 1.0), ((9.5, 9.5), 3.0))):
        p = probe_grid.probe_positions(g)
        lo, hi = p[0, 0, 0, :2], p[-1, -1, 0, :2]
        assert np.all(lo <= corner) and np.all(corner <= hi)
        assert not (np.all(lo <= 5.0) and np.all(hi >= 5.0))        # a tile, not the whole box
        np.testing.assert_allclose(p[..., 0, 2], z, atol=1e-12)
        np.testing.assert_allclose(p[..., 1, 2], z + 1.0, atol=1e-12)
        centre = 0.5 * (lo + hi)
        assert np.isnan(probe_placement.ray_heights(v, t, centre[None]))[0]
