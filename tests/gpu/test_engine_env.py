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
from bl_ext.user_default.firmament.core import env_map, sky

MARGIN_DB = 3.0


def _demo(frame, resolution=(96, 64)):
    sys.path.insert(0, os.path.join(harness.ROOT, "tools"))
    import demo_scene
    scene = demo_scene.build(bpy, resolution=resolution)
    scene.frame_set(frame)
    es._base_render_settings(scene)
    return scene


def test_gpu_atlas_matches_numpy_prefilter():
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


def _synced(scene, frame):
    scene.frame_set(frame)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    cam = sync.camera_from_object(scene.camera.evaluated_get(depsgraph), depsgraph, 32, 24)
    return sync.SceneSync().sync(depsgraph, cam)


def test_viewport_redraws_one_level_per_frame_and_completes_in_a_cycle():
    """The talk's amortised cube map: in the viewport a new sky redraws one level per frame (round
    robin), complete after one cycle of 6 frames and then equal to a final render's atlas; levels
    are stored relative to the sky's intensity, so a half-done cycle is not brighter or darker."""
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
    es.camera(scene, (0.0, -9.0, 2.2), (np.radians(86), 0.0, 0.0), lens=40.0)
    scene.cycles.max_bounces = 1
    scene.cycles.glossy_bounces = 1
    scene.cycles.diffuse_bounces = 1
    scene.cycles.samples = 128
    return scene


# measured on llvmpipe against Cycles at 128 spp: (PSNR dB, mean ratio) per sphere: chrome (0.05),
# metal 0.3, metal 0.7, grey diffuse
MEASURED = {121: ((29.5, 0.987), (29.6, 0.968), (33.7, 0.970), (30.4, 0.976))}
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
        assert value > measured[i][0] - MARGIN_DB, (i, value)
        assert abs(ratio - measured[i][1]) < RATIO_DRIFT and abs(ratio - 1.0) < 0.04, (i, ratio)
