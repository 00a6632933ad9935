"""Measuring instruments for skies in Blender: world-only renders read back as numpy arrays.

Import this after bpy is importable (after `blender_env.install_extension()`); bpy and
mathutils are imported lazily inside the functions, so importing the module itself is free.

World frame everywhere: +Z up, +Y north, +X east; an azimuth is measured clockwise from north
(north 0, east 90 degrees), so direction = (sin az cos el, cos az cos el, sin el).

Renders are linear scene-referred RGB in the blend file's working space, which must be
Blender's default 'Linear Rec.709' (`bpy.data.colorspace.working_space`; checked). Each
render builds a temporary scene (camera at the origin, no objects, a private copy of the
world), writes an uncompressed 32-bit EXR, reads it back with OpenEXR and deletes everything
it made: the user's scenes, worlds and `bpy.context.scene` are left as they were.
Settings: view transform 'Standard', look 'None', exposure 0, gamma 1, pixel filter 0.01 px
(point sampling at the pixel centre, so a pixel is the world at `panorama_directions` /
the returned view directions), no denoising, no clamping, no adaptive sampling.

Two facts about Blender 5.3's Sky Texture (SINGLE_SCATTERING and MULTIPLE_SCATTERING), each
proved by tests/blender/test_sky_render.py:

1. Sun azimuth.  sun_rotation = azimuth (radians, clockwise from north +Y), i.e. the sun is at
   world direction (sin r cos e, cos r cos e, sin e) for sun_rotation r, sun_elevation e.
   Source: Cycles' SkyTextureNode::simplify_settings stores r' = 2 pi - r, and svm/sky.h puts
   the sun at spherical_to_direction(e - pi/2, r' - pi/2); the LUT lookup uses the same angle.
   (`sun_rotation_for_azimuth` below.)
2. Units.  Blender's rendered RGB = k * Rec.709(XYZ) with k = 1, where XYZ are the CIE 1931
   tristimulus integrals of spectral radiance in W m^-2 sr^-1 nm^-1 (Y = luminance / 683,
   no 683 and no other scale anywhere): the sky models integrate the colour-matching
   functions over spectra built from top-of-atmosphere solar irradiance in W m^-2 nm^-1
   (SINGLE: 21 wavelengths x 20 nm with the CIE table; MULTIPLE: 4 wavelengths with a fitted
   4x3 spectral-to-XYZ matrix), and Cycles converts with the OCIO config's D65 XYZ role
   (`cie_xyz_d65_interchange`), i.e. the plain XYZ(D65) -> linear Rec.709 matrix, with the
   Background strength 1 as the only factor. `UNIT_FACTOR` holds k;
   `to_reference_units(rgb)` divides by it. Measured: with air, aerosol and ozone 0 the sun
   disc renders at the model's top-of-atmosphere XYZ / solid angle x limb darkening to 3e-4.
   Caveat (the model, not the units): MULTIPLE's 4-sample matrix gives the extraterrestrial
   sun Y = 208.7 W m^-2 (142.5 klx), 13 % above SINGLE's 21-sample quadrature (184.4 W m^-2,
   125.9 klx) and the measured ~126-133 klx.
"""
import contextlib
import math
import os
import shutil
import sys
import tempfile

import numpy as np

ENGINES = ('CYCLES', 'BLENDER_EEVEE')
SKY_TYPES = ('SINGLE_SCATTERING', 'MULTIPLE_SCATTERING', 'PREETHAM', 'HOSEK_WILKIE')
_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if _ROOT not in sys.path:
    sys.path.insert(0, _ROOT)
# Linear Rec.709 (D65) from CIE XYZ (D65), IEC 61966-2-1, and its luminance weights: core.colour's
from core.colour import REC709_LUMINANCE, XYZ_TO_REC709  # noqa: E402
UNIT_FACTOR = 1.0   # Blender sky RGB = UNIT_FACTOR * Rec.709(XYZ), Y in W m^-2 sr^-1 (lm/683)
PIXEL_FILTER = 0.01  # px: Cycles' minimum; samples land at the pixel centre
_PREFIX = "Firmament Probe"


def _bpy():
    import bpy
    return bpy


# ----------------------------------------------------------------------------- directions

def direction_from_angles(azimuth_deg, elevation_deg):
    """Unit vector(s) for azimuth (clockwise from north) and elevation, degrees; shape (..., 3)."""
    az = np.radians(azimuth_deg)
    el = np.radians(elevation_deg)
    return np.stack(np.broadcast_arrays(np.sin(az) * np.cos(el), np.cos(az) * np.cos(el), np.sin(el)), -1)


def angles_from_direction(d):
    """(azimuth_deg in [0, 360), elevation_deg) of direction(s) d (..., 3)."""
    d = np.asarray(d, float)
    az = np.degrees(np.arctan2(d[..., 0], d[..., 1])) % 360.0
    el = np.degrees(np.arctan2(d[..., 2], np.hypot(d[..., 0], d[..., 1])))
    return az, el


def panorama_directions(width, height):
    """World directions (H, W, 3) of the pixel centres of `render_world_panorama`'s image.

    Equirectangular, row 0 at the top (zenith side): row i has elevation
    90 - 180 (i + 0.5) / H degrees; column j has azimuth 360 ((j + 0.5) / W - 0.5) degrees,
    so the centre column looks north, east is right of centre and both edges look south.
    """
    el = 90.0 - 180.0 * (np.arange(height) + 0.5) / height
    az = 360.0 * ((np.arange(width) + 0.5) / width - 0.5)
    return direction_from_angles(az[None, :], el[:, None])


def panorama_row_weights(height):
    """Solid-angle weight of each panorama row (cos elevation), shape (H,)."""
    el = np.radians(90.0 - 180.0 * (np.arange(height) + 0.5) / height)
    return np.cos(el)


def look_basis(direction):
    """(right, up, forward) unit vectors of a camera looking along `direction`, up near +Z."""
    f = np.asarray(direction, float)
    f = f / np.linalg.norm(f)
    world_up = np.array([0.0, 0.0, 1.0])
    if abs(f[2]) > 0.999:            # straight up or down: east stays to the right
        world_up = np.array([0.0, 1.0 if f[2] < 0 else -1.0, 0.0])   # down: north at the top
    right = np.cross(f, world_up)
    right /= np.linalg.norm(right)
    up = np.cross(right, f)
    return right, up, f


def view_directions(direction, fov_deg, size):
    """World directions (size, size, 3) of the pixel centres of a square perspective view."""
    right, up, f = look_basis(direction)
    t = math.tan(math.radians(fov_deg) / 2.0)
    c = (np.arange(size) + 0.5) / size * 2.0 - 1.0
    x = c[None, :] * t                       # columns: left to right
    y = -c[:, None] * t                      # rows: top to bottom
    d = x[..., None] * right + y[..., None] * up + f
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


# ----------------------------------------------------------------------------- Blender sky

def sun_rotation_for_azimuth(azimuth_deg):
    """Blender Sky Texture `sun_rotation` (radians, in [0, 2 pi)) that puts the sun at this
    world azimuth (degrees clockwise from north +Y). Measured: the identity (see module doc)."""
    return math.radians(azimuth_deg) % (2.0 * math.pi)


def azimuth_for_sun_rotation(sun_rotation):
    """Inverse of `sun_rotation_for_azimuth`: world azimuth (degrees, [0, 360))."""
    return math.degrees(sun_rotation) % 360.0


def blender_sky_world(sky_type, sun_elevation_deg, sun_azimuth_deg=0.0, air=1.0, aerosol=1.0, ozone=1.0,
                      altitude_m=0.0, sun_disc=False, sun_size_deg=None, sun_intensity=1.0, name=None):
    """A new world: Blender's Sky Texture -> Background (strength 1) -> World Output.

    The sun is placed at world azimuth `sun_azimuth_deg` (clockwise from north). `altitude_m`
    0 is clamped to 1 m by Blender itself. The caller owns the returned world
    (`bpy.data.worlds.remove(world)` when done). The Sky Texture node is named "Sky".
    """
    bpy = _bpy()
    if sky_type not in SKY_TYPES:
        raise ValueError(f"sky_type must be one of {SKY_TYPES}, not {sky_type!r}")
    world = bpy.data.worlds.new(name or f"Blender Sky {sky_type} {sun_elevation_deg:g}")
    if world.node_tree is None:
        world.use_nodes = True
    nt = world.node_tree
    nt.nodes.clear()
    out = nt.nodes.new("ShaderNodeOutputWorld")
    bg = nt.nodes.new("ShaderNodeBackground")
    bg.inputs["Strength"].default_value = 1.0
    sky = nt.nodes.new("ShaderNodeTexSky")
    sky.name = "Sky"
    sky.sky_type = sky_type
    sky.sun_elevation = math.radians(sun_elevation_deg)
    sky.sun_rotation = sun_rotation_for_azimuth(sun_azimuth_deg)
    sky.air_density = air
    sky.aerosol_density = aerosol
    sky.ozone_density = ozone
    sky.altitude = altitude_m
    sky.sun_disc = sun_disc
    if sun_size_deg is not None:
        sky.sun_size = math.radians(sun_size_deg)
    sky.sun_intensity = sun_intensity
    if sky_type in ('PREETHAM', 'HOSEK_WILKIE'):
        sky.sun_direction = tuple(direction_from_angles(sun_azimuth_deg, sun_elevation_deg))
    nt.links.new(sky.outputs["Color"], bg.inputs["Color"])
    nt.links.new(bg.outputs["Background"], out.inputs["Surface"])
    return world


def direction_world(name="Firmament Direction World"):
    """A calibration world whose colour is 0.5 + 0.5 * (ray direction), strength 1.

    The direction is the Texture Coordinate node's Generated output, which for a world is
    the direction the Sky Texture itself sees (its default Vector input)."""
    bpy = _bpy()
    world = bpy.data.worlds.new(name)
    if world.node_tree is None:
        world.use_nodes = True
    nt = world.node_tree
    nt.nodes.clear()
    out = nt.nodes.new("ShaderNodeOutputWorld")
    bg = nt.nodes.new("ShaderNodeBackground")
    tc = nt.nodes.new("ShaderNodeTexCoord")
    ma = nt.nodes.new("ShaderNodeVectorMath")
    ma.operation = 'MULTIPLY_ADD'
    ma.inputs[1].default_value = (0.5, 0.5, 0.5)
    ma.inputs[2].default_value = (0.5, 0.5, 0.5)
    nt.links.new(tc.outputs["Generated"], ma.inputs[0])
    nt.links.new(ma.outputs["Vector"], bg.inputs["Color"])
    nt.links.new(bg.outputs["Background"], out.inputs["Surface"])
    return world


def sample_panorama(img, dirs):
    """Bilinear lookup of an equirectangular image (`panorama_directions` layout) at dirs (..., 3)."""
    img = np.asarray(img)
    h, w = img.shape[:2]
    az, el = angles_from_direction(dirs)
    x = ((az / 360.0 + 0.5) % 1.0) * w - 0.5            # continuous column, wraps
    y = np.clip((90.0 - el) / 180.0 * h - 0.5, 0.0, h - 1.0)
    x0 = np.floor(x).astype(int)
    y0 = np.minimum(np.floor(y).astype(int), h - 2)
    fx = (x - x0)[..., None]
    fy = (y - y0)[..., None]
    x0 %= w
    x1 = (x0 + 1) % w
    top = img[y0, x0] * (1 - fx) + img[y0, x1] * fx
    bot = img[y0 + 1, x0] * (1 - fx) + img[y0 + 1, x1] * fx
    return top * (1 - fy) + bot * fy


def luminance(rgb):
    """Rec.709 luminance of linear RGB (..., 3)."""
    return np.asarray(rgb, float) @ REC709_LUMINANCE


def to_reference_units(rgb):
    """Blender sky RGB -> linear Rec.709 of XYZ with Y in W m^-2 sr^-1 (luminance / 683)."""
    return np.asarray(rgb, np.float64) / UNIT_FACTOR


# ----------------------------------------------------------------------------- rendering

def _read_exr(path):
    import OpenEXR
    with OpenEXR.File(path) as f:
        channels = f.parts[0].channels
        if "RGB" in channels:
            px = channels["RGB"].pixels
        elif "RGBA" in channels:
            px = channels["RGBA"].pixels[..., :3]
        else:
            px = np.stack([channels[c].pixels for c in "RGB"], -1)
    return np.ascontiguousarray(px, dtype=np.float32)


def _check_working_space(bpy):
    cs = getattr(bpy.data, "colorspace", None)
    space = getattr(cs, "working_space", "Linear Rec.709")
    if space != "Linear Rec.709":
        raise RuntimeError(f"sky_render needs the working colour space 'Linear Rec.709', this file uses {space!r}")


def _configure(scene, engine, width, height, samples):
    r = scene.render
    r.engine = engine
    r.resolution_x, r.resolution_y, r.resolution_percentage = int(width), int(height), 100
    r.pixel_aspect_x = r.pixel_aspect_y = 1.0
    r.film_transparent = False
    r.use_compositing = False
    r.use_sequencer = False
    r.filter_size = PIXEL_FILTER             # EEVEE's pixel filter (and the shared setting)
    vs = scene.view_settings
    vs.view_transform = 'Standard'
    vs.look = 'None'
    vs.exposure = 0.0
    vs.gamma = 1.0
    vs.use_curve_mapping = False
    if hasattr(vs, "use_white_balance"):
        vs.use_white_balance = False
    im = r.image_settings
    im.file_format = 'OPEN_EXR'
    im.color_mode = 'RGB'
    im.color_depth = '32'
    im.exr_codec = 'NONE'
    if engine == 'CYCLES':
        c = scene.cycles
        c.device = 'CPU'
        c.samples = int(samples)
        c.use_adaptive_sampling = False
        c.use_denoising = False
        c.filter_width = PIXEL_FILTER
        c.sample_clamp_direct = 0.0
        c.sample_clamp_indirect = 0.0
        c.film_exposure = 1.0
        c.seed = 0
    elif engine == 'BLENDER_EEVEE':
        e = scene.eevee
        e.taa_render_samples = int(samples)
        e.clamp_surface_direct = 0.0
        e.clamp_surface_indirect = 0.0
    else:
        raise ValueError(f"engine must be one of {ENGINES}, not {engine!r}")
    props = getattr(scene, "firmament", None)   # the probe scene is not a Firmament scene
    if props is not None and hasattr(props, "enabled"):
        props.enabled = False


@contextlib.contextmanager
def probe_scene(world, engine='CYCLES', width=128, height=64, samples=16):
    """A temporary world-only scene rendering a private copy of `world` from the origin.

    Yields (scene, camera_object, render) where render() returns the (H, W, 3) float32 image.
    Everything made here (scene, camera, world copy, files) is deleted on exit.
    """
    bpy = _bpy()
    _check_working_space(bpy)
    made = {}
    tmp = tempfile.mkdtemp(prefix="firmament-sky-")
    try:
        made["world"] = world.copy() if world is not None else None
        made["scene"] = scene = bpy.data.scenes.new(_PREFIX)
        made["camera_data"] = cam_data = bpy.data.cameras.new(_PREFIX)
        made["camera"] = cam = bpy.data.objects.new(_PREFIX, cam_data)
        scene.collection.objects.link(cam)
        scene.camera = cam
        scene.world = made["world"]
        if made["world"] is not None:
            # camera rays only: no importance map for background light sampling
            made["world"].cycles.sampling_method = 'NONE'
        _configure(scene, engine, width, height, samples)
        path = os.path.join(tmp, "probe.exr")
        scene.render.filepath = path

        def render():
            result = bpy.ops.render.render(write_still=True, scene=scene.name)
            if result != {'FINISHED'}:
                raise RuntimeError(f"render of the probe scene returned {result}")
            img = _read_exr(path)
            os.remove(path)
            if img.shape != (scene.render.resolution_y, scene.render.resolution_x, 3):
                raise RuntimeError(f"probe render has shape {img.shape}")
            return img

        yield scene, cam, render
    finally:
        if "camera" in made:
            bpy.data.objects.remove(made["camera"])
        if "camera_data" in made:
            bpy.data.cameras.remove(made["camera_data"])
        if "scene" in made:
            bpy.data.scenes.remove(made["scene"])
        if made.get("world") is not None:
            bpy.data.worlds.remove(made["world"])
        shutil.rmtree(tmp, ignore_errors=True)


def render_world_panorama(world, width=128, height=64, samples=16, engine='CYCLES'):
    """World-only equirectangular render (H, W, 3) float32, pixel directions `panorama_directions`.

    Works in Cycles (exact: each pixel is the world at its centre direction) and in EEVEE:
    5.3's EEVEE does render panoramic cameras, but resamples (a cube map, by the look of it):
    measured pixel directions are off by 0.4 degree mean, 0.9 max at 128x64, and a Blender
    sky's panorama differs from Cycles' by up to ~4 % per pixel near the horizon (0.05 % in the
    mean). Use `render_world_views` for exact EEVEE pixels (0.07 degree, 0.04 % vs Cycles).
    """
    with probe_scene(world, engine, width, height, samples) as (scene, cam, render):
        panorama_camera(cam)
        return render()


def panorama_camera(cam):
    """Make `cam` the equirectangular camera of `panorama_directions` (at the origin, facing north)."""
    cam.data.type = 'PANO'
    cam.data.panorama_type = 'EQUIRECTANGULAR'
    cam.data.longitude_min, cam.data.longitude_max = -math.pi, math.pi
    cam.data.latitude_min, cam.data.latitude_max = -math.pi / 2, math.pi / 2
    # Camera looks along its -Z: rotated 90 degrees about X it faces +Y (north), up +Z.
    cam.rotation_mode = 'XYZ'
    cam.rotation_euler = (math.pi / 2, 0.0, 0.0)
    cam.location = (0.0, 0.0, 0.0)


def render_world_views(world, directions, fov_deg=90.0, size=64, samples=16, engine='CYCLES'):
    """Square perspective renders of the world looking along each direction.

    Returns a list of (image (size, size, 3) float32, world directions (size, size, 3)) in the
    order of `directions`; row 0 is the top of the view (up is towards +Z). One temporary
    scene serves all views.
    """
    import mathutils
    out = []
    with probe_scene(world, engine, size, size, samples) as (scene, cam, render):
        cam.data.type = 'PERSP'
        cam.data.sensor_fit = 'AUTO'
        cam.data.angle = math.radians(fov_deg)
        cam.data.shift_x = cam.data.shift_y = 0.0
        cam.data.clip_start, cam.data.clip_end = 0.01, 100.0
        for d in np.atleast_2d(np.asarray(directions, float)):
            right, up, f = look_basis(d)
            m = mathutils.Matrix(np.column_stack([right, up, -f]).tolist()).to_4x4()
            cam.matrix_world = m
            out.append((render(), view_directions(d, fov_deg, size)))
    return out


def render_seconds(fn, *args, **kwargs):
    """(result, wall seconds) of one call: for the benchmark's timings."""
    import time
    t = time.perf_counter()
    result = fn(*args, **kwargs)
    return result, time.perf_counter() - t
