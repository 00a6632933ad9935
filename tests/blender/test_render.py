"""Render-farm path: an animation render (`-a`) picks up what the frame handler sets on each frame."""
import os

import bpy
import numpy as np


def _mean(path):
    img = bpy.data.images.load(path)
    px = np.empty(img.size[0] * img.size[1] * 4, np.float32)
    img.pixels.foreach_get(px)
    bpy.data.images.remove(img)
    return float(px.reshape(-1, 4)[:, :3].mean())


def test_animation_render_follows_the_clock(scene, tmp_path):
    props = scene.firmament
    props.latitude, props.longitude = 0.0, 0.0
    props.year, props.month, props.day = 2024, 3, 20
    props.utc_offset = 0.0
    props.time_of_day, props.hours_per_second = 12.0, 12.0 * 24   # frame 1 noon, frame 2 midnight
    props.use_manual_exposure, props.exposure_ev = True, 15.0    # one exposure for both frames
    bpy.ops.firmament.rig_add()
    bpy.ops.mesh.primitive_plane_add(size=20)
    cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam"))
    scene.collection.objects.link(cam)
    cam.location = (0, 0, 5)
    scene.camera = cam
    scene.render.engine = 'CYCLES'
    scene.cycles.samples = 4
    scene.cycles.use_denoising = False
    scene.render.resolution_x, scene.render.resolution_y = 16, 16
    scene.render.image_settings.file_format = 'PNG'
    scene.render.filepath = os.path.join(str(tmp_path), "f_####")
    scene.frame_start, scene.frame_end = 1, 2
    bpy.ops.render.render(animation=True)
    noon, midnight = (_mean(os.path.join(str(tmp_path), f"f_{i:04d}.png")) for i in (1, 2))
    assert noon > 0.2 and midnight < 0.02, (noon, midnight)
    # Blender puts the scene back on its frame after an animation render: so does the rig
    assert scene.frame_current == 1 and props.state.sun_elevation > 80.0
    assert props.sun_object.data.energy > 1.0
