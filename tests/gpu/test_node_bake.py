"""Nodes the engine has no shader code for (procedural textures), baked once with Cycles into
textures over the mesh (issue 13: "For what remains ... bake the subgraph once with Cycles into a
texture over the mesh's UVs, cached by a hash of the node tree and the mesh"; addon/node_bake.py).

The scene: three emissive objects whose colour is a procedural texture, seen by a perspective
camera, so the comparison with Cycles measures the bake and its sampling, not the lighting: a plane
with UVs (a Noise Texture inside a node group, Object coordinates), a UV sphere with UVs (Voronoi,
Generated coordinates) and a cube whose UV map was removed (Noise, Object coordinates: baked over
core.uv_atlas's polygon atlas). A lit one follows (the noise as a Principled base colour)."""
import math
import os

import bpy
import numpy as np

import engine_scenes as es
import harness
from bl_ext.user_default.firmament.addon import node_bake
from bl_ext.user_default.firmament.addon.engine import render_engine


def _noise_group():
    group = bpy.data.node_groups.new("noise_group", "ShaderNodeTree")
    group.interface.new_socket(name="Colour", in_out='OUTPUT', socket_type="NodeSocketColor")
    out = group.nodes.new("NodeGroupOutput")
    coord = group.nodes.new("ShaderNodeTexCoord")
    noise = group.nodes.new("ShaderNodeTexNoise")
    noise.inputs["Scale"].default_value = 3.0
    group.links.new(coord.outputs["Object"], noise.inputs["Vector"])
    group.links.new(noise.outputs["Color"], out.inputs[0])
    return group


def _emissive(name, make_colour):
    return es.emissive(name, lambda tree, em: tree.links.new(make_colour(tree), em.inputs["Color"]))


def _grouped_noise(tree):
    node = tree.nodes.new("ShaderNodeGroup")
    node.node_tree = bpy.data.node_groups.get("noise_group") or _noise_group()
    return node.outputs[0]


def _voronoi(tree):
    coord = tree.nodes.new("ShaderNodeTexCoord")
    vor = tree.nodes.new("ShaderNodeTexVoronoi")
    vor.inputs["Scale"].default_value = 4.0
    tree.links.new(coord.outputs["Generated"], vor.inputs["Vector"])
    return vor.outputs["Color"]


def _object_noise(tree):
    coord = tree.nodes.new("ShaderNodeTexCoord")
    noise = tree.nodes.new("ShaderNodeTexNoise")
    noise.inputs["Scale"].default_value = 2.5
    noise.inputs["Detail"].default_value = 1.0
    tree.links.new(coord.outputs["Object"], noise.inputs["Vector"])
    return noise.outputs["Color"]


def _scene(width=128, height=96):
    scene = harness.new_scene()
    es._base(scene, width, height)
    scene.cycles.samples = 32
    scene.firmament_render.samples = 8
    es.camera(scene, (0.0, -7.0, 4.5), (math.radians(58), 0.0, 0.0), lens=40.0)
    es.add_mesh(scene, "primitive_plane_add", _emissive("plane_noise", _grouped_noise), size=3.0, location=(-1.6, 0, 0))
    sphere = es.add_mesh(scene, "primitive_uv_sphere_add", _emissive("sphere_voronoi", _voronoi), radius=0.9,
                         segments=48, ring_count=24, location=(1.4, 0.2, 0.9))
    for p in sphere.data.polygons:
        p.use_smooth = True
    cube = es.add_mesh(scene, "primitive_cube_add", _emissive("cube_noise", _object_noise), size=1.2,
                       location=(0.0, 1.8, 0.6))
    cube.rotation_euler = (0.0, 0.0, math.radians(30))
    while cube.data.uv_layers:
        cube.data.uv_layers.remove(cube.data.uv_layers[0])
    return scene


def _render(scene, tmp_path, name):
    got = es.render(scene, "FIRMAMENT", str(tmp_path / f"{name}.exr"))
    return got, render_engine.last_report[scene.name]


def _datablocks():
    return {kind: sorted(x.name for x in getattr(bpy.data, kind))
            for kind in ("objects", "meshes", "materials", "images", "node_groups")}


def test_procedural_textures_are_baked_by_cycles_and_drawn_like_it(tmp_path):
    node_bake.forget_memory()
    scene = _scene()
    ref = es.render(scene, "CYCLES", str(tmp_path / "cycles.exr"))
    before, report = _render(scene, tmp_path, "before")
    assert report["error"] is None
    pending = [w for w in report["warnings"] if "not baked" in w]
    assert len(pending) == 3, report["warnings"]
    assert not [w for w in report["warnings"] if "not supported" in w], report["warnings"]

    blocks = _datablocks()
    selected = sorted(o.name for o in scene.objects if o.select_get())
    assert bpy.ops.firmament.bake_node_textures() == {'FINISHED'}
    # the bake leaves nothing behind and the scene as it was
    assert _datablocks() == blocks
    assert sorted(o.name for o in scene.objects if o.select_get()) == selected
    assert scene.render.engine == "FIRMAMENT"

    got, report = _render(scene, tmp_path, "after")
    assert report["error"] is None
    lines = report["warnings"]
    assert not [w for w in lines if "not baked" in w], lines
    assert any("cube_noise" in w and "polygon atlas" in w for w in lines), lines
    assert any("plane_noise" in w and "over UV map 'UVMap'" in w for w in lines), lines
    p_before, p_after = es.psnr(ref, before), es.psnr(ref, got)
    ratio = float(got.mean() / ref.mean())
    print(f"procedural textures vs Cycles: unbaked {p_before:.1f} dB, baked {p_after:.1f} dB, mean ratio {ratio:.3f}")
    if p_after < 30.0 or os.environ.get('FIRMAMENT_TEST_PNG'):
        os.makedirs(os.path.join(harness.ROOT, "out", "test-diffs"), exist_ok=True)
        es.comparison_png(os.path.join(harness.ROOT, "out", "test-diffs", "node_bake.png"), [ref, got, before])
    assert p_after >= 30.0, p_after
    assert p_after >= p_before + 10.0, (p_before, p_after)
    assert abs(ratio - 1.0) <= 0.03, ratio
    assert np.isfinite(got).all()


def _pending(report):
    return sorted(w.split("'")[1] for w in report["warnings"] if "not baked" in w)


def test_bakes_are_kept_next_to_the_blend_and_an_edit_makes_them_stale(tmp_path):
    """Saved file: the bakes go to //firmament_cache/node_bakes/ and a new session (memory
    dropped) draws them from there; moving an object keeps them, editing the tree or the mesh
    asks for a bake again; a damaged file reads as not baked and a bake repairs it."""
    node_bake.forget_memory()
    scene = _scene(64, 48)
    scene.firmament_render.samples = 1
    bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "bakes.blend"))
    scene = bpy.context.scene
    assert bpy.ops.firmament.bake_node_textures() == {'FINISHED'}
    files = sorted((tmp_path / "firmament_cache" / node_bake.SUBDIR).glob("*.exr"))
    assert len(files) == 3, files
    first, report = _render(scene, tmp_path, "saved")
    assert _pending(report) == [], report["warnings"]

    node_bake.forget_memory()                        # what the next session (or a farm node) sees
    again, report = _render(scene, tmp_path, "reloaded")
    assert _pending(report) == [], report["warnings"]
    assert np.array_equal(first, again)

    scene.objects["Sphere"].location.x += 0.2        # a move keeps the bake (object coordinates)
    _, report = _render(scene, tmp_path, "moved")
    assert _pending(report) == [], report["warnings"]

    bpy.data.node_groups["noise_group"].nodes["Noise Texture"].inputs["Scale"].default_value = 5.0
    scene.objects["Cube"].data.vertices[0].co.z += 0.3
    _, report = _render(scene, tmp_path, "edited")
    assert _pending(report) == ["Cube", "Plane"], report["warnings"]
    # a second bake does only what changed
    assert bpy.ops.firmament.bake_node_textures() == {'FINISHED'}
    assert len(sorted((tmp_path / "firmament_cache" / node_bake.SUBDIR).glob("*.exr"))) == 5

    # a damaged file: not baked (never an exception), and the next bake writes it again
    node_bake.forget_memory()
    victim = max((tmp_path / "firmament_cache" / node_bake.SUBDIR).glob("*.exr"), key=os.path.getmtime)
    victim.write_bytes(b"not an exr")
    _, report = _render(scene, tmp_path, "damaged")
    assert report["error"] is None
    assert len(_pending(report)) == 1, report["warnings"]
    assert bpy.ops.firmament.bake_node_textures() == {'FINISHED'}
    _, report = _render(scene, tmp_path, "repaired")
    assert _pending(report) == [], report["warnings"]


def test_a_cancelled_bake_keeps_what_it_baked_and_leaves_the_scene_as_it_was(tmp_path):
    """The operator's modal bakes one slot per step (Esc stops between steps): after one of three
    steps the scene is the user's again (no temporary datablock, the same engine, samples and
    selection), the finished bake is kept, and the next bake does only the other two."""
    node_bake.forget_memory()
    scene = _scene(48, 36)
    scene.cycles.samples = 7
    scene.render.engine = "FIRMAMENT"
    blocks = _datablocks()
    active = bpy.context.view_layer.objects.active
    job = node_bake.NodeBakeJob(scene, node_bake.objects_to_bake(scene, 'ALL'), size=64, samples=4)
    assert job.total == 3 and not job.done
    assert 0.3 < job.step() < 0.4
    assert _datablocks() == blocks
    assert scene.render.engine == "FIRMAMENT" and scene.cycles.samples == 7
    assert bpy.context.view_layer.objects.active == active
    again = node_bake.NodeBakeJob(scene, node_bake.objects_to_bake(scene, 'ALL'), size=64, samples=4)
    assert (again.total, again.skipped) == (2, 1)
    # an object removed before its step is reported, not raised
    bpy.data.objects.remove(bpy.data.objects[again.todo[0][0]])
    again.run()
    assert again.done and any("removed before its bake" in m for m in again.messages), again.messages
