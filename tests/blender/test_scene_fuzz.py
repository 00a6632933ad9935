"""A scene fuzzer for the Firmament engine (issue 13): random scenes built the way users build them
- primitives, text and curves, modifiers (Array, Mirror, Bevel, Subdivision, Solidify, Displace),
negative scale, collection and Geometry Nodes instances, materials from random node graphs
(tests/node_graphs.py) into Principled, Emission, Mix / Add Shader and Transparent, lamps of every
type with random values (zero, negative, huge, NaN and infinite included), cameras of every type
(perspective, orthographic, every panoramic projection), border renders - rendered by the engine
at a tiny size. None may raise or leave the engine's error set, and no pixel may be non-finite."""
import math
import os
import random

import bpy
import numpy as np
import pytest

import harness
from node_graphs import Graph

SCENES = 200
BATCH = 20
PRIMITIVES = ("primitive_cube_add", "primitive_uv_sphere_add", "primitive_plane_add", "primitive_cylinder_add",
              "primitive_torus_add", "primitive_monkey_add", "primitive_ico_sphere_add", "primitive_cone_add")
PANORAMAS = ("EQUIRECTANGULAR", "FISHEYE_EQUIDISTANT", "FISHEYE_EQUISOLID", "FISHEYE_LENS_POLYNOMIAL",
             "MIRRORBALL", "EQUIANGULAR_CUBEMAP_FACE", "CENTRAL_CYLINDRICAL")
ODD = (0.0, -5.0, 1e6, float("nan"), float("inf"), 1e-9)


def _value(rng, lo, hi):
    return rng.choice(ODD) if rng.random() < 0.1 else rng.uniform(lo, hi)


def _material(rng, image, k):
    mat = bpy.data.materials.new(f"fuzz{k}")
    tree = mat.node_tree
    tree.nodes.clear()
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    g = Graph(tree, rng, image)
    kind = rng.randrange(5)
    if kind == 0:
        sh = tree.nodes.new("ShaderNodeEmission")
        tree.links.new(g.colour(rng.randrange(0, 3)), sh.inputs["Color"])
        sh.inputs["Strength"].default_value = _value(rng, 0, 5)
    else:
        sh = tree.nodes.new("ShaderNodeBsdfPrincipled")
        tree.links.new(g.colour(rng.randrange(0, 3)), sh.inputs["Base Color"])
        if rng.random() < 0.5:
            tree.links.new(g.scalar(rng.randrange(0, 3)), sh.inputs["Roughness"])
        if rng.random() < 0.3:
            bump = tree.nodes.new("ShaderNodeBump")
            tree.links.new(g.scalar(1), bump.inputs["Height"])
            tree.links.new(bump.outputs[0], sh.inputs["Normal"])
        if rng.random() < 0.3:
            tree.links.new(g.scalar(1), sh.inputs["Alpha"])
        sh.inputs["Metallic"].default_value = rng.random()
        sh.inputs["Transmission Weight"].default_value = rng.choice((0.0, 0.0, 1.0))
        if rng.random() < 0.2:
            mat.surface_render_method = "BLENDED"
        mat.use_backface_culling = rng.random() < 0.3
    if kind == 4:
        mix = tree.nodes.new(rng.choice(("ShaderNodeMixShader", "ShaderNodeAddShader")))
        other = tree.nodes.new(rng.choice(("ShaderNodeBsdfTransparent", "ShaderNodeBsdfDiffuse", "ShaderNodeEmission")))
        socks = [s for s in mix.inputs if s.type == "SHADER"]
        tree.links.new(sh.outputs[0], socks[0])
        tree.links.new(other.outputs[0], socks[1])
        if mix.bl_idname == "ShaderNodeMixShader":
            tree.links.new(g.scalar(1), mix.inputs[0])
        sh = mix
    tree.links.new(sh.outputs[0], out.inputs["Surface"])
    return mat


def _build(scene, rng, image):
    scene.render.resolution_x = rng.choice((16, 24, 32))
    scene.render.resolution_y = rng.choice((12, 16, 20))
    scene.render.resolution_percentage = 100
    scene.render.engine = "FIRMAMENT"
    scene.firmament_render.samples = 1
    scene.render.use_border = rng.random() < 0.15
    if scene.render.use_border:
        scene.render.border_min_x, scene.render.border_max_x = 0.2, 0.7
        scene.render.use_crop_to_border = rng.random() < 0.5
    world = bpy.data.worlds.new("fuzz")
    world.color = (rng.random() * 0.3,) * 3
    scene.world = world
    objs = []
    for k in range(rng.randrange(1, 4)):
        op = rng.choice(PRIMITIVES + ("text", "curve"))
        if op == "text":
            bpy.ops.object.text_add(location=(rng.uniform(-2, 2), rng.uniform(-2, 2), 0))
        elif op == "curve":
            bpy.ops.curve.primitive_bezier_circle_add()
            bpy.context.active_object.data.bevel_depth = 0.1
        else:
            getattr(bpy.ops.mesh, op)(location=(rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-1, 1)))
        obj = bpy.context.active_object
        if rng.random() < 0.25:
            obj.scale = (-1.0, 1.0, rng.choice((1.0, -1.0)))
        if obj.type == "MESH":
            for _ in range(rng.randrange(0, 3)):
                mod = obj.modifiers.new("m", rng.choice(("ARRAY", "MIRROR", "BEVEL", "SUBSURF", "SOLIDIFY", "DISPLACE")))
                if mod.type == "SUBSURF":
                    mod.levels = 1
        obj.data.materials.append(_material(rng, image, k))
        objs.append(obj)
    if rng.random() < 0.3:
        # Geometry Nodes: instances of a mesh primitive on a grid's points
        host = objs[0]
        if host.type == "MESH":
            mod = host.modifiers.new("gn", "NODES")
            ng = bpy.data.node_groups.new("fuzz_gn", "GeometryNodeTree")
            ng.interface.new_socket("Geometry", in_out="INPUT", socket_type="NodeSocketGeometry")
            ng.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
            gi, go = ng.nodes.new("NodeGroupInput"), ng.nodes.new("NodeGroupOutput")
            grid = ng.nodes.new("GeometryNodeMeshGrid")
            cube = ng.nodes.new("GeometryNodeMeshCube")
            cube.inputs["Size"].default_value = (0.3, 0.3, 0.3)
            iop = ng.nodes.new("GeometryNodeInstanceOnPoints")
            join = ng.nodes.new("GeometryNodeJoinGeometry")
            ng.links.new(grid.outputs[0], iop.inputs["Points"])
            ng.links.new(cube.outputs[0], iop.inputs["Instance"])
            ng.links.new(gi.outputs[0], join.inputs[0])
            ng.links.new(iop.outputs[0], join.inputs[0])
            ng.links.new(join.outputs[0], go.inputs[0])
            mod.node_group = ng
    if rng.random() < 0.3:
        coll = bpy.data.collections.new("fuzz_coll")
        coll.objects.link(objs[-1])
        inst = bpy.data.objects.new("fuzz_inst", None)
        inst.instance_type = "COLLECTION"
        inst.instance_collection = coll
        inst.location = (1.0, 1.0, 0.0)
        inst.scale = (rng.choice((1.0, -1.0)), 1.0, 1.0)
        scene.collection.objects.link(inst)
    for _ in range(rng.randrange(0, 4)):
        kind = rng.choice(("SUN", "POINT", "SPOT", "AREA"))
        data = bpy.data.lights.new("l", kind)
        data.energy = _value(rng, 0, 100)
        data.color = tuple(_value(rng, 0, 1) if rng.random() < 0.2 else rng.random() for _ in range(3))
        if rng.random() < 0.3:
            data.use_temperature = True
            data.temperature = rng.uniform(1000, 12000)
        lamp = bpy.data.objects.new("l", data)
        lamp.location = (rng.uniform(-4, 4), rng.uniform(-4, 4), rng.uniform(1, 5))
        lamp.rotation_euler = (rng.uniform(0, 1), rng.uniform(-1, 1), rng.uniform(0, 6))
        scene.collection.objects.link(lamp)
    cam = bpy.data.objects.new("cam", bpy.data.cameras.new("cam"))
    scene.collection.objects.link(cam)
    cam.location = (rng.uniform(-1, 1), -8.0, rng.uniform(0, 3))
    cam.rotation_euler = (math.radians(80), 0, 0)
    ctype = rng.choice(("PERSP", "PERSP", "ORTHO", "PANO"))
    cam.data.type = ctype
    if ctype == "PANO":
        cam.data.panorama_type = rng.choice(PANORAMAS)
    scene.camera = cam


@pytest.mark.parametrize("batch", range(SCENES // BATCH))
def test_random_scenes_render_finite_without_errors(tmp_path, batch):
    from bl_ext.user_default.firmament.addon.engine import render_engine
    from bl_ext.user_default.firmament.core import exr
    pix = np.random.default_rng(batch).uniform(0, 1, (4, 4, 4))
    for k in range(BATCH):
        seed = batch * BATCH + k
        rng = random.Random(seed)
        scene = harness.new_scene()
        image = bpy.data.images.new(f"fuzz_img{seed}", 4, 4, float_buffer=True)
        image.pixels.foreach_set(pix.ravel().astype(np.float32))
        _build(scene, rng, image)
        path = os.path.join(str(tmp_path), f"fuzz{seed}.exr")
        scene.render.image_settings.file_format = "OPEN_EXR"
        scene.render.filepath = path
        bpy.ops.render.render(write_still=True)
        report = render_engine.last_report.get(scene.name, {})
        assert report.get("error") is None, (seed, report.get("error"))
        img = exr.read_rgb(path)
        assert np.isfinite(img).all(), (seed, "non-finite pixels")
