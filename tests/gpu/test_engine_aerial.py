"""The engine's aerial perspective against its numpy twin (core.aerial.aerial_perspective_slice, two
haziness slices mixed like the sky's, the in-scatter exposed) on the demo rig over a 6 km ground,
and the rig's box of air (a volume-only material) not drawn as a surface by the engine."""
import math
import os
import sys

import bpy
import numpy as np
import pytest

import engine_scenes as es
import harness

from bl_ext.user_default.firmament.addon.engine import pipeline, sync
from bl_ext.user_default.firmament.core import aerial, sky_lut

MARGIN_DB = 3.0
W, H = 96, 48


def psnr(test, ref):
    peak = float(np.max(np.abs(ref)))
    mse = float(np.mean((test - ref) ** 2))
    return np.inf if mse == 0 else 10 * np.log10(peak * peak / mse)


def _scene(frame):
    sys.path.insert(0, os.path.join(harness.ROOT, "tools"))
    import demo_scene
    scene = demo_scene.build(bpy, resolution=(W, H))
    scene.firmament.use_clouds = False   # what is measured here is not the clouds (their own tests)
    scene.firmament.use_far_fog = False  # nor the far fog (test_engine_far_fog.py)
    scene.objects["Ground"].scale = (100.0, 100.0, 1.0)          # 6 km of ground
    scene.firmament.use_aerial_perspective = True
    scene.frame_set(frame)
    es._base_render_settings(scene)
    es.camera(scene, (0.0, -20.0, 30.0), (math.radians(84.0), 0.0, 0.0), lens=35.0)
    scene.camera.data.clip_end = 20000.0
    bpy.context.view_layer.update()
    return scene


def _render(scene, aerial_on):
    depsgraph = bpy.context.evaluated_depsgraph_get()
    cam = sync.camera_from_object(scene.camera.evaluated_get(depsgraph), depsgraph, W, H)
    data = sync.SceneSync().sync(depsgraph, cam)
    data.environment.aerial = aerial_on
    pipe = pipeline.Pipeline(pipeline.Settings(taa=False, samples=1))
    pipe.render_frame(data, W, H, with_aux=True)
    depth, _n, _a = pipe.read_aux()
    return pipe.read_output()[..., :3].astype(np.float64), depth, cam, data


def _pixel_paths(cam, depth):
    """Each pixel's distance (m) and world direction, bottom row first (the Depth pass is the
    view-axis distance)."""
    inv_proj, inv_view = np.linalg.inv(cam.proj), np.linalg.inv(cam.view)
    x = (np.arange(W) + 0.5) / W * 2 - 1
    y = (np.arange(H) + 0.5) / H * 2 - 1
    X, Y = np.meshgrid(x, y)
    v = np.stack([X, Y, np.ones_like(X), np.ones_like(X)], -1).reshape(-1, 4) @ inv_proj.T
    v = v[:, :3] / v[:, 3:]
    axis = v / -v[:, 2:3]                                     # view-space point at view depth 1
    dirs = axis @ inv_view[:3, :3].T
    return depth.reshape(-1) * np.linalg.norm(axis, axis=1), dirs / np.linalg.norm(dirs, axis=1, keepdims=True)


@pytest.mark.parametrize("frame, measured_db", [(121, 118.0), (155, 0.0)])
def test_aerial_perspective_matches_numpy(frame, measured_db):
    scene = _scene(frame)
    plain, depth, cam, _off = _render(scene, False)
    got, _d, _c, data = _render(scene, True)
    env = data.environment
    assert env.aerial and env.ap_table is not None
    dist, dirs = _pixel_paths(cam, depth)
    surface = depth.reshape(-1) < 1e9
    f = env.sky_frame
    k0, k1 = int(round(f.row0)) // sky_lut.VIEW_COUNT, int(round(f.row1)) // sky_lut.VIEW_COUNT
    i0, t0 = aerial.aerial_perspective_slice(dist[surface], dirs[surface], f.sun_dir, k0, env.ap_table, env.luts)
    i1, t1 = aerial.aerial_perspective_slice(dist[surface], dirs[surface], f.sun_dir, k1, env.ap_table, env.luts)
    t = f.slice_mix
    want = plain.reshape(-1, 3).copy()
    trans = t0 * (1 - t) + t1 * t
    inscatter = aerial.weather_inscatter(i0 * (1 - t) + i1 * t, trans, f.overcast_amount,
                                         f.overcast_zenith_rgb, f.overcast_ground_rgb)
    want[surface] = plain.reshape(-1, 3)[surface] * trans + f.exposure * inscatter
    want = want.reshape(H, W, 3)
    value = psnr(got, want)
    far = (dist.reshape(H, W) > 1500.0) & surface.reshape(H, W)
    change = got[far].mean() / plain[far].mean()
    print(f"aerial frame {frame} (overcast {f.overcast_amount:.2f}): {value:.1f} dB vs numpy; beyond 1.5 km the ground is x{change:.3f} "
          f"({far.sum()} px, up to {dist[surface].max():.0f} m)")
    assert far.sum() > 50 and abs(change - 1.0) > 0.05       # it does something at distance (x1.16)
    assert value > max(min(measured_db - MARGIN_DB, 100.0), 40.0), value     # capped: float32


def test_the_box_of_air_is_not_a_surface_in_the_engine():
    scene = _scene(121)
    box = [o for o in scene.objects if o.name.startswith("Firmament Aerial")]
    assert box, [o.name for o in scene.objects]
    depsgraph = bpy.context.evaluated_depsgraph_get()
    cam = sync.camera_from_object(scene.camera.evaluated_get(depsgraph), depsgraph, W, H)
    data = sync.SceneSync().sync(depsgraph, cam)
    air = [m for m in data.materials.values() if m.volume_only]
    assert air and not any("no surface shader" in w for w in data.warnings)


def _with_and_without_air(scene, frame, tmp_path):
    """The demo over 6 km of ground with a 12 km box of air, in Cycles (with bounces: the air
    scatters light more than once, and the ground's light into it; with max_bounces 0 the noon box
    was x0.977: single scattering of the lamps and the sky) and in the engine, each with and
    without the air: (cycles, cycles_plain, engine, engine_plain, depth, cam, data)."""
    scene.firmament.aerial_size = 12000.0
    scene.frame_set(frame)
    scene.cycles.samples = 64
    scene.cycles.max_bounces = scene.cycles.volume_bounces = 4
    scene.cycles.diffuse_bounces = 1
    ref = es.render(scene, "CYCLES", str(tmp_path / "cycles.exr"))[::-1]       # bottom row first
    scene.firmament.use_aerial_perspective = False
    scene.frame_set(frame)
    ref_plain = es.render(scene, "CYCLES", str(tmp_path / "cycles_plain.exr"))[::-1]
    scene.firmament.use_aerial_perspective = True
    scene.frame_set(frame)
    got, depth, cam, data = _render(scene, True)
    plain, _d, _c, _ = _render(scene, False)
    return ref, ref_plain, got, plain, depth, cam, data


def test_far_ground_under_the_overcast_deck_against_the_cycles_box(tmp_path):
    """The storm at 15:30 (overcast ~1): the engine's air in-scatters the deck's light
    (core.aerial.weather_inscatter), Cycles' box is lit by the overcast world and the dimmed
    lamps; the far ground's change against no air agrees within 10 %."""
    ref, ref_plain, got, plain, depth, cam, data = _with_and_without_air(_scene(155), 155, tmp_path)
    assert data.environment.sky_frame.overcast_amount > 0.9
    farm = (depth > 1500.0) & (depth < 1e9)
    y = np.array([0.2126, 0.7152, 0.0722])
    engine = (got[farm] @ y).mean() / (plain[farm] @ y).mean()
    cycles = (ref[farm] @ y).mean() / (ref_plain[farm] @ y).mean()
    print(f"overcast far ground ({farm.sum()} px): engine x{engine:.3f}, Cycles box x{cycles:.3f}; "
          f"engine / Cycles {engine / cycles:.3f}")
    assert farm.sum() > 50 and engine > 1.05
    assert abs(engine / cycles - 1.0) < 0.10, engine / cycles


def test_far_ground_against_the_cycles_box_of_air_and_the_reference(tmp_path):
    """The demo rig at noon over the 6 km ground, the box of air grown to 12 km: the far ground
    (beyond 1.5 km) in the engine (the talk's LUT aerial perspective), in Cycles (the rig's volume
    box lit by its lamps) and in the reference atmosphere (core.atmosphere: in-scatter and
    transmittance along each pixel's path, from 30 m up), each as a ratio to the ground without
    air. Measured: engine x1.123 (x1.18 before the mid-ground tables were fitted in relative
    terms), Cycles x1.162, reference x1.095: the engine within 10 % of Cycles (the issue's goal,
    engine / Cycles 0.966) and the nearer to the reference. Cycles' box was x0.82 while it cast
    shadows (the lamps' light crossed 6 km of box above the ground: the lamps already carry the
    atmosphere) and with one Henyey-Greenstein lobe for all the air; now it casts none and its
    molecules scatter with Rayleigh's phase, its aerosols with the haziness g."""
    from bl_ext.user_default.firmament.core import atmosphere
    ref, ref_plain, got, plain, depth, cam, data = _with_and_without_air(_scene(121), 121, tmp_path)
    far = ((depth > 1500.0) & (depth < 1e9)).reshape(-1)
    y = np.array([0.2126, 0.7152, 0.0722])
    # the reference along each far pixel's path, in the sun's frame (sun at azimuth +Y)
    dist, dirs = _pixel_paths(cam, depth)
    frame = data.environment.sky_frame
    sun = frame.sun_dir
    az = np.arctan2(dirs[:, 0], dirs[:, 1]) - math.atan2(sun[0], sun[1])
    horiz = np.hypot(dirs[:, 0], dirs[:, 1])
    local = np.stack([np.sin(az) * horiz, np.cos(az) * horiz, dirs[:, 2]], -1)
    atm = atmosphere.Atmosphere(atmosphere.AtmosphereParams(), quality="test").at_altitude(30.0)
    sun_el = math.degrees(math.asin(sun[2]))
    idx = np.nonzero(far)[0]
    ins = np.stack([atm.sky_radiance(sun_el, local[i:i + 1], max_distance_km=dist[i] / 1000.0)[0] for i in idx])
    trans = np.stack([atm.transmittance(local[i:i + 1], max_distance_km=dist[i] / 1000.0)[0] for i in idx])
    ground = plain.reshape(-1, 3)[far]
    reference = ((ground * trans + frame.exposure * ins) @ y).mean() / (ground @ y).mean()
    farm = far.reshape(H, W)
    engine = (got[farm] @ y).mean() / (plain[farm] @ y).mean()
    cycles = (ref[farm] @ y).mean() / (ref_plain[farm] @ y).mean()
    print(f"far ground ({farm.sum()} px): engine x{engine:.3f}, Cycles box x{cycles:.3f}, reference x{reference:.3f}; "
          f"engine / Cycles {engine / cycles:.3f}")
    assert abs(engine - reference) < abs(cycles - reference)
    assert abs(engine - reference) < 0.08 and farm.sum() > 50
    assert abs(engine / cycles - 1.0) < 0.10, engine / cycles
    assert abs(cycles - 1.162) < 0.03, cycles                      # the box: as measured
