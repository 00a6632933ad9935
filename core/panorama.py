"""Panoramic cameras as a rasteriser draws them: the camera's view directions per pixel, the cube
faces that see them, and the resampling of those faces into the panorama.

The projections are Blender 5.3's (EEVEE's eevee_camera_lib.glsl, adapted from Cycles'
kernel/camera/projection.h, in Blender's camera space: -Z forward, +Y up, +X right), each taking
the pixel's position in the full frame uv in [0, 1]^2 (v up) plus the camera's shift:

    EQUIRECTANGULAR           (phi, theta) = uv * (lon_min - lon_max, lat_min - lat_max)
                              + (pi/2 - lon_min, pi/2 - lat_min); (sin t cos p, cos t, -sin t sin p)
    FISHEYE_EQUIDISTANT       r = |2 uv - 1| <= 1, theta = r fov / 2
    FISHEYE_EQUISOLID         r = |(uv - 1/2) sensor| <= 2 lens sin(fov / 4), theta = 2 asin(r / 2 lens)
    FISHEYE_LENS_POLYNOMIAL   theta = -(k0 + k1 r + k2 r^2 + k3 r^3 + k4 r^4), |theta| <= fov / 2
    MIRRORBALL                the reflection of +Z about the ball's normal at 2 uv - 1
    EQUIANGULAR_CUBEMAP_FACE  (-tan((1/2 - u) pi/2), tan((v - 1/2) pi/2), -1)
    CENTRAL_CYLINDRICAL       (-sin t, h, -cos t), t from -u_min to -u_max, h from v_min / radius to
                              v_max / radius

(the fisheyes' direction is (cos phi sin theta, sin phi sin theta, -cos theta), phi the angle of the
sensor position); a pixel outside the lens sees nothing (direction 0). The sensor of the fisheyes
is the camera's, fitted to the frame as EEVEE and Cycles fit it (`fisheye_sensor`).

The engine draws the scene into the cube faces the pixels look through (`CUBE_FACES`, each a
square perspective view of a little more than 90 degrees so bilinear lookups near a face edge
stay inside it) and samples them per pixel (`sample_faces`), the way EEVEE 5.x draws panoramas.
"""
import dataclasses
import math

import numpy as np

PANORAMA_TYPES = ("EQUIRECTANGULAR", "FISHEYE_EQUIDISTANT", "FISHEYE_EQUISOLID", "FISHEYE_LENS_POLYNOMIAL",
                  "MIRRORBALL", "EQUIANGULAR_CUBEMAP_FACE", "CENTRAL_CYLINDRICAL")
FACE_MARGIN_PX = 2.0        # each face sees this many pixels beyond 90 degrees on every side


@dataclasses.dataclass
class PanoramaParams:
    kind: str = "EQUIRECTANGULAR"
    fov: float = math.pi                    # fisheye_fov (radians)
    lens: float = 10.5                      # fisheye_lens (mm)
    sensor: tuple = (36.0, 24.0)            # fitted sensor (mm): fisheye_sensor
    polynomial: tuple = (0.0, -0.0117, 0.0, 0.0, 0.0)   # k0 .. k4
    longitude: tuple = (-math.pi, math.pi)  # (min, max)
    latitude: tuple = (-math.pi / 2, math.pi / 2)
    cylinder: tuple = (-math.pi, math.pi, -1.0, 1.0, 1.0)   # u min, u max, v min, v max, radius
    shift: tuple = (0.0, 0.0)


def fisheye_sensor(sensor_fit, sensor_width, sensor_height, width, height, aspect_x=1.0, aspect_y=1.0):
    """The fisheye's sensor (mm) fitted to a width x height frame (pixel aspect x, y): the fitted
    side is the camera's sensor, the other follows the frame's shape."""
    fx, fy = width * aspect_x, height * aspect_y
    if sensor_fit == "AUTO":
        sensor_fit = "HORIZONTAL" if fx >= fy else "VERTICAL"
    if sensor_fit == "HORIZONTAL":
        return (sensor_width, sensor_width * fy / fx)
    return (sensor_height * fx / fy, sensor_height)


def pixel_uv(width, height, region=None):
    """(H', W', 2) full-frame uv of the pixel centres of `region` (x0, y0, w, h; default the whole
    width x height frame), bottom row first."""
    x0, y0, w, h = region if region is not None else (0, 0, width, height)
    u = (x0 + np.arange(w) + 0.5) / width
    v = (y0 + np.arange(h) + 0.5) / height
    return np.stack(np.meshgrid(u, v), -1)


def _fisheye(theta, uv, r, valid):
    phi = np.arccos(np.clip(np.where(r > 0, uv[..., 0] / np.maximum(r, 1e-30), 0.0), -1.0, 1.0))
    phi = np.where(uv[..., 1] < 0.0, -phi, phi)
    d = np.stack([np.cos(phi) * np.sin(theta), np.sin(phi) * np.sin(theta), -np.cos(theta)], -1)
    return np.where(valid[..., None], d, 0.0)


def view_directions(params, uv):
    """Unit camera-space view directions (..., 3) for full-frame uv (..., 2); 0 where the pixel
    sees nothing (outside a fisheye's or mirror ball's circle)."""
    uv = np.asarray(uv, np.float64) + np.asarray(params.shift, np.float64)
    kind = params.kind
    if kind == "EQUIRECTANGULAR":
        lo, la = params.longitude, params.latitude
        phi = uv[..., 0] * (lo[0] - lo[1]) + (math.pi / 2 - lo[0])
        theta = uv[..., 1] * (la[0] - la[1]) + (math.pi / 2 - la[0])
        s = np.sin(theta)
        return np.stack([s * np.cos(phi), np.cos(theta), -s * np.sin(phi)], -1)
    if kind == "FISHEYE_EQUIDISTANT":
        p = (uv - 0.5) * 2.0
        r = np.linalg.norm(p, axis=-1)
        return _fisheye(r * params.fov * 0.5, p, r, r <= 1.0)
    if kind == "FISHEYE_EQUISOLID":
        p = (uv - 0.5) * np.asarray(params.sensor, np.float64)
        r = np.linalg.norm(p, axis=-1)
        rmax = 2.0 * params.lens * math.sin(params.fov * 0.25)
        theta = 2.0 * np.arcsin(np.clip(r / (2.0 * params.lens), -1.0, 1.0))
        return _fisheye(theta, p, r, r <= rmax)
    if kind == "FISHEYE_LENS_POLYNOMIAL":
        p = (uv - 0.5) * np.asarray(params.sensor, np.float64)
        r = np.linalg.norm(p, axis=-1)
        k = params.polynomial
        theta = -(k[0] + k[1] * r + k[2] * r ** 2 + k[3] * r ** 3 + k[4] * r ** 4)
        return _fisheye(theta, p, r, np.abs(theta) <= 0.5 * params.fov)
    if kind == "MIRRORBALL":
        xy = uv * 2.0 - 1.0
        r2 = np.sum(xy * xy, -1)
        n = np.concatenate([xy, -np.sqrt(np.clip(1.0 - r2, 0.0, None))[..., None]], -1)
        i = np.array([0.0, 0.0, 1.0])
        d = i - 2.0 * (n @ i)[..., None] * n
        return np.where((r2 <= 1.0)[..., None], d, 0.0)
    if kind == "EQUIANGULAR_CUBEMAP_FACE":
        u = np.tan((0.5 - uv[..., 0]) * math.pi / 2)
        v = np.tan((uv[..., 1] - 0.5) * math.pi / 2)
        d = np.stack([-u, v, -np.ones_like(u)], -1)
        return d / np.linalg.norm(d, axis=-1, keepdims=True)
    if kind == "CENTRAL_CYLINDRICAL":
        u0, u1, v0, v1, radius = params.cylinder
        t = -u0 + (u0 - u1) * uv[..., 0]
        radius = radius if radius != 0.0 else 1e-30
        h = (v0 + (v1 - v0) * uv[..., 1]) / radius
        d = np.stack([-np.sin(t), h, -np.cos(t)], -1)
        return d / np.linalg.norm(d, axis=-1, keepdims=True)
    raise ValueError(f"unknown panorama type {kind!r} (one of {', '.join(PANORAMA_TYPES)})")


def _face_rotation(forward, up):
    forward, up = np.asarray(forward, np.float64), np.asarray(up, np.float64)
    right = np.cross(forward, up)
    return np.stack([right, up, -forward])          # camera space -> face space (face looks down -Z)


# the six faces in camera space: +X, -X, +Y, -Y, +Z, -Z, as rotations camera -> face space
CUBE_FACES = (
    _face_rotation((1, 0, 0), (0, 1, 0)), _face_rotation((-1, 0, 0), (0, 1, 0)),
    _face_rotation((0, 1, 0), (0, 0, 1)), _face_rotation((0, -1, 0), (0, 0, -1)),
    _face_rotation((0, 0, 1), (0, 1, 0)), _face_rotation((0, 0, -1), (0, 1, 0)),
)


def face_index(directions):
    """The cube face (index into CUBE_FACES) of each camera-space direction (..., 3)."""
    d = np.asarray(directions, np.float64)
    axis = np.argmax(np.abs(d), axis=-1)
    sign = np.take_along_axis(d, axis[..., None], -1)[..., 0] < 0.0
    return axis * 2 + sign


def face_tangent(size):
    """tan of a face's half angle: 90 degrees plus FACE_MARGIN_PX pixels on each side."""
    return size / (size - 2.0 * FACE_MARGIN_PX)


def face_projection(size, near, far):
    """The OpenGL projection of a square face of `size` pixels (a little wider than 90 degrees)."""
    t = face_tangent(size)
    p = np.zeros((4, 4))
    p[0, 0] = p[1, 1] = 1.0 / t
    p[2, 2] = -(far + near) / (far - near)
    p[2, 3] = -2.0 * far * near / (far - near)
    p[3, 2] = -1.0
    return p


def face_size(directions, valid):
    """Face resolution (pixels) that keeps the panorama's own pixel density: the output's angular
    pixel pitch (the 10th percentile of neighbouring pixels' angles) across a face's 90 degrees."""
    d = np.asarray(directions, np.float64)
    pitches = []
    for axis in (0, 1):
        a, b = np.take(d, range(d.shape[axis] - 1), axis), np.take(d, range(1, d.shape[axis]), axis)
        ok = np.take(valid, range(d.shape[axis] - 1), axis) & np.take(valid, range(1, d.shape[axis]), axis)
        ang = np.arccos(np.clip(np.sum(a * b, -1), -1.0, 1.0))[ok]
        pitches.append(ang[ang > 1e-9])
    pitch = np.concatenate(pitches)
    if len(pitch) == 0:
        return 16
    size = (math.pi / 2) / float(np.percentile(pitch, 10))
    return int(min(max(math.ceil(size) + 2 * FACE_MARGIN_PX, 16), 2048))


def face_lookup(directions, faces, size):
    """Continuous pixel coordinates (x, y; bottom row first, texel centres at k + 1/2) of each
    direction in its face (`faces`, from face_index) of `size` pixels, and the view depth there
    per unit of ray length (-z in face space, for the Depth pass)."""
    d = np.asarray(directions, np.float64)
    rot = np.stack(CUBE_FACES)[faces]                         # (..., 3, 3)
    p = np.einsum("...ij,...j->...i", rot, d)
    z = np.maximum(-p[..., 2], 1e-12)
    t = face_tangent(size)
    ndc = p[..., :2] / z[..., None] / t
    return (ndc * 0.5 + 0.5) * size, z


def sample_faces(images, directions, valid, size, nearest=False):
    """Resample face images ({face: (size, size, C) bottom row first}) along the camera-space
    directions (..., 3): bilinear (nearest for data passes such as normals); 0 where not valid."""
    d = np.asarray(directions, np.float64)
    faces = face_index(d)
    xy, _ = face_lookup(d, faces, size)
    some = next(iter(images.values()))
    out = np.zeros(d.shape[:-1] + (some.shape[-1],), np.float64)
    for f, img in images.items():
        sel = valid & (faces == f)
        if not sel.any():
            continue
        x, y = xy[sel, 0] - 0.5, xy[sel, 1] - 0.5
        if nearest:
            xi = np.clip(np.round(x).astype(int), 0, size - 1)
            yi = np.clip(np.round(y).astype(int), 0, size - 1)
            out[sel] = img[yi, xi]
            continue
        x0, y0 = np.floor(x), np.floor(y)
        fx, fy = (x - x0)[:, None], (y - y0)[:, None]
        x0 = np.clip(x0.astype(int), 0, size - 1)
        y0 = np.clip(y0.astype(int), 0, size - 1)
        x1, y1 = np.minimum(x0 + 1, size - 1), np.minimum(y0 + 1, size - 1)
        out[sel] = ((img[y0, x0] * (1 - fx) + img[y0, x1] * fx) * (1 - fy)
                    + (img[y1, x0] * (1 - fx) + img[y1, x1] * fx) * fy)
    return out
