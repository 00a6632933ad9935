"""The FIRMAMENT engine as a user meets it: F12 / bpy.ops.render.render, the render passes, the
panels it shows, and errors that never crash or leave an unexplained black frame."""
import math

import bpy
import numpy as np
import OpenEXR
import pytest

import engine_scenes as es
import harness

from bl_ext.user_default.firmament.addon.engine import pipeline, render_engine
from bl_ext.user_default.firmament.addon.engine.passes import deferred as deferred_pass


def multilayer(scene, engine, path):
    scene.render.engine = engine
    scene.render.image_settings.media_type = "MULTI_LAYER_IMAGE"
    scene.render.image_settings.color_depth = "32"
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    f = OpenEXR.File(path, separate_channels=True)
    out = {}
    for part in f.parts:
        for name, ch in part.channels.items():
            out[name] = np.asarray(ch.pixels, np.float64)
    return out


def _layer(channels, pass_name, comps):
    return np.stack([channels[f"ViewLayer.{pass_name}.{c}"] for c in comps], -1)


def test_render_passes_match_cycles(tmp_path):
    scene = es.spheres_scene(harness.new_scene(), 96, 54)
    # a perspective camera with shift: the depth pass follows the projection
    cam = scene.camera
    cam.data.type = "PERSP"
    cam.data.shift_x = 0.05
    cam.location = (0.3, -14, 0.2)
    vl = scene.view_layers[0]
    vl.use_pass_z = vl.use_pass_normal = vl.use_pass_diffuse_color = True
    scene.cycles.samples = 16
    ref = multilayer(scene, "CYCLES", str(tmp_path / "cycles.exr"))
    got = multilayer(scene, "FIRMAMENT", str(tmp_path / "firmament.exr"))
    for name in ("Combined.R", "Depth.Z", "Normal.X", "Diffuse Color.R"):
        assert f"ViewLayer.{name}" in ref
        assert f"ViewLayer.{name}" in got, sorted(got)
    hit = ref["ViewLayer.Depth.Z"] < 1e5
    assert 0.15 < hit.mean() < 0.8
    # inside the silhouettes (away from anti-aliased edges) the passes agree with Cycles'
    inner = hit.copy()
    for axis in (0, 1):
        for s in (-1, 1):
            inner &= np.roll(hit, s, axis=axis)
    depth_err = np.abs(got["ViewLayer.Depth.Z"] - ref["ViewLayer.Depth.Z"])[inner]
    assert np.median(depth_err) < 0.01 and depth_err.max() < 0.1, (np.median(depth_err), depth_err.max())
    n_ref = _layer(ref, "Normal", "XYZ")[inner]
    n_got = _layer(got, "Normal", "XYZ")[inner]
    cos = np.sum(n_ref * n_got, -1) / np.linalg.norm(n_ref, axis=-1) / np.linalg.norm(n_got, axis=-1)
    assert np.median(cos) > 0.999 and cos.min() > 0.98
    a_ref = _layer(ref, "Diffuse Color", "RGB")[inner]
    a_got = _layer(got, "Diffuse Color", "RGB")[inner]
    # Cycles folds its specular layer's albedo (its own table) into the pass, Firmament the albedo of
    # its own lobe: measured median 1e-4, 95th percentile 3.4 % apart
    rel = np.abs(a_ref - a_got).max(axis=-1) / np.maximum(a_ref.max(axis=-1), 0.05)
    print("diffuse colour vs Cycles: median", np.median(rel), "p95", np.percentile(rel, 95))
    assert np.median(rel) < 1e-3 and np.percentile(rel, 95) < 0.045, (np.median(rel), np.percentile(rel, 95))
    # the sky: Cycles' "no hit" depth
    assert np.all(got["ViewLayer.Depth.Z"][~hit & ~np.roll(hit, 1, 0) & ~np.roll(hit, -1, 0)] > 1e9)


def test_engine_shows_blender_panels_for_materials_lights_world():
    assert "FIRMAMENT" in bpy.types.EEVEE_MATERIAL_PT_surface.COMPAT_ENGINES
    assert "FIRMAMENT" in bpy.types.DATA_PT_EEVEE_light.COMPAT_ENGINES
    assert "FIRMAMENT" in bpy.types.EEVEE_WORLD_PT_surface.COMPAT_ENGINES
    assert "FIRMAMENT" in bpy.types.VIEWLAYER_PT_eevee_layer_passes_data.COMPAT_ENGINES    # Z, Normal
    assert "FIRMAMENT" in bpy.types.VIEWLAYER_PT_eevee_layer_passes_light.COMPAT_ENGINES   # Diffuse Color
    assert "FIRMAMENT" in bpy.types.RENDER_PT_color_management.COMPAT_ENGINES
    assert "FIRMAMENT" not in bpy.types.RENDER_PT_eevee_sampling.COMPAT_ENGINES           # EEVEE's own settings
    assert "FIRMAMENT" not in bpy.types.RENDER_PT_freestyle.COMPAT_ENGINES
    assert render_engine.FirmamentRenderEngine.bl_use_shading_nodes_custom is False
    assert render_engine.FirmamentRenderEngine.bl_use_gpu_context is True


def _simple(scene):
    es.floor_scene(scene, 48, 48)
    es.light(scene, "POINT", (0, 0, 1.0), energy=30.0)
    return scene


def test_unsupported_nodes_and_missing_images_are_warnings_not_errors(tmp_path):
    scene = _simple(harness.new_scene())
    floor = next(o for o in scene.objects if o.type == "MESH")
    mat = floor.data.materials[0]
    tree = mat.node_tree
    bsdf = tree.nodes["Principled BSDF"]
    bsdf.inputs["Coat Weight"].default_value = 0.5
    noise = tree.nodes.new("ShaderNodeTexNoise")
    tree.links.new(noise.outputs["Fac"], bsdf.inputs["Roughness"])
    tex = tree.nodes.new("ShaderNodeTexImage")
    img = bpy.data.images.new("gone", 4, 4)
    img.source = "FILE"
    img.filepath = str(tmp_path / "does_not_exist.png")
    tex.image = img
    tree.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    glass = bpy.data.materials.new("toony")
    gt = glass.node_tree
    gt.nodes.remove(gt.nodes["Principled BSDF"])
    g = gt.nodes.new("ShaderNodeBsdfToon")
    gt.links.new(g.outputs[0], gt.nodes["Material Output"].inputs["Surface"])
    bpy.ops.mesh.primitive_cube_add(size=0.5, location=(0, 0, 0.25))
    bpy.context.active_object.data.materials.append(glass)
    lamp = next(o for o in scene.objects if o.type == "LIGHT")
    ies_node = lamp.data.node_tree.nodes.new("ShaderNodeTexIES")
    ies_node.mode = "EXTERNAL"
    ies_node.filepath = str(tmp_path / "no_such_profile.ies")
    emission = next(n for n in lamp.data.node_tree.nodes if n.bl_idname == "ShaderNodeEmission")
    lamp.data.node_tree.links.new(ies_node.outputs["Fac"], emission.inputs["Strength"])
    img_out = es.render(scene, "FIRMAMENT", str(tmp_path / "warn.exr"))
    report = render_engine.last_report[scene.name]
    text = "\n".join(report["warnings"])
    assert report["error"] is None
    assert "Noise" in text and "Roughness" in text
    assert "does_not_exist.png" in text
    assert "Toon" in text
    assert "coat is not drawn" in text
    assert "IES profile unreadable" in text and "no_such_profile.ies" in text
    assert img_out.max() > 0.1            # drawn with the defaults, lit


def test_shader_compile_error_is_reported_with_file_and_line(tmp_path, monkeypatch):
    scene = _simple(harness.new_scene())
    broken = tmp_path / "glsl"
    broken.mkdir()
    (broken / "deferred_frag.glsl").write_text("void main()\n{\n  out_color = vec4(undefined_symbol);\n}\n")
    desc = deferred_pass.DEFERRED_DESC
    import dataclasses
    monkeypatch.setattr(deferred_pass, "DEFERRED_DESC", dataclasses.replace(desc, include_dirs=(str(broken),)))
    scene.render.engine = "FIRMAMENT"
    # Blender turns the engine's ERROR report into the operator's error (the status bar in the UI)
    with pytest.raises(RuntimeError, match=r"deferred_frag\.glsl:3"):
        bpy.ops.render.render()
    report = render_engine.last_report[scene.name]
    assert report["error"] and "deferred_frag.glsl:3" in report["error"] and "undefined_symbol" in report["error"]
    # the render result is an error frame, not a silent black one
    path = str(tmp_path / "broken.exr")
    bpy.data.images["Render Result"].save_render(path)
    img = es.read_exr(path)
    assert np.allclose(img[0, 0], render_engine.ERROR_COLOR[:3])


def test_no_camera_and_degenerate_mesh(tmp_path):
    scene = _simple(harness.new_scene())
    mesh = bpy.data.meshes.new("flat")
    mesh.from_pydata([(0, 0, 0), (1, 0, 0), (2, 0, 0)], [], [(0, 1, 2)])
    obj = bpy.data.objects.new("flat", mesh)
    scene.collection.objects.link(obj)
    es.render(scene, "FIRMAMENT", str(tmp_path / "degenerate.exr"))
    report = render_engine.last_report[scene.name]
    assert report["error"] is None
    assert any("flat" in w and "degenerate" in w for w in report["warnings"])
    scene.camera = None
    scene.render.engine = "FIRMAMENT"
    with pytest.raises(RuntimeError, match="camera"):
        bpy.ops.render.render(write_still=False)      # Blender itself refuses: "No camera found in scene"


def test_film_transparent_leaves_the_world_out_of_the_combined_alpha(tmp_path):
    scene = es.spheres_scene(harness.new_scene(), 64, 36)
    scene.world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.2, 0.3, 0.4, 1.0)
    scene.render.film_transparent = True
    scene.render.image_settings.color_mode = "RGBA"
    got = multilayer(scene, "FIRMAMENT", str(tmp_path / "transparent.exr"))
    ref = multilayer(scene, "CYCLES", str(tmp_path / "transparent_cycles.exr"))
    a_got, a_ref = got["ViewLayer.Combined.A"], ref["ViewLayer.Combined.A"]
    assert a_got.min() == 0.0 and a_got.max() == 1.0
    assert np.abs(a_got - a_ref).mean() < 0.02          # the same coverage as Cycles


def test_empty_scene_and_many_lamps_render(tmp_path):
    """No geometry at all: the world colour; then 120 shadowed lamps: more than the local shadow
    atlas holds (the brightest get tiles, the rest light unshadowed), no error."""
    scene = harness.new_scene()
    es._base(scene, 32, 24)
    es.camera(scene, (0, -5, 1), (math.radians(80), 0, 0))
    scene.world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.1, 0.2, 0.3, 1.0)
    img = es.render(scene, "FIRMAMENT", str(tmp_path / "empty.exr"))
    assert np.allclose(img, (0.1, 0.2, 0.3), atol=2e-3)
    es.floor_scene(scene, 48, 32)
    rng = np.random.default_rng(3)
    for i in range(120):
        kind = ("POINT", "SPOT")[i % 2]
        es.light(scene, kind, (rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(0.5, 2)), energy=float(rng.uniform(1, 20)))
    img = es.render(scene, "FIRMAMENT", str(tmp_path / "many.exr"))
    report = render_engine.last_report[scene.name]
    assert report["error"] is None and img.max() > 0.1 and np.isfinite(img).all()
