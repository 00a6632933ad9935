"""Panoramic cameras (Camera type Panoramic) in a final render: the scene drawn into the cube faces
the panorama looks through, each a full run of the pipeline (its samples, its aux passes), then
resampled per pixel along the camera's projection (core/panorama.py: Blender's equirectangular,
fisheye equidistant / equisolid / lens polynomial, mirror ball, equiangular cube-map face and
central cylindrical projections), as EEVEE 5.x draws panoramas. Pixels outside a fisheye's or a
mirror ball's circle see nothing: black and transparent, as in Cycles. Screen-space work (the TAA
history, the clusters, the sun's cascades) is per face; a face edge can show as a faint seam where
the neighbouring faces' jittered samples differ.
"""
import numpy as np

from ...core import panorama as pano
from .sync import CameraData

SUBSAMPLES = 3                  # n x n resampling points per pixel ...
SUBSAMPLE_PIXEL_LIMIT = 1 << 20  # ... 2 x 2 above this many pixels


def panorama_params(cam_data, width, height, aspect_x=1.0, aspect_y=1.0):
    """core.panorama.PanoramaParams of a bpy Camera for a width x height frame."""
    kind = cam_data.panorama_type
    if kind not in pano.PANORAMA_TYPES:
        raise ValueError(f"camera '{cam_data.name}': panorama type {kind} is not drawn by the engine")
    return pano.PanoramaParams(
        kind=kind, fov=float(cam_data.fisheye_fov), lens=float(cam_data.fisheye_lens),
        sensor=pano.fisheye_sensor(cam_data.sensor_fit, float(cam_data.sensor_width), float(cam_data.sensor_height),
                                   width, height, aspect_x, aspect_y),
        polynomial=tuple(float(getattr(cam_data, f"fisheye_polynomial_k{i}")) for i in range(5)),
        longitude=(float(cam_data.longitude_min), float(cam_data.longitude_max)),
        latitude=(float(cam_data.latitude_min), float(cam_data.latitude_max)),
        cylinder=(float(cam_data.central_cylindrical_range_u_min), float(cam_data.central_cylindrical_range_u_max),
                  float(cam_data.central_cylindrical_range_v_min), float(cam_data.central_cylindrical_range_v_max),
                  float(cam_data.central_cylindrical_radius)),
        shift=(float(cam_data.shift_x), float(cam_data.shift_y)))


def face_camera(camera, face, size):
    """The CameraData of cube face `face` (core.panorama.CUBE_FACES) at the camera's position."""
    rot = np.eye(4)
    rot[:3, :3] = pano.CUBE_FACES[face]
    return CameraData(view=rot @ camera.view, proj=pano.face_projection(size, camera.near, camera.far),
                      near=camera.near, far=camera.far, ortho=False, position=camera.position)


def render_panorama(pipe, data, cam_data, camera, frame_size, aspect, region, samples, want_aux,
                    test_break=None, progress=None):
    """(combined (h, w, 4), aux or None) of the panorama's `region` (x0, y0, w, h) of the
    frame_size frame, `camera` giving the eye (its view matrix; the projection is the faces')."""
    width, height = frame_size
    params = panorama_params(cam_data, width, height, *aspect)
    uv = pano.pixel_uv(width, height, region)
    dirs = pano.view_directions(params, uv)
    valid = np.any(dirs != 0.0, axis=-1)
    size = pano.face_size(dirs, valid)
    # the colour is resampled at n x n points per pixel (a box filter: the lens circle's edge and
    # the faces' texels anti-aliased, as Cycles' pixel filter smooths them)
    n = SUBSAMPLES if uv.shape[0] * uv.shape[1] <= SUBSAMPLE_PIXEL_LIMIT else 2
    offsets = ((np.arange(n) + 0.5) / n - 0.5)
    sub = [pano.view_directions(params, uv + np.array([ox / width, oy / height])) for oy in offsets for ox in offsets]
    sub_valid = [np.any(d != 0.0, axis=-1) for d in sub]
    used = np.concatenate([pano.face_index(d[v]).ravel() for d, v in zip(sub + [dirs], sub_valid + [valid])])
    faces = sorted(int(f) for f in np.unique(used))
    images, aux_faces = {}, {}
    for n, face in enumerate(faces):
        data.camera = face_camera(camera, face, size)
        combined, aux = pipe.render_image(data, size, size, samples, with_aux=want_aux, test_break=test_break)
        images[face] = combined
        if aux is not None:
            aux_faces[face] = aux
        if progress is not None:
            progress((n + 1) / len(faces))
    data.camera = camera
    h, w = dirs.shape[:2]
    if not faces:
        return np.zeros((h, w, 4), np.float32), None
    out = (sum(pano.sample_faces(images, d, v, size) for d, v in zip(sub, sub_valid)) / len(sub)).astype(np.float32)
    if not aux_faces:
        return out, None
    depth = pano.sample_faces({f: a[0][..., None] for f, a in aux_faces.items()}, dirs, valid, size, nearest=True)
    # a face's depth is along its own axis; a panorama's Depth is the distance along the ray (Cycles)
    _, z = pano.face_lookup(dirs, pano.face_index(dirs), size)
    depth = depth[..., 0]
    depth = np.where(depth >= 1e9, 1e10, depth / np.maximum(z, 1e-6))
    depth = np.where(valid, depth, 1e10)
    normal = pano.sample_faces({f: a[1] for f, a in aux_faces.items()}, dirs, valid, size, nearest=True)
    albedo = pano.sample_faces({f: a[2] for f, a in aux_faces.items()}, dirs, valid, size, nearest=True)
    return out, (depth.astype(np.float32), normal.astype(np.float32), albedo.astype(np.float32))
