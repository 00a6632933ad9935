"""Small scenes for the Firmament engine tests and benchmarks, and the image metrics they use.

Each builder takes an empty scene (harness.new_scene()) and returns it set up for both engines:
a black world (direct light only), Standard view transform, Cycles with denoising off and no
bounces, so Cycles renders exactly the direct lighting Firmament computes.
"""
import math
import os

import bpy
import numpy as np
from bl_ext.user_default.firmament.core import exr


def _base_render_settings(scene):
    """Both engines comparable: Standard view transform, float EXR, Cycles direct light only."""
    scene.view_settings.view_transform = "Standard"
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.cycles.samples = 64
    scene.cycles.use_denoising = False
    scene.cycles.max_bounces = 0
    scene.cycles.seed = 1


def _base(scene, width, height):
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = 100
    _base_render_settings(scene)
    scene.world = black_world()
    return scene


def black_world():
    """A world that emits nothing. (Blender 5.x gives a new world a node tree of grey 0.05 and
    ignores `use_nodes = False`: a world made "black" that way lights a scene.)"""
    world = bpy.data.worlds.new("black")
    world.color = (0.0, 0.0, 0.0)
    for node in world.node_tree.nodes if world.node_tree is not None else ():
        if node.type == 'BACKGROUND':
            node.inputs["Color"].default_value = (0, 0, 0, 1)   # black (Strength kept: tests set a colour)
    return world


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


def emissive(name, build):
    """A material whose surface is one Emission node; build(tree, emission node) wires its inputs."""
    mat = bpy.data.materials.new(name)
    tree = mat.node_tree
    tree.nodes.clear()
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    em = tree.nodes.new("ShaderNodeEmission")
    tree.links.new(em.outputs[0], out.inputs["Surface"])
    build(tree, em)
    return mat


def flat_pixels(ref, spread=0.02):
    """(H, W) bool: pixels of `ref` whose 3x3 neighbourhood varies by less than `spread` and that
    are not black: away from the edges, where two renderers' anti-aliasing differs."""
    pad = np.pad(ref, ((1, 1), (1, 1), (0, 0)), mode="edge")
    h, w = ref.shape[:2]
    diff = np.max([np.abs(pad[1 + dy:1 + dy + h, 1 + dx:1 + dx + w] - ref).max(-1)
                   for dy in (-1, 0, 1) for dx in (-1, 0, 1)], axis=0)
    return (diff < spread) & (ref.max(-1) > 0.01)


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
    """An RGB(A) EXR as (H, W, 3) float64, top row first (core.exr reads bottom row first)."""
    return exr.read_rgb(path)[::-1].astype(np.float64)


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


def generated_image(name, pixels, non_color=False, float_buffer=False):
    """An in-memory image (no file) from (H, W, 4) floats in [0, 1], bottom row first.

    8-bit images filter differently in Cycles (it interpolates the sRGB bytes and converts after,
    GPUs decode sRGB texels before filtering); comparisons with Cycles use float_buffer=True."""
    h, w = pixels.shape[:2]
    img = bpy.data.images.new(name, w, h, alpha=True, float_buffer=float_buffer)
    img.pixels.foreach_set(np.ascontiguousarray(pixels, np.float32).ravel())
    img.pack()
    if non_color:
        img.colorspace_settings.name = "Non-Color"
    return img


def textured(name, image, normal_image=None, roughness=0.5, alpha_image=False):
    mat = principled(name, roughness=roughness)
    tree = mat.node_tree
    bsdf = tree.nodes["Principled BSDF"]
    tex = tree.nodes.new("ShaderNodeTexImage")
    tex.image = image
    tree.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    if alpha_image:
        tree.links.new(tex.outputs["Alpha"], bsdf.inputs["Alpha"])
    if normal_image is not None:
        ntex = tree.nodes.new("ShaderNodeTexImage")
        ntex.image = normal_image
        nmap = tree.nodes.new("ShaderNodeNormalMap")
        tree.links.new(ntex.outputs["Color"], nmap.inputs["Color"])
        tree.links.new(nmap.outputs["Normal"], bsdf.inputs["Normal"])
    return mat


def checker(n=64, squares=8, a=(0.9, 0.9, 0.85), b=(0.1, 0.12, 0.15)):
    y, x = np.mgrid[0:n, 0:n]
    mask = ((x * squares // n + y * squares // n) % 2)[..., None]
    rgb = np.where(mask, np.array(a), np.array(b))
    return np.concatenate([rgb, np.ones((n, n, 1))], -1)


def bumps(n=64, freq=4):
    """A tangent-space normal map of bumps (RGB = n * 0.5 + 0.5)."""
    y, x = np.mgrid[0:n, 0:n] / n * 2 * np.pi * freq
    nx, ny = 0.6 * np.cos(x) * np.sin(y), 0.6 * np.sin(x) * np.cos(y)
    nz = np.sqrt(np.clip(1 - nx ** 2 - ny ** 2, 0, 1))
    return np.stack([nx * 0.5 + 0.5, ny * 0.5 + 0.5, nz * 0.5 + 0.5, np.ones_like(nx)], -1)


def materials_scene(scene, width=128, height=96):
    """Forward and textured materials: an alpha-blended pane, a transmissive sphere, a textured
    floor, a normal-mapped slab and an alpha-clipped leaf card, under a sun and a point lamp."""
    _base(scene, width, height)
    camera(scene, (0, -7, 3.2), (math.radians(68), 0, 0), lens=40.0)
    add_mesh(scene, "primitive_plane_add", textured("checker", generated_image("checker", checker())), size=10.0)
    slab = add_mesh(scene, "primitive_cube_add",
                    textured("bumpy", generated_image("flat", checker(64, 2, (0.7, 0.5, 0.3), (0.6, 0.45, 0.3))),
                             generated_image("bumps", bumps(), non_color=True), roughness=0.3),
                    size=1.0, location=(1.6, 0.5, 0.5), scale=(1.0, 1.0, 0.5))
    slab.rotation_euler = (0, 0, math.radians(25))
    pane = principled("pane", (0.9, 0.2, 0.2), 0.2)
    pane.surface_render_method = "BLENDED"
    pane.node_tree.nodes["Principled BSDF"].inputs["Alpha"].default_value = 0.45
    add_mesh(scene, "primitive_plane_add", pane, size=1.6, location=(-1.4, 0.0, 0.9), rotation=(math.radians(90), 0, 0))
    glass = principled("glass", (1.0, 1.0, 1.0), 0.05)
    glass.node_tree.nodes["Principled BSDF"].inputs["Transmission Weight"].default_value = 1.0
    s = add_mesh(scene, "primitive_uv_sphere_add", glass, radius=0.55, location=(0.1, -0.8, 0.55), segments=32, ring_count=16)
    for p in s.data.polygons:
        p.use_smooth = True
    leaf = np.zeros((32, 32, 4))
    yy, xx = np.mgrid[0:32, 0:32] / 31 * 2 - 1
    leaf[..., 1] = 0.6
    leaf[..., 0] = 0.2
    leaf[..., 3] = ((xx ** 2 / 0.35 + yy ** 2) < 0.9).astype(float)
    add_mesh(scene, "primitive_plane_add", textured("leaf", generated_image("leaf", leaf), alpha_image=True),
             size=1.2, location=(-0.2, 1.6, 0.8), rotation=(math.radians(80), 0, math.radians(10)))
    light(scene, "SUN", rotation=(math.radians(35), 0, math.radians(30)), energy=2.5, angle=0.0)
    light(scene, "POINT", (-1.0, -1.5, 1.8), energy=80.0, shadow_soft_size=0.0)
    return scene


def many_lights_scene(scene, n=24, width=128, height=96, seed=7):
    """A floor with n coloured point lamps (EEVEE custom distances), for the cluster debug view."""
    _base(scene, width, height)
    camera(scene, (0, -9, 6), (math.radians(55), 0, 0), lens=30.0)
    add_mesh(scene, "primitive_plane_add", principled("floor", (0.7, 0.7, 0.7), 0.6), size=20.0)
    rng = np.random.default_rng(seed)
    for i in range(n):
        obj = light(scene, "POINT", (rng.uniform(-5, 5), rng.uniform(-3, 6), rng.uniform(0.3, 1.2)),
                    energy=float(rng.uniform(5, 30)), shadow_soft_size=0.0, use_shadow=False,
                    color=tuple(rng.uniform(0.3, 1.0, 3)))
        obj.data.use_custom_distance = True
        obj.data.cutoff_distance = float(rng.uniform(1.5, 3.5))
    return scene


def textures_scene(scene, width=128, height=96):
    """Image textures into Base Color / Roughness, a tangent-space normal map, an emissive sphere
    and an alpha-clipped card, under a sun. The emitter floats high and dim: in Cycles an emissive
    mesh also lights its surroundings, which the engine (like EEVEE without baked light) does not."""
    _base(scene, width, height)
    camera(scene, (0, -7, 3.2), (math.radians(68), 0, 0), lens=40.0)
    floor = textured("checker", generated_image("checker", checker(), float_buffer=True), roughness=0.6)
    tree = floor.node_tree
    rough = tree.nodes.new("ShaderNodeTexImage")
    rough.image = generated_image("rough", checker(64, 4, (0.9, 0.9, 0.9), (0.2, 0.2, 0.2)), non_color=True, float_buffer=True)
    tree.links.new(rough.outputs["Color"], tree.nodes["Principled BSDF"].inputs["Roughness"])
    add_mesh(scene, "primitive_plane_add", floor, size=10.0)
    slab = add_mesh(scene, "primitive_cube_add",
                    textured("bumpy", generated_image("flat", checker(64, 2, (0.7, 0.5, 0.3), (0.6, 0.45, 0.3)), float_buffer=True),
                             generated_image("bumps", bumps(), non_color=True, float_buffer=True), roughness=0.5),
                    size=1.0, location=(1.6, 0.5, 0.5), scale=(1.0, 1.0, 0.5))
    slab.rotation_euler = (0, 0, math.radians(25))
    glow = principled("glow", (0.1, 0.1, 0.1), 0.5)
    b = glow.node_tree.nodes["Principled BSDF"]
    b.inputs["Emission Color"].default_value = (1.0, 0.5, 0.2, 1.0)
    b.inputs["Emission Strength"].default_value = 1.0
    s = add_mesh(scene, "primitive_uv_sphere_add", glow, radius=0.3, location=(-1.2, -0.6, 1.6), segments=32,
                 ring_count=16)
    for p in s.data.polygons:
        p.use_smooth = True
    leaf = np.zeros((32, 32, 4))
    yy, xx = np.mgrid[0:32, 0:32] / 31 * 2 - 1
    leaf[..., 0], leaf[..., 1] = 0.2, 0.6
    leaf[..., 3] = ((xx ** 2 / 0.35 + yy ** 2) < 0.9).astype(float)
    add_mesh(scene, "primitive_plane_add", textured("leaf", generated_image("leaf", leaf, float_buffer=True), alpha_image=True),
             size=1.2, location=(-0.2, 1.6, 0.8), rotation=(math.radians(80), 0, math.radians(10)))
    light(scene, "SUN", rotation=(math.radians(35), 0, math.radians(30)), energy=2.5, angle=0.0)
    return scene


def objects_scene(scene, width=64, height=48):
    """A floor, a red cube and a blue sphere under a sun: the scene of the render-settings tests
    (border, stereo, resolution, pixel aspect, panoramic cameras)."""
    _base(scene, width, height)
    camera(scene, (0, -7, 3.0), (math.radians(68), 0, 0), lens=35.0)
    add_mesh(scene, "primitive_plane_add", principled("floor"), size=12.0)
    add_mesh(scene, "primitive_cube_add", principled("cube", (0.8, 0.2, 0.2), 0.4), size=1.5, location=(-1, 0, 0.75))
    sph = add_mesh(scene, "primitive_uv_sphere_add", principled("ball", (0.2, 0.5, 0.8), 0.3), radius=0.8,
                   location=(1.2, 0.5, 0.8))
    for p in sph.data.polygons:
        p.use_smooth = True
    light(scene, "SUN", rotation=(0.6, 0.2, 0.4), energy=2.5, angle=0.0)
    scene.cycles.samples = 32
    return scene


def mirrored_scene(scene, width=64, height=48):
    """Two smooth monkeys under a sun, the right one mirrored (scale x = -1): a negative-scale
    object beside its unmirrored twin."""
    _base(scene, width, height)
    camera(scene, (0, -7, 2.5), (math.radians(72), 0, 0), lens=40.0)
    add_mesh(scene, "primitive_plane_add", principled("floor"), size=12.0)
    mat = principled("monkey", (0.8, 0.5, 0.2), 0.4)
    for x, sx in ((-1.2, 1.0), (1.2, -1.0)):
        bpy.ops.mesh.primitive_monkey_add(size=1.3, location=(x, 0, 0.9))
        obj = bpy.context.active_object
        obj.data.materials.append(mat)
        obj.scale.x = sx
        for p in obj.data.polygons:
            p.use_smooth = True
    light(scene, "SUN", rotation=(0.6, 0.2, 0.4), energy=2.5, angle=0.0)
    scene.cycles.samples = 32
    return scene


def geometry_nodes_grid(scene, count=3, spacing=1.5, cube=0.6, location=(0, 0, 0.3), material=None):
    """A plane whose Geometry Nodes put a Mesh Primitive Cube (with its own material) on every
    point of a count x count grid (Instance on Points), storing each instance's position as the
    instance attribute "tint"; returns the owner object."""
    bpy.ops.mesh.primitive_plane_add(size=4.0, location=location)
    owner = bpy.context.active_object
    tree = bpy.data.node_groups.new("grid of cubes", "GeometryNodeTree")
    tree.interface.new_socket("Geometry", in_out="INPUT", socket_type="NodeSocketGeometry")
    tree.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    n = tree.nodes
    out = n.new("NodeGroupOutput")
    n.new("NodeGroupInput")
    grid = n.new("GeometryNodeMeshGrid")
    size = spacing * (count - 1)
    grid.inputs["Size X"].default_value = grid.inputs["Size Y"].default_value = size
    grid.inputs["Vertices X"].default_value = grid.inputs["Vertices Y"].default_value = count
    points = n.new("GeometryNodeMeshToPoints")
    box = n.new("GeometryNodeMeshCube")
    box.inputs["Size"].default_value = (cube, cube, cube)
    setmat = n.new("GeometryNodeSetMaterial")
    setmat.inputs["Material"].default_value = material or principled("instanced", (0.8, 0.3, 0.2))
    place = n.new("GeometryNodeInstanceOnPoints")
    store = n.new("GeometryNodeStoreNamedAttribute")
    store.data_type, store.domain = "FLOAT_COLOR", "INSTANCE"
    store.inputs["Name"].default_value = "tint"
    pos = n.new("GeometryNodeInputPosition")
    tree.links.new(grid.outputs["Mesh"], points.inputs["Mesh"])
    tree.links.new(points.outputs["Points"], place.inputs["Points"])
    tree.links.new(box.outputs["Mesh"], setmat.inputs["Geometry"])
    tree.links.new(setmat.outputs["Geometry"], place.inputs["Instance"])
    tree.links.new(place.outputs["Instances"], store.inputs["Geometry"])
    tree.links.new(pos.outputs["Position"], store.inputs["Value"])
    tree.links.new(store.outputs["Geometry"], out.inputs["Geometry"])
    owner.modifiers.new("grid", "NODES").node_group = tree
    return owner


def render_views(scene, engine, base):
    """A stereo render with each eye written apart (views format INDIVIDUAL): (left, right), each
    (H, W, 3) float64, top row first (save_render cannot write a multiview result)."""
    scene.render.engine = engine
    scene.render.image_settings.views_format = "INDIVIDUAL"
    scene.render.filepath = base
    bpy.ops.render.render(write_still=True)
    return read_exr(base + "_L.exr"), read_exr(base + "_R.exr")


def ssr_scene(scene, roughness=0.0, width=128, height=72):
    """A metal floor (roughness 0: a mirror, or rough) under a red cube, a blue sphere and a yellow
    post, lit by a sun, black world: what the floor shows is the objects' reflection (SSR) or black
    (the world). Cycles gets one glossy bounce (the objects seen in the floor, lit directly); the
    objects are Lambert (no specular) so neither engine reflects anything in them."""
    _base(scene, width, height)
    scene.cycles.max_bounces = 1
    scene.cycles.glossy_bounces = 1
    scene.cycles.diffuse_bounces = 0
    scene.cycles.transmission_bounces = 0
    scene.cycles.transparent_max_bounces = 0
    scene.cycles.caustics_reflective = False
    scene.cycles.blur_glossy = 0.0
    camera(scene, (0.0, -6.5, 2.0), (math.radians(76), 0, 0), lens=32.0)
    add_mesh(scene, "primitive_plane_add", principled("metal_floor", (0.9, 0.9, 0.9), roughness, metallic=1.0),
             size=30.0)
    add_mesh(scene, "primitive_cube_add", principled("cube", (0.8, 0.15, 0.1), 1.0, specular=0.0), size=1.2,
             location=(-1.3, 0.6, 0.6), rotation=(0, 0, math.radians(20)))
    sph = add_mesh(scene, "primitive_uv_sphere_add", principled("ball", (0.1, 0.3, 0.8), 1.0, specular=0.0),
                   radius=0.7, location=(1.0, 0.0, 0.8), segments=32, ring_count=16)
    for p in sph.data.polygons:
        p.use_smooth = True
    add_mesh(scene, "primitive_cylinder_add", principled("post", (0.8, 0.7, 0.1), 1.0, specular=0.0), radius=0.25,
             depth=2.4, location=(0.0, 2.0, 1.2))
    light(scene, "SUN", rotation=(math.radians(50), 0, math.radians(-40)), energy=3.0, angle=0.0)
    return scene
