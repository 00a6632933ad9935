"""The engine's froxel fog (issue 15, passes/fog.py) against the closed form of homogeneous fog
under a sun: transmittance exp(-sigma_t L) and in-scatter E p (sigma_s / sigma_t)(1 - exp(-sigma_t L))
along each pixel's ray of length L to an emissive backdrop 60 m ahead, the sun from the side (so
nothing shadows the fog). Each term is isolated by two renders of the same frame: backdrop
emission 1 and 0 differ by T alone; the sun lamp shown and hidden differ by the sun's in-scatter
alone (the sky's ambient in-scatter and the backdrop's own light cancel)."""
import math

import bpy
import numpy as np
import pytest

import engine_scenes as es
import gi_scenes as gs
import harness
from bl_ext.user_default.firmament.addon.engine import sync
from bl_ext.user_default.firmament.core import fog

W, H = 192, 108          # 16 x 9 froxels (the talk: one per 12 pixels)
DEPTH = 60.0


def _scene(sigma, g):
    scene = harness.new_scene()
    es._base_render_settings(scene)
    scene.render.resolution_x, scene.render.resolution_y = W, H
    scene.render.resolution_percentage = 100
    gs.rig(scene, hour=15.0, clouds_at_start=False)
    o = scene.firmament.overrides
    o.use_vollight_fog_density, o.vollight_fog_density = True, sigma
    o.use_vollight_fog_height_falloff, o.vollight_fog_height_falloff = True, 0.0
    o.use_vollight_fog_anisotropy, o.vollight_fog_anisotropy = True, g
    scene.frame_set(1)
    sun = scene.firmament.sun_object
    to_sun = np.array(sun.matrix_world.to_3x3().col[2])
    yaw = math.atan2(to_sun[1], to_sun[0]) + math.pi / 2      # at right angles to the sun's azimuth
    view = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    facing = (math.radians(90), 0.0, math.atan2(-view[0], view[1]))   # local -Z along `view`
    cam = es.camera(scene, (0.0, 0.0, 1.5), facing, lens=35.0)
    backdrop = es.emissive("backdrop", lambda tree, em: None)
    bpy.ops.mesh.primitive_plane_add(size=400.0, location=tuple(np.array([0, 0, 1.5]) + DEPTH * view))
    plane = bpy.context.active_object
    plane.rotation_euler = facing
    plane.data.materials.append(backdrop)
    plane.visible_shadow = False
    scene.firmament_render.samples = 1
    scene.firmament_render.use_taa = False
    scene.firmament_render.use_ssao = False
    return scene, sun, backdrop, cam, to_sun


def _rays(cam_obj, scene):
    """(H, W, 3) unit world directions of the pixel centres (top row first)."""
    data = cam_obj.data
    frame = [np.array(v) for v in data.view_frame(scene=scene)]      # camera space, z = -d
    tr, br, bl, tl = frame
    u = (np.arange(W) + 0.5) / W
    v = (np.arange(H) + 0.5) / H
    top = tl[None, :] + u[:, None] * (tr - tl)[None, :]
    bottom = bl[None, :] + u[:, None] * (br - bl)[None, :]
    pts = top[None] + v[:, None, None] * (bottom - top)[None]
    m = np.array(cam_obj.matrix_world.to_3x3())
    d = pts @ m.T
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


@pytest.mark.parametrize("sigma,g", [(0.01, 0.6), (0.04, 0.0)])
def test_homogeneous_fog_under_a_sun_matches_the_closed_form(tmp_path, sigma, g):
    scene, sun, backdrop, cam, to_sun = _scene(sigma, g)
    em = backdrop.node_tree.nodes["Emission"]
    em.inputs["Strength"].default_value = 1.0
    lit = es.render(scene, "FIRMAMENT", str(tmp_path / "lit.exr"))
    em.inputs["Strength"].default_value = 0.0
    dark = es.render(scene, "FIRMAMENT", str(tmp_path / "dark.exr"))
    sun.hide_render = True
    no_sun = es.render(scene, "FIRMAMENT", str(tmp_path / "no_sun.exr"))
    sun.hide_render = False
    depsgraph = bpy.context.evaluated_depsgraph_get()
    lamp = [l for l in sync.SceneSync().sync(depsgraph).lights if l.rig_lamp and l.kind == sync.KIND_SUN][0]
    e_sun = np.asarray(lamp.color, float)
    rays = _rays(cam, scene)
    forward = -np.array(cam.matrix_world.to_3x3())[:, 2]
    length = DEPTH / (rays @ forward)
    t_ref = np.exp(-sigma * length)
    cos = rays @ (-np.asarray(lamp.direction, float))
    s_ref = e_sun[None, None, :] * (fog.phase_hg(cos, g) * fog.FOG_ALBEDO * (1.0 - t_ref))[..., None]
    t_got = (lit - dark).mean(-1)
    s_got = dark - no_sun
    def psnr(a, b):
        return 10 * np.log10(np.max(b) ** 2 / np.mean((a - b) ** 2))
    pt, ps = psnr(t_got, t_ref), psnr(s_got, s_ref)
    print(f"sigma {sigma}, g {g}: transmittance {pt:.1f} dB (T {t_ref.min():.3f}..{t_ref.max():.3f}), "
          f"sun in-scatter {ps:.1f} dB (mean {s_got.mean():.4f} vs {s_ref.mean():.4f})")
    assert t_ref.min() < 0.6
    assert pt >= 40.0 and ps >= 40.0, (pt, ps)
