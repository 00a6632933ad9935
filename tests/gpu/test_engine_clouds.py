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
    c = cloud_dome.lookup(dome, dirs).reshape(H, W, 4)[::-1]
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
