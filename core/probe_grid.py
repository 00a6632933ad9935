"""Light-probe grids at run time: the talk's "Indirect Diffuse: Local probe" slides, in numpy.

"Rendering Techniques of Final Fantasy XV" (SIGGRAPH 2016): grids of probes store order-3 SH, as
a PRT transfer matrix from the sky's radiance to the probe's (sky occlusion, "fully outdoor"), as
an irradiance volume of static local lights ("fully indoor"), or both ("IV is just an additional
row to the PRT transfer matrix"). At run time the probes are lit by the current sky:

    C_i = T_i sky + local_i                                 (per probe, radiance SH, RGB)
    irradiance(p, n) = w_1 E(C_1, n) + ... + w_N E(C_N, n) + (1 - (w_1 + ... + w_N)) E(K, n)

where K is the unoccluded sky, E the cosine convolution (core.sh.sh9_irradiance), and w_i the
weights of the grids covering p: each grid fades out over a margin outside its box, and grids are
blended in priority order, a higher priority taking its share first and lower ones filling what
is left (the talk's "controls of fade-out regions" and "controls of blending priorities").

Frames. A grid is an oriented box: ``matrix_world`` maps grid-local coordinates [-1, 1]^3 to the
world (the Blender object's matrix, scale = half extent). Probes sit on a lattice that includes
the faces: probe (i, j, k) at local (-1 + 2 i / (nx - 1), ...), so interpolation is trilinear
everywhere inside. Baked SH (transfer matrices and local light) are stored in the GRID'S LOCAL
FRAME: directions relative to the grid object. A moving grid (a train wagon, an airship) therefore
needs no re-bake: the current sky is turned into the grid's frame, pushed through the transfer,
and the result turned back into the world (the talk's "Rotate SH data at run time based on
relative orientation to the sky"), using core.sh's exact SH rotation.

Terrain-following grids (the talk: grids "can be placed to fit navigation meshes or heightmaps
automatically"; core.probe_placement fits them). ``column_heights`` (nx, ny), in GRID-LOCAL z
units, lifts each lattice column: probe (i, j, k) sits at local
(x_i, y_j, -1 + 2 k / (nz - 1) + column_heights[i, j]). A point of grid-local (qx, qy, qz) has the
column offset h(qx, qy), the bilinear interpolation of column_heights at (qx, qy) (clamped to the
lattice's xy range), and LATTICE coordinates (qx, qy, qz - h): trilinear interpolation and the fade
weight both work in those (lattice_local), so the fade box follows the terrain too. With
column_heights None (or all zeros) lattice_local is grid_local and nothing changes.

Shapes: points (P, 3), normals (P, 3); SH coefficient arrays (..., 9, 3) (9 coefficients, RGB).
GLSL twin: shaders_glsl/probe_lib.glsl over the engine's packed buffer (pack_probe_buffer).
"""
from dataclasses import dataclass, field

import numpy as np

from . import sh

__all__ = ["dilate_invalid", "ProbeGrid", "probe_positions", "grid_local", "lattice_local", "column_offset",
           "grid_fade_weight", "grid_weights",
           "probe_sh", "sample_grid_sh", "irradiance", "priority_order", "pack_probe_buffer", "sun_sh",
           "PROBE_HEADER_VEC4", "MAX_ENGINE_GRIDS"]


@dataclass
class ProbeGrid:
    """One baked grid. ``transfer`` (nx, ny, nz, 9, 9) maps sky radiance SH to the probe's radiance
    SH (None: no sky term, an indoor irradiance volume); ``local`` (nx, ny, nz, 9, 3) is the radiance
    SH of the static local lights (None: none). Both in the grid's local frame.
    ``column_heights`` (nx, ny) (None: a flat box): per lattice column (i, j), an offset in
    grid-local z units added to that column's probes (a terrain-following grid, see the module
    docstring)."""
    resolution: tuple
    matrix_world: np.ndarray = field(default_factory=lambda: np.eye(4))
    priority: int = 0
    fade: tuple = (0.1, 0.1, 0.1)        # fade-out margin per axis, as a fraction of the half extent
    transfer: np.ndarray = None
    local: np.ndarray = None
    name: str = ""
    column_heights: np.ndarray = None
    sun_transfer: np.ndarray = None      # (nx, ny, nz, 9, 9): a directional lamp's light after >= 1 bounce

    def __post_init__(self):
        self.resolution = tuple(int(n) for n in self.resolution)
        if len(self.resolution) != 3 or min(self.resolution) < 2:
            raise ValueError(f"probe grid {self.name!r}: resolution must be 3 integers >= 2, got {self.resolution}")
        self.matrix_world = np.asarray(self.matrix_world, float).reshape(4, 4)
        shape = self.resolution
        if self.transfer is not None:
            self.transfer = np.asarray(self.transfer, float)
            if self.transfer.shape != (*shape, 9, 9):
                raise ValueError(f"probe grid {self.name!r}: transfer has shape {self.transfer.shape}, "
                                 f"expected {(*shape, 9, 9)}")
        if self.sun_transfer is not None:
            self.sun_transfer = np.asarray(self.sun_transfer, float)
            if self.sun_transfer.shape != (*shape, 9, 9):
                raise ValueError(f"probe grid {self.name!r}: sun transfer has shape {self.sun_transfer.shape}, "
                                 f"expected {(*shape, 9, 9)}")
        if self.local is not None:
            self.local = np.asarray(self.local, float)
            if self.local.shape != (*shape, 9, 3):
                raise ValueError(f"probe grid {self.name!r}: local light has shape {self.local.shape}, "
                                 f"expected {(*shape, 9, 3)}")
        if self.column_heights is not None:
            self.column_heights = np.asarray(self.column_heights, float)
            if self.column_heights.shape != shape[:2]:
                raise ValueError(f"probe grid {self.name!r}: column_heights has shape "
                                 f"{self.column_heights.shape}, expected {shape[:2]}")
            if not np.all(np.isfinite(self.column_heights)):
                raise ValueError(f"probe grid {self.name!r}: column_heights must be finite")

    @property
    def rotation(self):
        """The grid's orientation (3x3, scale removed): local directions -> world directions."""
        m = self.matrix_world[:3, :3]
        u, _, vt = np.linalg.svd(m)
        r = u @ vt
        return r


def probe_positions(grid):
    """World positions (nx, ny, nz, 3) of the grid's probes (the lattice includes the box faces;
    each column (i, j) lifted by column_heights[i, j] in grid-local z when the grid has them)."""
    axes = [np.linspace(-1.0, 1.0, n) for n in grid.resolution]
    local = np.stack(np.meshgrid(*axes, indexing="ij"), -1)
    if grid.column_heights is not None:
        local[..., 2] += grid.column_heights[:, :, None]
    return local @ grid.matrix_world[:3, :3].T + grid.matrix_world[:3, 3]


def grid_local(grid, points):
    """Grid-local coordinates (P, 3) of world points: inside the box each is in [-1, 1]."""
    p = np.asarray(points, float).reshape(-1, 3)
    inv = np.linalg.inv(grid.matrix_world)
    return p @ inv[:3, :3].T + inv[:3, 3]


def _column_offset_local(grid, q):
    """h (P,): bilinear interpolation of grid.column_heights at grid-local (q[:, 0], q[:, 1]),
    clamped to the lattice's xy range. Requires column_heights."""
    n = np.asarray(grid.resolution[:2])
    f = np.clip((q[:, :2] + 1.0) * 0.5 * (n - 1), 0.0, n - 1)
    i0 = np.minimum(np.floor(f).astype(int), n - 2)
    t = f - i0
    c = grid.column_heights
    tx, ty = t[:, 0], t[:, 1]
    i, j = i0[:, 0], i0[:, 1]
    return ((1.0 - tx) * (1.0 - ty) * c[i, j] + tx * (1.0 - ty) * c[i + 1, j]
            + (1.0 - tx) * ty * c[i, j + 1] + tx * ty * c[i + 1, j + 1])


def column_offset(grid, points):
    """The column offset h (P,) at world points, in grid-local z units: the bilinear interpolation
    of column_heights at the points' grid-local (x, y) (clamped to the box's xy range); zeros when
    the grid has no column_heights."""
    q = grid_local(grid, points)
    if grid.column_heights is None:
        return np.zeros(len(q))
    return _column_offset_local(grid, q)


def lattice_local(grid, points):
    """Lattice coordinates (P, 3) of world points: grid-local (qx, qy, qz - h(qx, qy)), h the column
    offset (column_offset). The probes are at the lattice nodes (-1 + 2 i / (nx - 1), ...); inside
    the terrain-following box each coordinate is in [-1, 1]. Without column_heights: grid_local."""
    q = grid_local(grid, points)
    if grid.column_heights is not None:
        q[:, 2] -= _column_offset_local(grid, q)
    return q


def grid_fade_weight(grid, points):
    """Weight (P,) of a grid at world points: 1 inside the box (its outermost probes included),
    falling linearly to 0 over the fade margin OUTSIDE each face (interpolation clamps to the
    boundary probes there), 0 beyond (the product over the three axes). A surface lying on the
    box's bottom face, the ground under a grid, gets the grid's full weight; overlapping or
    abutting grids blend across their margins instead of dipping to the sky at a shared face.
    Measured in lattice coordinates (lattice_local), so a terrain-following box fades along its
    columns."""
    q = np.abs(lattice_local(grid, points))
    fade = np.maximum(np.asarray(grid.fade, float), 1e-9)
    per_axis = np.clip((1.0 + fade - q) / fade, 0.0, 1.0)
    return np.prod(per_axis, axis=1)


def grid_weights(grids, points):
    """(G, P) blending weights of several grids at world points, in priority order: a grid takes its
    fade weight of what the higher-priority grids left, w_i = f_i (1 - sum of higher w). Equal
    priorities keep the list order. The sky keeps 1 - sum(w)."""
    p = np.asarray(points, float).reshape(-1, 3)
    order = sorted(range(len(grids)), key=lambda i: -grids[i].priority)
    w = np.zeros((len(grids), len(p)))
    left = np.ones(len(p))
    for i in order:
        w[i] = grid_fade_weight(grids[i], p) * left
        left = left - w[i]
    return w


def sun_sh(directions, irradiance, mirror=True):
    """(9, 3) radiance SH of directional lamps: sum_i E_i Y(s_i), E_i (RGB) the irradiance each
    gives a surface facing it, s_i the unit direction towards it (a delta of radiance, projected).
    Through a grid's sun transfer, their light after its first bounce (probe_sh).

    mirror (what the probes take): each lamp plus its mirror image below the horizon,
    E_i (Y(s_i) + Y(s_i')), s_i' = (x, y, -z). A probe's response R(s) to a unit sun is 0 for suns
    under the ground; the transfer gives the L2 projection of R, whose step at the horizon rings
    over the whole sky. Since Y_k(s') = +-Y_k(s) by parity, T (Y(s) + Y(s')) is exactly the L2
    projection of R(s) + R(s'), the even extension, which has no step: above the horizon it is R
    itself, smooth, and fits far better (the sky's mirrored horizon, core.probe_fit.sky_sh, is the
    same idea). It assumes the ground hides what is below the horizon, as it does in a scene
    with a ground."""
    d = np.asarray(directions, float).reshape(-1, 3)
    e = np.asarray(irradiance, float).reshape(-1, 3)
    if len(d) == 0:
        return np.zeros((9, 3))
    d = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
    out = np.einsum("pk,pc->kc", sh.sh9_basis(d), e)
    if mirror:
        out += np.einsum("pk,pc->kc", sh.sh9_basis(d * np.array([1.0, 1.0, -1.0])), e)
    return out


def probe_sh(grid, sky_coeffs, sun_coeffs=None):
    """Radiance SH (nx, ny, nz, 9, 3) of every probe, in the WORLD frame, for the current sky
    (sky_coeffs (9, 3): the sky's radiance SH in the world frame) and directional lamps
    (sun_coeffs (9, 3), sun_sh: their bounced light through the grid's sun transfer; their direct
    light is the lit passes' own, shadowed, so the sun transfer leaves it out).

    The sun transfer is band-limited in the lamp's direction (9 coefficients of a function of the
    sun direction: the L2 fit of each probe's response to a unit sun), exact for a response as
    smooth as a clamped cosine - a sunlit floor seen through a window, the ground outside - and
    blurred for a response that switches on and off with the sun's direction within a few degrees."""
    sky = np.asarray(sky_coeffs, float).reshape(9, 3)
    r = grid.rotation
    out = np.zeros((*grid.resolution, 9, 3))
    if grid.sun_transfer is not None and sun_coeffs is not None:
        sun_local = sh.sh9_rotate(np.asarray(sun_coeffs, float).reshape(9, 3), r.T)
        out += sh.sh9_transfer_apply(grid.sun_transfer, sun_local)
    if grid.transfer is not None:
        sky_local = sh.sh9_rotate(sky, r.T)            # the sky as the grid's frame sees it
        out += sh.sh9_transfer_apply(grid.transfer, sky_local)
    if grid.local is not None:
        out += grid.local
    m = sh.sh9_rotation_matrix(r)                       # back to the world frame
    return np.einsum("ij,...jc->...ic", m, out)


def _trilinear(grid, field_, points):
    """Trilinear interpolation of a per-probe field (nx, ny, nz, ...) at world points, in lattice
    coordinates (lattice_local: a terrain-following grid interpolates along its columns) (inside
    the box; points outside are clamped to it, their weight is 0 anyway)."""
    q = lattice_local(grid, points)
    n = np.asarray(grid.resolution)
    f = np.clip((q + 1.0) * 0.5 * (n - 1), 0.0, n - 1)
    i0 = np.minimum(np.floor(f).astype(int), n - 2)
    t = f - i0
    out = 0.0
    for dx in (0, 1):
        for dy in (0, 1):
            for dz in (0, 1):
                wx = t[:, 0] if dx else 1.0 - t[:, 0]
                wy = t[:, 1] if dy else 1.0 - t[:, 1]
                wz = t[:, 2] if dz else 1.0 - t[:, 2]
                v = field_[i0[:, 0] + dx, i0[:, 1] + dy, i0[:, 2] + dz]
                out = out + (wx * wy * wz).reshape((-1,) + (1,) * (v.ndim - 1)) * v
    return out


def sample_grid_sh(grid, points, sky_coeffs, probes=None):
    """Radiance SH (P, 9, 3) of the grid at world points (trilinear between probes), world frame.
    ``probes``: probe_sh(grid, sky) when already computed (once per frame, not per point)."""
    if probes is None:
        probes = probe_sh(grid, sky_coeffs)
    return _trilinear(grid, probes, points)


def irradiance(grids, points, normals, sky_coeffs, probes=None, ambient_coeffs=None):
    """The talk's blend: sum_i w_i E(C_i, n) + (1 - sum_i w_i) E(K, n), RGB (P, 3).

    grids: ProbeGrid list; sky_coeffs (9, 3): the current sky's radiance SH (world frame) that the
    probes' transfers take (core.probe_fit.sky_sh, horizon="mirror"); ambient_coeffs: K, the
    unoccluded sky for points outside every grid (default: sky_coeffs); probes: optional list of
    probe_sh results, one per grid."""
    p = np.asarray(points, float).reshape(-1, 3)
    n = np.asarray(normals, float).reshape(-1, 3)
    sky = np.asarray(sky_coeffs, float).reshape(9, 3)
    ambient = sky if ambient_coeffs is None else np.asarray(ambient_coeffs, float).reshape(9, 3)
    w = grid_weights(grids, p)
    out = (1.0 - w.sum(0))[:, None] * sh.sh9_irradiance(ambient, n)
    for g, grid in enumerate(grids):
        inside = w[g] > 0.0
        if not np.any(inside):
            continue
        c = sample_grid_sh(grid, p[inside], sky, None if probes is None else probes[g])
        e = np.einsum("pic,pi->pc", c * sh.sh9_cosine_lobe()[None, :, None], sh.sh9_basis(n[inside]))
        out[inside] += w[g][inside, None] * e
    return out


def dilate_invalid(field, valid, passes=4):
    """Replace the probes found inside geometry by the mean of their valid 26-neighbours (what
    EEVEE's validity threshold and dilation do): field (nx, ny, nz, ...), valid (nx, ny, nz) bool.
    Repeated up to ``passes`` times so a thick wall fills from its faces inwards; probes with no
    valid neighbour within that reach keep their value. Returns a new array."""
    out = np.array(field, float, copy=True)
    ok = np.asarray(valid, bool).copy()
    res = ok.shape
    for _ in range(passes):
        todo = np.argwhere(~ok)
        if len(todo) == 0:
            break
        filled = []
        for idx in todo:
            lo = np.maximum(idx - 1, 0)
            hi = np.minimum(idx + 2, res)
            block_ok = ok[lo[0]:hi[0], lo[1]:hi[1], lo[2]:hi[2]]
            if block_ok.any():
                block = out[lo[0]:hi[0], lo[1]:hi[1], lo[2]:hi[2]]
                out[tuple(idx)] = block[block_ok].mean(axis=0)
                filled.append(tuple(idx))
        if not filled:
            break
        for idx in filled:
            ok[idx] = True
    return out


# --------------------------------------------------------------------------------------------
# The engine's probe buffer (shaders_glsl/probe_lib.glsl reads it; this is its layout's one writer)
# --------------------------------------------------------------------------------------------

PROBE_HEADER_VEC4 = 8      # per grid: world_to_grid (4 columns), (nx, ny, nz, sh row), (fade, heights row), 2 spare
MAX_ENGINE_GRIDS = 64      # the shader's loop bound


def priority_order(grids):
    """Indices of `grids` in blending order: higher priority first, equal priorities in list order
    (what grid_weights does)."""
    return sorted(range(len(grids)), key=lambda i: -grids[i].priority)


def pack_probe_buffer(grids, probes):
    """The engine's `probe_buf` as (N, 4) float32 rows (vec4): row 0 = (grid count, 0, 0, 0); then
    per grid, in priority order (priority_order), PROBE_HEADER_VEC4 rows: the columns of
    inv(matrix_world) (world -> grid-local), (nx, ny, nz, first SH row), (fade xyz, first heights
    row or -1); then each grid's column heights (nx * ny floats, 4 per row, index i + nx j) and its
    probes' world-frame radiance SH (9 rows per probe, probe i + nx (j + ny k), RGB in xyz).
    ``probes``: probe_sh(grid, sky) per grid (list order). Offsets are exact in float32 up to 2^24
    rows. At most MAX_ENGINE_GRIDS grids (the rest are dropped: the caller warns)."""
    order = priority_order(grids)[:MAX_ENGINE_GRIDS]
    head = 1 + PROBE_HEADER_VEC4 * len(order)
    header = np.zeros((head, 4))
    header[0, 0] = len(order)
    blocks = []
    row = head
    for slot, gi in enumerate(order):
        g = grids[gi]
        h0 = 1 + PROBE_HEADER_VEC4 * slot
        header[h0:h0 + 4] = np.linalg.inv(g.matrix_world).T          # column c in row h0 + c
        heights_row = -1
        if g.column_heights is not None:
            h = np.asarray(g.column_heights, float).T.ravel()       # index i + nx j
            pad = np.zeros(-(-len(h) // 4) * 4)
            pad[:len(h)] = h
            heights_row = row
            blocks.append(pad.reshape(-1, 4))
            row += len(pad) // 4
        c = np.asarray(probes[gi], float).transpose(2, 1, 0, 3, 4).reshape(-1, 3)   # (k, j, i) major -> i fastest
        sh_row = row
        blocks.append(np.concatenate([c, np.ones((len(c), 1))], 1))
        row += len(c)
        header[h0 + 4] = (*g.resolution, sh_row)
        header[h0 + 5] = (*np.asarray(g.fade, float), heights_row)
    return np.concatenate([header] + blocks).astype(np.float32)
