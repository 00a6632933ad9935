"""A texture atlas for meshes without a UV map: every polygon gets its own square cell.

The engine bakes node subgraphs it cannot compile (procedural textures) with Cycles into a texture
over the mesh's UVs (addon/node_bake.py). A mesh without a UV map gets these UVs instead, in the
bake and in the engine alike: both call `polygon_atlas` on the same evaluated mesh, so a corner's
atlas UV is a function of the mesh only. Each polygon is projected onto its own plane and scaled
uniformly into a cell of a ceil(sqrt(P)) x ceil(sqrt(P)) grid, inset by `inset` of the cell so the
bake's margin never bleeds into a neighbour. Resolution per polygon is therefore uneven (a large
quad gets as many texels as a small one): an approximation, which the engine says it is.
"""
import math

import numpy as np


def grid_side(n_polygons):
    return max(1, int(math.ceil(math.sqrt(max(int(n_polygons), 1)))))


def texels_per_cell(n_polygons, size):
    """The width in texels of one polygon's cell in a `size` x `size` atlas."""
    return size / grid_side(n_polygons)


def polygon_atlas(loop_positions, loop_polygons, polygon_normals, inset=0.12):
    """(L, 2) float32 UVs per loop: loop_positions (L, 3), loop_polygons (L,) the polygon of each
    loop, polygon_normals (P, 3). Every value is finite and inside [0, 1]."""
    p = np.asarray(loop_positions, np.float64).reshape(-1, 3)
    poly = np.asarray(loop_polygons, np.int64).reshape(-1)
    nrm = np.asarray(polygon_normals, np.float64).reshape(-1, 3)
    n_poly = len(nrm)
    if len(p) == 0:
        return np.zeros((0, 2), np.float32)
    p = np.where(np.isfinite(p), p, 0.0)
    nrm = np.where(np.isfinite(nrm), nrm, 0.0)
    length = np.linalg.norm(nrm, axis=1, keepdims=True)
    nrm = np.where(length > 1e-12, nrm / np.maximum(length, 1e-300), np.array([[0.0, 0.0, 1.0]]))
    helper = np.where(np.abs(nrm[:, 2:3]) < 0.9, np.array([[0.0, 0.0, 1.0]]), np.array([[1.0, 0.0, 0.0]]))
    t = np.cross(helper, nrm)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    b = np.cross(nrm, t)
    u = np.einsum("ij,ij->i", p, t[poly])
    v = np.einsum("ij,ij->i", p, b[poly])
    lo_u = np.full(n_poly, np.inf)
    lo_v = np.full(n_poly, np.inf)
    hi_u = np.full(n_poly, -np.inf)
    hi_v = np.full(n_poly, -np.inf)
    np.minimum.at(lo_u, poly, u)
    np.minimum.at(lo_v, poly, v)
    np.maximum.at(hi_u, poly, u)
    np.maximum.at(hi_v, poly, v)
    extent = np.maximum(hi_u - lo_u, hi_v - lo_v)
    extent = np.where(np.isfinite(extent) & (extent > 1e-30), extent, 1.0)
    side = grid_side(n_poly)
    cell = 1.0 / side
    usable = cell * (1.0 - 2.0 * inset)
    col = poly % side
    row = poly // side
    fu = (u - lo_u[poly]) / extent[poly]
    fv = (v - lo_v[poly]) / extent[poly]
    out = np.empty((len(p), 2), np.float64)
    out[:, 0] = (col + inset) * cell + fu * usable
    out[:, 1] = (row + inset) * cell + fv * usable
    return np.clip(out, 0.0, 1.0).astype(np.float32)
