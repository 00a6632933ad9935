"""Render-farm path: an animation render (`-a`) picks up what the frame handler sets on each frame,
and what Cycles renders of the rig is what core says it is: a grey plane under the noon sun shows
albedo / pi x (sun lamp + sky irradiance) x the exposure scale."""
import os

import bpy
import numpy as np

from bl_ext.user_default.firmament.addon import evaluation
from bl_ext.user_default.firmament.core import exr, sky


def _mean(path):
    return exr.read_rgb(path).reshape(-1, 3).astype(np.float64).mean(axis=0)


def _sky_irradiance(frame, luts, n=96):
    """Irradiance of the exposed sky (no disks) on an upward surface: midpoint rule in (cos^2, phi)."""
    u = (np.arange(n) + 0.5) / n
    cos_t = np.sqrt(u)                          # cos-weighted: dE = L pi d(cos^2) dphi / (2 pi)
    phi = 2.0 * np.pi * u
    c, p = np.meshgrid(cos_t, phi, indexing="ij")
    s = np.sqrt(1.0 - c * c)
    dirs = np.stack([s * np.cos(p), s * np.sin(p), c], -1).reshape(-1, 3)
    return np.pi * sky.sky_radiance(dirs, frame, luts, camera=False).mean(axis=0)


def test_animation_render_follows_the_clock(scene, tmp_path):
    props = scene.firmament
    props.latitude, props.longitude = 0.0, 0.0
    props.year, props.month, props.day = 2024, 3, 20
    props.utc_offset = 0.0
    props.time_of_day, props.hours_per_second = 12.0, 12.0 * 24   # frame 1 noon, frame 2 midnight
    props.use_manual_exposure, props.exposure_ev = True, 15.0    # one exposure for both frames
    props.use_clouds = False                                     # core's clear-sky numbers
    bpy.ops.firmament.rig_add()
    bpy.ops.mesh.primitive_plane_add(size=20)
    grey = bpy.data.materials.new("grey")                       # a pure Lambert 0.8 (no specular)
    nodes, links = grey.node_tree.nodes, grey.node_tree.links
    nodes.clear()
    diffuse = nodes.new("ShaderNodeBsdfDiffuse")
    diffuse.inputs["Color"].default_value = (0.8, 0.8, 0.8, 1.0)
    links.new(diffuse.outputs["BSDF"], nodes.new("ShaderNodeOutputMaterial").inputs["Surface"])
    bpy.context.active_object.data.materials.append(grey)
    cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam"))
    scene.collection.objects.link(cam)
    cam.location = (0, 0, 5)
    scene.camera = cam
    scene.render.engine = 'CYCLES'
    scene.cycles.samples = 16
    scene.cycles.use_denoising = False
    scene.cycles.seed = 1
    scene.render.resolution_x, scene.render.resolution_y = 16, 16
    scene.render.image_settings.file_format = 'OPEN_EXR'
    scene.render.filepath = os.path.join(str(tmp_path), "f_####")
    scene.frame_start, scene.frame_end = 1, 2
    bpy.ops.render.render(animation=True)
    noon, midnight = (_mean(os.path.join(str(tmp_path), f"f_{i:04d}.exr")) for i in (1, 2))
    # the noon frame in core's numbers: a grey 0.8 Lambert plane under the lamp and the sky
    lighting = evaluation.evaluate_scene(scene, 1).lighting
    e = (np.maximum(lighting.sun_irradiance_rgb, 0.0) * lighting.scale
         + _sky_irradiance(lighting.frame, evaluation.sky_luts()[0]))
    want = 0.8 / np.pi * e
    print("noon plane: Cycles", noon, "core", want)
    np.testing.assert_allclose(noon, want, rtol=0.01)       # measured within 0.03 % (16 spp)
    assert np.all(midnight < 1e-3 * noon), (noon, midnight)
    # Blender puts the scene back on its frame after an animation render: so does the rig
    assert scene.frame_current == 1 and props.state.sun_elevation > 80.0
    assert props.sun_object.data.energy > 1.0
