"""Per-object values in materials (issue 13 item 1's Attribute node, and Object Info): the
Attribute node's Object, Instancer and View Layer lookups and Object Info's Alpha, Object Index and
Material Index read "not supported; reads as 0" before. They are uniform slots filled per instance
(node_compiler.Compiler.object_value, sync.instance_value), so the engine matches Cycles on them.

The scene: emissive planes seen from above (so the comparison is the values, not the lighting):
three planes whose colour is their custom property "tint" (Attribute Object) and whose strength is
0.5 + Object Index / 4 + Alpha / 2 (Object Info), one reading the RNA path "color" of its
object, one reading a scene custom property (Attribute View Layer) times its material's pass
index / 2 (Object Info Material Index), and a Geometry Nodes grid of cubes whose colour is the
instance attribute "tint" (Attribute Instancer)."""
import math
import os

import bpy
import numpy as np

import engine_scenes as es
import harness
from bl_ext.user_default.firmament.addon.engine import render_engine


def _attribute(tree, kind, name):
    node = tree.nodes.new("ShaderNodeAttribute")
    node.attribute_type, node.attribute_name = kind, name
    return node


def _math(tree, op, a, b):
    node = tree.nodes.new("ShaderNodeMath")
    node.operation = op
    for sock, v in zip(node.inputs, (a, b)):
        if isinstance(v, float):
            sock.default_value = v
        else:
            tree.links.new(v, sock)
    return node.outputs[0]


def _per_object(tree, em):
    tree.links.new(_attribute(tree, "OBJECT", "tint").outputs["Color"], em.inputs["Color"])
    info = tree.nodes.new("ShaderNodeObjectInfo")
    strength = _math(tree, "ADD", _math(tree, "MULTIPLY", info.outputs["Object Index"], 0.25),
                     _math(tree, "MULTIPLY", info.outputs["Alpha"], 0.5))
    tree.links.new(_math(tree, "ADD", strength, 0.5), em.inputs["Strength"])


def _rna_path(tree, em):
    tree.links.new(_attribute(tree, "OBJECT", "color").outputs["Color"], em.inputs["Color"])


def _view_layer(tree, em):
    tree.links.new(_attribute(tree, "VIEW_LAYER", "sky_tint").outputs["Color"], em.inputs["Color"])
    info = tree.nodes.new("ShaderNodeObjectInfo")
    tree.links.new(_math(tree, "MULTIPLY", info.outputs["Material Index"], 0.5), em.inputs["Strength"])


def _instancer(tree, em):
    tint = _attribute(tree, "INSTANCER", "tint").outputs["Vector"]
    vm = tree.nodes.new("ShaderNodeVectorMath")
    vm.operation = "ABSOLUTE"
    tree.links.new(tint, vm.inputs[0])
    scale = tree.nodes.new("ShaderNodeVectorMath")
    scale.operation = "SCALE"
    scale.inputs["Scale"].default_value = 0.4
    tree.links.new(vm.outputs[0], scale.inputs[0])
    tree.links.new(scale.outputs[0], em.inputs["Color"])


def _plane(scene, mat, location):
    obj = es.add_mesh(scene, "primitive_plane_add", mat, size=1.6, location=location)
    return obj


def test_object_instancer_and_view_layer_values_match_cycles(tmp_path):
    scene = harness.new_scene()
    es._base(scene, 96, 64)
    scene.cycles.samples = 16
    scene.firmament_render.samples = 4
    es.camera(scene, (0.0, 0.0, 10.0), (0.0, 0.0, 0.0), ortho_scale=9.0)
    per_object = es.emissive("per_object", _per_object)
    for i, (tint, index, alpha) in enumerate((((0.9, 0.2, 0.1), 0, 1.0), ((0.1, 0.8, 0.3), 2, 0.5),
                                              ((0.2, 0.3, 0.9), 5, 0.0))):
        obj = _plane(scene, per_object, (-3.2 + 2.0 * i, 2.0, 0.0))
        obj["tint"] = tint
        obj.pass_index = index
        obj.color = (1.0, 1.0, 1.0, alpha)
    rna = _plane(scene, es.emissive("rna_path", _rna_path), (2.8, 2.0, 0.0))
    rna.color = (0.7, 0.5, 0.1, 1.0)
    view = es.emissive("view_layer", _view_layer)
    view.pass_index = 3
    scene["sky_tint"] = (0.3, 0.6, 0.9)
    _plane(scene, view, (-3.2, -2.2, 0.0))
    es.geometry_nodes_grid(scene, count=3, spacing=1.0, cube=0.6, location=(1.5, -1.8, 0.0),
                           material=es.emissive("instanced", _instancer))
    ref = es.render(scene, "CYCLES", str(tmp_path / "cycles.exr"))
    got = es.render(scene, "FIRMAMENT", str(tmp_path / "firmament.exr"))
    report = render_engine.last_report[scene.name]
    assert report["error"] is None
    assert not [w for w in report["warnings"] if "not supported" in w], report["warnings"]
    # away from the objects' edges (both engines anti-alias an emissive edge on black differently:
    # 25.8 dB over the whole frame, the values themselves agree): where Cycles' 3x3 neighbourhood is flat
    flat = es.flat_pixels(ref)
    assert flat.sum() > 0.15 * flat.size, flat.sum()
    p = es.psnr(ref[flat], got[flat])
    ratio = float(got[flat].mean() / ref[flat].mean())
    print(f"object / instancer / view-layer values vs Cycles: {p:.1f} dB, mean ratio {ratio:.4f}")
    if p < 35.0 or os.environ.get("FIRMAMENT_TEST_PNG"):
        os.makedirs(os.path.join(harness.ROOT, "out", "test-diffs"), exist_ok=True)
        es.comparison_png(os.path.join(harness.ROOT, "out", "test-diffs", "object_values.png"), [ref, got])
    assert p >= 35.0, p
    assert abs(ratio - 1.0) <= 0.02, ratio
    # each plane's own value: the middle pixel of each top-row plane against Cycles
    for x in (-3.2, -1.2, 0.8, 2.8):
        col = int(round((x / 9.0 + 0.5) * 96))
        row = int(round((0.5 - 2.0 / 6.0) * 64))
        assert np.allclose(got[row, col], ref[row, col], rtol=0.02, atol=2e-3), (x, got[row, col], ref[row, col])


def test_true_normal_is_the_triangles_own_normal_like_cycles(tmp_path):
    """Geometry > True Normal read the interpolated shading normal: on a smooth-shaded low-poly
    sphere the facets vanished. Now it is the triangle's normal (from the position's derivatives),
    compared with Cycles as an emission of 0.5 + 0.5 Ng."""
    scene = harness.new_scene()
    es._base(scene, 64, 64)
    scene.cycles.samples = 16
    scene.firmament_render.samples = 4

    def build(tree, em):
        geo = tree.nodes.new("ShaderNodeNewGeometry")
        half = tree.nodes.new("ShaderNodeVectorMath")
        half.operation = "MULTIPLY_ADD"
        half.inputs[1].default_value = (0.5, 0.5, 0.5)
        half.inputs[2].default_value = (0.5, 0.5, 0.5)
        tree.links.new(geo.outputs["True Normal"], half.inputs[0])
        tree.links.new(half.outputs[0], em.inputs["Color"])
    es.camera(scene, (0.0, -6.0, 2.0), (math.radians(72), 0.0, 0.0), lens=50.0)
    ball = es.add_mesh(scene, "primitive_uv_sphere_add", es.emissive("true_normal", build), radius=1.2,
                       segments=8, ring_count=6)
    for p in ball.data.polygons:
        p.use_smooth = True
    ref = es.render(scene, "CYCLES", str(tmp_path / "cycles.exr"))
    got = es.render(scene, "FIRMAMENT", str(tmp_path / "firmament.exr"))
    flat = es.flat_pixels(ref)                          # inside the facets
    p = es.psnr(ref[flat], got[flat])
    print(f"true normal vs Cycles (inside the facets): {p:.1f} dB over {flat.sum()} px")
    assert flat.sum() > 200, flat.sum()
    assert p >= 40.0, p
