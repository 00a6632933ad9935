"""Issue 15's weather acceptance, the engine's part: with dark objects at 12 m and 150 m, the Fog
preset at 10:00 takes at least half of the far object's contrast against the horizon away, and
less of the near one's, where the Clear preset keeps both; in the engine (near and far fog) and in
Cycles and EEVEE (the far fog's volume: they do not draw the froxels' near fog)."""
import math

import bpy
import numpy as np
import pytest

import engine_scenes as es
import gi_scenes as gs
import harness
from bl_ext.user_default.firmament.addon import presets

W, H = 192, 108


def preset_path(stem):
    return {p.rsplit("/", 1)[-1].rsplit(".", 1)[0]: p for _, p in presets.preset_files()}[stem]


def _scene(fog_frame=100, transition=0.0, size=(W, H)):
    scene = harness.new_scene()
    es._base_render_settings(scene)
    scene.render.resolution_x, scene.render.resolution_y = size
    scene.render.resolution_percentage = 100
    gs.rig(scene, hour=10.0, clouds_at_start=False)
    props = scene.firmament
    for stem in ("clear", "fog"):
        assert bpy.ops.firmament.weather_load(filepath=preset_path(stem)) == {'FINISHED'}
    names = [w.name for w in props.weathers]
    scene.frame_set(1)
    assert bpy.ops.firmament.weather_key_add(weather=names[0], transition=0.0) == {'FINISHED'}
    scene.frame_set(fog_frame)
    assert bpy.ops.firmament.weather_key_add(weather=names[1], transition=transition) == {'FINISHED'}
    es.add_mesh(scene, "primitive_plane_add", es.principled("ground", (0.3, 0.3, 0.3), 1.0, specular=0.0), size=2000.0)
    dark = es.principled("dark", (0.03, 0.03, 0.03), 1.0, specular=0.0)
    near = es.add_mesh(scene, "primitive_cube_add", dark, size=1.0, location=(-2.2, 12.0, 1.0))
    near.scale = (1.0, 1.0, 2.0)
    far = es.add_mesh(scene, "primitive_cube_add", dark, size=1.0, location=(20.0, 150.0, 6.0))
    far.scale = (10.0, 10.0, 12.0)
    es.camera(scene, (0.0, 0.0, 1.7), (math.radians(90), 0.0, 0.0), lens=35.0)
    scene.firmament_render.samples = 1
    scene.firmament_render.use_taa = False
    return scene, near, far


def _contrasts(scene, tmp_path, frame, near, far, engine="FIRMAMENT", masks=None):
    """(near, far) contrast of the dark objects against the horizon above them at `frame`, and the
    masks used: each object's pixels and a band of horizon above it, found where hiding the object
    changes the frame (or the given masks: a fogged object may have all but vanished)."""
    scene.frame_set(frame)
    img = es.render(scene, engine, str(tmp_path / f"f{frame}.exr")).mean(-1)
    out, found = [], []
    for k, obj in enumerate((near, far)):
        obj.hide_render = True
        without = es.render(scene, engine, str(tmp_path / f"f{frame}_{obj.name}.exr")).mean(-1)
        obj.hide_render = False
        if masks is None:
            mask = np.abs(img - without) > 0.05 * without.max()
            rows, cols = np.nonzero(mask)
            top = rows.min()
            inside = mask & (np.arange(img.shape[0])[:, None] > top + 2)
            above = np.zeros_like(mask)
            above[max(top - 4, 0):top - 1, cols.min() + 2:cols.max() - 1] = True      # the horizon above it
        else:
            inside, above = masks[k]
        found.append((inside, above))
        horizon = without[above].mean()
        out.append((horizon - img[inside].mean()) / horizon)
    return out, found


def test_the_fog_preset_takes_the_far_objects_contrast_and_less_of_the_near_ones(tmp_path):
    scene, near, far = _scene()
    scene.frame_set(100)
    from bl_ext.user_default.firmament.addon import evaluation
    density = evaluation.current(scene).params["VOLLIGHT_FOG_DENSITY"]
    (clear_near, clear_far), masks = _contrasts(scene, tmp_path, 1, near, far)
    (fog_near, fog_far), _ = _contrasts(scene, tmp_path, 100, near, far, masks=masks)
    print(f"fog density at 10:00 {density:.4f} /m; contrast against the horizon: near {clear_near:.3f} -> {fog_near:.3f}, "
          f"far {clear_far:.3f} -> {fog_far:.3f}")
    assert density > 0.005
    assert clear_near > 0.5 and clear_far > 0.5          # both dark against a clear horizon
    assert fog_far <= 0.5 * clear_far                    # at least half of the far contrast gone
    assert fog_near / clear_near > fog_far / clear_far   # and less of the near one's


@pytest.mark.parametrize("engine", ["CYCLES", "BLENDER_EEVEE"])
def test_the_fog_preset_in_cycles_and_eevee(tmp_path, engine):
    scene, near, far = _scene(size=(128, 72))
    scene.camera.data.clip_end = 10000.0           # Cycles draws no far fog past the clip end (the panel says)
    scene.cycles.samples, scene.cycles.volume_step_rate = 8, 4.0     # the fog is smooth over tens of metres
    e = scene.eevee
    e.volumetric_start, e.volumetric_end = 0.5, 2000.0     # the fog's end at 10:00 is 1750 m
    e.volumetric_tile_size, e.volumetric_samples, e.taa_render_samples = '2', 96, 2
    e.volumetric_sample_distribution = 0.9
    (clear_near, clear_far), masks = _contrasts(scene, tmp_path, 1, near, far, engine)
    assert scene.firmament.far_fog_object is None          # the Clear preset at 10:00 has no visible far fog
    (fog_near, fog_far), _ = _contrasts(scene, tmp_path, 100, near, far, engine, masks=masks)
    assert scene.firmament.far_fog_object is not None
    print(f"{engine}: contrast against the horizon: near {clear_near:.3f} -> {fog_near:.3f}, "
          f"far {clear_far:.3f} -> {fog_far:.3f}")
    assert clear_near > 0.5 and clear_far > 0.5
    assert fog_far <= 0.5 * clear_far
    assert fog_near / clear_near > fog_far / clear_far


def test_the_fog_is_stable_over_60_still_viewport_frames():
    """Issue 15: 60 still frames in the viewport (TAA jitter on) with mean frame-to-frame SSIM
    >= 0.98: the froxels are rebuilt every frame from the same inputs, so the fog does not shimmer,
    and the fog is in the frames (against the same frames with its density at 0)."""
    from bl_ext.user_default.firmament.addon.engine import pipeline, sync
    from test_engine_clouds import _ssim
    scene, _near, _far = _scene()
    scene.frame_set(100)
    w, h = 96, 54
    lum = np.array([0.2126, 0.7152, 0.0722])

    def frames(n):
        depsgraph = bpy.context.evaluated_depsgraph_get()
        cam = sync.camera_from_object(scene.camera.evaluated_get(depsgraph), depsgraph, w, h)
        data = sync.SceneSync().sync(depsgraph, cam)
        pipe = pipeline.Pipeline(pipeline.Settings(taa=True, samples=16, amortise_sky_env=True))
        out = []
        for _ in range(n):
            pipe.render_frame(data, w, h)
            out.append(es.display(pipe.read_output()[..., :3].astype(np.float64)) @ lum)
        return out, pipe
    fogged, pipe = frames(60)
    assert pipe.pass_named("fog").params.on
    ssim = [_ssim(fogged[k], fogged[k + 1]) for k in range(59)]
    o = scene.firmament.overrides
    o.use_vollight_fog_density, o.vollight_fog_density = True, 0.0
    scene.frame_set(100)
    clear, _ = frames(1)
    print(f"fog in the viewport: mean frame-to-frame SSIM {np.mean(ssim):.4f} (min {min(ssim):.4f}); "
          f"mean display change the fog makes {np.abs(fogged[-1] - clear[0]).mean():.3f}")
    assert np.mean(ssim) >= 0.98
    assert np.abs(fogged[-1] - clear[0]).mean() > 0.02


def test_a_transition_from_clear_to_fog_fades_the_fog_in_without_a_step(tmp_path):
    """The acceptance's "a transition from Clear to Fog on the track fades the fog in continuously (no
    step between frames larger than the transition rate allows)". The track's weight is a smoothstep
    over the transition (core.weather), steepest at 1.5 / transition per frame: the near fog's density
    may change by at most that share of the two weathers' difference in a frame, and the frame itself
    (the mean of its pixels' changes) by no more than the same share of its whole change times the
    fog's own non-linearity (1 - exp(-tau): at most x2.5 here); before the key the frame is the clear
    one, after the transition the fog's."""
    from bl_ext.user_default.firmament.addon import evaluation
    start, length = 10, 24
    scene, near, far = _scene(fog_frame=start, transition=float(length), size=(96, 54))
    o = scene.firmament.overrides
    o.use_wind_speed, o.wind_speed = True, 0.0          # still air: the Fog preset's noise would drift
    o.use_wind_gust, o.wind_gust = True, 0.0
    frames = list(range(start - 2, start + length + 3))
    density, imgs = [], []
    for f in frames:
        scene.frame_set(f)
        density.append(evaluation.current(scene).params["VOLLIGHT_FOG_DENSITY"])
        imgs.append(es.render(scene, "FIRMAMENT", str(tmp_path / f"t{f}.exr")))
    density, imgs = np.array(density), np.array(imgs)
    means = imgs.mean(axis=(1, 2, 3))
    d_steps = np.abs(np.diff(density))
    m_steps = np.abs(np.diff(imgs, axis=0)).mean(axis=(1, 2, 3))        # mean |change| of a pixel per frame
    d_total, m_total = abs(density[-1] - density[0]), np.abs(imgs[-1] - imgs[0]).mean()
    print(f"transition over {length} frames: density {density[0]:.4f} -> {density[-1]:.4f}, largest step "
          f"{d_steps.max() / d_total:.3f} of the change (smoothstep bound {1.5 / length:.3f}); a pixel's mean change "
          f"{m_total:.4f} in all, largest step {m_steps.max() / m_total:.3f} of it")
    assert density[-1] > 0.005 and density[0] < 0.2 * density[-1]
    assert d_steps.max() <= 1.5 / length * d_total * 1.02
    assert np.all(np.diff(density) >= -1e-9)                 # it only thickens
    assert m_total > 0.02 * means[0]                         # the fog changes the picture
    assert m_steps.max() <= 2.5 * 1.5 / length * m_total
    assert m_steps[:2].max() <= 1e-6 * means[0] and m_steps[-2:].max() <= 1e-6 * means[0]   # no pop at either end
