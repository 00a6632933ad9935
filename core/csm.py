"""Cascaded shadow maps for the sun: split depths, stable (bounding-sphere, texel-snapped) cascades.

"Rendering Techniques of Final Fantasy XV" (SIGGRAPH 2016) lists "Cascaded Shadow maps" among the
engine's basic features. The camera's view depth range [near, far] is cut at the split depths of
the practical split scheme (Zhang, Sun, Xu & Lo 2006, "Parallel-split shadow maps for large-scale
virtual environments", VRCIA), a blend of the logarithmic and the uniform split,

    d_i = lam near (far / near)^(i / n) + (1 - lam) (near + (far - near) i / n),   i = 0..n

and each slice gets its own orthographic shadow map. For stability (Valient 2008, "Stable
rendering of cascaded shadow maps", ShaderX6; the DirectX "Common techniques to improve shadow
depth maps" article): the map covers the BOUNDING SPHERE of the slice's 8 corners, computed in
view space, so its size does not change when the camera turns or moves (only the projection and
the splits set it), and the sphere centre is snapped to the shadow-map texel grid in light space,
so a moving camera shifts the map by whole texels and the shadow edges do not shimmer.

Conventions
-----------
Matrices are 4x4 float64, column vectors (p_clip = proj @ view @ p_world), OpenGL clip space with
NDC z in [-1, 1]. Camera view space looks down -z with +y up, view depth d = -z_view > 0. The
camera projection may be a perspective (with off-centre shift proj[0, 2], proj[1, 2]) or an
orthographic one. ``sun_dir_world`` points TO the sun; the light looks along -sun_dir_world.

Light frame: light view space has +z = sun_dir (the light camera looks down its -z, along the
sun's rays), +x = normalize(up x sun_dir), +y = sun_dir x x, with up the world +z (Blender's up)
or, within ~2.6 deg of the zenith / nadir, the world +y; the frame depends on the sun only.

Cascade i (sphere centre c and radius r of its slice, texel count ``resolution``): the half size
of the map is h = r resolution / (resolution - 2), so one texel t = 2 h / resolution is the slack
h - r that absorbs the snap (at most t / 2 per axis). The centre's light-space x, y are rounded to
multiples of t; the light view puts the snapped centre on its axis and its eye at r + margin
towards the sun from the centre, and the projection is ortho(-h, h, -h, h, 0, 2 r + margin): the
slice lies inside [-1, 1]^3, with ``caster_margin`` of extra room towards the sun for casters
outside the view (terrain or buildings behind the camera). A world point's shadow-map texel
coordinate is u = (ndc_x + 1) / 2 resolution = (x_light - s_x) / t + resolution / 2 with x_light
its light-frame coordinate and s_x the snapped centre, a multiple of t: a moving camera changes u
by whole texels only, so the world grid of texels stays put. Pure numpy, float64.
"""
import functools
import itertools
import math

import numpy as np

__all__ = [
    "cascade_splits", "frustum_corners_view", "frustum_corners_world", "bounding_sphere", "slice_sphere",
    "light_rotation", "ortho", "cascade_matrices", "select_cascade",
]

_ZENITH_COS = 0.999           # |sun . world z| above this: use world +y as the light frame's up
_SPHERE_TOL = 1e-9            # tolerance of "all points inside" for the unit-size points of bounding_sphere


def cascade_splits(near, far, n=4, lam=0.75):
    """The n + 1 split depths of the practical split scheme (module docstring): lam = 0 uniform,
    lam = 1 logarithmic; starts exactly at near and ends exactly at far."""
    near, far, n, lam = float(near), float(far), int(n), float(lam)
    if not (0.0 < near < far < math.inf) or n < 1 or not (0.0 <= lam <= 1.0):
        raise ValueError(f"need 0 < near < far < inf, n >= 1, 0 <= lam <= 1; got {near}, {far}, {n}, {lam}")
    t = np.arange(n + 1, dtype=np.float64) / n
    d = lam * near * (far / near) ** t + (1.0 - lam) * (near + (far - near) * t)
    d[0], d[-1] = near, far
    return d


def _unproject(inv_m, ndc):
    h = np.concatenate([ndc, np.ones(ndc.shape[:-1] + (1,))], axis=-1) @ inv_m.T
    return h[..., :3] / h[..., 3:]


# corner k = 4 j + i: j = 0 at depth d0, 1 at d1; i over NDC (x, y) = (-1,-1), (1,-1), (-1,1), (1,1)
_CORNER_XY = np.array([[-1.0, -1.0], [1.0, -1.0], [-1.0, 1.0], [1.0, 1.0]])


def frustum_corners_view(proj, d0, d1):
    """The 8 VIEW-space corners (8, 3) of the camera frustum between view depths d0 and d1; corner
    k = 4 j + i has depth d0 (j = 0) or d1 (j = 1) and lies on the ray of NDC (x, y) =
    (-1, -1), (1, -1), (-1, 1), (1, 1) for i = 0..3. Each corner ray is found from the
    unprojections at NDC z = -1 and 0 (finite for any perspective, shifted or orthographic
    projection, also an infinite far plane) and followed linearly to the wanted depth."""
    inv_p = np.linalg.inv(np.asarray(proj, dtype=np.float64))
    q0 = _unproject(inv_p, np.concatenate([_CORNER_XY, -np.ones((4, 1))], axis=1))
    q1 = _unproject(inv_p, np.concatenate([_CORNER_XY, np.zeros((4, 1))], axis=1))
    e0, e1 = -q0[:, 2:], -q1[:, 2:]
    b = (q1 - q0) / (e1 - e0)                         # d(point) / d(depth), b_z = -1
    a = q0 - b * e0
    return np.concatenate([a + b * float(d0), a + b * float(d1)], axis=0)


def frustum_corners_world(inv_view_proj, d0, d1, proj):
    """The 8 WORLD-space corners (8, 3) of the camera frustum slice between view depths d0 and d1,
    in the order of :func:`frustum_corners_view`. inv_view_proj = inv(proj @ view); ``proj`` is
    needed to turn depths into points (the inverse view is inv_view_proj @ proj)."""
    proj = np.asarray(proj, dtype=np.float64)
    inv_view = np.asarray(inv_view_proj, dtype=np.float64) @ proj
    v = frustum_corners_view(proj, d0, d1)
    h = np.concatenate([v, np.ones((8, 1))], axis=1) @ inv_view.T
    return h[:, :3] / h[:, 3:]


def _circumspheres(p, subsets):
    """Smallest spheres through each subset of k points (subsets (M, k) indices into p (N, 3)),
    centre in the subset's affine hull: (centres (M, 3), radii (M,)), NaN for degenerate subsets."""
    q = p[subsets]                                     # (M, k, 3)
    e = q[:, 1:] - q[:, :1]                            # (M, k - 1, 3)
    g = 2.0 * np.einsum("mid,mjd->mij", e, e)
    rhs = np.einsum("mid,mid->mi", e, e)
    det = np.linalg.det(g)
    ok = np.abs(det) > 1e-12                           # points of unit size (see bounding_sphere)
    a = np.zeros_like(rhs)
    if ok.any():
        a[ok] = np.linalg.solve(g[ok], rhs[ok][..., None])[..., 0]
    centres = q[:, 0] + np.einsum("mi,mid->md", a, e)
    radii = np.linalg.norm(q[:, 0] - centres, axis=1)
    centres[~ok], radii[~ok] = np.nan, np.nan
    return centres, radii


@functools.lru_cache(maxsize=8)
def _support_subsets(n):
    """All subsets of 2, 3 and 4 of n point indices, grouped by size: a tuple of (M_k, k) arrays."""
    return tuple(np.array(list(itertools.combinations(range(n), k)), dtype=np.intp).reshape(-1, k)
                 for k in (2, 3, 4))


def bounding_sphere(points):
    """Exact minimal enclosing sphere (centre (3,), radius) of a few points (N, 3), N <= ~12: the
    smallest of the spheres through 2-4 support points that contains all points (the minimal ball
    is always one of those). Deterministic, so the same view-space corners give the same sphere."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if not np.all(np.isfinite(p)):
        raise ValueError("bounding_sphere needs finite points")
    origin = p.mean(axis=0)
    scale = float(np.abs(p - origin).max())
    if len(p) == 1 or scale == 0.0:
        return p[0].copy(), 0.0
    q = (p - origin) / scale                           # unit size: the degeneracy test is scale-free
    best_c, best_r = None, math.inf
    for subsets in _support_subsets(len(q)):
        if subsets.size == 0:
            continue
        centres, radii = _circumspheres(q, subsets)
        dist = np.linalg.norm(q[None, :, :] - centres[:, None, :], axis=-1)
        with np.errstate(invalid="ignore"):
            fits = np.all(dist <= radii[:, None] + _SPHERE_TOL, axis=1) & (radii < best_r)
        if fits.any():
            i = np.nonzero(fits)[0][np.argmin(radii[fits])]
            best_c, best_r = centres[i], float(radii[i])
    centre = origin + best_c * scale
    return centre, float(np.linalg.norm(p - centre, axis=1).max())   # contains every point exactly


@functools.lru_cache(maxsize=64)
def _slice_sphere_cached(proj_bytes, d0, d1):
    c, r = bounding_sphere(frustum_corners_view(np.frombuffer(proj_bytes).reshape(4, 4), d0, d1))
    c.setflags(write=False)
    return c, r


def slice_sphere(proj, d0, d1):
    """View-space bounding sphere (centre (3,), radius) of the camera frustum slice [d0, d1]: a
    function of the projection and the depths only (cached), hence the stable cascade size."""
    proj = np.ascontiguousarray(proj, dtype=np.float64)
    return _slice_sphere_cached(proj.tobytes(), float(d0), float(d1))


def light_rotation(sun_dir_world):
    """3x3 rotation, rows = the light frame's x, y, z axes in world coordinates (z = sun_dir)."""
    z = np.asarray(sun_dir_world, dtype=np.float64).reshape(3)
    n = np.linalg.norm(z)
    if not n > 0.0:
        raise ValueError("sun_dir_world must be a non-zero vector")
    z = z / n
    up = np.array([0.0, 0.0, 1.0]) if abs(z[2]) < _ZENITH_COS else np.array([0.0, 1.0, 0.0])
    x = np.cross(up, z)
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z])


def ortho(left, right, bottom, top, near, far):
    """OpenGL orthographic projection (glOrtho): view z = -near -> NDC -1, z = -far -> NDC +1."""
    m = np.eye(4)
    m[0, 0], m[1, 1], m[2, 2] = 2.0 / (right - left), 2.0 / (top - bottom), -2.0 / (far - near)
    m[0, 3] = -(right + left) / (right - left)
    m[1, 3] = -(top + bottom) / (top - bottom)
    m[2, 3] = -(far + near) / (far - near)
    return m


def cascade_matrices(view, proj, sun_dir_world, splits, resolution=1024, caster_margin=200.0):
    """Light view and projection of each cascade (module docstring).

    view, proj: the camera's 4x4 matrices; sun_dir_world (3,) towards the sun; splits (n + 1,) view
    depths (:func:`cascade_splits`); resolution: shadow-map texels per side (>= 4); caster_margin:
    extra depth range towards the sun in world units (scalar or one per cascade).
    Returns (cascades, texel_sizes): a list of n (light_view, light_proj) 4x4 pairs, and the world
    size of one shadow-map texel per cascade (n,).
    """
    view = np.asarray(view, dtype=np.float64)
    proj = np.asarray(proj, dtype=np.float64)
    splits = np.asarray(splits, dtype=np.float64).reshape(-1)
    resolution = int(resolution)
    if resolution < 4 or splits.size < 2 or np.any(np.diff(splits) <= 0.0):
        raise ValueError("need resolution >= 4 and increasing splits (at least two)")
    n = splits.size - 1
    margin = np.broadcast_to(np.asarray(caster_margin, dtype=np.float64), (n,))
    if np.any(margin < 0.0):
        raise ValueError("caster_margin must be >= 0")
    rot = light_rotation(sun_dir_world)
    inv_view = np.linalg.inv(view)
    cascades, texels = [], np.empty(n)
    for i in range(n):
        c_view, r = slice_sphere(proj, splits[i], splits[i + 1])
        r = max(r, 1e-9)
        c_world = inv_view[:3, :3] @ c_view + inv_view[:3, 3]
        h = r * resolution / (resolution - 2)
        t = 2.0 * h / resolution
        c_light = rot @ c_world
        snapped = np.array([np.round(c_light[0] / t) * t, np.round(c_light[1] / t) * t,
                            c_light[2] + r + margin[i]])
        light_view = np.eye(4)
        light_view[:3, :3] = rot
        light_view[:3, 3] = -snapped
        cascades.append((light_view, ortho(-h, h, -h, h, 0.0, 2.0 * r + margin[i])))
        texels[i] = t
    return cascades, texels


def select_cascade(d, splits):
    """Cascade index of view depth d: i with splits[i] <= d < splits[i + 1] (d < splits[0] gives 0,
    d == splits[-1] the last cascade, d > splits[-1] gives -1). Vectorised; a scalar gives an int."""
    splits = np.asarray(splits, dtype=np.float64).reshape(-1)
    d = np.asarray(d, dtype=np.float64)
    i = np.clip(np.searchsorted(splits, d, side="right") - 1, 0, splits.size - 2)
    i = np.where(d > splits[-1], -1, i).astype(np.int64)
    return int(i) if i.ndim == 0 else i
