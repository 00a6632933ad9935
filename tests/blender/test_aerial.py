"""Aerial perspective in Blender: a box of air (a volume), not a rewrite of the user's materials."""
import os

import bpy
import numpy as np


def _render(scene, path):
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    img = bpy.data.images.load(path)
    px = np.empty(img.size[0] * img.size[1] * 4, np.float32)
    img.pixels.foreach_get(px)
    bpy.data.images.remove(img)
    return px.reshape(-1, 4)[:, :3]


def test_air_box_adds_inscatter_to_distant_objects_without_touching_materials(scene, tmp_path):
    props = scene.firmament
    props.latitude, props.longitude = 0.0, 0.0
    props.year, props.month, props.day = 2024, 3, 20
    props.utc_offset, props.time_of_day, props.hours_per_second = 0.0, 10.0, 0.0
    props.use_manual_exposure, props.exposure_ev = True, 14.0
    props.use_clouds = False               # the air alone (the clouds' shadow would shade it)
    bpy.ops.firmament.rig_add()
    # a dark wall 1.5 km away fills the view
    bpy.ops.mesh.primitive_plane_add(size=4000, location=(0, 1500, 0), rotation=(1.5708, 0, 0))
    wall = bpy.context.object
    mat = bpy.data.materials.new("Wall")
    mat.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (0.02, 0.02, 0.02, 1)
    wall.data.materials.append(mat)
    cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam"))
    scene.collection.objects.link(cam)
    cam.location, cam.rotation_euler = (0, 0, 2), (1.5708, 0, 0)
    cam.data.clip_end = 10000
    scene.camera = cam
    scene.render.engine = 'CYCLES'
    scene.cycles.samples = 16
    scene.cycles.use_denoising = False
    scene.render.resolution_x = scene.render.resolution_y = 16
    scene.render.image_settings.file_format = 'OPEN_EXR'
    before_materials = {m.name: m.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value[:]
                        for m in bpy.data.materials if m.node_tree and "Principled BSDF" in m.node_tree.nodes}
    plain = _render(scene, os.path.join(str(tmp_path), "plain.exr"))
    props.use_aerial_perspective = True
    air = props.aerial_object
    assert air is not None and air.display_type == 'BOUNDS'
    assert tuple(air.scale) == (props.aerial_size,) * 3
    assert not air.visible_shadow                    # the lamps already carry the atmosphere
    nodes = air.data.materials[0].node_tree.nodes
    assert nodes["Air Scatter"].phase == 'RAYLEIGH' and nodes["Air Aerosol Scatter"].phase == 'HENYEY_GREENSTEIN'
    density = nodes["Air Scatter"].inputs["Density"].default_value
    assert 1e-6 < density < 1e-3                     # clear air: roughly 1e-5 per metre
    hazy = _render(scene, os.path.join(str(tmp_path), "air.exr"))
    # the wall's colour moves towards the sky's: brighter and bluer
    assert hazy.mean() > 1.5 * plain.mean(), (hazy.mean(), plain.mean())
    assert hazy[:, 2].mean() > hazy[:, 0].mean()
    # user materials untouched; turning it off removes the box
    after = {n: bpy.data.materials[n].node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value[:]
             for n in before_materials}
    assert after == before_materials
    props.use_aerial_perspective = False
    assert props.aerial_object is None and "Firmament Aerial Perspective" not in bpy.data.objects
