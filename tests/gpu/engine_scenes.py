"""Small scenes for the Firmament engine tests and benchmarks, and the image metrics they use.

Each builder takes an empty scene (harness.new_scene()) and returns it set up for both engines:
a black world (direct light only), Standard view transform, Cycles with denoising off and no
bounces, so Cycles renders exactly the direct lighting Firmament computes.
"""
import math
import os

import bpy
import numpy as np
import OpenEXR


def _base(scene, width, height):
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = 100
    scene.view_settings.view_transform = "Standard"
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.cycles.samples = 64
    scene.cycles.use_denoising = False
    scene.cycles.max_bounces = 0
    scene.cycles.seed = 1
    world = bpy.data.worlds.new("black")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (0, 0, 0, 1)
    scene.world = world
    return scene


def camera(scene, location, rotation, ortho_scale=None, lens=50.0):
    data = bpy.data.cameras.new("camera")
    obj = bpy.data.objects.new("camera", data)
    scene.collection.objects.link(obj)
    obj.location, obj.rotation_euler = location, rotation
    if ortho_scale:
        data.type = "ORTHO"
        data.ortho_scale = ortho_scale
    data.lens = lens
    scene.camera = obj
    return obj


def principled(name, base=(0.8, 0.8, 0.8), roughness=0.5, metallic=0.0, specular=0.5, distribution="GGX"):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    b = mat.node_tree.nodes["Principled BSDF"]
    b.inputs["Base Color"].default_value = (*base, 1.0)
    b.inputs["Roughness"].default_value = roughness
    b.inputs["Metallic"].default_value = metallic
    b.inputs["Specular IOR Level"].default_value = specular
    b.distribution = distribution
    return mat


def add_mesh(scene, op, material, **kwargs):
    getattr(bpy.ops.mesh, op)(**kwargs)
    obj = bpy.context.active_object
    obj.data.materials.append(material)
    return obj


def light(scene, kind, location=(0, 0, 0), rotation=(0, 0, 0), energy=10.0, **props):
    data = bpy.data.lights.new(kind.lower(), kind)
    data.energy = energy
    for k, v in props.items():
        setattr(data, k, v)
    obj = bpy.data.objects.new(data.name, data)
    scene.collection.objects.link(obj)
    obj.location, obj.rotation_euler = location, rotation
    return obj


def spheres_scene(scene, width=160, height=90):
    """4 roughnesses x {dielectric, metal} spheres under a sun: the BRDF oracle scene."""
    _base(scene, width, height)
    camera(scene, (0, -12, 0), (math.pi / 2, 0, 0), ortho_scale=9.5)
    for i, rough in enumerate((0.1, 0.3, 0.5, 0.8)):
        for j, metal in enumerate((0.0, 1.0)):
            mat = principled(f"r{rough}_m{metal}", base=(0.8, 0.3, 0.1) if metal else (0.2, 0.5, 0.8),
                             roughness=rough, metallic=metal)
            obj = add_mesh(scene, "primitive_uv_sphere_add", mat, radius=0.9, segments=48, ring_count=24,
                           location=(-3.3 + i * 2.2, 0, 1.1 - j * 2.2))
            for p in obj.data.polygons:
                p.use_smooth = True
    light(scene, "SUN", rotation=(math.radians(50), math.radians(20), math.radians(-30)), energy=3.0, angle=0.0)
    return scene


def floor_scene(scene, width=96, height=96, size=8.0, roughness=1.0, specular=0.0):
    """A Lambert-like floor seen from straight above (ortho): for light falloff and shape."""
    _base(scene, width, height)
    camera(scene, (0, 0, 10), (0, 0, 0), ortho_scale=size)
    add_mesh(scene, "primitive_plane_add", principled("floor", (0.8, 0.8, 0.8), roughness, specular=specular),
             size=size * 1.5)
    return scene


def render(scene, engine, path):
    """Render `scene` with `engine` to an EXR at `path`; (H, W, 3) float64, top row first."""
    scene.render.engine = engine
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    return read_exr(path)


def read_exr(path):
    f = OpenEXR.File(path)
    ch = f.parts[0].channels
    keys = list(ch.keys())
    if len(keys) == 1:
        img = ch[keys[0]].pixels
    else:
        img = np.stack([ch[c].pixels for c in "RGB"], -1)
    return np.asarray(img, np.float64)[..., :3]


def display(linear, exposure=0.0):
    """Scene-linear -> display (Standard view transform: clip to [0, 1], sRGB OETF)."""
    x = np.clip(np.asarray(linear, np.float64) * 2.0 ** exposure, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)


def psnr(a, b, exposure=0.0):
    """PSNR (dB) of two scene-linear images as displayed (Standard view transform, peak 1)."""
    mse = np.mean((display(a, exposure) - display(b, exposure)) ** 2)
    return float("inf") if mse == 0 else float(10.0 * np.log10(1.0 / mse))


def write_png(path, img):
    """(H, W, 3) display values in [0, 1], top row first -> an 8-bit PNG (no dependency)."""
    import struct
    import zlib
    h, w = img.shape[:2]
    d = (np.clip(img, 0, 1) * 255 + 0.5).astype(np.uint8)
    raw = b"".join(b"\0" + d[y].tobytes() for y in range(h))

    def chunk(t, data):
        return struct.pack(">I", len(data)) + t + data + struct.pack(">I", zlib.crc32(t + data) & 0xFFFFFFFF)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
                + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def comparison_png(path, images, exposure=0.0):
    """Side-by-side display images and a x4 difference of the first two."""
    shown = [display(i, exposure) for i in images]
    diff = np.clip(np.abs(shown[0] - shown[1]) * 4.0, 0, 1)
    write_png(path, np.concatenate(shown + [diff], axis=1))


def shadow_scene(scene, width=128, height=96, lights=("SUN", "SPOT", "POINT")):
    """A floor with a cube, a sphere and a thin post, lit by a sun, a spot and a point lamp with
    shadows: the shadow maps (cascades and the local atlas) against Cycles' ray-traced shadows."""
    _base(scene, width, height)
    camera(scene, (6.5, -6.5, 5.0), (math.radians(62), 0, math.radians(45)), lens=35.0)
    floor = principled("floor", (0.6, 0.6, 0.6), 0.7)
    add_mesh(scene, "primitive_plane_add", floor, size=14.0)
    add_mesh(scene, "primitive_cube_add", principled("cube", (0.7, 0.2, 0.2), 0.4), size=1.2, location=(-0.8, 0.6, 0.6))
    sph = add_mesh(scene, "primitive_uv_sphere_add", principled("ball", (0.2, 0.6, 0.3), 0.3), radius=0.6,
                   location=(1.0, -0.6, 0.6), segments=32, ring_count=16)
    for p in sph.data.polygons:
        p.use_smooth = True
    add_mesh(scene, "primitive_cylinder_add", principled("post", (0.8, 0.8, 0.7), 0.5), radius=0.08, depth=2.0,
             location=(0.2, 1.8, 1.0))
    if "SUN" in lights:
        light(scene, "SUN", rotation=(math.radians(40), 0, math.radians(-35)), energy=2.0, angle=0.0)
    if "SPOT" in lights:
        light(scene, "SPOT", (-2.5, -1.5, 3.0), (math.radians(45), 0, math.radians(-60)), energy=400.0,
              shadow_soft_size=0.0, spot_size=math.radians(55), spot_blend=0.2, color=(1.0, 0.8, 0.6))
    if "POINT" in lights:
        light(scene, "POINT", (1.5, 2.0, 1.6), energy=150.0, shadow_soft_size=0.0, color=(0.6, 0.7, 1.0))
    return scene
