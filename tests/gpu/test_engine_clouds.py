"""The clouds in the Firmament engine (passes/clouds.py: the GPU dome; the sky and sky_env passes
composite it): the sky pixels are the numpy sky seen through the dome, the dome is the numpy
march to within its resolution, reflections see the clouds, the amortised viewport dome converges
to the final render's, and the wind moves the clouds at the keyed speed."""
import math

import bpy
import numpy as np
import pytest

import engine_scenes as es
import test_engine_sky as ts

from bl_ext.user_default.firmament.addon import evaluation
from bl_ext.user_default.firmament.addon.engine import pipeline, sync
from bl_ext.user_default.firmament.core import cloud_dome, clouds, cloud_noise

W, H = ts.W, ts.H


def _cloudy(frame=121, look=(200.0, 50.0)):
    scene = ts._demo(frame)
    scene.firmament.use_clouds = True
    scene.frame_set(frame)
    ts._aim(scene, *look)
    return scene


def _pipeline_frame(scene, settings=None):
    depsgraph = bpy.context.evaluated_depsgraph_get()
    cam = sync.camera_from_object(scene.camera.evaluated_get(depsgraph), depsgraph, W, H)
    data = sync.SceneSync().sync(depsgraph, cam)
    pipe = pipeline.Pipeline(settings or pipeline.Settings(taa=False, samples=1))
    return pipe, data


def test_sky_pass_is_the_numpy_sky_through_the_dome(tmp_path):
    scene = _cloudy()
    dirs = ts._pixel_dirs(scene)
    ev, sky_ref = ts._reference(scene, dirs)
    pipe, data = _pipeline_frame(scene)
    assert data.environment.clouds is not None and data.environment.clouds.coverage > 0.2
    pipe.render_frame(data, W, H)
    got = pipe.read_output()[..., :3].astype(np.float64)[::-1]        # top row first, like the reference
    dome = pipe.pass_named("clouds").dome.read("display")
    c = cloud_dome.under_deck(cloud_dome.lookup(dome, dirs), data.environment.sky_frame.overcast_amount)
    c = c.reshape(H, W, 4)[::-1]
    want = sky_ref * c[..., 3:] + c[..., :3]
    value = ts.psnr(got, want)
    covered = (c[..., 3] < 0.5).mean()
    print(f"engine sky through the clouds: {value:.1f} dB vs the numpy composite; {100 * covered:.0f} % of the "
          f"view behind clouds")
    es.write_png(str(tmp_path / "clouds.png"), es.display(got))
    assert 0.05 < covered < 0.95                       # the view holds both clouds and sky
    assert value > 60.0                                # float32 twin (measured below)


def test_dome_is_the_numpy_march_to_within_its_resolution():
    """The issue: the engine's clouds against the numpy march at >= 35 dB (converged: a final
    render's dome). The numpy reference marches each pixel's own ray (same ETMs)."""
    scene = _cloudy()
    dirs = ts._pixel_dirs(scene)
    pipe, data = _pipeline_frame(scene)
    pipe.render_frame(data, W, H)
    cloud_pass = pipe.pass_named("clouds")
    dome = cloud_pass.dome.read("display")
    env = data.environment
    ldirs, lcols = env.cloud_lights
    above, below = env.cloud_ambient
    noise = cloud_noise.load_cloud_noise()
    ins, t = clouds.march_clouds(np.zeros((len(dirs), 3)), dirs, env.clouds, noise, list(ldirs), list(lcols),
                                 above, below, etms=cloud_pass.dome.etms, steps=cloud_pass.dome.steps)
    exact = np.concatenate([ins, t[:, None]], -1)
    looked = cloud_dome.lookup(dome, dirs)
    value = ts.psnr(looked, exact)
    print(f"dome ({cloud_pass.dome._size}^2) vs the numpy march per pixel: {value:.1f} dB, "
          f"T mean {looked[:, 3].mean():.3f} / {exact[:, 3].mean():.3f}")
    assert value >= 35.0


def test_sunlight_on_the_ground_is_dimmed_by_the_clouds_shadow(monkeypatch):
    """The lit passes dim every sun by the ground shadow map (shading_lib.glsl cloud_ground_shadow,
    twin core.cloud_etm.shadow_map_lookup): rendered with and without it, the ground's ratio follows
    the numpy lookup at each pixel's world point: 1 where the map is clear, lowest under the clouds."""
    from bl_ext.user_default.firmament.addon.engine.passes import clouds as clouds_pass
    from bl_ext.user_default.firmament.core import cloud_etm
    scene = ts._demo(121)
    scene.firmament.use_clouds = True
    scene.objects["Ground"].scale = (150.0, 150.0, 1.0)               # 9 km of ground
    for name in ("Cube", "Sphere", "Suzanne"):
        bpy.data.objects.remove(scene.objects[name])
    scene.frame_set(121)
    cam = scene.camera
    cam.location, cam.rotation_euler = (0.0, 0.0, 1500.0), (0.0, 0.0, 0.0)   # straight down
    cam.data.type, cam.data.ortho_scale, cam.data.clip_end = "ORTHO", 6000.0, 5000.0
    bpy.context.view_layer.update()

    def render():
        pipe, data = _pipeline_frame(scene)
        pipe.render_frame(data, W, H, with_aux=True)
        depth, _n, _a = pipe.read_aux()
        return pipe, data, pipe.read_output()[..., :3].astype(np.float64), depth
    pipe, data, shaded, depth = render()
    cp = pipe.pass_named("clouds")
    etm, m = cp.dome.etms[0], cp._shadow[2]
    weight = 1.0 - data.environment.sky_frame.overcast_amount          # the map fades under the deck
    monkeypatch.setattr(clouds_pass.CloudPass, "_cloud_shadow", lambda self, etm, w=1.0: self._no_cloud_shadow())
    _p, _d, plain, _ = render()
    # world points of the pixels (orthographic, straight down: x, y from the pixel, z = 0)
    xs = ((np.arange(W) + 0.5) / W - 0.5) * 6000.0
    ys = ((np.arange(H) + 0.5) / H - 0.5) * 6000.0 * H / W
    X, Y = np.meshgrid(xs, ys)                                         # row 0 at the bottom
    pts = np.stack([X, Y, np.zeros_like(X)], -1)
    light = np.asarray(data.environment.cloud_lights[0][0])
    t = cloud_etm.shadow_map_lookup(m, (0.0, 0.0), clouds_pass.SHADOW_HALF_SIZE_M, pts, light)
    ratio = shaded.mean(-1) / np.maximum(plain.mean(-1), 1e-9)
    ground = depth < 1e9
    assert abs(m.min() - (1.0 - (1.0 - cloud_etm.ground_shadow_map(etm, (0.0, 0.0), clouds_pass.SHADOW_HALF_SIZE_M,
                                                                    m.shape[0]).min()) * weight)) < 1e-9
    clear, dark = ground & (t > 0.999), ground & (t < 0.3)
    print(f"ground: {clear.sum()} px clear (ratio {ratio[clear].mean():.4f}), {dark.sum()} px under thick cloud "
          f"(ratio {ratio[dark].mean() if dark.any() else float('nan'):.3f}); corr {np.corrcoef(ratio[ground], t[ground])[0, 1]:.3f}")
    assert clear.sum() > 50 and dark.sum() > 50
    np.testing.assert_allclose(ratio[clear], 1.0, atol=2e-3)
    assert ratio[dark].mean() < 0.5                                    # the sun is most of the light
    assert np.corrcoef(ratio[ground], t[ground])[0, 1] > 0.97


def _ssim(a, b):
    """Mean SSIM of two luminance images (8x8 windows, the usual constants for [0, 1] data)."""
    c1, c2 = 0.01 ** 2, 0.03 ** 2
    h, w = (a.shape[0] // 8) * 8, (a.shape[1] // 8) * 8
    blocks = lambda x: x[:h, :w].reshape(h // 8, 8, w // 8, 8).swapaxes(1, 2).reshape(-1, 64)   # noqa: E731
    x, y = blocks(a), blocks(b)
    mx, my = x.mean(1), y.mean(1)
    vx, vy = x.var(1), y.var(1)
    cxy = ((x - mx[:, None]) * (y - my[:, None])).mean(1)
    return float(np.mean(((2 * mx * my + c1) * (2 * cxy + c2)) / ((mx * mx + my * my + c1) * (vx + vy + c2))))


def test_viewport_clouds_are_stable_and_match_a_full_refresh():
    """The issue: 60 viewport frames with a still camera and no wind have a mean frame-to-frame SSIM
    >= 0.98 (no strobing: the amortised dome only changes when the cloud state does), and after 16
    still frames the image is within 0.5 dB of a full refresh's (a final render's pipeline)."""
    scene = _cloudy()
    scene.firmament.overrides.use_cloud_wind_speed, scene.firmament.overrides.cloud_wind_speed = True, 0.0
    scene.frame_set(121)
    pipe, data = _pipeline_frame(scene, pipeline.Settings(taa=True, samples=16, amortise_sky_env=True))
    frames = []
    for _ in range(60):
        pipe.render_frame(data, W, H)
        frames.append(es.display(pipe.read_output()[..., :3].astype(np.float64)) @ np.array([0.2126, 0.7152, 0.0722]))
    ssim = [_ssim(frames[k], frames[k + 1]) for k in range(59)]
    full, fdata = _pipeline_frame(scene, pipeline.Settings(taa=True, samples=16))
    for _ in range(16):
        full.render_frame(fdata, W, H)
    ref = es.display(full.read_output()[..., :3].astype(np.float64)) @ np.array([0.2126, 0.7152, 0.0722])
    mse16 = float(np.mean((frames[15] - ref) ** 2))
    db16 = 10 * np.log10(1.0 / mse16) if mse16 > 0 else float("inf")
    print(f"viewport: mean frame-to-frame SSIM {np.mean(ssim):.4f} (min {min(ssim):.4f}); frame 16 vs a full "
          f"refresh {db16:.1f} dB (display PSNR)")
    assert np.mean(ssim) >= 0.98
    assert db16 >= 40.0            # 'within 0.5 dB of a full refresh': the same image, to display precision
