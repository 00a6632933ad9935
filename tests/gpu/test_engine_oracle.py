"""The Firmament engine against Cycles, an outside oracle: the same scene rendered by both with
direct light only (black world, no bounces, denoising off), compared as displayed (Standard view
transform, peak 1). On failure a side-by-side PNG (Cycles | Firmament | x4 diff) is written to
out/test-diffs/ and named in the message.

Floors: each scene's PSNR is held about 3 dB under what it measures today (MEASURED below, this
machine, llvmpipe; Cycles renders with a fixed seed, so both sides are deterministic), and the
image's mean luminance (Firmament / Cycles) within RATIO_DRIFT of its measured value and within
RATIO_TOL of 1 (a lamp a few percent too bright or dim fails even where the PSNR has room). The
ratios measure 0.995-1.027: scenes with rough dielectrics under a sun or a spot are 1.7-2.7 %
bright. The lamps are not: a sun-lit Lambert floor measures 0.999, the same floor with roughness
0.7 and specular 0.5 1.012, so the excess is in the rough dielectric lobe (the talk's
Schlick-Smith masking, k = alpha / 2, against Cycles' Smith GGX). The references' own noise is
below every floor: Cycles against itself with another seed (FIRMAMENT_MEASURE_NOISE=1) gives
42.6 dB (three lamps with shadows) to 76.9 dB (the point lamp), ~3 dB more against a noise-free
image, so the floors are set by the engine's agreement, not by Cycles' noise."""
import math
import os

import bpy
import numpy as np
import pytest

import engine_scenes as es
import harness

from bl_ext.user_default.firmament.core import ies

DIFF_DIR = os.path.join(harness.ROOT, "out", "test-diffs")
MARGIN_DB = 3.0
RATIO_DRIFT = 0.015       # the mean-luminance ratio may move this far from what it measures ...
RATIO_TOL = 0.03          # ... and never further than this from Cycles' own mean
# name: (PSNR dB, mean-luminance ratio Firmament / Cycles) measured on the project machine
MEASURED = {
    "spheres": (37.5, 1.0173),
    "sun_floor_90": (69.6, 0.9990),
    "sun_floor_35": (78.8, 0.9996),
    "point_falloff": (58.1, 0.9970),
    "point_soft_falloff": (57.7, 0.9945),
    "spot_cone": (44.7, 0.9993),
    "ies_shape_internal": (53.7, 0.9955),
    "ies_shape_external": (53.7, 0.9955),
    "shadows_sun": (35.6, 1.0273),
    "shadows_spot": (40.9, 1.0212),
    "shadows_point": (40.6, 1.0049),
    "shadows_sun_spot_point": (35.8, 1.0237),
    "world_ambient": (41.4, 1.0065),
    # 33.3 with the hand-written Principled path (hardware-filtered mipmapped textures, cotangent-frame
    # normal map); the node compiler samples as Cycles does (no mipmaps) with MikkTSpace tangents:
    # the floor alone gains 0.5 dB, the slab loses: its bumps on the face turned from the sun are lit
    # by the shading normal where Cycles' geometry shadows them (the engine keeps no geometric normal)
    "textures": (32.5, 1.0201),
    "area_light": (59.3, 0.9999),
    "modifiers_instances": (33.9, 1.0263),
}


def luminance_ratio(got, ref):
    y = np.array([0.2126, 0.7152, 0.0722])
    return float((got[..., :3] @ y).mean() / (ref[..., :3] @ y).mean())


def compare(scene, tmp_path, name, exposure=0.0):
    ref = es.render(scene, "CYCLES", str(tmp_path / f"{name}_cycles.exr"))
    got = es.render(scene, "FIRMAMENT", str(tmp_path / f"{name}_firmament.exr"))
    value, ratio = es.psnr(ref, got, exposure), luminance_ratio(got, ref)
    measured, measured_ratio = MEASURED[name]
    floor = measured - MARGIN_DB
    print(f"{name}: PSNR {value:.1f} dB vs Cycles (floor {floor:.1f}), mean ratio {ratio:.4f}")
    if os.environ.get("FIRMAMENT_SAVE_COMPARISONS"):
        es.comparison_png(os.path.join(DIFF_DIR, f"{name}.png"), [ref, got], exposure)
    if os.environ.get("FIRMAMENT_MEASURE_NOISE"):          # Cycles against itself with another seed
        scene.cycles.seed = 2
        other = es.render(scene, "CYCLES", str(tmp_path / f"{name}_cycles_seed2.exr"))
        scene.cycles.seed = 1
        print(f"{name}: Cycles seed 1 vs 2: {es.psnr(ref, other, exposure):.1f} dB")
        scene.render.engine = "FIRMAMENT"
    if value < floor or abs(ratio - measured_ratio) > RATIO_DRIFT or abs(ratio - 1.0) > RATIO_TOL:
        path = os.path.join(DIFF_DIR, f"{name}.png")
        es.comparison_png(path, [ref, got], exposure)
        pytest.fail(f"{name}: PSNR {value:.1f} dB (floor {floor:.1f}), mean ratio {ratio:.4f} "
                    f"(measured {measured_ratio:.4f} +- {RATIO_DRIFT}, 1 +- {RATIO_TOL}) vs Cycles; see {path}")
    return ref, got, value


def test_spheres_roughness_metallic_match_cycles(tmp_path):
    scene = es.spheres_scene(harness.new_scene())
    ref, got, value = compare(scene, tmp_path, "spheres")
    # not an empty agreement: the spheres are lit and the highlights bright in both
    assert ref.max() > 5.0 and got.max() > 5.0
    lit = es.display(ref).mean(axis=-1) > 0.05
    assert lit.mean() > 0.2
    # and the engine differs measurably from a plain Lambert rendering of the same spheres
    for mat in bpy.data.materials:
        if mat.node_tree:
            b = mat.node_tree.nodes["Principled BSDF"]
            b.inputs["Metallic"].default_value = 0.0
            b.inputs["Specular IOR Level"].default_value = 0.0
    lambert = es.render(scene, "FIRMAMENT", str(tmp_path / "lambert.exr"))
    assert es.psnr(ref, lambert) < value - 5.0


@pytest.mark.parametrize("elevation", [90, 35])
def test_sun_irradiance_matches_cycles(tmp_path, elevation):
    """The sun lamp alone on a Lambert floor (no specular): its strength is the irradiance facing it."""
    scene = es.floor_scene(harness.new_scene(), 64, 64)
    es.light(scene, "SUN", rotation=(math.radians(90 - elevation), 0, math.radians(20)), energy=2.0, angle=0.0)
    ref, got, _ = compare(scene, tmp_path, f"sun_floor_{elevation}")
    # E cos(theta) / pi of a 0.8 white floor, in both
    want = 2.0 * math.sin(math.radians(elevation)) * 0.8 / math.pi
    assert np.allclose(ref.mean(), want, rtol=0.01) and np.allclose(got.mean(), want, rtol=0.01)


@pytest.mark.parametrize("distribution", ["GGX", "MULTI_GGX"])
@pytest.mark.parametrize("roughness", [0.3, 0.9])
@pytest.mark.parametrize("view", [20, 70])
def test_rough_floor_brightness_at_near_and_grazing_views(tmp_path, view, roughness, distribution):
    """A rough grey dielectric floor under a sun, seen at 20 and 70 degrees from its normal: the mean
    brightness against Cycles' Principled (GGX and multiscatter GGX). The layering (the diffuse loses
    the lobe's own directional albedo) is what holds the grazing view; MEASURED_FLOORS below."""
    scene = es._base(harness.new_scene(), 48, 48)
    t = math.radians(view)
    es.camera(scene, (0.0, -6.0 * math.sin(t), 6.0 * math.cos(t)), (t, 0.0, 0.0), ortho_scale=1.5)
    es.add_mesh(scene, "primitive_plane_add", es.principled("floor", (0.5, 0.5, 0.5), roughness,
                                                            distribution=distribution), size=40.0)
    es.light(scene, "SUN", rotation=(math.radians(40), 0, math.radians(150)), energy=3.0, angle=0.0)
    ref = es.render(scene, "CYCLES", str(tmp_path / "cycles.exr"))
    got = es.render(scene, "FIRMAMENT", str(tmp_path / "firmament.exr"))
    ratio = luminance_ratio(got, ref)
    measured = MEASURED_FLOORS[(view, roughness, distribution)]
    print(f"rough floor view {view} roughness {roughness} {distribution}: mean ratio {ratio:.4f}")
    assert abs(ratio - measured) < RATIO_DRIFT and abs(ratio - 1.0) < 0.05, (ratio, measured)


MEASURED_FLOORS = {(20, 0.3, "GGX"): 0.9974, (20, 0.3, "MULTI_GGX"): 0.9969, (20, 0.9, "GGX"): 1.0233,
                   (20, 0.9, "MULTI_GGX"): 0.9979, (70, 0.3, "GGX"): 1.0323, (70, 0.3, "MULTI_GGX"): 1.0245,
                   (70, 0.9, "GGX"): 1.0113, (70, 0.9, "MULTI_GGX"): 0.9853}


def test_point_light_falloff_matches_cycles(tmp_path):
    scene = es.floor_scene(harness.new_scene())
    es.light(scene, "POINT", (0.7, -0.4, 1.2), energy=60.0, shadow_soft_size=0.0)
    ref, got, _ = compare(scene, tmp_path, "point_falloff")
    # the inverse-square law in the engine's own numbers: along the floor from below the light
    h, w = got.shape[:2]
    centre = got[h // 2 + 4, w // 2 + 8, 1]        # near (0.7, -0.4)
    assert centre > 4 * got[2, 2, 1]


def test_soft_falloff_radius_matches_cycles(tmp_path):
    scene = es.floor_scene(harness.new_scene())
    es.light(scene, "POINT", (0.0, 0.0, 0.6), energy=20.0, shadow_soft_size=0.5)
    compare(scene, tmp_path, "point_soft_falloff")


def test_spot_cone_and_blend_match_cycles(tmp_path):
    scene = es.floor_scene(harness.new_scene())
    es.light(scene, "SPOT", (0.5, 0.0, 2.0), (math.radians(20), 0, 0), energy=300.0, shadow_soft_size=0.0,
             spot_size=math.radians(60), spot_blend=0.4)
    ref, got, _ = compare(scene, tmp_path, "spot_cone")
    lit = es.display(ref)[..., 1] > 0.2
    assert 0.05 < lit.mean() < 0.6          # a cone, not a flood


@pytest.mark.parametrize("mode", ["INTERNAL", "EXTERNAL"])
def test_ies_profile_shape_matches_cycles(tmp_path, mode):
    # an asymmetric profile: a narrow beam tilted towards one side (horizontal 0..360)
    vert = np.linspace(0, 180, 37)
    horiz = np.linspace(0, 360, 13)
    th, ph = np.meshgrid(np.radians(vert), np.radians(horiz))
    cd = 1000.0 * np.clip(np.cos(th), 0, None) ** 3 * (1.0 + 0.8 * np.cos(ph)) + 30.0
    text = ies.write_ies(None, vert, horiz, cd)
    scene = es.floor_scene(harness.new_scene())
    obj = es.light(scene, "POINT", (0.0, 0.0, 1.5), (0, 0, math.radians(30)), energy=1.5, shadow_soft_size=0.0)
    data = obj.data
    data.use_nodes = True
    tree = data.node_tree
    node = tree.nodes.new("ShaderNodeTexIES")
    node.mode = mode
    if mode == "INTERNAL":
        block = bpy.data.texts.new("beam.ies")
        block.write(text)
        node.ies = block
    else:
        path = tmp_path / "beam.ies"
        path.write_text(text)
        node.filepath = str(path)
    emission = next(n for n in tree.nodes if n.bl_idname == "ShaderNodeEmission")
    tree.links.new(node.outputs["Fac"], emission.inputs["Strength"])
    ref, got, _ = compare(scene, tmp_path, f"ies_shape_{mode.lower()}")
    # the profile is visibly asymmetric in both (the + side of its horizontal-0 axis is brighter)
    g = got[..., 1]
    assert abs(g[:, : g.shape[1] // 2].mean() - g[:, g.shape[1] // 2:].mean()) > 0.05 * g.mean() or \
        abs(g[: g.shape[0] // 2].mean() - g[g.shape[0] // 2:].mean()) > 0.05 * g.mean()


@pytest.mark.parametrize("lights", [("SUN",), ("SPOT",), ("POINT",), ("SUN", "SPOT", "POINT")])
def test_shadow_maps_match_cycles_ray_traced_shadows(tmp_path, lights):
    """Sun cascades and the local-light atlas (spot: one tile, point: six cube faces) against
    Cycles' ray-traced hard shadows; without the shadow maps the same scene falls well below."""
    scene = es.shadow_scene(harness.new_scene(), lights=lights)
    name = "shadows_" + "_".join(l.lower() for l in lights)
    ref, got, value = compare(scene, tmp_path, name)
    for obj in scene.objects:
        if obj.type == "LIGHT":
            obj.data.use_shadow = False
    unshadowed = es.render(scene, "FIRMAMENT", str(tmp_path / "unshadowed.exr"))
    assert es.psnr(ref, unshadowed) < value - 3.0


def test_clustered_culling_equals_unculled_lighting(tmp_path):
    """24 point lamps with custom distances: the clustered light lists give the same image as
    listing every lamp in every cluster (no light is missed anywhere), and the lists are short."""
    from bl_ext.user_default.firmament.addon.engine import pipeline, sync

    scene = es.many_lights_scene(harness.new_scene())
    depsgraph = bpy.context.evaluated_depsgraph_get()
    w, h = scene.render.resolution_x, scene.render.resolution_y
    cam = sync.camera_from_object(scene.camera.evaluated_get(depsgraph), depsgraph, w, h)
    data = sync.SceneSync().sync(depsgraph, cam)
    images, counts = [], []
    for clustered in (True, False):
        pipe = pipeline.Pipeline(pipeline.Settings(samples=1, taa=False, clustered=clustered))
        pipe.render_frame(data, w, h)
        images.append(pipe.read_output()[..., :3])
        counts.append(pipe.frame.resources["clusters"].counts)
    assert np.abs(images[0] - images[1]).max() < 1e-4 * images[1].max()
    assert images[1].max() > 0.5
    assert counts[1].max() == 24 and counts[0].mean() < 6, counts[0].mean()


def test_light_count_debug_view_shows_clusters(tmp_path):
    scene = es.many_lights_scene(harness.new_scene())
    scene.firmament_render.debug_view = "LIGHT_COUNT"
    img = es.render(scene, "FIRMAMENT", str(tmp_path / "debug.exr"))
    scene.firmament_render.debug_view = "NONE"
    lit = es.render(scene, "FIRMAMENT", str(tmp_path / "lit.exr"))
    assert es.psnr(lit, img) < 15.0                          # a different picture: the heat map
    hues = np.unique(np.round(es.display(img)[..., :3] * 8), axis=0)
    assert len(hues) > 8


def test_constant_world_lighting_matches_cycles(tmp_path):
    """A grey world lights the dielectric spheres: diffuse irradiance from its SH and the split-sum
    specular, against Cycles' world light. (The metal row is left out: in Cycles the smooth metals
    mirror their black-lit neighbours, an occlusion the engine does not model before the AO and
    reflection issues.)"""
    scene = es.spheres_scene(harness.new_scene())
    for obj in list(scene.objects):
        if obj.type == "MESH" and obj.data.materials[0].node_tree.nodes["Principled BSDF"].inputs["Metallic"].default_value > 0.5:
            bpy.data.objects.remove(obj)
    scene.world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.25, 0.3, 0.4, 1.0)
    scene.cycles.samples = 128
    ref, got, value = compare(scene, tmp_path, "world_ambient")
    # the background itself is the world colour in both
    assert np.allclose(got[0, 0], (0.25, 0.3, 0.4), atol=2e-3) and np.allclose(ref[0, 0], (0.25, 0.3, 0.4), atol=2e-3)


def test_textures_normal_map_emission_alpha_clip_match_cycles(tmp_path):
    scene = es.textures_scene(harness.new_scene())
    ref, got, value = compare(scene, tmp_path, "textures")
    # the textures reached the engine: without them the floor is a flat grey and falls far below
    for mat in bpy.data.materials:
        if mat.node_tree:
            for link in list(mat.node_tree.links):
                if link.from_node.bl_idname in ("ShaderNodeTexImage", "ShaderNodeNormalMap"):
                    mat.node_tree.links.remove(link)
    flat = es.render(scene, "FIRMAMENT", str(tmp_path / "flat.exr"))
    assert es.psnr(ref, flat) < value - 5.0


def test_area_light_approximation_matches_cycles_away_from_the_lamp(tmp_path):
    scene = es.floor_scene(harness.new_scene())
    es.light(scene, "AREA", (0.5, 0.3, 2.5), (math.radians(25), 0, 0), energy=120.0, size=0.4)
    compare(scene, tmp_path, "area_light")


def test_modifiers_and_instances_match_cycles(tmp_path):
    """An Array + Bevel modified cube, a collection instanced three times (with rotation and
    scale) and a text object (through to_mesh), drawn from the evaluated depsgraph."""
    scene = es.shadow_scene(harness.new_scene(), lights=("SUN",))
    cube = next(o for o in scene.objects if o.name.startswith("Cube"))
    arr = cube.modifiers.new("array", "ARRAY")
    arr.count = 3
    arr.relative_offset_displace = (1.3, 0, 0)
    cube.modifiers.new("bevel", "BEVEL").width = 0.1
    post = next(o for o in scene.objects if o.name.startswith("Cylinder"))
    coll = bpy.data.collections.new("posts")
    scene.collection.children.link(coll)
    coll.objects.link(post)
    scene.collection.objects.unlink(post)
    coll.hide_render = False
    bpy.context.view_layer.layer_collection.children["posts"].exclude = True
    for i, (x, y, rz, s) in enumerate(((-2.5, -1.5, 0.0, 1.0), (2.5, 2.0, 0.5, 1.5), (0.0, -3.0, 1.0, 0.7))):
        inst = bpy.data.objects.new(f"posts.{i}", None)
        inst.instance_type = "COLLECTION"
        inst.instance_collection = coll
        inst.location, inst.rotation_euler, inst.scale = (x, y, 0), (0, 0, rz), (s, s, s)
        scene.collection.objects.link(inst)
    curve = bpy.data.curves.new("label", "FONT")
    curve.body = "FF"
    curve.extrude = 0.1
    text = bpy.data.objects.new("label", curve)
    text.location, text.rotation_euler = (-1.0, -2.0, 0.0), (math.radians(90), 0, 0)
    text.data.materials.append(es.principled("ink", (0.9, 0.7, 0.1), 0.4))
    scene.collection.objects.link(text)
    ref, got, value = compare(scene, tmp_path, "modifiers_instances")
    # the instances and the text were drawn: without them the image moves away from Cycles'
    for obj in [o for o in scene.objects if o.instance_type == "COLLECTION" or o.type == "FONT"]:
        bpy.data.objects.remove(obj)
    without = es.render(scene, "FIRMAMENT", str(tmp_path / "without.exr"))
    assert es.psnr(ref, without) < value - 1.0
    from bl_ext.user_default.firmament.addon.engine import render_engine
    assert render_engine.last_report[scene.name]["error"] is None


@pytest.mark.parametrize("frame, measured_psnr, measured_ratio", [(66, 35.7, 0.956), (121, 45.6, 1.013)])
def test_rigged_scene_renders_in_cycles_exposure(tmp_path, frame, measured_psnr, measured_ratio):
    """The demo scene with the Firmament rig (sun, sky, automatic exposure): the exposure is in the
    rig's lamps and sky, so the engine's ground is as bright as Cycles' (direct light only) at
    dawn and at noon. Its specular reflection of the sky is the prefiltered sky environment, its
    diffuse sky light the environment's SH (with the ground below the horizon; it was the probes'
    mirrored sky: -1.8 % at dawn, now -3.4 %). At dawn (sun 7 deg) the two errors left nearly
    cancel: without its specular layer the engine's ground is +8 % (+19 % of the sky light alone:
    no sky occlusion by the objects before the AO issue, and the SH's +8 % for an upward normal at
    a low sun), the rough (0.9) specular at grazing angles is short (the split sum's N = V = R
    lobe against a horizon glow). A grey ground alone: test_engine_env (+1.4 % at dawn).
    With the AO pass (issue 14, the rig's world: AO distance 10 m) the objects occlude the sky light
    on the ground as Cycles' shadow rays do: at dawn the ratio goes 0.968 -> 0.956 (the short
    specular is no longer hidden by the missing occlusion), the PSNR 35.5 -> 35.7 dB; noon 1.012."""
    import sys
    sys.path.insert(0, os.path.join(harness.ROOT, "tools"))
    import demo_scene
    scene = demo_scene.build(bpy, resolution=(160, 90))
    scene.firmament.use_clouds = False   # what is measured here is not the clouds (their own tests)
    # nor the far fog: Cycles' sky light crosses its volume, the engine's world light does not see it yet
    # (at frame 121 with it on: ratio 0.970 where 1.013 is measured without; README)
    scene.firmament.use_far_fog = False
    scene.frame_set(frame)
    es._base_render_settings(scene)
    ref = es.render(scene, "CYCLES", str(tmp_path / "rig_cycles.exr"))
    got = es.render(scene, "FIRMAMENT", str(tmp_path / "rig_firmament.exr"))
    ground = slice(60, 90)                          # rows below the horizon and the objects
    ratio = got[ground].mean() / ref[ground].mean()
    print(f"rig frame {frame}: ground mean ratio {ratio:.3f}, PSNR {es.psnr(ref[ground], got[ground]):.1f} dB")
    tol = RATIO_TOL + (0.02 if frame == 66 else 0.0)            # dawn: the short specular above
    assert abs(ratio - measured_ratio) < RATIO_DRIFT and abs(ratio - 1.0) < tol, ratio
    assert es.psnr(ref[ground], got[ground]) > measured_psnr - MARGIN_DB
