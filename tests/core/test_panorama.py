"""core.panorama: Blender 5.3's panoramic projections and the cube-face resampling the engine
draws them with."""
import math

import numpy as np
import pytest

from core import panorama as pano


def test_equirectangular_centre_looks_forward_and_spans_the_sphere():
    p = pano.PanoramaParams(kind="EQUIRECTANGULAR")
    d = pano.view_directions(p, np.array([[0.5, 0.5], [0.5, 1.0], [0.5, 0.0], [0.75, 0.5], [0.25, 0.5]]))
    assert np.allclose(d, [[0, 0, -1], [0, 1, 0], [0, -1, 0], [1, 0, 0], [-1, 0, 0]], atol=1e-12)


def test_fisheyes_map_the_centre_forward_and_their_edge_to_half_the_fov():
    fov = math.radians(160)
    for kind, extra in (("FISHEYE_EQUIDISTANT", {}), ("FISHEYE_EQUISOLID", {"lens": 8.0, "sensor": (36.0, 36.0)})):
        p = pano.PanoramaParams(kind=kind, fov=fov, **extra)
        centre = pano.view_directions(p, np.array([0.5, 0.5]))
        assert np.allclose(centre, [0, 0, -1])
    p = pano.PanoramaParams(kind="FISHEYE_EQUIDISTANT", fov=fov)
    edge = pano.view_directions(p, np.array([[1.0, 0.5], [0.5, 1.0], [1.0, 1.0]]))
    assert np.isclose(math.degrees(math.acos(-edge[0, 2])), 80.0) and edge[0, 0] > 0    # right edge: +X
    assert edge[1, 1] > 0 and np.allclose(edge[2], 0.0)                                   # corner: outside


def test_sensor_fit_follows_blender():
    assert pano.fisheye_sensor("AUTO", 36.0, 24.0, 64, 48) == (36.0, 27.0)
    assert pano.fisheye_sensor("AUTO", 36.0, 24.0, 48, 64) == (18.0, 24.0)
    assert pano.fisheye_sensor("HORIZONTAL", 36.0, 24.0, 48, 64) == (36.0, 48.0)


@pytest.mark.parametrize("kind", pano.PANORAMA_TYPES)
def test_every_projection_gives_unit_or_zero_directions(kind):
    p = pano.PanoramaParams(kind=kind, sensor=(36.0, 27.0))
    d = pano.view_directions(p, pano.pixel_uv(32, 24))
    n = np.linalg.norm(d, axis=-1)
    assert np.all((np.abs(n - 1.0) < 1e-9) | (n == 0.0)) and (n > 0).mean() > 0.3


def test_cube_faces_resample_a_direction_field_exactly():
    """Faces whose texels hold their own view direction, resampled along a panorama's directions,
    give those directions back (within the bilinear error of the face resolution)."""
    size = 64
    images = {}
    for f, rot in enumerate(pano.CUBE_FACES):
        t = pano.face_tangent(size)
        c = ((np.arange(size) + 0.5) / size * 2 - 1) * t
        x, y = np.meshgrid(c, c)
        face_dirs = np.stack([x, y, -np.ones_like(x)], -1)
        cam = face_dirs @ rot                                   # face -> camera space (rot is orthonormal)
        images[f] = cam / np.linalg.norm(cam, axis=-1, keepdims=True)
        assert np.all(pano.face_index(images[f][4:-4, 4:-4]) == f)
    p = pano.PanoramaParams(kind="EQUIRECTANGULAR")
    d = pano.view_directions(p, pano.pixel_uv(48, 24))
    got = pano.sample_faces(images, d, np.ones(d.shape[:2], bool), size)
    assert np.abs(got - d).max() < 2e-3
    assert pano.face_size(d, np.ones(d.shape[:2], bool)) >= 48 // 4
