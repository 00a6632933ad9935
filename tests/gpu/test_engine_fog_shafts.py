"""Light shafts (issue 15's acceptance: "light shafts through a window into a dark room against Cycles
with single volume scattering (`volume_bounces = 0`) at >= 30 dB and the mean within 5 %").

gi_scenes' 4 x 4 x 3 m room with its south window and a December late-morning sun (27 degrees high:
its shafts reach across the room), every surface black (so what is measured is the fog's light alone),
filled with homogeneous fog; the camera at the east wall looks west, across the shafts, the window
out of view (so the outside, where the engine's fog goes on and Cycles' box ends, is never seen). The engine's image of the sun's shafts is the difference of the frame with the sun lamp
shown and hidden (the world's ambient in-scatter cancels); Cycles renders the sun alone under a black
world with the fog as a box of Volume Scatter + Volume Absorption filling the room. What differs by
construction: Cycles dims the sunlight along its way from the window through the fog (at 0.01 /m over
the room's few metres: a few %), the engine's froxels take the sun unattenuated, as the closed form
of the acceptance's first item does.

Measured: 37.8 dB, mean x1.009 with 4-pixel froxels (Render Properties > Volumetric Fog > Froxel
Size), the sun's visibility the mean of the froxel's 2 x 2 x 2 sub-points (35.9 dB from its centre
alone). At the talk's 12 pixels the shaft's edge is a 12-pixel ramp here: 26.5 dB, x1.029 from one
frame, 26.9 dB, x1.030 from 16 jittered frames (the grid moved per frame and the lookup with it;
jittering only the samples, each froxel converging to its box's mean, gave 25.4 dB, x1.052): the
acceptance's 30 dB is met only with the finer grid."""
import math

import bpy
import numpy as np

import engine_scenes as es
import gi_scenes as gs
import harness
import test_engine_fog_lamps as lamps

SIGMA, G = 0.01, 0.3
W, H = 128, 96


def _scene():
    scene = harness.new_scene()
    gs.room(scene, width=W, height=H, month=12)
    black = es.principled("black", (0.0, 0.0, 0.0), 1.0, specular=0.0)
    for o in scene.objects:
        if o.type == 'MESH' and o.data.materials and o.data.materials[0] is not None \
                and o.data.materials[0].name.startswith(("room grey", "ground")):
            o.data.materials[0] = black
    cam = scene.camera
    cam.location = (1.8, 0.0, 1.5)
    cam.rotation_euler = (math.radians(88), 0.0, math.radians(90))       # west, across the shafts
    cam.data.lens = 24.0
    o = scene.firmament.overrides
    o.use_vollight_fog_density, o.vollight_fog_density = True, SIGMA
    o.use_vollight_fog_height_falloff, o.vollight_fog_height_falloff = True, 0.0
    o.use_vollight_fog_anisotropy, o.vollight_fog_anisotropy = True, G
    scene.firmament_render.samples = 1
    scene.firmament_render.use_taa = False
    scene.firmament_render.use_ssao = False
    scene.firmament_render.fog_froxel_px = 4          # a shaft's edge is a froxel wide: a finer grid than the talk's
    scene.frame_set(1)
    return scene


def _shafts(scene, tmp_path, name):
    """The engine's image of the sun's shafts: the frame with the sun minus the frame without."""
    sun = scene.firmament.sun_object
    lit = es.render(scene, "FIRMAMENT", str(tmp_path / f"{name}_lit.exr"))
    sun.hide_render = True
    unlit = es.render(scene, "FIRMAMENT", str(tmp_path / f"{name}_unlit.exr"))
    sun.hide_render = False
    return lit - unlit


def test_shafts_through_a_window_match_cycles(tmp_path):
    scene = _scene()
    sun = scene.firmament.sun_object
    ours = _shafts(scene, tmp_path, "px4")
    r = scene.firmament_render
    r.fog_froxel_px = 12
    coarse = _shafts(scene, tmp_path, "px12")
    r.use_taa, r.samples = True, 16
    coarse_taa = _shafts(scene, tmp_path, "px12_taa")
    r.use_taa, r.samples, r.fog_froxel_px = False, 1, 4
    # Cycles: the sun alone, the fog a box filling the room
    keep = {sun.name, scene.camera.name}
    hidden = [o for o in scene.objects if o.name not in keep and o.type != 'MESH' and not o.hide_render]
    rig_meshes = [o for o in scene.objects if o.type == 'MESH' and o.users_collection
                  and o.users_collection[0].name.startswith("Firmament") and not o.hide_render]
    for o in hidden + rig_meshes:
        o.hide_render = True
    world, scene.world = scene.world, es.black_world()
    box = lamps._fog_box(scene, (0.0, 0.0, 1.5), size=(3.999, 3.999, 2.999), sigma=SIGMA, g=G)
    c = scene.cycles
    c.samples, c.max_bounces, c.volume_bounces, c.transparent_max_bounces = 512, 0, 0, 0
    c.use_adaptive_sampling = False
    c.pixel_filter_type, c.filter_width = 'BOX', 0.01
    ref = es.render(scene, "CYCLES", str(tmp_path / "cycles.exr"))
    bpy.data.objects.remove(box)
    scene.world = world
    for o in hidden + rig_meshes:
        o.hide_render = False
    p = 10 * np.log10(ref.max() ** 2 / np.mean((ours - ref) ** 2))
    ratio = ours.mean() / ref.mean()
    es.comparison_png(str(tmp_path / "shafts.png"), [ours, ref], exposure=4.0)
    print(f"shafts through the window, fog {SIGMA} /m g {G}: {p:.1f} dB, mean engine/Cycles {ratio:.3f} "
          f"(Cycles peak {ref.max():.4f}, mean {ref.mean():.5f}; lit fraction {(ref > 0.2 * ref.max()).mean():.2f})")
    p12, p12_taa = (10 * np.log10(ref.max() ** 2 / np.mean((x - ref) ** 2)) for x in (coarse, coarse_taa))
    print(f"at 12-pixel froxels: {p12:.1f} dB (1 sample), {p12_taa:.1f} dB (16 jittered samples), "
          f"means x{coarse.mean() / ref.mean():.3f}, x{coarse_taa.mean() / ref.mean():.3f}")
    assert (ref > 0.2 * ref.max()).mean() > 0.02          # the shafts are a real part of the frame
    assert p12_taa >= p12                                  # jittered frames sharpen, never blur, the grid
    assert p >= 30.0, p                                    # measured 37.9
    assert abs(ratio - 1.0) <= 0.05, ratio
