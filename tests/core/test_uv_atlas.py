"""core.uv_atlas: the polygon atlas node bakes use on meshes without a UV map."""
import numpy as np

from core import uv_atlas


def _quads(n, rng):
    """n random planar quads (loops, polygon of each loop, normals)."""
    centres = rng.uniform(-5, 5, (n, 3))
    normals = rng.normal(size=(n, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    t = np.cross(normals, rng.normal(size=(n, 3)))
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    b = np.cross(normals, t)
    sx, sy = rng.uniform(0.01, 3, n), rng.uniform(0.01, 3, n)
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], float)
    loops = centres[:, None] + corners[None, :, :1] * (sx[:, None, None] * t[:, None]) \
        + corners[None, :, 1:] * (sy[:, None, None] * b[:, None])
    return loops.reshape(-1, 3), np.repeat(np.arange(n), 4), normals


def test_every_polygon_lies_in_its_own_cell_inside_the_unit_square():
    rng = np.random.default_rng(3)
    for n in (1, 2, 6, 37, 500):
        loops, poly, normals = _quads(n, rng)
        uv = uv_atlas.polygon_atlas(loops, poly, normals)
        assert uv.shape == (4 * n, 2) and uv.dtype == np.float32
        assert np.isfinite(uv).all() and uv.min() >= 0.0 and uv.max() <= 1.0
        side = uv_atlas.grid_side(n)
        cell = np.floor(uv.astype(np.float64) * side).astype(int)
        assert (cell[:, 0] + side * cell[:, 1] == poly).all()
        # the inset keeps every polygon clear of its cell's border (the bake's margin)
        frac = uv * side - cell
        assert frac.min() >= 0.12 - 1e-5 and frac.max() <= 0.88 + 1e-5


def test_the_projection_keeps_the_polygon_shape():
    rng = np.random.default_rng(4)
    loops, poly, normals = _quads(20, rng)
    uv = uv_atlas.polygon_atlas(loops, poly, normals).astype(np.float64).reshape(20, 4, 2)
    p = loops.reshape(20, 4, 3)
    # a uniform scale: the ratio of the two edge lengths is kept
    r3 = np.linalg.norm(p[:, 1] - p[:, 0], axis=1) / np.linalg.norm(p[:, 2] - p[:, 1], axis=1)
    r2 = np.linalg.norm(uv[:, 1] - uv[:, 0], axis=1) / np.linalg.norm(uv[:, 2] - uv[:, 1], axis=1)
    assert np.allclose(r2, r3, rtol=1e-4)


def test_degenerate_and_non_finite_input_gives_finite_uvs():
    loops = np.array([[0, 0, 0], [0, 0, 0], [0, 0, 0], [np.nan, 1, np.inf], [1, 0, 0], [0, 1, 0]], float)
    poly = np.array([0, 0, 0, 1, 1, 1])
    normals = np.array([[0, 0, 0], [np.nan, 0, 1]], float)
    uv = uv_atlas.polygon_atlas(loops, poly, normals)
    assert np.isfinite(uv).all() and uv.min() >= 0 and uv.max() <= 1
    assert uv_atlas.polygon_atlas(np.zeros((0, 3)), np.zeros(0, int), np.zeros((0, 3))).shape == (0, 2)
