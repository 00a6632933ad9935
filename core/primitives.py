"""Triangle meshes for geometry a rasteriser cannot draw as it is: hair curves as tubes and point
clouds as spheres, the shapes Cycles intersects (its "3D curves" hair and its point spheres).

`tube_mesh` sweeps a ring of `sides` vertices along each curve's polyline (its control points),
the ring's frame carried along the curve by rotation-minimising double reflection (Wang, Juttler,
Zheng and Liu 2008, "Computation of rotation minimizing frames"), so a bent or twisting hair keeps
its width; the normals are the ring's own directions (a smooth tube). `sphere_mesh` places a unit
icosphere (an icosahedron, optionally subdivided once) at every point. Both polygons are scaled
to the round shape's mean silhouette (Cauchy: a convex body's mean projected area is a quarter of
its surface), so the drawn coverage and brightness match Cycles' round ones on average: the ring
by pi / (n sin(pi / n)) (its mean width = perimeter / pi = the circle's 2 r), the icosphere by
sqrt(4 pi / its area). Triangles wind counter-clockwise seen from outside. Pure numpy.
"""
import numpy as np

# Cycles' radii where a Curves or PointCloud data-block has no `radius` attribute
# (intern/cycles/blender/curves.cpp: 0.005; pointcloud.cpp: 0.01)
DEFAULT_CURVE_RADIUS = 0.005
DEFAULT_POINT_RADIUS = 0.01
TUBE_SIDES = 6
SPHERE_FINE_LIMIT = 20000        # more points than this: plain icosahedra (20 triangles a point)


def _normalise(v, fallback=None):
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    out = v / np.maximum(n, 1e-30)
    if fallback is not None:
        out = np.where(n > 1e-20, out, fallback)
    return out


def _any_perpendicular(t):
    """A unit vector perpendicular to each unit row of t."""
    axis = np.zeros_like(t)
    axis[np.arange(len(t)), np.argmin(np.abs(t), axis=1)] = 1.0
    return _normalise(np.cross(t, axis))


def tube_mesh(points, radius, offsets, sides=TUBE_SIDES, caps=True):
    """Tubes along polylines: curve i runs through points[offsets[i]:offsets[i + 1]] with a
    radius per point, and with `caps` a sphere at both ends (Cycles' round curves are a swept
    sphere). Returns (positions (3T, 3), normals (3T, 3), curve index per triangle (T,)); curves
    with fewer than two points or no radius give no triangles."""
    points = np.asarray(points, np.float64).reshape(-1, 3)
    radius = np.asarray(radius, np.float64).reshape(-1)
    offsets = np.asarray(offsets, np.int64)
    counts = np.diff(offsets)
    keep = np.flatnonzero(counts >= 2)
    empty = (np.zeros((0, 3), np.float32), np.zeros((0, 3), np.float32), np.zeros(0, np.int64))
    if len(keep) == 0:
        return empty
    m = int(counts[keep].max())
    c = len(keep)
    j = np.arange(m)
    valid = j[None, :] < counts[keep][:, None]                         # (C, M)
    idx = np.where(valid, offsets[keep][:, None] + j[None, :], offsets[keep][:, None])
    last = offsets[keep] + counts[keep] - 1
    idx = np.where(valid, idx, last[:, None])                           # pad with the last point
    p = points[idx]                                                     # (C, M, 3)
    r = radius[idx]
    # tangents: central differences inside, one-sided at the ends
    nxt = p[:, np.minimum(j + 1, m - 1)]
    prv = p[:, np.maximum(j - 1, 0)]
    t = nxt - prv
    t[:, 0] = p[:, 1] - p[:, 0]
    end = counts[keep] - 1
    rows = np.arange(c)
    t[rows, end] = p[rows, end] - p[rows, end - 1]
    t = _normalise(t)
    # rotation-minimising frames by double reflection
    u = np.empty_like(p)
    u[:, 0] = _any_perpendicular(_normalise(t[:, 0], np.array([0.0, 0.0, 1.0])))
    for k in range(m - 1):
        v1 = p[:, k + 1] - p[:, k]
        c1 = np.maximum(np.sum(v1 * v1, -1, keepdims=True), 1e-30)
        r_l = u[:, k] - (2.0 / c1) * np.sum(v1 * u[:, k], -1, keepdims=True) * v1
        t_l = t[:, k] - (2.0 / c1) * np.sum(v1 * t[:, k], -1, keepdims=True) * v1
        v2 = t[:, k + 1] - t_l
        c2 = np.sum(v2 * v2, -1, keepdims=True)
        nu = r_l - np.where(c2 > 1e-30, 2.0 / np.maximum(c2, 1e-30), 0.0) * np.sum(v2 * r_l, -1, keepdims=True) * v2
        # keep it exactly perpendicular to the tangent (Gram-Schmidt) and unit
        nu = nu - np.sum(nu * t[:, k + 1], -1, keepdims=True) * t[:, k + 1]
        u[:, k + 1] = _normalise(nu, u[:, k])
    w = np.cross(t, u)
    theta = 2.0 * np.pi * np.arange(sides) / sides
    ring = np.cos(theta)[None, None, :, None] * u[:, :, None] + np.sin(theta)[None, None, :, None] * w[:, :, None]
    scale = np.pi / (sides * np.sin(np.pi / sides))                   # the circle's mean width
    verts = p[:, :, None] + (scale * r)[:, :, None, None] * ring                 # (C, M, S, 3)
    # two triangles per segment and side, where the segment exists and has a radius
    seg = valid[:, 1:] & (np.maximum(r[:, :-1], r[:, 1:]) > 0.0)        # (C, M-1)
    k0 = np.arange(sides)
    k1 = (k0 + 1) % sides
    a = (slice(None), slice(0, m - 1))
    b = (slice(None), slice(1, m))
    tri_v = np.stack([
        np.stack([verts[a][:, :, k0], verts[a][:, :, k1], verts[b][:, :, k0]], axis=3),
        np.stack([verts[a][:, :, k1], verts[b][:, :, k1], verts[b][:, :, k0]], axis=3),
    ], axis=3)                                                           # (C, M-1, S, 2, 3, 3)
    tri_n = np.stack([
        np.stack([ring[a][:, :, k0], ring[a][:, :, k1], ring[b][:, :, k0]], axis=3),
        np.stack([ring[a][:, :, k1], ring[b][:, :, k1], ring[b][:, :, k0]], axis=3),
    ], axis=3)
    sel = np.broadcast_to(seg[:, :, None, None], tri_v.shape[:4])
    curve = np.broadcast_to(keep[:, None, None, None], tri_v.shape[:4])
    positions = tri_v[sel].reshape(-1, 3).astype(np.float32)
    normals = tri_n[sel].reshape(-1, 3).astype(np.float32)
    owner = curve[sel].astype(np.int64)
    if caps:
        ends = np.concatenate([offsets[keep], last])
        cap_p, cap_n, cap_i = sphere_mesh(points[ends], radius[ends], level=0)
        positions = np.concatenate([positions, cap_p])
        normals = np.concatenate([normals, cap_n])
        owner = np.concatenate([owner, np.concatenate([keep, keep])[cap_i]])
    return positions, normals, owner


def icosphere(level=1):
    """(vertices (V, 3) unit, faces (F, 3) counter-clockwise from outside) of an icosahedron
    subdivided `level` times."""
    g = (1.0 + 5.0 ** 0.5) / 2.0
    v = [(-1, g, 0), (1, g, 0), (-1, -g, 0), (1, -g, 0), (0, -1, g), (0, 1, g), (0, -1, -g), (0, 1, -g),
         (g, 0, -1), (g, 0, 1), (-g, 0, -1), (-g, 0, 1)]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4), (11, 10, 2),
         (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5),
         (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    verts = [np.array(x, np.float64) / np.linalg.norm(x) for x in v]
    faces = f
    for _ in range(level):
        cache = {}

        def mid(i, k):
            key = (min(i, k), max(i, k))
            if key not in cache:
                m = verts[i] + verts[k]
                verts.append(m / np.linalg.norm(m))
                cache[key] = len(verts) - 1
            return cache[key]
        new = []
        for a, b, c in faces:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            new += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = new
    return np.array(verts), np.array(faces, np.int64)


def sphere_mesh(centres, radius, level=1):
    """Spheres of `radius` (per point) at `centres` (N, 3). Returns (positions (3T, 3), normals
    (3T, 3), point index per triangle (T,)); points with no radius give no triangles."""
    centres = np.asarray(centres, np.float64).reshape(-1, 3)
    radius = np.asarray(radius, np.float64).reshape(-1)
    keep = np.flatnonzero(radius > 0.0)
    verts, faces = icosphere(level)
    corner = verts[faces.ravel()]                                       # (3F, 3)
    tri = corner.reshape(-1, 3, 3)
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum()
    scale = np.sqrt(4.0 * np.pi / area)                                 # the sphere's mean silhouette
    positions = centres[keep][:, None] + (scale * radius[keep])[:, None, None] * corner[None]
    normals = np.broadcast_to(corner[None], positions.shape)
    point = np.repeat(keep, len(faces))
    return (positions.reshape(-1, 3).astype(np.float32), np.ascontiguousarray(normals.reshape(-1, 3), np.float32),
            point.astype(np.int64))
