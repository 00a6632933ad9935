"""The clouds' shadow on the ground (addon/cloud_shadow.py): a shadow-only plane above the scene
darkens the sun's light where the ground shadow says, in Cycles and in EEVEE, and its edge lands
where the light ray puts it on the ground."""
import math

import numpy as np
import pytest

import bpy

from bl_ext.user_default.firmament.addon import cloud_shadow, rig

SIZE = 24


def _render(scene, engine, path):
    scene.render.engine = engine
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    img = bpy.data.images.load(path)
    px = np.empty(img.size[0] * img.size[1] * 4, np.float32)
    img.pixels.foreach_get(px)
    w, h = img.size
    bpy.data.images.remove(img)
    return px.reshape(h, w, 4)[..., :3]                                # row 0 at the bottom (y = -)


@pytest.fixture
def ground(scene):
    props = scene.firmament
    props.time_of_day, props.hours_per_second = 11.0, 0.0
    props.use_manual_exposure, props.exposure_ev = True, 15.0
    bpy.ops.firmament.rig_add()
    scene.frame_set(1)
    bpy.ops.mesh.primitive_plane_add(size=200.0)
    mat = bpy.data.materials.new("grey")
    mat.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (0.5, 0.5, 0.5, 1.0)
    mat.node_tree.nodes["Principled BSDF"].inputs["Specular IOR Level"].default_value = 0.0
    bpy.context.object.data.materials.append(mat)
    cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam"))
    scene.collection.objects.link(cam)
    cam.data.type, cam.data.ortho_scale = 'ORTHO', 100.0
    cam.location, cam.rotation_euler = (0.0, 0.0, 50.0), (0.0, 0.0, 0.0)
    cam.data.clip_end = 1000.0
    scene.camera = cam
    scene.render.resolution_x = scene.render.resolution_y = SIZE
    scene.render.image_settings.file_format = 'OPEN_EXR'
    scene.cycles.samples = 8
    scene.cycles.use_denoising = False
    scene.eevee.taa_render_samples = 4
    return scene


def test_shadow_falls_where_the_ground_shadow_says_in_cycles_and_eevee(ground, tmp_path):
    sun = ground.firmament.sun_object.matrix_world.to_3x3() @ __import__("mathutils").Vector((0, 0, 1))
    light = np.array(sun).ravel() / np.linalg.norm(sun)
    assert light[2] > 0.3
    height = 300.0
    coll = rig._rig_collection(ground)
    centre = cloud_shadow.plane_centre(light, height)
    cloud_shadow.ensure_shadow_plane(ground, coll, 600.0, height, centre)
    out = {}
    for engine in ("CYCLES", "BLENDER_EEVEE"):
        cloud_shadow.set_shadow(np.ones((cloud_shadow.SHADOW_SIZE_PX,) * 2))
        lit = _render(ground, engine, str(tmp_path / f"lit_{engine}.exr"))
        # clouds over the west half of the ground: T 0.25 where x < 0
        t = cloud_shadow.shadow_texels(lambda q: np.where(q[:, 0] < 0.0, 0.25, 1.0), light, 600.0, height)
        cloud_shadow.set_shadow(t)
        shaded = _render(ground, engine, str(tmp_path / f"shadow_{engine}.exr"))
        ratio = shaded.mean(-1) / np.maximum(lit.mean(-1), 1e-9)
        out[engine] = ratio
        west, east = ratio[:, : SIZE // 2 - 3].mean(), ratio[:, SIZE // 2 + 3:].mean()
        print(f"{engine}: west (under the clouds) x{west:.3f}, east x{east:.3f}")
        assert east == pytest.approx(1.0, abs=0.03)                     # no shadow where T = 1
        assert west < 0.6                                                # the sun is most of the light
        # the edge is at x = 0 on the ground (the texture is shifted by the light's slant)
        col = ratio.mean(0)
        edge = np.argmax(col > 0.5 * (west + east))
        assert abs(edge - SIZE / 2) <= 2, (engine, col.round(2))
    # EEVEE's sky light is not shadowed by the plane (Cycles' is): EEVEE is the brighter under it
    assert out["BLENDER_EEVEE"][:, :8].mean() >= out["CYCLES"][:, :8].mean() - 0.05
