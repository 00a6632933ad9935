"""The talk's far fog (issue 15 item 2) in the engine, Cycles and EEVEE against its numpy twin
(core.far_fog), and Cycles against EEVEE.

Scene: the rig at 10:00 with a visible far fog keyed through the overrides (12 /km at the bottom,
300 m thickness, from 20 m to 3 km), an emissive ground (its colour does not depend on any light,
so each renderer's image without the fog is exact up to its own sampling) seen from 1.7 m, and the
rig's sky above the horizon. For each renderer the twin is applied to that renderer's own image
without the fog (the Cycles/EEVEE volume hidden, the engine's far-fog pass alone skipped: its sky
light and reflections see the far fog, passes/sky_env.py): colour T + L_c (1 - T)
per pixel centre, T from the closed form along the pixel's ray to the ground (or to the end distance
for the sky), L_c from addon.far_fog.state. The camera's clip end is beyond the fog's end (Cycles draws
the sky with no fog otherwise: the panel warns), EEVEE's volumes reach it. Cycles and the engine sample pixel centres (Cycles' box
filter shrunk to 0.01 px); EEVEE's volumes are froxels: its tolerance is stated below.

Measured: engine 103.1 dB, Cycles 46.6 dB (16 spp: the volume's ray marching) against the twin (goal
40); EEVEE against Cycles 38.8 dB, mean x0.9925 (EEVEE against the twin 39.7 dB), with EEVEE's volumes
set to 0.5 m - 3.1 km, 2 px tiles, 128 slices, distribution 0.9."""
import math

import bpy
import numpy as np
import pytest

import engine_scenes as es
import gi_scenes as gs
import harness
from bl_ext.user_default.firmament.addon import evaluation
from bl_ext.user_default.firmament.addon import far_fog as addon_far_fog
from bl_ext.user_default.firmament.addon.engine.passes import far_fog as far_fog_pass
from bl_ext.user_default.firmament.core import far_fog

W, H = 160, 90
CAM = np.array([0.0, 0.0, 1.7])
FOG = dict(extinction=12.0, thickness=300.0, height_decay=1.0, znear=20.0, zfar=3000.0, distance_decay=0.05,
           depth_decay=0.5, bottom_height=-10.0, tint_r=0.7, tint_g=0.75, tint_b=0.8)


def _scene():
    scene = harness.new_scene()
    es._base_render_settings(scene)
    scene.render.resolution_x, scene.render.resolution_y = W, H
    scene.render.resolution_percentage = 100
    gs.rig(scene, hour=10.0, clouds_at_start=False)
    o = scene.firmament.overrides
    for k, v in FOG.items():
        setattr(o, f"use_vollight_farfog_{k}", True)
        setattr(o, f"vollight_farfog_{k}", v)
    def brown(tree, em):
        em.inputs["Color"].default_value = (0.3, 0.25, 0.2, 1.0)
    ground = es.emissive("ground", brown)
    es.add_mesh(scene, "primitive_plane_add", ground, size=10000.0)
    cam = es.camera(scene, tuple(CAM), (math.radians(86.0), 0.0, math.radians(30.0)), lens=30.0)
    # Cycles ends camera rays at the clip end and then draws the sky with no fog (addon.far_fog.render_notes)
    assert any("Clip End" in n for n in addon_far_fog.render_notes(scene, far_fog.FarFogParams.from_weather(
        {"VOLLIGHT_FARFOG_" + k.upper(): v for k, v in FOG.items()})))
    cam.data.clip_end = 10000.0
    scene.firmament_render.samples = 1
    scene.firmament_render.use_taa = False
    scene.frame_set(1)
    return scene, cam


def _fog_off(scene, off):
    o = scene.firmament.overrides
    o.vollight_farfog_extinction = 0.0 if off else FOG["extinction"]
    scene.frame_set(1)


def _rays(cam_obj, scene):
    frame = [np.array(v) for v in cam_obj.data.view_frame(scene=scene)]
    tr, br, bl, tl = frame
    u = (np.arange(W) + 0.5) / W
    v = (np.arange(H) + 0.5) / H
    top = tl[None, :] + u[:, None] * (tr - tl)[None, :]
    bottom = bl[None, :] + u[:, None] * (br - bl)[None, :]
    pts = top[None] + v[:, None, None] * (bottom - top)[None]
    d = pts @ np.array(cam_obj.matrix_world.to_3x3()).T
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def _twin(scene, cam, without):
    params, colour = addon_far_fog.state(evaluation.current(scene))
    d = _rays(cam, scene)
    with np.errstate(divide="ignore"):
        dist = np.where(d[..., 2] < 0.0, CAM[2] / -d[..., 2], np.inf)
    return far_fog.apply(without, CAM, d, dist, params, colour), params


def _psnr(a, b):
    return 10 * np.log10(np.max(b) ** 2 / np.mean((a - b) ** 2))


@pytest.fixture(scope="module")
def renders(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("far_fog")
    scene, cam = _scene()
    out = {}
    fog_obj = scene.firmament.far_fog_object
    assert fog_obj is not None and fog_obj.location == cam.location       # the volume follows the camera
    params, colour = addon_far_fog.state(evaluation.current(scene))
    assert far_fog.visible(params, CAM[2]) and colour.min() > 0
    out["engine"] = es.render(scene, "FIRMAMENT", str(tmp / "engine.exr"))
    c = scene.cycles
    c.samples, c.pixel_filter_type, c.filter_width = 16, 'BOX', 0.01
    c.volume_step_rate = 0.25
    out["cycles"] = es.render(scene, "CYCLES", str(tmp / "cycles.exr"))
    e = scene.eevee
    e.volumetric_start, e.volumetric_end = 0.5, 3100.0
    e.volumetric_tile_size, e.volumetric_samples, e.volumetric_sample_distribution = '2', 128, 0.9
    e.taa_render_samples = 16
    out["eevee"] = es.render(scene, "BLENDER_EEVEE", str(tmp / "eevee.exr"))
    _fog_off(scene, True)
    assert scene.firmament.far_fog_object is None                      # no fog: no volume
    for name, engine in (("cycles", "CYCLES"), ("eevee", "BLENDER_EEVEE")):
        out[name + "_off"] = es.render(scene, engine, str(tmp / f"{name}_off.exr"))
    _fog_off(scene, False)
    # the engine's image without the far-fog pass alone: its sky light and reflections keep the fog
    # (passes/sky_env.py); what is measured is the pass
    with pytest.MonkeyPatch.context() as m:
        m.setattr(far_fog_pass.FarFogPass, "run", lambda self, frame: frame.write("hdr", frame.read("hdr")))
        out["engine_off"] = es.render(scene, "FIRMAMENT", str(tmp / "engine_off.exr"))
    return scene, cam, out


@pytest.mark.parametrize("renderer,floor", [("engine", 40.0), ("cycles", 40.0)])
def test_far_fog_matches_its_twin(renders, renderer, floor):
    scene, cam, out = renders
    want, params = _twin(scene, cam, out[renderer + "_off"])
    got = out[renderer]
    p = _psnr(got, want)
    change = np.abs(want - out[renderer + "_off"]).mean() / out[renderer + "_off"].mean()
    print(f"far fog, {renderer} vs the numpy twin: {p:.1f} dB (the fog changes the frame by {change:.2f} of its mean)")
    assert change > 0.1                                    # the fog is a real part of the picture
    assert p >= floor, p                      # measured 103.1 (engine), 46.6 (Cycles)


def test_cycles_and_eevee_agree_on_the_far_fog(renders):
    scene, cam, out = renders
    p = _psnr(out["eevee"], out["cycles"])
    ratio = out["eevee"].mean() / out["cycles"].mean()
    p_twin = _psnr(out["eevee"], _twin(scene, cam, out["eevee_off"])[0])
    print(f"far fog, EEVEE vs Cycles: {p:.1f} dB, mean ratio {ratio:.4f}; EEVEE vs the twin {p_twin:.1f} dB")
    assert p >= 35.0, p                       # measured 38.8
    assert abs(ratio - 1.0) < 0.02, ratio     # measured 0.9925
