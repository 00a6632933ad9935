"""The engine's sky pass against its numpy twin, core.sky.sky_radiance, on the demo scene's rig:
views towards the dawn and dusk sun, overhead at noon, into a moonless and a moonlit night (the
stars and the moon where core.astronomy puts them), each pixel compared along its own direction.

PSNR on linear radiance normalised by the reference's peak (the sun's or the moon's disk where
they are in view), held 3 dB under what llvmpipe measures (float32 against float64: the phase
functions, the disk's limb and the star map's bilinear weights), capped at 100 dB; never under
the 40 dB the engine's sky must reach. The sun and moon disks are resolved (200 and 300 mm
lenses) and exposed above half-float's range: the HDR target is float32 as Cycles' film is."""
import math
import os
import sys

import bpy
import numpy as np
import pytest

import engine_scenes as es
import harness

from bl_ext.user_default.firmament.addon import evaluation
from bl_ext.user_default.firmament.addon.engine import sync
from bl_ext.user_default.firmament.core import exr, sky

MARGIN_DB = 3.0
FLOAT32_CAP_DB = 100.0         # beyond: float32 transcendentals another driver need not reproduce
W, H = 96, 64


def psnr(test, ref):
    peak = float(np.max(np.abs(ref)))
    mse = float(np.mean((test - ref) ** 2))
    return np.inf if mse == 0 else 10 * np.log10(peak * peak / mse)


def _demo(frame, day=None):
    sys.path.insert(0, os.path.join(harness.ROOT, "tools"))
    import demo_scene
    scene = demo_scene.build(bpy, resolution=(W, H))
    if day is not None:
        scene.firmament.day = day
    scene.firmament.use_far_fog = False          # the sky function alone: no far fog (test_engine_far_fog.py)
    scene.firmament.use_clouds = False           # the sky function alone (clouds: test_engine_clouds.py,
    o = scene.firmament.overrides                # the near fog: test_engine_fog*.py)
    o.use_vollight_fog_density, o.vollight_fog_density = True, 0.0
    scene.frame_set(frame)
    es._base_render_settings(scene)
    scene.firmament_render.use_taa = False        # one unjittered frame: pixel centres
    scene.firmament_render.samples = 1
    return scene


def _aim(scene, azimuth_deg, elevation_deg, lens=35.0):
    """The scene camera looking along compass azimuth / elevation (world: +Y north, +Z up)."""
    cam = scene.camera
    cam.data.lens = lens
    cam.data.type = "PERSP"
    a, e = math.radians(azimuth_deg), math.radians(elevation_deg)
    forward = np.array([math.sin(a) * math.cos(e), math.cos(a) * math.cos(e), math.sin(e)])
    from mathutils import Vector
    cam.rotation_euler = Vector(forward).to_track_quat("-Z", "Y").to_euler()
    cam.location = (0.0, -15.0, 1.7)         # clear of the demo objects (their tops are below 2 degrees)
    bpy.context.view_layer.update()


def _pixel_dirs(scene):
    depsgraph = bpy.context.evaluated_depsgraph_get()
    cam = sync.camera_from_object(scene.camera.evaluated_get(depsgraph), depsgraph, W, H)
    inv_proj, inv_view = np.linalg.inv(cam.proj), np.linalg.inv(cam.view)
    x = (np.arange(W) + 0.5) / W * 2 - 1
    y = (np.arange(H) + 0.5) / H * 2 - 1
    X, Y = np.meshgrid(x, y)                       # row 0 at the bottom, like the EXR read back
    clip = np.stack([X, Y, np.ones_like(X), np.ones_like(X)], -1).reshape(-1, 4)
    v = clip @ inv_proj.T
    v = v[:, :3] / v[:, 3:]
    d = v @ inv_view[:3, :3].T
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def _reference(scene, dirs):
    ev = evaluation.evaluate_scene(scene)
    luts, _ap = evaluation.sky_luts()
    from bl_ext.user_default.firmament.addon.nodes.sky_group import star_image
    star_map = exr.read_rgb(bpy.path.abspath(star_image().filepath))
    # rows bottom first like the directions; the render is read top row first
    return ev, sky.sky_radiance(dirs, ev.lighting.frame, luts, star_map=star_map).reshape(H, W, 3)[::-1]


# the views hold sky only: 35 mm, 54 x 38 degrees, centred 21 degrees or more above the horizon
CASES = {
    # frame (hour = (frame - 1) / 10; Kyoto, 30 Sep 2016: a new moon), the moon's date, where to
    # look (azimuth, elevation[, lens mm], from the evaluation), measured PSNR (llvmpipe)
    "dawn": (56, None, lambda ev: (ev.sun_azimuth, 21.0), 90.4),
    "sun": (91, None, lambda ev: (ev.sun_azimuth, max(ev.sun_elevation, 21.0), 200.0), 107.1),         # 5 px disk
    "noon": (121, None, lambda ev: (180.0, 80.0), 87.8),
    "dusk": (181, None, lambda ev: (ev.sun_azimuth, 21.0), 85.7),
    "moonless night": (231, None, lambda ev: (90.0, 45.0), 69.3),
    "moonlit night": (231, "full", lambda ev: (ev.moon_azimuth, ev.moon_elevation, 300.0), 104.0),    # 7 px disk
}


@pytest.mark.parametrize("case", list(CASES))
def test_sky_pass_matches_numpy_sky(tmp_path, case):
    frame, day, look, measured = CASES[case]
    scene = _demo(frame)
    if day == "full":
        scene.firmament.month, scene.firmament.day = 10, 16       # full moon, 16 Oct 2016
        scene.frame_set(frame)
    ev = evaluation.evaluate_scene(scene)
    _aim(scene, *look(ev))
    dirs = _pixel_dirs(scene)
    ev, ref = _reference(scene, dirs)
    got = es.render(scene, "FIRMAMENT", str(tmp_path / f"{case}.exr"))[..., :3]
    assert np.all(dirs[:, 2] > 0.0), "the view must hold sky only"
    value = psnr(got, ref)
    print(f"sky pass {case}: sun el {ev.sun_elevation:.1f}, moon el {ev.moon_elevation:.1f} "
          f"(fraction {ev.moon_fraction:.2f}): {value:.1f} dB, mean ratio {got.mean() / ref.mean():.5f}, "
          f"max {got.max():.4g} / {ref.max():.4g}")
    es.write_png(str(tmp_path / f"{case}.png"), es.display(got))
    assert value > max(min(measured - MARGIN_DB, FLOAT32_CAP_DB), 40.0), value
    assert got.mean() == pytest.approx(ref.mean(), rel=2e-3)
    if case == "moonlit night":           # the moon is in view and is drawn where astronomy puts it
        assert ev.moon_fraction > 0.95 and ev.moon_elevation > 5.0
        disk = ref.sum(-1) > 100 * np.median(ref.sum(-1))
        assert 10 < disk.sum() < 100 and got.sum(-1)[disk].min() > 100 * np.median(got.sum(-1)), disk.sum()
    if case == "sun":                     # the limb-darkened disk, centred where the sun is
        disk = ref.sum(-1) > 0.5 * ref.sum(-1).max()
        assert 5 < disk.sum() < 60 and got.sum(-1)[disk].min() > 0.4 * ref.sum(-1).max(), disk.sum()
    if case == "moonless night":          # stars: many pixels far above the background glow
        assert ev.moon_elevation < 0.0 or ev.moon_fraction < 0.05
        assert np.sum(ref.sum(-1) > 3 * np.median(ref.sum(-1))) > 5


def test_environment_is_the_frame_handlers_evaluation_and_the_wind_a_function_of_the_frame(monkeypatch):
    scene = _demo(121)
    calls = []
    real = evaluation.evaluate_scene
    monkeypatch.setattr(evaluation, "evaluate_scene", lambda *a, **k: calls.append(a) or real(*a, **k))
    depsgraph = bpy.context.evaluated_depsgraph_get()
    data = sync.SceneSync().sync(depsgraph)
    assert calls == []                               # the handler evaluated frame 121 already
    env = data.environment
    ev = real(scene)
    assert env.sky_frame is not None and env.params == ev.params and env.hour == pytest.approx(ev.hour)
    np.testing.assert_allclose(env.sky_frame.sun_dir, ev.lighting.frame.sun_dir)
    # the wind: the integral of the weather's wind over the timeline (trapezoid over frames),
    # the same whichever frames were drawn before
    fps = scene.render.fps / scene.render.fps_base
    v = []
    for f in range(scene.frame_start, 122):
        p = real(scene, f).params
        a = math.radians(p["CLOUD_WIND_DIRECTION"])
        v.append(p["CLOUD_WIND_SPEED"] * np.array([-math.sin(a), -math.cos(a)]))
    v = np.array(v)
    want = (0.5 * (v[1:] + v[:-1])).sum(0) / fps
    np.testing.assert_allclose(env.wind_offset["clouds"], want, rtol=1e-9, atol=1e-9)
    evaluation.clear_caches()
    scene.frame_set(200)
    scene.frame_set(121)
    again = sync.SceneSync().sync(bpy.context.evaluated_depsgraph_get()).environment
    np.testing.assert_allclose(again.wind_offset["clouds"], want, rtol=1e-9, atol=1e-9)
    # animation seconds, not the clock's hours (a time-lapse does not smear the clouds): 120 frames
    # at 24 fps of ~10 m/s
    assert 30.0 < np.linalg.norm(want) < 80.0


def test_film_transparent_leaves_the_sky_out(tmp_path):
    """Film > Transparent with the rig's world: no sky pass, alpha 0 where the sky would be."""
    scene = _demo(121)
    ev = evaluation.evaluate_scene(scene)
    _aim(scene, 180.0, 60.0)
    scene.render.film_transparent = True
    scene.render.image_settings.color_mode = "RGBA"
    scene.render.engine = "FIRMAMENT"
    path = str(tmp_path / "transparent.exr")
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    img = bpy.data.images.load(path)
    px = np.array(img.pixels[:], np.float32).reshape(-1, 4)
    assert ev.lighting is not None
    assert np.abs(px).max() == 0.0                    # nothing but sky in view: all transparent
