"""The sky environment (the talk's dynamic sky cubemap, core/env_map.py's prefiltered atlas) on the
demo rig: the GPU atlas against its numpy twin, and metal spheres reflecting the sky against
Cycles rendering the same world.

Outside oracle: Cycles (the rig's world node group, the sun lamp), one glossy bounce, no ground
object (the world's own lower half is the ground, as in the atlas)."""
import os
import sys

import bpy
import numpy as np
import pytest

import engine_scenes as es
import harness

from bl_ext.user_default.firmament.addon.engine import pipeline, sync
from bl_ext.user_default.firmament.addon.engine.passes import sky_env as sky_env_pass
from bl_ext.user_default.firmament.core import env_map, sky

MARGIN_DB = 3.0


def _demo(frame, resolution=(96, 64)):
    sys.path.insert(0, os.path.join(harness.ROOT, "tools"))
    import demo_scene
    scene = demo_scene.build(bpy, resolution=resolution)
    scene.firmament.use_clouds = False   # what is measured here is not the clouds (their own tests)
    scene.firmament.use_far_fog = False  # nor the far fog (test_engine_far_fog.py)
    scene.frame_set(frame)
    es._base_render_settings(scene)
    return scene


def test_gpu_atlas_matches_numpy_prefilter():
    sky_env_pass._ATLAS_MEMO.clear()             # drawn here, not taken from an earlier test's pipeline
    scene = _demo(121)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    cam = sync.camera_from_object(scene.camera.evaluated_get(depsgraph), depsgraph, 32, 24)
    data = sync.SceneSync().sync(depsgraph, cam)
    pipe = pipeline.Pipeline(pipeline.Settings(taa=False))
    pipe.render_frame(data, 32, 24)
    env_pass = pipe.pass_named("sky_env")
    sky_env = pipe.frame.resources["sky_env"]
    assert sky_env.valid and env_pass.redraws == len(env_map.LEVEL_SIZES)        # every level, at once
    got = env_pass.read_atlas() * sky_env.intensity          # stored relative to the sky's intensity
    frame, luts = data.environment.sky_frame, data.environment.luts
    want = env_map.build_atlas(lambda d: sky.sky_radiance(d, frame, luts, camera=False))
    for k, (x0, y0) in enumerate(env_map.LEVEL_RECTS):
        s = env_map.LEVEL_SIZES[k]
        g, w = got[y0:y0 + s, x0:x0 + s], want[y0:y0 + s, x0:x0 + s]
        err = np.abs(g - w).max() / np.abs(w).max()
        mean_err = np.abs(g - w).mean() / np.abs(w).mean()
        print(f"env level {k} (roughness {env_map.LEVEL_ROUGHNESS[k]}): max error {err:.2e} of the peak, "
              f"mean {mean_err:.2e}")
        # float32 sample directions: near the horizon a sample flips between the sky and the ground
        # (a step in the sky function; 1 of 96 samples is ~1 %), on the aureole it lands a little
        # elsewhere: measured max 1.6e-4 (level 0) .. 2.2e-2 (level 5), mean 3e-5 .. 1.7e-3
        assert err < 3e-2 and mean_err < 2.5e-3, (k, err, mean_err)
    # the same sky again: nothing redrawn
    pipe.render_frame(data, 32, 24)
    assert env_pass.redraws == len(env_map.LEVEL_SIZES)
    # lookups between levels and texels: the GLSL env_radiance is what core.env_map.lookup gives,
    # checked through the lit result below; here the numpy lookup is exact on texel centres
    d = env_map.texel_directions(2).reshape(-1, 3)[::37]
    np.testing.assert_allclose(env_map.lookup(want, d, 0.4), want[64:96, 128:160].reshape(-1, 3)[::37], rtol=1e-9)


def test_diffuse_sky_light_is_the_atlas_sh_projection():
    """The talk's "SH projection of cubemap": the lit passes' sky SH (`sky_sh_buf`) is level 0 of
    the atlas projected on the GPU (env_sh_frag.glsl) = core.env_map.project_sh of the same texels,
    = the quadrature projection of the sky function over the whole sphere (the ground included,
    not the probes' mirrored sky), and the user's ground albedo reaches it."""
    from bl_ext.user_default.firmament.core import probe_fit
    from bl_ext.user_default.firmament.core import sh as sh_mod
    scene = _demo(71)
    data = _synced(scene, 71)
    pipe = pipeline.Pipeline(pipeline.Settings(taa=False))
    pipe.render_frame(data, 32, 24)
    env_pass = pipe.pass_named("sky_env")
    sky_env = pipe.frame.resources["sky_env"]
    assert data.sky_sh is None                                     # no CPU projection any more
    level0 = env_pass.read_atlas()[:128, :128]
    twin = env_map.project_sh(level0) * sky_env.intensity
    np.testing.assert_allclose(sky_env.sky_sh, twin, rtol=1e-4, atol=1e-6 * np.abs(twin).max())
    frame, luts = data.environment.sky_frame, data.environment.luts
    fn = lambda d: sky.sky_radiance(d, frame, luts, camera=False)
    exact = probe_fit.sky_sh(fn, 96, horizon="none")
    normals = np.array([[0, 0, 1.0], [0, 0, -1.0], [1.0, 0, 0], [0, 1.0, 0], [-0.6, 0.0, 0.8]])
    e_gpu = sh_mod.sh9_irradiance(sky_env.sky_sh, normals)
    e_exact = sh_mod.sh9_irradiance(exact, normals)
    print("irradiance GPU / quadrature:", (e_gpu / e_exact).round(4).tolist())
    # level 0's texels are means over four points (core.env_map.LEVEL0_SUBSAMPLES): measured within
    # 1e-3 of the converged quadrature (point-sampled texels were 1-4 % high: the horizon's texels)
    np.testing.assert_allclose(e_gpu, e_exact, rtol=3e-3)
    mirrored = sh_mod.sh9_irradiance(probe_fit.sky_sh(fn, 48, horizon="mirror"), normals)
    # a downward normal sees the ground (sunlit, warm: R > B), not the mirrored blue sky (B > R)
    assert e_gpu[1][0] > 1.2 * e_gpu[1][2] and mirrored[1][2] > 1.2 * mirrored[1][0], (e_gpu[1], mirrored[1])
    # the user's ground: a bright one lights a downward normal more, an upward one hardly
    scene.firmament.ground_albedo = (0.9, 0.9, 0.9)
    bright = _synced(scene, 71)
    pipe.render_frame(bright, 32, 24)
    e_bright = sh_mod.sh9_irradiance(pipe.frame.resources["sky_env"].sky_sh, normals)
    assert np.all(e_bright[1] > 2.0 * e_gpu[1]), (e_bright[1], e_gpu[1])
    assert np.all(np.abs(e_bright[0] / e_gpu[0] - 1.0) < 0.15)


def _synced(scene, frame):
    scene.frame_set(frame)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    cam = sync.camera_from_object(scene.camera.evaluated_get(depsgraph), depsgraph, 32, 24)
    return sync.SceneSync().sync(depsgraph, cam)


def test_a_new_pipeline_takes_the_atlas_of_a_sky_drawn_before():
    """Every F12 makes a new pipeline: the atlas a previous one drew for the same sky is uploaded
    again (sky_env._ATLAS_MEMO) instead of redrawn, the same texels and SH; a new sky is drawn."""
    sky_env_pass._ATLAS_MEMO.clear()
    scene = _demo(121)
    data = _synced(scene, 121)
    a = pipeline.Pipeline(pipeline.Settings(taa=False))
    a.render_frame(data, 32, 24)
    b = pipeline.Pipeline(pipeline.Settings(taa=False))
    b.render_frame(data, 32, 24)
    pa, pb = a.pass_named("sky_env"), b.pass_named("sky_env")
    assert pa.redraws == len(env_map.LEVEL_SIZES) and pa.reuses == 0
    assert pb.redraws == 0 and pb.reuses == 1
    np.testing.assert_array_equal(pb.read_atlas(), pa.read_atlas())
    np.testing.assert_array_equal(b.frame.resources["sky_env"].sky_sh, a.frame.resources["sky_env"].sky_sh)
    c = pipeline.Pipeline(pipeline.Settings(taa=False))
    c.render_frame(_synced(scene, 140), 32, 24)
    assert c.pass_named("sky_env").redraws == len(env_map.LEVEL_SIZES)


def test_viewport_redraws_one_level_per_frame_and_completes_in_a_cycle():
    """The talk's amortised cube map: in the viewport a new sky redraws one level per frame (round
    robin), complete after one cycle of 6 frames and then equal to a final render's atlas; levels
    are stored relative to the sky's intensity, so a half-done cycle is not brighter or darker."""
    sky_env_pass._ATLAS_MEMO.clear()
    scene = _demo(121)
    levels = len(env_map.LEVEL_SIZES)
    first, later = _synced(scene, 121), _synced(scene, 140)       # noon, then two hours on
    pipe = pipeline.Pipeline(pipeline.Settings(taa=False, amortise_sky_env=True))
    env_pass = pipe.pass_named("sky_env")
    pipe.render_frame(first, 32, 24)
    assert env_pass.redraws == levels                              # nothing to amortise from: all
    old = env_pass.read_atlas()
    for step in range(1, levels + 1):
        pipe.render_frame(later, 32, 24)
        assert env_pass.redraws == levels + step
    final = pipeline.Pipeline(pipeline.Settings(taa=False))
    final.render_frame(later, 32, 24)
    want = final.pass_named("sky_env").read_atlas()
    np.testing.assert_allclose(env_pass.read_atlas(), want, rtol=1e-5, atol=1e-7 * np.abs(want).max())
    assert not np.allclose(old, want, rtol=1e-3)                   # the sky did change
    pipe.render_frame(later, 32, 24)
    assert env_pass.redraws == 2 * levels                          # a still sky: nothing more


def _spheres_scene(frame):
    scene = _demo(frame, resolution=(160, 72))
    for name in ("Ground", "Cube", "Sphere", "Suzanne"):
        bpy.data.objects.remove(scene.objects[name])
    mats = [es.principled(f"metal {r}", (0.95, 0.95, 0.95), r, metallic=1.0) for r in (0.05, 0.3, 0.7)]
    mats.append(es.principled("grey", (0.5, 0.5, 0.5), 1.0, specular=0.0))
    for i, mat in enumerate(mats):
        sph = es.add_mesh(scene, "primitive_uv_sphere_add", mat, radius=0.9, location=(-3.3 + 2.2 * i, 0.0, 1.6),
                          segments=48, ring_count=24)
        for p in sph.data.polygons:
            p.use_smooth = True
        # what is under test is the sky in the reflections: the spheres do not see each other in
        # Cycles (the engine has no inter-reflection before SSR), and a convex sphere never sees
        # itself, so glossy and diffuse rays see the world only
        sph.visible_glossy = sph.visible_diffuse = False
    es.camera(scene, (0.0, -9.0, 2.2), (np.radians(86), 0.0, 0.0), lens=40.0)
    scene.cycles.max_bounces = 1
    scene.cycles.glossy_bounces = 1
    scene.cycles.diffuse_bounces = 1
    scene.cycles.samples = 128
    # the engine's SSR does not honour ray visibility (visible_glossy): it would show the spheres in
    # one another, which Cycles is told not to; the sky in the reflection is what is under test
    scene.firmament_render.use_ssr = False
    return scene


# measured on llvmpipe against Cycles at 128 spp: (PSNR dB, mean ratio) per sphere: chrome (0.05),
# metal 0.3, metal 0.7, grey diffuse; noon and 7:00 (sun 13 deg). At 7:00 the chrome's mean is
# short by the sun lamp's highlight near its rim (Cycles: peak 328, the engine 70; without the
# lamp in Cycles' glossy rays the ratio is 1.04): the engine shades the sun as a direction, not a
# 0.53-degree disk, so on a near-mirror its highlight is sub-pixel at grazing angles and the jittered
# samples miss most of it. The sky in the reflection is what this test is about (38 dB).
MEASURED = {121: ((41.3, 0.994), (36.9, 0.980), (36.4, 0.976), (50.2, 1.000)),
            71: ((38.1, 0.850), (37.1, 0.985), (33.7, 0.956), (43.7, 1.005))}
GOAL_DB = 30.0                 # the bound for the sky in metal reflections
RATIO_DRIFT = 0.015


@pytest.mark.parametrize("frame", sorted(MEASURED))
def test_metal_spheres_reflect_the_sky_like_cycles(tmp_path, frame):
    """Chrome and rough metal reflect the prefiltered sky (split sum), the grey sphere is lit by the
    sky's SH and the sun: each within a few percent of Cycles' mean, and no worse than measured."""
    measured = MEASURED[frame]
    scene = _spheres_scene(frame)
    ref = es.render(scene, "CYCLES", str(tmp_path / "cycles.exr"))
    got = es.render(scene, "FIRMAMENT", str(tmp_path / "firmament.exr"))
    es.write_png(str(tmp_path / "compare.png"), np.concatenate([es.display(ref), es.display(got)], 1))
    w = ref.shape[1]
    for i in range(4):                                  # one column band per sphere
        cols = slice(int(w * (0.13 + 0.245 * i)), int(w * (0.13 + 0.245 * i + 0.22)))
        a, b = ref[:, cols], got[:, cols]
        value = es.psnr(a, b)
        ratio = b.mean() / a.mean()
        print(f"sphere {i}: {value:.1f} dB, mean ratio {ratio:.3f}")
        assert value > max(measured[i][0] - MARGIN_DB, GOAL_DB), (i, value)
        assert abs(ratio - measured[i][1]) < RATIO_DRIFT, (i, ratio)
        # the grey sphere: the 3 % for diffuse sky light; the metals: 5 % (the chrome at
        # 7:00: its sun highlight, above)
        bound = 0.03 if i == 3 else 0.16 if (frame, i) == (71, 0) else 0.05
        assert abs(ratio - 1.0) < bound, (i, ratio)


# measured on llvmpipe against Cycles (128 spp): the mean ratio of a grey Lambertian ground alone
# under the rig (sun + the sky's SH from the atlas), dawn 7:00 and noon
GROUND_MEASURED = {71: 1.014, 121: 1.003}


@pytest.mark.parametrize("frame", sorted(GROUND_MEASURED))
def test_grey_ground_is_lit_by_sun_and_sky_like_cycles(tmp_path, frame):
    """A grey diffuse ground (nothing else in the scene) lit by the rig's sun and the sky's SH
    projected from the atlas: the issue's 3 % of Cycles' mean. The SH's own limit: for an upward
    normal a 9-coefficient sky is 4-8 % above the exact irradiance at sun 2-20 deg (the bright
    horizon band rings; the probes' mirrored horizon is 10-15 % above, windowing worse still:
    measured in numpy against a 96-node quadrature); the sun dilutes it."""
    scene = _demo(frame, resolution=(96, 54))
    for name in ("Ground", "Cube", "Sphere", "Suzanne"):
        bpy.data.objects.remove(scene.objects[name])
    es.add_mesh(scene, "primitive_plane_add", es.principled("grey", (0.5, 0.5, 0.5), 1.0, specular=0.0), size=400.0)
    es.camera(scene, (0.0, 0.0, 3.0), (np.radians(40), 0.0, 0.0), lens=35.0)
    scene.cycles.samples = 64
    ref = es.render(scene, "CYCLES", str(tmp_path / "cycles.exr"))
    got = es.render(scene, "FIRMAMENT", str(tmp_path / "firmament.exr"))
    ratio = got.mean() / ref.mean()
    print(f"frame {frame}: grey ground mean ratio {ratio:.4f}, {es.psnr(ref, got):.1f} dB")
    assert abs(ratio - GROUND_MEASURED[frame]) < RATIO_DRIFT and abs(ratio - 1.0) < 0.03, ratio


def test_the_atlas_sees_the_far_fog_like_numpy():
    """With the weather's far fog on (noon, Partly cloudy: visible), level 0 of the atlas is the sky
    seen through it from the camera (core.far_fog.apply_environment), and the SH follows."""
    sky_env_pass._ATLAS_MEMO.clear()
    scene = _demo(121)
    scene.firmament.use_far_fog = True
    scene.frame_set(121)
    assert scene.firmament.far_fog_object is not None          # visible at this frame
    data = _synced(scene, 121)
    pipe = pipeline.Pipeline(pipeline.Settings(taa=False))
    pipe.render_frame(data, 32, 24)
    env_pass, sky_env = pipe.pass_named("sky_env"), pipe.frame.resources["sky_env"]
    got = env_pass.read_atlas() * sky_env.intensity
    env = data.environment
    params, colour = env.far_fog
    z = float(data.camera.position[2])
    from bl_ext.user_default.firmament.core import far_fog
    clear_sky = env_map.build_atlas(lambda d: sky.sky_radiance(d, env.sky_frame, env.luts, camera=False))
    want = env_map.build_atlas(lambda d: far_fog.apply_environment(
        sky.sky_radiance(d, env.sky_frame, env.luts, camera=False), z, d, params, colour))
    s = env_map.LEVEL_SIZES[0]
    g, w, c = (a[:s, :s] for a in (got, want, clear_sky))
    err = np.abs(g - w).max() / np.abs(w).max()
    fogged = np.abs(w - c).max() / np.abs(w).max()
    print(f"atlas level 0 with the far fog: max error {err:.2e} of the peak (the fog changes it by {fogged:.2e})")
    assert fogged > 0.02                          # the fog is in the atlas's numpy twin
    assert err < 3e-3, err


def test_grey_ground_under_the_far_fog_is_lit_like_cycles(tmp_path, monkeypatch):
    """The grey ground of the test above at noon with the weather's far fog on: Cycles' diffuse rays
    cross the far fog's volume, the engine's sky light is the atlas seen through it. Measured: x1.000
    (x0.958 with the atlas drawn without the fog)."""
    scene = _demo(121, resolution=(96, 54))
    scene.firmament.use_far_fog = True
    for name in ("Ground", "Cube", "Sphere", "Suzanne"):
        bpy.data.objects.remove(scene.objects[name])
    es.add_mesh(scene, "primitive_plane_add", es.principled("grey", (0.5, 0.5, 0.5), 1.0, specular=0.0), size=400.0)
    es.camera(scene, (0.0, 0.0, 3.0), (np.radians(40), 0.0, 0.0), lens=35.0)
    scene.frame_set(121)
    assert scene.firmament.far_fog_object is not None
    scene.cycles.samples = 64
    ref = es.render(scene, "CYCLES", str(tmp_path / "cycles.exr"))
    got = es.render(scene, "FIRMAMENT", str(tmp_path / "firmament.exr"))
    sky_env_pass._ATLAS_MEMO.clear()
    with monkeypatch.context() as m:
        m.setattr(sky_env_pass, "far_fog_push", lambda env, camera: {k: (0.0,) * 4 for k in ("u_ff0", "u_ff1", "u_ff_colour")})
        unfogged = es.render(scene, "FIRMAMENT", str(tmp_path / "unfogged.exr"))
    sky_env_pass._ATLAS_MEMO.clear()
    ratio, before = got.mean() / ref.mean(), unfogged.mean() / ref.mean()
    print(f"grey ground under the far fog at noon: engine/Cycles x{ratio:.4f} (x{before:.4f} with its sky light unfogged)")
    assert abs(ratio - 1.0) < 0.03 and abs(ratio - 1.0) < abs(before - 1.0), (ratio, before)
