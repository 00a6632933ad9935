"""The AO pass (passes/ao.py, core/ao.py): SSAO and the analytic AO spheres against Cycles' ambient
occlusion, their GLSL against the numpy twins, AO on the indirect light only, the debug view and
bad input.

The oracle: every material of the scene an Ambient Occlusion node (its Distance the world's AO
distance, 64 samples) into an Emission shader, so Cycles' Combined is the AO; the engine renders
the same scene with the debug view "AO" (the AO pass's visibility, TAA-averaged), so both images
are AO and are compared as displayed (PSNR, es.psnr). Scenes are small (128 x 72) and Cycles
renders 128 spp with a fixed seed: both sides are deterministic."""
import math
import os

import bpy
import numpy as np
import pytest

import engine_scenes as es
import harness

from bl_ext.user_default.firmament.addon.engine import pipeline, sync
from bl_ext.user_default.firmament.core import ao as core_ao
from bl_ext.user_default.firmament.core import gbuffer

DIFF_DIR = os.path.join(harness.ROOT, "out", "test-diffs")
W, H = 128, 72
# issue 14's acceptance: spheres >= 40 dB, SSAO >= 25 dB; the floors here are 3 dB under what this
# machine measures (llvmpipe, Cycles 128 spp seed 1), never under the acceptance
MEASURED_DB = {"spheres": 50.4, "box_corner": 35.7, "sphere_floor": 36.0}
ACCEPTANCE_DB = {"spheres": 40.0, "box_corner": 25.0, "sphere_floor": 25.0}


def floor_db(name):
    return max(MEASURED_DB[name] - 3.0, ACCEPTANCE_DB[name])


def ao_material(name, distance):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nt = mat.node_tree
    nt.nodes.clear()
    ao = nt.nodes.new("ShaderNodeAmbientOcclusion")
    ao.samples = 64
    ao.inputs["Distance"].default_value = distance
    em = nt.nodes.new("ShaderNodeEmission")
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    nt.links.new(ao.outputs["AO"], em.inputs["Color"])
    nt.links.new(em.outputs["Emission"], out.inputs["Surface"])
    return mat


def _ao_base(scene, distance, width=W, height=H):
    es._base(scene, width, height)
    scene.world.light_settings.distance = distance
    scene.cycles.samples = 128
    scene.firmament_render.debug_view = "AO"
    scene.firmament_render.samples = 8
    return ao_material("ao", distance)


def _plane(scene, mat, size, location=(0, 0, 0), rotation=(0, 0, 0)):
    obj = es.add_mesh(scene, "primitive_plane_add", mat, size=size, location=location)
    obj.rotation_euler = rotation
    return obj


def _sphere(scene, mat, radius, location):
    obj = es.add_mesh(scene, "primitive_uv_sphere_add", mat, radius=radius, segments=64, ring_count=32,
                      location=location)
    for p in obj.data.polygons:
        p.use_smooth = True
    return obj


def box_corner_scene(scene, distance=1.0):
    """A floor and two walls meeting in an inside corner, seen from the room."""
    mat = _ao_base(scene, distance)
    _plane(scene, mat, 6.0, (1.0, 1.0, 0.0))
    _plane(scene, mat, 6.0, (1.0, -2.0, 3.0), (math.pi / 2, 0, 0))     # the wall y = -2 (faces +y)
    _plane(scene, mat, 6.0, (-2.0, 1.0, 3.0), (0, math.pi / 2, 0))     # the wall x = -2 (faces +x)
    es.camera(scene, (2.6, 2.6, 2.4), (math.radians(62), 0, math.radians(135)), lens=24)
    return scene


def sphere_floor_scene(scene, distance=1.0):
    """A sphere of radius 0.5 resting on a floor."""
    mat = _ao_base(scene, distance)
    _plane(scene, mat, 10.0)
    _sphere(scene, mat, 0.5, (0, 0, 0.5))
    es.camera(scene, (0, -3.2, 2.2), (math.radians(58), 0, 0), lens=35)
    return scene


def ao_spheres_scene(scene, distance=100.0):
    """A floor under three spheres that the camera does not see (visible_camera off) but Cycles' AO
    rays hit; in the engine each carries an AO sphere of its radius (SSAO sees only the floor)."""
    mat = _ao_base(scene, distance)
    _plane(scene, mat, 12.0)
    for r, loc in ((0.5, (-1.4, 0.3, 0.5)), (0.35, (0.4, -0.3, 0.6)), (0.6, (1.6, 0.6, 1.1))):
        obj = _sphere(scene, mat, r, loc)
        obj.visible_camera = False
        obj.firmament_ao.enabled = True
        obj.firmament_ao.radius = r / max(obj.scale)
    es.camera(scene, (0, -5.0, 4.0), (math.radians(52), 0, 0), lens=35)
    return scene


def compare(scene, tmp_path, name):
    ref = es.render(scene, "CYCLES", str(tmp_path / f"{name}_cycles.exr"))
    got = es.render(scene, "FIRMAMENT", str(tmp_path / f"{name}_firmament.exr"))
    value = es.psnr(ref, got)
    if os.environ.get("FIRMAMENT_SAVE_COMPARISONS"):
        es.comparison_png(os.path.join(DIFF_DIR, f"ao_{name}.png"), [ref, got])
    return ref, got, value


def test_ao_spheres_match_cycles(tmp_path):
    scene = ao_spheres_scene(harness.new_scene())
    ref, got, value = compare(scene, tmp_path, "spheres")
    print(f"AO spheres: {value:.1f} dB vs Cycles AO (floor {floor_db('spheres'):.1f})")
    assert ref.min() < 0.6       # not an empty agreement: the spheres darken the floor
    assert es.psnr(ref, np.where(got > 0, 1.0, 0.0)) < value - 8.0
    if value < floor_db("spheres"):
        path = os.path.join(DIFF_DIR, "ao_spheres.png")
        es.comparison_png(path, [ref, got])
        pytest.fail(f"AO spheres {value:.1f} dB < {floor_db('spheres'):.1f} vs Cycles; see {path}")


@pytest.mark.parametrize("name", ["box_corner", "sphere_floor"])
def test_ssao_matches_cycles(tmp_path, name):
    builder = {"box_corner": box_corner_scene, "sphere_floor": sphere_floor_scene}[name]
    scene = builder(harness.new_scene())
    ref, got, value = compare(scene, tmp_path, name)
    print(f"SSAO {name}: {value:.1f} dB vs Cycles AO (floor {floor_db(name):.1f})")
    assert ref.min() < 0.6
    # and the AO is what makes the agreement: an unoccluded image (all 1) is far from Cycles'
    assert es.psnr(ref, np.where(got > 0, 1.0, 0.0)) < value - 8.0
    if value < floor_db(name):
        path = os.path.join(DIFF_DIR, f"ao_{name}.png")
        es.comparison_png(path, [ref, got])
        pytest.fail(f"SSAO {name} {value:.1f} dB < {floor_db(name):.1f} vs Cycles; see {path}")


# --- GLSL against the numpy twins -------------------------------------------------------------------

GLSL_TEST_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "glsl")


def test_sphere_occlusion_glsl_matches_numpy():
    import gpu
    from bl_ext.user_default.firmament.addon.engine import shaders
    from bl_ext.user_default.firmament.addon.engine.gpu_scene import float_texture
    rng = np.random.default_rng(5)
    n = 512
    p = rng.normal(size=(n, 3))
    nrm = rng.normal(size=(n, 3))
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    r = rng.uniform(0.1, 1.5, n)
    # distances from inside the sphere to far away, every angle to the normal (a third straddles the horizon)
    dirs = rng.normal(size=(n, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    c = p + dirs * (r * rng.uniform(0.3, 12.0, n))[:, None]
    strength = rng.uniform(0, 1, n)
    reach = core_ao.sphere_reach(r, strength, 2.0)
    inputs = np.zeros((4, n, 4), np.float32)
    inputs[0, :, :3], inputs[1, :, :3], inputs[2, :, :3], inputs[2, :, 3] = p, nrm, c, r
    inputs[3, :, 0], inputs[3, :, 1] = strength, reach
    p, nrm, c, r, strength, reach = (a.astype(np.float32).astype(np.float64) for a in (p, nrm, c, r, strength, reach))
    desc = shaders.fullscreen_desc("ao_twins_test", "ao_test_frag.glsl", include_dirs=(GLSL_TEST_DIR,),
                                   samplers=((0, "FLOAT_2D", "inputs"),))
    target = gpu.types.GPUTexture((n, 1), format="RGBA32F")
    fb = gpu.types.GPUFrameBuffer(color_slots=(target,))
    with fb.bind():
        shaders.draw_fullscreen(shaders.load_shader(desc), {"inputs": float_texture(inputs)})
        got = np.frombuffer(fb.read_color(0, 0, n, 1, 4, 0, "FLOAT"), np.float32).reshape(n, 4)
    want = core_ao.sphere_occlusion(p, nrm, c, r)
    packed = np.zeros((n, core_ao.SPHERE_FLOATS))
    packed[:, :3], packed[:, 3], packed[:, 4], packed[:, 5] = c, r, strength, reach
    vis = np.array([core_ao.ao_spheres(p[i], nrm[i], packed[i]) for i in range(n)])
    crossing = (1.0 - (np.linalg.norm(c - p, axis=1) / r) ** 2 * (np.sum(nrm * (c - p), 1) /
                                                                   np.linalg.norm(c - p, axis=1)) ** 2) > 0
    assert 0.2 < crossing.mean() < 0.9 and want.max() > 0.5
    np.testing.assert_allclose(got[:, 0], want, atol=2e-4)
    np.testing.assert_allclose(got[:, 1], vis, atol=2e-4)
    np.testing.assert_allclose(got[:, 2], core_ao.ign(np.arange(n), 3.0), atol=2e-3)


def _pipeline_frame(scene, settings=None, frames=1):
    depsgraph = bpy.context.evaluated_depsgraph_get()
    w, h = scene.render.resolution_x, scene.render.resolution_y
    cam = sync.camera_from_object(scene.camera.evaluated_get(depsgraph), depsgraph, w, h)
    data = sync.SceneSync().sync(depsgraph, cam)
    pipe = pipeline.Pipeline(settings or pipeline.Settings(taa=False, ao_distance=1.0))
    for _ in range(frames):
        pipe.render_frame(data, w, h)
    return pipe, data


def _gbuffer_arrays(pipe):
    """(window depth (H, W), view-space normals (H, W, 3)) of the last frame, bottom row first."""
    t = pipe.targets
    w, h = t.size
    depth = np.frombuffer(t.depth.read(), np.float32).reshape(h, w).astype(np.float64)
    with t.gbuffer_fb.bind():
        gb1 = np.frombuffer(t.gbuffer_fb.read_color(0, 0, w, h, 4, 1, "FLOAT"), np.float32).reshape(h, w, 4)
    n_world = gbuffer.decode_normal(gb1[..., :2].astype(np.float64))
    view = np.asarray(pipe.frame.view, np.float64)
    n_view = n_world @ view[:3, :3].T
    return depth, n_view / np.linalg.norm(n_view, axis=-1, keepdims=True)


def test_ssao_and_bilateral_upsample_glsl_match_numpy():
    """One frame of the AO pass (no history, no spheres) against core.ao.ssao and
    bilateral_upsample on the same depth buffer and normals."""
    scene = box_corner_scene(harness.new_scene())
    pipe, _ = _pipeline_frame(scene)
    depth, n_view = _gbuffer_arrays(pipe)
    proj = np.asarray(pipe.frame.proj_jittered, np.float64)
    half = pipe.pass_named("ao").read_half()
    want = core_ao.ssao(depth, n_view, proj, np.linalg.inv(proj), 1.0, frame=0)
    got = half[..., 0].astype(np.float64)
    diff = np.abs(got - want)
    print(f"SSAO GLSL vs numpy: mean |diff| {diff.mean():.4f}, {np.mean(diff > 1e-3) * 100:.1f} % of texels differ")
    assert want.min() < 0.7                              # the corner is occluded
    # a float32 step that lands on the other side of a depth test flips one ray (1/8)
    assert diff.mean() < 0.01 and np.mean(diff > 1e-3) < 0.05
    np.testing.assert_allclose(half[..., 1], depth[0::2, 0::2], atol=1e-6)
    full = pipe.pass_named("ao").read_full()
    up = core_ao.bilateral_upsample(got, depth, n_view, np.linalg.inv(proj))
    np.testing.assert_allclose(full, up, atol=3e-3)      # RGBA16F target


def test_ssao_temporal_accumulation_and_reprojection_match_numpy():
    """Jittered frames with the camera still: the history is the running mean of each frame's
    estimate (a new pattern every frame); then the camera moves and the history is reprojected
    (core.ao.temporal) - both against the numpy twin, frame by frame."""
    scene = sphere_floor_scene(harness.new_scene())
    depsgraph = bpy.context.evaluated_depsgraph_get()
    w, h = W, H
    pipe = pipeline.Pipeline(pipeline.Settings(taa=True, ao_distance=1.0))
    ao_pass = pipe.pass_named("ao")
    history = None
    diffs = []
    for k in range(6):
        if k >= 4:                                     # the camera moves: reprojection from here
            scene.camera.location.x += 0.08
            depsgraph = bpy.context.evaluated_depsgraph_get()
        cam = sync.camera_from_object(scene.camera.evaluated_get(depsgraph), depsgraph, w, h)
        data = sync.SceneSync().sync(depsgraph, cam)
        frames_before = ao_pass.frames
        pipe.render_frame(data, w, h)
        frame = pipe.frame
        depth, n_view = _gbuffer_arrays(pipe)
        proj = np.asarray(frame.proj_jittered, np.float64)
        now = core_ao.ssao(depth, n_view, proj, np.linalg.inv(proj), 1.0, frame=frames_before)
        alpha = core_ao.temporal_alpha(frames_before if frame.alpha < 1.0 else 0, frame.clip)
        assert (k == 0 and alpha == 1.0) or (k < 4 and alpha == pytest.approx(1 / (k + 1))) or \
            (k >= 4 and frame.clip and alpha == core_ao.TEMPORAL_ALPHA_MOVING)
        want = core_ao.temporal(now, depth, history if history is not None else np.ones(now.shape + (2,)),
                                frame.reproject, alpha)
        got = ao_pass.read_half()
        if k > 0:                                    # the history is used (kept where it reprojects)
            assert np.mean(np.abs(want[..., 0] - now) > 1e-4) > 0.02, k
        diffs.append(float(np.abs(got[..., 0] - want[..., 0]).mean()))
        history = got.astype(np.float64)             # the GPU's own history feeds the next step
    print("SSAO temporal GLSL vs numpy, mean |diff| per frame:", " ".join(f"{d:.4f}" for d in diffs))
    assert max(diffs) < 0.01


def _world_points(pipe, depth):
    """World points and normals of the last frame's pixels (bottom row first)."""
    t = pipe.targets
    w, h = t.size
    yy, xx = np.mgrid[0:h, 0:w]
    inv_proj = np.linalg.inv(np.asarray(pipe.frame.proj_jittered, np.float64))
    ndc = np.stack([(xx + 0.5) / w * 2 - 1, (yy + 0.5) / h * 2 - 1, depth * 2 - 1, np.ones_like(depth)], -1)
    v = ndc @ inv_proj.T
    v = v[..., :3] / v[..., 3:4]
    inv_view = np.linalg.inv(np.asarray(pipe.frame.view, np.float64))
    return v @ inv_view[:3, :3].T + inv_view[:3, 3]


def test_tiled_ao_spheres_glsl_match_numpy_unculled():
    """The resolve pass's tiled spheres (SSAO off) against core.ao.ao_spheres over every sphere, no
    tiles: the culling drops nothing that matters."""
    scene = ao_spheres_scene(harness.new_scene())
    pipe, data = _pipeline_frame(scene, pipeline.Settings(taa=False, ssao=False, ao_distance=100.0))
    assert len(data.ao_spheres) == 3
    depth, n_view = _gbuffer_arrays(pipe)
    p = _world_points(pipe, depth)
    n_world = n_view @ np.asarray(pipe.frame.view, np.float64)[:3, :3]
    want = core_ao.ao_spheres(p, n_world, core_ao.pack_spheres(data.ao_spheres, 100.0))
    want = np.where(depth < 1.0, want, 1.0)
    got = pipe.pass_named("ao").read_full()
    assert want.min() < 0.5
    np.testing.assert_allclose(got, want, atol=2e-3)


def _white_world_scene(scene):
    """A Lambert-like sphere on a floor under a uniform white world (no lamps)."""
    es._base(scene, W, H)
    scene.world.node_tree.nodes["Background"].inputs["Color"].default_value = (1, 1, 1, 1)
    mat = es.principled("white", (0.8, 0.8, 0.8), roughness=1.0, specular=0.0)
    _plane(scene, mat, 10.0)
    _sphere(scene, mat, 0.5, (0, 0, 0.5))
    es.camera(scene, (0, -3.2, 2.2), (math.radians(58), 0, 0), lens=35)
    return scene


def test_ao_darkens_the_world_diffuse_light_only():
    scene = _white_world_scene(harness.new_scene())
    on, _ = _pipeline_frame(scene, pipeline.Settings(taa=False, ao_distance=1.0))
    off, _ = _pipeline_frame(scene, pipeline.Settings(taa=False, ssao=False, ao_spheres=False, ao_distance=1.0))
    ao = on.pass_named("ao").read_full()
    assert np.all(off.pass_named("ao").read_full() == 1.0)
    a, b = on.read_output()[..., :3], off.read_output()[..., :3]
    drawn = ao < 0.999
    assert drawn.mean() > 0.02 and ao.min() < 0.7
    # world light only: on = diffuse * ao + specular (f0 = 0: the small Fresnel term, not occluded)
    ratio = a[..., 1] / np.maximum(b[..., 1], 1e-6)
    assert np.all(a <= b + 1e-5)
    assert np.abs(ratio - ao)[drawn].max() < 0.06
    # a lamp's light is not occluded: with a sun and a black world, on == off
    scene.world.node_tree.nodes["Background"].inputs["Color"].default_value = (0, 0, 0, 1)
    es.light(scene, "SUN", rotation=(math.radians(30), 0, math.radians(20)), energy=3.0, angle=0.0)
    on, _ = _pipeline_frame(scene, pipeline.Settings(taa=False, ao_distance=1.0))
    off, _ = _pipeline_frame(scene, pipeline.Settings(taa=False, ssao=False, ao_spheres=False, ao_distance=1.0))
    assert on.pass_named("ao").read_full().min() < 0.7
    np.testing.assert_array_equal(on.read_output(), off.read_output())


def test_debug_view_and_pass_timing():
    """The "AO" debug view draws the AO pass's visibility; with profiling the pass is timed."""
    scene = box_corner_scene(harness.new_scene())
    pipe, _ = _pipeline_frame(scene, pipeline.Settings(taa=False, ao_distance=1.0, debug_view="AO", profile=True))
    out = pipe.read_output()
    ao = pipe.pass_named("ao").read_full()
    np.testing.assert_allclose(out[..., 0], ao, atol=1e-6)
    np.testing.assert_allclose(out[..., 2], ao, atol=1e-6)
    assert "ao" in pipe.timings
    pipe.render_frame(pipe.frame.scene, W, H)        # warm: the shaders are compiled
    print(f"AO pass at {W}x{H}: {pipe.timings['ao'] * 1000:.1f} ms (deferred {pipe.timings['deferred'] * 1000:.1f} ms)")


def test_bad_spheres_are_warnings_never_exceptions(tmp_path):
    scene = ao_spheres_scene(harness.new_scene())
    objs = [o for o in scene.objects if o.firmament_ao.enabled]
    objs[0].firmament_ao.radius = 0.0
    try:
        objs[1].firmament_ao.strength = float("nan")
    except (TypeError, ValueError):
        pass
    objs[2].scale = (0.0, 0.0, 0.0)                     # a degenerate matrix: radius 0 in the world
    pipe, data = _pipeline_frame(scene, pipeline.Settings(taa=False, ssao=False, ao_distance=100.0))
    assert len(data.ao_spheres) <= 1
    assert any("AO spheres" in w for w in data.warnings)
    assert np.all(np.isfinite(pipe.pass_named("ao").read_full()))
    # huge counts: capped with a warning by the sync's sanitiser, bounded per tile in the pass
    rng = np.random.default_rng(2)
    rows = np.c_[rng.uniform(-3, 3, (6000, 2)), rng.uniform(0.1, 1, 6000), rng.uniform(0.05, 0.3, 6000),
                 np.ones(6000)]
    kept, warnings = core_ao.sanitize_spheres(rows)
    assert len(kept) == core_ao.MAX_SPHERES and warnings
    data.ao_spheres = kept
    data.version += 1000
    pipe.render_frame(data, W, H)
    ao_pass = pipe.pass_named("ao")
    assert ao_pass.dropped > 0 and ao_pass.tile_grid[:, 1].max() <= core_ao.MAX_PER_TILE
    full = ao_pass.read_full()
    assert np.all(np.isfinite(full)) and full.min() < 0.8


def test_ao_sphere_settings_survive_save_and_reload(tmp_path):
    scene = harness.new_scene()
    obj = bpy.data.objects.new("bush", None)
    scene.collection.objects.link(obj)
    p = obj.firmament_ao
    p.enabled, p.radius, p.strength, p.offset = True, 1.25, 0.6, (0.0, 0.1, 0.5)
    scene.firmament_render.use_ssao = False
    path = str(tmp_path / "ao.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.open_mainfile(filepath=path)
    p = bpy.data.objects["bush"].firmament_ao
    assert p.enabled and p.radius == pytest.approx(1.25) and p.strength == pytest.approx(0.6)
    assert tuple(p.offset) == pytest.approx((0.0, 0.1, 0.5))
    assert bpy.context.scene.firmament_render.use_ssao is False
