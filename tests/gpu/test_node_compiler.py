"""The node compiler (addon/engine/node_compiler.py) against Cycles, the outside oracle: random
node graphs of the kinds importers and asset packs make (Math, Vector Math, Mix in every blend
mode, Map Range, Clamp, Invert, Gamma, Bright/Contrast, Hue/Saturation/Value, Separate/Combine
Color in RGB/HSV/HSL and XYZ, Color Ramp, RGB and Float Curves, Mapping, Texture Coordinate, UV
Map, Image Texture in every interpolation and extension, Color Attribute, node groups, reroutes,
muted nodes) drive an Emission shader on a grid of planes under a black world; Cycles (direct light
off, one sample at each pixel centre) and the engine (one unjittered frame) must show the same
values: the engine evaluates the same graph at the same points."""
import random

import bpy
import numpy as np
import pytest

import engine_scenes as es
import harness
from node_graphs import Graph
from bl_ext.user_default.firmament.addon.engine import render_engine

GRID = (8, 6)          # planes across, down
PX = 12                # pixels per plane side


def _scene(seed):
    scene = harness.new_scene()
    w, h = GRID[0] * PX, GRID[1] * PX
    es._base(scene, w, h)
    scene.cycles.samples = 1
    scene.cycles.pixel_filter_type = "BOX"
    scene.cycles.filter_width = 0.01
    scene.firmament_render.samples = 1
    scene.firmament_render.use_taa = False
    es.camera(scene, (GRID[0] / 2, GRID[1] / 2, 10), (0, 0, 0), ortho_scale=float(GRID[0]))
    rng = random.Random(seed)
    # opaque: a float image written through image.pixels is premultiplied in Blender's buffer but read
    # as straight by Cycles, so its alpha would test that quirk rather than the compiler (byte images'
    # alpha is compared against Cycles on the glTF models: tests/gpu/test_gltf_models.py)
    pix = np.random.default_rng(seed).uniform(0, 1, (6, 5, 4))
    pix[..., 3] = 1.0
    image = es.generated_image("nodes_img", pix, float_buffer=True)
    for j in range(GRID[1]):
        for i in range(GRID[0]):
            mat = bpy.data.materials.new(f"g{i}_{j}")
            tree = mat.node_tree
            tree.nodes.clear()
            out = tree.nodes.new("ShaderNodeOutputMaterial")
            em = tree.nodes.new("ShaderNodeEmission")
            tree.links.new(em.outputs[0], out.inputs["Surface"])
            g = Graph(tree, rng, image)
            src = g.colour(rng.randrange(1, 4)) if rng.random() < 0.75 else g.scalar(rng.randrange(1, 4))
            tree.links.new(src, em.inputs["Color"])
            bpy.ops.mesh.primitive_plane_add(size=0.96, location=(i + 0.5, j + 0.5, 0))
            obj = bpy.context.active_object
            obj.data.materials.append(mat)
            col = obj.data.color_attributes.new("Col", "FLOAT_COLOR", "POINT")
            for k, v in enumerate(col.data):
                v.color = (rng.random(), rng.random(), rng.random(), 1.0)
    return scene


@pytest.mark.parametrize("seed", [11, 12, 13])
def test_random_node_graphs_match_cycles(tmp_path, seed):
    scene = _scene(seed)
    ref = es.render(scene, "CYCLES", str(tmp_path / "cycles.exr"))
    got = es.render(scene, "FIRMAMENT", str(tmp_path / "firmament.exr"))
    report = render_engine.last_report[scene.name]
    assert report["error"] is None
    assert not [w for w in report["warnings"] if "not supported" in w], report["warnings"]
    # inside each plane (2 px from its edges: the planes' borders are anti-aliased differently)
    inside = np.zeros(ref.shape[:2], bool)
    for j in range(GRID[1]):
        for i in range(GRID[0]):
            inside[j * PX + 2:(j + 1) * PX - 2, i * PX + 2:(i + 1) * PX - 2] = True
    err = np.abs(got - ref).max(-1) / np.maximum(1.0, np.abs(ref).max(-1))
    bad = (err > 2e-3) & inside
    print(f"seed {seed}: {bad.sum()} of {inside.sum()} interior pixels differ by > 0.2 %; median {np.median(err[inside]):.2e}")
    # the engine keeps emission in a half-float G-buffer target (2^-11 = 4.9e-4 relative) and a float
    # image in a half-float texture: measured median 2.1-2.4e-4; 1.0-2.0 % of the interior pixels
    # (30, 51, 61 of 3072 for seeds 11-13) beyond 0.2 %, where a later node (Gamma, Power, Dodge,
    # a CONSTANT ramp or a closest texel at its step) magnifies those half-float steps
    assert bad.sum() <= 0.03 * inside.sum(), (bad.sum(), inside.sum())
    assert np.median(err[inside]) < 5e-4
    assert np.isfinite(got).all()


def test_object_info_random_and_colour_match_cycles(tmp_path):
    """Object Info's Random (Cycles' hash of the object's name, or the instance's random id) and Color
    per object and per collection instance, as a scatter's variation reads them."""
    scene = harness.new_scene()
    es._base(scene, 96, 24)
    scene.cycles.samples = 1
    scene.cycles.pixel_filter_type = "BOX"
    scene.cycles.filter_width = 0.01
    scene.firmament_render.samples = 1
    scene.firmament_render.use_taa = False
    es.camera(scene, (4.0, 1.0, 10), (0, 0, 0), ortho_scale=8.0)
    mats = []
    for out_name in ("Random", "Color"):
        mat = bpy.data.materials.new(f"info_{out_name}")
        tree = mat.node_tree
        tree.nodes.clear()
        o = tree.nodes.new("ShaderNodeOutputMaterial")
        em = tree.nodes.new("ShaderNodeEmission")
        info = tree.nodes.new("ShaderNodeObjectInfo")
        tree.links.new(info.outputs[out_name], em.inputs["Color"])
        tree.links.new(em.outputs[0], o.inputs["Surface"])
        mats.append(mat)
    rng = random.Random(5)
    for i in range(4):
        for j, mat in enumerate(mats):
            obj = es.add_mesh(scene, "primitive_plane_add", mat, size=0.9, location=(i + 0.5, j + 0.5, 0))
            obj.color = (rng.random(), rng.random(), rng.random(), 1.0)
    # a collection of the two kinds, instanced 4 times to the right
    coll = bpy.data.collections.new("info_coll")
    scene.collection.children.link(coll)
    for j, mat in enumerate(mats):
        bpy.ops.mesh.primitive_plane_add(size=0.9, location=(0.5, j + 0.5, 0))
        obj = bpy.context.active_object
        obj.data.materials.append(mat)
        for c in obj.users_collection:
            c.objects.unlink(obj)
        coll.objects.link(obj)
    bpy.context.view_layer.layer_collection.children["info_coll"].exclude = True
    for i in range(4):
        inst = bpy.data.objects.new(f"info_inst{i}", None)
        inst.instance_type = "COLLECTION"
        inst.instance_collection = coll
        inst.location = (4.0 + i, 0.0, 0.0)
        scene.collection.objects.link(inst)
    ref = es.render(scene, "CYCLES", str(tmp_path / "cycles.exr"))
    got = es.render(scene, "FIRMAMENT", str(tmp_path / "firmament.exr"))
    report = render_engine.last_report[scene.name]
    assert not [w for w in report["warnings"] if "not supported" in w], report["warnings"]
    centres = [(12 * (1 - j) + 6, 12 * i + 6) for i in range(8) for j in range(2)]
    want = np.array([ref[y, x] for y, x in centres])
    have = np.array([got[y, x] for y, x in centres])
    print("object info: max |engine - Cycles|", float(np.abs(have - want).max()))
    assert want.std() > 0.1                          # the values do vary between objects
    assert np.abs(have - want).max() < 2e-3          # half-float emission in the G-buffer
